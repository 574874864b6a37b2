"""Input validation and scale normalisation of raw point sets.

:func:`validate_points` and :func:`validate_faces` check input (a
``ValueError`` naming the argument), :func:`bounding_radius` and
:func:`normalise_scale` give the scale ``R`` every method measures in, and
:func:`canonical_order` an order of the points that does not depend on the
input's, so that a method working in it maps a permuted input to the
permuted map.
"""

from __future__ import annotations

import numpy as np


def column_extremes(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum and maximum of every column of an (N, C) array (N >= 1).

    The same values as ``values.min(axis=0)`` and ``values.max(axis=0)``,
    one pass per column: numpy's axis-0 reduction of a narrow C-ordered
    array runs an inner loop of ``C`` values per row, ~10x slower at C = 3.

    Returns
    -------
    lowest, highest : (C,) arrays of ``values``' dtype
    """
    columns = range(values.shape[1])
    return (np.array([values[:, c].min() for c in columns], dtype=values.dtype),
            np.array([values[:, c].max() for c in columns], dtype=values.dtype))


def canonical_order(points: np.ndarray) -> np.ndarray:
    """Indices that sort the points lexicographically by ``(x, y, z)``.

    A method that works on the points in this order gives the map of a
    permuted cloud as the permuted map exactly, bit for bit (sums,
    tie-breaks and the centroid do not depend on the input order); SCS and
    Leifman do.

    Returns
    -------
    (N,) int64 array
    """
    return np.lexsort(points.T[::-1])


def validate_points(points: np.ndarray, *, min_points: int = 1, name: str = "points") -> np.ndarray:
    """Check a point set and return it as a float64 (N, 3) array.

    Parameters
    ----------
    points : array-like, (N, 3)
    min_points : int
        Fewest points accepted.
    name : str
        How to call the argument in error messages (e.g. a file name).

    Raises
    ------
    ValueError
        Wrong shape, too few points, NaN/inf coordinates, coordinates so
        large that their squares overflow, all points identical, or all
        points on one line.
    """
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(
            f"{name}: expected an N x 3 array of coordinates, got shape {points.shape}"
        )
    if len(points) == 0:
        raise ValueError(f"{name}: the point cloud is empty")
    if len(points) < min_points:
        raise ValueError(f"{name}: {len(points)} points, fewer than the {min_points} required")
    bad = ~np.isfinite(points).all(axis=1)
    if bad.any():
        raise ValueError(
            f"{name}: {int(bad.sum())} point(s) have NaN or infinite coordinates "
            f"(first at index {int(np.flatnonzero(bad)[0])})"
        )
    # sums of squared differences over all points (distances, covariances) must stay finite
    limit = np.sqrt(np.finfo(np.float64).max / (12.0 * len(points)))
    largest = float(np.abs(points).max())
    if largest > limit:
        raise ValueError(
            f"{name}: coordinates up to {largest:.3g} are too large: their squares overflow "
            f"float64 (limit {limit:.3g} for {len(points)} points); rescale the input"
        )
    if len(points) > 1:
        centred = points - points.mean(axis=0)
        singular = np.linalg.svd(centred[:: max(1, len(points) // 100_000)], compute_uv=False)
        extent = singular[0]
        if extent <= 1e-12 * max(1.0, np.abs(points).max()):
            raise ValueError(f"{name}: all {len(points)} points are identical")
        if singular[1] <= 1e-9 * extent:
            raise ValueError(f"{name}: all points lie on one line (the cloud is collinear)")
    return points


def bounding_radius(points: np.ndarray) -> float:
    """Largest distance from the centroid, ``R`` in the protocol.

    Parameters
    ----------
    points : (N, 3) float array

    Returns
    -------
    float, in the units of ``points``.
    """
    centred = points - points.mean(axis=0)
    return float(np.sqrt((centred**2).sum(axis=1).max()))


def normalise_scale(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre on the centroid and divide by the bounding radius.

    Returns
    -------
    normalised : (N, 3) float64 array
        Points with centroid 0 and bounding radius 1.
    radius : float
        The bounding radius ``R`` of the input, in input units.
    """
    radius = bounding_radius(points)
    return (points - points.mean(axis=0)) / radius, radius


def validate_faces(
    faces: np.ndarray | None, n_points: int, *, name: str = "faces"
) -> np.ndarray | None:
    """Check triangles over ``n_points`` points and return them as int64 (F, 3), or None.

    Parameters
    ----------
    faces : array-like (F, 3) of vertex indices, or None
    n_points : int
        Number of points the indices refer to.
    name : str
        How to call the argument in error messages.

    Raises
    ------
    ValueError
        Indices that are not whole numbers, a shape other than (F, 3), or
        indices outside ``0..n_points - 1``.
    """
    if faces is None:
        return None
    given = np.asarray(faces)
    if given.size and not np.issubdtype(given.dtype, np.integer):
        if not (np.isfinite(given).all() and np.all(given == np.round(given))):
            raise ValueError(f"{name}: vertex indices must be whole numbers")
    faces = given.astype(np.int64)
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise ValueError(f"{name}: expected F x 3 triangles, got shape {faces.shape}")
    if len(faces) and (faces.min() < 0 or faces.max() >= n_points):
        raise ValueError(
            f"{name}: index vertices outside 0..{n_points - 1} "
            f"(min {faces.min()}, max {faces.max()})"
        )
    return faces
