"""The runner on a tiny fixture dataset: rows, cache, resume, failures, file maps, load_run."""

from __future__ import annotations

import importlib.util
import json

import numpy as np
import pandas as pd
import pytest

import metrics
from benchmarks.runs.cache import MapCache
from benchmarks.runs.run_folder import RESULT_COLUMNS, load_run
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import parse_spec_list
from datasets.io import InputError, write_val
from tests.support.benchmark_fixtures import (  # noqa: F401
    HeightSaliency,
    InterruptingSaliency,
    TinyDataset,
    instrumented_methods,
)

pytestmark = pytest.mark.usefixtures("instrumented_methods")


def _run(dataset, methods, run_dir, cache_dir, **options):
    return run_benchmark(dataset, parse_spec_list(methods), run_dir,
                         cache=MapCache(cache_dir), progress=False, **options)


def test_rows_are_tidy_and_equal_scores_computed_directly(tmp_path):
    dataset = TinyDataset(n=3)
    summary = _run(dataset, "height:power=2,rs", tmp_path / "run", tmp_path / "cache", seed=4)
    results = summary.results
    assert list(results.columns) == RESULT_COLUMNS
    assert (results["status"] == "ok").all()
    assert set(results["method"]) == {"height:power=2", "rs"}
    assert set(results["model_id"]) == {"m0", "m1", "m2"}
    # every metric key of metrics.score is a row, for every (model, method)
    model = dataset.load("m1")
    reference = metrics.reference_histogram([dataset.load(i).ground_truth for i in dataset.ids])
    expected_map = HeightSaliency(power=2).compute(model.points)
    expected = metrics.score(expected_map, model.ground_truth, model.positives, reference,
                             participants=model.participants, seed=4)
    rows = results[(results["model_id"] == "m1") & (results["method"] == "height:power=2")]
    assert dict(zip(rows["metric"], rows["value"], strict=True)) == pytest.approx(expected)
    assert json.loads(rows["params"].iloc[0]) == {"power": 2, "offset": 1.0}
    assert (rows["seed"] == 4).all() and (rows["class"] == "beta").all()
    # RS takes the run's seed
    rs_params = json.loads(results.loc[results["method"] == "rs", "params"].iloc[0])
    assert rs_params == {"seed": 4}
    # the reference histogram is recorded
    recorded = np.loadtxt(tmp_path / "run" / "reference_histogram.csv")
    np.testing.assert_allclose(recorded, reference, rtol=1e-9)


def test_results_files_and_manifest(tmp_path):
    dataset = TinyDataset(n=2)
    _run(dataset, "rs", tmp_path / "run", tmp_path / "cache")
    run_dir = tmp_path / "run"
    csv = pd.read_csv(run_dir / "results.csv", dtype={"model_id": str})
    assert len(csv) > 0
    if importlib.util.find_spec("pyarrow") is None:
        assert not (run_dir / "results.parquet").exists()
    else:
        parquet = pd.read_parquet(run_dir / "results.parquet")
        pd.testing.assert_frame_equal(csv[RESULT_COLUMNS[:-1]], parquet[RESULT_COLUMNS[:-1]],
                                      check_dtype=False)
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["dataset"]["checksum"] == dataset.checksum()
    assert manifest["dataset"]["classes"] == ["alpha", "beta"]
    assert manifest["methods"] == [
        {"label": "rs", "kind": "method", "name": "rs", "params": {"seed": 0}}
    ]
    assert manifest["seed"] == 0 and manifest["model_ids"] == ["m0", "m1"]
    assert manifest["finished"] >= manifest["started"]
    assert manifest["dependencies"]["numpy"] == np.__version__
    assert manifest["failures"] == 0


def test_rerun_hits_the_cache_and_a_new_run_reuses_maps(tmp_path):
    dataset = TinyDataset(n=3)
    first = _run(dataset, "height", tmp_path / "a", tmp_path / "cache")
    assert len(HeightSaliency.calls) == 3
    assert not first.results["cached"].any()
    # same folder: every model is already done
    again = _run(dataset, "height", tmp_path / "a", tmp_path / "cache")
    assert (again.computed_models, again.skipped_models) == (0, 3)
    # another run folder (metrics-only rerun): maps come from the cache
    other = _run(dataset, "height", tmp_path / "b", tmp_path / "cache", seed=9)
    assert len(HeightSaliency.calls) == 3
    assert other.results["cached"].all()
    pd.testing.assert_series_equal(
        first.results.loc[first.results["metric"] == "lcc_raw", "value"].reset_index(drop=True),
        other.results.loc[other.results["metric"] == "lcc_raw", "value"].reset_index(drop=True),
    )
    # a parameter change is another key
    _run(dataset, "height:power=3", tmp_path / "c", tmp_path / "cache")
    assert len(HeightSaliency.calls) == 6


