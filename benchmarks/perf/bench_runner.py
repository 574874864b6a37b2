"""Runner overhead and report building on the synthetic benchmark.

Run: .venv/bin/pytest benchmarks/perf/bench_runner.py --benchmark-only -p no:cacheprovider
"""

from __future__ import annotations

import itertools

import pytest

from benchmarks.reporting.tables import summary_table, table1
from benchmarks.runs.cache import MapCache
from benchmarks.runs.run_folder import load_run
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import parse_spec_list
from datasets import get_dataset

MODELS = ["spiky_sphere_1", "rounded_box_1", "creature_1", "blob_1"]


@pytest.fixture(scope="module")
def dataset():
    return get_dataset("synthetic")


def test_run_rs_on_four_models(benchmark, dataset, tmp_path):
    """Whole-run overhead (checksum, reference histogram, scoring, files) with a trivial method."""
    counter = itertools.count()
    specs = parse_spec_list("rs")

    def run():
        return run_benchmark(dataset, specs, tmp_path / f"run{next(counter)}", model_ids=MODELS,
                             cache=MapCache(enabled=False), progress=False)

    summary = benchmark.pedantic(run, rounds=3, iterations=1)
    assert summary.computed_models == len(MODELS)


def test_cached_scs_rerun_is_metrics_only(benchmark, dataset, tmp_path):
    """A rerun into a new folder: every map from the cache, only the metrics are recomputed."""
    cache = MapCache(tmp_path / "cache")
    specs = parse_spec_list("scs")
    run_benchmark(dataset, specs, tmp_path / "warm", model_ids=MODELS, cache=cache,
                  progress=False)
    counter = itertools.count()

    def rerun():
        return run_benchmark(dataset, specs, tmp_path / f"again{next(counter)}",
                             model_ids=MODELS, cache=cache, progress=False)

    summary = benchmark.pedantic(rerun, rounds=3, iterations=1)
    assert summary.results["cached"].all()


def test_tables_of_a_run(benchmark, dataset, tmp_path):
    run_benchmark(dataset, parse_spec_list("rs,rs:seed=1"), tmp_path / "run", model_ids=MODELS,
                  cache=MapCache(enabled=False), progress=False)
    run = load_run(tmp_path / "run")
    benchmark(lambda: (table1(run), summary_table(run)))
