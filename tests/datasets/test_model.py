"""datasets.model: the Model and Dataset contract."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from datasets.model import Dataset, Model, ignored_note, model_entry

VERTICES = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
FACES = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def test_points_default_to_vertices_with_faces_and_identity_transfer():
    model = Model("a", "c", VERTICES, FACES)
    np.testing.assert_array_equal(model.points, VERTICES)
    np.testing.assert_array_equal(model.point_faces, FACES)
    values = np.array([0.1, 0.2, 0.3, 0.4])
    np.testing.assert_array_equal(model.to_vertices(values), values)
    with pytest.raises(ValueError, match=r"expected one value per vertex, shape \(4,\)"):
        model.to_vertices(values[:3])


def test_positives_is_the_sorted_union():
    model = Model("a", "c", VERTICES, participants=[np.array([3, 1]), np.array([1, 0, 1])])
    np.testing.assert_array_equal(model.positives, [0, 1, 3])
    assert Model("b", "c", VERTICES).positives is None


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"vertices": np.zeros((4, 2))}, "vertices must be a V x 3"),
        ({"ground_truth": np.zeros(3)}, "ground truth has shape"),
        ({"participants": [np.array([0, 4])]}, "participant 0 selects vertex 4"),
        ({"participants": [np.array([1]), np.array([-1])]}, "participant 1 selects vertex -1"),
        ({"points": np.zeros((5, 3))}, "5 points but 4 vertices"),
    ],
)
def test_model_validation(kwargs, message):
    arguments = {"id": "m7", "class_name": "c", "vertices": VERTICES} | kwargs
    with pytest.raises(ValueError, match=message) as info:
        Model(**arguments)
    assert "m7" in str(info.value)


def test_content_hash_follows_what_a_method_sees():
    model = Model("a", "c", VERTICES, FACES)
    assert model.content_hash() == Model("b", "other", VERTICES.copy(), FACES.copy()).content_hash()
    assert model.content_hash() != Model("a", "c", VERTICES + 1e-9, FACES).content_hash()
    assert model.content_hash() != Model("a", "c", VERTICES, FACES[::-1]).content_hash()


class _Toy(Dataset):
    name = "toy"
    classes = ("c",)

    def __init__(self, offset: float = 0.0):
        self.ids = ["1", "2"]
        self.loaded: list[str] = []
        self.offset = offset

    def load(self, model_id):
        self.loaded.append(model_id)
        return Model(model_id, "c", VERTICES * int(model_id) + self.offset, FACES)


def test_dataset_iterates_lazily_and_checksum_tracks_content():
    toy = _Toy()
    iterator = iter(toy)
    assert toy.loaded == []
    assert next(iterator).id == "1"
    assert toy.loaded == ["1"]
    assert len(toy) == 2
    assert toy.class_of("2") == "c"
    assert toy.checksum() == _Toy().checksum()
    assert toy.checksum() != _Toy(offset=0.5).checksum()


def test_model_entry_reads_ids_as_text_and_names_the_dataset_of_an_unknown_one():
    table = {"7": ("chair", "7.off")}
    assert model_entry(table, 7, "maps at /x") == ("chair", "7.off")
    with pytest.raises(ValueError, match=r"^maps at /x: no model with id '8'$"):
        model_entry(table, "8", "maps at /x")


def test_ignored_note_counts_all_and_names_the_first_three():
    ignored = [Path(f"/d/x{i}.txt") for i in range(5)]
    assert ignored_note([], str) == []
    assert ignored_note(ignored, lambda path: path.name) == [
        "  ignored 5 other file(s) (e.g. x0.txt, x1.txt, x2.txt)"]
