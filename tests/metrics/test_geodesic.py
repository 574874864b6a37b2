"""Geodesic distances, surface areas and maps from selected points, checked on spheres."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from datasets.model import Model
from metrics import saliency_from_points, surface_area, truncated_geodesic_distances
from metrics.ground_truth import default_sigma
from tests.support.shapes import fibonacci_sphere

SOURCES = np.array([0, 17, 100, 301])
RADIUS = 0.5


@pytest.fixture(scope="module")
def icosphere():
    return trimesh.creation.icosphere(subdivisions=4)  # 2,562 vertices on the unit sphere


def great_circle_errors(vertices, distances):
    """Relative errors of stored (non-source) distances against great-circle distances."""
    entries = distances.tocoo()
    cosine = np.einsum("ij,ij->i", vertices[SOURCES[entries.row]], vertices[entries.col])
    truth = np.arccos(np.clip(cosine, -1.0, 1.0))
    off_source = entries.data > 0
    return (entries.data[off_source] - truth[off_source]) / truth[off_source], truth, entries


def test_exact_distances_match_great_circles_within_one_percent(icosphere):
    distances = truncated_geodesic_distances(icosphere, SOURCES, RADIUS, method="exact")
    errors, _, entries = great_circle_errors(icosphere.vertices, distances)
    assert np.abs(errors).max() < 0.01
    # truncation: every vertex clearly inside the radius is there, none beyond it
    assert entries.data.max() <= RADIUS
    cosine = icosphere.vertices[SOURCES] @ icosphere.vertices.T
    inside = np.arccos(np.clip(cosine, -1, 1)) < RADIUS * 0.99
    assert (
        inside.sum() <= distances.nnz <= (np.arccos(np.clip(cosine, -1, 1)) < RADIUS * 1.01).sum()
    )
    # the source itself is stored, at distance 0
    for row, source in enumerate(SOURCES):
        columns = distances.indices[distances.indptr[row] : distances.indptr[row + 1]]
        values = distances.data[distances.indptr[row] : distances.indptr[row + 1]]
        assert values[columns == source] == [0.0]


def test_heat_distances_within_documented_tolerance(icosphere):
    pytest.importorskip("potpourri3d", reason="the heat method needs the fast-geodesic extra")
    distances = truncated_geodesic_distances(icosphere, SOURCES, RADIUS, method="heat")
    errors, _, _ = great_circle_errors(icosphere.vertices, distances)
    assert np.median(np.abs(errors)) < 0.04
    assert np.percentile(np.abs(errors), 95) < 0.10


def test_graph_distances_on_a_point_cloud_within_documented_tolerance():
    points = fibonacci_sphere(3000)
    distances = truncated_geodesic_distances((points, None), SOURCES, RADIUS)  # graph by default
    errors, _, _ = great_circle_errors(points, distances)
    assert 0 < np.median(errors) < 0.04  # graph paths zig-zag: an overestimate
    assert np.percentile(errors, 95) < 0.09


def test_surface_area_of_meshes_and_point_clouds(icosphere):
    square = (
        np.array([[0, 0, 0], [2, 0, 0], [2, 3, 0], [0, 3, 0.0]]),
        np.array([[0, 1, 2], [0, 2, 3]]),
    )
    assert surface_area(*square) == pytest.approx(6.0)
    assert surface_area(icosphere.vertices, icosphere.faces) == pytest.approx(icosphere.area)
    for n in (1000, 3000):
        assert surface_area(fibonacci_sphere(n), None) == pytest.approx(4 * np.pi, rel=0.08)
    assert default_sigma(icosphere) == pytest.approx(0.01 * np.sqrt(icosphere.area))


def test_map_peaks_at_selection_and_vanishes_beyond_three_sigma(icosphere):
    sigma = 0.1
    chosen = 0
    saliency = saliency_from_points(icosphere, [[chosen]], sigma=sigma)
    great_circle = np.arccos(np.clip(icosphere.vertices @ icosphere.vertices[chosen], -1, 1))
    assert saliency[chosen] == 1.0 and saliency.argmax() == chosen
    assert np.all(saliency[great_circle > 3 * sigma * 1.01] == 0)
    near = great_circle < 3 * sigma * 0.99
    assert np.all(saliency[near] > 0)
    assert saliency[near] == pytest.approx(
        np.exp(-(great_circle[near] ** 2) / (2 * sigma**2)), abs=2e-3
    )


def test_counts_weight_the_gaussians(icosphere):
    vertices = icosphere.vertices
    north, south = int(np.argmax(vertices[:, 2])), int(np.argmin(vertices[:, 2]))
    # north chosen by two participants, south by one: peaks 1 and 1/2 (far apart, no overlap)
    saliency = saliency_from_points(icosphere, [[north, south], [north]])
    assert saliency[north] == 1.0
    assert saliency[south] == pytest.approx(0.5)
    # the same with a duplicate inside one participant
    assert saliency_from_points(icosphere, [[north, north, south]]) == pytest.approx(saliency)


def test_mesh_argument_forms_agree(icosphere):
    vertices, faces = np.asarray(icosphere.vertices), np.asarray(icosphere.faces)
    model = Model(id="ico", class_name="sphere", vertices=vertices, faces=faces)
    selection = [[5, 900], [900, 2000]]
    expected = saliency_from_points((vertices, faces), selection)
    assert saliency_from_points(model, selection) == pytest.approx(expected)
    assert saliency_from_points(icosphere, selection) == pytest.approx(expected)
    cloud = saliency_from_points((vertices, None), selection)  # graph fallback
    assert np.corrcoef(cloud, expected)[0, 1] > 0.95


@pytest.mark.parametrize(
    ("mesh", "message"),
    [
        ((np.zeros((3, 3)), np.array([[0, 1, 3]])), "faces index vertex 3"),
        ((np.zeros((3, 3)), np.array([[0, 1, -1]])), "faces index vertex -1"),
        ((np.zeros((3, 3)), np.array([[0, 1]])), "F x 3"),
        ((np.zeros((1, 3)), None), "at least two"),
        ((np.array([[0, 0, np.nan], [1, 0, 0]]), None), "NaN"),
        ((np.zeros((3, 2)), None), "V x 3"),
        ("sphere.off", "expected a \\(vertices, faces\\) tuple"),
    ],
)
def test_bad_meshes_are_rejected(mesh, message):
    with pytest.raises(ValueError, match=rf"mesh: .*{message}"):
        saliency_from_points(mesh, [[0]])


def test_bad_arguments_are_rejected(icosphere):
    with pytest.raises(ValueError, match=r"sources.*out of range"):
        truncated_geodesic_distances(icosphere, [5000], 0.1)
    with pytest.raises(ValueError, match="max_distance"):
        truncated_geodesic_distances(icosphere, [0], 0.0)
    with pytest.raises(ValueError, match="need faces"):
        truncated_geodesic_distances((icosphere.vertices, None), [0], 0.1, method="exact")
    with pytest.raises(ValueError, match="unknown geodesic method"):
        truncated_geodesic_distances(icosphere, [0], 0.1, method="fast")
    with pytest.raises(ValueError, match="sigma"):
        saliency_from_points(icosphere, [[0]], sigma=-1.0)
    with pytest.raises(ValueError, match=r"selected_by_participant\[1\].*no vertex"):
        saliency_from_points(icosphere, [[0], []])
    with pytest.raises(ValueError, match="one flat array"):
        saliency_from_points(icosphere, np.array([0, 1]))