def test_interrupted_run_resumes_where_it_stopped(tmp_path, monkeypatch):
    dataset = TinyDataset(n=4, n_points=150)  # model i has 150 + 10 i points
    monkeypatch.setattr(InterruptingSaliency, "interrupt_above", 175)  # stops at m3
    with pytest.raises(KeyboardInterrupt):
        _run(dataset, "height,interrupting", tmp_path / "run", tmp_path / "cache")
    parts = sorted(p.stem for p in (tmp_path / "run" / "parts").glob("*.csv"))
    assert parts == ["m0", "m1", "m2"]
    assert not (tmp_path / "run" / "results.csv").exists()
    calls_before = len(HeightSaliency.calls)
    monkeypatch.setattr(InterruptingSaliency, "interrupt_above", None)
    summary = _run(dataset, "height,interrupting", tmp_path / "run", tmp_path / "cache")
    assert (summary.computed_models, summary.skipped_models) == (1, 3)
    # m3's height map was computed before the interruption hit: it came from the cache
    assert len(HeightSaliency.calls) == calls_before
    assert set(summary.results["model_id"]) == {"m0", "m1", "m2", "m3"}
    assert (summary.results["status"] == "ok").all()


def test_adding_a_method_to_an_existing_run_computes_only_that_method(tmp_path):
    dataset = TinyDataset(n=2)
    _run(dataset, "rs", tmp_path / "run", tmp_path / "cache")
    summary = _run(dataset, "rs,height", tmp_path / "run", tmp_path / "cache")
    assert summary.computed_models == 2 and len(HeightSaliency.calls) == 2
    assert set(summary.results["method"]) == {"rs", "height"}


def test_a_failing_method_is_recorded_and_the_run_goes_on(tmp_path):
    summary = _run(TinyDataset(n=2), "broken,height", tmp_path / "run", tmp_path / "cache")
    failures = summary.failures
    assert list(failures["method"]) == ["broken", "broken"]
    assert failures["error"].str.contains("RuntimeError: deliberate failure").all()
    assert failures["value"].isna().all()
    ok = summary.results[summary.results["method"] == "height"]
    assert (ok["status"] == "ok").all() and len(ok) > 0
    assert "2 failure(s)" in summary.describe()
    assert "deliberate failure" in summary.describe()


def test_file_method_scores_precomputed_maps(tmp_path):
    dataset = TinyDataset(n=2)
    maps = tmp_path / "maps"
    for model_id in dataset.ids:
        model = dataset.load(model_id)
        write_val(maps / f"{model_id}.val", HeightSaliency().compute(model.points))
    summary = _run(dataset, f"height,file:H={maps}", tmp_path / "run", tmp_path / "cache")
    table = summary.results.pivot_table(index=["model_id", "metric"], columns="method",
                                        values="value")
    np.testing.assert_allclose(table["H"], table["height"], atol=1e-6)


def test_file_method_missing_maps_is_a_clear_error(tmp_path):
    maps = tmp_path / "maps"
    write_val(maps / "m0.val", np.linspace(0, 1, 150))
    with pytest.raises(InputError, match=r"no \.val map for 1 of 2 models: m1"):
        _run(TinyDataset(n=2), f"file:H={maps}", tmp_path / "run", tmp_path / "cache")


def test_hs_needs_participants(tmp_path):
    dataset = TinyDataset(n=2, with_participants=False)
    with pytest.raises(ValueError, match="no participants"):
        _run(dataset, "hs", tmp_path / "run", tmp_path / "cache")


def test_a_run_folder_of_another_dataset_is_refused(tmp_path):
    _run(TinyDataset(n=2), "rs", tmp_path / "run", tmp_path / "cache")
    with pytest.raises(ValueError, match="holds a run of dataset"):
        _run(TinyDataset(n=2, seed=1), "rs", tmp_path / "run", tmp_path / "cache")


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"jobs": 0}, "jobs"),
        ({"backend": "spark"}, "backend"),
        ({"backend": "dask"}, "scheduler"),
        ({"model_ids": ["zz"]}, "unknown id"),
    ],
)
def test_bad_options(tmp_path, options, message):
    with pytest.raises(ValueError, match=message):
        _run(TinyDataset(n=2), "rs", tmp_path / "run", tmp_path / "cache", **options)


