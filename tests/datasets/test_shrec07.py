"""The SHREC 2007 / Schelling adapter on small fixtures written here, and on the real meshes."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from benchmarks.runs.cache import MapCache
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import parse_spec_list
from datasets import get_dataset
from datasets.io import InputError
from datasets.shrec07 import SHREC07_CLASSES, Shrec07Dataset, class_of_id, format_id_ranges
from tests.support.dataset_layouts import (
    N_VERTICES,
    make_public_layout,
    make_schelling,
    picks_for,
    truth_for,
    write_mesh,
)
from tests.support.dataset_layouts import SCHELLING_MESH as MESH


@pytest.mark.parametrize("raw_data", ["outer", "inner"])
def test_public_layout_with_participants_and_unions(tmp_path, raw_data, recwarn):
    dataset = get_dataset(f"shrec07:{make_public_layout(tmp_path, raw_data=raw_data)}")
    assert dataset.root == tmp_path / "SchellingData" / "SchellingData"
    assert dataset.ids == ["1", "2", "21"]
    model = dataset.load("21")
    assert [p.tolist() for p in model.participants] == [picks_for(21, k) for k in range(3)]
    assert dataset.no_human_baseline is None and dataset.warnings == [] and not recwarn.list
    raw = "SchellingData/RawData" if raw_data == "outer" else "SchellingData/SchellingData/RawData"
    text = dataset.describe()
    assert "ground truth: 3 maps in SchellingData/SchellingData/Distributions/" in text
    assert f"participants: 9 files in {raw}/ (3..3 per model)" in text
    assert "per-model <id>.pid in SchellingData/Points/: checked against the participants' " \
        "union: the same vertices for every model" in text


def test_public_layout_with_unions_only_has_positives_but_no_hs(tmp_path):
    dataset = Shrec07Dataset(make_public_layout(tmp_path, raw_data=None))
    model = dataset.load("2")
    assert model.participants is None
    expected = sorted({v for k in range(3) for v in picks_for(2, k)})
    assert model.positives.tolist() == expected
    assert "no per-participant <id>_<k>.pid files" in dataset.no_human_baseline
    text = dataset.describe()
    assert "positives: 3 per-model <id>.pid files in SchellingData/Points/" in text
    assert "human baseline (HS): not available" in text
    with pytest.raises(ValueError, match=r"method hs: shrec07: only per-model <id>\.pid"):
        run_benchmark(dataset, parse_spec_list("rs,hs"), tmp_path / "run", progress=False,
                      cache=MapCache(tmp_path / "cache"))


def test_a_union_that_differs_is_a_warning_naming_the_models(tmp_path):
    make_public_layout(tmp_path)
    (tmp_path / "SchellingData" / "Points" / "2.pid").write_text("0\n")
    (tmp_path / "SchellingData" / "Points" / "21.pid").unlink()
    with pytest.warns(UserWarning, match=r"differs from <id>\.pid .* for models 2;.*models 21"):
        dataset = Shrec07Dataset(tmp_path)
    assert len(dataset.warnings) == 2
    assert "no <id>.pid in SchellingData/Points/ for models 21" in dataset.warnings[1]
    assert len(dataset.load("2").participants) == 3  # the participants' files are used
    assert "for models 2;" in dataset.describe()


def test_points_and_raw_data_side_by_side(tmp_path):
    make_schelling(tmp_path, points="RawData")
    (tmp_path / "Points").mkdir()
    for model_id in (1, 2, 21):
        union = sorted({v for k in range(3) for v in picks_for(model_id, k)})
        np.savetxt(tmp_path / "Points" / f"{model_id}.pid", union, fmt="%d")
    dataset = Shrec07Dataset(tmp_path)
    assert dataset.participant_folder == tmp_path / "RawData"
    assert dataset.union_folder == tmp_path / "Points"
    assert dataset.warnings == []


def _write_pids(root: Path, *names: str) -> None:
    for name in names:
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text("0\n")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda r: make_schelling(r, points="RawData"),
         "per-participant files <id>_<k>.pid in both Points/ and RawData/"),
        (lambda r: _write_pids(r, "Points/1.pid", "RawData/1.pid"),
         "per-model files <id>.pid in both Points/ and RawData/"),
        (lambda r: _write_pids(r, "Points/1-a.pid"), "not a selection file name"),
        (lambda r: _write_pids(r, "Points/1.pid", "Points/01.pid"), "two files for id 1"),
    ],
)
def test_selection_file_errors(tmp_path, change, message):
    make_schelling(tmp_path)
    change(tmp_path)
    with pytest.raises(InputError, match=message):
        Shrec07Dataset(tmp_path)


def test_meshes_more_than_two_levels_down_are_not_found(tmp_path):
    make_schelling(tmp_path / "a" / "b" / "c")
    assert Shrec07Dataset(tmp_path / "a").root == tmp_path / "a" / "b" / "c"
    with pytest.raises(InputError, match=r"no Meshes/ folder here or up to 2 level\(s\) down"):
        Shrec07Dataset(tmp_path)


@pytest.mark.parametrize(("maps", "points"), [("Distributions", "Points"), ("Saliency", "RawData")])
def test_both_layouts_load(tmp_path, maps, points):
    make_schelling(tmp_path, maps=maps, points=points, n_participants=12)
    dataset = Shrec07Dataset(tmp_path)
    assert dataset.ids == ["1", "2", "21"]
    assert dataset.has_ground_truth
    model = dataset.load("21")
    assert model.class_name == "cup"
    np.testing.assert_allclose(model.vertices, MESH.vertices * 1.21, rtol=1e-8)
    np.testing.assert_array_equal(model.faces, MESH.faces)
    np.testing.assert_allclose(model.ground_truth, truth_for(21))
    np.testing.assert_array_equal(dataset.ground_truth("21"), model.ground_truth)  # map alone
    # participants in numeric k order: 0, 1, ..., 10, 11 (not 0, 1, 10, 11, 2, ...)
    assert [p.tolist() for p in model.participants] == [picks_for(21, k) for k in range(12)]
    text = dataset.describe()
    assert f"ground truth: 3 maps in {maps}/" in text
    assert f"participants: 36 files in {points}/ (12..12 per model)" in text


def test_top_level_folder_inside_is_found(tmp_path):
    make_schelling(tmp_path / "SchellingData")
    dataset = get_dataset(f"shrec07:{tmp_path}")
    assert dataset.root == tmp_path / "SchellingData"
    assert [m.id for m in dataset] == ["1", "2", "21"]


def test_meshes_only_mode(tmp_path):
    make_schelling(tmp_path, maps=None, points=None)
    dataset = Shrec07Dataset(tmp_path)
    assert not dataset.has_ground_truth
    model = dataset.load("1")
    assert model.ground_truth is None and model.participants is None and model.positives is None
    assert dataset.ground_truth("1") is None
    assert "meshes-only mode" in dataset.describe()
    assert "metrics are skipped" in dataset.describe()


def test_partial_dataset_names_absent_ids(tmp_path):
    make_schelling(tmp_path, ids=(1, 2, 3, 4, 5, 300), maps=None, points=None)
    dataset = Shrec07Dataset(tmp_path)
    assert dataset.ids == ["1", "2", "3", "4", "5", "300"]
    assert dataset.absent_ids[:2] == ["6", "7"] and "300" not in dataset.absent_ids
    text = dataset.describe()
    assert "6 of 400 meshes" in text
    assert "absent ids: 6..299, 301..400" in text
    assert "spring" in text  # whole classes missing are named


def test_other_file_types_are_ignored_and_reported(tmp_path):
    make_schelling(tmp_path)
    (tmp_path / "Points" / "1_0.pts").write_text("0.1 0.2 0.3\n")
    (tmp_path / "Meshes" / "README.txt").write_text("meshes")
    dataset = Shrec07Dataset(tmp_path)
    assert dataset.ids == ["1", "2", "21"]
    assert len(dataset.load("1").participants) == 3
    assert "ignored 2 other file(s) (e.g. Meshes/README.txt, Points/1_0.pts)" in dataset.describe()


def test_checksum_follows_the_files(tmp_path):
    make_schelling(tmp_path / "a")
    make_schelling(tmp_path / "b")
    first = Shrec07Dataset(tmp_path / "a").checksum()
    assert first == Shrec07Dataset(tmp_path / "b").checksum()  # same content, other place
    (tmp_path / "b" / "Points" / "2_1.pid").write_text("5\n")
    assert Shrec07Dataset(tmp_path / "b").checksum() != first


def test_format_id_ranges():
    assert format_id_ranges([7, 1, 2, 3, 9, 10]) == "1..3, 7, 9..10"
    assert format_id_ranges([5]) == "5"
    assert format_id_ranges([]) == ""


def test_class_of_id():
    assert class_of_id("1") == "human"
    assert class_of_id(20) == "human"
    assert class_of_id("21") == "cup"
    assert class_of_id("261") == "spring"
    assert class_of_id("400") == "four-legs"
    assert len(SHREC07_CLASSES) == 20
    for bad in ("0", "401", "x"):
        with pytest.raises(ValueError, match="SHREC 2007"):
            class_of_id(bad)


def _break(root: Path, how: str) -> None:
    if how == "val length":
        np.savetxt(root / "Distributions" / "2.val", np.zeros(N_VERTICES + 1))
    elif how == "pid range":
        (root / "Points" / "2_1.pid").write_text(f"{N_VERTICES}\n")
    elif how == "unreadable off":
        (root / "Meshes" / "2.off").write_text("OFF\n42 80 0\n1 2 3\n")


@pytest.mark.parametrize(
    ("how", "file", "message"),
    [
        ("val length", "2.val", f"values but the model has {N_VERTICES} vertices"),
        ("pid range", "2_1.pid", f"vertex index {N_VERTICES} out of range"),
        ("unreadable off", "2.off", "file ends early"),
    ],
)
def test_load_errors_name_the_file(tmp_path, how, file, message):
    make_schelling(tmp_path)
    _break(tmp_path, how)
    dataset = Shrec07Dataset(tmp_path)
    dataset.load("1")  # the others are fine
    with pytest.raises(InputError, match=message) as info:
        dataset.load("2")
    assert file in str(info.value)


def _remove(path: Path) -> None:
    path.unlink()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda r: write_mesh(r / "Meshes" / "01.off"), "several files for id 1"),
        (lambda r: write_mesh(r / "Meshes" / "horse.off"), r"horse\.off: not a mesh"),
        (lambda r: write_mesh(r / "Meshes" / "401.off"), "outside the SHREC 2007 ids"),
        (lambda r: _remove(r / "Distributions" / "21.val"), "no ground-truth map for meshes 21"),
        (lambda r: _remove(r / "Meshes" / "2.off"), "ground-truth map without a mesh for ids 2"),
        (lambda r: [_remove(r / "Points" / f"2_{k}.pid") for k in range(3)],
         "no participant files for meshes 2"),
        (lambda r: (r / "Saliency").mkdir(), "both Distributions/ and Saliency/"),
        (lambda r: shutil.rmtree(r / "Points"), "no selected points"),
        (lambda r: shutil.rmtree(r / "Distributions"), "no ground-truth folder"),
    ],
)
def test_construction_errors(tmp_path, change, message):
    make_schelling(tmp_path)
    change(tmp_path)
    with pytest.raises(InputError, match=message):
        Shrec07Dataset(tmp_path)


def test_missing_folders(tmp_path):
    with pytest.raises(ValueError, match="no folder at"):
        get_dataset(f"shrec07:{tmp_path / 'nowhere'}")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no Meshes/ folder"):
        Shrec07Dataset(tmp_path / "empty")
    (tmp_path / "empty" / "Meshes").mkdir()
    with pytest.raises(InputError, match=r"no <id>\.off meshes"):
        Shrec07Dataset(tmp_path / "empty")


def test_unknown_id(tmp_path):
    dataset = Shrec07Dataset(make_schelling(tmp_path))
    with pytest.raises(ValueError, match="no model with id '3'"):
        dataset.load("3")
    with pytest.raises(ValueError, match="no model with id '3'"):
        dataset.ground_truth("3")


@pytest.mark.realdata
def test_real_meshes_load_in_meshes_only_mode(shared_data):
    dataset = get_dataset(f"shrec07:{shared_data / 'shrec07-psb'}")
    assert not dataset.has_ground_truth
    expected_ids = [str(i) for i in range(1, 401) if not 261 <= i <= 280]
    assert list(dataset.ids) == expected_ids
    assert dataset.absent_ids == [str(i) for i in range(261, 281)]
    table = [line.split("\t") for line in (shared_data / "classes.tsv").read_text().splitlines()
             if line and not line.startswith("#")]
    class_of = {
        str(i): name for name, first, last in table for i in range(int(first), int(last) + 1)
    }
    cs_maps = shared_data / "tasse2016" / "CS" / "Saliency"
    for model in dataset:
        assert model.class_name == class_of[model.id]
        assert model.ground_truth is None
        assert model.faces is not None and model.faces.max() < model.n_vertices
        text = (cs_maps / f"{model.id}.val").read_bytes()
        lines = text.count(b"\n") + (not text.endswith(b"\n"))
        assert model.n_vertices == lines, model.id
