"""A ``learned`` model file fitted on one shape, for tests that need the method to run."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def fitted_model_file(vertices: np.ndarray, target: np.ndarray, folder: Path) -> str:
    """Fit the default (invariant) feature set of ``vertices`` (N, 3) to ``target`` (N,) in
    [0, 1] and write the model to ``folder/model.npz``; its path."""
    from saliency.geometry import ShapeGeometry
    from saliency.learned import feature_matrix, fit_model, parse_feature_set, write_model

    features = parse_feature_set("invariant")
    matrix = feature_matrix(ShapeGeometry(vertices), features)
    fitted = fit_model(matrix, target, estimator="hgb", target_kind="map",
                       features=features.text(), columns=features.names)
    return str(write_model(fitted, Path(folder) / "model.npz"))
