"""Mesh helpers shared by SS and Lee: Laplacian, curvature, Gaussian averages, clustering."""

from __future__ import annotations

import numba
import numpy as np
import pytest
import trimesh
from scipy import linalg

from saliency.geometry import (
    cluster_simplify,
    cotangent_laplacian,
    gaussian_weighted_average,
    gaussian_weighted_averages,
    mean_curvature,
    mesh_edges,
    vertex_adjacency,
)
from saliency.geometry._mesh import _unique_rows
from saliency.geometry._row_blocks import MIN_ROWS_PER_BLOCK, row_blocks


@pytest.fixture(scope="module")
def sphere():
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=2.0)
    return np.asarray(mesh.vertices), np.asarray(mesh.faces)


def test_edges_and_adjacency_of_one_tetrahedron():
    faces = np.array([[0, 1, 2], [0, 3, 1], [1, 3, 2], [0, 2, 3]])
    edges = mesh_edges(faces)
    assert edges.tolist() == [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]
    adjacency = vertex_adjacency(faces, 4).toarray()
    np.testing.assert_array_equal(adjacency, 1 - np.eye(4))


def test_cotangent_laplacian_of_a_right_triangle():
    # corners (0,0), (1,0), (0,1): the angles are 90°, 45°, 45°
    vertices = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    stiffness, mass = cotangent_laplacian(vertices, np.array([[0, 1, 2]]))
    dense = stiffness.toarray()
    # edge 1-2 faces the right angle (cot 0); edges 0-1 and 0-2 face 45° (cot 1)
    assert dense[1, 2] == pytest.approx(0.0, abs=1e-12)
    assert dense[0, 1] == pytest.approx(-0.5) and dense[0, 2] == pytest.approx(-0.5)
    np.testing.assert_allclose(dense.sum(axis=1), 0.0, atol=1e-12)
    np.testing.assert_allclose(mass, [1 / 6] * 3)


def test_sphere_spectrum_is_l_times_l_plus_one_over_r_squared(sphere):
    vertices, faces = sphere
    stiffness, mass = cotangent_laplacian(vertices, faces)
    assert mass.sum() == pytest.approx(4 * np.pi * 4.0, rel=0.02)
    values = linalg.eigh(stiffness.toarray(), np.diag(mass), eigvals_only=True,
                         subset_by_index=(0, 8))
    expected = np.array([0, 2, 2, 2, 6, 6, 6, 6, 6]) / 4.0
    np.testing.assert_allclose(values, expected, atol=0.02)


def test_mean_curvature_of_a_sphere_is_one_over_r_with_outward_sign(sphere):
    vertices, faces = sphere
    curvature = mean_curvature(vertices, faces)
    assert np.median(curvature) == pytest.approx(0.5, rel=0.02)
    assert (curvature > 0).all()
    inverted = mean_curvature(vertices, faces[:, ::-1])
    np.testing.assert_allclose(inverted, -curvature)


def test_gaussian_average_by_hand():
    points = np.array([[0.0, 0, 0], [1, 0, 0], [3, 0, 0]])
    values = np.array([1.0, 3.0, 10.0])
    averaged = gaussian_weighted_average(points, values, sigma=1.0, cutoff=2.0)
    w = np.exp(-0.5)  # weight of a neighbour at distance 1
    # with cutoff 2σ = 2, point 0 sees 1 (d=1); point 1 sees 0 (d=1) and 2 (d=2)
    w2 = np.exp(-2.0)
    expected = [
        (1 + 3 * w) / (1 + w),
        (3 + 1 * w + 10 * w2) / (1 + w + w2),
        (10 + 3 * w2) / (1 + w2),
    ]
    np.testing.assert_allclose(averaged, expected)
    # several scales in one scan, in any order, give each scale's single-scale answer
    rng = np.random.default_rng(3)
    cloud, field = rng.uniform(0, 4, (400, 3)), rng.standard_normal(400)
    sigmas = np.array([0.6, 0.2, 0.4])
    together = gaussian_weighted_averages(cloud, field, sigmas)
    assert together.shape == (400, 3)
    for column, sigma in enumerate(sigmas):
        distances = np.linalg.norm(cloud[:, None] - cloud[None], axis=2)
        weight = np.where(distances <= 2 * sigma, np.exp(-distances**2 / (2 * sigma**2)), 0.0)
        np.testing.assert_allclose(together[:, column], weight @ field / weight.sum(axis=1),
                                   rtol=1e-12)
        np.testing.assert_allclose(gaussian_weighted_average(cloud, field, sigma),
                                   together[:, column], rtol=1e-12)
    with pytest.raises(ValueError, match="sigma"):
        gaussian_weighted_average(points, values, sigma=0.0)


def test_gaussian_averages_match_brute_force_for_any_thread_count(monkeypatch):
    # enough points for several chunks and row blocks: pairs whose points lie in
    # different chunks are added to both points' sums from one chunk
    rng = np.random.default_rng(5)
    n = 3 * MIN_ROWS_PER_BLOCK
    cloud, field = rng.uniform(0, 1, (n, 3)), rng.standard_normal(n)
    sigmas = np.array([0.03, 0.06])
    monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", 1)
    alone = gaussian_weighted_averages(cloud, field, sigmas)
    for threads in (2, 3):
        monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", threads)
        assert len(row_blocks(n)) == threads
        assert np.array_equal(gaussian_weighted_averages(cloud, field, sigmas), alone)
    distances = np.linalg.norm(cloud[:, None] - cloud[None], axis=2)
    for column, sigma in enumerate(sigmas):
        weight = np.where(distances <= 2 * sigma, np.exp(-distances**2 / (2 * sigma**2)), 0.0)
        # atol: averages near 0
        np.testing.assert_allclose(alone[:, column], weight @ field / weight.sum(axis=1),
                                   rtol=1e-12, atol=1e-12)


def test_cluster_simplify_reduces_and_maps_every_vertex(sphere):
    vertices, faces = sphere
    simplified = cluster_simplify(vertices, faces, 150)
    assert 75 <= len(simplified.vertices) <= 300
    assert simplified.cluster.shape == (len(vertices),)
    assert simplified.faces.max() < len(simplified.vertices)
    # every cluster centre is the mean of its members
    members = simplified.cluster == 0
    np.testing.assert_allclose(simplified.vertices[0], vertices[members].mean(axis=0))
    # no face collapses onto fewer than three clusters
    f = simplified.faces
    assert ((f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])).all()
    unchanged = cluster_simplify(vertices, faces, len(vertices))
    np.testing.assert_array_equal(unchanged.cluster, np.arange(len(vertices)))
    with pytest.raises(ValueError, match="target_vertices"):
        cluster_simplify(vertices, faces, 2)


@pytest.mark.parametrize("high", [50, 2**40])
def test_unique_rows_matches_numpy_row_unique(high):
    # 2**40 per column does not fit one int64 code: numpy's own path
    rows = np.random.default_rng(5).integers(0, high, (500, 3))
    rows[100:200] = rows[:100]  # duplicates
    _, first, inverse = np.unique(rows, axis=0, return_index=True, return_inverse=True)
    ours_first, ours_inverse = _unique_rows(rows)
    np.testing.assert_array_equal(ours_first, first)
    np.testing.assert_array_equal(ours_inverse, inverse.ravel())
