"""Stability of a saliency map under a perturbation of its input: no ground truth needed.

Two maps of the same shape are compared at corresponding surface points: the
map a method gave the clean shape, and the map it gave a perturbed version
(noisy, subsampled, resampled, rotated, or a range scan of it). When the
perturbed map lives on other points than the clean one (a range scan), the
clean map is first carried to those points with :func:`values_at_points`
(the nearest clean vertex) or :func:`values_at_vertices` (a known
correspondence, e.g. the vertex a scan ray hit).

* :func:`map_stability`: Pearson and Spearman correlation of two maps over
  the same points, the keys of :data:`STABILITY_KEYS`.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from metrics.lcc import lcc
from metrics.validation import as_indices, as_map, check_same_length

STABILITY_KEYS = ("stability_pearson", "stability_spearman")
"""Keys :func:`map_stability` returns."""


def map_stability(clean_map: np.ndarray, perturbed_map: np.ndarray) -> dict[str, float]:
    """How alike a perturbed map is to the clean map at the same points.

    Parameters
    ----------
    clean_map : (N,) float array
        The method's map on the clean input, at the N comparison points.
    perturbed_map : (N,) float array
        The method's map on the perturbed input, at the same N points, in
        the same order.

    Returns
    -------
    dict[str, float]
        ``stability_pearson``: Pearson r (linear agreement, in [-1, 1]);
        ``stability_spearman``: Spearman ρ, Pearson r of the ranks with ties
        given their mean rank (agreement of the orderings, invariant to any
        increasing transform of either map). Both are 1 for identical maps.
        A constant map has no ordering to correlate: two constant maps
        (a method that gives no contrast either way) count as perfectly
        stable, 1; one constant map against a varying one scores 0 (as
        :func:`metrics.lcc`).

    Raises
    ------
    ValueError
        Not 1-D, fewer than two values, NaN or inf, or different lengths.
    """
    clean = as_map(clean_map, "clean_map")
    perturbed = as_map(perturbed_map, "perturbed_map")
    check_same_length(clean, perturbed, ("clean_map", "perturbed_map"))
    if np.ptp(clean) == 0 and np.ptp(perturbed) == 0:
        return dict.fromkeys(STABILITY_KEYS, 1.0)
    from scipy.stats import rankdata  # scipy.stats costs a second to import: only here

    return {
        "stability_pearson": lcc(perturbed, clean),
        "stability_spearman": lcc(rankdata(perturbed), rankdata(clean)),
    }


def values_at_points(
    vertex_map: np.ndarray, vertices: np.ndarray, points: np.ndarray
) -> np.ndarray:
    """A per-vertex map read at arbitrary surface points, from each point's nearest vertex.

    Parameters
    ----------
    vertex_map : (V,) float array
        Values at ``vertices``.
    vertices : (V, 3) float array
        Where the values are (the clean shape).
    points : (N, 3) float array
        Where the values are wanted (same units and frame as ``vertices``).

    Returns
    -------
    (N,) float64 array
        ``vertex_map`` at the nearest vertex of each point (Euclidean).

    Raises
    ------
    ValueError
        ``vertices`` or ``points`` not (·, 3), or ``vertex_map`` not one
        value per vertex.
    """
    vertices = _as_coordinates(vertices, "vertices")
    points = _as_coordinates(points, "points")
    values = as_map(vertex_map, "vertex_map", min_length=1)
    if len(values) != len(vertices):
        raise ValueError(
            f"vertex_map has {len(values)} values but there are {len(vertices)} vertices"
        )
    _, nearest = cKDTree(vertices).query(points, k=1)
    return values[nearest]


def values_at_vertices(vertex_map: np.ndarray, vertex_indices: np.ndarray) -> np.ndarray:
    """A per-vertex map read through a known correspondence (point i <-> vertex ``indices[i]``).

    Parameters
    ----------
    vertex_map : (V,) float array
    vertex_indices : (N,) int array
        0-based vertex of each comparison point (e.g.
        :attr:`datasets.range_scans.RangeScan.hit_vertices`).

    Returns
    -------
    (N,) float64 array

    Raises
    ------
    ValueError
        An index outside ``0 .. V-1`` or an empty index list.
    """
    values = as_map(vertex_map, "vertex_map", min_length=1)
    return values[as_indices(vertex_indices, len(values), "vertex_indices")]


def _as_coordinates(array: np.ndarray, name: str) -> np.ndarray:
    array = np.asarray(array, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(f"{name}: expected an (N, 3) array of coordinates, got {array.shape}")
    return array
