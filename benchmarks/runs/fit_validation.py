"""The cross-validated scores on a fit's card: ``pcsal run --cv K``'s folds and scoring.

:func:`cross_validate_recipe` is what ``pcsal fit`` runs before its final
fit: the training models split into ``K`` folds of whole groups
(:func:`benchmarks.runs.cross_validation.plan_folds`), each fold scored by a
fit on the other folds only (:func:`~benchmarks.runs.cross_validation.prepare_learned`)
through the runner itself (:func:`benchmarks.runs.runner.run_benchmark`, in
a temporary run folder that is then removed), so the card's numbers are the
ones ``pcsal run --cv K --group G --seed S`` gives for the same models and
settings, with no second scoring path. The fits read the feature rows from
the map cache, and the fold maps are predicted from them
(:func:`~benchmarks.runs.cross_validation.store_fold_maps`), so no feature is
computed twice: the final fit on every model reads them again.

:func:`cv_card_entry` is the card's ``cross_validated``: the folds (which
models, or with ``--group class`` which classes, each scores), the group, the
seed, the scoring and, per metric, the mean and standard error over models
(:func:`benchmarks.reporting.tables.summary_table`, the report's own).
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from benchmarks.runs.cache import MapCache
from benchmarks.runs.cross_validation import FoldSpecs, plan_folds, prepare_learned
from benchmarks.runs.fitting import Recipe
from benchmarks.runs.run_folder import LoadedRun, load_run
from benchmarks.runs.specs import MethodSpec
from datasets.model import Dataset


def recipe_spec(recipe: Recipe) -> MethodSpec:
    """The ``learned`` spec of ``recipe`` (a recipe: no model file), as ``pcsal run`` gets it
    from ``learned:features=...,target=...,estimator=...``."""
    return MethodSpec(kind="method", name="learned", params=dict(recipe.__dict__))


def check_cv_folds(cv_folds: int, dataset: Dataset, model_ids: Sequence[str],
                   group: str, seed: int = 0) -> None:
    """``--cv-folds``: 0 (skip) or a fold count the models' groups allow.

    Raises
    ------
    ValueError
        A negative count, 1, an unknown group, or fewer groups than folds.
    """
    if cv_folds == 0:
        return
    if cv_folds < 2:
        raise ValueError(f"--cv-folds: expected 0 (no cross-validation) or at least 2 folds, "
                         f"got {cv_folds}")
    try:
        plan_folds(dataset, model_ids, cv_folds, group, seed)
    except ValueError as exc:  # plan_folds speaks of pcsal run's --cv
        raise ValueError(str(exc).replace("--cv ", "--cv-folds ", 1)) from None


def cross_validate_recipe(dataset: Dataset, model_ids: Sequence[str], recipe: Recipe, *,
                          cv_folds: int, group: str = "model", seed: int = 0,
                          cache: MapCache, dataset_spec: str = "",
                          metric_names: Sequence[str] | None = None,
                          weighting: str = "area", protocol: str = "mit",
                          jobs: int = 1) -> tuple[FoldSpecs, LoadedRun]:
    """Score ``recipe`` by ``cv_folds``-fold cross-validation on ``model_ids``.

    Parameters
    ----------
    dataset : Dataset
    model_ids : sequence of str
        The training models (each is scored once, by the fit of its fold).
    recipe : Recipe
    cv_folds : int
        At least 2 (:func:`check_cv_folds`).
    group : {"model", "class"}
    seed : int
        Seed of the folds, of every fit and of the metrics' random splits.
    cache : MapCache
        Map and feature cache (the final fit reads the rows computed here).
    dataset_spec : str
        Recorded in the fold fits.
    metric_names, weighting, protocol
        The run's scoring (:func:`benchmarks.runs.runner.run_benchmark`).
    jobs : int
        joblib workers of the features and of the scoring.

    Returns
    -------
    folds : FoldSpecs
        The plan and the fits (their files are gone with the scratch run).
    run : LoadedRun
        The scratch run read back (its rows and manifest, in memory); the
        recipe's label is ``recipe_spec(recipe).label``.
    """
    from benchmarks.runs.runner import run_benchmark

    check_cv_folds(cv_folds, dataset, model_ids, group, seed)
    spec = recipe_spec(recipe)
    with tempfile.TemporaryDirectory(prefix="pcsal-fit-cv-") as scratch:
        run_dir = Path(scratch) / "cv"
        folds = prepare_learned(dataset, model_ids, [spec], run_dir, cv=cv_folds, group=group,
                                seed=seed, cache=cache, dataset_spec=dataset_spec, jobs=jobs)
        run_benchmark(dataset, [spec], run_dir, dataset_spec=dataset_spec,
                      model_ids=model_ids, seed=seed, jobs=jobs, cache=cache, progress=False,
                      folds=folds, metric_names=metric_names, weighting=weighting,
                      protocol=protocol)
        return folds, load_run(run_dir)


def cv_card_entry(folds: FoldSpecs, summary: Any, scoring: dict[str, Any]) -> dict[str, Any]:
    """The card's ``cross_validated``: folds, group, seed, scoring and mean ± s.e. per metric.

    Parameters
    ----------
    folds : FoldSpecs
    summary : Series
        The recipe's row of :func:`benchmarks.reporting.tables.summary_table`
        of the scratch run (``<metric> mean``, ``<metric> se``, ``models``,
        ``failures``; the caller, above the reporting room, computes it).
    scoring : dict
        The run manifest's ``scoring``.
    """
    plan = folds.plan
    entries = []
    for fold in range(plan.k):
        scored = plan.scored_ids(fold)
        entry: dict[str, Any] = {"fold": fold, "models": scored,
                                 "trained_on": len(plan.training_ids(fold))}
        if plan.group == "class":
            entry["classes"] = sorted({plan.groups[i] for i in scored})
        entries.append(entry)
    metrics = [name.removesuffix(" mean") for name in summary.index if name.endswith(" mean")]
    scores = {metric: {"mean": float(summary[f"{metric} mean"]),
                       "se": float(summary[f"{metric} se"])} for metric in metrics}
    return {"k": plan.k, "group": plan.group, "seed": plan.seed, "scoring": scoring,
            "models": int(summary["models"]), "failures": int(summary["failures"]),
            "scores": scores, "folds": entries}
