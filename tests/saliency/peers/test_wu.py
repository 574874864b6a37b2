"""Wu et al. 2013 local contrast and global rarity: each part by hand, the contract."""

from __future__ import annotations

import numpy as np
import pytest

from saliency import make_method
from saliency.peers._wu import WuSaliency, descriptor_clusters, global_rarity, local_contrast


def test_registered_with_defaults():
    method = make_method("wu")
    assert isinstance(method, WuSaliency) and not method.needs_faces and method.cloud_variant
    assert method.get_params() == {"radius": 0.05, "scales": (0.02, 0.04, 0.06),
                                   "clusters": 32, "smoothing": 3}


def test_local_contrast_by_hand():
    points = np.array([[0.0, 0, 0], [1, 0, 0], [3, 0, 0]])
    descriptors = np.array([[0.0], [2], [5]])
    # σ = 1: point 0 sees 1 (d = 1, w = e^{-1/2}, Δ = 2) within 2σ, not 2 (d = 3)
    # σ = 2: point 0 sees both: w = e^{-1/8}, e^{-9/8}
    contrast = local_contrast(points, descriptors, np.full(3, 10.0), np.array([1.0, 2.0]))
    w1, w3 = np.exp(-1 / 8), np.exp(-9 / 8)
    np.testing.assert_allclose(contrast[0], [2.0, (2 * w1 + 5 * w3) / (w1 + w3)])
    np.testing.assert_allclose(contrast[2, 0], 3.0)  # 2σ = 2 reaches point 1 only


def test_clusters_and_rarity_by_hand():
    # 6 descriptors at 0, 2 at 10: the small far cluster is the rare one
    descriptors = np.array([[0.0], [0.1], [-0.1], [0.05], [-0.05], [0.0], [10], [10.2]])
    labels, centres = descriptor_clusters(descriptors, 2)
    assert len(np.unique(labels[:6])) == 1 and labels[6] == labels[7] != labels[0]
    np.testing.assert_allclose(np.sort(centres.ravel()), [0.0, 10.1])
    rarity = global_rarity(descriptors, 2)
    # rarity of a cluster: its distance to the other times the other's share
    np.testing.assert_allclose(rarity[0], 10.1 * 2 / 8)
    np.testing.assert_allclose(rarity[6], 10.1 * 6 / 8)





def test_bad_input_is_rejected():
    with pytest.raises(ValueError, match="fewer than the 20 required"):
        WuSaliency().compute(np.random.default_rng(0).normal(size=(10, 3)))
