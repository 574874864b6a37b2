"""PW: Guo et al. 2018 covariance-descriptor point-wise saliency."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from scipy.stats import ortho_group

import datasets
import saliency.peers._covariance as covariance_module
from saliency import make_method
from saliency.geometry import knn_neighbourhoods, neighbourhood_covariances
from saliency.peers._covariance import (
    CovarianceSaliency,
    pca_distinctness,
    sigma_set,
)
from tests.support.shapes import (
    fibonacci_sphere,
    l_shaped_lattice_surface,
    lopsided_spiky_mesh,
    spiky_sphere,
)


@pytest.fixture(scope="module")
def spiky():
    return spiky_sphere(2500)


@pytest.fixture(scope="module")
def spiky_map(spiky):
    return CovarianceSaliency().compute(spiky[0])


def test_registered_with_defaults():
    method = make_method("pw")
    assert isinstance(method, CovarianceSaliency) and not method.needs_faces
    assert method.get_params() == {"k": 16, "alpha": 1.0}


def test_feature_covariances_match_numpy():
    rng = np.random.default_rng(3)
    points = rng.normal(size=(60, 3))
    features = rng.normal(size=(60, 4))
    hoods = knn_neighbourhoods(points, 9)
    means, covariances = neighbourhood_covariances(features, hoods)
    for i in (0, 17, 59):
        members = features[hoods.indices[hoods.indptr[i]:hoods.indptr[i + 1]]]
        np.testing.assert_allclose(means[i], members.mean(axis=0))
        np.testing.assert_allclose(covariances[i], np.cov(members.T, bias=True), atol=1e-12)


def test_sigma_set_reconstructs_the_covariance():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(5, 4, 4))
    covariances = a @ np.swapaxes(a, 1, 2)
    means = rng.normal(size=(5, 4))
    vectors = sigma_set(means, covariances, alpha=1.0)
    assert vectors.shape == (5, 4 + 2 * 16)
    np.testing.assert_array_equal(vectors[:, :4], means)
    columns = vectors[:, 4:20].reshape(5, 4, 4) / 2.0  # rows are the columns of √d L
    np.testing.assert_allclose(np.swapaxes(columns, 1, 2) @ columns, covariances, rtol=1e-6)
    np.testing.assert_array_equal(vectors[:, 20:], -vectors[:, 4:20])


def test_normals_in_the_principal_frame_make_the_map_turn_with_the_cloud():
    """The Cholesky factor of turned features is not the turned factor; with the normals'
    components along the cloud's own axes a turned cloud gets the same map anyway."""
    vertices, _ = lopsided_spiky_mesh()
    original = CovarianceSaliency().compute(vertices)
    for seed in range(3):
        turned = vertices @ Rotation.random(random_state=seed).as_matrix().T
        np.testing.assert_allclose(CovarianceSaliency().compute(turned), original, atol=1e-9)
    rng = np.random.default_rng(1)
    a = rng.normal(size=(1, 4, 4))
    covariance = a @ np.swapaxes(a, 1, 2)
    turn = np.eye(4)
    turn[:3, :3] = ortho_group.rvs(3, random_state=2)
    factor = sigma_set(np.zeros((1, 4)), covariance)[:, 4:20]
    turned_factor = sigma_set(np.zeros((1, 4)), turn @ covariance @ turn.T)[:, 4:20]
    assert abs(np.linalg.norm(factor) - np.linalg.norm(turned_factor)) < 1e-9  # same trace
    assert np.abs(turned_factor.reshape(4, 4) - factor.reshape(4, 4) @ turn.T).max() > 1e-3


def test_tied_neighbours_do_not_turn_the_map():
    """Lattice points of an L-shaped surface: every neighbourhood ties. With the k-d tree's
    order of ties (round-off picks the 16th neighbour, and the spanning-forest orientation of
    the normals follows) the map of a turned copy correlated with the original's at r
    0.46-0.72 (5 rotations); with ties broken by index it is the same to round-off (9e-13)."""
    points = l_shaped_lattice_surface()
    original = CovarianceSaliency().compute(points)
    for seed in range(3):
        turned = points @ Rotation.random(random_state=seed).as_matrix().T
        np.testing.assert_allclose(CovarianceSaliency().compute(turned), original, atol=1e-9)


def test_pca_distinctness_by_hand_and_under_rotation():
    # two clusters along one axis plus one outlier: the L1 norm in PCA coordinates
    vectors = np.array([[0.0, 0], [0, 0], [0, 0], [4, 0]])
    np.testing.assert_allclose(pca_distinctness(vectors), [1, 1, 1, 3])
    rng = np.random.default_rng(1)
    data = rng.normal(size=(40, 6)) * [5, 3, 2, 1, 0.5, 0.1]
    rotated = data @ ortho_group.rvs(6, random_state=2) + 7.0
    np.testing.assert_allclose(pca_distinctness(rotated), pca_distinctness(data), atol=1e-9)


def test_pca_distinctness_in_blocks_equals_the_svd_coordinates(monkeypatch):
    monkeypatch.setattr(covariance_module, "PROJECTION_ROWS", 7)  # 50 rows in 8 blocks
    data = np.random.default_rng(4).normal(size=(50, 5)) * [4, 2, 1, 0.5, 0.1] + 3.0
    centred = data - data.mean(axis=0)
    coordinates = centred @ np.linalg.svd(centred, full_matrices=False)[2].T
    np.testing.assert_allclose(pca_distinctness(data), np.abs(coordinates).sum(axis=1),
                               rtol=1e-10)


def test_spike_tips_are_more_salient_than_the_body(spiky, spiky_map):
    _, height = spiky
    tips, body = height > 0.45, height == 0
    assert np.median(spiky_map[tips]) > np.percentile(spiky_map[body], 95)


@pytest.mark.parametrize("model_id", ["spiky_sphere_1", "creature_1"])
def test_protrusion_tips_on_the_synthetic_benchmark(model_id):
    data = datasets.get_dataset("synthetic")
    model = data.load(model_id)
    tips = data.salient_vertices(model_id)
    saliency = CovarianceSaliency().compute(model.points)
    beaten = (saliency[tips][:, None] > saliency[None, :]).mean(axis=1)
    assert beaten.min() > 0.9


def test_more_neighbours_than_points_is_an_error():
    with pytest.raises(ValueError, match="k: 40 neighbours need more than 40 points, got 30"):
        CovarianceSaliency(k=40).compute(fibonacci_sphere(30))
