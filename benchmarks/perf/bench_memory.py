"""Peak memory of every method that runs on a bare cloud, at 10^6 points (issue 22: <= 2 GB).

Each method runs in a fresh process (``ru_maxrss`` is a process's high-water
mark) on the synthetic dense cloud of the SCS readings study
(:func:`datasets.synthetic.bumpy_sphere_cloud`), after a warm-up on
its first 2,000 points (the compiled kernels load outside the figure). The
figure includes the interpreter, the libraries and the 10^6 points
themselves, as a user's process would.

Run with::

    .venv/bin/pytest benchmarks/perf/bench_memory.py --benchmark-only -p no:cacheprovider -s
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

PEAK_MEMORY_LIMIT = 2 * 2**30  # bytes
N_POINTS = 1_000_000
BARE_CLOUD_METHODS = ("scs", "rs", "cs", "ps", "ls", "pw")
"""The registered methods that do not need faces."""

_PROBE = """
import json, resource, time
from datasets.synthetic import bumpy_sphere_cloud
from saliency import make_method
points = bumpy_sphere_cloud({n_points})
make_method({name!r}).compute(points[:2000])
start = time.perf_counter()
make_method({name!r}).compute(points)
seconds = time.perf_counter() - start
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(json.dumps({{"seconds": seconds, "peak_bytes": peak}}))
"""


def peak_memory(name: str, n_points: int = N_POINTS) -> dict[str, float]:
    """Seconds and peak resident bytes of ``name`` on ``n_points`` points, in a fresh process."""
    code = _PROBE.format(name=name, n_points=n_points)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.slow
@pytest.mark.parametrize("name", BARE_CLOUD_METHODS)
def test_peak_memory_1e6(benchmark, name):
    result = benchmark.pedantic(peak_memory, args=(name,), rounds=1, iterations=1)
    benchmark.extra_info.update(result)
    print(f"\n{name} {N_POINTS} points: {result['seconds']:.1f} s, "
          f"peak RSS {result['peak_bytes'] / 2**30:.2f} GiB")
    assert result["peak_bytes"] <= PEAK_MEMORY_LIMIT
