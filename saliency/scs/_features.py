"""The 5-D per-point features of SCS and the neighbourhood descriptors (docs/PROTOCOL.md §1 step 2).

``F_j = (nx, ny, nz, K, d)``: the oriented PCA normal, the quadric Gaussian
curvature and the global-rarity term ``d`` (eqs. 6–7); a neighbourhood's
descriptor is the mean of its points' features (eq. 5). The geometry (normals,
curvature, neighbourhood means) lives in :mod:`saliency.geometry`; this module
holds what is specific to the features: channel scaling and ``d``.
"""

from __future__ import annotations

import numpy as np

from saliency.base import minmax

FEATURE_SCALINGS = ("raw", "minmax", "rank", "standard")


def scale_channels(values: np.ndarray, mode: str) -> np.ndarray:
    """Scale every column of ``values`` the same way.

    The paper does not say how (or whether) it scales its features, and the
    results depend on it strongly, so the choice is a parameter.

    Parameters
    ----------
    values : (N,) or (N, C) float array
    mode : {"raw", "minmax", "rank", "standard"}
        ``"raw"``: unchanged (docs/PROTOCOL.md §1). ``"minmax"``: each column
        to [0, 1] (a constant column becomes 0). ``"rank"``: each column
        replaced by its (tie-averaged) rank, divided by ``N - 1`` (to [0, 1]).
        ``"standard"``: each column z-scored, ``(v - mean) / std`` with the
        population std (a constant column becomes 0); the usual
        preprocessing before a lasso (scikit-learn's ``StandardScaler``).

    Returns
    -------
    float64 array of the shape of ``values``.
    """
    values = np.asarray(values, dtype=np.float64)
    if mode == "raw":
        return values.copy()
    columns = values.reshape(len(values), -1)
    if mode == "minmax":
        scaled = np.column_stack([minmax(column) for column in columns.T])
    elif mode == "rank":
        from scipy.stats import rankdata  # scipy.stats costs a second to import: only here

        scaled = (rankdata(columns, axis=0) - 1.0) / max(len(values) - 1, 1)
    elif mode == "standard":
        centred = columns - columns.mean(axis=0)
        spread = centred.std(axis=0)
        # a column constant up to round-off has no spread to divide by
        varies = spread > 1e-12 * np.abs(columns).max(axis=0, initial=0.0)
        scaled = np.divide(centred, spread, out=np.zeros_like(centred), where=varies)
    else:
        raise ValueError(
            f"feature_scaling: unknown mode {mode!r}; expected one of {', '.join(FEATURE_SCALINGS)}"
        )
    return scaled.reshape(values.shape)


def global_rarity(local_means: np.ndarray, global_mean: np.ndarray) -> np.ndarray:
    """Global rarity ``d_i = |F̄_i[:4] - F̄_g[:4]|`` (eqs. 6–7).

    The distance of each neighbourhood's mean of the first four features to
    their global mean.

    Parameters
    ----------
    local_means : (N, 4) float array
        Neighbourhood means of the first four features (normal, curvature).
    global_mean : (4,) float array
        Mean of the same four features over all points.

    Returns
    -------
    (N,) float64 array, Euclidean distance (units of the features).
    """
    return np.linalg.norm(np.asarray(local_means) - np.asarray(global_mean), axis=1)
