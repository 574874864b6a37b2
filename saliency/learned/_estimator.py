"""``learned``: the map a fitted model file predicts from the shape's features.

The method only predicts: it reads a model file (:func:`read_model`),
computes the features the file names on the shape, and returns the model's
output. It never sees ground truth; fitting is its own stage
(``pcsal fit``, or ``pcsal run --cv K`` / ``--train SPEC``, which fit one
file per fold in the benchmark layer and run this method with it).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from saliency.base import SaliencyMethod
from saliency.geometry import ShapeGeometry
from saliency.learned._features import feature_matrix, feature_set_text, parse_feature_set
from saliency.learned._model import ESTIMATORS, TARGETS, LearnedModel, file_sha256, read_model
from saliency.params import Constraint, Options

MODEL_SUFFIX = ".npz"


class ModelPath(Constraint):
    """A path to a model file (text ending in ``.npz``)."""

    def is_satisfied_by(self, value: Any) -> bool:
        return isinstance(value, str) and value.endswith(MODEL_SUFFIX) and len(value) > 4

    def parse(self, text: str) -> str:
        if not self.is_satisfied_by(text):
            raise ValueError(text)
        return text

    def __str__(self) -> str:
        return f"a model file path ending in {MODEL_SUFFIX}"


class Sha256(Constraint):
    """64 lower-case hex digits."""

    def is_satisfied_by(self, value: Any) -> bool:
        return isinstance(value, str) and re.fullmatch(r"[0-9a-f]{64}", value) is not None

    def parse(self, text: str) -> str:
        if not self.is_satisfied_by(text):
            raise ValueError(text)
        return text

    def __str__(self) -> str:
        return "a SHA-256 (64 hex digits)"


class FeatureSetText(Constraint):
    """A feature set in its canonical text (``invariant``, ``invariant+pose``, ...)."""

    def is_satisfied_by(self, value: Any) -> bool:
        if not isinstance(value, str):
            return False
        try:
            return feature_set_text(value) == value
        except ValueError:
            return False

    def parse(self, text: str) -> str:
        return feature_set_text(text)

    def __str__(self) -> str:
        return "a feature set such as invariant, invariant+pose or invariant+maps:lee+cs"


class LearnedSaliency(SaliencyMethod):
    """Per-point prediction of a fitted model file (the learned baselines).

    Parameters
    ----------
    model : str, optional
        Path of a model file (``pcsal fit -o MODEL.npz``). Required to
        compute; without it the spec is a *recipe* that ``pcsal run --cv K``
        or ``--train SPEC`` fits per fold.
    model_sha256 : str, optional
        The file's SHA-256. Filled from the file by :meth:`get_params` (so
        the map cache and the result tables tell two fits at one path
        apart); a given value that the file no longer has is an error.
    features : str, optional
        Feature set (:mod:`saliency.learned._features`). With ``model``:
        checked against the file's (error naming both); without: what a
        fit of this recipe uses (default ``invariant``).
    target : {"map", "positives"}, optional
        What the fit regresses: the ground-truth map, or whether a vertex is
        a positive. Checked against the file like ``features``; a recipe's
        default is ``map``.
    estimator : {"hgb", "linear"}, optional
        Gradient-boosted trees or a (logistic) linear model; checked like
        ``features``; a recipe's default is ``hgb``.
    """

    name = "learned"
    min_points = 32
    _parameter_constraints: ClassVar[dict[str, list]] = {
        "model": [ModelPath(), None],
        "model_sha256": [Sha256(), None],
        "features": [FeatureSetText(), None],
        "target": [Options(TARGETS), None],
        "estimator": [Options(ESTIMATORS), None],
    }
    RECIPE_DEFAULTS: ClassVar[dict[str, str]] = {
        "features": "invariant", "target": "map", "estimator": "hgb"}

    def __init__(self, model: str | None = None, model_sha256: str | None = None,
                 features: str | None = None, target: str | None = None,
                 estimator: str | None = None):
        self.model = model
        self.model_sha256 = model_sha256
        self.features = features
        self.target = target
        self.estimator = estimator

    def get_params(self) -> dict[str, Any]:
        params = super().get_params()
        if isinstance(params["model"], str) and params["model_sha256"] is None and Path(
                params["model"]).is_file():
            params["model_sha256"] = file_sha256(params["model"])
        return params

    @classmethod
    def map_identity(cls, params: dict[str, Any]) -> dict[str, Any]:
        """``params`` without the model file's path when its SHA-256 is known: the
        content decides the map, so a fit copied or written to another folder
        (each ``pcsal fit`` validates in a scratch folder) keeps its cached maps."""
        if params.get("model_sha256") is None:
            return params
        return {key: value for key, value in params.items() if key != "model"}

    def recipe(self) -> dict[str, str]:
        """features, target and estimator of a fit, defaults filled in."""
        return {key: getattr(self, key) or default for key, default in self.RECIPE_DEFAULTS.items()}

    def fitted_model(self) -> LearnedModel:
        """The model file, read and checked against this method's parameters.

        Raises
        ------
        ValueError
            No ``model``; a corrupt file or another pcsal version
            (:func:`read_model`); a file whose SHA-256, feature set, target or
            estimator is not the one asked for, or whose columns are not the
            ones this version computes for its feature set (both named).
        """
        if self.model is None:
            raise ValueError(
                "method 'learned': no model file (model=PATH.npz); fit one with `pcsal fit`, "
                "or let `pcsal run --cv K` or `--train SPEC` fit one per fold")
        path = Path(self.model)
        loaded = read_model(path)
        if self.model_sha256 is not None and file_sha256(path) != self.model_sha256:
            raise ValueError(f"learned model {path}: its SHA-256 is {file_sha256(path)}, not "
                             f"the {self.model_sha256} asked for (the file changed)")
        for key, found in (("features", loaded.features), ("target", loaded.target),
                           ("estimator", loaded.estimator)):
            wanted = getattr(self, key)
            if wanted is not None and wanted != found:
                raise ValueError(f"learned model {path}: fitted with {key} {found!r}, but "
                                 f"{key} {wanted!r} was asked for")
        expected = parse_feature_set(loaded.features).names
        if loaded.columns != expected:
            raise ValueError(f"learned model {path}: its columns {loaded.columns} are not the "
                             f"columns of feature set {loaded.features!r} in this pcsal "
                             f"({expected})")
        return loaded

    def _compute(self, shape: ShapeGeometry) -> np.ndarray:
        fitted = self.fitted_model()
        matrix = feature_matrix(shape, parse_feature_set(fitted.features))
        return fitted.predict(matrix)
