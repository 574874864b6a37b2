"""Simulated range scans (datasets.range_scans) and random rotations (datasets.rotations)."""

from __future__ import annotations

import importlib.util
import pickle

import numpy as np
import pytest
import trimesh

from datasets import get_dataset
from datasets.model import Model
from datasets.range_scans import (
    RangeScanDataset,
    scan_mesh,
    scan_model,
    scan_selections,
    viewpoints,
)
from datasets.rotations import RotatedDataset, random_rotations, rotate_model

HAS_EMBREE = importlib.util.find_spec("embreex") is not None
ENGINES = ["triangle", pytest.param("embree", marks=pytest.mark.skipif(
    not HAS_EMBREE, reason="embreex not installed (optional extra fast-scans)"))]


@pytest.fixture(scope="module")
def sphere() -> trimesh.Trimesh:
    return trimesh.creation.icosphere(subdivisions=4, radius=1.0)


@pytest.mark.parametrize("engine", ENGINES)
def test_a_sphere_seen_from_plus_z_shows_its_upper_half(sphere, engine):
    scan = scan_mesh(sphere.vertices, sphere.faces, [0, 0, 1], resolution=96, engine=engine)
    assert len(scan.points) > 0.7 * 96 * 96 * np.pi / 4  # the disk's pixels, minus the rim
    assert (scan.points[:, 2] > 0).all()
    # the hits are on the surface, in pixel order, under their own pixel
    assert np.allclose(np.linalg.norm(scan.hits, axis=1), 1.0, atol=2e-3)
    assert (np.diff(scan.pixels) > 0).all()
    assert scan.pixel_size == pytest.approx(2 * np.linalg.norm(sphere.vertices, axis=1).max() / 96)


def test_a_fine_scan_of_a_sphere_sees_about_half_its_area(sphere):
    scan = scan_mesh(sphere.vertices, sphere.faces, [0, 0, 1], resolution=256)
    fraction = sphere.area_faces[np.unique(scan.hit_faces)].sum() / sphere.area
    assert 0.47 < fraction <= 0.5 + 1e-9  # the rim's grazing faces are missed first


@pytest.mark.skipif(not HAS_EMBREE, reason="embreex not installed (optional extra fast-scans)")
def test_both_engines_agree(sphere):
    pure = scan_mesh(sphere.vertices, sphere.faces, [0.3, -0.5, 0.8], resolution=64,
                     engine="triangle")
    fast = scan_mesh(sphere.vertices, sphere.faces, [0.3, -0.5, 0.8], resolution=64,
                     engine="embree")
    common, in_pure, in_fast = np.intersect1d(pure.pixels, fast.pixels, return_indices=True)
    assert len(common) >= 0.999 * max(len(pure.pixels), len(fast.pixels))
    np.testing.assert_allclose(pure.hits[in_pure], fast.hits[in_fast], atol=1e-4)


def test_hit_vertex_is_the_nearest_corner_of_the_hit_triangle(sphere):
    scan = scan_mesh(sphere.vertices, sphere.faces, [1, 0, 0], resolution=48, engine="triangle")
    corners = sphere.faces[scan.hit_faces]
    assert (corners == scan.hit_vertices[:, None]).any(axis=1).all()
    gaps = np.linalg.norm(sphere.vertices[corners] - scan.hits[:, None], axis=2)
    chosen = np.linalg.norm(sphere.vertices[scan.hit_vertices] - scan.hits, axis=1)
    np.testing.assert_allclose(chosen, gaps.min(axis=1))


def test_scan_ground_truth_is_the_models_at_the_hit_vertices(sphere):
    rng = np.random.default_rng(0)
    truth = rng.random(len(sphere.vertices))
    top = int(np.argmax(sphere.vertices[:, 2]))
    bottom = int(np.argmin(sphere.vertices[:, 2]))
    model = Model("ball", "sphere", sphere.vertices, sphere.faces, ground_truth=truth,
                  participants=[np.array([top, bottom]), np.array([bottom])])
    scan = scan_mesh(sphere.vertices, sphere.faces, [0, 0, 1], resolution=128)
    scanned = scan_model(model, scan, "ball.scan01")
    np.testing.assert_array_equal(scanned.ground_truth, truth[scan.hit_vertices])
    assert scanned.faces is None and scanned.n_vertices == len(scan.points)
    # the top vertex is seen (as the first point that hit it), the bottom one is not;
    # the participant who selected only the bottom vertex sees nothing and is dropped
    assert len(scanned.participants) == 1
    (carried,) = scanned.participants
    assert len(carried) == 1
    assert carried[0] == np.flatnonzero(scan.hit_vertices == top)[0]


def test_selections_keep_the_first_point_of_each_visible_vertex():
    hit_vertices = np.array([5, 3, 5, 9, 3])
    carried = scan_selections([np.array([3, 5, 7]), np.array([9, 9]), np.array([1])],
                              hit_vertices)
    assert [c.tolist() for c in carried] == [[0, 1], [3], []]


