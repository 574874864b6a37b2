"""ShapeGeometry: one shape's geometry, computed once per parameter set and shared by methods."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import trimesh

import benchmarks.runs.warm_up as warm_up_module
import saliency.geometry._shape as shape_module
from benchmarks.runs.cache import MapCache
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import parse_spec_list
from saliency import METHODS, make_method
from saliency.geometry import (
    ShapeGeometry,
    effective_radii,
    fpfh,
    knn_neighbourhoods,
    normalise_scale,
    orient_normals,
    pca_frames,
    radius_neighbourhoods,
)
from saliency.geometry._neighbourhoods import entry_blocks
from tests.support.benchmark_fixtures import TinyDataset, counting
from tests.support.learned import fitted_model_file
from tests.support.shapes import fibonacci_sphere, spiky_sphere

SQUARE = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
SQUARE_FACES = np.array([[0, 1, 2], [0, 2, 3]])


@pytest.fixture(scope="module")
def cloud():
    rng = np.random.default_rng(3)
    return fibonacci_sphere(600) * 2.0 + rng.normal(scale=1e-3, size=(600, 3)) + [5.0, -1.0, 2.0]




def test_each_quantity_is_computed_once_per_parameter_set(cloud, monkeypatch):
    calls = counting(monkeypatch, "knn_neighbourhoods")
    shape = ShapeGeometry(cloud)
    first = shape.knn(8)
    assert shape.knn(8) is first and shape.knn(8.0) is first
    assert shape.knn(9) is not first
    shape.nearest(8)
    shape.pca(8)
    shape.normals(8, orientation_k=8)
    assert [args[0] for args in calls] == [8, 9]


def test_cached_arrays_are_read_only_and_the_input_stays_writable(cloud):
    points = cloud.copy()
    shape = ShapeGeometry(points)
    for array in (shape.points, shape.knn(5).indices, shape.pca(5)[2], shape.normals(5)):
        assert not array.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 0
    assert points.flags.writeable
    points[0] = 0.0  # the shape holds a copy
    assert shape.points[0, 0] == cloud[0, 0]


def test_frames_equal_the_functions_they_stand_for(cloud):
    shape = ShapeGeometry(cloud)
    expected, radius = normalise_scale(cloud)
    np.testing.assert_array_equal(shape.normalised().points, expected)
    assert shape.bounding_radius() == radius
    assert shape.normalised() is shape.normalised()
    np.testing.assert_array_equal(shape.transformed([1.0, 2.0, 3.0], 4.0).points,
                                  (cloud - [1.0, 2.0, 3.0]) / 4.0)
    np.testing.assert_array_equal(shape.subset([5, 1, 9]).points, cloud[[5, 1, 9]])
    with pytest.raises(ValueError, match="unit > 0"):
        shape.transformed([0.0, 0.0, 0.0], 0.0)


def test_neighbourhoods_and_normals_equal_the_kernels_run_alone(cloud):
    shape = ShapeGeometry(cloud)
    np.testing.assert_array_equal(shape.effective_radii(0.1, 8), effective_radii(cloud, 0.1, 8))
    hoods, alone = shape.radius_neighbourhoods(0.1, 8), radius_neighbourhoods(cloud, 0.1, 8)
    np.testing.assert_array_equal(hoods.indptr, alone.indptr)
    np.testing.assert_array_equal(hoods.indices, alone.indices)
    # orientation over the known 10 nearest is orientation over a fresh tree query
    frames = pca_frames(cloud, knn_neighbourhoods(cloud, 12))[2]
    np.testing.assert_array_equal(shape.normals(12), orient_normals(cloud, frames[:, :, 0]))
    # outward on a sphere
    assert (np.einsum("ij,ij->i", shape.normals(12), cloud - cloud.mean(axis=0)) > 0).all()


def test_quadric_curvatures_of_a_sphere():
    radius = 2.0
    gaussian, mean = ShapeGeometry(fibonacci_sphere(3000, radius=radius)).quadric_curvatures(0.3)
    assert np.median(gaussian) == pytest.approx(1 / radius**2, rel=0.05)
    assert np.median(np.abs(mean)) == pytest.approx(1 / radius, rel=0.05)


def test_point_set_fpfh_shares_normals_and_neighbourhoods_between_variants(cloud, monkeypatch):
    density_calls = counting(monkeypatch, "density_neighbours")
    shape = ShapeGeometry(cloud)
    absolute = shape.point_set_fpfh(0.05, absolute=True)
    plain = shape.point_set_fpfh(0.05, absolute=False)
    assert shape.point_set_fpfh(0.05, absolute=True) is absolute
    assert plain.normals is absolute.normals
    assert len(density_calls) == 1
    n = absolute.n_neighbours
    hoods = knn_neighbourhoods(cloud, min(int(1.2 * n), len(cloud)) - 1)
    np.testing.assert_array_equal(plain.descriptors, fpfh(cloud, plain.normals, hoods))
    assert not np.array_equal(plain.descriptors, absolute.descriptors)


@pytest.mark.parametrize("lattice", [False, True])
def test_nested_knn_lists_equal_their_own_queries(cloud, lattice):
    # a lattice is full of exactly tied distances: broken by index, the lists still nest
    points = (np.array(list(itertools.product(range(9), repeat=3)), dtype=float) if lattice
              else cloud)
    shape = ShapeGeometry(points)
    shape._nested_knn([5, 6, 8, 8])
    for k in (5, 6, 8):
        want = knn_neighbourhoods(points, k)
        got = shape.knn(k)
        for field in ("indptr", "indices", "radii", "centres"):
            np.testing.assert_array_equal(getattr(got, field), getattr(want, field))


def test_areas_of_a_square_and_of_a_sampled_sphere():
    square = ShapeGeometry(SQUARE * 2.0, SQUARE_FACES)
    np.testing.assert_allclose(square.triangle_areas(), [2.0, 2.0])
    # vertices 0 and 2 are in both triangles, 1 and 3 in one: a third of each
    np.testing.assert_allclose(square.vertex_areas(), [4 / 3, 2 / 3, 4 / 3, 2 / 3])
    assert square.surface_area() == pytest.approx(4.0)
    sphere = trimesh.creation.icosphere(subdivisions=3)
    assert ShapeGeometry(sphere.vertices, sphere.faces).surface_area() == pytest.approx(
        sphere.area, rel=1e-12)
    assert ShapeGeometry(fibonacci_sphere(2000)).surface_area() == pytest.approx(
        4 * np.pi, rel=0.08)
    with pytest.raises(ValueError, match="needs a triangle mesh"):
        ShapeGeometry(fibonacci_sphere(50)).vertex_areas()


def test_bad_input_names_itself():
    with pytest.raises(ValueError, match=r"faces: index vertices outside 0\.\.3"):
        ShapeGeometry(SQUARE, [[0, 1, 4]])
    with pytest.raises(ValueError, match="faces: vertex indices must be whole numbers"):
        ShapeGeometry(SQUARE, [[0, 1, 2.5]])
    with pytest.raises(ValueError, match="points: 4 points, fewer than the 5 required"):
        ShapeGeometry(SQUARE, min_points=5)


def test_methods_accept_the_shape_and_reject_another(cloud):
    shape = ShapeGeometry(cloud)
    method = make_method("ps")
    np.testing.assert_array_equal(method.compute(cloud, geometry=shape), method.compute(cloud))
    with pytest.raises(ValueError, match="geometry: it is not the geometry"):
        method.compute(cloud[:-1], geometry=shape)
    with pytest.raises(ValueError, match="fewer than the 16 required"):
        method.compute(cloud[:10], geometry=ShapeGeometry(cloud[:10]))


def test_the_runner_computes_each_fpfh_neighbourhood_once_per_model(tmp_path, monkeypatch):
    density_calls = counting(monkeypatch, "density_neighbours")
    monkeypatch.setattr(warm_up_module, "_warmed", {"ps", "ls"})  # count the models' calls only
    dataset = TinyDataset(n=2, n_points=200)
    run_benchmark(dataset, parse_spec_list("ps,ls"), tmp_path / "run",
                  cache=MapCache(enabled=False), progress=False)
    # per model: PS and LS share the FPFH neighbourhoods at 0.01 R; LS adds its coarse scale
    radii = sorted(args[1] for args in density_calls)
    assert radii == [0.01, 0.01, 0.1, 0.1]


def test_every_method_gives_the_same_map_on_a_shared_geometry_as_alone(tmp_path):
    sphere = trimesh.creation.icosphere(subdivisions=3)
    rng = np.random.default_rng(7)
    vertices = sphere.vertices * (1 + 0.05 * rng.normal(size=(len(sphere.vertices), 1)))
    faces = sphere.faces
    names = sorted(METHODS)
    radius = np.linalg.norm(vertices, axis=1)  # learned: a model fitted on this shape
    params = {"learned": {"model": fitted_model_file(
        vertices, (radius - radius.min()) / np.ptp(radius), tmp_path)}}
    alone = {name: make_method(name, **params.get(name, {})).compute(vertices, faces)
             for name in names}
    shared = ShapeGeometry(vertices, faces)
    for name in reversed(names):  # another order than alone, and every cache filled by others
        np.testing.assert_array_equal(
            make_method(name, **params.get(name, {})).compute(vertices, faces, geometry=shared),
            alone[name], err_msg=name)


def test_large_neighbour_lists_are_not_kept(cloud, monkeypatch):
    """Above KEPT_LIST_ENTRIES the FPFH's and normals' lists and PCA are dropped, same values."""
    whole = ShapeGeometry(cloud)
    kept = whole.point_set_fpfh(0.6)
    monkeypatch.setattr(shape_module, "KEPT_LIST_ENTRIES", 10)
    shape = ShapeGeometry(cloud)
    dropped = shape.point_set_fpfh(0.6)
    np.testing.assert_array_equal(dropped.descriptors, kept.descriptors)
    np.testing.assert_array_equal(dropped.normals, kept.normals)
    n = dropped.n_neighbours
    lists = {min(int(1.2 * n), len(cloud)) - 1, n - 1, min(n, 30)}  # FPFH, PCA, orientation
    assert all(("knn", k) in whole._cache for k in lists)
    assert not any(("knn", k) in shape._cache for k in lists)
    assert ("pca", n - 1) in whole._cache and ("pca", n - 1) not in shape._cache
    assert ("normals", n - 1, min(n, 30)) in shape._cache  # the result itself is kept
    # a list kept before stays in use (not made again)
    again = ShapeGeometry(cloud)
    hoods = again.knn(n - 1)
    again.normals(n - 1, orientation_k=min(n, 30))
    assert again._cache[("knn", n - 1)] is hoods


def test_large_ball_lists_are_reduced_in_blocks(cloud, monkeypatch):
    """Above KEPT_LIST_ENTRIES the Zernike balls go by blocks (Wu keeps none): same bits."""
    whole = ShapeGeometry(cloud)
    radius = 0.5  # about 30 points a ball on the radius-2 sphere
    kept = whole.zernike_descriptors(radius)
    wu_kept = make_method("wu").compute(cloud, geometry=whole)
    entries = len(whole.radius_neighbourhoods(radius).indices)
    monkeypatch.setattr(shape_module, "KEPT_LIST_ENTRIES", entries // 7)  # about 7 blocks
    shape = ShapeGeometry(cloud)
    np.testing.assert_array_equal(shape.zernike_descriptors(radius), kept)
    np.testing.assert_array_equal(make_method("wu").compute(cloud, geometry=shape), wu_kept)
    assert not any(key[0] == "radius_neighbourhoods" for key in shape._cache)
    assert ("radius_neighbourhoods", radius, 8) in whole._cache


@pytest.mark.parametrize("limit", [1, 5, 12, 100])
def test_entry_blocks_cover_the_rows_within_the_limit(limit):
    sizes = np.array([3, 0, 7, 2, 2, 9, 1, 1, 4])
    blocks = entry_blocks(sizes, limit)
    assert blocks[0][0] == 0 and blocks[-1][1] == len(sizes)
    assert all(a[1] == b[0] for a, b in itertools.pairwise(blocks))
    for start, stop in blocks:
        assert stop > start
        assert sizes[start:stop].sum() <= limit or stop == start + 1
        # a block stops only where the next row would take it over the limit
        if stop < len(sizes):
            assert sizes[start:stop + 1].sum() > limit


def test_point_set_fpfh_is_the_same_when_the_neighbourhoods_are_too_many_to_keep(monkeypatch):
    """Past the kept size, PCA and FPFH neighbourhoods are made by chunks and dropped:
    normals and descriptors must not change a bit."""
    from saliency.geometry import _neighbourhoods as neighbourhoods

    points = spiky_sphere(3000)[0]
    kept = ShapeGeometry(points).point_set_fpfh(0.05)
    monkeypatch.setattr(shape_module, "KEPT_LIST_ENTRIES", 100)
    monkeypatch.setattr(shape_module, "KNN_QUERY_ENTRIES", 2000)
    assert neighbourhoods.KNN_QUERY_ENTRIES > 2000  # the chunks are smaller than usual
    dropped_shape = ShapeGeometry(points)
    dropped = dropped_shape.point_set_fpfh(0.05)
    np.testing.assert_array_equal(dropped.normals, kept.normals)
    np.testing.assert_array_equal(dropped.descriptors, kept.descriptors)
    assert not any(key[0] == "knn" for key in dropped_shape._cache)
