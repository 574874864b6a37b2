"""Every fixture of computed numbers holds under a second numerical configuration.

A committed fixture (saved maps, the regression baseline, the shipped synthetic
benchmark) is written on one machine; a user's CPU runs other kernels. So the
``cpu_sensitive`` tests run again here, in a subprocess, with

* numpy's SIMD dispatch switched off down to its compiled baseline
  (``NPY_DISABLE_CPU_FEATURES``: every dispatched target this CPU has; on an
  AVX-512 machine ``exp``, ``log``, ``power`` then differ in the last bit on
  ~1-80 % of the values, as on an AVX2 laptop),
* numba compiled for a generic x86-64/ARM CPU (``NUMBA_CPU_NAME=generic``: no
  FMA, no AVX, other instruction selection),
* one BLAS thread (``OPENBLAS_NUM_THREADS=1``, ``OMP_NUM_THREADS=1``),

and must pass: a tolerance that holds only on the CPU that wrote the fixture
fails on the developer's own machine, not on the user's.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from tests.support.paths import REPO

SECOND_CONFIGURATION = "PCSAL_SECOND_NUMERICAL_CONFIGURATION"
"""Set in the subprocess (so that this test does not run itself there)."""


def second_configuration() -> dict[str, str]:
    """The environment of the second configuration, on top of this process's."""
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    dispatched = [target for target in __cpu_dispatch__ if __cpu_features__.get(target)]
    return {SECOND_CONFIGURATION: "1", "NPY_DISABLE_CPU_FEATURES": " ".join(dispatched),
            "NUMBA_CPU_NAME": "generic", "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}


def test_the_second_configuration_runs_other_kernels():
    """numpy in the subprocess dispatches no SIMD target beyond its baseline."""
    code = ("from numpy._core._multiarray_umath import __cpu_dispatch__ as d, "
            "__cpu_features__ as f; print([t for t in d if f.get(t)])")
    out = subprocess.run([sys.executable, "-c", code], env={**os.environ,
                                                             **second_configuration()},
                         capture_output=True, text=True, check=True, timeout=60).stdout
    assert out.strip() == "[]"


@pytest.mark.skipif(bool(os.environ.get(SECOND_CONFIGURATION)), reason="already in it")
def test_cpu_sensitive_fixtures_hold_under_a_second_configuration():
    # numba keys its cached kernels by target CPU too: the generic ones sit beside the host's
    env = {**os.environ, **second_configuration()}
    command = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-m",
               "cpu_sensitive", "tests"]
    done = subprocess.run(command, cwd=REPO, env=env, capture_output=True, text=True,
                          timeout=1500)
    tail = "\n".join(done.stdout.splitlines()[-30:])
    assert done.returncode == 0, f"under {second_configuration()}:\n{tail}\n{done.stderr[-2000:]}"
    assert " passed" in tail
