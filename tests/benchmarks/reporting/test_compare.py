"""Baselines and compare: passing, regressions, missing models/methods, other datasets."""

from __future__ import annotations

import json

import pytest

from benchmarks.cli import main
from benchmarks.reporting.compare import compare_run, make_baseline, read_baseline, write_baseline
from benchmarks.runs.cache import MapCache
from benchmarks.runs.run_folder import load_run
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import parse_spec_list
from datasets.io import InputError
from tests.support.benchmark_fixtures import TinyDataset, instrumented_methods  # noqa: F401

pytestmark = pytest.mark.usefixtures("instrumented_methods")


def _run(tmp_path, name, methods="height,rs", dataset=None, **options):
    run_benchmark(dataset or TinyDataset(n=4), parse_spec_list(methods), tmp_path / name,
                  cache=MapCache(tmp_path / "cache"), progress=False, **options)
    return load_run(tmp_path / name)


@pytest.fixture
def baseline(tmp_path):
    run = _run(tmp_path, "base")
    return write_baseline(make_baseline(run), tmp_path / "baseline.json")


def test_baseline_holds_per_model_scores_and_means(tmp_path, baseline):
    data = read_baseline(baseline)
    run = load_run(tmp_path / "base")
    auc = run.scores("auc")
    height = auc[auc["method"] == "height"].set_index("model_id")["value"]
    assert data["methods"]["height"]["models"]["auc"] == pytest.approx(height.to_dict())
    assert data["methods"]["height"]["means"]["auc"] == pytest.approx(height.mean())
    assert data["dataset"]["checksum"] == TinyDataset(n=4).checksum()


def test_identical_rerun_passes(tmp_path, baseline):
    comparison = compare_run(_run(tmp_path, "again"), read_baseline(baseline))
    assert comparison.passed, comparison.problems
    assert set(comparison.table["status"]) == {"same"}
    assert comparison.table["delta"].abs().max() == 0
    assert comparison.machine_differences == []  # same machine, same configuration


def _shifted(data, method, metric, by):
    data["methods"][method]["models"][metric] = {
        k: v + by for k, v in data["methods"][method]["models"][metric].items()}
    return data


def test_round_off_is_same_a_small_change_is_ok_and_the_thresholds_stay_apart(tmp_path,
                                                                              baseline):
    run = _run(tmp_path, "again")
    data = _shifted(read_baseline(baseline), "height", "auc", 4e-7)  # another machine's round-off
    table = compare_run(run, data).table.set_index(["method", "metric"])
    assert table.loc[("height", "auc"), "status"] == "same"
    data = _shifted(read_baseline(baseline), "height", "auc", -0.006)
    assert compare_run(run, data).table.set_index(["method", "metric"]).loc[
        ("height", "auc"), "status"] == "better"
    data = _shifted(read_baseline(baseline), "height", "auc", 2e-3)  # moved, within 0.005
    comparison = compare_run(run, data)
    assert comparison.passed
    assert comparison.table.set_index(["method", "metric"]).loc[("height", "auc"),
                                                                "status"] == "ok"
    assert compare_run(run, data, cross_machine_tolerance=3e-3).table.set_index(
        ["method", "metric"]).loc[("height", "auc"), "status"] == "same"
    with pytest.raises(ValueError, match="cross-machine tolerance: expected a number in"):
        compare_run(run, data, tolerance=0.001, cross_machine_tolerance=0.01)


def test_another_machine_is_named_and_still_compared(tmp_path, baseline, capsys):
    data = read_baseline(baseline)
    assert data["machine"]["simd"]["dispatched"] == load_run(
        tmp_path / "base").manifest["machine"]["simd"]["dispatched"]
    data["machine"] = {**data["machine"], "cpu": "Some Other CPU",
                       "simd": {"baseline": ["X86_V2"], "dispatched": ["X86_V3"]},
                       "libraries": {**data["machine"]["libraries"], "numpy": "2.9.0"}}
    comparison = compare_run(_run(tmp_path, "again"), data)
    assert comparison.passed
    assert [d.split(":")[0] for d in comparison.machine_differences] == ["cpu", "simd",
                                                                         "libraries"]
    assert "vs X86_V3" in comparison.machine_differences[1]
    assert "numpy 2.9.0" in comparison.machine_differences[2]
    other = tmp_path / "other-machine.json"
    other.write_text(json.dumps(data))
    assert main(["compare", str(tmp_path / "again"), "--baseline", str(other)]) == 0
    out = capsys.readouterr().out
    assert "come from different machines" in out and "cpu: " in out
    old = {key: value for key, value in data.items() if key != "machine"}
    assert compare_run(_run(tmp_path, "third"), old).machine_differences == [
        "one of the two runs does not record its machine"]


