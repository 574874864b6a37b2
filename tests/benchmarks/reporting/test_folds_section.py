"""The run report's Cross-validation section: every model once, in the fold folds.csv says."""

from __future__ import annotations

import re

import pandas as pd
import pytest

from benchmarks.cli import main
from benchmarks.reporting.folds_section import cross_validation_section, fit_file_text
from benchmarks.runs.cache import MapCache
from benchmarks.runs.cross_validation import prepare_learned
from benchmarks.runs.run_folder import load_run
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import parse_spec_list
from tests.support.benchmark_fixtures import TinyDataset

RECIPE = "learned:features=pose"


def _section(markdown: str, heading: str) -> str:
    """The text of ``## heading`` up to the next ``## `` heading."""
    match = re.search(rf"^## {re.escape(heading)}\n(.*?)(?=^## |\Z)", markdown,
                      flags=re.MULTILINE | re.DOTALL)
    assert match, f"no section {heading!r}"
    return match.group(1)


def _tables(text: str) -> list[list[list[str]]]:
    """Every Markdown table of ``text``: its rows (header first, the rule left out) of cells."""
    tables, current = [], []
    for line in [*text.splitlines(), ""]:
        if line.startswith("|"):
            if not line.startswith("|---"):
                current.append([cell.strip() for cell in line.strip("|").split(" | ")])
        elif current:
            tables.append(current)
            current = []
    return tables


@pytest.fixture(scope="module")
def cv_report(tmp_path_factory):
    from datasets import get_dataset

    root = tmp_path_factory.mktemp("cv-report")
    dataset = get_dataset("synthetic")
    ids = [i for c in dataset.classes[:3]
           for i in [j for j in dataset.ids if dataset.class_of(j) == c][:2]]
    assert main(["run", "--dataset", "synthetic", "--models", ",".join(ids), "--methods",
                 f"rs,{RECIPE}", "--cv", "3", "--seed", "2", "--runs-dir", str(root),
                 "--name", "cv", "--cache-dir", str(root / "cache"), "--no-history", "--quiet",
                 "--report"]) == 0
    return ids, root / "cv"


def test_the_section_lists_every_model_once_in_its_folds_csv_fold(cv_report):
    ids, run = cv_report
    markdown = (run / "report" / "index.md").read_text()
    section = _section(markdown, "Cross-validation")
    assert "3 folds grouped by model" in section and "seed 2" in section
    folds_table, models_table = _tables(section)
    header, *rows = folds_table
    assert header[:3] == ["fold", "models", "trained on"] and len(rows) == 3
    listed = [m for row in rows for m in row[1].split(", ")]
    assert sorted(listed) == sorted(ids)  # every model exactly once
    folds = pd.read_csv(run / "folds.csv", dtype=str)
    of = dict(zip(folds["model_id"], folds["fold"].astype(int), strict=True))
    for row in rows:
        assert all(of[m] == int(row[0]) for m in row[1].split(", "))
        fit = folds.loc[folds["fold"] == row[0], "fit"].iloc[0]
        assert f"`{fit_file_text(fit)}`" in row[3] and row[3].startswith("`fits/learned-")
    header, *rows = models_table
    assert header[:4] == ["model", "class", "fold", "scored by"]
    assert sorted(r[0] for r in rows) == sorted(ids)
    for row in rows:
        assert int(row[2]) == of[row[0]] and row[3] == f"fold {of[row[0]]}'s fit"
    per_model = pd.read_csv(run / "report" / "cross_validation.csv", dtype={"model": str})
    assert dict(zip(per_model["model"], per_model["fold"], strict=True)) == of
    results = pd.read_csv(run / "results.csv", dtype={"model_id": str})
    auc = results[(results["method"] == RECIPE) & (results["metric"] == "auc")]
    pd.testing.assert_series_equal(
        per_model.set_index("model")[f"{RECIPE} auc"].sort_index(),
        auc.set_index("model_id")["value"].sort_index(), check_names=False, atol=1e-12)
    html = (run / "report" / "index.html").read_text()
    assert "Cross-validation</h2>" in html and "scored by" in html


def test_a_run_without_folds_has_no_section(tmp_path):
    assert main(["run", "--dataset", "synthetic", "--models", "blob_1,blob_2", "--methods",
                 "rs", "--runs-dir", str(tmp_path), "--name", "plain", "--cache-dir",
                 str(tmp_path / "cache"), "--no-history", "--quiet", "--report"]) == 0
    report = tmp_path / "plain" / "report"
    assert "## Cross-validation" not in (report / "index.md").read_text()
    assert not (report / "cross_validation.csv").exists()


def test_with_train_the_section_names_the_training_dataset_and_checksum(tmp_path):
    scored, train = TinyDataset(n=3), TinyDataset(n=2, n_points=220, name="other")
    specs = parse_spec_list("learned:features=pose")
    cache = MapCache(tmp_path / "c")
    folds = prepare_learned(scored, scored.ids, specs, tmp_path / "r", train=train,
                            train_spec="other-spec", cache=cache)
    run_benchmark(scored, specs, tmp_path / "r", cache=cache, folds=folds, progress=False)
    run = load_run(tmp_path / "r")
    assert run.manifest["cross_validation"]["training"] == {
        "dataset": "other", "spec": "other-spec", "checksum": train.cached_checksum(),
        "models": 2}
    section = "\n".join(cross_validation_section(run, tmp_path))
    assert (f"fitted once, on dataset `other-spec` (other, checksum "
            f"`{train.cached_checksum()}`, 2 models)") in section
    _, models = _tables(section)
    assert sorted(r[0] for r in models[1:]) == scored.ids
    assert {r[3] for r in models[1:]} == {"the fit on the training dataset"}


def test_fit_file_text_starts_at_the_run_folders_fits():
    assert fit_file_text("/a/runs/x/fits/learned-ab/fold2.npz") == "fits/learned-ab/fold2.npz"
    assert fit_file_text("elsewhere/model.npz") == "model.npz"
