"""FPFH against its definition: hand-computed pairs, planes, spheres, a loop reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from saliency.geometry import (
    N_BINS,
    ShapeGeometry,
    chi_square,
    chi_square_pairs,
    chi_square_rows,
    density_neighbours,
    feature_bins,
    fpfh,
    knn_neighbourhoods,
    normalise_subhistograms,
    pair_features,
    radius_neighbourhoods,
    spfh,
)
from tests.support.shapes import fibonacci_sphere, spiky_sphere


def one(vector):
    return np.asarray([vector], dtype=float)


def test_pair_features_hand_computed():
    # n1 is perpendicular to the joining line, n2 is not: PCL swaps source and target
    n2 = np.array([1.0, 1.0, 1.0]) / math.sqrt(3)
    f1, f2, f3, valid = pair_features(one([0, 0, 0]), one([0, 0, 1]), one([1, 0, 0]), one(n2))
    assert valid[0]
    # u = n2, v = (-1,0,0) x n2 / |.| = (0,1,-1)/sqrt2, w = u x v = (-2,1,1)/sqrt6, target n1
    assert f3[0] == pytest.approx(-1 / math.sqrt(3))
    assert f2[0] == pytest.approx(-1 / math.sqrt(2))
    assert f1[0] == pytest.approx(math.atan2(1 / math.sqrt(6), 1 / math.sqrt(3)))


def test_pair_features_do_not_depend_on_the_order_of_the_pair():
    rng = np.random.default_rng(3)
    p1, p2 = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    n1 = rng.normal(size=(50, 3))
    n2 = rng.normal(size=(50, 3))
    n1 /= np.linalg.norm(n1, axis=1, keepdims=True)
    n2 /= np.linalg.norm(n2, axis=1, keepdims=True)
    forward = pair_features(p1, n1, p2, n2)
    backward = pair_features(p2, n2, p1, n1)
    for a, b in zip(forward, backward, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-12)


def test_degenerate_pairs_are_rejected():
    # coincident points, and a joining line parallel to the source normal
    f1, f2, f3, valid = pair_features(
        np.zeros((2, 3)), one([0, 0, 1]).repeat(2, 0), np.array([[0, 0, 0], [0, 0, 1.0]]),
        one([0, 0, 1]).repeat(2, 0),
    )
    assert not valid.any()
    assert not (f1.any() or f2.any() or f3.any())


def test_a_pair_parallel_up_to_round_off_is_rejected_as_an_exactly_parallel_one():
    """Across a thin wall the joining line is the normal: exactly parallel on an axis-aligned
    model, parallel up to round-off (or a PCA normal's 1e-7) once turned; both rejected, a
    pair tilted by 1e-3 rad is not (SHREC mesh 342, issue 28)."""
    rotations = Rotation.random(5, random_state=0).as_matrix()
    p1, p2 = one([0.0, 0.0, 0.0]), one([0.0, 0.0, 0.02])
    for tilt, expected in ((0.0, False), (1e-7, False), (1e-3, True)):
        # both normals off the line by the tilt: p1 is the source
        n1, n2 = one([math.sin(tilt), 0.0, -math.cos(tilt)]), one([0.0, math.sin(tilt),
                                                                    math.cos(tilt)])
        for rotation in (np.eye(3), *rotations):
            valid = pair_features(p1 @ rotation.T, n1 @ rotation.T, p2 @ rotation.T,
                                  n2 @ rotation.T)[3]
            assert valid[0] == expected, (tilt, rotation)


def test_opposite_normals_give_one_half_turn_whatever_the_rotation():
    """``f1`` of opposite normals is pi, never -pi (the sign of a zero), turned or not."""
    p1, p2, normal = one([0.0, 0.0, 0.0]), one([0.1, 0.0, 0.02]), one([0.0, 0.0, 1.0])
    for rotation in (np.eye(3), *Rotation.random(20, random_state=2).as_matrix()):
        f1, _, _, valid = pair_features(p1 @ rotation.T, -normal @ rotation.T, p2 @ rotation.T,
                                        normal @ rotation.T)
        assert valid[0]
        assert f1[0] == np.pi


def test_a_target_normal_along_v_has_angle_zero_whatever_the_rotation():
    """``f1 = atan2(w . n_t, u . n_t)`` of a target normal along ``v`` is atan2(0, 0): 0,
    turned or not (round-off would give any angle; SHREC mesh 324)."""
    p1, p2 = one([0.0, 0.0, 0.0]), one([0.1, 0.0, 0.0])
    n1, n2 = one([0.0, 0.0, 1.0]), one([0.0, 1.0, 0.0])  # v = d x u along -y
    for rotation in (np.eye(3), *Rotation.random(20, random_state=3).as_matrix()):
        f1, f2, _, valid = pair_features(p1 @ rotation.T, n1 @ rotation.T, p2 @ rotation.T,
                                         n2 @ rotation.T)
        assert valid[0]
        assert abs(f2[0]) == pytest.approx(1.0)
        assert f1[0] == 0.0


def test_fpfh_of_a_thin_slab_is_invariant_to_rotation():
    # two 8 x 8 grids 0.02 apart (spacing 0.1), normals outward: each point's nearest
    # neighbour is across the wall, on its normal's line
    grid = np.stack(np.meshgrid(np.arange(8) * 0.1, np.arange(8) * 0.1, indexing="ij"),
                    axis=-1).reshape(-1, 2)
    points = np.concatenate([np.c_[grid, np.zeros(64)], np.c_[grid, np.full(64, 0.02)]])
    normals = np.repeat([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]], 64, axis=0)
    hoods = knn_neighbourhoods(points, 5)
    base = fpfh(points, normals, hoods)
    for rotation in Rotation.random(3, random_state=1).as_matrix():
        turned = fpfh(points @ rotation.T, normals @ rotation.T, hoods)
        np.testing.assert_allclose(turned, base, atol=1e-9)


def test_feature_bins_follow_pcl():
    bins = feature_bins(np.array([-np.pi, 0.0, np.pi]), np.array([-1.0, 0.0, 1.0]),
                        np.array([-1.0, 0.02, 1.0]))
    np.testing.assert_array_equal(bins, [[0, 0, 0], [5, 5, 5], [10, 10, 10]])


def plane(n: int = 400) -> np.ndarray:
    side = int(math.sqrt(n))
    u, v = np.meshgrid(np.arange(side) * 0.1, np.arange(side) * 0.1)
    return np.column_stack([u.ravel(), v.ravel(), np.zeros(side * side)])


@pytest.mark.parametrize("absolute", [False, True])
def test_plane_gives_a_single_bin_per_feature(absolute):
    points = plane()
    normals = np.tile([0.0, 0.0, 1.0], (len(points), 1))
    histogram = fpfh(points, normals, radius_neighbourhoods(points, 0.25), absolute=absolute)
    expected = np.zeros(3 * N_BINS)
    expected[[5, N_BINS + 5, 2 * N_BINS + 5]] = 100.0
    np.testing.assert_allclose(histogram, np.tile(expected, (len(points), 1)), atol=1e-9)


def test_sphere_histogram_is_the_same_everywhere():
    points = fibonacci_sphere(1500)
    histogram = fpfh(points, points, radius_neighbourhoods(points, 0.8))
    # the large radius spreads f1 and f3 over several bins: not a trivial histogram
    assert (histogram.mean(axis=0)[:N_BINS] > 1).sum() >= 2
    assert (histogram.mean(axis=0)[2 * N_BINS:] > 1).sum() >= 2
    deviation = np.abs(histogram - histogram.mean(axis=0)).sum(axis=1)
    assert deviation.max() < 3.0  # of a total mass of 300


def reference_fpfh(points, normals, k, absolute):
    """PCL's FPFHEstimation written out with loops (brute-force k nearest, self included)."""
    n = len(points)
    order = np.argsort(((points[:, None] - points[None]) ** 2).sum(axis=2), axis=1, kind="stable")
    hoods = order[:, : k + 1]
    simple = np.zeros((n, 33))
    for i in range(n):
        increment = 100.0 / (len(hoods[i]) - 1)
        for j in hoods[i]:
            if j == i:
                continue
            f = [x[0] for x in pair_features(points[[i]], normals[[i]], points[[j]], normals[[j]])]
            if not f[3]:
                continue
            values = np.abs(f[:3]) if absolute else f[:3]
            bins = feature_bins(*(np.array([v]) for v in values))[0]
            for feature in range(3):
                simple[i, feature * 11 + bins[feature]] += increment
    result = np.zeros((n, 33))
    for i in range(n):
        for j in hoods[i]:
            distance2 = ((points[i] - points[j]) ** 2).sum()
            if distance2 == 0:
                continue
            result[i] += simple[j] / distance2
        for feature in range(3):
            part = result[i, feature * 11:(feature + 1) * 11]
            part *= 100.0 / part.sum()
    return result


@pytest.mark.parametrize("absolute", [False, True])
def test_fpfh_matches_a_loop_implementation_of_pcl(absolute):
    points, _ = spiky_sphere(120)
    rng = np.random.default_rng(0)
    normals = points / np.linalg.norm(points, axis=1, keepdims=True)
    normals = normals + 0.2 * rng.normal(size=points.shape)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    ours = fpfh(points, normals, knn_neighbourhoods(points, 9), absolute=absolute)
    np.testing.assert_allclose(ours, reference_fpfh(points, normals, 9, absolute), atol=1e-9)


def test_absolute_features_use_only_upper_half_bins():
    points, _ = spiky_sphere(800)
    rng = np.random.default_rng(1)
    normals = rng.normal(size=points.shape)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    histogram = fpfh(points, normals, knn_neighbourhoods(points, 12), absolute=True)
    lower = histogram.reshape(-1, 3, N_BINS)[:, :, :5]
    assert lower.max() == 0
    assert histogram.reshape(-1, 3, N_BINS).sum(axis=2) == pytest.approx(100.0)


def test_rusu2009_weighting_adds_the_point_own_spfh():
    points, _ = spiky_sphere(300)
    normals = points / np.linalg.norm(points, axis=1, keepdims=True)
    hoods = knn_neighbourhoods(points, 8)
    simple = spfh(points, normals, hoods)
    paper = fpfh(points, normals, hoods, weighting="rusu2009")
    # a point whose neighbours all share its SPFH keeps that SPFH exactly
    same = np.all(simple[hoods.indices.reshape(-1, 9)] == simple[:, None, :], axis=(1, 2))
    assert same.any()
    np.testing.assert_allclose(paper[same], simple[same] / simple[same].reshape(-1, 3, 11).sum(2)
                               .repeat(11, axis=1) * 100)
    assert not np.allclose(paper, fpfh(points, normals, hoods))


def test_fpfh_is_invariant_to_rigid_motion_and_scale():
    points, _ = spiky_sphere(600)
    normals = points / np.linalg.norm(points, axis=1, keepdims=True)
    rotation = Rotation.from_euler("xyz", [0.3, -1.1, 2.0]).as_matrix()
    moved = 7.5 * points @ rotation.T + [3.0, -2.0, 10.0]
    base = fpfh(points, normals, knn_neighbourhoods(points, 10))
    other = fpfh(moved, normals @ rotation.T, knn_neighbourhoods(moved, 10))
    np.testing.assert_allclose(base, other, atol=1e-6)


def test_point_set_fpfh_grows_the_radius_to_six_neighbours():
    points = fibonacci_sphere(1000)
    described = ShapeGeometry(points).point_set_fpfh(1e-4)
    assert described.n_neighbours >= 6
    assert described.radius > 1e-4
    assert described.descriptors.shape == (1000, 33)
    # oriented outward
    assert (np.einsum("ij,ij->i", described.normals, points) > 0).all()


def test_bad_input_raises():
    points = plane(100)
    hoods = knn_neighbourhoods(points, 5)
    with pytest.raises(ValueError, match="normals"):
        fpfh(points, np.zeros((3, 3)), hoods)
    with pytest.raises(ValueError, match="weighting"):
        fpfh(points, np.tile([0.0, 0, 1], (100, 1)), hoods, weighting="bogus")
    with pytest.raises(ValueError, match="k=100"):
        knn_neighbourhoods(points, 100)
    with pytest.raises(ValueError, match="too few"):
        ShapeGeometry(np.random.default_rng(0).normal(size=(6, 3))).point_set_fpfh(10.0)
    # a cloud smaller than the grown neighbourhoods still gets descriptors
    assert ShapeGeometry(points[:20]).point_set_fpfh(1e-3).descriptors.shape == (20, 33)


def test_chi_square_against_the_formula():
    rng = np.random.default_rng(2)
    a, b = rng.random((5, 33)), rng.random((4, 33))
    a[0, :3] = 0
    b[1, :3] = 0
    expected = np.array([
        [sum((x - y) ** 2 / (x + y) for x, y in zip(u, v, strict=True) if x + y > 0) for v in b]
        for u in a
    ])
    np.testing.assert_allclose(chi_square(a, b), expected)
    np.testing.assert_allclose(chi_square_rows(a[:4], b), np.diag(expected[:4]))
    np.testing.assert_allclose(chi_square_pairs(a, [4, 0], b, [3, 1]), expected[[4, 0], [3, 1]])
    assert chi_square(a, a).diagonal() == pytest.approx(0)


@pytest.mark.parametrize("radius", [0.0, -1.0, float("nan")])
def test_point_set_fpfh_rejects_a_radius_that_is_not_a_positive_length(radius):
    points = np.random.default_rng(0).normal(size=(100, 3))
    with pytest.raises(ValueError, match="radius: expected a positive length"):
        ShapeGeometry(points).point_set_fpfh(radius)


def _density_step_by_step(tree, points, radius):
    """Tasse et al.'s loop as written: count at every step of 10 %."""
    while True:
        n = int((tree.query_ball_point(points, radius, return_length=True) - 1).sum()
                // len(points))
        if n >= 6:
            return n, radius
        radius *= 1.1


@pytest.mark.parametrize("radius", [1e-4, 0.01, 0.05, 0.3, 2.0])
def test_density_neighbours_is_the_step_by_step_loop(radius):
    rng = np.random.default_rng(3)
    # a dense blob and a sparse cloud: the pilot sample under- or over-predicts the step
    points = np.vstack([rng.normal(scale=0.02, size=(3000, 3)), rng.uniform(-1, 1, (2000, 3))])
    tree = cKDTree(points)
    assert density_neighbours(tree, points, radius) == _density_step_by_step(tree, points, radius)



def test_subhistogram_normalisation_is_numpys_bit_for_bit():
    rng = np.random.default_rng(4)
    histogram = rng.random((500, 33)) * (rng.random((500, 33)) < 0.4)
    histogram *= 10.0 ** rng.integers(-6, 6, size=(500, 33))  # wide range: order matters
    histogram[:5, :11] = 0.0  # empty sub-histograms stay zero
    parts = histogram.reshape(500, 3, 11)
    sums = parts.sum(axis=2, keepdims=True)
    want = np.divide(100.0 * parts, sums, out=np.zeros_like(parts), where=sums > 0)
    got = normalise_subhistograms(histogram)
    np.testing.assert_array_equal(got, want.reshape(500, 33))
    assert not got[:5, :11].any() and got is not histogram
    with pytest.raises(ValueError, match="histogram"):
        normalise_subhistograms(np.ones((3, 32)))