def test_a_drop_beyond_the_tolerance_fails(tmp_path, baseline):
    data = read_baseline(baseline)
    data["methods"]["height"]["models"]["auc"] = {
        k: v + 0.01 for k, v in data["methods"]["height"]["models"]["auc"].items()
    }
    run = _run(tmp_path, "again")
    comparison = compare_run(run, data, tolerance=0.005)
    assert not comparison.passed
    worse = comparison.table[comparison.table["status"] == "WORSE"]
    assert list(zip(worse["method"], worse["metric"], strict=True)) == [("height", "auc")]
    assert worse["delta"].iloc[0] == pytest.approx(-0.01)
    assert compare_run(run, data, tolerance=0.02).passed


def test_missing_methods_and_models_fail_unless_subset(tmp_path, baseline):
    data = read_baseline(baseline)
    partial = _run(tmp_path, "partial", methods="height", model_ids=["m0", "m1"])
    comparison = compare_run(partial, data)
    assert not comparison.passed
    assert "rs: in the baseline but not in run partial" in comparison.problems
    assert any("height / auc: 2 of the baseline's models" in p for p in comparison.problems)
    assert compare_run(partial, data, subset=True).passed


def test_another_dataset_fails(tmp_path, baseline):
    other = _run(tmp_path, "other", dataset=TinyDataset(n=4, seed=3))
    comparison = compare_run(other, read_baseline(baseline))
    assert any("different dataset" in p for p in comparison.problems)


def test_read_baseline_errors(tmp_path):
    with pytest.raises(InputError, match="no such baseline"):
        read_baseline(tmp_path / "absent.json")
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(InputError, match="not a JSON file"):
        read_baseline(tmp_path / "bad.json")
    (tmp_path / "other.json").write_text(json.dumps({"format": "x"}))
    with pytest.raises(InputError, match="not a pcsal baseline"):
        read_baseline(tmp_path / "other.json")


def test_read_baseline_rejects_a_truncated_baseline(tmp_path, baseline):
    good = json.loads(baseline.read_text())
    for broken, message in [
        ({k: v for k, v in good.items() if k != "dataset"}, "no dataset name and checksum"),
        ({**good, "methods": {"scs": {"means": {}}}}, "no per-model scores"),
    ]:
        path = tmp_path / "broken.json"
        path.write_text(json.dumps(broken))
        with pytest.raises(InputError, match=message) as info:
            read_baseline(path)
        assert "broken.json" in str(info.value)


def test_cli_compare_and_baseline_exit_codes(tmp_path, baseline, capsys):
    _run(tmp_path, "again")
    runs = ["--runs-dir", str(tmp_path)]
    assert main(["compare", "again", "--baseline", str(baseline), *runs]) == 0
    assert "compare: OK" in capsys.readouterr().out
    data = read_baseline(baseline)
    data["methods"]["rs"]["models"]["nss"]["m0"] += 1.0
    write_baseline(data, tmp_path / "higher.json")
    assert main(["compare", "again", "--baseline", str(tmp_path / "higher.json"), *runs]) == 1
    assert "rs / nss" in capsys.readouterr().err
    out = tmp_path / "written.json"
    assert main(["baseline", "again", "--out", str(out), *runs]) == 0
    assert read_baseline(out)["methods"].keys() == {"height", "rs"}
    assert main(["compare", "nosuch", "--baseline", str(baseline), *runs]) == 2
    assert "no such run" in capsys.readouterr().err


def test_lower_is_better_metrics_are_worse_when_they_rise(tmp_path):
    run = _run(tmp_path, "dist", methods="height", metric_names=("auc", "kld", "cc"))
    data = make_baseline(run, metrics=("kld", "cc"))
    assert compare_run(run, data).passed
    for metric, shift, status in (("kld", -0.01, "WORSE"), ("kld", 0.01, "better"),
                                  ("cc", 0.01, "WORSE"), ("cc", -0.01, "better")):
        shifted = json.loads(json.dumps(data))
        per_model = shifted["methods"]["height"]["models"][metric]
        shifted["methods"]["height"]["models"][metric] = {k: v + shift
                                                          for k, v in per_model.items()}
        comparison = compare_run(run, shifted, tolerance=0.005)
        row = comparison.table[comparison.table["metric"] == metric]
        assert row["status"].iloc[0] == status, (metric, shift)
        assert comparison.passed == (status == "better")
        if status == "WORSE" and metric == "kld":
            assert "rose 0.0100" in comparison.problems[0]
