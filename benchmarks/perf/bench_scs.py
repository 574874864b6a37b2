"""Speed (and memory) of SCS, the paper's method.

Targets on this 2-core machine, single process (its row-wise kernels in
``NUMBA_NUM_THREADS`` threads, every CPU by default: set
``NUMBA_NUM_THREADS=1`` for one core): SHREC 2007 mesh 336 (15,505
vertices) in <= 0.3 s (the paper reports 81.7 s); 10^6 points in <= 60 s with
peak memory <= 4 GB; the default batched solver >= 10x faster end to end than
the SPAMS per-neighbourhood backend on mesh 336; the defaults chosen by the
readings study (``reports/scs_readings``) at most 1.5x the first-build
reading (:data:`benchmarks.studies.scs_readings.FIRST_BUILD`) on mesh 336 and on
10^6 points, both timed in the same benchmark. Mesh 336 tests skip when the
shared real data is absent.

Run with::

    .venv/bin/pytest benchmarks/perf/bench_scs.py --benchmark-only -p no:cacheprovider -s
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from benchmarks.studies.scs_readings import FIRST_BUILD
from datasets.io import read_points
from datasets.io.storage import shared_data_home
from datasets.synthetic import bumpy_sphere_cloud as synthetic_cloud
from saliency.scs import SparseCodingSaliency

PEAK_MEMORY_LIMIT = 4 * 2**30  # bytes
DEFAULT_OVER_FIRST_BUILD = 1.5  # the new defaults may cost this much more


def _mesh_path() -> Path:
    root = shared_data_home()
    return Path(root) / "shrec07-psb" / "Meshes" / "336.off"


@pytest.fixture(scope="module")
def mesh_336() -> np.ndarray:
    path = _mesh_path()
    if not path.exists():
        pytest.skip(f"{path} absent: run ../shared/data/unpack.sh (or set PCSAL_SHARED_DATA)")
    vertices, _ = read_points(path)
    SparseCodingSaliency().compute(vertices[:2000])  # load the compiled kernels
    return vertices


def test_scs_mesh_336(benchmark, mesh_336):
    method = SparseCodingSaliency()
    saliency = benchmark(method.compute, mesh_336)
    assert saliency.shape == (15_505,)


def test_scs_default_vs_spams_mesh_336(benchmark, mesh_336):
    """End-to-end SPAMS per-neighbourhood backend, and its ratio to the default."""
    pytest.importorskip("spams")
    spams_method = SparseCodingSaliency(solver="spams")
    default_times: list[float] = []

    def time_default_between_rounds() -> None:
        # interleaved with the SPAMS rounds, so that both see the same machine load
        default_times.extend(_seconds(SparseCodingSaliency().compute, mesh_336) for _ in range(3))

    spams_map = benchmark.pedantic(
        spams_method.compute, args=(mesh_336,), setup=time_default_between_rounds, rounds=4
    )
    spams_seconds = benchmark.stats.stats.min
    default_seconds = min(default_times)
    ratio = spams_seconds / default_seconds
    benchmark.extra_info.update(default_seconds=default_seconds, spams_over_default=ratio)
    print(f"\nSCS mesh 336: default {default_seconds:.3f} s, SPAMS {spams_seconds:.3f} s, "
          f"ratio {ratio:.1f}x")
    # (the maps agree to r > 0.9999 on the first build; with unit atoms SPAMS stops short on
    # a few problems: tests/saliency/scs/test_estimator.py::test_real_mesh_all_solvers_agree)
    assert spams_map.shape == (15_505,)
    assert ratio >= 10


def _default_over_first_build(benchmark, points: np.ndarray, rounds: int) -> float:
    """Time the defaults (the benchmark) and the first build (between rounds); the ratio."""
    first_build_times: list[float] = []

    def time_first_build_between_rounds() -> None:
        # interleaved, so that both see the same machine load
        first_build_times.append(_seconds(SparseCodingSaliency(**FIRST_BUILD).compute, points))

    benchmark.pedantic(SparseCodingSaliency().compute, args=(points,),
                       setup=time_first_build_between_rounds, rounds=rounds)
    default_seconds = benchmark.stats.stats.min
    first_build_seconds = min(first_build_times)
    ratio = default_seconds / first_build_seconds
    benchmark.extra_info.update(first_build_seconds=first_build_seconds,
                                default_over_first_build=ratio)
    print(f"\nSCS {len(points)} points: defaults {default_seconds:.3f} s, first build "
          f"{first_build_seconds:.3f} s, ratio {ratio:.2f}x")
    return ratio


def test_scs_default_vs_first_build_mesh_336(benchmark, mesh_336):
    SparseCodingSaliency(**FIRST_BUILD).compute(mesh_336[:2000])
    assert _default_over_first_build(benchmark, mesh_336, rounds=5) <= DEFAULT_OVER_FIRST_BUILD


def test_scs_default_vs_first_build_1e6(benchmark):
    points = synthetic_cloud(1_000_000)
    SparseCodingSaliency(**FIRST_BUILD).compute(points[:2000])
    SparseCodingSaliency().compute(points[:2000])
    assert _default_over_first_build(benchmark, points, rounds=1) <= DEFAULT_OVER_FIRST_BUILD


def test_scs_synthetic_1e5(benchmark):
    points = synthetic_cloud(100_000)
    SparseCodingSaliency().compute(points[:2000])
    saliency = benchmark.pedantic(SparseCodingSaliency().compute, args=(points,), rounds=3)
    assert saliency.shape == (100_000,)


def test_scs_synthetic_1e6(benchmark):
    points = synthetic_cloud(1_000_000)
    SparseCodingSaliency().compute(points[:2000])
    saliency = benchmark.pedantic(SparseCodingSaliency().compute, args=(points,), rounds=1)
    assert saliency.shape == (1_000_000,)


_MEMORY_PROBE = """
import json, resource, sys, time
sys.path.insert(0, {bench_dir!r})
from bench_scs import synthetic_cloud
from saliency.scs import SparseCodingSaliency
points = synthetic_cloud(1_000_000)
SparseCodingSaliency().compute(points[:2000])
start = time.perf_counter()
SparseCodingSaliency().compute(points)
seconds = time.perf_counter() - start
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(json.dumps({{"seconds": seconds, "peak_bytes": peak}}))
"""


def test_scs_synthetic_1e6_peak_memory(benchmark):
    """Peak resident memory of a fresh process computing SCS on 10^6 points."""
    code = _MEMORY_PROBE.format(bench_dir=str(Path(__file__).parent))

    def probe() -> dict:
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              check=True)
        return json.loads(done.stdout.strip().splitlines()[-1])

    result = benchmark.pedantic(probe, rounds=1)
    benchmark.extra_info.update(result)
    print(f"\nSCS 1e6 points: {result['seconds']:.1f} s, "
          f"peak RSS {result['peak_bytes'] / 2**30:.2f} GiB")
    assert result["peak_bytes"] <= PEAK_MEMORY_LIMIT


def _seconds(function, *args) -> float:
    start = time.perf_counter()
    function(*args)
    return time.perf_counter() - start
