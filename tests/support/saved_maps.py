"""Saved maps that guard "the maps do not move" (issue 22), and the command that saves them.

One file per method, ``tests/data/saved_maps/<method>.npz``, holding for the
24 models of the synthetic benchmark (part ``synthetic``) and for 20 even-id
(dev) SHREC 2007 meshes (part ``real``, ids in :data:`SAVED`):

``<part>/<model id>/sha256``
    sha256 of the float64 map's bytes (:func:`map_digest`), for bit identity;
``<part>/<model id>/values``
    a float32 copy of every ``stride``-th vertex of the map, for the
    correlation check of a change that is exact but not bit-identical
    (summation order, another exact solver);
``<part>/stride``
    that step (int);
``source``
    which code made the maps, and when.

Every map is computed as the benchmark runner computes it
(:func:`runner_maps`): the model's points and faces, one
:class:`~saliency.geometry.ShapeGeometry` per model, the parameters resolved
with the run's seed 0.

Where the maps come from (:data:`SAVED`):

* CS, LS, PS, PW: made at commit 6c36f7a by ``tests/peer_maps.py``, before their
  issue-22 speed-up; SS, Lee: made at 08a6cbb by ``tests/peer_map_fixture.py``,
  before theirs. Both files were moved into this layout array for array (loaded
  from the old ``.npz`` and written again, never recomputed); the old layout's
  keys were ``<part>/<model>/<method>/...`` and ``<method>/<model>[/sha256]``
  (real part ``shrec07``).
* Tao, Liu, Wu, Leifman: made at 540fb42 (main when issue 22's work on them
  began).
* SS, Tao, Liu: saved again at 9cc694a, PW at 751d184, when issue 28 changed
  their maps on purpose (the files deleted by hand, then saved by the command
  below): SS's simplification grid along the principal axes, PW's normals
  along the principal axes, Tao's and Liu's tie-rounded descriptors and
  farthest-point near-ties broken by index. Same meshes as before.
* PW saved again at ef5faf9, when issue 28 broke the ties of the k-nearest
  lists by index (:func:`saliency.geometry.tie_ordered_nearest`); CS, LS and
  PS at the merge of that with FPFH's pair features that leave no choice to
  round-off (5c24657, 65e5bfa):
  their maps moved where neighbours tie or a pair's angle was a rounding
  error's (on a tie-free cloud, a jittered mesh 42, the maps were
  bit-identical before and after the first; of the saved maps the second
  moved LS's mesh 82 by 1.7e-3 and CS's mesh 322 by 6.3e-3 of their scales).
  Same meshes as before.

Save the maps of a method that has none yet (on purpose only, with the code
the later work is to be checked against; an existing file is never replaced)::

    export PCSAL_SHARED_DATA="$(bash ../shared/data/unpack.sh)"
    PYTHONPATH=. python -m tests.support.saved_maps tao liu

**[choice]** one file per method: a method's maps are saved at their own
moment (before that method's speed-up), so one file per moment; and a command
that writes only absent files cannot overwrite another method's reference.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from benchmarks.runs.specs import parse_spec_list
from datasets import get_dataset
from datasets.io import atomic_write
from datasets.model import Dataset
from saliency import make_method
from saliency.geometry import ShapeGeometry
from tests.support.paths import TEST_DATA

FOLDER = TEST_DATA / "saved_maps"
RUN_SEED = 0
"""The runner's default seed, given to the methods' ``seed`` parameters."""

ONE_PER_CLASS = (*(str(2 + 20 * k) for k in range(20) if k != 13), "336")
"""One even id per SHREC class (the springs, 261..280, are missing), and mesh 336."""

FIRST_EVEN = ("2", "4", "6", "8", "10", "12", "14", "34", "36", "42", "44", "46", "48", "50",
              "52", "54", "56", "58", "60", "62")
"""Even ids 2-62 minus the largest meshes (1,554-11,015 vertices; SS and Lee's set)."""

NEW_REAL_STRIDE = 2
"""Every second vertex of a real map is kept in the float32 copy of a newly saved method."""


@dataclass(frozen=True)
class SavedSet:
    """The real meshes of one method's saved maps and the code that made them."""

    real_ids: tuple[str, ...]
    source: str


_BEFORE_MESH_SPEED_UP = SavedSet(FIRST_EVEN, "commit 08a6cbb (tests/peer_map_fixture.py), "
                                             "before the issue-22 speed-up")
_BEFORE_SEED_SPEED_UP = SavedSet(ONE_PER_CLASS, "commit 540fb42 (tests/saved_maps.py), "
                                                "before the issue-22 speed-up")
_ROTATION_INVARIANT = "commit 9cc694a (issue 28: rotation-invariant constructs)"
_TIES_BY_INDEX = SavedSet(ONE_PER_CLASS, "commit ef5faf9 (issue 28: k-nearest ties broken by "
                                         "index)")
_TIES_AND_FPFH_RULES = SavedSet(ONE_PER_CLASS, "merge of ef5faf9 and 65e5bfa (issue 28: k-nearest "
                                               "ties broken by index, FPFH's round-off rules)")
SAVED: dict[str, SavedSet] = {
    "cs": _TIES_AND_FPFH_RULES, "ls": _TIES_AND_FPFH_RULES, "ps": _TIES_AND_FPFH_RULES,
    "pw": _TIES_BY_INDEX,
    "ss": SavedSet(FIRST_EVEN, _ROTATION_INVARIANT), "lee": _BEFORE_MESH_SPEED_UP,
    "tao": SavedSet(ONE_PER_CLASS, _ROTATION_INVARIANT),
    "liu": SavedSet(ONE_PER_CLASS, _ROTATION_INVARIANT),
    "wu": _BEFORE_SEED_SPEED_UP, "leifman": _BEFORE_SEED_SPEED_UP,
}
"""Method -> its saved set (the file ``FOLDER / f"{method}.npz"``)."""


def fixture_path(method: str) -> Path:
    return FOLDER / f"{method}.npz"


def key(part: str, model_id: str) -> str:
    """Name of one map's entries in a method's file (``<part>/<model id>``)."""
    return f"{part}/{model_id}"


def map_digest(values: np.ndarray) -> str:
    """sha256 of a map's float64 bytes."""
    return hashlib.sha256(np.ascontiguousarray(values, dtype=np.float64).tobytes()).hexdigest()


def real_meshes(shared: Path) -> Dataset:
    """The SHREC 2007 meshes of the shared data (``shrec07:<shared>/shrec07-psb``)."""
    return get_dataset(f"shrec07:{shared / 'shrec07-psb'}")


def runner_maps(dataset: Dataset, ids: Sequence[str], methods: Sequence[str]
                ) -> Iterator[tuple[str, str, np.ndarray]]:
    """``(model id, method, map)`` for every model and method, as the runner computes them.

    One :class:`~saliency.geometry.ShapeGeometry` per model is shared by the methods.
    """
    specs = parse_spec_list(",".join(methods))
    for model_id in ids:
        model = dataset.load(model_id)
        shape = ShapeGeometry(model.points, model.point_faces)
        for spec in specs:
            method = make_method(spec.name, **spec.resolved_params(RUN_SEED))
            yield model_id, spec.name, method.compute(model.points, model.point_faces,
                                                      geometry=shape)


def save_method_maps(method: str, shared: Path) -> Path:
    """Compute and write ``method``'s saved maps (refuses to replace an existing file)."""
    path = fixture_path(method)
    if path.exists():
        raise ValueError(f"{path}: already saved; a saved map is a reference, never replaced")
    arrays: dict[str, np.ndarray] = {}
    synthetic = get_dataset("synthetic")
    parts = [("synthetic", synthetic, list(synthetic.ids), 1),
             ("real", real_meshes(shared), list(SAVED[method].real_ids), NEW_REAL_STRIDE)]
    for part, dataset, ids, stride in parts:
        arrays[f"{part}/stride"] = np.array(stride)
        for model_id, _, values in runner_maps(dataset, ids, [method]):
            name = key(part, model_id)
            arrays[name + "/sha256"] = np.array(map_digest(values))
            arrays[name + "/values"] = values[::stride].astype(np.float32)
            print(method, name, len(values), flush=True)
    arrays["source"] = np.array(SAVED[method].source)
    FOLDER.mkdir(parents=True, exist_ok=True)
    with atomic_write(path, "wb") as handle:
        np.savez_compressed(handle, **arrays)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    from tests.support.shared_data import shared_data_dir

    parser = argparse.ArgumentParser(prog="python -m tests.support.saved_maps", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("methods", nargs="+", choices=sorted(SAVED),
                        help="methods whose maps to save (only those without a file yet)")
    args = parser.parse_args(argv)
    shared = shared_data_dir()
    if shared is None:
        print("the real data is absent: set PCSAL_SHARED_DATA", file=sys.stderr)
        return 1
    for method in args.methods:
        path = save_method_maps(method, shared)
        print(f"{path}: {path.stat().st_size / 2**20:.2f} MiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
