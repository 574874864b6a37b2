"""Geodesic landmarks on the surface graph (numba Dijkstra) and landmark MDS."""

from __future__ import annotations

import numpy as np
from scipy.sparse import csgraph
from scipy.spatial.distance import cdist

from saliency.geometry import ShapeGeometry, geodesic_landmarks, landmark_mds, surface_graph
from tests.support.shapes import path_graph


def test_landmark_mds_keeps_euclidean_distances():
    # distances that are Euclidean in 3-D are reproduced exactly (classical MDS is exact)
    points = np.random.default_rng(0).normal(size=(200, 3))
    landmarks = np.arange(0, 200, 20)
    embedding = landmark_mds(cdist(points[landmarks], points), landmarks)
    np.testing.assert_allclose(cdist(embedding, embedding), cdist(points, points), atol=1e-8)


def test_geodesic_landmarks_are_farthest_points():
    landmarks, distances = geodesic_landmarks(path_graph(11), 0, 3)
    assert landmarks.tolist() == [0, 10, 5]
    np.testing.assert_allclose(distances[1], np.arange(11)[::-1])


def test_geodesic_landmarks_match_scipy_dijkstra():
    points = np.random.default_rng(6).normal(size=(1500, 3))
    graph = surface_graph(points, ShapeGeometry(points).surface_adjacency(8),
                          join_components=True)
    landmarks, distances = geodesic_landmarks(graph, 3, 6)
    for landmark, row in zip(landmarks, distances, strict=True):
        expected = csgraph.dijkstra(graph, directed=False, indices=landmark)
        # equal bit for bit on the machine that wrote this (path sums in the same order);
        # another CPU or compiler may round a sum once more
        np.testing.assert_allclose(row, expected, rtol=1e-12, atol=0)
