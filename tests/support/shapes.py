"""Shapes the tests build: near-uniform spheres, spheres with sharp spikes, a path graph.

The bumpy sphere is :func:`datasets.synthetic.bumpy_sphere_cloud` (one generator).

The one home of the shared builders (no test module imports another).
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

SPIKE_DIRECTIONS = np.array(
    [[0, 0, 1], [0, 0, -1], [1, 0, 0], [-0.5, 0.8, 0.3], [0.2, -0.9, -0.4], [-0.7, -0.3, 0.6]],
    dtype=float,
)
SPIKE_HEIGHT = 0.6
SPIKE_WIDTH = 0.35  # radians


def fibonacci_sphere(n: int, radius: float = 1.0) -> np.ndarray:
    """(n, 3) near-uniform points on a sphere of the given radius."""
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    theta = np.pi * (1 + 5**0.5) * i
    return radius * np.column_stack(
        [np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)]
    )


def _spike_height(directions: np.ndarray) -> np.ndarray:
    """Radial displacement of unit ``directions`` (N, 3): 0 on the body, up to SPIKE_HEIGHT."""
    spikes = SPIKE_DIRECTIONS / np.linalg.norm(SPIKE_DIRECTIONS, axis=1, keepdims=True)
    angle = np.arccos(np.clip(directions @ spikes.T, -1, 1))
    return SPIKE_HEIGHT * np.clip(1 - angle / SPIKE_WIDTH, 0, None).max(axis=1)


def spiky_sphere(n: int = 3000) -> tuple[np.ndarray, np.ndarray]:
    """Points of a unit sphere pushed out into cones around :data:`SPIKE_DIRECTIONS`.

    Returns
    -------
    points : (n, 3) float array
    height : (n,) float array
        Radial displacement of each point (0 on the body, up to
        :data:`SPIKE_HEIGHT` at a tip).
    """
    sphere = fibonacci_sphere(n)
    height = _spike_height(sphere)
    return sphere * (1 + height)[:, None], height


def spiky_mesh(subdivisions: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The same spikes on an icosphere mesh: (vertices (V, 3), faces (F, 3), height (V,))."""
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=subdivisions)
    vertices = np.asarray(sphere.vertices)
    height = _spike_height(vertices)
    return vertices * (1 + height)[:, None], np.asarray(sphere.faces), height


def lopsided_spiky_mesh(subdivisions: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """:func:`spiky_mesh` stretched (1, 0.8, 0.6) and bent by a quadratic term: distinct
    principal variances and no mirror symmetry, so its principal frame is well defined.

    Returns vertices (V, 3) and faces (F, 3)."""
    vertices, faces, _ = spiky_mesh(subdivisions)
    stretched = vertices * [1.0, 0.8, 0.6]
    return stretched + 0.15 * stretched[:, [1, 2, 0]] ** 2, faces


def l_shaped_lattice_surface() -> np.ndarray:
    """Integer lattice points on the surface of an L-shaped solid (a 10 x 6 x 4 block with a
    4 x 6 x 8 one on its end): (325, 3), every point's neighbours at exactly tied distances,
    and principal axes and third moments well defined (no symmetry of the whole)."""
    def inside(p: np.ndarray) -> np.ndarray:
        low = (p >= 0).all(axis=1) & (p[:, 1] <= 6)
        return low & (((p[:, 0] <= 10) & (p[:, 2] <= 4)) | ((p[:, 0] <= 4) & (p[:, 2] <= 8)))

    grid = np.stack(np.meshgrid(np.arange(11), np.arange(7), np.arange(9), indexing="ij"),
                    axis=-1).reshape(-1, 3).astype(float)
    solid = grid[inside(grid)]
    steps = np.vstack([np.eye(3), -np.eye(3)])
    outside = ~inside((solid[:, None, :] + steps).reshape(-1, 3)).reshape(len(solid), 6)
    return solid[outside.any(axis=1)]


def path_graph(n: int) -> sparse.csr_matrix:
    """(n, n) adjacency of the path 0 - 1 - ... - n-1, unit edges."""
    i = np.arange(n - 1)
    return sparse.csr_matrix((np.ones(2 * (n - 1)), (np.r_[i, i + 1], np.r_[i + 1, i])),
                             shape=(n, n))
