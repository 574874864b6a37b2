"""The runner's warm-up: compile the kernels before any model is timed."""

from __future__ import annotations

import json

import numpy as np
import pytest

import benchmarks.runs.warm_up as module
from benchmarks.runs.cache import MapCache
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import parse_spec_list
from tests.support.benchmark_fixtures import (  # noqa: F401
    HeightSaliency,
    TinyDataset,
    instrumented_methods,
)


@pytest.fixture
def fresh(monkeypatch):
    monkeypatch.setattr(module, "_warmed", set())


def test_warm_up_mesh_is_a_closed_bumpy_sphere():
    vertices, faces = module.warm_up_mesh()
    assert vertices.shape == (642, 3) and faces.shape == (1280, 3)
    radii = np.linalg.norm(vertices, axis=1)
    assert radii.std() > 0.05  # not a round sphere


def test_runs_each_own_method_once_per_process(fresh, monkeypatch):
    ran = []
    original = module.make_method

    def recording(name, **params):
        method = original(name, **params)
        ran.append(name)
        return method

    monkeypatch.setattr(module, "make_method", recording)
    specs = parse_spec_list("rs:seed=3,rs,hs")
    assert module.warm_up(specs) >= 0.0
    assert ran == ["rs"]  # once per method, whatever its parameters; hs is not a method
    module.warm_up(parse_spec_list("rs:seed=5"))
    assert ran == ["rs"]  # already warm


@pytest.mark.usefixtures("instrumented_methods")
def test_methods_from_outside_the_package_are_not_run(fresh):
    module.warm_up(parse_spec_list("height"))
    assert HeightSaliency.calls == []


@pytest.mark.usefixtures("instrumented_methods")
def test_runner_records_compile_seconds_and_keeps_them_on_resume(fresh, tmp_path):
    dataset = TinyDataset(n=2)
    specs = parse_spec_list("rs,height")
    run_benchmark(dataset, specs, tmp_path / "run", cache=MapCache(tmp_path / "c"),
                  progress=False)
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert manifest["compile_seconds"] >= 0.0
    first = manifest["compile_seconds"]
    run_benchmark(dataset, specs, tmp_path / "run", cache=MapCache(tmp_path / "c"),
                  progress=False)  # nothing left to compute
    assert json.loads((tmp_path / "run" / "manifest.json").read_text())[
        "compile_seconds"] == first


def test_warm_up_in_workers_compiles_there_not_here(fresh):
    assert module.warm_up_in_workers(parse_spec_list("rs,uniform,hs"), jobs=2) >= 0.0
    assert module._warmed == set()  # the parent ran nothing: the workers did
    assert module.warm_up_in_workers(parse_spec_list("rs"), jobs=1) >= 0.0
    assert module._warmed == {"rs"}  # one job: here, as warm_up


def test_joblib_workers_never_outnumber_the_models():
    from joblib import cpu_count

    from benchmarks.runs.runner import _joblib_workers

    assert _joblib_workers(4, 2) == 2
    assert _joblib_workers(2, 24) == 2
    assert _joblib_workers(-1, 1000) == cpu_count()
    assert _joblib_workers(2, 0) == 1  # nothing to compute: still a valid worker count
