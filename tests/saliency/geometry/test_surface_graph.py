"""The surface graph: mesh edges or a cloud's symmetrised k-NN, edge lengths, joined parts."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import csgraph

from saliency.geometry import ShapeGeometry, knn_adjacency, surface_graph, vertex_adjacency
from tests.support.shapes import path_graph


def _two_triangles():
    points = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 0, 0], [6, 0, 0], [5, 1, 0.0]])
    faces = np.array([[0, 1, 2], [3, 4, 5]])
    return points, vertex_adjacency(faces, len(points))


def test_edges_are_weighted_by_their_length():
    points, adjacency = _two_triangles()
    graph = surface_graph(points, adjacency)
    assert (graph != graph.T).nnz == 0 and graph.nnz == 12
    assert graph[0, 1] == 1.0 and graph[1, 2] == pytest.approx(np.sqrt(2))


def test_parts_are_joined_only_when_asked():
    points, adjacency = _two_triangles()
    assert csgraph.connected_components(surface_graph(points, adjacency))[0] == 2
    joined = surface_graph(points, adjacency, join_components=True)
    assert csgraph.connected_components(joined)[0] == 1
    # the bridge is 1 - 3, 4 long: the geodesic 0 -> 4 is 1 + 4 + 1
    assert csgraph.dijkstra(joined, indices=0)[4] == pytest.approx(6.0)
    assert (joined != joined.T).nnz == 0 and joined.nnz == 14
    connected = path_graph(4)
    assert (surface_graph(np.arange(12.0).reshape(4, 3), connected, join_components=True)
            != surface_graph(np.arange(12.0).reshape(4, 3), connected)).nnz == 0


def test_two_parts_bridged_to_each_other_get_one_bridge_of_their_length():
    # equal parts: each is bridged to the other by the same pair, which must not count twice
    points = np.array([[0, 0, 0], [1, 0, 0], [3, 0, 0], [4, 0, 0.0]])
    adjacency = knn_adjacency(np.array([[1], [0], [3], [2]]))
    joined = surface_graph(points, adjacency, join_components=True)
    assert joined[1, 2] == pytest.approx(2.0) and joined[2, 1] == pytest.approx(2.0)


def test_a_zero_length_edge_stays_an_edge():
    points = np.array([[0, 0, 0], [0, 0, 0], [1, 0, 0.0]])
    graph = surface_graph(points, knn_adjacency(np.array([[1], [0], [1]])))
    assert graph.nnz == 4 and 0 < graph[0, 1] < 1e-11


def test_knn_adjacency_is_symmetric_without_self_loops():
    np.testing.assert_array_equal(
        knn_adjacency(np.array([[1], [0], [1]])).toarray(), [[0, 1, 0], [1, 0, 1], [0, 1, 0]])
    adjacency = ShapeGeometry(np.random.default_rng(0).normal(size=(300, 3))).surface_adjacency()
    assert (adjacency != adjacency.T).nnz == 0 and adjacency.diagonal().sum() == 0
    assert np.asarray(adjacency.sum(axis=1)).min() >= 8
