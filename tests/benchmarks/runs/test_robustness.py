"""The robustness suite: benchmarks.runs.robustness, its report and ``pcsal robustness``."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import trimesh
from threadpoolctl import threadpool_limits

from benchmarks.cli import main
from benchmarks.reporting.robustness_report import PUBLISHED_SCANS, write_robustness_report
from benchmarks.runs.cache import MapCache
from benchmarks.runs.robustness import (
    CLEAN_LEVEL,
    ROBUSTNESS_COLUMNS,
    RobustnessPlan,
    read_robustness,
    run_robustness,
)
from benchmarks.runs.run_folder import load_run
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import parse_spec_list
from datasets import get_dataset
from metrics.stability import map_stability

MODELS = ["spiky_sphere_1", "blob_2"]
SPECS = "rs,pw"
SCORES = ("auc", "nss", "lcc")


@pytest.fixture(scope="module", autouse=True)
def one_blas_thread():
    """pw's small SVDs are 20x slower with two BLAS threads on a busy 2-core machine."""
    with threadpool_limits(limits=1):
        yield


@pytest.fixture(scope="module")
def suite(tmp_path_factory):
    """A small robustness run of every axis (2 models, rs and pw), without the cache."""
    root = tmp_path_factory.mktemp("robustness")
    plan = RobustnessPlan(noise=(0.0, 0.3), subsample=(1.0, 0.5), resample=(1500,), scans=2,
                          rotations=1, scan_resolution=48)
    summary = run_robustness("synthetic", parse_spec_list(SPECS), root / "suite", plan,
                             model_ids=MODELS, seed=3, cache=MapCache(enabled=False),
                             progress=False)
    return root, summary


def _clean_run(root, options=None):
    """The same methods run plainly (pcsal run) on the dataset with ``options``."""
    dataset = get_dataset("synthetic", **(options or {}))
    name = "plain-" + "-".join(f"{k}{v}" for k, v in (options or {}).items())
    summary = run_benchmark(dataset, parse_spec_list(SPECS), root / name, model_ids=MODELS,
                            seed=3, cache=MapCache(enabled=False), progress=False)
    return load_run(summary.run_dir)


def test_results_are_tidy_with_axis_and_level(suite):
    _, summary = suite
    results = read_robustness(summary.run_dir)
    assert list(results.columns) == ROBUSTNESS_COLUMNS
    assert (results["status"] == "ok").all()
    levels = {axis: sorted(set(group["level"])) for axis, group in results.groupby("axis")}
    assert levels == {"noise": [0.0, 0.3], "subsample": [0.5, 1.0], "resample": [0.0, 1500.0],
                      "scan": [0.0, 1.0, 2.0], "rotation": [0.0, 1.0]}
    assert set(results["model_id"]) == set(MODELS)  # scan rows carry the base model's id
    assert set(results["metric"]) >= {*SCORES, "stability_pearson", "stability_spearman"}


def test_the_clean_level_of_every_axis_reproduces_a_plain_run_exactly(suite):
    root, summary = suite
    plain = _clean_run(root).results.set_index(["model_id", "method", "metric"])["value"]
    results = read_robustness(summary.run_dir)
    for axis, level in CLEAN_LEVEL.items():
        rows = results[(results["axis"] == axis) & (results["level"] == level)
                       & results["metric"].isin(plain.index.get_level_values("metric"))]
        assert len(rows) == len(plain)
        mine = rows.set_index(["model_id", "method", "metric"])["value"]
        pd.testing.assert_series_equal(mine.sort_index(), plain.sort_index(), check_exact=True)


def test_a_method_is_perfectly_stable_against_itself(suite):
    _, summary = suite
    results = read_robustness(summary.run_dir)
    clean = results[results["level"] == results["axis"].map(CLEAN_LEVEL)]
    stability = clean[clean["metric"].str.startswith("stability_")]
    assert len(stability) == 5 * len(MODELS) * 2 * 2  # axes x models x methods x measures
    np.testing.assert_allclose(stability["value"], 1.0, atol=1e-12)


def test_a_noise_level_scores_and_stability_match_an_independent_plain_run(suite):
    root, summary = suite
    noisy = _clean_run(root, {"noise": 0.3, "seed": 3})
    clean = _clean_run(root)
    results = read_robustness(summary.run_dir)
    level = results[(results["axis"] == "noise") & (results["level"] == 0.3)]
    for model_id in MODELS:
        expected = map_stability(clean.vertex_map(model_id, "pw"),
                                 noisy.vertex_map(model_id, "pw"))
        for metric, value in expected.items():
            got = level[(level["model_id"] == model_id) & (level["method"] == "pw")
                        & (level["metric"] == metric)]["value"]
            assert got.item() == pytest.approx(value, abs=1e-6)  # maps stored as float32
        plain_auc = noisy.scores("auc").set_index(["model_id", "method"])["value"]
        ours = level[(level["metric"] == "auc") & (level["model_id"] == model_id)]
        for row in ours.itertuples():
            assert row.value == plain_auc[(model_id, row.method)]
    # noise changes pw's map, but not beyond recognition
    pw = level[(level["method"] == "pw") & (level["metric"] == "stability_pearson")]["value"]
    assert ((pw > 0.3) & (pw < 0.999)).all()