def test_load_run_gives_vertex_maps_and_scores(tmp_path):
    dataset = TinyDataset(n=3)
    _run(dataset, "height,rs", tmp_path / "run", tmp_path / "cache", model_ids=["m0", "m2"])
    run = load_run(tmp_path / "run")
    assert run.methods == ["height", "rs"] and run.model_ids == ["m0", "m2"]
    model = dataset.load("m2")
    np.testing.assert_allclose(run.vertex_map("m2", "height"),
                               HeightSaliency().compute(model.points), atol=1e-6)
    assert set(run.vertex_maps("m0")) == {"height", "rs"}
    with pytest.raises(KeyError, match="no map"):
        run.vertex_map("m0", "scs")
    auc = run.scores("auc")
    assert len(auc) == 4 and set(auc.columns) == {"model_id", "class", "method", "value"}
    with pytest.raises(FileNotFoundError, match="not a run folder"):
        load_run(tmp_path)


def test_parallel_jobs_give_the_same_rows(tmp_path):
    dataset = TinyDataset(n=3)
    serial = _run(dataset, "rs", tmp_path / "a", tmp_path / "cache1")
    parallel = _run(dataset, "rs", tmp_path / "b", tmp_path / "cache2", jobs=2)
    columns = ["model_id", "method", "metric", "value"]
    pd.testing.assert_frame_equal(serial.results[columns], parallel.results[columns])


def test_a_dataset_without_ground_truth_gets_maps_but_no_scores(tmp_path, monkeypatch):
    dataset = TinyDataset(n=2)
    monkeypatch.setattr(TinyDataset, "has_ground_truth", property(lambda self: False))
    summary = _run(dataset, "height", tmp_path / "run", tmp_path / "cache")
    assert list(summary.results["status"]) == ["unscored", "unscored"]
    assert "nothing scored" in summary.describe()
    assert not (tmp_path / "run" / "reference_histogram.csv").exists()
    run = load_run(tmp_path / "run")
    np.testing.assert_allclose(run.vertex_map("m1", "height"),
                               HeightSaliency().compute(dataset.load("m1").points), atol=1e-6)
    again = _run(dataset, "height", tmp_path / "run", tmp_path / "cache")
    assert again.computed_models == 0
    with pytest.raises(ValueError, match="no ground truth"):
        _run(dataset, "hs", tmp_path / "run2", tmp_path / "cache")


def test_hs_scores_are_cached_like_maps(tmp_path):
    dataset = TinyDataset(n=2)
    first = _run(dataset, "hs", tmp_path / "a", tmp_path / "cache")
    model = dataset.load("m0")
    reference = metrics.reference_histogram([dataset.load(i).ground_truth for i in dataset.ids])
    expected = metrics.human_one_vs_all(model, model.participants, reference=reference, seed=0)
    rows = first.results[first.results["model_id"] == "m0"]
    assert dict(zip(rows["metric"], rows["value"], strict=True)) == pytest.approx(expected)
    assert not first.results["cached"].any()
    again = _run(dataset, "hs", tmp_path / "b", tmp_path / "cache")
    assert again.results["cached"].all()
    pd.testing.assert_series_equal(first.results["value"], again.results["value"])
    other_seed = _run(dataset, "hs", tmp_path / "c", tmp_path / "cache", seed=1)
    assert not other_seed.results["cached"].any()


def test_resuming_a_folder_made_by_other_code_recomputes_everything(tmp_path):
    dataset = TinyDataset(n=2)
    _run(dataset, "height", tmp_path / "run", tmp_path / "cache")
    manifest_path = tmp_path / "run" / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    assert set(manifest["code_versions"]) == {"saliency", "metrics"}
    manifest["code_versions"]["metrics"] = "older"
    manifest_path.write_text(json.dumps(manifest))
    summary = _run(dataset, "height", tmp_path / "run", tmp_path / "cache")
    assert summary.discarded_stale and summary.computed_models == 2
    assert "discarded and recomputed" in summary.describe()
    assert not _run(dataset, "height", tmp_path / "run", tmp_path / "cache").discarded_stale


def test_resuming_with_another_seed_does_not_mix_seeds(tmp_path):
    dataset = TinyDataset(n=2)
    seed0 = _run(dataset, "rs", tmp_path / "run", tmp_path / "cache", seed=0)
    seed1 = _run(dataset, "rs", tmp_path / "run", tmp_path / "cache", seed=1)
    assert seed1.discarded_stale and seed1.computed_models == 2
    assert set(seed1.results["seed"]) == {1}
    fresh = _run(dataset, "rs", tmp_path / "fresh", tmp_path / "cache", seed=1)
    pd.testing.assert_series_equal(seed1.results["value"], fresh.results["value"])
    assert not seed0.results["value"].equals(seed1.results["value"])
