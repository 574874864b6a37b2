"""Leakage-free scoring of learned methods: folds, one fit per fold, and the refusals.

A ``learned`` spec without ``model=`` is a *recipe* (features, target,
estimator). A run scores it in one of two ways, never otherwise:

* ``--cv K --group model|class`` (:func:`plan_folds`): the run's models are
  split into ``K`` folds, whole groups at a time (a model, or with
  ``class`` every model of a class); for each fold the recipe is fitted on
  the other folds' models only (:func:`benchmarks.runs.fitting.fit_recipe`)
  and predicts the fold's models only. No model is scored by a fit that saw
  it (or its class);
* ``--train SPEC``: fitted once on another dataset's models and scored on
  every run model; a shape of both (same content hash) is refused.

:func:`prepare_learned` fits the files (``<run>/fits/<recipe>/fold<k>.npz``,
with their cards) and returns a :class:`FoldSpecs`: the runner's hook that
gives each model the spec of its fold's file, under the recipe's label, so
the results keep one method column and each row's ``params`` names the fit
(its file and SHA-256) that scored it. The manifest's ``cross_validation``
names the folds, their models and the training dataset (the report's
"Cross-validation" section shows them); ``folds.csv`` lists model, group,
fold and fit. :func:`check_not_trained_on` is what the runner calls first: a recipe
outside these two ways, or a model file fitted on a shape being scored, is
a ``ValueError`` saying so.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from benchmarks.runs.cache import MapCache
from benchmarks.runs.fitting import Recipe, fit_recipe, model_features, write_fitted
from benchmarks.runs.specs import MethodSpec
from datasets.io import atomic_write
from datasets.model import Dataset
from saliency.learned import (
    FEATURE_GROUPS,
    FeatureSet,
    LearnedSaliency,
    file_sha256,
    parse_feature_set,
)

GROUPS = ("model", "class")
LEARNED = LearnedSaliency.name


def is_recipe(spec: MethodSpec) -> bool:
    """A ``learned`` spec without a model file: something to fit, not to run."""
    return spec.kind == "method" and spec.name == LEARNED and not spec.params.get("model")


@dataclass(frozen=True)
class FoldPlan:
    """Which fold scores each model.

    Attributes
    ----------
    k : int
        Number of folds (1 with ``--train``: one fit, on another dataset).
    group : {"model", "class", "train"}
    seed : int
    folds : dict of model id -> fold index (0-based)
    groups : dict of model id -> its group (its id or its class)
    """

    k: int
    group: str
    seed: int
    folds: dict[str, int]
    groups: dict[str, str]

    def training_ids(self, fold: int) -> list[str]:
        """The models a fold's fit is trained on: every other fold's."""
        return [i for i, f in self.folds.items() if f != fold]

    def scored_ids(self, fold: int) -> list[str]:
        return [i for i, f in self.folds.items() if f == fold]


def plan_folds(dataset: Dataset, model_ids: Sequence[str], k: int, group: str,
               seed: int = 0) -> FoldPlan:
    """``k`` folds of whole groups, balanced in models: groups shuffled by ``seed``, then
    each (largest first) to the fold with the fewest models so far.

    Raises
    ------
    ValueError
        ``k`` < 2, an unknown group, or fewer groups than folds.
    """
    if group not in GROUPS:
        raise ValueError(f"--group: expected one of {', '.join(GROUPS)}, got {group!r}")
    if k < 2:
        raise ValueError(f"--cv: expected at least 2 folds, got {k}")
    groups = {i: (i if group == "model" else dataset.class_of(i)) for i in model_ids}
    names = sorted(set(groups.values()))
    if len(names) < k:
        raise ValueError(f"--cv {k} --group {group}: only {len(names)} groups "
                         f"({', '.join(names[:10])}) for {k} folds")
    rng = np.random.default_rng(seed)
    sizes = {name: 0 for name in names}
    for name in groups.values():
        sizes[name] += 1
    shuffled = [names[i] for i in rng.permutation(len(names))]
    shuffled.sort(key=lambda name: -sizes[name])  # stable: ties keep the seeded order
    load = [0] * k
    fold_of: dict[str, int] = {}
    for name in shuffled:
        fold = int(np.argmin(load))
        fold_of[name] = fold
        load[fold] += sizes[name]
    return FoldPlan(k, group, seed, {i: fold_of[g] for i, g in groups.items()}, groups)


@dataclass
class FoldSpecs:
    """The runner's hook: each model's specs, with every recipe replaced by its fold's fit.

    Attributes
    ----------
    plan : FoldPlan
    fits : dict of (recipe label, fold) -> the spec of that fit's file
    training : dict
        The dataset the fits are trained on: its name, spec and checksum (with
        ``--cv`` the run's own; with ``--train`` the other one, and its model count).
    """

    plan: FoldPlan
    fits: dict[tuple[str, int], MethodSpec] = field(default_factory=dict)
    training: dict[str, Any] = field(default_factory=dict)

    def __call__(self, model_id: str, specs: Sequence[MethodSpec]) -> list[MethodSpec]:
        fold = self.plan.folds[model_id]
        return [self.fits.get((spec.label, fold), spec) for spec in specs]

    def covers(self, spec: MethodSpec) -> bool:
        return all((spec.label, fold) in self.fits for fold in set(self.plan.folds.values()))

    def manifest(self) -> dict[str, Any]:
        """What the manifest records: the plan, each fold's models and each fit's file."""
        folds = []
        for fold in range(self.plan.k):
            fits = {label: {"model": spec.params["model"],
                            "sha256": spec.params["model_sha256"]}
                    for (label, f), spec in sorted(self.fits.items()) if f == fold}
            folds.append({"fold": fold, "scored": self.plan.scored_ids(fold),
                          "trained_on": len(self.plan.training_ids(fold)), "fits": fits})
        return {"k": self.plan.k, "group": self.plan.group, "seed": self.plan.seed,
                "training": self.training, "folds": folds}

    def table(self) -> pd.DataFrame:
        """One row per (model, recipe): its group, fold and the fit that scored it."""
        rows = [{"model_id": i, "group": self.plan.groups[i], "fold": fold, "method": label,
                 "fit": spec.params["model"]}
                for i, fold in self.plan.folds.items()
                for (label, f), spec in self.fits.items() if f == fold]
        return pd.DataFrame(rows, columns=["model_id", "group", "fold", "method", "fit"])


def _recipe_folder(spec: MethodSpec) -> str:
    return "learned-" + hashlib.sha256(spec.label.encode()).hexdigest()[:12]


def prepare_learned(dataset: Dataset, model_ids: Sequence[str], specs: Sequence[MethodSpec],
                    run_dir: Path, *, cv: int | None = None, group: str = "model",
                    train: Dataset | None = None, train_spec: str = "", seed: int = 0,
                    cache: MapCache | None = None, dataset_spec: str = "",
                    jobs: int = 1) -> FoldSpecs:
    """Fit every recipe of ``specs`` per fold (``cv``) or once on ``train``; see the module.

    ``jobs`` joblib workers compute the models' feature rows into the cache
    first (the fits then read them).

    Raises
    ------
    ValueError
        Neither or both of ``cv`` and ``train``, no recipe among ``specs``,
        or a fold whose training models give no target.
    """
    if (cv is None) == (train is None):
        raise ValueError("learned recipes: give exactly one of --cv K and --train SPEC")
    recipes = [spec for spec in specs if is_recipe(spec)]
    if not recipes:
        raise ValueError("--cv/--train: no learned recipe among the methods (e.g. "
                         "learned:features=invariant+pose)")
    cache = cache if cache is not None else MapCache()
    ids = list(model_ids)
    if train is None:
        plan = plan_folds(dataset, ids, cv, group, seed)
    else:
        plan = FoldPlan(1, "train", seed, dict.fromkeys(ids, 0), dict.fromkeys(ids, "scored"))
    source = train if train is not None else dataset
    hook = FoldSpecs(plan, training={
        "dataset": source.name, "spec": train_spec if train is not None else dataset_spec,
        "checksum": source.cached_checksum(),
        "models": len(train.ids) if train is not None else len(ids)})
    needed = [parse_feature_set(Recipe.of(spec.params).features) for spec in recipes]
    union = FeatureSet(tuple(g for g in FEATURE_GROUPS if any(g in f.groups for f in needed)),
                       tuple(dict.fromkeys(m for f in needed for m in f.maps)))
    cache_features(source, list(train.ids) if train is not None else ids, union, cache, jobs)
    for spec in recipes:
        recipe = Recipe.of(spec.params)
        for fold in range(plan.k):
            path = run_dir / "fits" / _recipe_folder(spec) / f"fold{fold}.npz"
            if train is None:
                fitted = fit_recipe(dataset, plan.training_ids(fold), recipe, cache=cache,
                                    seed=seed, dataset_spec=dataset_spec)
            else:
                fitted = fit_recipe(train, list(train.ids), recipe, cache=cache, seed=seed,
                                    dataset_spec=train_spec)
            write_fitted(fitted, path)
            params = {**spec.params, "model": str(path), "model_sha256": file_sha256(path),
                      **recipe.__dict__}
            hook.fits[(spec.label, fold)] = replace(spec, params=params, shown_as=spec.label)
    run_dir.mkdir(parents=True, exist_ok=True)
    with atomic_write(run_dir / "folds.csv") as handle:
        hook.table().to_csv(handle, index=False)
    hashes = {i: dataset.load(i).content_hash() for i in ids}
    for (_, fold), fit in hook.fits.items():  # also catches one shape under two ids
        refuse_seen(fit, {hashes[i]: i for i in plan.scored_ids(fold)})
    store_fold_maps(dataset, hook, cache, seed)
    return hook


def _cache_model_features(dataset: Dataset, model_id: str, features: FeatureSet,
                          cache_root: str) -> None:
    model_features(dataset.load(model_id), features, MapCache(cache_root))


def cache_features(dataset: Dataset, model_ids: Sequence[str], features: FeatureSet,
                   cache: MapCache, jobs: int = 1) -> None:
    """Compute every model's feature rows into ``cache`` (``jobs`` joblib workers)."""
    if not cache.enabled:
        return
    if jobs == 1:
        for model_id in model_ids:
            _cache_model_features(dataset, model_id, features, str(cache.root))
        return
    from joblib import Parallel, delayed

    Parallel(n_jobs=jobs)(delayed(_cache_model_features)(dataset, i, features, str(cache.root))
                          for i in model_ids)


def store_fold_maps(dataset: Dataset, hook: FoldSpecs, cache: MapCache, seed: int) -> None:
    """Each fold's predictions from the cached feature rows, stored under the key the runner
    looks up for its fit's spec: the run then computes no feature twice (a fit has computed
    every training model's, and with ``--cv`` every model trains some fold). The values are
    the ``learned`` method's own (:func:`benchmarks.runs.fitting.model_features`)."""
    import time

    from benchmarks.runs.cache import cache_key, code_version
    from saliency.learned import read_model

    code = code_version(LearnedSaliency)
    for (_, fold), fit in hook.fits.items():
        fitted = read_model(fit.params["model"])
        features = parse_feature_set(fitted.features)
        params = fit.resolved_params(seed)
        for model_id in hook.plan.scored_ids(fold):
            model = dataset.load(model_id)
            key = cache_key(LEARNED, LearnedSaliency.map_identity(params), model.content_hash(),
                            code)
            if cache.get(key) is not None:
                continue
            start = time.perf_counter()
            values = fitted.predict(model_features(model, features, cache))
            cache.put(key, values, time.perf_counter() - start)


def refuse_seen(spec: MethodSpec, scored: dict[str, str]) -> None:
    """``ValueError`` when the model file of ``spec`` was fitted on a shape of ``scored``
    (content hash -> model id), naming the file, the models and the training data."""
    from saliency.learned import read_model

    fitted = read_model(spec.params["model"])
    seen = sorted(scored[h] for h in set(fitted.info.get("shape_hashes", ())) & set(scored))
    if seen:
        raise ValueError(
            f"method {spec.label}: {spec.params['model']} was fitted on {len(seen)} of the "
            f"models being scored ({', '.join(seen[:10])}{' ...' if len(seen) > 10 else ''}; "
            f"trained on {fitted.info.get('dataset')!r}, checksum "
            f"{fitted.info.get('checksum')}); score it on other models, or use --cv K")


def check_not_trained_on(dataset: Dataset, model_ids: Sequence[str],
                         specs: Sequence[MethodSpec], folds: FoldSpecs | None) -> None:
    """Refuse what would score a model with a fit that saw it.

    Raises
    ------
    ValueError
        A learned recipe that no fold plan covers (fitting on the scored
        models outside cross-validation), or a ``learned:model=PATH`` whose
        file was fitted on shapes being scored (same content hash), naming
        the file and the models.
    """
    for spec in specs:
        if is_recipe(spec) and (folds is None or not folds.covers(spec)):
            raise ValueError(
                f"method {spec.label}: a learned recipe is fitted and scored only by "
                "cross-validation (--cv K --group model|class) or on another dataset "
                "(--train SPEC); fitting it on the models being scored is refused")
    fixed = [spec for spec in specs if spec.kind == "method" and spec.name == LEARNED
             and spec.params.get("model") and spec.shown_as is None]
    if fixed:
        scored = {dataset.load(i).content_hash(): i for i in model_ids}
        for spec in fixed:
            refuse_seen(spec, scored)
