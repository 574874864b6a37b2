"""User files as a dataset, and the get_dataset registry."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from datasets import get_dataset
from datasets.files import FilesDataset
from datasets.io import InputError
from datasets.point_options import PointOptionsDataset
from datasets.shrec07 import Shrec07Dataset
from datasets.synthetic import SyntheticDataset

MESH = trimesh.creation.icosphere(subdivisions=1)  # 42 vertices


@pytest.fixture
def shapes(tmp_path):
    MESH.export(tmp_path / "ball.off")
    np.savetxt(tmp_path / "ball.val", np.linspace(0, 1, 42))
    np.savetxt(tmp_path / "ball_1.pid", [3, 4], fmt="%d")
    np.savetxt(tmp_path / "ball_0.pid", [0], fmt="%d")
    cloud = np.random.default_rng(0).random((30, 3))
    (tmp_path / "chairs").mkdir()
    np.savetxt(tmp_path / "chairs" / "c1.xyz", cloud)
    np.save(tmp_path / "chairs" / "c2.npy", cloud * 2)
    np.savetxt(tmp_path / "chairs" / "c2.pid", [5, 6], fmt="%d")
    (tmp_path / "notes.md").write_text("ignored")
    return tmp_path


def test_folder_of_files(shapes):
    dataset = get_dataset(f"files:{shapes}")
    assert dataset.ids == ["ball", "chairs/c1", "chairs/c2"]
    assert dataset.classes == [shapes.name, "chairs"]
    assert dataset.class_of("chairs/c2") == "chairs"
    assert not dataset.has_ground_truth  # only one of three has a .val
    ball = dataset.load("ball")
    np.testing.assert_allclose(ball.ground_truth, np.linspace(0, 1, 42))
    assert [p.tolist() for p in ball.participants] == [[0], [3, 4]]
    assert ball.faces is not None
    chair = dataset.load("chairs/c2")
    assert chair.faces is None and chair.point_faces is None
    assert chair.ground_truth is None
    assert [p.tolist() for p in chair.participants] == [[5, 6]]
    assert dataset.load("chairs/c1").participants is None
    text = dataset.describe()
    assert "3 shape file(s) in 2 class(es); 1 with a ground-truth .val, 2 with .pid files" in text
    assert "metrics are skipped for models without a .val" in text


def test_checksum_follows_the_files(shapes):
    first = FilesDataset(shapes).checksum()
    assert FilesDataset(shapes).checksum() == first
    np.savetxt(shapes / "ball.val", np.linspace(0, 2, 42))
    assert FilesDataset(shapes).checksum() != first
    assert FilesDataset(shapes / "ball.off").checksum() != first


def test_single_file(shapes):
    dataset = FilesDataset(shapes / "ball.off")
    assert dataset.ids == ["ball"]
    assert dataset.has_ground_truth
    assert dataset.load("ball").n_vertices == 42


def test_files_errors(shapes, tmp_path_factory):
    with pytest.raises(InputError, match="no such file or folder"):
        FilesDataset(shapes / "missing")
    with pytest.raises(InputError, match="unknown point-cloud format"):
        FilesDataset(shapes / "notes.md")
    empty = tmp_path_factory.mktemp("empty")
    with pytest.raises(InputError, match="no shape files"):
        FilesDataset(empty)
    MESH.export(shapes / "ball.ply")
    with pytest.raises(InputError, match="share the stem 'ball'"):
        FilesDataset(shapes)
    (shapes / "ball.ply").unlink()
    np.savetxt(shapes / "ball.val", np.zeros(5))
    with pytest.raises(InputError, match=r"ball\.val: map has 5 values"):
        FilesDataset(shapes).load("ball")
    with pytest.raises(ValueError, match="no model with id 'nope'"):
        FilesDataset(shapes).load("nope")


def test_surface_points_on_a_cloud_file_are_an_error(shapes):
    dataset = get_dataset(f"files:{shapes}", points="surface")
    assert dataset.load("ball").point_faces is None
    with pytest.raises(ValueError, match='points="surface" needs a mesh'):
        dataset.load("chairs/c1")


def test_registry_kinds(shapes, tmp_path, monkeypatch):
    assert isinstance(get_dataset("synthetic"), SyntheticDataset)
    assert get_dataset("synthetic:seed=4").seed == 4
    assert get_dataset("synthetic", n_participants=3).n_participants == 3
    assert isinstance(get_dataset(f"files:{shapes}"), FilesDataset)
    # the default shrec07 folder is the fetch cache
    monkeypatch.setenv("PCSAL_DATA_DIR", str(tmp_path / "cache"))
    with pytest.raises(ValueError, match=r"cache/shrec07 .*pcsal datasets fetch shrec07"):
        get_dataset("shrec07")
    mesh_dir = tmp_path / "cache" / "shrec07" / "Meshes"
    mesh_dir.mkdir(parents=True)
    MESH.export(mesh_dir / "5.off")
    assert isinstance(get_dataset("shrec07"), Shrec07Dataset)
    # options of None are defaults; identity options return the adapter itself
    assert isinstance(get_dataset("synthetic", points=None, noise=None), SyntheticDataset)
    assert isinstance(get_dataset("synthetic", noise=0.3), PointOptionsDataset)


@pytest.mark.parametrize(
    ("spec", "options", "message"),
    [
        ("bogus", {}, "unknown dataset 'bogus'"),
        ("", {}, "non-empty string"),
        ("files", {}, "files:PATH"),
        ("synthetic", {"colour": 1}, "unknown dataset option"),
        ("files:/tmp", {"n_participants": 3}, "synthetic dataset only"),
        ("synthetic", {"points": "mesh"}, "points must be one of"),
    ],
)
def test_registry_errors(spec, options, message):
    with pytest.raises(ValueError, match=message):
        get_dataset(spec, **options)


def test_participant_files_belong_to_exactly_one_shape(tmp_path):
    points = np.random.default_rng(0).normal(size=(30, 3))
    for stem in ("a", "a_1", "b"):
        np.save(tmp_path / f"{stem}.npy", points)
    (tmp_path / "a_2.pid").write_text("3\n")
    (tmp_path / "a_10.pid").write_text("4\n")
    (tmp_path / "b.pid").write_text("5\n")
    dataset = FilesDataset(tmp_path)
    # numeric k order, and a_1 (a shape) is not mistaken for participant 1 of a
    assert [p.tolist() for p in dataset.load("a").participants] == [[3], [4]]
    assert dataset.load("a_1").participants is None
    assert [p.tolist() for p in dataset.load("b").participants] == [[5]]
    (tmp_path / "a_1.pid").write_text("6\n")
    with pytest.raises(InputError, match=r"a_1\.pid: ambiguous"):
        FilesDataset(tmp_path)
