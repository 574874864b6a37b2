"""Points a method runs on, and the way back to the mesh vertices.

* :func:`sample_surface`: area-weighted uniform samples on a triangle mesh.
* :func:`subsample_indices`: a random subset of points (robustness studies).
* :func:`add_noise`: isotropic Gaussian noise whose σ is a fraction of the
  mean nearest-neighbour distance (the paper's Fig. 9 uses 30 %).
* :class:`PointTransfer`: carries a per-point map back to the vertices,
  either from the nearest point or by inverse-distance weighting over the
  ``k`` nearest points (the default, ``k = 4``). Evaluation is per mesh
  vertex (docs/PROTOCOL.md §2), so a map computed on resampled points is always
  transferred before scoring. Transfer uses the points' *clean* positions
  (before noise): noise perturbs what the method sees, not where its values
  belong.

Every random choice takes a seed (an int or a :class:`numpy.random.SeedSequence`).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from saliency.geometry import triangle_areas

Seed = int | np.random.SeedSequence

TRANSFERS = ("idw", "nearest")


def _check_fraction(value: float, name: str, *, allow_zero: bool) -> float:
    value = float(value)
    low_ok = value >= 0 if allow_zero else value > 0
    if not np.isfinite(value) or not low_ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be a finite number {bound}, got {value!r}")
    return value


def sample_surface(
    vertices: np.ndarray, faces: np.ndarray, n_points: int, seed: Seed = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Area-weighted uniform random samples on a triangle mesh.

    Parameters
    ----------
    vertices : (V, 3) float array
    faces : (F, 3) int array
    n_points : int
        Number of samples, >= 1.
    seed : int or SeedSequence

    Returns
    -------
    points : (n_points, 3) float64 array
        Sample positions (same units as ``vertices``).
    face_index : (n_points,) int64 array
        The triangle each sample lies on.

    Raises
    ------
    ValueError
        No faces, ``n_points`` < 1, or a mesh of zero area.
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    if faces is None or len(faces) == 0:
        raise ValueError("faces: surface sampling needs a triangle mesh, got no faces")
    faces = np.asarray(faces, dtype=np.int64)
    if int(n_points) < 1:
        raise ValueError(f"n_points must be >= 1, got {n_points!r}")
    areas = triangle_areas(vertices, faces)
    total = areas.sum()
    if not total > 0:
        raise ValueError("faces: the mesh has zero surface area")
    rng = np.random.default_rng(seed)
    face_index = rng.choice(len(faces), size=int(n_points), p=areas / total)
    # uniform in a triangle: fold the unit square onto the triangle
    u, v = rng.random(int(n_points)), rng.random(int(n_points))
    outside = u + v > 1
    u[outside], v[outside] = 1 - u[outside], 1 - v[outside]
    tri = vertices[faces[face_index]]
    points = tri[:, 0] + u[:, None] * (tri[:, 1] - tri[:, 0]) + v[:, None] * (tri[:, 2] - tri[:, 0])
    return points, face_index.astype(np.int64)


def subsample_indices(n_points: int, fraction: float, seed: Seed = 0) -> np.ndarray:
    """Sorted indices of a uniform random subset keeping ``fraction`` of ``n_points``.

    At least one point is kept; ``fraction = 1`` keeps all of them.

    Returns
    -------
    (round(fraction * n_points),) int64 array, increasing.
    """
    fraction = _check_fraction(fraction, "subsample", allow_zero=False)
    if fraction > 1:
        raise ValueError(f"subsample is the fraction of points kept, in (0, 1]; got {fraction}")
    keep = max(1, round(fraction * n_points))
    rng = np.random.default_rng(seed)
    return np.sort(rng.choice(n_points, size=keep, replace=False)).astype(np.int64)


def mean_nearest_neighbour_distance(points: np.ndarray) -> float:
    """Mean distance from each point to its nearest other point (input units).

    Raises
    ------
    ValueError
        Fewer than two points.
    """
    points = np.asarray(points, dtype=np.float64)
    if len(points) < 2:
        raise ValueError(
            f"points: need at least 2 points for a nearest-neighbour distance, got {len(points)}"
        )
    distances, _ = cKDTree(points).query(points, k=2)
    return float(distances[:, 1].mean())


def add_noise(points: np.ndarray, fraction: float, seed: Seed = 0) -> np.ndarray:
    """Add isotropic Gaussian noise, σ = ``fraction`` x mean nearest-neighbour distance.

    σ is the standard deviation of each coordinate's displacement (so the
    expected displacement length is about 1.6 σ).

    Parameters
    ----------
    points : (N, 3) float array
    fraction : float
        >= 0; 0.3 is the paper's Fig. 9 setting. 0 returns a copy.
    seed : int or SeedSequence

    Returns
    -------
    (N, 3) float64 array
    """
    fraction = _check_fraction(fraction, "noise", allow_zero=True)
    points = np.asarray(points, dtype=np.float64)
    if fraction == 0:
        return points.copy()
    sigma = fraction * mean_nearest_neighbour_distance(points)
    return points + np.random.default_rng(seed).normal(0.0, sigma, size=points.shape)


class PointTransfer:
    """Maps a per-point map to a per-vertex map.

    Each vertex takes the value of its nearest point (``method="nearest"``)
    or the inverse-distance weighted mean over its ``k`` nearest points
    (``method="idw"``, weights ``1 / d``; a vertex that coincides with a
    point takes that point's value). Precomputed once; calling it is a
    gather and a weighted sum. Picklable.

    Parameters
    ----------
    vertices : (V, 3) float array
        Where the values are wanted.
    point_positions : (N, 3) float array
        Where the map's values are (clean positions, before any noise).
    method : {"idw", "nearest"}
    k : int
        Neighbours for ``"idw"`` (clipped to N).
    """

    def __init__(
        self,
        vertices: np.ndarray,
        point_positions: np.ndarray,
        method: str = "idw",
        k: int = 4,
    ) -> None:
        if method not in TRANSFERS:
            raise ValueError(f"transfer must be one of {', '.join(TRANSFERS)}, got {method!r}")
        if int(k) < 1:
            raise ValueError(f"k must be >= 1, got {k!r}")
        point_positions = np.asarray(point_positions, dtype=np.float64)
        vertices = np.asarray(vertices, dtype=np.float64)
        self.n_points = len(point_positions)
        self.method = method
        k = 1 if method == "nearest" else min(int(k), self.n_points)
        distances, indices = cKDTree(point_positions).query(vertices, k=k)
        distances = distances.reshape(len(vertices), k)
        self.indices = indices.reshape(len(vertices), k).astype(np.int64)
        extent = max(float(np.ptp(point_positions, axis=0).max()), 1.0)
        coincident = distances[:, 0] <= 1e-12 * extent
        weights = 1.0 / np.where(coincident[:, None], 1.0, distances)
        weights[coincident] = 0.0
        weights[coincident, 0] = 1.0  # a vertex on a point takes that point's value
        self.weights = weights / weights.sum(axis=1, keepdims=True)

    def __call__(self, point_map: np.ndarray) -> np.ndarray:
        """``(N,)`` map over the points -> ``(V,)`` map over the vertices."""
        point_map = np.asarray(point_map, dtype=np.float64)
        if point_map.shape != (self.n_points,):
            raise ValueError(
                f"point_map: expected one value per point, shape ({self.n_points},), "
                f"got {point_map.shape}"
            )
        return np.einsum("vk,vk->v", self.weights, point_map[self.indices])
