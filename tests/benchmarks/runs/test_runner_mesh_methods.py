"""tao, liu and wu through the runner: shared geometry, the map cache and the Dask backend."""

from __future__ import annotations

import pandas as pd
import pytest

from benchmarks.runs.cache import MapCache
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import parse_spec_list
from tests.support.benchmark_fixtures import TinyDataset, counting

COLUMNS = ["model_id", "method", "metric", "value"]


def test_cached_and_dask_runs_match_the_serial_run(tmp_path):
    distributed = pytest.importorskip("distributed")
    dataset = TinyDataset(n=2, n_points=300)
    specs = parse_spec_list("tao,liu,wu")
    serial = run_benchmark(dataset, specs, tmp_path / "serial", cache=MapCache(tmp_path / "c1"),
                           progress=False)
    assert serial.computed_models == 2 and (serial.results["status"] == "ok").all()
    cached = run_benchmark(dataset, specs, tmp_path / "again", cache=MapCache(tmp_path / "c1"),
                           progress=False)
    assert cached.results["cached"].all()
    pd.testing.assert_frame_equal(serial.results[COLUMNS], cached.results[COLUMNS])
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        dask = run_benchmark(dataset, specs, tmp_path / "dask", cache=MapCache(tmp_path / "c2"),
                             progress=False, backend="dask", scheduler=cluster.scheduler_address)
    pd.testing.assert_frame_equal(serial.results[COLUMNS], dask.results[COLUMNS])
    assert len(list((tmp_path / "c2").rglob("*.npz"))) == 6  # 2 models x 3 methods


def test_the_runner_segments_and_describes_each_model_once(tmp_path, monkeypatch):
    segmentations = counting(monkeypatch, "over_segment")
    descriptions = counting(monkeypatch, "zernike_descriptors")
    run_benchmark(TinyDataset(n=2, n_points=300), parse_spec_list("tao,liu,wu"), tmp_path / "run",
                  cache=MapCache(enabled=False), progress=False)
    # per model: tao and liu share the patches; all three share the descriptors at 0.05 R
    assert len(segmentations) == 2 and len(descriptions) == 2
