"""Peak memory of every method that runs on a bare cloud, at 10^6 points (issue 22: <= 2 GB).

Every registered method that does not need faces (:data:`BARE_CLOUD_METHODS`,
from the registry, so a new method is covered) runs in a fresh process
(``ru_maxrss`` is a process's high-water mark) on the synthetic dense cloud
of the SCS readings study (:func:`datasets.synthetic.bumpy_sphere_cloud`),
after a warm-up on its first 2,000 points (the compiled kernels load outside
the figure). The figure includes the interpreter, the libraries and the 10^6
points themselves, as a user's process would. A method fails when its peak
exceeds :data:`PEAK_MEMORY_LIMIT`.

**[choice]** 2 GB read as 2 x 10^9 bytes (1.86 GiB), the stricter reading.
The probe's address space is capped at :data:`ADDRESS_SPACE_CAP` so that a
method far over the limit fails with a ``MemoryError`` instead of taking a
shared machine's memory, and it is stopped after :data:`TIMEOUT_SECONDS`.

Measured figures are in `docs/PERFORMANCE.md` ("Peak memory at 10^6 points"). Tao, Liu
and Wu scale with the square of the cloud (balls of a fixed fraction of R):
Tao took 1,697 s at 10^6 points (1.30 GiB) and Wu 2,591 s (1.07 GiB) under a
load of 6-10, within :data:`TIMEOUT_SECONDS` but not by much; Liu (Tao's
pipeline without the area estimate) 417 s (1.16 GiB) on a quieter machine, after
the threaded ball scans and the one-copy Zernike balls.

Run with::

    .venv/bin/pytest benchmarks/perf/bench_memory.py --benchmark-only -p no:cacheprovider -s
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from saliency.registry import METHODS

PEAK_MEMORY_LIMIT = 2 * 10**9  # bytes
N_POINTS = 1_000_000
ADDRESS_SPACE_CAP = 8 * 2**30
"""Virtual memory the probe may map (numba and BLAS threads reserve far more than they touch)."""
TIMEOUT_SECONDS = 3600
BARE_CLOUD_METHODS = tuple(sorted(name for name, cls in METHODS.items() if not cls.needs_faces))
"""The registered methods that do not need faces."""

_PROBE = """
import json, resource, time
resource.setrlimit(resource.RLIMIT_AS, ({cap}, {cap}))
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
    """Seconds and peak resident bytes of ``name`` on ``n_points`` points, in a fresh process.

    Raises
    ------
    RuntimeError
        The probe failed (its error output, e.g. a ``MemoryError`` at the cap) or timed out.
    """
    code = _PROBE.format(name=name, n_points=n_points, cap=ADDRESS_SPACE_CAP)
    try:
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              timeout=TIMEOUT_SECONDS)
    except subprocess.TimeoutExpired:
        raise RuntimeError(f"{name}: not done in {TIMEOUT_SECONDS} s on {n_points} points"
                           ) from None
    if done.returncode != 0:
        raise RuntimeError(f"{name} on {n_points} points failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.slow
@pytest.mark.parametrize("name", BARE_CLOUD_METHODS)
def test_peak_memory_1e6(benchmark, name):
    result = benchmark.pedantic(peak_memory, args=(name,), rounds=1, iterations=1)
    benchmark.extra_info.update(result)
    print(f"\n{name} {N_POINTS} points: {result['seconds']:.1f} s, "
          f"peak RSS {result['peak_bytes'] / 2**30:.2f} GiB")
    assert result["peak_bytes"] <= PEAK_MEMORY_LIMIT, (
        f"{name}: {result['peak_bytes'] / 1e9:.2f} GB at {N_POINTS} points, over 2 GB")


def test_every_bare_cloud_method_is_measured():
    """The seed's methods and the baselines are among the measured ones; the mesh methods not."""
    assert {"scs", "rs", "cs", "ps", "ls", "pw", "tao", "liu", "wu", "leifman",
            "uniform"} <= set(BARE_CLOUD_METHODS)
    assert not {"ss", "lee"} & set(BARE_CLOUD_METHODS)
