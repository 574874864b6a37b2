"""Shared point-set geometry: neighbourhoods, moments, normals, quadric curvature."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from saliency.geometry import (
    ball_counts,
    ball_members,
    build_grid,
    effective_radii,
    floored_balls,
    floored_grid,
    in_cell_order,
    knn_neighbourhoods,
    kth_neighbour_distances,
    normalise_scale,
    orient_normals,
    pca_frames,
    quadric_curvatures,
    radius_neighbourhoods,
    tie_ordered_nearest,
    validate_points,
)
from saliency.geometry._neighbour_search import _cell_bounds, _kth_smallest
from tests.support.shapes import fibonacci_sphere, l_shaped_lattice_surface


def _rows(hoods, i):
    return sorted(hoods.indices[hoods.indptr[i] : hoods.indptr[i + 1]].tolist())


@pytest.fixture
def cloud() -> np.ndarray:
    rng = np.random.default_rng(3)
    dense = rng.normal(size=(1500, 3)) * 0.3
    sparse_part = rng.uniform(-3, 3, size=(60, 3))  # far, sparse points use the k_min floor
    return np.vstack([dense, sparse_part])


@pytest.mark.parametrize(("cell", "dense"), [(0.1, True), (0.02, False)])
def test_ball_members_match_brute_force(cloud, cell, dense):
    rng = np.random.default_rng(0)
    radii = rng.uniform(0.05, 0.9, size=len(cloud))  # many radii larger than the cell
    grid = build_grid(cloud, cell)
    assert (len(grid.table) > 0) == dense  # both lookups: dense table and binary search
    indptr, indices = ball_members(grid, cloud, radii)
    distances = np.linalg.norm(cloud[:, None, :] - cloud[None, :, :], axis=2)
    expected = distances <= radii[:, None]
    assert np.array_equal(np.diff(indptr), expected.sum(axis=1))
    assert np.array_equal(ball_counts(grid, cloud, radii), expected.sum(axis=1))
    for i in range(0, len(cloud), 37):
        assert sorted(indices[indptr[i] : indptr[i + 1]]) == np.flatnonzero(expected[i]).tolist()
    # known sizes skip the counting pass and give the same lists
    again = ball_members(grid, cloud, radii, sizes=np.diff(indptr))
    assert np.array_equal(again[1], indices)


@pytest.mark.parametrize("cell", [0.05, 0.02])
def test_kth_neighbour_distances_match_a_tree(cloud, cell):
    grid = build_grid(cloud, cell)
    tree = cKDTree(cloud)
    for k in (1, 9, 40):
        expected = tree.query(cloud, k=[k])[0][:, 0]
        assert np.allclose(kth_neighbour_distances(grid, cloud, k), expected)
    far = np.random.default_rng(1).normal(size=(50, 3)) * 10  # queries that are not points
    assert np.allclose(kth_neighbour_distances(grid, far, 3), tree.query(far, k=3)[0][:, -1])
    # k = all points, from far outside the grid: the whole grid is scanned
    few = cloud[:20]
    few_grid = build_grid(few, cell)
    query = np.array([[100.0, 0.0, 0.0]])
    assert np.allclose(kth_neighbour_distances(few_grid, query, 20),
                       np.linalg.norm(few - query, axis=1).max())
    with pytest.raises(ValueError, match="k="):
        kth_neighbour_distances(grid, cloud, 0)


def test_kth_smallest_takes_either_heap_and_keeps_ties():
    """Both branches (k smallest, or n - k + 1 largest) give the exact order statistic."""
    rng = np.random.default_rng(5)
    for values in (rng.random(40), rng.integers(0, 3, 40).astype(float), np.ones(40)):
        for n in (1, 2, 17, 40):
            for k in range(1, n + 1):
                work = np.empty(k)
                assert _kth_smallest(values, n, k, work) == np.sort(values[:n])[k - 1]


@pytest.mark.parametrize(("k", "radius"), [(9, 0.01), (31, 0.01), (9, 0.6)])
def test_floored_balls_match_a_tree(cloud, k, radius):
    """One scan gives the k-th distances, the floored balls and the nearest members."""
    slack = 1 + 1e-6
    tree = cKDTree(cloud)
    kth_expected = tree.query(cloud, k=[k])[0][:, 0]
    radii = np.maximum(radius, kth_expected) * slack
    own = np.arange(len(cloud))
    for grid in (build_grid(cloud, 0.05), floored_grid(cloud, radius, k)):
        kth, indptr, indices, nearest = floored_balls(grid, cloud, k, radius, slack,
                                                      nearest=6, own=own)
        assert np.allclose(kth, kth_expected)
        for i in range(0, len(cloud), 23):
            members = indices[indptr[i] : indptr[i + 1]]
            expected = sorted(tree.query_ball_point(cloud[i], radii[i]))
            assert sorted(members.tolist()) == expected
            others = np.array([j for j in expected if j != i])
            by_distance = others[np.argsort(np.linalg.norm(cloud[others] - cloud[i], axis=1),
                                            kind="stable")]
            assert nearest[i].tolist() == by_distance[:6].tolist()
        # without members: the same distances, sizes and nearest members
        again = floored_balls(grid, cloud, k, radius, slack, members=False, nearest=6, own=own)
        assert again[2] is None
        assert np.array_equal(again[0], kth) and np.array_equal(again[1], indptr)
        assert np.array_equal(again[3], nearest)
    # balls far larger than k (radius 0.6) outgrow the first buffer; k = all points works
    assert floored_balls(build_grid(cloud, 0.05), cloud[:5], len(cloud), 0.0, slack)[1][-1] == (
        5 * len(cloud))
    with pytest.raises(ValueError, match="k="):
        floored_balls(build_grid(cloud, 0.05), cloud, 0, radius)


def test_queries_beside_the_grid_scan_no_cell_outside_it(cloud):
    """A query beyond the grid on one axis only (its cube lies beside the grid) finds the
    same neighbours as a tree; its empty cell range must not read past the cell table."""
    grid = build_grid(cloud, 0.05)
    assert len(grid.table) > 0  # the dense table, where a key past the end was read
    tree = cKDTree(cloud)
    beside = cloud[:40].copy()
    beside[:, 2] += 50.0  # far along z, inside the grid's x-y extent
    kth, indptr, indices, _ = floored_balls(grid, beside, 5, 49.9)
    assert np.allclose(kth, tree.query(beside, k=5)[0][:, -1])
    for i in range(len(beside)):
        expected = sorted(tree.query_ball_point(beside[i], max(49.9, kth[i])))
        assert sorted(indices[indptr[i] : indptr[i + 1]].tolist()) == expected
    radii = np.full(len(beside), 0.5)  # balls that reach no point
    assert np.array_equal(ball_counts(grid, beside, radii), np.zeros(len(beside)))
    # the reads themselves: the empty z range keeps its cell keys within the table
    lo, hi = np.empty(3, np.int64), np.empty(3, np.int64)
    _cell_bounds(beside[0], 0.5, grid.origin, grid.dims, grid.cell, lo, hi)
    assert lo[2] > hi[2] and lo[2] <= grid.dims[2] and hi[2] >= -1


def test_floored_balls_reject_bad_arguments(cloud):
    grid = build_grid(cloud, 0.05)
    for kwargs, message in (({"radius": -1.0}, "radius"), ({"radius": np.nan}, "radius"),
                            ({"slack": 0.5}, "slack"), ({"nearest": -1}, "nearest"),
                            ({"own": np.arange(3)}, "own")):
        arguments = {"radius": 0.1, **kwargs}
        radius = arguments.pop("radius")
        with pytest.raises(ValueError, match=message):
            floored_balls(grid, cloud, 5, radius, **arguments)


def test_grid_rejects_bad_cell(cloud):
    with pytest.raises(ValueError, match="cell"):
        build_grid(cloud, 0.0)
    with pytest.raises(ValueError, match="too small"):
        build_grid(cloud, 1e-20)


def test_in_cell_order_renumbers(cloud):
    grid = build_grid(cloud, 0.2)
    local = in_cell_order(grid)
    assert np.array_equal(local.points, cloud[grid.order])
    counts = ball_counts(local, local.points, 0.3)
    assert np.array_equal(counts, ball_counts(grid, cloud, 0.3)[grid.order])


def _brute_force_tie_order(points, own, step):
    """Every point of ``points`` for each query ``points[own]``, by (rounded distance, not
    the query's own point, index): the order :func:`tie_ordered_nearest` promises."""
    distances = np.linalg.norm(points[own][:, None, :] - points[None, :, :], axis=2)
    index = np.broadcast_to(np.arange(len(points)), distances.shape)
    order = np.lexsort((index, index != own[:, None], np.rint(distances / step)), axis=1)
    return np.take_along_axis(distances, order, axis=1), order


@pytest.mark.parametrize("k", [1, 3, 7, 27, 200])
def test_tie_ordered_nearest_is_the_index_order_of_rounded_distances(k):
    # a shifted lattice with a duplicate point: ties everywhere, and 6 at distance 1 (k = 3
    # cuts that tie, so the query is widened)
    lattice = np.array(np.meshgrid(*[np.arange(6.0)] * 3, indexing="ij")).reshape(3, -1).T
    points = np.vstack([lattice + 10.0, lattice[[40]] + 10.0])
    step = 1e-9 * np.linalg.norm(points, axis=1).max()
    own = np.arange(len(points))
    distances, indices = tie_ordered_nearest(cKDTree(points), points, k, own=own)
    want_distances, want = _brute_force_tie_order(points, own, step)
    np.testing.assert_array_equal(indices, want[:, :k])
    np.testing.assert_allclose(distances, want_distances[:, :k], rtol=0, atol=1e-12)
    assert (indices[:, 0] == own).all()  # the point before its duplicate (216 is 40's)
    if k > 1:
        assert indices[40, 1] == 216 and indices[216, 1] == 40


def test_tie_ordered_lists_nest_and_do_not_turn_with_the_points():
    """On a lattice surface a k-d tree's order of tied neighbours depends on the points'
    round-off: rotated, 91-95 % of its 16-nearest lists held other points before."""
    points = l_shaped_lattice_surface()
    wide = knn_neighbourhoods(points, 40).indices.reshape(len(points), 41)
    for k in (10, 16):
        lists = knn_neighbourhoods(points, k).indices.reshape(len(points), k + 1)
        np.testing.assert_array_equal(lists, wide[:, :k + 1])  # prefixes of one order
        for seed in range(5):
            turned = points @ Rotation.random(random_state=seed).as_matrix().T
            np.testing.assert_array_equal(
                knn_neighbourhoods(turned, k).indices.reshape(len(points), k + 1), lists)


def test_tie_ordered_nearest_rejects_bad_k(cloud):
    for k in (0, len(cloud) + 1):
        with pytest.raises(ValueError, match=f"k={k}"):
            tie_ordered_nearest(cKDTree(cloud), cloud[:3], k)


def test_radius_neighbourhoods_with_k_min_floor(cloud):
    k_min, radius = 8, 0.1
    hoods = radius_neighbourhoods(cloud, radius, k_min)
    tree = cKDTree(cloud)
    kth = tree.query(cloud, k=k_min + 1)[0][:, -1]
    assert np.allclose(hoods.radii, np.maximum(radius, kth))
    assert np.allclose(effective_radii(cloud, radius, k_min), hoods.radii)
    assert (hoods.sizes >= k_min + 1).all()
    lists = tree.query_ball_point(cloud, hoods.radii * (1 + 1e-9))
    for i in range(len(cloud)):
        assert _rows(hoods, i) == sorted(lists[i])
    # a subset of centres gives the same lists
    centres = np.array([5, 1500, 1559])
    subset = radius_neighbourhoods(cloud, radius, k_min, centres=centres)
    for row, i in enumerate(centres):
        assert _rows(subset, row) == _rows(hoods, i)


def test_radius_neighbourhoods_errors(cloud):
    with pytest.raises(ValueError, match="radius"):
        radius_neighbourhoods(cloud, 0.0)
    with pytest.raises(ValueError, match="k_min"):
        radius_neighbourhoods(cloud[:5], 0.1, k_min=8)


def test_mean_scatter_and_nearest_against_loops(cloud):
    hoods = radius_neighbourhoods(cloud, 0.15, 6)
    values = np.random.default_rng(1).normal(size=(len(cloud), 4))
    means = hoods.mean(values)
    weights = np.arange(len(cloud), dtype=float)
    scattered = hoods.scatter_sum(weights, len(cloud))
    membership = np.zeros((len(hoods.radii), len(cloud)))
    membership[hoods.owner, hoods.indices] = 1.0
    assert np.allclose(scattered, membership.T @ weights)
    nearest = hoods.nearest(cloud, 5)
    for i in range(0, len(cloud), 53):
        members = hoods.indices[hoods.indptr[i] : hoods.indptr[i + 1]]
        assert np.allclose(means[i], values[members].mean(axis=0))
        others = members[members != i]
        order = others[np.argsort(np.linalg.norm(cloud[others] - cloud[i], axis=1))]
        assert nearest[i].tolist() == order[:5].tolist()
    with pytest.raises(ValueError, match="one value per neighbourhood"):
        hoods.scatter_sum(weights[:-1], len(cloud))


def test_covariance_matches_numpy(cloud):
    hoods = radius_neighbourhoods(cloud, 0.2, 8)
    means, eigenvalues, frames = pca_frames(cloud, hoods)
    assert np.allclose(np.einsum("mji,mjk->mik", frames, frames), np.eye(3), atol=1e-12)
    for i in (0, 700, 1555):
        members = cloud[hoods.indices[hoods.indptr[i] : hoods.indptr[i + 1]]]
        assert np.allclose(means[i], members.mean(axis=0))
        values, vectors = np.linalg.eigh(np.cov(members.T, bias=True))
        assert np.allclose(eigenvalues[i], values, rtol=1e-10, atol=1e-14)
        # the same eigenvectors up to sign (the eigenvalues here are distinct)
        assert np.allclose(np.abs(np.einsum("ji,ji->i", frames[i], vectors)), 1.0, atol=1e-8)


def test_sphere_normals_point_outward_within_two_degrees():
    points = fibonacci_sphere(10_000)
    hoods = radius_neighbourhoods(points, 0.05, 8)
    _, _, frames = pca_frames(points, hoods)
    flipped = frames[:, :, 0] * np.random.default_rng(0).choice([-1.0, 1.0], len(points))[:, None]
    normals = orient_normals(points, flipped)
    angles = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", normals, points), -1, 1)))
    assert angles.max() < 2.0
    # the same orientation from neighbour lists taken out of the neighbourhoods
    from_lists = orient_normals(points, flipped, neighbours=hoods.nearest(points, 10))
    assert np.allclose(from_lists, normals)


@pytest.mark.parametrize("rho", [0.5, 2.0])
def test_quadric_gaussian_curvature_of_a_sphere(rho):
    points = fibonacci_sphere(8000, radius=rho)
    hoods = radius_neighbourhoods(points, 0.08 * rho, 8)
    _, _, frames = pca_frames(points, hoods)
    gaussian, mean = quadric_curvatures(points, hoods, frames)
    assert np.all(np.abs(gaussian * rho**2 - 1.0) < 0.05)
    assert np.all(np.abs(np.abs(mean) * rho - 1.0) < 0.05)


def test_quadric_curvature_of_plane_and_cylinder():
    rng = np.random.default_rng(2)
    plane = np.column_stack([rng.uniform(-1, 1, (3000, 2)), np.zeros(3000)])
    hoods = radius_neighbourhoods(plane, 0.1, 8)
    _, _, frames = pca_frames(plane, hoods)
    assert np.abs(quadric_curvatures(plane, hoods, frames)[0]).max() < 1e-8
    rho = 0.5
    angle, height = rng.uniform(0, 2 * np.pi, 6000), rng.uniform(-1, 1, 6000)
    cylinder = np.column_stack([rho * np.cos(angle), rho * np.sin(angle), height])
    hoods = radius_neighbourhoods(cylinder, 0.1, 8)
    _, _, frames = pca_frames(cylinder, hoods)
    gaussian, mean = quadric_curvatures(cylinder, hoods, frames)
    inner = np.abs(cylinder[:, 2]) < 0.8
    assert np.median(np.abs(gaussian[inner])) * rho**2 < 0.02
    assert np.abs(np.median(np.abs(mean[inner])) * rho - 0.5) < 0.05


def test_normalise_scale():
    points = fibonacci_sphere(500, radius=3.0) + np.array([10.0, -2.0, 5.0])
    normalised, radius = normalise_scale(points)
    assert radius == pytest.approx(3.0, rel=1e-3)
    assert np.allclose(normalised.mean(axis=0), 0, atol=1e-12)
    assert np.linalg.norm(normalised, axis=1).max() == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("points", "message"),
    [
        (np.ones((10, 3)), "identical"),
        (np.outer(np.arange(10.0), [1.0, 2.0, 3.0]), "collinear"),
        (np.array([[0.0, 0, 0], [1, np.nan, 0], [0, 1, 0], [0, 0, 1]]), "NaN"),
        (np.zeros((3, 2)), "N x 3"),
        (np.eye(3), "fewer than"),
    ],
)
def test_validate_points_errors(points, message):
    with pytest.raises(ValueError, match=message) as info:
        validate_points(points, min_points=4, name="cloud.xyz")
    assert "cloud.xyz" in str(info.value)
