"""Tao et al. 2015 patch-ranking saliency: ranking by hand, the contract, spikes salient."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import sparse

from saliency import make_method
from saliency.peers._tao import TaoSaliency, manifold_ranking, patch_distinctness
from saliency.peers._zernike_patches import tie_rounded


def test_registered_with_defaults():
    method = make_method("tao")
    assert isinstance(method, TaoSaliency) and not method.needs_faces and method.cloud_variant
    assert method.get_params() == {"n_patches": 300, "radius": 0.05, "surround": 2.0,
                                   "background": 0.2, "neighbours": 10, "alpha": 0.99}


def test_manifold_ranking_by_hand():
    # two nodes, W = [[0, 1], [1, 0]]: (D - αW)⁻¹ = [[1, α], [α, 1]] / (1 - α²), no self-vote
    alpha = 0.5
    graph = sparse.csr_matrix(np.array([[0.0, 1], [1, 0]]))
    np.testing.assert_allclose(manifold_ranking(graph, np.array([True, False]), alpha),
                               [0, alpha / (1 - alpha**2)])
    # a path 0 - 1 - 2 queried at 0: relevance falls along the path
    path = sparse.csr_matrix(np.array([[0.0, 1, 0], [1, 0, 1], [0, 1, 0]]))
    scores = manifold_ranking(path, np.array([True, False, False]), 0.9)
    system = np.diag([1.0, 2, 1]) - 0.9 * path.toarray()
    np.testing.assert_allclose(scores[1:], np.linalg.inv(system)[1:, 0])
    assert scores[1] > scores[2] > 0
    with pytest.raises(ValueError, match="alpha"):
        manifold_ranking(graph, np.array([True, False]), 1.0)


def test_patch_distinctness_by_hand():
    descriptors = np.array([[0.0], [0], [3]])
    centroids = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]])
    # σ = 1: weights e^{-1/2} to a neighbour 1 away, e^{-2} to one 2 away
    near, far = np.exp(-0.5), np.exp(-2.0)
    np.testing.assert_allclose(
        patch_distinctness(descriptors, centroids, 1.0),
        [3 * far / (near + far), 3 * near / (2 * near), (3 * far + 3 * near) / (near + far)])





def test_bad_input_is_rejected():
    with pytest.raises(ValueError, match="fewer than the 20 required"):
        TaoSaliency().compute(np.random.default_rng(0).normal(size=(10, 3)))
    with pytest.raises(ValueError, match="points"):
        TaoSaliency().compute(np.full((50, 3), np.nan))


def test_tie_rounding_makes_round_off_copies_equal_and_keeps_real_differences():
    values = np.array([[1.0, 0.25], [1.0 + 3e-16, 0.25 - 1e-17], [1.0 + 1e-6, 0.5]])
    rounded = tie_rounded(values)
    np.testing.assert_array_equal(rounded[0], rounded[1])
    assert rounded[2, 0] > rounded[0, 0] and rounded[2, 1] > rounded[0, 1]
    np.testing.assert_allclose(rounded, values, atol=1e-9)
    np.testing.assert_array_equal(tie_rounded(np.zeros(3)), np.zeros(3))
