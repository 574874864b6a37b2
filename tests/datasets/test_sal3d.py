"""sal3d:PATH: the row domain, and the mesh by the covered and dense transfers."""

from __future__ import annotations

import numpy as np
import pytest

from datasets import get_dataset
from datasets.check import check_dataset
from datasets.io import InputError
from tests.support.protocol_layouts import gaze_rows, make_sal3d, sal3d_meshes


def test_row_domain_is_the_gaze_format(tmp_path):
    dataset = get_dataset(f"sal3d:{make_sal3d(tmp_path)}")
    model = dataset.load("same")
    rows = gaze_rows()
    np.testing.assert_allclose(model.vertices, rows[:, :3], atol=1e-9)
    np.testing.assert_allclose(model.ground_truth, rows[:, 6] / rows[:, 6].max(), atol=1e-9)
    np.testing.assert_array_equal(model.positives, np.flatnonzero(rows[:, 7] == 1))
    assert model.faces is None and dataset.model_note("same") is None


def test_covered_matches_every_coincident_vertex_and_scores_only_them(tmp_path):
    dataset = get_dataset(f"sal3d:{make_sal3d(tmp_path)}:covered")
    rows = gaze_rows()
    time = rows[:, 6] / rows[:, 6].max()
    same = dataset.load("same")
    vertices, _ = sal3d_meshes()["same"]
    # the rows are the vertices in another order: each vertex gets its row's time
    order = [int(np.argmin(np.linalg.norm(rows[:, :3] - v, axis=1))) for v in vertices]
    np.testing.assert_allclose(same.ground_truth, time[order], atol=1e-9)
    assert same.scored_vertices.all()
    more = dataset.load("more")
    assert more.scored_vertices.sum() == 65 and not more.scored_vertices[-3:].any()
    np.testing.assert_allclose(more.ground_truth[60:65], time[:5], atol=1e-9)  # duplicates too
    assert "60 of 60 rows on a vertex" in dataset.model_note("more")
    assert "65 of 68 vertices matched" in dataset.model_note("more")
    with pytest.raises(InputError, match=r"rows lie off the mesh fewer\.obj"):
        dataset.load("fewer")
    report = check_dataset(dataset, compare_maps=False)
    assert "model more: 60 of 60 rows on a vertex" in report.text()
    assert any("rows lie off the mesh" in error for error in report.errors)


def test_dense_gives_every_vertex_its_nearest_row_and_says_rows_are_off(tmp_path):
    dataset = get_dataset(f"sal3d:{make_sal3d(tmp_path)}", sal3d_transfer="dense")
    rows = gaze_rows()
    fewer = dataset.load("fewer")
    nearest = [int(np.argmin(np.linalg.norm(rows[:, :3] - v, axis=1))) for v in fewer.vertices]
    truth = rows[nearest, 6]
    np.testing.assert_allclose(fewer.ground_truth, truth / truth.max(), atol=1e-9)
    assert fewer.scored_vertices is None
    note = dataset.model_note("fewer")
    assert "0 of 60 rows on a vertex" in note and "60 rows off the mesh's vertices" in note
