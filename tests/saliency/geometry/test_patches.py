"""Over-segmentation into patches, the surface graph, smoothing on it, and descriptor graphs."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy import sparse
from scipy.sparse import csgraph
from scipy.spatial.transform import Rotation

from saliency.geometry import (
    ShapeGeometry,
    components_with,
    edge_length_graph,
    farthest_point_sampling,
    feature_affinity_graph,
    knn_adjacency,
    over_segment,
    patch_adjacency,
    patch_means,
    smooth_on_graph,
    spread_patch_values,
    vertex_adjacency,
)
from tests.support.shapes import path_graph


@pytest.fixture(scope="module")
def bumpy_sphere():
    sphere = trimesh.creation.icosphere(subdivisions=4)
    rng = np.random.default_rng(5)
    vertices = sphere.vertices * (1 + 0.02 * rng.normal(size=(len(sphere.vertices), 1)))
    return vertices, np.asarray(sphere.faces)


def assert_connected_partition(labels, adjacency, count):
    assert labels.min() == 0 and labels.max() == count - 1
    assert len(np.unique(labels)) == count
    rows, cols = adjacency.nonzero()
    inside = labels[rows] == labels[cols]
    within = sparse.csr_matrix((np.ones(int(inside.sum())), (rows[inside], cols[inside])),
                               shape=adjacency.shape)
    n_components, _ = csgraph.connected_components(within, directed=False)
    assert n_components == count  # every patch is one connected piece


def test_farthest_point_sampling_by_hand():
    line = np.column_stack([np.arange(11.0), np.zeros(11), np.zeros(11)])
    # mean at 5: the first is the farthest (0 and 10 tie, the first wins), then 10, then 5
    assert farthest_point_sampling(line, 3).tolist() == [0, 10, 5]
    assert farthest_point_sampling(np.ones((4, 2)), 3).tolist() == [0]  # no distinct others
    with pytest.raises(ValueError, match="count"):
        farthest_point_sampling(line, 12)


def test_farthest_point_sampling_breaks_near_ties_by_index_in_any_pose():
    """A regular polygon: every vertex equally far from the mean, so round-off decides the
    first pick unless near-ties go to the lowest index (and then the same in every pose)."""
    angles = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)
    ring = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(12)])
    assert farthest_point_sampling(ring, 2).tolist() == [0, 6]  # 6 is opposite 0
    for seed in range(5):
        turned = ring @ Rotation.random(random_state=seed).as_matrix().T + [3.0, -1.0, 2.0]
        assert (farthest_point_sampling(turned, 4).tolist()
                == farthest_point_sampling(ring, 4).tolist())
    # a real gap (beyond the tolerance) is still the farthest, whatever its index
    ring[9] *= 1.0 + 1e-6
    assert farthest_point_sampling(ring, 1).tolist() == [9]


def test_over_segmentation_is_a_connected_partition_of_the_count(bumpy_sphere):
    vertices, faces = bumpy_sphere
    adjacency = vertex_adjacency(faces, len(vertices))
    labels = over_segment(vertices, edge_length_graph(vertices, adjacency), 60)
    assert_connected_partition(labels, adjacency, 60)
    sizes = np.bincount(labels)
    assert sizes.max() < 4 * sizes.min()  # similar sizes on a uniform mesh


def test_over_segmentation_follows_a_permutation_and_a_similarity(bumpy_sphere):
    vertices, faces = bumpy_sphere
    shape = ShapeGeometry(vertices, faces)
    labels = shape.patches(40)
    order = np.random.default_rng(1).permutation(len(vertices))
    inverse = np.argsort(order)
    permuted = ShapeGeometry(vertices[order], inverse[faces]).patches(40)
    same_partition(permuted, labels[order])
    moved = ShapeGeometry(3 * vertices[:, [1, 2, 0]] - 7, faces).patches(40)
    same_partition(moved, labels)


def same_partition(a, b):
    # the same cells, possibly numbered otherwise: the label pairs are a bijection
    pairs = np.unique(np.column_stack([a, b]), axis=0)
    assert len(pairs) == len(np.unique(a)) == len(np.unique(b))


def test_every_graph_component_gets_a_patch():
    sphere = trimesh.creation.icosphere(subdivisions=2)
    shifted = np.asarray(sphere.vertices) + np.array([5.0, 0, 0])
    vertices = np.concatenate([sphere.vertices, shifted])
    faces = np.concatenate([sphere.faces, sphere.faces + len(sphere.vertices)])
    labels = ShapeGeometry(vertices, faces).patches(1)
    assert sorted(np.unique(labels[: len(sphere.vertices)]).tolist() +
                  np.unique(labels[len(sphere.vertices):]).tolist()) == [0, 1]


def test_knn_adjacency_of_a_cloud_is_symmetric_and_connects_it():
    points = np.random.default_rng(0).normal(size=(300, 3))
    shape = ShapeGeometry(points)
    adjacency = shape.surface_adjacency()
    assert (adjacency != adjacency.T).nnz == 0 and adjacency.diagonal().sum() == 0
    assert np.asarray(adjacency.sum(axis=1)).min() >= 8
    np.testing.assert_array_equal(
        knn_adjacency(np.array([[1], [0], [1]])).toarray(), [[0, 1, 0], [1, 0, 1], [0, 1, 0]])
    labels = shape.patches(25)
    assert_connected_partition(labels, adjacency, 25)


def test_patch_means_and_adjacency_by_hand():
    labels = np.array([0, 0, 1, 1, 1])
    np.testing.assert_allclose(patch_means(labels, np.array([1.0, 3, 2, 4, 9])), [2, 5])
    np.testing.assert_allclose(
        patch_means(labels, np.array([1.0, 3, 2, 4, 9]), weights=np.array([1, 3, 1, 1, 0.0])),
        [2.5, 3])
    np.testing.assert_array_equal(patch_adjacency(labels, path_graph(5)).toarray(),
                                  [[0, 1], [1, 0]])


def test_smoothing_on_a_path_by_hand():
    values = np.array([0.0, 0, 1, 0, 0])
    once = smooth_on_graph(values, path_graph(5), 1)
    # x <- x/2 + (mean of the neighbours)/2
    np.testing.assert_allclose(once, [0, 0.25, 0.5, 0.25, 0])
    np.testing.assert_allclose(smooth_on_graph(np.full(5, 3.0), path_graph(5), 7), 3.0)
    assert smooth_on_graph(values, path_graph(5), 0).tolist() == values.tolist()
    with pytest.raises(ValueError, match="iterations"):
        smooth_on_graph(values, path_graph(5), -1)
    # two patches of 8 on a path: round(2 sqrt(8)) = 6 steps blend the border, the ends stay put
    labels = np.repeat([0, 1], 8)
    spread = spread_patch_values(np.array([0.0, 1.0]), labels, path_graph(16))
    assert spread[0] == 0 and spread[-1] == 1 and (np.diff(spread) >= 0).all()
    assert 0 < spread[7] < 0.5 < spread[8] < 1


def test_feature_affinity_graph_and_marked_components():
    descriptors = np.array([[0.0], [1], [2], [10], [11]])
    graph = feature_affinity_graph(descriptors, k=1)
    assert (graph != graph.T).nnz == 0
    # edges 0-1, 1-2 (1's nearest is 0, 2's is 1), 3-4; d² = 1 on every edge: σ² = 1
    np.testing.assert_allclose(graph.toarray()[0, 1], np.exp(-1))
    assert graph[2, 3] == 0
    marked = components_with(graph, np.array([False, True, False, False, False]),
                             order=np.array([4, 3, 2, 1, 0]))
    assert marked.tolist() == [False, True, False, False, True]
    with pytest.raises(ValueError, match="descriptors"):
        feature_affinity_graph(descriptors[:1])
