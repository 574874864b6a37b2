"""The gaze dataset (Fandos 2022 VR fixations) on fixtures in its published format; its fetch."""

from __future__ import annotations

import io
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

import metrics
from benchmarks.cli import main
from benchmarks.runs.run_folder import load_run
from datasets import get_dataset
from datasets.check import check_dataset
from datasets.gaze import GazeDataset
from datasets.io import InputError
from tests.support.fixture_server import FixtureServer
from tests.support.shapes import fibonacci_sphere

MODELS = {"train": ["bunny", "chair"], "val": ["cow"], "test": ["vase", "lamp"]}
N_POINTS = 400
ARCHIVE_TOP = "3D_Mesh_Saliency_Prediction_PyTorch-master"


def gaze_columns(name: str) -> np.ndarray:
    """(N_POINTS, 8) ``X Y Z NX NY NZ time bin`` of a model: a sphere, fixations near one pole."""
    rng = np.random.default_rng(sum(map(ord, name)))
    points = fibonacci_sphere(N_POINTS, radius=1 + len(name) / 10)
    normals = points * rng.uniform(0.5, 3.0, (N_POINTS, 1))  # not unit length, as published
    time = np.exp(4 * points[:, 2] / np.abs(points).max()) * rng.uniform(0.9, 1.1, N_POINTS)
    selected = time >= np.quantile(time, 0.9)
    return np.column_stack([points, normals, time, selected])


def make_gaze(root: Path) -> Path:
    for split, names in MODELS.items():
        folder = root / f"dataset_{split}"
        folder.mkdir(parents=True)
        for name in names:
            np.savetxt(folder / f"{name}.txt", gaze_columns(name), fmt="%.18e")
    (root / "Models_3D").mkdir()
    (root / "Models_3D" / "bunny.obj").write_text("v 0 0 0\n")
    (root / "README.md").write_text("thesis code\n")
    return root


def test_models_in_the_published_format(tmp_path):
    dataset = get_dataset(f"gaze:{make_gaze(tmp_path)}")
    assert dataset.ids == ["bunny", "chair", "cow", "lamp", "vase"]
    assert [dataset.class_of(i) for i in dataset.ids] == ["train", "train", "val", "test", "test"]
    assert dataset.has_ground_truth
    model = dataset.load("cow")
    columns = gaze_columns("cow")
    assert model.class_name == "val" and model.faces is None and model.point_faces is None
    np.testing.assert_allclose(model.points, columns[:, :3], rtol=1e-15)
    time = columns[:, 6]
    np.testing.assert_allclose(model.ground_truth, time / time.max(), rtol=1e-15)
    np.testing.assert_array_equal(model.positives, np.flatnonzero(columns[:, 7] == 1))
    np.testing.assert_allclose(np.linalg.norm(model.normals, axis=1), 1.0)
    direction = columns[:, :3] / np.linalg.norm(columns[:, :3], axis=1, keepdims=True)
    np.testing.assert_allclose(model.normals, direction, atol=1e-12)
    assert model.participants is None
    text = dataset.describe()
    assert "5 point clouds (train 2, val 1, test 2)" in text
    assert "Models_3D/ present, not read" in text
    assert "human baseline (HS): not available" in text


def test_ground_truth_is_the_fixation_time_and_the_protocol_scores_do_not_move(tmp_path):
    """time / max keeps the fixation distribution; min-max (before) moved mass off every point.

    The published files have points with time 0: there the two are the same
    numbers. Elsewhere LCC and the reference histogram do not see the change.
    """
    make_gaze(tmp_path)
    columns = gaze_columns("cow")
    time = columns[:, 6]
    old = (time - time.min()) / np.ptp(time)
    model = GazeDataset(tmp_path).load("cow")
    share = model.ground_truth / model.ground_truth.sum()
    np.testing.assert_allclose(share, time / time.sum(), rtol=1e-12)
    assert not np.allclose(old / old.sum(), time / time.sum(), rtol=1e-3)
    some_map = np.random.default_rng(0).random(len(time))
    assert metrics.lcc(some_map, model.ground_truth) == pytest.approx(metrics.lcc(some_map, old),
                                                                       abs=1e-12)
    np.testing.assert_allclose(metrics.reference_histogram([model.ground_truth]),
                               metrics.reference_histogram([old]), atol=1e-12)
    columns[::3, 6] = 0.0  # as published: points nobody looked at
    np.savetxt(tmp_path / "dataset_val" / "cow.txt", columns, fmt="%.18e")
    time = columns[:, 6]
    np.testing.assert_array_equal(GazeDataset(tmp_path).load("cow").ground_truth,
                                  (time - time.min()) / np.ptp(time))
    columns[:, 6] = 0.0
    np.savetxt(tmp_path / "dataset_val" / "cow.txt", columns, fmt="%.18e")
    with pytest.raises(InputError, match=r"cow\.txt: every fixation time is 0"):
        GazeDataset(tmp_path).load("cow")


def test_repository_folder_one_level_down(tmp_path):
    make_gaze(tmp_path / ARCHIVE_TOP)
    assert GazeDataset(tmp_path).root == tmp_path / ARCHIVE_TOP


