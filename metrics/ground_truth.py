"""Saliency maps built from selected points: the ground-truth and human maps of docs/PROTOCOL.md §3.

``m(v) = sum_k c_k exp(-g(v, k)^2 / (2 sigma^2))`` over the distinct selected
vertices ``k`` with selection counts ``c_k`` (summed over participants), ``g``
the geodesic distance truncated at ``3 sigma`` (vertices farther away get no
weight), ``sigma = 0.01 sqrt(surface area)``, then min–max scaled to
[0, 1]. This is the map Tasse et al.'s code builds for the human baseline.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy import sparse

from metrics.geodesic import GeodesicMethod, truncated_geodesic_distances
from metrics.surface import as_surface, surface_area
from metrics.validation import as_participants, min_max

SIGMA_PER_SQRT_AREA = 0.01
"""Default Gaussian width relative to the square root of the surface area."""
TRUNCATION = 3.0
"""Gaussians are cut off beyond this many sigmas of geodesic distance."""


def default_sigma(mesh: Any) -> float:
    """``0.01 * sqrt(surface area)``, in vertex units.

    Point clouds use the estimated area of :func:`metrics.surface.surface_area`.
    """
    vertices, faces = as_surface(mesh)
    return SIGMA_PER_SQRT_AREA * float(np.sqrt(surface_area(vertices, faces)))


def geodesic_gaussians(
    mesh: Any,
    sources: np.ndarray | Sequence[int],
    sigma: float,
    *,
    method: GeodesicMethod | None = None,
) -> sparse.csr_matrix:
    """Truncated geodesic Gaussian of each source vertex, one sparse row per source.

    Computing these once per distinct selected vertex and combining rows with
    different counts (:func:`map_from_counts`) builds any number of maps
    without recomputing geodesics.

    Parameters
    ----------
    mesh : (vertices, faces) tuple or object with ``.vertices``/``.faces``
    sources : (S,) int array
        Distinct source vertices (0-based).
    sigma : float
        Gaussian width, in the units of the vertices.
    method : {"exact", "heat", "graph"} or None
        Geodesic method (see :mod:`metrics.geodesic`).

    Returns
    -------
    (S, V) scipy.sparse.csr_matrix
        ``exp(-g^2 / (2 sigma^2))`` for the vertices within ``3 sigma``.
    """
    if not np.isfinite(sigma) or sigma <= 0:
        raise ValueError(f"sigma must be positive and finite, got {sigma}")
    weights = truncated_geodesic_distances(mesh, sources, TRUNCATION * sigma, method=method)
    weights.data = np.exp(-(weights.data**2) / (2.0 * sigma**2))
    return weights


def map_from_counts(weights: sparse.csr_matrix, counts: np.ndarray) -> np.ndarray:
    """``min_max(counts @ weights)``: a map from per-source selection counts.

    Parameters
    ----------
    weights : (S, V) sparse matrix from :func:`geodesic_gaussians`
    counts : (S,) or (S, M) array
        Selection count of each source (M maps at once when 2-D).

    Returns
    -------
    (V,) or (M, V) float64 array, each map min–max scaled to [0, 1]
    """
    counts = np.asarray(counts, dtype=np.float64)
    raw = np.asarray(weights.T @ counts).T  # (V,) or (M, V)
    if raw.ndim == 1:
        return min_max(raw)
    low = raw.min(axis=1, keepdims=True)
    span = raw.max(axis=1, keepdims=True) - low
    return np.divide(raw - low, span, out=np.zeros_like(raw), where=span > 0)


def saliency_from_points(
    mesh: Any,
    selected_by_participant: Sequence[np.ndarray | Sequence[int]],
    *,
    sigma: float | None = None,
    method: GeodesicMethod | None = None,
) -> np.ndarray:
    """The ground-truth (or human) map built from participants' selected vertices.

    Parameters
    ----------
    mesh : (vertices, faces) tuple or object with ``.vertices``/``.faces``
        ``faces`` may be None: graph geodesics on the 8-nearest-neighbour
        graph and an estimated area (see :mod:`metrics.geodesic`).
    selected_by_participant : sequence of (K_u,) int arrays
        Each participant's selected vertices (0-based). A vertex chosen by
        several participants (or twice by one) counts that many times.
    sigma : float, optional
        Gaussian width in vertex units; default ``0.01 sqrt(surface area)``.
    method : {"exact", "heat", "graph"} or None
        Geodesic method; None means exact for meshes, graph for point clouds.

    Returns
    -------
    (V,) float64 array in [0, 1]
        1 at the most selected neighbourhood, 0 beyond ``3 sigma`` of every
        selected vertex.

    Raises
    ------
    ValueError
        Bad mesh, no participants, an empty or out-of-range selection,
        ``sigma`` not positive.
    """
    vertices, faces = as_surface(mesh)
    selections = as_participants(selected_by_participant, len(vertices), "selected_by_participant")
    if sigma is None:
        sigma = default_sigma((vertices, faces))
    distinct, counts = np.unique(np.concatenate(selections), return_counts=True)
    weights = geodesic_gaussians((vertices, faces), distinct, sigma, method=method)
    return map_from_counts(weights, counts)
