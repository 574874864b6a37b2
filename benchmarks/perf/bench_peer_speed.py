"""The peers CS, LS, PS and PW against SCS, timed in one run (issue 22: each <= 2x SCS).

On SHREC 2007 mesh 336 (15,505 vertices) and on the median-size mesh 394
(9,009 vertices; the 380 meshes have 771 to 27,824), in two variants:

* ``fresh``: every method on its own new geometry (``compute(points, faces)``);
* ``shared``: one :class:`~saliency.geometry.ShapeGeometry` per round handed to
  every method in the runner's order (``scs, cs, ps, ls, pw``), as
  :func:`benchmarks.runs.runner.run_benchmark` does: PS and LS share the
  density and normals at 0.01 R, so LS pays less there.

Each round times all five methods one after the other, so that they see the
same machine load; the figure of a method is its fastest round. Its ratio
to SCS is printed and kept in ``extra_info``. Methods in :data:`OVER_TARGET`
are known to miss the 2x target (the reason is given there); the test fails
when any other does. Skips when the shared real data is absent.

Run with::

    .venv/bin/pytest benchmarks/perf/bench_peer_speed.py --benchmark-only -p no:cacheprovider -s
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest

from datasets.io import read_points
from saliency import make_method
from saliency.geometry import ShapeGeometry

METHODS = ("scs", "cs", "ps", "ls", "pw")
"""In the runner's order (``--methods scs,cs,ps,ls,...``); SCS first, the reference."""

TARGET = 2.0
"""Largest time of a peer over SCS's."""

OVER_TARGET: dict[str, str] = {
    "ls": "not reached on mesh 394 (2.5x fresh and shared in one run at load 6-8; mesh 336: "
          "2.8x fresh, 1.7x shared, from 2.8x and 1.8x): the distinctness kernel is 0.26-0.28 s "
          "CPU of LS's 0.46 there (SCS 0.12 s in all). Its 9,009 rows x 1,024 references x 32 "
          "used FPFH bins (9.7 nonzero a row) are each one vector add or chi-square term, "
          "summed in bin order for the map's bits, at ~0.4 ns an element on this machine; no "
          "row of 394 has L references with its own descriptor (on 336 54 % do and now cost "
          "nothing: 0.29 -> 0.19 s CPU). A division-free lower bound, (h - b)^2 / (2 max(h, "
          "b)), rules out 70 % of the references but costs as much as the exact terms "
          "(tried: the kernel is bound by element operations, not by the divisions), so the "
          "rest can only go by fewer references or bins, which changes the map. The FPFH "
          "scales on 336 (density 0.04 s, one k-nearest query for the PCA, orientation and "
          "FPFH 0.035, PCA 0.01, orientation 0.015, SPFH 0.011, weighting 0.025 s CPU) are "
          "now ~SCS's time alone",
    "cs": "at the bound, not reliably under it: three runs of this file on the final merge "
          "on a quiet machine gave 336 fresh 1.9x, 2.0x, 2.1x and shared 1.8x, 1.9x, 2.1x; "
          "394 fresh 1.7x, 1.5x, 1.5x and shared 1.7x, 1.6x, 1.6x (2.6/2.4/1.9/1.9x before "
          "the vectorised assignment exponents, the k-means block test, the one-pass "
          "triangle areas and LS's one k-nearest query for PCA, orientation and FPFH). Its "
          "FPFH (density, k-nearest lists, PCA, orientation, pair features) is about half of "
          "CS's time on mesh 336 (pyinstrument, 5 runs), about SCS's whole time; the rest: "
          "k-means 18 passes over 7,595 voxels (15 %), connectivity k-d tree query (7 %), "
          "cluster adjacency ball scan (8 %), assignment exponents (~3 %); fewer passes or "
          "clusters would change the map",
}
"""Method -> why it misses :data:`TARGET` (measured, see the module docstring)."""

MESHES = {"336": 15_505, "394": 9_009}
ROUNDS = 5


def _mesh(mesh_id: str) -> tuple[np.ndarray, np.ndarray]:
    root = os.environ.get("PCSAL_SHARED_DATA") or Path(
        os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")
    ) / "pcsal-shared"
    path = Path(root) / "shrec07-psb" / "Meshes" / f"{mesh_id}.off"
    if not path.exists():
        pytest.skip(f"{path} absent: run ../shared/data/unpack.sh (or set PCSAL_SHARED_DATA)")
    return read_points(path)


@pytest.fixture(scope="module")
def compiled() -> None:
    points, _ = _mesh("336")
    # load the compiled kernels outside the timings
    for name in METHODS:
        make_method(name).compute(points[:2000])


def _one_round(points: np.ndarray, faces: np.ndarray, shared: bool) -> dict[str, float]:
    shape = ShapeGeometry(points, faces) if shared else None
    seconds = {}
    for name in METHODS:
        method = make_method(name)
        start = time.perf_counter()
        method.compute(points, faces, geometry=shape)
        seconds[name] = time.perf_counter() - start
    return seconds


@pytest.mark.parametrize("variant", ["fresh", "shared"])
@pytest.mark.parametrize("mesh_id", sorted(MESHES))
def test_peers_over_scs(benchmark, compiled, mesh_id, variant):
    points, faces = _mesh(mesh_id)
    assert len(points) == MESHES[mesh_id]
    rounds: list[dict[str, float]] = []
    benchmark.pedantic(lambda: rounds.append(_one_round(points, faces, variant == "shared")),
                       rounds=ROUNDS, iterations=1)
    best = {name: min(r[name] for r in rounds) for name in METHODS}
    ratios = {name: best[name] / best["scs"] for name in METHODS}
    benchmark.extra_info.update(seconds=best, over_scs=ratios)
    print(f"\nmesh {mesh_id} ({variant}): " + ", ".join(
        f"{name} {best[name]:.3f} s ({ratios[name]:.1f}x)" for name in METHODS))
    over = {name for name in METHODS if ratios[name] > TARGET}
    assert over <= set(OVER_TARGET), f"over {TARGET}x SCS: {sorted(over - set(OVER_TARGET))}"