def test_report_has_a_table_per_axis_plots_the_grid_and_the_published_column(suite, tmp_path):
    _, summary = suite
    index = write_robustness_report(summary.run_dir, tmp_path / "report")
    text = index.read_text()
    for axis in ("noise", "subsample", "resample", "scan", "rotation"):
        assert f"## {axis}" in text
        assert (tmp_path / "report" / "figures" / f"{axis}.png").is_file()
        assert (tmp_path / "report" / f"{axis}_stability_spearman.csv").is_file()
    assert (tmp_path / "report" / "figures" / "noise_grid.png").is_file()
    page = index.with_suffix(".html").read_text()  # index.html: sortable tables, figures inline
    assert page.count('<table class="sortable">') == text.count("\n|---|")
    assert page.count('src="data:image/png;base64,') == text.count("](figures/")
    scan_auc = (tmp_path / "report" / "scan_auc.md").read_text()
    assert PUBLISHED_SCANS in scan_auc
    rs_row = next(line for line in scan_auc.splitlines() if line.startswith("| rs "))
    assert rs_row.rstrip(" |").endswith("0.500 ± 0.000")  # Tasse's RS on scans
    pw_row = next(line for line in scan_auc.splitlines() if line.startswith("| pw "))
    assert pw_row.endswith("|  |")  # they did not score PW


def test_stability_needs_no_ground_truth(tmp_path):
    shapes = tmp_path / "shapes"
    shapes.mkdir()
    for name, mesh in (("ball", trimesh.creation.icosphere(3)),
                       ("box", trimesh.creation.box(extents=(1.0, 2.0, 3.0)).subdivide())):
        mesh.export(shapes / f"{name}.off")
    summary = run_robustness(f"files:{shapes}", parse_spec_list("pw"), tmp_path / "run",
                             RobustnessPlan(noise=(0.2,), scans=2, scan_resolution=32),
                             cache=MapCache(enabled=False), progress=False)
    results = summary.results
    assert set(results.loc[results["metric"] == "", "status"]) == {"unscored"}
    stability = results[results["metric"] == "stability_spearman"]
    assert set(zip(stability["axis"], stability["level"], strict=True)) == {
        ("noise", 0.0), ("noise", 0.2), ("scan", 0.0), ("scan", 1.0), ("scan", 2.0)}
    assert (stability["status"] == "ok").all() and stability["value"].between(-1, 1).all()


@pytest.mark.parametrize(
    ("plan", "message"),
    [
        ({"noise": (0.1, -0.3)}, r"noise level -0.3: σ must be a finite fraction >= 0"),
        ({"subsample": (0.0,)}, r"subsample level 0.0: the fraction of points kept must be in"),
        ({"subsample": (1.5,)}, r"subsample level 1.5"),
        ({"scans": 0}, r"scans: 0 scans per model; give a whole number >= 1"),
        ({"rotations": 0}, r"rotations: 0 rotations per model"),
        ({"resample": (0,)}, r"resample level 0: the number of surface samples"),
        ({}, r"no perturbation given"),
    ],
)
def test_bad_levels_are_refused(plan, message):
    with pytest.raises(ValueError, match=message):
        RobustnessPlan(**plan)


def test_cli_reports_bad_levels_and_the_human_baseline(tmp_path, capsys):
    assert main(["robustness", "--noise", "-0.1", "--runs-dir", str(tmp_path)]) == 2
    assert "noise level -0.1" in capsys.readouterr().err
    assert main(["robustness", "--scans", "0", "--runs-dir", str(tmp_path)]) == 2
    assert "scans: 0 scans per model" in capsys.readouterr().err
    assert main(["robustness", "--subsample", "1,x", "--runs-dir", str(tmp_path)]) == 2
    assert "--subsample: 'x' is not a number" in capsys.readouterr().err
    assert main(["robustness", "--noise", "0.1", "--methods", "hs",
                 "--runs-dir", str(tmp_path)]) == 2
    assert "the human baseline has no map" in capsys.readouterr().err


def test_cli_runs_and_resumes(tmp_path, capsys):
    arguments = ["robustness", "--methods", "rs", "--models", MODELS[0], "--subsample", "0.5",
                 "--rotations", "1", "--runs-dir", str(tmp_path), "--name", "cli",
                 "--no-cache", "--quiet"]
    assert main(arguments) == 0
    first = pd.read_csv(tmp_path / "cli" / "results.csv")
    assert (tmp_path / "cli" / "report" / "index.md").is_file()
    assert main([*arguments, "--no-report"]) == 0
    output = capsys.readouterr().out
    assert "robustness cli: 1 models, 1 methods, axes subsample, rotation" in output
    again = pd.read_csv(tmp_path / "cli" / "results.csv")
    pd.testing.assert_frame_equal(first.drop(columns="seconds"), again.drop(columns="seconds"))
    parts = pd.read_csv(tmp_path / "cli" / "levels" / "subsample-0.5" / "parts" /
                        f"{MODELS[0]}.csv")
    assert not parts["cached"].any()


def test_level_runs_record_how_to_rebuild_their_dataset(suite):
    _, summary = suite
    noisy = load_run(summary.run_dir / "levels" / "noise-0.3").load_model(MODELS[0])
    assert noisy.points.shape == noisy.vertices.shape
    assert not np.array_equal(noisy.points, noisy.vertices)
    scans = load_run(summary.run_dir / "levels" / "scan")
    assert scans.manifest["dataset"]["options"]["derived"].startswith("range scans: 2 ")
    with pytest.raises(ValueError, match="unknown dataset option"):
        scans.dataset()  # not silently the clean dataset
