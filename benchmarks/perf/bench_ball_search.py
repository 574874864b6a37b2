"""Speed of the grid ball search (``ball_counts``, ``ball_members``) on one thread and on all.

Both scan blocks of queries in threads (:func:`saliency.geometry.over_row_blocks`);
each case runs with one kernel thread and with numba's thread count, in one
run, and prints the speed-up (``-s``). The cases: the balls of radius 0.03 R
around every vertex of SHREC 2007 mesh 336 (15,505 points), and of radius
0.03 around every point of a noisy unit sphere of 2.5 x 10^5 points (tens of
members a ball). Skips mesh 336 when the shared real data is absent.

Run with::

    .venv/bin/pytest benchmarks/perf/bench_ball_search.py --benchmark-only -p no:cacheprovider -s
"""

from __future__ import annotations

import numpy as np
import pytest

import saliency.geometry._row_blocks as row_blocks_module
from datasets.io import read_points
from datasets.io.storage import shared_data_home
from saliency.geometry import ball_counts, ball_members, bounding_radius, build_grid

_FASTEST: dict[tuple[str, str, int], float] = {}
"""(case, search, threads) -> the fastest round in this run, seconds."""


def _mesh_336() -> tuple[np.ndarray, float]:
    path = shared_data_home() / "shrec07-psb" / "Meshes" / "336.off"
    if not path.exists():
        pytest.skip(f"{path} absent: run ../shared/data/unpack.sh (or set PCSAL_SHARED_DATA)")
    points = read_points(path)[0]
    return points, 0.03 * bounding_radius(points)


def _sphere() -> tuple[np.ndarray, float]:
    rng = np.random.default_rng(0)
    points = rng.normal(size=(250_000, 3))
    points /= np.linalg.norm(points, axis=1, keepdims=True)
    return points + 0.01 * rng.normal(size=points.shape), 0.03


@pytest.mark.parametrize("threads", ["one", "all"])
@pytest.mark.parametrize("search", ["ball_counts", "ball_members"])
@pytest.mark.parametrize("case", ["mesh336", "sphere250k"])
def test_ball_search(benchmark, monkeypatch, case, search, threads):
    points, radius = _mesh_336() if case == "mesh336" else _sphere()
    grid = build_grid(points, radius)
    count = 1 if threads == "one" else row_blocks_module.kernel_threads()
    monkeypatch.setattr(row_blocks_module, "kernel_threads", lambda: count)
    run = {"ball_counts": ball_counts, "ball_members": ball_members}[search]
    run(grid, points[:3000], radius)  # compile outside the timing
    result = benchmark.pedantic(run, args=(grid, points, radius), rounds=3, iterations=1)
    sizes = result if search == "ball_counts" else np.diff(result[0])
    assert sizes.shape == (len(points),) and sizes.min() >= 1  # every point is in its own ball
    _FASTEST[case, search, count] = benchmark.stats.stats.min
    benchmark.extra_info["threads"] = count
    if (case, search, 1) in _FASTEST and count > 1:
        speed_up = _FASTEST[case, search, 1] / _FASTEST[case, search, count]
        benchmark.extra_info["speed_up"] = speed_up
        print(f"\n{search} {case}: {speed_up:.2f}x on {count} threads")
