"""Fitting a learned method on a dataset: the stage beside the one-way flow that reads ground truth.

:func:`fit_recipe` walks the training models, computes each one's feature
rows (cached: the geometric and pose columns under the map cache, keyed
like a map on the model's content and the ``saliency`` code; stacked maps
*are* maps, under the very keys the runner uses, so a fit and a run share
them), draws at most :data:`ROWS_PER_MODEL` rows per model (seeded by the
seed and the model's content, so the draw does not depend on the order of
the models), weighs every model the same in total, and fits
:func:`saliency.learned.fit_model`. The model file records the training
dataset, its checksum, the model ids and the content hash of every training
shape (:func:`benchmarks.runs.cross_validation.check_not_trained_on` refuses
to score those shapes with it).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from benchmarks.runs.cache import MapCache, cache_key, code_version
from datasets.io import write_json
from datasets.model import Dataset, Model
from saliency import METHODS, make_method
from saliency.geometry import ShapeGeometry
from saliency.learned import (
    FeatureSet,
    LearnedModel,
    LearnedSaliency,
    feature_matrix,
    fit_model,
    parse_feature_set,
    write_model,
)

ROWS_PER_MODEL = 2000
"""Training rows drawn per model (all positives are kept for target ``positives``)."""
NOT_CROSS_VALIDATED = "not cross-validated"
"""A card's ``cross_validated`` without scores (``pcsal fit --cv-folds 0``, a run's fold fit)."""


@dataclass(frozen=True)
class Recipe:
    """What to fit: the feature set, the target and the estimator (a ``learned`` spec's)."""

    features: str = "invariant"
    target: str = "map"
    estimator: str = "hgb"

    @classmethod
    def of(cls, params: dict[str, Any]) -> Recipe:
        """The recipe of ``learned`` spec parameters (defaults filled in)."""
        return cls(**LearnedSaliency(**params).recipe())


def model_features(model: Model, features: FeatureSet, cache: MapCache) -> np.ndarray:
    """(N, F) feature matrix of ``model``'s points, via the cache (see the module docstring).

    The same values as :func:`saliency.learned.feature_matrix` (stacked maps
    with each method's defaults, as the ``learned`` method computes them), so
    a prediction from them is the method's map.
    """
    content = model.content_hash()
    code = code_version(LearnedSaliency)
    shape = None

    def geometry() -> ShapeGeometry:
        nonlocal shape
        if shape is None:
            shape = ShapeGeometry(model.points, model.point_faces)
        return shape

    blocks = []
    for group in features.groups:
        key = cache_key(f"learned-features:{group}", {}, content, code)
        hit = cache.get(key)
        if hit is None:
            block = feature_matrix(geometry(), FeatureSet((group,)))
            cache.put(key, block, 0.0)
        else:
            block = hit.values.reshape(model.points.shape[0], -1)
        blocks.append(block)
    for name in features.maps:
        spec_params = make_method(name).get_params()  # the defaults, as the method stacks them
        key = cache_key(name, spec_params, content, code_version(METHODS[name]))
        hit = cache.get(key)
        if hit is None:
            try:
                values = make_method(name, **spec_params).compute(
                    model.points, model.point_faces, geometry=geometry())
            except ValueError as exc:
                raise ValueError(f"features: the stacked map of {name!r} is missing for model "
                                 f"{model.id}: {exc}") from None
            cache.put(key, values, 0.0)
        else:
            values = hit.values
        blocks.append(np.asarray(values, dtype=np.float64)[:, None])
    return np.hstack(blocks)


def point_targets(model: Model, target: str, dataset_name: str) -> np.ndarray:
    """(N,) target of every point: the ground-truth map or 1 at the positives, 0 elsewhere.

    Points that are not the vertices take their nearest vertex's value.

    Raises
    ------
    ValueError
        The dataset has no such target (no ground truth, no positives).
    """
    if target == "map":
        if model.ground_truth is None:
            raise ValueError(f"target map: model {model.id} of dataset {dataset_name!r} has no "
                             "ground-truth map")
        values = np.asarray(model.ground_truth, dtype=np.float64)
    else:
        positives = model.positives
        if positives is None or len(positives) == 0:
            raise ValueError(f"target positives: model {model.id} of dataset {dataset_name!r} "
                             "has no positives (selected or fixated vertices)")
        values = np.zeros(model.n_vertices)
        values[np.asarray(positives, dtype=np.int64)] = 1.0
    if model.points.shape == model.vertices.shape and np.array_equal(model.points,
                                                                      model.vertices):
        return values
    return values[cKDTree(model.vertices).query(model.points)[1]]


def _drawn_rows(model: Model, target: np.ndarray, kind: str, seed: int) -> np.ndarray:
    n = len(target)
    rng = np.random.default_rng([seed, int(model.content_hash(), 16) % (1 << 63)])
    if n <= ROWS_PER_MODEL:
        return np.arange(n)
    if kind == "positives":
        positives = np.flatnonzero(target > 0)
        others = np.flatnonzero(target == 0)
        chosen = rng.choice(others, max(ROWS_PER_MODEL - len(positives), 0), replace=False)
        return np.sort(np.concatenate([positives, chosen]))
    return np.sort(rng.choice(n, ROWS_PER_MODEL, replace=False))


def training_rows(dataset: Dataset, model_ids: list[str], recipe: Recipe, cache: MapCache,
                  seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """Stacked feature rows, targets, weights and the shapes' content hashes of ``model_ids``.

    Returns
    -------
    matrix : (M, F) float64; target : (M,) float64; weights : (M,) float64, each model's sum 1;
    hashes : list of str, one per model
    """
    features = parse_feature_set(recipe.features)
    matrices, targets, weights, hashes = [], [], [], []
    for model_id in model_ids:
        model = dataset.load(model_id)
        target = point_targets(model, recipe.target, dataset.name)
        rows = _drawn_rows(model, target, recipe.target, seed)
        matrices.append(model_features(model, features, cache)[rows])
        targets.append(target[rows])
        weights.append(np.full(len(rows), 1.0 / len(rows)))
        hashes.append(model.content_hash())
    return np.vstack(matrices), np.concatenate(targets), np.concatenate(weights), hashes


def fit_recipe(dataset: Dataset, model_ids: list[str], recipe: Recipe, *, cache: MapCache,
               seed: int = 0, dataset_spec: str = "") -> LearnedModel:
    """Fit ``recipe`` on the models ``model_ids`` of ``dataset`` (deterministic under ``seed``)."""
    if not model_ids:
        raise ValueError("fit: no training models")
    matrix, target, weights, hashes = training_rows(dataset, model_ids, recipe, cache, seed)
    features = parse_feature_set(recipe.features)
    info = {"dataset": dataset.name, "dataset_spec": dataset_spec,
            "checksum": dataset.cached_checksum(), "model_ids": list(model_ids),
            "shape_hashes": hashes}
    return fit_model(matrix, target, estimator=recipe.estimator, target_kind=recipe.target,
                     features=features.text(), columns=features.names, weights=weights,
                     seed=seed, info=info)


def _json_ready(value: Any) -> Any:
    """``value`` with NaN as None and other non-JSON values as text (strict JSON)."""
    if isinstance(value, dict):
        return {str(key): _json_ready(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(item) for item in value]
    if isinstance(value, float | np.floating):
        return None if np.isnan(value) else float(value)
    if isinstance(value, np.integer):
        return int(value)
    if value is None or isinstance(value, str | int | bool):
        return value
    return str(value)


def card_path(model_path: str | os.PathLike) -> Path:
    """``MODEL.npz`` -> ``MODEL.card.json``."""
    path = Path(model_path)
    return path.with_name(path.name.removesuffix(".npz") + ".card.json")


def write_fitted(model: LearnedModel, path: str | os.PathLike,
                 cv_scores: dict[str, Any] | None = None) -> tuple[Path, Path]:
    """Write the model file and its card (features with their invariance, the training data
    and its checksum, the pcsal version, the importances and the cross-validated scores:
    ``cv_scores``, :func:`benchmarks.runs.fit_validation.cross_validate_recipe`'s entry, or
    None for :data:`NOT_CROSS_VALIDATED`). A NaN (the standard error of one model) is
    written as null."""
    written = write_model(model, path)
    features = parse_feature_set(model.features)
    training = {key: value for key, value in model.info.items() if key != "shape_hashes"}
    card = {
        "model": written.name,
        "pcsal": model.pcsal,
        "estimator": model.estimator,
        "target": model.target,
        "features": model.features,
        "rotation_invariant": features.rotation_invariant,
        "columns": [{"name": c.name, "invariant": c.invariant, "set": c.group}
                    for c in features.columns],
        "training": {**training, "n_models": len(model.info.get("model_ids", []))},
        "importances": model.importances(),
        "cross_validated": NOT_CROSS_VALIDATED if cv_scores is None else cv_scores,
    }
    card_file = card_path(written)
    write_json(card_file, _json_ready(card), indent=2)
    return written, card_file
