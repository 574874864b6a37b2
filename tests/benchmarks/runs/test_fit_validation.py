"""``pcsal fit``'s cross-validated card: the folds and scores ``pcsal run --cv K`` gives."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from benchmarks.cli import main
from benchmarks.reporting.tables import summary_table
from benchmarks.runs.cache import MapCache
from benchmarks.runs.fit_validation import cross_validate_recipe, cv_card_entry, recipe_spec
from benchmarks.runs.fitting import NOT_CROSS_VALIDATED, Recipe
from tests.support.benchmark_fixtures import TinyDataset


@pytest.fixture(scope="module")
def synthetic_ids():
    from datasets import get_dataset

    dataset = get_dataset("synthetic")
    return [i for c in dataset.classes[:3]  # two models of each of three classes
            for i in [j for j in dataset.ids if dataset.class_of(j) == c][:2]]


def test_the_cards_scores_are_what_run_cv_gives_for_the_same_folds(tmp_path, capsys,
                                                                   synthetic_ids):
    models = ",".join(synthetic_ids)
    model = tmp_path / "pose.npz"
    assert main(["fit", "--dataset", "synthetic", "--models", models, "--features", "pose",
                 "--cv-folds", "3", "--seed", "1", "--cache-dir", str(tmp_path / "fit-cache"),
                 "-o", str(model)]) == 0
    assert "cross-validated (3 folds grouped by model, seed 1, 6 models)" in (
        capsys.readouterr().out)
    card = json.loads((tmp_path / "pose.card.json").read_text())["cross_validated"]
    # the independent path: pcsal run --cv, its own cache, its own fits, scored by the runner
    assert main(["run", "--dataset", "synthetic", "--models", models, "--methods",
                 "learned:features=pose", "--cv", "3", "--seed", "1", "--runs-dir",
                 str(tmp_path / "runs"), "--name", "cv", "--cache-dir",
                 str(tmp_path / "run-cache"), "--no-history", "--quiet"]) == 0
    run = tmp_path / "runs" / "cv"
    results = pd.read_csv(run / "results.csv", dtype={"model_id": str})
    assert card["k"] == 3 and card["group"] == "model" and card["seed"] == 1
    assert card["models"] == 6 and card["failures"] == 0
    assert set(card["scores"]) == {"auc", "nss", "lcc"}
    for metric, score in card["scores"].items():
        values = results.loc[results["metric"] == metric, "value"].to_numpy()
        assert len(values) == 6
        assert score["mean"] == pytest.approx(values.mean(), rel=1e-12, abs=1e-12)
        assert score["se"] == pytest.approx(values.std(ddof=1) / np.sqrt(6), rel=1e-9)
    folds = pd.read_csv(run / "folds.csv", dtype=str)
    assert {f["fold"]: sorted(f["models"]) for f in card["folds"]} == {
        int(fold): sorted(rows["model_id"]) for fold, rows in folds.groupby("fold")}
    assert all(f["trained_on"] == 6 - len(f["models"]) for f in card["folds"])


def test_cv_folds_zero_says_plainly_not_cross_validated(tmp_path, capsys, synthetic_ids):
    assert main(["fit", "--dataset", "synthetic", "--models", ",".join(synthetic_ids[:2]),
                 "--features", "pose", "--cv-folds", "0", "--cache-dir", str(tmp_path / "c"),
                 "-o", str(tmp_path / "m.npz")]) == 0
    assert "not cross-validated (--cv-folds 0)" in capsys.readouterr().out
    card = json.loads((tmp_path / "m.card.json").read_text())
    assert card["cross_validated"] == NOT_CROSS_VALIDATED == "not cross-validated"
    assert card["training"]["model_ids"] == synthetic_ids[:2]


@pytest.mark.parametrize(("options", "message"), [
    (["--cv-folds", "-1"], "--cv-folds: expected 0 (no cross-validation) or at least 2 "
                           "folds, got -1"),
    (["--cv-folds", "1"], "--cv-folds: expected 0 (no cross-validation) or at least 2 "
                          "folds, got 1"),
    (["--cv-folds", "4"], "--cv-folds 4 --group model: only 3 groups"),
    (["--cv-folds", "3", "--group", "class"], "--cv-folds 3 --group class: only 2 groups"),
    (["--metrics", "bogus"], "bogus"),
])
def test_bad_cv_folds_fail_before_any_fit(tmp_path, capsys, synthetic_ids, options, message):
    models = ",".join(synthetic_ids[:3])  # 3 models of 2 classes
    assert main(["fit", "--dataset", "synthetic", "--models", models, "--features", "pose",
                 "--cache-dir", str(tmp_path / "c"), "-o", str(tmp_path / "m.npz"),
                 *options]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "m.npz").exists() and not (tmp_path / "c").exists()


def test_cv_folds_must_be_a_number(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["fit", "--cv-folds", "five", "-o", str(tmp_path / "m.npz")])
    assert exit_info.value.code == 2
    assert "--cv-folds: invalid int value: 'five'" in capsys.readouterr().err


def test_class_folds_keep_classes_whole_and_the_entry_is_seeded(tmp_path):
    dataset = TinyDataset(n=6, n_points=200)
    cache = MapCache(tmp_path / "c")

    def entry(seed):
        folds, run = cross_validate_recipe(dataset, dataset.ids, Recipe("pose"), cv_folds=2,
                                           group="class", seed=seed, cache=cache)
        summary = summary_table(run).loc[recipe_spec(Recipe("pose")).label]
        return cv_card_entry(folds, summary, run.manifest["scoring"])

    first = entry(0)
    assert first["group"] == "class" and first["k"] == 2
    classes = [fold["classes"] for fold in first["folds"]]
    assert sorted(c for fold in classes for c in fold) == ["alpha", "beta"]
    for fold in first["folds"]:
        assert {dataset.class_of(i) for i in fold["models"]} == set(fold["classes"])
        assert fold["trained_on"] == 6 - len(fold["models"])
    assert first["scores"]["auc"]["mean"] > 0.8  # the pole is a position: pose finds it
    assert entry(0) == first  # the same seed, the same folds, fits and metric splits
