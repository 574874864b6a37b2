"""CS (cluster-based saliency): contract, invariances, its parts, and the published maps."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

import datasets
from datasets.io import read_points, read_val
from saliency import make_method
from saliency.geometry import ShapeGeometry
from saliency.peers._cluster import (
    ClusterSaliency,
    cluster_adjacency,
    cluster_probabilities,
    cluster_statistics,
)
from saliency.peers._supervoxels import supervoxel_clusters
from tests.support.shapes import lopsided_spiky_mesh, spiky_mesh, spiky_sphere


@pytest.fixture(scope="module")
def spiky():
    return spiky_sphere(2500)


@pytest.fixture(scope="module")
def spiky_map(spiky):
    return ClusterSaliency().compute(spiky[0])


def test_registered_with_protocol_defaults():
    method = make_method("cs")
    assert isinstance(method, ClusterSaliency)
    assert method.get_params() == {
        "n_clusters": 100, "radius": 0.02, "fpfh_importance": 2.0,
        "distribution_weight": 0.5, "distance_unit": "sqrt_area", "frame": "axes",
    }


def test_spike_tips_are_more_salient_than_the_body(spiky, spiky_map):
    _, height = spiky
    tips, body = height > 0.3, height == 0
    assert spiky_map[tips].mean() > 0.7
    assert spiky_map[body].mean() < 0.3
    assert np.median(spiky_map[tips]) > np.percentile(spiky_map[body], 90)


def test_mesh_area_and_point_estimate_give_the_same_map():
    vertices, faces, height = spiky_mesh()
    with_faces = ClusterSaliency().compute(vertices, faces)
    without = ClusterSaliency().compute(vertices)
    assert np.corrcoef(with_faces, without)[0, 1] > 0.99
    assert with_faces[height > 0.3].mean() > with_faces[height == 0].mean() + 0.4
    # the unit matters: R instead of sqrt(area) changes the map, though not by much
    by_radius = ClusterSaliency(distance_unit="radius").compute(vertices, faces)
    assert 0.5 < np.corrcoef(with_faces, by_radius)[0, 1] < 1 - 1e-6


def test_supervoxels_give_about_the_requested_number_of_clusters(spiky):
    points = spiky[0]
    descriptors = ShapeGeometry(points).point_set_fpfh(0.05).descriptors
    labels = supervoxel_clusters(points, descriptors, 60, voxel_size=0.05, search_radius=0.05)
    k = labels.max() + 1
    assert 30 <= k <= 120
    assert set(np.unique(labels)) == set(range(k))
    # clusters are compact: each point is closer to its own centroid than the cloud's size
    centroids = np.array([points[labels == j].mean(axis=0) for j in range(k)])
    assert np.linalg.norm(points - centroids[labels], axis=1).max() < 1.0


def test_cluster_probabilities_are_row_stochastic(spiky):
    points = spiky[0]
    descriptors = ShapeGeometry(points).point_set_fpfh(0.05).descriptors
    labels = supervoxel_clusters(points, descriptors, 40, voxel_size=0.05, search_radius=0.05)
    statistics = cluster_statistics(points, descriptors, labels)
    probabilities, weights = cluster_probabilities(points, descriptors, labels, statistics, 0.05)
    assert probabilities.shape == (len(points), labels.max() + 1)
    np.testing.assert_allclose(np.asarray(probabilities.sum(axis=1)).ravel(), 1.0)
    assert weights.sum() == pytest.approx(1.0) and (weights > 0).all()
    # a point's own cluster is among those it may belong to
    own = np.asarray(probabilities[np.arange(len(points)), labels]).ravel()
    assert (own > 0).all()


def test_cluster_adjacency_is_that_of_the_point_pairs_within_the_radius(spiky):
    points = spiky[0]
    labels = np.random.default_rng(1).integers(0, 30, len(points))
    for radius in (0.02, 0.05, 0.2):
        pairs = cKDTree(points).query_pairs(radius, output_type="ndarray")
        expected = np.zeros((30, 30), dtype=bool)
        expected[labels[pairs[:, 0]], labels[pairs[:, 1]]] = True
        expected |= expected.T
        np.testing.assert_array_equal(cluster_adjacency(points, labels, radius).toarray() > 0,
                                      expected)


@pytest.mark.realdata
def test_close_to_the_published_map(shared_data):
    vertices, faces = read_points(shared_data / "shrec07-psb" / "Meshes" / "47.off")
    published = read_val(shared_data / "tasse2016" / "CS" / "Saliency" / "47.val", len(vertices))
    ours = ClusterSaliency().compute(vertices, faces)
    assert np.corrcoef(ours, published)[0, 1] > 0.95


@pytest.mark.parametrize("with_faces", [True, False])
def test_a_surface_fpfh_cannot_tell_apart_gets_the_constant_map(with_faces):
    """The synthetic blobs: every FPFH is the same, so CS has nothing to tell apart.

    Faces play no part: the mesh area and the point estimate give the same
    constant map. A radial jitter of 1e-3 separates the descriptors, and CS
    then has a map with spread (driven by the jitter: the blob has no feature).
    """
    model = datasets.get_dataset("synthetic").load("blob_1")
    faces = model.point_faces if with_faces else None
    geometry = ShapeGeometry(model.points, faces)
    unit = geometry.normalised()
    descriptors = unit.point_set_fpfh(0.02).descriptors
    # one histogram for every point (to round-off): 100 in the middle bin of each feature
    np.testing.assert_allclose(descriptors, np.tile(descriptors[0], (len(descriptors), 1)),
                               atol=1e-12)
    assert set(np.flatnonzero(descriptors[0])) == {5, 16, 27}
    np.testing.assert_array_equal(ClusterSaliency().compute(model.points, faces),
                                  np.zeros(len(model.points)))
    jitter = 1 + 1e-3 * np.random.default_rng(0).standard_normal(len(model.points))
    assert ClusterSaliency().compute(model.points * jitter[:, None], faces).std() > 0.05


def test_the_principal_frame_reading_turns_with_the_shape():
    """``frame="principal"`` lays the grids along the shape's axes: a turned shape, same map."""
    vertices, faces = lopsided_spiky_mesh()
    method = ClusterSaliency(frame="principal")
    original = method.compute(vertices, faces)
    for seed in range(3):
        turned = vertices @ Rotation.random(random_state=seed).as_matrix().T
        np.testing.assert_allclose(method.compute(turned, faces), original, atol=1e-6)
    # the default (the authors' axis-aligned grids) is another clustering of the same shape
    assert np.corrcoef(ClusterSaliency().compute(vertices, faces), original)[0, 1] < 1 - 1e-6
