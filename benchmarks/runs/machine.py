"""The machine a run's numbers come from: what can move a score by round-off.

Two computers give the same maps only up to round-off: numpy dispatches its
``exp``, ``log``, ``sin``... to kernels by CPU (AVX-512 SVML, AVX2, SSE), the
BLAS library picks its kernels by CPU core, numba compiles for the host CPU,
and each library's version can change its arithmetic. :func:`machine`
records all of it in a run's manifest; :func:`numerical_differences` says, in
words, where two runs' machines differ, so that ``pcsal compare`` can tell a
user why two runs differ in the last digits without refusing to compare them.
"""

from __future__ import annotations

import os
import platform
import sys
from collections.abc import Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

NUMERICAL_LIBRARIES = ("numpy", "scipy", "numba", "scikit-learn")
"""The libraries whose version is part of the numerical configuration."""

NUMERICAL_ENVIRONMENT = ("NPY_DISABLE_CPU_FEATURES", "NPY_ENABLE_CPU_FEATURES", "NUMBA_CPU_NAME",
                         "NUMBA_CPU_FEATURES", "OPENBLAS_CORETYPE", "OPENBLAS_NUM_THREADS",
                         "OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""Environment variables that change which kernels run (recorded when set)."""

_COMPARED = ("cpu", "simd", "blas", "numba_cpu", "libraries", "environment")


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else :func:`platform.processor`)."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        for line in cpuinfo.read_text(errors="replace").splitlines():
            if line.lower().startswith(("model name", "hardware", "cpu model")):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def simd_level() -> dict[str, Any]:
    """numpy's SIMD dispatch: its compiled baseline and the dispatched targets this CPU runs."""
    from numpy._core._multiarray_umath import (
        __cpu_baseline__,
        __cpu_dispatch__,
        __cpu_features__,
    )

    found = [target for target in __cpu_dispatch__ if __cpu_features__.get(target)]
    return {"baseline": list(__cpu_baseline__), "dispatched": found}


def blas_libraries() -> list[dict[str, Any]]:
    """Every BLAS loaded by numpy and scipy: library, version, CPU core (kernels) and threads."""
    import numpy.linalg  # noqa: F401  (loads numpy's BLAS)
    import scipy.linalg  # noqa: F401  (loads scipy's)
    from threadpoolctl import threadpool_info

    keys = ("internal_api", "version", "architecture", "threading_layer", "num_threads")
    found = [{key: info.get(key) for key in keys}
             for info in threadpool_info() if info.get("user_api") == "blas"]
    return sorted(found, key=lambda blas: (str(blas["internal_api"]), str(blas["version"])))


def numba_cpu() -> str:
    """The CPU numba compiles for (``NUMBA_CPU_NAME`` or the host's)."""
    name = os.environ.get("NUMBA_CPU_NAME")
    if name:
        return name
    try:
        import llvmlite.binding as llvm
    except ImportError:
        return "unknown"
    return llvm.get_host_cpu_name()


def installed_versions(names: Sequence[str]) -> dict[str, str | None]:
    """Installed version of each distribution in ``names`` (None when absent)."""
    versions: dict[str, str | None] = {}
    for name in names:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def machine() -> dict[str, Any]:
    """The manifest's ``machine``: host, CPU, numpy SIMD, BLAS, numba target, versions, env."""
    return {
        "hostname": platform.node(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "python": sys.version.split()[0],
        "cpu": cpu_model(),
        "simd": simd_level(),
        "blas": blas_libraries(),
        "numba_cpu": numba_cpu(),
        "libraries": installed_versions(NUMERICAL_LIBRARIES),
        "environment": {name: os.environ[name] for name in NUMERICAL_ENVIRONMENT
                        if os.environ.get(name)},
    }


def _describe(key: str, value: Any) -> str:
    if key == "simd" and isinstance(value, dict):
        return "+".join(value.get("dispatched") or value.get("baseline") or ["none"])
    if key == "blas" and isinstance(value, list):
        return ", ".join(f"{b.get('internal_api')} {b.get('version')} ({b.get('architecture')}, "
                         f"{b.get('num_threads')} threads)" for b in value) or "none"
    if isinstance(value, dict):
        return ", ".join(f"{k} {v}" for k, v in value.items()) or "none"
    return str(value)


def numerical_differences(ours: dict[str, Any] | None, theirs: dict[str, Any] | None
                          ) -> list[str]:
    """Where two machines' numerical configurations differ, one sentence each.

    Parameters
    ----------
    ours, theirs : dict or None
        Two :func:`machine` records (None, or one written before pcsal recorded the
        numerical configuration: said so).

    Returns
    -------
    list of str
        Empty when every recorded part agrees.
    """
    if not ours or not theirs:
        return ["one of the two runs does not record its machine"]
    differences = []
    for key in _COMPARED:
        if key not in ours or key not in theirs:
            differences.append(f"{key}: not recorded by one of the two runs")
        elif ours[key] != theirs[key]:
            differences.append(f"{key}: {_describe(key, ours[key])} vs "
                               f"{_describe(key, theirs[key])}")
    return differences