def test_depth_noise_moves_points_along_the_ray_only_and_is_seeded(sphere):
    direction = np.array([0.0, 0.6, 0.8])
    scan = scan_mesh(sphere.vertices, sphere.faces, direction, resolution=64, depth_noise=0.5,
                     seed=3)
    shift = scan.points - scan.hits
    along = shift @ direction
    np.testing.assert_allclose(shift, along[:, None] * direction, atol=1e-12)
    assert np.std(along) == pytest.approx(0.5 * scan.pixel_size, rel=0.1)
    again = scan_mesh(sphere.vertices, sphere.faces, direction, resolution=64, depth_noise=0.5,
                      seed=3)
    np.testing.assert_array_equal(scan.points, again.points)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"resolution": 1}, "resolution must be an integer >= 2"),
        ({"depth_noise": -0.1}, "depth_noise must be a finite fraction >= 0"),
        ({"direction": [0, 0, 0]}, "direction must be a non-zero 3-vector"),
        ({"faces": None}, "faces: a range scan needs a triangle mesh"),
        ({"engine": "optix"}, "engine must be one of auto, embree, triangle"),
    ],
)
def test_bad_scan_arguments_are_refused(sphere, kwargs, message):
    arguments = {"vertices": sphere.vertices, "faces": sphere.faces, "direction": [0, 0, 1],
                 **kwargs}
    with pytest.raises(ValueError, match=message):
        scan_mesh(**arguments)


def test_viewpoints_are_unit_distinct_and_spread():
    views = viewpoints(12)
    np.testing.assert_allclose(np.linalg.norm(views, axis=1), 1.0)
    cosines = views @ views.T - 2 * np.eye(12)
    assert cosines.max() < np.cos(np.radians(45))  # no two views closer than 45°
    np.testing.assert_allclose(views.mean(axis=0), 0.0, atol=0.05)
    with pytest.raises(ValueError, match="number of viewpoints must be an integer >= 1, got 0"):
        viewpoints(0)


def test_scan_dataset_ids_classes_and_errors():
    base = get_dataset("synthetic")
    scans = RangeScanDataset(base, 3, resolution=32)
    every = [f"{i}.scan0{j}" for i in base.ids for j in (1, 2, 3)]
    assert scans.ids == [i for i in every if i not in scans.unseen_ids]
    assert 0 < len(scans.unseen_ids) < 0.1 * len(every)  # coarse scans miss a few selections
    unseen = scans.base.load(scans.scan_of(scans.unseen_ids[0])[0])
    hit = scans.scan(scans.unseen_ids[0])[1].hit_vertices
    assert not np.isin(unseen.positives, hit).any()
    assert f"{len(scans.unseen_ids)} of {len(every)} scans see no selected" in scans.describe()
    assert scans.scan_of(every[4]) == (base.ids[1], 2)
    assert scans.class_of(every[4]) == base.class_of(base.ids[1])
    model = scans.load(scans.ids[0])
    assert model.ground_truth is not None and model.positives is not None
    # kept from the ids pass, equal to a fresh scan; not shipped to workers
    np.testing.assert_array_equal(scans.ground_truth(scans.ids[0]), model.ground_truth)
    np.testing.assert_array_equal(scans.hit_vertices(scans.ids[0]),
                                  scans.scan(scans.ids[0])[1].hit_vertices)
    shipped = pickle.loads(pickle.dumps(scans))
    assert shipped.ids == scans.ids and not shipped._carried
    assert scans.checksum() != RangeScanDataset(base, 3, resolution=48).checksum()
    with pytest.raises(ValueError, match=r"'blob_1.scan04' is not a scan id"):
        scans.scan_of("blob_1.scan04")
    with pytest.raises(ValueError, match="number of viewpoints must be an integer >= 1"):
        RangeScanDataset(base, 0)


def test_rotations_are_seeded_proper_and_keep_what_belongs_to_vertices():
    rotations = random_rotations(3, seed=5)
    np.testing.assert_array_equal(rotations, random_rotations(3, seed=5))
    for rotation in rotations:
        np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(rotation) == pytest.approx(1.0)
    base = get_dataset("synthetic")
    model = base.load(base.ids[0])
    turned = RotatedDataset(base, rotations[0]).load(model.id)
    np.testing.assert_array_equal(turned.ground_truth, model.ground_truth)
    np.testing.assert_array_equal(turned.faces, model.faces)
    np.testing.assert_allclose(np.linalg.norm(turned.vertices - turned.vertices.mean(0), axis=1),
                               np.linalg.norm(model.vertices - model.vertices.mean(0), axis=1))
    assert turned.content_hash() != model.content_hash()
    assert rotate_model(model, np.eye(3)).content_hash() == model.content_hash()
    with pytest.raises(ValueError, match="3 x 3 proper rotation matrix"):
        rotate_model(model, -np.eye(3))
    with pytest.raises(ValueError, match="number of rotations must be an integer >= 1, got 0"):
        random_rotations(0)