def _rewrite_line(path: Path, number: int, values: list[float] | str) -> None:
    lines = path.read_text().splitlines()
    lines[number - 1] = values if isinstance(values, str) else " ".join(map(str, values))
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ([1, 2, 3, 0, 0, 1, 0.5], r"cow\.txt:7: expected 8 columns \(X Y Z NX NY NZ time bin\)"),
        ([1, 2, 3, 0, 0, 1, 0.5, 0, 9], r"cow\.txt:7: expected 8 columns"),
        ("1 2 3 0 0 1 half 0", r"cow\.txt:7: a field is not a number"),
        ([1, 2, 3, 0, 0, 1, 0.5, 2], r"cow\.txt:7: bin must be 0 or 1"),
        ([1, 2, 3, 0, 0, 1, -0.5, 0], r"cow\.txt:7: negative fixation time"),
        ([1, 2, 3, 0, 0, 0, 0.5, 0], r"cow\.txt:7: zero normal"),
        ([1, 2, 3, 0, 0, 1, "inf", 0], r"cow\.txt:7: NaN or infinite"),
    ],
)
def test_bad_lines_name_the_file_and_line(tmp_path, line, message):
    make_gaze(tmp_path)
    _rewrite_line(tmp_path / "dataset_val" / "cow.txt", 7, line)
    dataset = GazeDataset(tmp_path)
    dataset.load("bunny")
    with pytest.raises(InputError, match=message):
        dataset.load("cow")


def test_a_model_without_positives_is_an_error(tmp_path):
    make_gaze(tmp_path)
    columns = gaze_columns("cow")
    columns[:, 7] = 0
    np.savetxt(tmp_path / "dataset_val" / "cow.txt", columns, fmt="%.18e")
    with pytest.raises(InputError, match=r"cow\.txt: no point has bin == 1"):
        GazeDataset(tmp_path).load("cow")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda r: (r / "dataset_test" / "cow.txt").write_bytes(
            (r / "dataset_val" / "cow.txt").read_bytes()), "model 'cow' is also in dataset_val/"),
        (lambda r: [p.unlink() for p in (r / "dataset_val").iterdir()],
         r"dataset_val: no <name>\.txt model files"),
        (lambda r: [(r / f"dataset_{s}").rename(r / s) for s in ("train", "val", "test")],
         r"no gaze split folder \(dataset_train/, dataset_val/, dataset_test/\)"),
    ],
)
def test_construction_errors(tmp_path, change, message):
    make_gaze(tmp_path)
    change(tmp_path)
    with pytest.raises(InputError, match=message):
        GazeDataset(tmp_path)


def test_run_check_and_hs_refusal(tmp_path, capsys):
    data = make_gaze(tmp_path / "gaze")
    dirs = ["--runs-dir", str(tmp_path / "runs"), "--cache-dir", str(tmp_path / "cache"),
            "--no-history", "--quiet"]  # fmt: skip
    assert main(["run", "--dataset", f"gaze:{data}", "--methods", "rs,ps", "--name", "g",
                 *dirs]) == 0
    run = load_run(tmp_path / "runs" / "g")
    assert set(run.results["status"]) == {"ok"}
    assert set(run.classes) == {"train", "val", "test"}
    assert main(["table1", "g", "--runs-dir", str(tmp_path / "runs")]) == 0
    capsys.readouterr()
    assert main(["run", "--dataset", f"gaze:{data}", "--methods", "hs", "--name", "h",
                 *dirs]) == 2
    assert "method hs: gaze: the files hold fixations accumulated" in capsys.readouterr().err
    report = check_dataset(get_dataset(f"gaze:{data}"))
    assert report.ok
    assert "faces: none (point clouds)" in report.text()
    assert report.per_model["positives"].tolist() == [40] * 5


def gaze_zip(tmp_path: Path) -> bytes:
    """The GitHub archive's layout: one top folder holding the repository."""
    top = make_gaze(tmp_path / "src" / ARCHIVE_TOP)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for path in sorted(top.rglob("*")):
            if path.is_file():
                archive.write(path, path.relative_to(top.parent).as_posix())
    return buffer.getvalue()


def test_fetch_gaze_from_a_local_server(tmp_path, capsys, monkeypatch):
    server = FixtureServer(gaze_zip(tmp_path), cut_first_at=30_000, name="master.zip")
    try:
        dest = tmp_path / "cache"
        monkeypatch.setenv("PCSAL_DATA_DIR", str(dest))
        assert main(["datasets", "fetch", "gaze", "--url", server.url]) == 0
        out = capsys.readouterr()
        assert "resuming at byte 30000" in out.err
        assert "5 point clouds (train 2, val 1, test 2)" in out.out
        assert "use it as --dataset gaze\n" in out.out
        assert get_dataset("gaze").root == dest / "gaze" / ARCHIVE_TOP
        assert main(["datasets", "list"]) == 0
        assert "[--dataset gaze]" in capsys.readouterr().out
    finally:
        server.close()


def test_gaze_without_data_says_how_to_get_it(tmp_path, monkeypatch):
    monkeypatch.setenv("PCSAL_DATA_DIR", str(tmp_path))
    with pytest.raises(ValueError, match=r"run `pcsal datasets fetch gaze` first"):
        get_dataset("gaze")


@pytest.mark.parametrize("kept", [("train",), ("val", "test"), ("test",)])
def test_a_folder_with_only_some_splits_says_which_it_found(tmp_path, kept):
    root = make_gaze(tmp_path)
    for split in {"train", "val", "test"} - set(kept):
        shutil.rmtree(root / f"dataset_{split}")
    dataset = GazeDataset(tmp_path)
    assert dataset.splits == dataset.classes == tuple(kept)
    assert {dataset.class_of(i) for i in dataset.ids} == set(kept)
    absent = [s for s in ("train", "val", "test") if s not in kept]
    assert f"splits found: {', '.join(kept)}; absent: {', '.join(absent)}" in dataset.describe()
