"""Learned recipes scored by cross-validation: folds, per-fold fits, and the refusals."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from benchmarks.cli import main
from benchmarks.runs.cache import MapCache
from benchmarks.runs.cross_validation import plan_folds, prepare_learned
from benchmarks.runs.fitting import Recipe, fit_recipe, point_targets, write_fitted
from benchmarks.runs.run_folder import load_run
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import parse_spec_list
from datasets.model import Model
from saliency import make_method
from saliency.learned import read_model
from tests.support.benchmark_fixtures import TinyDataset


def test_folds_keep_groups_whole_and_are_balanced_and_seeded():
    dataset = TinyDataset(n=10)
    by_model = plan_folds(dataset, dataset.ids, 5, "model", seed=1)
    assert sorted(np.bincount(list(by_model.folds.values()))) == [2] * 5
    assert by_model == plan_folds(dataset, dataset.ids, 5, "model", seed=1)
    assert by_model.folds != plan_folds(dataset, dataset.ids, 5, "model", seed=2).folds
    by_class = plan_folds(dataset, dataset.ids, 2, "class", seed=0)
    for fold in range(2):
        scored = {dataset.class_of(i) for i in by_class.scored_ids(fold)}
        trained = {dataset.class_of(i) for i in by_class.training_ids(fold)}
        assert len(scored) == 1 and not scored & trained
    with pytest.raises(ValueError, match="only 2 groups"):
        plan_folds(dataset, dataset.ids, 3, "class")
    with pytest.raises(ValueError, match="at least 2 folds"):
        plan_folds(dataset, dataset.ids, 1, "model")


@pytest.fixture(scope="module")
def cv_run(tmp_path_factory):
    """A 3-fold run of the centre bias (pose features) on spheres whose truth is at the pole."""
    root = tmp_path_factory.mktemp("cv")
    dataset = TinyDataset(n=6, n_points=300)
    specs = parse_spec_list("learned:features=pose,uniform")
    cache = MapCache(root / "cache")
    folds = prepare_learned(dataset, dataset.ids, specs, root / "run", cv=3, group="model",
                            cache=cache)
    run_benchmark(dataset, specs, root / "run", cache=cache, folds=folds, progress=False)
    return dataset, load_run(root / "run"), cache


def test_each_model_is_scored_by_a_fit_that_never_saw_it(cv_run):
    dataset, run, _ = cv_run
    learned = run.results[run.results["method"] == "learned:features=pose"]
    assert set(learned["model_id"]) == set(dataset.ids) and (learned["status"] == "ok").all()
    folds = run.manifest["cross_validation"]
    assert folds["k"] == 3 and folds["group"] == "model"
    for model_id, params in learned.groupby("model_id")["params"].first().items():
        fit = read_model(json.loads(params)["model"])
        assert model_id not in fit.info["model_ids"]
        assert dataset.load(model_id).content_hash() not in fit.info["shape_hashes"]
    table = pd.read_csv(run.path / "folds.csv", dtype=str)
    assert sorted(table["model_id"]) == sorted(dataset.ids)
    auc = run.scores("auc").pivot_table(index="model_id", columns="method", values="value")
    assert (auc["learned:features=pose"] > 0.9).all()  # the pole is a position: pose finds it


def test_the_stored_fold_maps_are_the_methods_own(cv_run):
    dataset, run, _ = cv_run
    learned = run.results[run.results["method"] == "learned:features=pose"]
    model_id = dataset.ids[0]
    params = json.loads(learned[learned["model_id"] == model_id]["params"].iloc[0])
    model = dataset.load(model_id)
    own = make_method("learned", model=params["model"]).compute(model.points)
    np.testing.assert_allclose(run.vertex_map(model_id, "learned:features=pose"), own,
                               atol=1e-6)  # the run keeps float32 maps


def test_a_recipe_outside_cross_validation_is_refused(tmp_path):
    dataset = TinyDataset(n=4)
    with pytest.raises(ValueError, match="fitting it on the models being scored is refused"):
        run_benchmark(dataset, parse_spec_list("learned:features=pose"), tmp_path / "r",
                      cache=MapCache(tmp_path / "c"), progress=False)


def test_a_model_fitted_on_the_scored_shapes_is_refused_and_another_datasets_is_not(tmp_path):
    dataset = TinyDataset(n=4)
    cache = MapCache(tmp_path / "c")
    fitted = fit_recipe(dataset, dataset.ids[:2], Recipe("pose"), cache=cache)
    path, card = write_fitted(fitted, tmp_path / "m.npz")
    spec = parse_spec_list(f"learned:model={path}")
    with pytest.raises(ValueError, match=r"was fitted on 2 of the models being scored \(m0, m1"):
        run_benchmark(dataset, spec, tmp_path / "r", cache=cache, progress=False)
    run_benchmark(dataset, spec, tmp_path / "r", model_ids=dataset.ids[2:], cache=cache,
                  progress=False)  # the other two were never seen
    recorded = json.loads(card.read_text())
    assert recorded["training"]["checksum"] == dataset.cached_checksum()
    assert recorded["training"]["model_ids"] == ["m0", "m1"] and recorded["pcsal"]


def test_train_fits_on_another_dataset(tmp_path):
    scored, train = TinyDataset(n=3), TinyDataset(n=3, n_points=220, name="other")
    specs = parse_spec_list("learned:features=pose")
    cache = MapCache(tmp_path / "c")
    folds = prepare_learned(scored, scored.ids, specs, tmp_path / "r", train=train,
                            cache=cache)
    run_benchmark(scored, specs, tmp_path / "r", cache=cache, folds=folds, progress=False)
    run = load_run(tmp_path / "r")
    assert (run.scores("auc")["value"] > 0.8).all()  # other spheres, the same pole
    with pytest.raises(ValueError, match="was fitted on 3 of the models being scored"):
        prepare_learned(scored, scored.ids, specs, tmp_path / "r2", train=scored, cache=cache)


def test_a_target_absent_from_the_dataset_is_a_clear_error():
    bare = Model(id="m", class_name="c", vertices=np.random.default_rng(0).normal(size=(50, 3)))
    with pytest.raises(ValueError, match="target map: model m of dataset 'd' has no ground"):
        point_targets(bare, "map", "d")
    with pytest.raises(ValueError, match=r"target positives: model m .* has no positives"):
        point_targets(bare, "positives", "d")


def test_fit_and_run_cv_from_the_command_line(tmp_path, capsys, monkeypatch):
    from datasets import get_dataset

    monkeypatch.setenv("PCSAL_CACHE_DIR", str(tmp_path / "cache"))
    ids = get_dataset("synthetic").ids[:3]
    model = tmp_path / "pose.npz"
    assert main(["fit", "--dataset", "synthetic", "--models", ",".join(ids[:2]), "--features",
                 "pose", "-o", str(model)]) == 2  # the default --cv-folds 5 needs 5 models
    assert "--cv-folds 5 --group model: only 2 groups" in capsys.readouterr().err
    assert main(["fit", "--dataset", "synthetic", "--models", ",".join(ids[:2]), "--features",
                 "pose", "--cv-folds", "2", "-o", str(model)]) == 0
    assert "wrote" in capsys.readouterr().out
    card = json.loads((tmp_path / "pose.card.json").read_text())
    assert [f["models"] for f in card["cross_validated"]["folds"]] in ([ids[:1], ids[1:2]],
                                                                      [ids[1:2], ids[:1]])
    assert read_model(model).info["model_ids"] == ids[:2]
    assert main(["run", "--dataset", "synthetic", "--models", ",".join(ids), "--methods",
                 "learned:features=pose", "--runs-dir", str(tmp_path), "--no-history",
                 "--quiet"]) == 2
    assert "a learned recipe is fitted and scored only by" in capsys.readouterr().err
