"""SCS's numerical hygiene and its open readings (atom_norm, feature_scaling, radius_rule)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from datasets.synthetic import bumpy_sphere_cloud
from saliency.geometry import (
    build_grid,
    orient_normals,
    pca_frames,
    quadric_coefficients,
    quadric_residuals,
    radius_neighbourhoods,
    validate_points,
)
from saliency.scs._adaptive_radius import adaptive_radii, mitra_radius, principal_curvature_bound
from saliency.scs._estimator import SparseCodingSaliency, canonical_order, unit_rows
from saliency.scs._features import scale_channels
from saliency.scs._sparse_coding import codelengths
from saliency.scs._surrounding import unique_atoms

READINGS = list(itertools.product(("none", "l2"), ("raw", "minmax", "rank", "standard"),
                                  ("knn_floor", "adaptive")))


@pytest.fixture(scope="module")
def shape() -> np.ndarray:
    return bumpy_sphere_cloud(1200, seed=5)


# ---------------------------------------------------------------- hygiene
def test_near_duplicate_atoms_are_merged_within_the_relative_tolerance():
    values = np.array([[0.0, 0.0], [1.0, 10.0], [1.0 + 1e-8, 10.0 - 1e-7], [2.0, 20.0]])
    surrounding = np.array([[1, 2, 3]])
    # channel ranges are 2 and 20: 1e-8 and 1e-7 are within 1e-6 of them
    atoms, n_atoms = unique_atoms(surrounding, values, tolerance=1e-6)
    assert n_atoms.tolist() == [2] and atoms[0, :2].tolist() == [1, 3]
    atoms, n_atoms = unique_atoms(surrounding, values, tolerance=1e-12)
    assert n_atoms.tolist() == [3]


def test_model_codelength_threshold_is_relative_to_the_code():
    signals = np.zeros((3, 2))
    dictionaries = np.zeros((3, 3, 2))
    codes = np.array([[1e3, 1e-4, 0.0], [1e-12, 1e-13, 0.0], [0.0, 0.0, 0.0]])
    model, _ = codelengths(signals, dictionaries, codes, tolerance=1e-6)
    # 1e-4 is 1e-7 of 1e3: round-off sized; 1e-13 is 0.1 of 1e-12: a real coefficient
    assert model.tolist() == [1, 2, 0]


def test_huge_coordinates_are_an_error_not_a_zero_map(shape):
    with pytest.raises(ValueError, match="overflow"):
        SparseCodingSaliency().compute(shape * 1e300)
    with pytest.raises(ValueError, match="overflow"):
        validate_points(np.array([[1e160, 0, 0], [0, 1, 0], [0, 0, 1]]))
    # large but safe coordinates still work
    assert np.isfinite(SparseCodingSaliency().compute(shape * 1e100)).all()


def test_orientation_of_a_planar_component_does_not_hinge_on_round_off():
    # a flat grid patch far from a sphere: its own component of the orientation graph;
    # its outward side is the one facing away from the centroid of the whole cloud
    grid = np.stack(np.meshgrid(np.linspace(0, 1, 20), np.linspace(0, 1, 20)), -1).reshape(-1, 2)
    patch = np.column_stack([grid, np.full(len(grid), 5.0)])
    sphere = bumpy_sphere_cloud(400, seed=1)
    points = np.vstack([sphere, patch])
    normals = np.tile([0.0, 0.0, 1.0], (len(points), 1))
    normals[: len(sphere)] = sphere / np.linalg.norm(sphere, axis=1, keepdims=True)
    rng = np.random.default_rng(0)
    for trial in range(5):
        signs = rng.choice([-1.0, 1.0], size=(len(points), 1))
        jitter = rng.normal(0, 1e-12, points.shape) if trial else 0.0
        oriented = orient_normals(points + jitter, normals * signs, k=8)
        assert (oriented[len(sphere):, 2] == 1.0).all()
        assert (np.einsum("ij,ij->i", oriented[: len(sphere)], sphere) > 0).all()


def test_canonical_order_sorts_lexicographically():
    points = np.array([[1.0, 0, 0], [0, 2, 0], [0, 1, 5], [0, 1, 3]])
    assert canonical_order(points).tolist() == [3, 2, 1, 0]


def test_unit_rows():
    values = np.array([[3.0, 4.0], [0.0, 0.0]])
    assert np.allclose(unit_rows(values), [[0.6, 0.8], [0.0, 0.0]])


def test_standard_scaling_is_a_population_z_score():
    values = np.column_stack([np.arange(5.0), np.full(5, 3.0)])
    scaled = scale_channels(values, "standard")
    assert np.allclose(scaled[:, 0], (np.arange(5) - 2) / np.sqrt(2))
    assert (scaled[:, 1] == 0).all()


# ---------------------------------------------------------------- adaptive radius
def test_quadric_fit_is_exact_on_a_quadric_and_measures_noise():
    rng = np.random.default_rng(2)
    xy = rng.uniform(-0.2, 0.2, (4000, 2))
    height = 0.5 * xy[:, 0] ** 2 - 0.3 * xy[:, 1] ** 2
    points = np.column_stack([xy, height])
    hoods = radius_neighbourhoods(points, 0.03, 8)
    _, _, frames = pca_frames(points, hoods)
    coefficients = quadric_coefficients(points, hoods, frames)
    inner = np.abs(points[:, :2]).max(axis=1) < 0.1
    # (the PCA frame is tilted off the apex: higher-order terms remain, ~1e-7 here)
    assert np.quantile(quadric_residuals(points, hoods, frames, coefficients)[inner], 0.9) < 1e-6
    # curvatures 1 and -0.6 at the apex: the bound is the largest magnitude
    apex = np.argmin(np.linalg.norm(xy, axis=1))
    assert principal_curvature_bound(coefficients[[apex]])[0] == pytest.approx(1.0, rel=0.05)
    noisy = points + np.column_stack([np.zeros((4000, 2)), rng.normal(0, 1e-3, 4000)])
    _, _, frames = pca_frames(noisy, hoods)
    residual = quadric_residuals(noisy, hoods, frames, quadric_coefficients(noisy, hoods, frames))
    # least squares with 5 parameters over n points leaves about σ sqrt(1 - 5/n)
    assert 0.6e-3 < np.median(residual[inner]) < 1.05e-3


def test_mitra_radius_formula():
    # ((σ / sqrt(ρ) + σ²) / κ)^(1/3) with unit constants
    assert mitra_radius(np.array([2.0]), np.array([100.0]), 0.01)[0] == pytest.approx(
        ((0.01 / 10 + 1e-4) / 2.0) ** (1 / 3))
    assert mitra_radius(np.array([0.0]), np.array([100.0]), 0.0)[0] == 0.0
    assert np.isinf(mitra_radius(np.array([0.0]), np.array([100.0]), 0.01)[0])


def test_adaptive_radii_follow_noise_and_curvature():
    from scipy.spatial import cKDTree

    def kth(cloud, k):
        return cKDTree(cloud).query(cloud, k + 1)[0][:, -1]

    rng = np.random.default_rng(3)
    plane = np.column_stack([rng.uniform(-1, 1, (3000, 2)), np.zeros(3000)])
    # no noise: the smallest neighbourhood is best, whatever the curvature
    exact = adaptive_radii(plane, build_grid(plane, 0.1), 8, 40, 0.5)
    assert np.allclose(exact, kth(plane, 8))
    # noise on a flat surface: larger neighbourhoods (the fitted curvature is itself noise,
    # ~σ/r², so the rule cannot reach the largest ones: see the module docstring)
    noisy = plane + np.column_stack([np.zeros((3000, 2)), rng.normal(0, 0.01, 3000)])
    flat = adaptive_radii(noisy, build_grid(noisy, 0.1), 8, 40, 0.5)
    assert (flat >= kth(noisy, 8) - 1e-12).all() and (flat <= kth(noisy, 40) + 1e-12).all()
    assert np.median(flat) > 1.05 * np.median(exact)


# ---------------------------------------------------------------- every reading
@pytest.mark.parametrize(("atom_norm", "feature_scaling", "radius_rule"), READINGS)
def test_every_reading_is_invariant_and_permutes_exactly(shape, atom_norm, feature_scaling,
                                                         radius_rule):
    method = SparseCodingSaliency(atom_norm=atom_norm, feature_scaling=feature_scaling,
                                  radius_rule=radius_rule, radius=0.06)
    saliency = method.compute(shape)
    assert saliency.min() == 0.0 and saliency.max() == 1.0
    permutation = np.random.default_rng(1).permutation(len(shape))
    assert np.array_equal(method.compute(shape[permutation]), saliency[permutation])
    moved = method.compute(shape * 7.5 + np.array([3.0, -40.0, 2.0]))
    if feature_scaling == "rank":
        # ranks of values equal up to round-off follow the round-off of the move
        assert np.corrcoef(moved, saliency)[0, 1] > 0.999
    else:
        assert np.allclose(moved, saliency, atol=1e-6)


def test_max_neighbours_below_k_min_is_an_error(shape):
    with pytest.raises(ValueError, match="max_neighbours: 4 is below k_min = 8"):
        SparseCodingSaliency(max_neighbours=4, k_min=8).compute(shape[:60])
