"""``run_benchmark(metric_names=...)`` / ``pcsal run --metrics``: rows of any metric set."""

from __future__ import annotations

import json

import numpy as np
import pytest

import metrics
from benchmarks.cli import main
from benchmarks.runs.cache import MapCache
from benchmarks.runs.run_folder import DEFAULT_SCORING
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import parse_spec_list
from tests.support.benchmark_fixtures import (  # noqa: F401
    HeightSaliency,
    TinyDataset,
    instrumented_methods,
)

pytestmark = pytest.mark.usefixtures("instrumented_methods")
ALL = ("auc", "nss", "lcc", "cc", "sim", "kld", "ig", "auc_judd", "emd")


def _run(dataset, methods, run_dir, cache_dir, **options):
    return run_benchmark(dataset, parse_spec_list(methods), run_dir,
                         cache=MapCache(cache_dir), progress=False, **options)


def test_default_metrics_are_the_protocols_rows(tmp_path):
    summary = _run(TinyDataset(n=2), "height,hs", tmp_path / "run", tmp_path / "cache")
    height = summary.results[summary.results["method"] == "height"]
    assert set(height["metric"]) == {*metrics.SCORE_KEYS, "nss_per_participant"}
    assert not set(summary.results["metric"]) & set(metrics.DISTRIBUTION_METRICS)
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert manifest["scoring"] == DEFAULT_SCORING


def test_full_metric_set_rows_equal_direct_scores(tmp_path):
    dataset = TinyDataset(n=2)
    summary = _run(dataset, "height,hs", tmp_path / "run", tmp_path / "cache", seed=3,
                   metric_names=ALL)
    results = summary.results
    assert (results["status"] == "ok").all()
    model = dataset.load("m1")
    rows = results[(results["model_id"] == "m1") & (results["method"] == "height")]
    got = dict(zip(rows["metric"], rows["value"], strict=True))
    vertex_map = HeightSaliency().compute(model.points)
    expected = metrics.distribution_scores(
        vertex_map, model.ground_truth, model.positives, model, metrics.DISTRIBUTION_METRICS,
        emd=metrics.emd_support(model, seed=3))
    assert {k: got[k] for k in expected} == pytest.approx(expected)
    assert "auc_raw" in got  # the protocol's keys are all there too
    # HS scores the distribution metrics of the leave-one-out human maps
    human = results[(results["model_id"] == "m1") & (results["method"] == "hs")]
    human_scores = dict(zip(human["metric"], human["value"], strict=True))
    direct = metrics.human_one_vs_all(model, model.participants, seed=3,
                                      reference=np.loadtxt(tmp_path / "run"
                                                           / "reference_histogram.csv"),
                                      distribution=metrics.DISTRIBUTION_METRICS,
                                      emd=metrics.emd_support(model, seed=3))
    for name in metrics.DISTRIBUTION_METRICS:
        assert human_scores[name] == pytest.approx(direct[name])
    assert human_scores["cc"] > 0  # one participant predicts the others better than chance


def test_other_metrics_rescore_a_resumed_run_and_uniform_differs(tmp_path):
    dataset = TinyDataset(n=2)
    _run(dataset, "height", tmp_path / "run", tmp_path / "cache")
    area = _run(dataset, "height", tmp_path / "run", tmp_path / "cache",
                metric_names=("cc", "sim"))
    assert area.discarded_stale and set(area.results["metric"]) == {"cc", "sim"}
    uniform = _run(dataset, "height", tmp_path / "run", tmp_path / "cache",
                   metric_names=("cc", "sim"), weighting="uniform")
    assert uniform.discarded_stale
    assert not np.allclose(area.results["value"], uniform.results["value"])
    with pytest.raises(ValueError, match="unknown metric"):
        _run(dataset, "height", tmp_path / "run2", tmp_path / "cache", metric_names=("cs",))


def test_cli_run_metrics(tmp_path, capsys):
    runs = tmp_path / "runs"
    code = main(["run", "--dataset", "synthetic", "--models", "spiky_sphere_1,blob_1",
                 "--methods", "rs",
                 "--metrics", "auc,cc,kld", "--weighting", "uniform", "--runs-dir", str(runs),
                 "--name", "r", "--no-history", "--quiet", "--cache-dir", str(tmp_path / "c")])
    assert code == 0
    manifest = json.loads((runs / "r" / "manifest.json").read_text())
    assert manifest["scoring"] == {"metrics": ["auc", "cc", "kld"], "weighting": "uniform"}
    assert main(["run", "--dataset", "synthetic", "--models", "spiky_sphere_1,blob_1",
                 "--methods", "rs",
                 "--metrics", "auc,bogus", "--runs-dir", str(runs), "--no-history"]) == 2
    assert "unknown metric(s) bogus" in capsys.readouterr().err


def test_gold_standard_spec_rows(tmp_path):
    dataset = TinyDataset(n=2, n_participants=4)
    summary = _run(dataset, "hs,gold", tmp_path / "run", tmp_path / "cache",
                   metric_names=("auc", "ig", "auc_judd"))
    results = summary.results
    assert set(results["method"]) == {"hs", "gold"} and (results["status"] == "ok").all()
    model = dataset.load("m0")
    reference = np.loadtxt(tmp_path / "run" / "reference_histogram.csv")
    direct = metrics.human_one_vs_all(model, model.participants, reference=reference,
                                      distribution=("ig", "auc_judd"), predictor="others")
    gold = results[(results["model_id"] == "m0") & (results["method"] == "gold")]
    got = dict(zip(gold["metric"], gold["value"], strict=True))
    assert {k: got[k] for k in direct} == pytest.approx(direct)
    hs = results[(results["model_id"] == "m0") & (results["method"] == "hs")]
    assert dict(zip(hs["metric"], hs["value"], strict=True))["ig"] != pytest.approx(got["ig"])
