"""Surface sampling, perturbations, the transfer back to vertices, and the point options."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import trimesh

from datasets import get_dataset
from datasets.model import Model
from datasets.point_options import PointOptions, apply_point_options
from datasets.sampling import (
    PointTransfer,
    add_noise,
    mean_nearest_neighbour_distance,
    sample_surface,
    subsample_indices,
)

SPHERE = trimesh.creation.icosphere(subdivisions=3)  # 642 vertices, radius 1


def sphere_model(model_id: str = "s") -> Model:
    return Model(model_id, "sphere", np.asarray(SPHERE.vertices), np.asarray(SPHERE.faces))


def test_samples_lie_on_their_faces_and_follow_area():
    # two triangles of area 1 and 3 in the plane z = 0
    vertices = np.array([[0.0, 0, 0], [1, 0, 0], [0, 2, 0], [10, 0, 0], [13, 0, 0], [10, 2, 0]])
    faces = np.array([[0, 1, 2], [3, 4, 5]])
    points, face_index = sample_surface(vertices, faces, 20000, seed=1)
    assert points.shape == (20000, 3)
    np.testing.assert_array_equal(points[:, 2], 0)
    assert abs(np.mean(face_index == 1) - 0.75) < 0.015
    # barycentric coordinates of each sample in its own triangle are in [0, 1]
    for f in (0, 1):
        a, b, c = vertices[faces[f]]
        local = points[face_index == f]
        matrix = np.column_stack([b - a, c - a])[:2]
        uv = np.linalg.solve(matrix, (local - a)[:, :2].T).T
        assert (uv >= -1e-12).all() and (uv.sum(axis=1) <= 1 + 1e-12).all()


def test_sampling_is_seeded():
    a, _ = sample_surface(SPHERE.vertices, SPHERE.faces, 100, seed=3)
    b, _ = sample_surface(SPHERE.vertices, SPHERE.faces, 100, seed=3)
    c, _ = sample_surface(SPHERE.vertices, SPHERE.faces, 100, seed=4)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_sampling_errors():
    with pytest.raises(ValueError, match="needs a triangle mesh"):
        sample_surface(SPHERE.vertices, None, 10)
    with pytest.raises(ValueError, match="n_points must be >= 1"):
        sample_surface(SPHERE.vertices, SPHERE.faces, 0)
    flat = np.zeros((3, 3))
    with pytest.raises(ValueError, match="zero surface area"):
        sample_surface(flat, np.array([[0, 1, 2]]), 5)


def test_mean_nearest_neighbour_distance_on_a_grid():
    grid = np.stack(np.meshgrid(np.arange(5), np.arange(4), [0], indexing="ij"), -1).reshape(-1, 3)
    assert mean_nearest_neighbour_distance(grid * 0.5) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="at least 2 points"):
        mean_nearest_neighbour_distance(np.zeros((1, 3)))


def test_noise_sigma_is_a_fraction_of_the_mean_nn_distance():
    points = np.random.default_rng(0).random((4000, 3))
    nn = mean_nearest_neighbour_distance(points)
    noisy = add_noise(points, 0.3, seed=5)
    assert np.std(noisy - points) == pytest.approx(0.3 * nn, rel=0.03)
    np.testing.assert_array_equal(noisy, add_noise(points, 0.3, seed=5))
    assert not np.allclose(noisy, add_noise(points, 0.3, seed=6))
    np.testing.assert_array_equal(add_noise(points, 0.0), points)
    with pytest.raises(ValueError, match="noise must be a finite number >= 0"):
        add_noise(points, -0.1)


def test_subsample_indices():
    kept = subsample_indices(1000, 0.25, seed=2)
    assert len(kept) == 250 and len(np.unique(kept)) == 250
    assert (np.diff(kept) > 0).all() and kept.max() < 1000
    np.testing.assert_array_equal(kept, subsample_indices(1000, 0.25, seed=2))
    assert len(subsample_indices(10, 0.001)) == 1
    np.testing.assert_array_equal(subsample_indices(5, 1.0), np.arange(5))
    for bad in (0, 1.5, float("nan")):
        with pytest.raises(ValueError, match="subsample"):
            subsample_indices(10, bad)


def test_transfer_is_exact_on_coincident_points_and_checks_length():
    vertices = SPHERE.vertices
    values = vertices[:, 0] ** 2
    for method in ("idw", "nearest"):
        transfer = PointTransfer(vertices, vertices, method=method)
        np.testing.assert_allclose(transfer(values), values, atol=1e-9)
    transfer = PointTransfer(vertices, vertices[:100])
    with pytest.raises(ValueError, match=r"shape \(100,\)"):
        transfer(values)
    with pytest.raises(ValueError, match="transfer must be one of"):
        PointTransfer(vertices, vertices, method="cubic")


def test_idw_weights_by_inverse_distance():
    points = np.array([[0.0, 0, 0], [3.0, 0, 0]])
    transfer = PointTransfer(np.array([[1.0, 0, 0]]), points, k=2)
    # distances 1 and 2 -> weights 2/3 and 1/3
    assert transfer(np.array([0.0, 3.0]))[0] == pytest.approx(1.0)
    assert PointTransfer(np.array([[1.0, 0, 0]]), points, method="nearest")(
        np.array([0.0, 3.0])
    )[0] == 0.0


@pytest.mark.parametrize("transfer", ["idw", "nearest"])
def test_surface_sampling_round_trip_preserves_a_positional_map(transfer):
    model = sphere_model()
    surfaced = apply_point_options(
        model, PointOptions(points="surface", n_points=3000, transfer=transfer)
    )
    assert surfaced.point_faces is None and surfaced.points.shape == (3000, 3)

    def field(xyz):
        return np.sin(3 * xyz[:, 0]) + xyz[:, 1] * xyz[:, 2]

    back = surfaced.to_vertices(field(surfaced.points))
    assert back.shape == (model.n_vertices,)
    assert np.corrcoef(back, field(model.vertices))[0, 1] > 0.95


def test_point_options_keep_faces_only_for_the_vertices_one_to_one():
    model = sphere_model()
    assert apply_point_options(model, PointOptions()) is model
    noisy = apply_point_options(model, PointOptions(noise=0.3, seed=1))
    np.testing.assert_array_equal(noisy.point_faces, model.faces)
    assert not np.allclose(noisy.points, model.vertices)
    values = np.arange(model.n_vertices, dtype=float)
    np.testing.assert_array_equal(noisy.to_vertices(values), values)
    np.testing.assert_array_equal(model.points, model.vertices)  # the input is untouched
    sub = apply_point_options(model, PointOptions(subsample=0.5, seed=1))
    assert sub.point_faces is None and len(sub.points) == round(0.5 * model.n_vertices)
    # kept vertices carry their own value back (transfer from clean positions)
    kept = np.flatnonzero(
        np.isin(model.vertices.view([("", float)] * 3), sub.points.view([("", float)] * 3))
    )
    back = sub.to_vertices(np.arange(len(sub.points), dtype=float))
    np.testing.assert_allclose(back[kept], np.arange(len(kept)))


def test_point_options_are_seeded_per_model_not_per_order():
    options = PointOptions(points="surface", n_points=200, noise=0.3, seed=7)
    a = apply_point_options(sphere_model("a"), options)
    again = apply_point_options(sphere_model("a"), options)
    other = apply_point_options(sphere_model("b"), options)
    reseeded = apply_point_options(sphere_model("a"), PointOptions(
        points="surface", n_points=200, noise=0.3, seed=8))
    np.testing.assert_array_equal(a.points, again.points)
    assert not np.allclose(a.points, other.points)
    assert not np.allclose(a.points, reseeded.points)
    assert a.content_hash() != sphere_model("a").content_hash()


def test_surface_on_a_point_cloud_is_an_error():
    cloud = Model("c", "x", np.random.default_rng(0).random((50, 3)))
    with pytest.raises(ValueError, match='model c: points="surface" needs a mesh'):
        apply_point_options(cloud, PointOptions(points="surface"))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"points": "faces"}, "points must be one of"),
        ({"n_points": 10}, 'n_points applies to points="surface" only'),
        ({"points": "surface", "n_points": 0}, "n_points must be >= 1"),
        ({"noise": -1}, "noise must be"),
        ({"subsample": 0}, "subsample is the fraction"),
        ({"transfer": "x"}, "transfer must be one of"),
    ],
)
def test_point_options_validation(kwargs, message):
    with pytest.raises(ValueError, match=message):
        PointOptions(**kwargs)


def test_perturbed_dataset_wraps_and_pickles():
    dataset = get_dataset("synthetic", points="surface", n_points=500, noise=0.3, seed=2)
    assert "points=surface, n_points=500, noise=0.3, seed=2" in dataset.describe()
    assert dataset.ids == get_dataset("synthetic").ids
    model = dataset.load("spiky_sphere_1")
    assert model.points.shape == (500, 3) and model.ground_truth is not None
    assert len(dataset.salient_vertices("spiky_sphere_1")) == 3  # delegated to the base
    np.testing.assert_array_equal(dataset.ground_truth("spiky_sphere_1"), model.ground_truth)
    assert dataset.checksum() == get_dataset(
        "synthetic", points="surface", n_points=500, noise=0.3, seed=2
    ).checksum()
    assert dataset.checksum() != get_dataset(
        "synthetic", points="surface", n_points=500, noise=0.3, seed=3
    ).checksum()
    assert dataset.checksum() != get_dataset("synthetic").checksum()
    copy = pickle.loads(pickle.dumps(dataset))
    np.testing.assert_array_equal(copy.load("spiky_sphere_1").points, model.points)
    back = pickle.loads(pickle.dumps(model.to_vertices))
    np.testing.assert_allclose(back(np.ones(500)), np.ones(model.n_vertices), rtol=1e-12)
