"""Areas of meshes and of the surfaces point clouds sample: per triangle, per vertex, total.

The one place the project measures area: the SCS and peer methods, the
metrics' Gaussian width (``sigma`` grows with the square root of the
area), surface sampling and the synthetic generator all call these.
"""

from __future__ import annotations

import numba
import numpy as np
from scipy.spatial import cKDTree

from saliency.geometry._row_blocks import kernel_threads

AREA_NEIGHBOURS = 16
"""Neighbours per point used to estimate the sampling density of a point cloud."""


def triangle_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area of each triangle.

    Parameters
    ----------
    vertices : (V, 3) float array
    faces : (F, 3) int array

    Returns
    -------
    (F,) float64 array, in squared vertex units.
    """
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise ValueError(f"faces: expected an (F, 3) array, got shape {faces.shape}")
    if faces.size and not (-len(vertices) <= faces.min() and faces.max() < len(vertices)):
        raise ValueError(f"faces: indices must lie in [-{len(vertices)}, {len(vertices)}), "
                         f"got {faces.min()}..{faces.max()}")
    return _triangle_areas(vertices, faces)


@numba.njit(cache=True, nogil=True)
def _triangle_areas(vertices, faces):  # pragma: no cover - compiled
    """``0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)`` of the corners, bit for bit
    (numpy's cross-product terms, the squares summed left to right), without temporaries."""
    out = np.empty(faces.shape[0])
    for f in range(faces.shape[0]):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        u0 = vertices[b, 0] - vertices[a, 0]
        u1 = vertices[b, 1] - vertices[a, 1]
        u2 = vertices[b, 2] - vertices[a, 2]
        v0 = vertices[c, 0] - vertices[a, 0]
        v1 = vertices[c, 1] - vertices[a, 1]
        v2 = vertices[c, 2] - vertices[a, 2]
        c0 = u1 * v2 - u2 * v1
        c1 = u2 * v0 - u0 * v2
        c2 = u0 * v1 - u1 * v0
        out[f] = 0.5 * np.sqrt((c0 * c0 + c1 * c1) + c2 * c2)
    return out


def vertex_areas(faces: np.ndarray, areas: np.ndarray, n_vertices: int) -> np.ndarray:
    """Barycentric (lumped) area of each vertex: a third of the area of its triangles.

    Parameters
    ----------
    faces : (F, 3) int array
    areas : (F,) float array, the triangle areas (:func:`triangle_areas`)
    n_vertices : int

    Returns
    -------
    (n_vertices,) float64 array, summing to the total area; 0 for a vertex in no triangle.
    """
    faces = np.asarray(faces, dtype=np.int64)
    return np.bincount(faces.ravel(), weights=np.repeat(areas / 3.0, 3), minlength=n_vertices)


def estimated_point_areas(points: np.ndarray, tree: cKDTree | None = None) -> np.ndarray:
    """Area of the surface each point of a cloud stands for, from the points alone.

    ``1 / rho_i``, with the local density ``rho_i`` fitted by least squares
    to ``j = rho_i pi r_ij^2`` over the distances ``r_ij`` to the ``j``-th
    nearest neighbour, ``j = 1..16`` (unbiased for a uniform random sampling
    of a plane). The point-cloud counterpart of :func:`vertex_areas`.

    Parameters
    ----------
    points : (N, 3) float array, N >= 2
    tree : cKDTree, optional
        Prebuilt tree over ``points``.

    Returns
    -------
    (N,) float64 array, in squared point units (0 for a point whose
    neighbours all coincide with it).
    """
    k = min(AREA_NEIGHBOURS, len(points) - 1)
    tree = cKDTree(points) if tree is None else tree
    # queries split over threads: each point's neighbours, ties included, are the same
    distances, _ = tree.query(points, k=k + 1, workers=kernel_threads())
    squared = distances[:, 1:] ** 2
    rank = np.arange(1, k + 1)
    spread = np.sum(squared**2, axis=1)
    count = np.sum(squared * rank, axis=1)
    # duplicated points (all neighbours at distance 0) cover no area of their own
    return np.divide(np.pi * spread, count, out=np.zeros_like(spread), where=count > 0)


def estimated_surface_area(points: np.ndarray, tree: cKDTree | None = None) -> float:
    """Area of the surface a point cloud samples: the sum of :func:`estimated_point_areas`.

    Measured on spheres (Fibonacci, uniform random, icosphere; 1e3–1e4
    points): 1 % to 7 % too large.

    Parameters
    ----------
    points : (N, 3) float array, N >= 2
    tree : cKDTree, optional
        Prebuilt tree over ``points``.

    Returns
    -------
    float, in squared point units (0 when every point is duplicated).
    """
    return float(estimated_point_areas(points, tree).sum())


def surface_area(vertices: np.ndarray, faces: np.ndarray | None) -> float:
    """Area of a mesh (the sum of its triangles), or the estimate for a bare point cloud.

    Parameters
    ----------
    vertices : (V, 3) float array
    faces : (F, 3) int array, or None for a point cloud (:func:`estimated_surface_area`)

    Returns
    -------
    float, in squared input units.
    """
    if faces is not None:
        return float(triangle_areas(vertices, faces).sum())
    return estimated_surface_area(vertices)
