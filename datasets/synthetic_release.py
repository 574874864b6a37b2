"""The shipped synthetic benchmark: the embedded default's bytes, the same on every machine.

The synthetic generator (:mod:`datasets.synthetic`) is deterministic in its
seed, but its float64 output is not the same on every computer: numpy picks
its ``exp`` and ``power`` kernels by CPU (AVX-512 SVML, AVX2 or SSE), and the
bumps, the rounded boxes' super-ellipsoid and the ground truth's Gaussian
kernel then differ by an ulp on 0.02-83 % of the vertices. One ulp is enough
for the dataset's checksum to differ, and for ``pcsal compare`` to refuse a
baseline written elsewhere. Library versions could change it as well (numpy's
random streams, trimesh's icosphere).

So the default, ``synthetic`` (seed :data:`RELEASE_SEED`,
:data:`RELEASE_PARTICIPANTS` participants), is generated once and shipped in
the package as :data:`RELEASE_PATH` **[choice]**: every model's vertices,
faces, salient vertices, participants' selections and ground truth, read
back bit for bit; its :meth:`~datasets.model.Dataset.checksum` is
:data:`RELEASE_CHECKSUM` everywhere. Other seeds and participant counts are
generated on the machine (identical to round-off, not to the bit).

Regenerate it only with a new :data:`RELEASE_VERSION` (and the committed
reports and baseline that rest on it)::

    python -m datasets.build_synthetic_release datasets/data/synthetic-v2.npz

``python -m datasets.build_synthetic_release --check`` regenerates every model on
this machine and compares it with the shipped file (exact integers, floats to
:data:`REGENERATION_TOLERANCE`).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from datasets.io import atomic_write

RELEASE_VERSION = 1
RELEASE_SEED = 0
RELEASE_PARTICIPANTS = 24
RELEASE_PATH = Path(__file__).resolve().parent / "data" / f"synthetic-v{RELEASE_VERSION}.npz"
RELEASE_CHECKSUM = "85ebfa300374605c"
"""``get_dataset("synthetic").checksum()`` of the shipped file (made on an AVX-512 machine at
the generator of commit 72ded40, whose own checksum it keeps)."""

REGENERATION_TOLERANCE = 1e-12
"""Largest |difference| a regeneration may show against the shipped floats (unit-area meshes;
ground truth in [0, 1]). Measured between an AVX-512 and an AVX2 dispatch of numpy 2.4
(``NPY_DISABLE_CPU_FEATURES=X86_V4,AVX512_ICL``): at most 4.4e-16 on the vertices and 6.7e-16
on the ground truth; the selections identical."""

_ARRAYS = ("vertices", "faces", "salient", "ground_truth", "selected", "counts")


@dataclass(frozen=True)
class ReleasedModel:
    """One model as shipped: arrays exactly as the generator made them.

    ``vertices`` (V, 3) float64, ``faces`` (F, 3) int64, ``salient`` (S,) int64,
    ``ground_truth`` (V,) float64, ``participants`` one (K_u,) int64 array each.
    """

    vertices: np.ndarray
    faces: np.ndarray
    salient: np.ndarray
    ground_truth: np.ndarray
    participants: tuple[np.ndarray, ...]


def write_release(path: Path, models: Mapping[str, ReleasedModel]) -> None:
    """Write ``models`` (by model id) to one compressed ``.npz`` at ``path``, atomically."""
    arrays: dict[str, np.ndarray] = {"version": np.array(RELEASE_VERSION),
                                     "ids": np.array(list(models))}
    for model_id, model in models.items():
        participants = model.participants
        arrays |= {
            f"{model_id}/vertices": np.asarray(model.vertices, dtype=np.float64),
            f"{model_id}/faces": np.asarray(model.faces, dtype=np.int32),
            f"{model_id}/salient": np.asarray(model.salient, dtype=np.int64),
            f"{model_id}/ground_truth": np.asarray(model.ground_truth, dtype=np.float64),
            f"{model_id}/selected": (np.concatenate(participants).astype(np.int64)
                                     if participants else np.empty(0, np.int64)),
            f"{model_id}/counts": np.array([len(p) for p in participants], dtype=np.int64),
        }
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path, "wb") as handle:
        np.savez_compressed(handle, **arrays)


@functools.cache
def read_release(path: Path = RELEASE_PATH) -> dict[str, ReleasedModel]:
    """Every model of the shipped file, by model id (read once per process).

    Raises
    ------
    ValueError
        If the file is missing, unreadable, of another version or lacks a model's arrays.
    """
    try:
        with np.load(path, allow_pickle=False) as stored:
            contents = dict(stored)
    except (OSError, ValueError) as error:
        raise ValueError(f"{path}: cannot read the shipped synthetic benchmark ({error}); "
                         "reinstall pcsal") from error
    version = int(contents.get("version", -1))
    if version != RELEASE_VERSION:
        raise ValueError(f"{path}: synthetic release version {version}, this pcsal reads "
                         f"version {RELEASE_VERSION}")
    models = {}
    for model_id in (str(i) for i in contents["ids"]):
        missing = [name for name in _ARRAYS if f"{model_id}/{name}" not in contents]
        if missing:
            raise ValueError(f"{path}: model {model_id!r} lacks {', '.join(missing)}")
        stored = {name: contents[f"{model_id}/{name}"] for name in _ARRAYS}
        ends = np.cumsum(stored["counts"])
        participants = tuple(stored["selected"][end - count:end]
                             for end, count in zip(ends, stored["counts"], strict=True))
        models[model_id] = ReleasedModel(
            vertices=stored["vertices"], faces=stored["faces"].astype(np.int64),
            salient=stored["salient"], ground_truth=stored["ground_truth"],
            participants=participants)
    return models
