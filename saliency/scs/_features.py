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

FEATURE_SCALINGS = ("raw", "minmax", "rank", "standard", "minmax_joint", "standard_joint")
JOINT_SUFFIX = "_joint"


def scale_channels(values: np.ndarray, mode: str, vector_columns: int = 0) -> np.ndarray:
    """Scale every column of ``values`` the same way.

    The paper does not say how (or whether) it scales its features, and the
    results depend on it strongly, so the choice is a parameter.

    Parameters
    ----------
    values : (N,) or (N, C) float array
    mode : {"raw", "minmax", "rank", "standard", "minmax_joint", "standard_joint"}
        ``"raw"``: unchanged (docs/PROTOCOL.md §1). ``"minmax"``: each column
        to [0, 1] (a constant column becomes 0). ``"rank"``: each column
        replaced by its (tie-averaged) rank, divided by ``N - 1`` (to [0, 1]).
        ``"standard"``: each column z-scored, ``(v - mean) / std`` with the
        population std (a constant column becomes 0); the usual
        preprocessing before a lasso (scikit-learn's ``StandardScaler``).
        ``"<mode>_joint"``: the first ``vector_columns`` columns are the
        components of one vector and share one map (:func:`scale_vectors`),
        the others are scaled by ``<mode>``, column by column.
    vector_columns : int
        How many leading columns form the vector of the ``"_joint"`` modes
        (ignored by the others).

    Returns
    -------
    float64 array of the shape of ``values``.
    """
    values = np.asarray(values, dtype=np.float64)
    if mode not in FEATURE_SCALINGS:
        raise ValueError(
            f"feature_scaling: unknown mode {mode!r}; expected one of {', '.join(FEATURE_SCALINGS)}"
        )
    if mode == "raw":
        return values.copy()
    columns = values.reshape(len(values), -1)
    base = mode.removesuffix(JOINT_SUFFIX)
    if base == "minmax":
        scaled = np.column_stack([minmax(column) for column in columns.T])
    elif base == "rank":
        from scipy.stats import rankdata  # scipy.stats costs a second to import: only here

        scaled = (rankdata(columns, axis=0) - 1.0) / max(len(values) - 1, 1)
    else:
        centred = columns - columns.mean(axis=0)
        spread = centred.std(axis=0)
        # a column constant up to round-off has no spread to divide by
        varies = spread > 1e-12 * np.abs(columns).max(axis=0, initial=0.0)
        scaled = np.divide(centred, spread, out=np.zeros_like(centred), where=varies)
    if mode.endswith(JOINT_SUFFIX) and vector_columns:
        scaled[:, :vector_columns] = scale_vectors(columns[:, :vector_columns], base)
    return scaled.reshape(values.shape)


def scale_vectors(vectors: np.ndarray, mode: str) -> np.ndarray:
    """Scale vector-valued rows by one map shared by their components.

    **[choice]** The paper calls its features rotation invariant; the
    per-axis scalings of :func:`scale_channels` are not (a rotation mixes
    the normal's components, whose per-axis ranges and spreads then
    change). Here the vectors are centred on their mean (which turns with
    them) and divided by one rotation-invariant spread, so that a rotation
    ``Q`` of the input gives ``Q`` times the scaled vectors.

    Parameters
    ----------
    vectors : (N, C) float array
    mode : {"minmax", "standard"}
        ``"minmax"``: divided by twice the largest distance to the mean,
        so that every component lies in [-1/2, 1/2] and spans at most 1,
        the range of a min–max channel. ``"standard"``: divided by the
        root-mean-square spread of one component,
        ``sqrt(mean |v - mean|² / C)``, the rotation-invariant counterpart of
        the per-channel z-score. Vectors that do not vary (up to round-off)
        become 0.

    Returns
    -------
    (N, C) float64 array

    Raises
    ------
    ValueError
        ``mode`` has no rotation-invariant joint form (e.g. ``"rank"``).
    """
    vectors = np.asarray(vectors, dtype=np.float64)
    centred = vectors - vectors.mean(axis=0)
    squared = np.einsum("ij,ij->i", centred, centred)
    if mode == "minmax":
        spread = 2.0 * np.sqrt(squared.max(initial=0.0))
    elif mode == "standard":
        spread = np.sqrt(squared.mean() / vectors.shape[1]) if len(vectors) else 0.0
    else:
        raise ValueError(f"feature_scaling: {mode!r} has no joint (rotation-invariant) form; "
                         "expected minmax or standard")
    if not spread > 1e-12 * np.abs(vectors).max(initial=0.0):
        return np.zeros_like(centred)
    return centred / spread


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
