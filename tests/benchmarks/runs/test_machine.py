"""The machine record of a run's manifest, and how two records are told apart."""

from __future__ import annotations

from importlib import metadata

import numpy as np

from benchmarks.runs.machine import (
    NUMERICAL_LIBRARIES,
    machine,
    numerical_differences,
    simd_level,
)


def test_the_record_names_cpu_simd_blas_numba_and_versions(monkeypatch):
    monkeypatch.setenv("NUMBA_CPU_NAME", "generic")
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "1")
    record = machine()
    assert record["cpu"] and record["cpus"] >= 1
    assert record["simd"] == simd_level()
    assert set(record["simd"]["dispatched"]) <= set(np._core._multiarray_umath.__cpu_dispatch__)
    assert record["blas"] and all(b["internal_api"] and b["version"] for b in record["blas"])
    assert record["numba_cpu"] == "generic"
    assert list(record["libraries"]) == list(NUMERICAL_LIBRARIES)
    assert record["libraries"]["numpy"] == np.__version__
    assert record["libraries"]["scikit-learn"] == metadata.version("scikit-learn")
    assert record["environment"]["NUMBA_CPU_NAME"] == "generic"
    assert record["environment"]["OPENBLAS_NUM_THREADS"] == "1"


def test_differences_are_said_part_by_part():
    ours = machine()
    assert numerical_differences(ours, dict(ours)) == []
    other = {**ours, "hostname": "elsewhere", "simd": {"baseline": ["X86_V2"], "dispatched": []},
             "numba_cpu": ours["numba_cpu"] + "-other"}
    simd = "+".join(ours["simd"]["dispatched"]) or "+".join(ours["simd"]["baseline"])
    assert numerical_differences(ours, other) == [  # the host name alone is no difference
        f"simd: {simd} vs X86_V2", f"numba_cpu: {ours['numba_cpu']} vs {ours['numba_cpu']}-other"]
    old = {key: ours[key] for key in ("hostname", "platform", "processor", "cpus", "python")}
    assert numerical_differences(ours, old)[0] == "cpu: not recorded by one of the two runs"
    assert numerical_differences(None, ours) == ["one of the two runs does not record its machine"]
