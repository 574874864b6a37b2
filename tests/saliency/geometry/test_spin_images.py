"""Spin images (Johnson & Hebert 1999) of the geometry layer, against values worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from saliency.geometry import ball_neighbourhoods, ball_spin_images, spin_images


def test_known_image_with_bilinear_spreading_between_bin_centres():
    # centre at the origin, normal +z, r = 1, 2 x 2 bins: bin centres at α = 0.25, 0.75 and
    # β = -0.5, 0.5 (rows are β from -r up)
    points = np.array([
        [0.0, 0.0, 0.0],    # α 0 (before the first centre: all in α-bin 0), β 0 (half-way)
        [0.75, 0.0, 0.0],   # α 0.75 (on the second centre), β 0 (half-way)
        [0.0, 0.3, -0.6],   # α 0.3 (0.9 / 0.1 between the α bins), β -0.6 (below the first centre)
        [1.2, 0.0, 0.0],    # beyond the support: ignored
    ])
    normals = np.tile([0.0, 0.0, 1.0], (4, 1))
    hoods = ball_neighbourhoods(points, np.array([5.0]), centres=np.array([0]))
    image = spin_images(points, normals, hoods, 1.0, n_alpha=2, n_beta=2)
    # (β0, α0) = .5 + .9, (β0, α1) = .5 + .1, (β1, α0) = .5, (β1, α1) = .5
    np.testing.assert_allclose(image, [[1.4, 0.6, 0.5, 0.5]])
    assert image.sum() == pytest.approx(3.0)  # the support points, the centre included


def test_height_sign_follows_the_normal():
    points = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.9]])
    hoods = ball_neighbourhoods(points, np.array([5.0]), centres=np.array([0]))
    up = spin_images(points, np.tile([0.0, 0.0, 1.0], (2, 1)), hoods, 1.0, n_alpha=1, n_beta=4)
    down = spin_images(points, np.tile([0.0, 0.0, -1.0], (2, 1)), hoods, 1.0, n_alpha=1, n_beta=4)
    # β bins centred at -.75, -.25, .25, .75: the centre splits over the middle two; β = .9
    # lies past the top centre, β = -.9 past the bottom one
    np.testing.assert_allclose(up, [[0.0, 0.5, 0.5, 1.0]])
    np.testing.assert_allclose(down, [[1.0, 0.5, 0.5, 0.0]])


def test_invariant_to_rotation_and_translation():
    rng = np.random.default_rng(3)
    points = rng.normal(size=(300, 3))
    normals = rng.normal(size=(300, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    hoods = ball_neighbourhoods(points, np.full(300, 1.0))
    images = spin_images(points, normals, hoods, 1.0, n_alpha=3, n_beta=5)
    rotation = Rotation.from_euler("xyz", [20, -70, 145], degrees=True).as_matrix()
    moved = points @ rotation.T + [4.0, -2.0, 1.0]
    moved_hoods = ball_neighbourhoods(moved, np.full(300, 1.0))
    moved_images = spin_images(moved, normals @ rotation.T, moved_hoods, 1.0, n_alpha=3, n_beta=5)
    np.testing.assert_allclose(moved_images, images, atol=1e-9)
    # every image holds the points within the radius (the centre included)
    inside = (np.linalg.norm(points[:, None] - points[None], axis=2) <= 1.0).sum(axis=1)
    np.testing.assert_allclose(images.sum(axis=1), inside)


def test_bad_arguments_raise():
    points = np.zeros((2, 3))
    hoods = ball_neighbourhoods(np.array([[0.0, 0, 0], [1, 0, 0]]), np.array([1.0]),
                                centres=np.array([0]))
    with pytest.raises(ValueError, match="radius"):
        spin_images(points, points, hoods, 0.0)
    with pytest.raises(ValueError, match="n_alpha"):
        spin_images(points, points, hoods, 1.0, n_alpha=0)


@pytest.mark.parametrize("radius", [0.1, 0.5, 1.5])
def test_ball_spin_images_are_the_images_of_the_ball_neighbourhoods_bit_for_bit(radius):
    rng = np.random.default_rng(3)
    points = rng.normal(size=(3000, 3))
    normals = rng.normal(size=(3000, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    centres = np.arange(0, 3000, 7)
    hoods = ball_neighbourhoods(points, np.full(len(centres), radius), centres=centres)
    expected = spin_images(points, normals, hoods, radius, 6, 5)
    found = ball_spin_images(points, normals, centres, radius, 6, 5)
    assert found.shape == (len(centres), 30)
    assert np.array_equal(found.view(np.int64), expected.view(np.int64))


def test_ball_spin_images_reject_a_bad_radius():
    with pytest.raises(ValueError, match="radius"):
        ball_spin_images(np.zeros((4, 3)), np.ones((4, 3)), np.arange(4), 0.0)
