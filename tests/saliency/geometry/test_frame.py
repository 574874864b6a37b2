"""The shape's principal frame: axes by decreasing variance, signs by the third moment."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from saliency.geometry import principal_coordinates, principal_frame


@pytest.fixture(scope="module")
def skewed_cloud() -> np.ndarray:
    """Distinct variances (9, 4, 1) along turned axes and a positive skew along each."""
    rng = np.random.default_rng(0)
    local = rng.exponential(size=(2000, 3)) * [3.0, 2.0, 1.0]
    return local @ Rotation.random(random_state=7).as_matrix().T + [5.0, -2.0, 1.0]


def test_the_frame_is_the_eigenbasis_of_the_covariance(skewed_cloud):
    centroid, axes = principal_frame(skewed_cloud)
    np.testing.assert_allclose(centroid, skewed_cloud.mean(axis=0), atol=1e-12)
    np.testing.assert_allclose(axes @ axes.T, np.eye(3), atol=1e-12)
    coordinates = principal_coordinates(skewed_cloud)
    covariance = np.cov(coordinates.T)
    np.testing.assert_allclose(covariance - np.diag(np.diag(covariance)), 0.0, atol=1e-9)
    assert np.all(np.diff(np.diag(covariance)) < 0)  # decreasing variance
    assert np.all((coordinates**3).sum(axis=0) > 0)  # the longer tail on the positive side


@pytest.mark.parametrize("seed", range(4))
def test_coordinates_do_not_depend_on_the_pose(skewed_cloud, seed):
    """Turn, move and scale the cloud: the coordinates are the same, scaled (signs included)."""
    moved = 2.5 * skewed_cloud @ Rotation.random(random_state=seed).as_matrix().T + [1, 2, 3]
    np.testing.assert_allclose(principal_coordinates(moved),
                               2.5 * principal_coordinates(skewed_cloud), atol=1e-9)


def test_a_mirrored_cloud_gets_the_same_coordinates(skewed_cloud):
    """The signs come from the shape, not from the eigen solver: a reflection is undone."""
    mirrored = skewed_cloud * [-1.0, 1.0, 1.0]
    np.testing.assert_allclose(principal_coordinates(mirrored),
                               principal_coordinates(skewed_cloud), atol=1e-9)
