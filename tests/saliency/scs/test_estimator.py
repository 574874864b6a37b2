"""SCS (the paper's method): its steps, its algebra and its invariances."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from datasets.synthetic import bumpy_sphere_cloud
from saliency.geometry import pca_frames, radius_neighbourhoods
from saliency.scs._estimator import SparseCodingSaliency, fuse_codelengths, unit_rows
from saliency.scs._features import global_rarity, scale_channels, scale_vectors
from saliency.scs._surrounding import ray_count, surrounding_centres, unique_atoms


def scs_map(points: np.ndarray, **params) -> np.ndarray:
    """SCS map of a bare cloud with the given parameters."""
    return SparseCodingSaliency(**params).compute(points)


@pytest.fixture(scope="module")
def shape() -> np.ndarray:
    return bumpy_sphere_cloud(1500)


@pytest.fixture(scope="module")
def fitted(shape):
    method = SparseCodingSaliency(radius=0.08)
    saliency = method.compute(shape)
    return method, saliency


# ---------------------------------------------------------------- the steps
def test_fusion_and_normalisation_algebra():
    model = np.array([1.0, 3.0, 2.0, 5.0])
    data = np.array([10.0, 0.0, 5.0, 10.0])
    m = np.array([0.0, 0.5, 0.25, 1.0])
    d = np.array([1.0, 0.0, 0.5, 1.0])
    assert np.allclose(fuse_codelengths(model, data, "product"), m * d)
    assert np.allclose(fuse_codelengths(model, data, "sum"), m + d)
    assert np.allclose(fuse_codelengths(model, data, "max"), np.maximum(m, d))
    assert np.allclose(fuse_codelengths(model, data, "min"), np.minimum(m, d))
    assert np.allclose(fuse_codelengths(model, data, "sparsity"), m)
    # a constant codelength normalises to 0
    assert not fuse_codelengths(np.full(4, 2.0), data, "product").any()
    with pytest.raises(ValueError, match="fusion"):
        fuse_codelengths(model, data, "mean")


def test_feature_scaling_modes():
    values = np.array([[3.0, 1.0], [1.0, 1.0], [2.0, 1.0], [2.0, 1.0]])
    assert np.array_equal(scale_channels(values, "raw"), values)
    assert np.allclose(scale_channels(values, "minmax"), [[1, 0], [0, 0], [0.5, 0], [0.5, 0]])
    assert np.allclose(scale_channels(values, "rank")[:, 0], [1.0, 0.0, 0.5, 0.5])
    with pytest.raises(ValueError, match="feature_scaling"):
        scale_channels(values, "zscore")


@pytest.mark.parametrize("mode", ["minmax", "standard"])
def test_joint_scaling_turns_with_the_normals(mode):
    rng = np.random.default_rng(4)
    normals = unit_rows(rng.normal(size=(500, 3)) + np.array([0.3, 0.0, 0.0]))
    features = np.column_stack([normals, rng.normal(size=500)])
    rotation = Rotation.random(random_state=5).as_matrix()
    scaled = scale_channels(features, f"{mode}_joint", vector_columns=3)
    turned = scale_channels(np.column_stack([normals @ rotation.T, features[:, 3]]),
                            f"{mode}_joint", vector_columns=3)
    # the scaled normals turn with the input; the other channel is scaled alone
    assert np.allclose(turned[:, :3], scaled[:, :3] @ rotation.T, atol=1e-12)
    assert np.allclose(scaled[:, 3], scale_channels(features[:, 3], mode))
    centred = normals - normals.mean(axis=0)
    if mode == "minmax":  # in a ball of diameter 1 about 0
        assert np.linalg.norm(scaled[:, :3], axis=1).max() == pytest.approx(0.5)
        spread = 2 * np.linalg.norm(centred, axis=1).max()
    else:  # unit mean variance per component
        assert (scaled[:, :3] ** 2).sum(axis=1).mean() == pytest.approx(3.0)
        spread = np.sqrt((centred**2).sum(axis=1).mean() / 3)
    assert np.allclose(scaled[:, :3], centred / spread)
    # per-axis scaling does not turn with them
    per_axis = scale_channels(normals, mode)
    assert not np.allclose(scale_channels(normals @ rotation.T, mode), per_axis @ rotation.T,
                           atol=1e-3)
    # a constant vector has no spread: 0
    assert not scale_channels(np.ones((4, 3)), f"{mode}_joint", vector_columns=3).any()


def test_rank_has_no_joint_form():
    with pytest.raises(ValueError, match="'rank' has no joint"):
        scale_vectors(np.eye(3), "rank")


def test_global_rarity_is_the_distance_to_the_global_mean():
    means = np.array([[0.0, 0.0, 1.0, 2.0], [0.0, 0.0, 1.0, -1.0]])
    assert np.allclose(global_rarity(means, np.array([0.0, 0.0, 1.0, 0.5])), [1.5, 1.5])


def test_surrounding_centres_are_the_nearest_projected_neighbours(shape):
    hoods = radius_neighbourhoods(shape, 0.15, 8)
    _, _, frames = pca_frames(shape, hoods)
    found = surrounding_centres(shape, hoods, frames, theta=30, ring=1.0)
    assert found.shape == (len(shape), 12)
    angles = np.deg2rad(30.0 * np.arange(12))
    for i in range(0, len(shape), 97):
        members = hoods.indices[hoods.indptr[i] : hoods.indptr[i + 1]]
        members = members[members != i]
        offsets = shape[members] - shape[i]
        u, v = offsets @ frames[i][:, 2], offsets @ frames[i][:, 1]
        marks = hoods.radii[i] * np.column_stack([np.cos(angles), np.sin(angles)])
        gaps = ((u[None, :] - marks[:, :1]) ** 2 + (v[None, :] - marks[:, 1:]) ** 2)
        assert found[i].tolist() == members[np.argmin(gaps, axis=1)].tolist()
    assert ray_count(30) == 12 and ray_count(45) == 8
    with pytest.raises(ValueError, match="theta"):
        ray_count(0)


def test_unique_atoms_keeps_each_centre_once():
    surrounding = np.array([[4, 4, 2, -1, 2, 7], [1, 1, 1, 1, 1, 1]])
    atoms, n_atoms = unique_atoms(surrounding)
    assert n_atoms.tolist() == [3, 1]
    assert atoms.tolist() == [[4, 2, 7, -1, -1, -1], [1, -1, -1, -1, -1, -1]]
    # equal values count as one atom
    values = np.array([[0.0], [1.0], [5.0], [0.0], [3.0], [0.0], [0.0], [5.0]])
    atoms, n_atoms = unique_atoms(surrounding, values)
    assert atoms[0].tolist() == [4, 2, -1, -1, -1, -1]


# ----------------------------------------------------------- the whole method
def test_output_and_intermediate_results(shape, fitted):
    method, saliency = fitted
    n = len(shape)
    assert saliency.shape == (n,) and saliency.min() == 0.0 and saliency.max() == 1.0
    assert method.features_.shape == (n, 5) and method.descriptors_.shape == (n, 5)
    assert np.allclose(np.linalg.norm(method.normals_, axis=1), 1.0)
    # outward normals on the (star-shaped) bumpy sphere
    assert (np.einsum("ij,ij->i", method.normals_, shape) > 0).mean() > 0.99
    assert method.codes_.shape == (n, 12) and (method.n_atoms_ <= 12).all()
    assert not method.codes_[np.arange(12)[None, :] >= method.n_atoms_[:, None]].any()
    assert np.array_equal(method.model_codelength_, (np.abs(method.codes_) > 1e-10).sum(axis=1))
    assert (method.data_codelength_ >= 0).all()
    assert method.scale_ == pytest.approx(np.linalg.norm(shape - shape.mean(0), axis=1).max())


def test_descriptors_are_neighbourhood_means(shape, fitted):
    method, _ = fitted
    normalised = (shape - shape.mean(axis=0)) / method.scale_
    hoods = radius_neighbourhoods(normalised, 0.08, method.k_min)
    assert np.allclose(hoods.radii, method.radii_)
    assert np.allclose(hoods.mean(method.features_), method.descriptors_)
    first_four = method.features_[:, :4]
    rarity = global_rarity(hoods.mean(first_four), first_four.mean(axis=0))
    assert np.allclose(method.features_[:, 4], scale_channels(rarity, method.feature_scaling))


def _turned(points: np.ndarray, seed: int) -> np.ndarray:
    """``points`` turned about their centroid by a seeded random rotation."""
    rotation = Rotation.random(random_state=seed).as_matrix()
    centre = points.mean(axis=0)
    return (points - centre) @ rotation.T + centre, rotation


@pytest.mark.parametrize("atom_norm", ["none", "l2"])
def test_rotation_keeps_codes_but_not_the_l1_residual(shape, atom_norm):
    # per-axis scalings (minmax, rank) rescale the normal channels: raw and the joint
    # scalings keep the codes
    params = dict(radius=0.08, feature_scaling="raw", atom_norm=atom_norm, residual="l1")
    reference = SparseCodingSaliency(**params)
    saliency = reference.compute(shape)
    turned, rotation = _turned(shape, 2)
    method = SparseCodingSaliency(**params)
    rotated = method.compute(turned)
    assert np.allclose(method.normals_, reference.normals_ @ rotation.T, atol=1e-8)
    assert np.array_equal(method.model_codelength_, reference.model_codelength_)
    # the same codes; their order follows the rays, which start on a sign-ambiguous axis
    assert np.allclose(np.sort(method.codes_, axis=1), np.sort(reference.codes_, axis=1),
                       atol=1e-8)
    # the L1 residual is not rotation invariant: the map changes
    assert not np.allclose(method.data_codelength_, reference.data_codelength_, rtol=1e-6)
    assert np.corrcoef(rotated, saliency)[0, 1] > 0.85


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_default_map_is_rotation_invariant_and_per_axis_scaling_is_not(shape, seed):
    turned, _ = _turned(shape, seed)
    default = scs_map(shape, radius=0.08)
    # the joint normal scaling and the L2 residual: the same map up to round-off
    # (measured: largest difference 8e-15 here)
    assert np.allclose(scs_map(turned, radius=0.08), default, atol=1e-8)
    # per-axis min-max scaling of the normal channels moves the map (r 0.12-0.47 here)
    per_axis = dict(radius=0.08, feature_scaling="minmax")
    assert not np.allclose(scs_map(turned, **per_axis), scs_map(shape, **per_axis), atol=1e-3)


@pytest.mark.parametrize("feature_scaling", ["raw", "minmax"])
def test_sparsity_does_not_increase_with_lambda(shape, feature_scaling):
    lams = [0.01, 0.1, 0.2, 0.4, 0.6, 0.8, 0.9, 2.0]
    sparsity = []
    for lam in lams:
        method = SparseCodingSaliency(radius=0.08, lam=lam, feature_scaling=feature_scaling)
        method.compute(shape)
        sparsity.append(method.model_codelength_.mean())
    assert all(a >= b for a, b in itertools.pairwise(sparsity))
    assert sparsity[0] > sparsity[-1]


def test_compute_grid_reuses_and_matches_single_runs(shape, monkeypatch):
    method = SparseCodingSaliency(radius=0.08)
    grid = [
        {"lam": 0.4, "fusion": "sum"},
        {"lam": 0.9, "fusion": "sparsity", "accumulate": "mean"},
        {"lam": 0.4, "fusion": "min"},
        {"radius": 0.1, "fusion": "max"},
    ]
    calls = {"dictionaries": 0, "codes": 0}
    for name, static in (("dictionaries", False), ("codes", True)):
        original = getattr(SparseCodingSaliency, "_" + name)

        def counted(*args, _original=original, _name=name, **kwargs):
            calls[_name] += 1
            return _original(*args, **kwargs)

        wrapped = staticmethod(counted) if static else counted
        monkeypatch.setattr(SparseCodingSaliency, "_" + name, wrapped)
    maps = method.compute_grid(shape, None, grid)
    # two groups (radius 0.08 and 0.1); codes once per (group, λ)
    assert calls == {"dictionaries": 2, "codes": 3}
    monkeypatch.undo()
    for overrides, point_map in zip(grid, maps, strict=True):
        single = SparseCodingSaliency(**{**method.get_params(), **overrides}).compute(shape)
        assert np.allclose(point_map, single, atol=1e-12)
    with pytest.raises(ValueError, match="unknown parameter"):
        method.compute_grid(shape, None, [{"sigma": 1}])


def test_chunking_and_solvers_do_not_change_the_map(shape, fitted):
    _, saliency = fitted
    chunked = SparseCodingSaliency(radius=0.08, chunk_size=211).compute(shape)
    assert np.allclose(chunked, saliency, atol=1e-12)
    small = shape[:400]
    batched = scs_map(small, radius=0.15)
    assert np.allclose(scs_map(small, radius=0.15, solver="lars"), batched,
                       atol=1e-6)


def test_duplicate_points_and_planar_clouds():
    shape = bumpy_sphere_cloud(600, seed=3)
    doubled = np.vstack([shape, shape[:200]])
    saliency = scs_map(doubled, radius=0.1)
    assert np.isfinite(saliency).all() and saliency.min() >= 0 and saliency.max() <= 1
    assert np.allclose(saliency[:200], saliency[600:])
    rng = np.random.default_rng(4)
    plane = np.column_stack([rng.uniform(-1, 1, (500, 2)), np.zeros(500)])
    flat = SparseCodingSaliency().compute(plane)
    assert np.isfinite(flat).all() and flat.min() >= 0 and flat.max() <= 1


def test_too_few_points_for_k_min():
    with pytest.raises(ValueError, match="k_min"):
        SparseCodingSaliency().compute(bumpy_sphere_cloud(8))


@pytest.mark.realdata
def test_real_mesh_all_solvers_agree(shared_data):
    from benchmarks.studies.scs_readings import FIRST_BUILD
    from datasets.io import read_points
    from saliency.scs._estimator import unit_rows
    from tests.support.lasso import lasso_objective

    points, _ = read_points(shared_data / "shrec07-psb" / "Meshes" / "336.off")
    method = SparseCodingSaliency()
    saliency = method.compute(points)
    assert saliency.shape == (15505,) and saliency.min() == 0 and saliency.max() == 1
    assert 4 <= method.n_atoms_.mean() <= 12
    lars = SparseCodingSaliency(solver="lars").compute(points)
    assert np.corrcoef(lars, saliency)[0, 1] > 0.999
    pytest.importorskip("spams")
    first_build = SparseCodingSaliency(**FIRST_BUILD).compute(points)
    spams_first_build = SparseCodingSaliency(**FIRST_BUILD, solver="spams").compute(points)
    assert np.corrcoef(spams_first_build, first_build)[0, 1] > 0.9999
    # with unit atoms, nearly parallel, SPAMS' LARS stops short on some problems: ours
    # never has the larger objective of eq. 9
    spams = SparseCodingSaliency(solver="spams")
    spams.compute(points)
    coding = unit_rows(method.descriptors_)
    atoms = np.vstack([coding, np.zeros((1, 5))])[method.atoms_]
    ours = lasso_objective(coding, atoms, method.codes_, method.lam)
    theirs = lasso_objective(coding, atoms, spams.codes_, method.lam)
    assert (ours <= theirs + 1e-9).all()
