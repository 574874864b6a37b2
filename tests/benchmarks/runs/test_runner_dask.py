"""The Dask backend on an in-process LocalCluster gives the joblib backend's rows."""

from __future__ import annotations

import pandas as pd
import pytest

from benchmarks.runs.cache import MapCache
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import parse_spec_list
from tests.support.benchmark_fixtures import TinyDataset

distributed = pytest.importorskip("distributed")


def test_dask_local_cluster_matches_the_serial_run(tmp_path):
    dataset = TinyDataset(n=3)
    specs = parse_spec_list("rs:seed=2")
    serial = run_benchmark(dataset, specs, tmp_path / "serial", cache=MapCache(tmp_path / "c1"),
                           progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        summary = run_benchmark(dataset, specs, tmp_path / "dask",
                                cache=MapCache(tmp_path / "c2"), progress=False,
                                backend="dask", scheduler=cluster.scheduler_address)
    columns = ["model_id", "method", "metric", "value"]
    pd.testing.assert_frame_equal(serial.results[columns], summary.results[columns])
    assert summary.computed_models == 3
    assert len(list((tmp_path / "c2").rglob("*.npz"))) == 3  # workers filled the cache
