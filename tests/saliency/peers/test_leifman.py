"""Leifman, Shtrom & Tal 2012: spin-image distinctness, MDS extremities and association."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.distance import cdist

import datasets
from benchmarks.cli import main
from datasets.io import read_val
from saliency import make_method
from saliency.geometry import (
    geodesic_landmarks,
    landmark_mds,
    surface_graph,
    vertex_adjacency,
)
from saliency.peers._leifman import LeifmanSaliency, association, extremities, pca_reduce
from tests.support.shapes import SPIKE_DIRECTIONS, path_graph, spiky_mesh


@pytest.fixture(scope="module")
def mesh():
    return spiky_mesh(subdivisions=4)


@pytest.fixture(scope="module")
def mesh_map(mesh):
    return LeifmanSaliency().compute(mesh[0], mesh[1])


def test_registered_with_defaults():
    method = make_method("leifman")
    assert isinstance(method, LeifmanSaliency) and not method.needs_faces
    params = method.get_params()
    assert params["radii"] == (0.05, 0.1, 0.2) and params["c"] == 3.0
    assert params["foci_fraction"] == 0.2 and params["n_landmarks"] == 32


# ------------------------------------------------------------------ steps
def test_pca_reduce_keeps_distances_at_full_variance_and_drops_flat_axes():
    rng = np.random.default_rng(1)
    rows = rng.normal(size=(100, 2)) @ rng.normal(size=(2, 6))  # rank 2 in 6 dimensions
    reduced = pca_reduce(rows, 1.0)
    assert reduced.shape == (100, 2)
    np.testing.assert_allclose(cdist(reduced, reduced), cdist(rows, rows), atol=1e-9)
    assert pca_reduce(np.ones((5, 3)), 0.9).shape == (5, 1)


def test_association_by_hand():
    values = association(path_graph(10), np.array([0]), np.array([0.5]), sigma=1.0)
    expected = 0.5 * np.exp(-np.arange(10.0) ** 2 / 2)
    expected[5:] = 0.0  # beyond 4 sigma
    np.testing.assert_allclose(values, expected)
    # each vertex takes its nearest focus
    both = association(path_graph(10), np.array([0, 9]), np.array([0.5, 1.0]), sigma=10.0)
    assert both[4] == pytest.approx(0.5 * np.exp(-16 / 200))
    assert both[5] == pytest.approx(np.exp(-16 / 200))


def test_extremities_are_the_spike_tips(mesh):
    vertices, faces, height = mesh
    x = vertices - vertices.mean(axis=0)
    x /= np.linalg.norm(x, axis=1).max()
    graph = surface_graph(x, vertex_adjacency(faces, len(x)), join_components=True)
    landmarks, distances = geodesic_landmarks(graph, 0, 32)
    tips, prominence = extremities(landmark_mds(distances, landmarks), 0.2)
    strong = tips[prominence > 0.5]
    directions = SPIKE_DIRECTIONS / np.linalg.norm(SPIKE_DIRECTIONS, axis=1, keepdims=True)
    spike = np.argmax(x[strong] @ directions.T, axis=1)
    # one strong extremity per spike, at its tip
    assert sorted(spike.tolist()) == list(range(len(directions)))
    assert (height[strong] > 0.5).all()


def test_spike_tips_are_more_salient_than_the_body(mesh, mesh_map):
    _, _, height = mesh
    # the tips' top sixth beats 90 % of the body, and the spikes' upper third is raised as
    # a whole (the association, sigma = 0.05 R, is narrow: it lifts the tips most)
    assert mesh_map[height > 0.5].min() > np.quantile(mesh_map[height == 0], 0.9)
    assert mesh_map[height > 0.4].mean() > 5 * mesh_map[height == 0].mean()
    assert np.corrcoef(mesh_map, height)[0, 1] > 0.3


@pytest.mark.parametrize("model_id", ["spiky_sphere_1", "creature_1", "bumpy_torus_1"])
def test_protrusion_tips_on_the_synthetic_benchmark(model_id):
    data = datasets.get_dataset("synthetic")
    model = data.load(model_id)
    tips = data.salient_vertices(model_id)
    saliency = LeifmanSaliency().compute(model.vertices, model.faces)
    beaten = (saliency[tips][:, None] > saliency[None, :]).mean(axis=1)
    assert beaten.min() > 0.9


def test_point_cloud_variant_finds_the_spikes_too(mesh, mesh_map):
    vertices, _, height = mesh
    cloud = LeifmanSaliency().compute(vertices)
    assert cloud.min() == 0.0 and cloud.max() == 1.0
    assert cloud[height > 0.4].mean() > 5 * cloud[height == 0].mean()
    assert np.corrcoef(cloud, mesh_map)[0, 1] > 0.7


def test_disconnected_mesh_gives_finite_values(mesh):
    vertices, faces, _ = mesh
    two = np.vstack([vertices, vertices + np.array([5.0, 0, 0])])
    saliency = LeifmanSaliency().compute(two, np.vstack([faces, faces + len(vertices)]))
    assert np.isfinite(saliency).all() and saliency.max() == 1.0


# ------------------------------------------------------------ command line
def test_saliency_command_writes_the_map(tmp_path, capsys):
    vertices, faces, _ = spiky_mesh(subdivisions=3)
    path = tmp_path / "spiky.off"
    with open(path, "w") as handle:
        handle.write(f"OFF\n{len(vertices)} {len(faces)} 0\n")
        np.savetxt(handle, vertices, fmt="%.17g")
        np.savetxt(handle, np.column_stack([np.full(len(faces), 3), faces]), fmt="%d")
    output = tmp_path / "leifman.val"
    assert main(["saliency", str(path), "--method", "leifman", "-o", str(output)]) == 0
    assert f"leifman: {len(vertices)} values written" in capsys.readouterr().out
    np.testing.assert_allclose(read_val(output, len(vertices)),
                               LeifmanSaliency().compute(vertices, faces), atol=1e-6)


def test_run_scores_it_and_a_second_run_reads_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PCSAL_CACHE_DIR", str(tmp_path / "cache"))
    for name in ("first", "second"):
        argv = ["run", "--models", "creature_1", "--methods", "leifman", "--quiet",
                "--no-history", "--runs-dir", str(tmp_path / "runs"), "--name", name]
        assert main(argv) == 0
    first, second = (pd.read_csv(tmp_path / "runs" / name / "results.csv")
                     for name in ("first", "second"))
    assert (first["status"] == "ok").all()
    assert len(list((tmp_path / "cache").rglob("*.npz"))) == 1  # computed once
    pd.testing.assert_series_equal(first["value"], second["value"])
    # the limbs' tips are what the simulated participants pick
    assert first.loc[first["metric"] == "auc", "value"].item() > 0.7
