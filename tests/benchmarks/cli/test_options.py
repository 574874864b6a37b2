"""The options the commands share: every dataset kind named in their help, and every option,
metric, optional dependency and output checked before the first map is computed."""

from __future__ import annotations

import pytest

from benchmarks.cli import build_parser, main
from datasets.registry import DATASET_KINDS


@pytest.mark.parametrize("command", ["run", "sweep", "reproduce", "robustness"])
def test_dataset_help_names_every_dataset_kind(command, capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args([command, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    dataset_help = text.split("--dataset SPEC", 2)[-1]
    for kind in DATASET_KINDS:
        assert kind in dataset_help, f"{command} --dataset help omits {kind!r}"


# ----------------------------------------------------------------------------- fail fast


MODELS = "spiky_sphere_1,blob_2"


@pytest.fixture
def no_work(tmp_path, monkeypatch):
    """Every command's first piece of work raises: a check that passes lets a test fail."""
    from benchmarks.runs import runner

    def started(*args, **kwargs):
        raise AssertionError("work started before the arguments were checked")

    for name in ("compute_reference", "evaluate_model", "warm_up", "warm_up_in_workers"):
        monkeypatch.setattr(runner, name, started)
    monkeypatch.setenv("PCSAL_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("PCSAL_DATA_DIR", str(tmp_path / "data"))
    return tmp_path


def without(monkeypatch, *modules: str) -> None:
    """Make the optional-dependency check see ``modules`` as not installed."""
    from benchmarks.runs import requirements

    installed = requirements.installed
    monkeypatch.setattr(requirements, "installed",
                        lambda module: module not in modules and installed(module))


@pytest.mark.parametrize(("missing", "argv", "hint"), [
    (("ot",), ["run", "--models", MODELS, "--metrics", "auc,emd"], "pip install 'pcsal[emd]'"),
    (("ot",), ["reproduce", "--models", MODELS, "--metrics", "cc,emd"], "pcsal[emd]"),
    (("distributed",), ["run", "--backend", "dask", "--scheduler", "tcp://127.0.0.1:1"],
     "backend dask needs distributed, which is not installed: pip install 'pcsal[dask]'"),
    (("dask", "distributed"), ["sweep", "--lam", "0.5", "--backend", "dask", "--scheduler",
                               "tcp://127.0.0.1:1"], "needs dask, distributed"),
    (("distributed",), ["robustness", "--noise", "0.1", "--backend", "dask", "--scheduler",
                        "tcp://127.0.0.1:1"], "pcsal[dask]"),
    (("spams",), ["run", "--methods", "rs,scs:solver=spams"],
     "method scs:solver=spams: solver=spams needs spams"),
    (("spams",), ["sweep", "--lam", "0.5", "--params", "solver=spams"], "pcsal[spams]"),
], ids=["run-emd", "reproduce-emd", "run-dask", "sweep-dask", "robustness-dask", "run-spams",
        "sweep-spams"])
def test_a_missing_extra_fails_at_argument_time_with_its_install_hint(
        no_work, monkeypatch, capsys, missing, argv, hint):
    without(monkeypatch, *missing)
    assert main([*argv, "--quiet", "--runs-dir", str(no_work / "runs")]) == 2
    assert hint in capsys.readouterr().err
    assert not (no_work / "runs").exists()


def test_with_the_extra_installed_the_same_options_pass_the_checks(no_work, capsys):
    """The checks above fail only because the dependency is missing: here the first map is
    reached (and refused by the no_work fixture)."""
    with pytest.raises(AssertionError, match="work started"):
        main(["run", "--models", MODELS, "--metrics", "auc,emd", "--quiet", "--no-history",
              "--runs-dir", str(no_work / "runs")])


def test_run_benchmark_checks_every_extra_before_any_work(no_work, monkeypatch):
    from benchmarks.runs.requirements import MissingDependencyError
    from benchmarks.runs.runner import run_benchmark
    from benchmarks.runs.specs import parse_spec_list
    from datasets import get_dataset

    without(monkeypatch, "ot")
    with pytest.raises(MissingDependencyError, match=r"metric emd needs ot.*pcsal\[emd\]"):
        run_benchmark(get_dataset("synthetic"), parse_spec_list("rs"), no_work / "runs" / "a",
                      metric_names=["auc", "emd"], progress=False)
    assert not (no_work / "runs").exists()


@pytest.mark.parametrize(("argv", "message"), [
    (["run", "--metrics", "auc,bogus"], "unknown metric(s) bogus"),
    (["reproduce", "--metrics", "bogus"], "unknown metric(s) bogus"),
    (["run", "--jobs", "0"], "jobs: expected a positive number or -1, got 0"),
    (["run", "--backend", "dask"], "give the scheduler address"),
    (["run", "--methods", "scs:solver=nosuch"], "solver"),
    (["run", "--models", "nosuch"], "unknown id(s) nosuch"),
    (["robustness", "--dataset", "nosuch", "--noise", "0.1"], "nosuch"),
    (["robustness", "--noise", "0.1", "--figure-model", "nosuch"],
     "--figure-model nosuch: not one of the run's models"),
], ids=["metric", "reproduce-metric", "jobs", "scheduler", "parameter", "model", "dataset",
        "figure-model"])
def test_a_bad_option_fails_before_any_work(no_work, capsys, argv, message):
    assert main([*argv, "--quiet", "--runs-dir", str(no_work / "runs")]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(("option", "where"), [
    ("--runs-dir", "{file}/runs"),
    ("--history", "{file}/history.csv"),
    ("--history", "{folder}"),
], ids=["runs-dir-under-a-file", "history-under-a-file", "history-is-a-folder"])
def test_an_unwritable_output_fails_before_any_work(no_work, capsys, option, where):
    file, folder = no_work / "a_file", no_work / "a_folder"
    file.write_text("x")
    folder.mkdir()
    target = where.format(file=file, folder=folder)
    argv = ["run", "--models", MODELS, "--quiet", "--runs-dir", str(no_work / "runs"),
            option, target]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"{option} {target}" in err and ("is a file" in err or "is a folder" in err)
    assert not (no_work / "runs").exists()


def test_robustness_report_folder_is_checked_before_any_work(no_work, capsys):
    (no_work / "a_file").write_text("x")
    argv = ["robustness", "--noise", "0.1", "--quiet", "--runs-dir", str(no_work / "runs"),
            "--report", str(no_work / "a_file" / "report")]
    assert main(argv) == 2
    assert "--report" in capsys.readouterr().err


def test_score_checks_its_metrics_and_their_extra_before_reading_the_maps(
        monkeypatch, tmp_path, capsys):
    without(monkeypatch, "ot")
    argv = ["score", "--saliency", str(tmp_path / "absent.val"), "--truth",
            str(tmp_path / "absent.val"), "--points", str(tmp_path / "absent.pid")]
    assert main([*argv, "--metrics", "cc,emd"]) == 2
    assert "metric emd needs ot, which is not installed: pip install 'pcsal[emd]'" in (
        capsys.readouterr().err)
    assert main([*argv, "--metrics", "bogus"]) == 2
    assert "unknown metric(s) bogus" in capsys.readouterr().err


def test_saliency_checks_its_solver_and_output_before_reading_the_input(
        monkeypatch, tmp_path, capsys):
    absent = str(tmp_path / "absent.ply")  # never read: each check fails first
    without(monkeypatch, "spams")
    assert main(["saliency", absent, "--solver", "spams"]) == 2
    assert "method scs: solver=spams needs spams" in capsys.readouterr().err
    (tmp_path / "a_file").write_text("x")
    for option in ("-o", "--ply"):
        assert main(["saliency", absent, option, str(tmp_path / "a_file" / "out")]) == 2
        assert "a_file is a file, not a folder" in capsys.readouterr().err


@pytest.mark.parametrize(("content", "message"), [
    (b"\xff\xfe not text", "not a JSON file"),
    (b"{not json", "not a JSON file"),
    (b'{"format": "other"}', "not a pcsal baseline"),
    (None, "no such baseline file"),
], ids=["not-text", "not-json", "not-a-baseline", "a-folder"])
def test_compare_reads_the_baseline_before_the_run(tmp_path, capsys, content, message):
    baseline = tmp_path / "baseline.json"
    if content is None:
        baseline.mkdir()
    else:
        baseline.write_bytes(content)
    # the run does not exist either: the baseline's error is the one reported
    assert main(["compare", "nosuch", "--baseline", str(baseline),
                 "--runs-dir", str(tmp_path / "runs")]) == 2
    err = capsys.readouterr().err
    assert str(baseline) in err and message in err
