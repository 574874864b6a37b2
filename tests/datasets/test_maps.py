"""The maps dataset: meshes with continuous maps per vertex or per face, optional fixations."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from benchmarks.cli import main
from datasets import get_dataset
from datasets.check import check_dataset
from datasets.continuous import face_values_to_vertices, top_mass_vertices
from datasets.io import InputError, read_polygon_mesh
from datasets.maps import MapsDataset
from saliency.geometry import triangle_areas, vertex_areas
from tests.support.dataset_layouts import off_text

# a PLY whose first face is a quad and second a triangle: trimesh reorders these
MIXED_PLY = """ply
format ascii 1.0
element vertex 5
property float x
property float y
property float z
element face 2
property list uchar int vertex_indices
end_header
0 0 0
1 0 0
1 1 0
0 1 0
2 0 0
4 0 1 2 3
3 1 4 2
"""


def sphere(subdivisions: int = 1, stretch: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    mesh = trimesh.creation.icosphere(subdivisions=subdivisions)
    return np.asarray(mesh.vertices) * [1.0, 1.0, stretch], np.asarray(mesh.faces)


def vertex_map(vertices: np.ndarray) -> np.ndarray:
    return np.exp(3 * vertices[:, 2])  # a density peaked at the top


def make_maps(root: Path, fixations: bool = False) -> Path:
    """``bunny`` (OFF, per vertex), ``cup`` (OBJ, per face), ``animals/cow`` (OFF, per vertex),
    ``tile`` (mixed PLY, per face)."""
    (root / "Meshes" / "animals").mkdir(parents=True)
    (root / "Maps" / "animals").mkdir(parents=True)
    v, f = sphere(1)
    (root / "Meshes" / "bunny.off").write_text(off_text(v, f))
    np.savetxt(root / "Maps" / "bunny.val", vertex_map(v))
    v, f = sphere(2, stretch=2.0)
    trimesh.Trimesh(v, f, process=False).export(root / "Meshes" / "cup.obj")
    np.savetxt(root / "Maps" / "cup.csv", np.linspace(0, 2, len(f)) ** 2)
    v, f = sphere(1, stretch=0.5)
    (root / "Meshes" / "animals" / "cow.off").write_text(off_text(v, f))
    np.savetxt(root / "Maps" / "animals" / "cow.txt", vertex_map(v))
    (root / "Meshes" / "tile.ply").write_text(MIXED_PLY)
    (root / "Maps" / "tile.val").write_text("0.25\n1.0\n")
    (root / "Meshes" / "notes.md").write_text("where the maps come from\n")
    if fixations:
        (root / "Fixations" / "animals").mkdir(parents=True)
        for model_id, picks in {"bunny": "3\n7\n7\n", "cup": "0\n", "animals/cow": "5\n",
                                "tile": "4\n"}.items():
            (root / "Fixations" / f"{model_id}.pid").write_text(picks)
    return root


def test_per_vertex_and_per_face_maps_and_classes(tmp_path):
    dataset = get_dataset(f"maps:{make_maps(tmp_path / 'm')}")
    assert isinstance(dataset, MapsDataset)
    assert dataset.ids == ["bunny", "cup", "tile", "animals/cow"]
    assert [dataset.class_of(i) for i in dataset.ids] == ["maps", "maps", "maps", "animals"]
    bunny = dataset.load("bunny")
    np.testing.assert_allclose(bunny.ground_truth, vertex_map(sphere(1)[0]), rtol=1e-15)
    cup = dataset.load("cup")
    v, f = cup.vertices, cup.faces  # the OBJ's (8 decimals) vertices, trimesh's faces
    np.testing.assert_array_equal(f, sphere(2)[1])
    values = np.linspace(0, 2, len(f)) ** 2
    areas = triangle_areas(v, f)
    expected = np.array([areas[(f == i).any(1)] @ values[(f == i).any(1)]
                         / areas[(f == i).any(1)].sum() for i in range(len(v))])
    np.testing.assert_allclose(cup.ground_truth, expected, rtol=1e-12)
    # mass is conserved: the vertices' a_i s_i sum to the faces' A_f q_f
    assert vertex_areas(f, areas, len(v)) @ cup.ground_truth == pytest.approx(areas @ values)
    assert "ignored 1 other file(s) (e.g. Meshes/notes.md)" in dataset.describe()


def test_a_mixed_ply_keeps_its_face_order(tmp_path):
    tile = get_dataset(f"maps:{make_maps(tmp_path)}").load("tile")
    mesh = read_polygon_mesh(tmp_path / "Meshes" / "tile.ply")
    np.testing.assert_array_equal(mesh.triangle_face, [0, 0, 1])
    assert tile.ground_truth[3] == 0.25 and tile.ground_truth[4] == 1.0  # quad-only, tri-only
    # vertex 1 is in one quad half (area 1/2) and the triangle (area 1/2)
    assert tile.ground_truth[1] == pytest.approx((0.5 * 0.25 + 0.5 * 1.0) / 1.0)


def test_derived_positives_unless_fixations_are_given(tmp_path):
    derived = get_dataset(f"maps:{make_maps(tmp_path / 'a')}")
    assert "top 5 % of the ground truth's mass" in derived.derived_positives
    bunny = derived.load("bunny")
    np.testing.assert_array_equal(
        bunny.positives, top_mass_vertices(bunny.vertices, bunny.faces, bunny.ground_truth))
    assert 1 <= len(bunny.positives) < bunny.n_vertices / 4
    given = get_dataset(f"maps:{make_maps(tmp_path / 'b', fixations=True)}")
    assert given.derived_positives is None
    np.testing.assert_array_equal(given.load("bunny").positives, [3, 7])
    np.testing.assert_array_equal(given.load("animals/cow").positives, [5])
    assert "4 fixation files in Fixations/" in given.describe()
    wrapped = get_dataset(f"maps:{tmp_path / 'a'}", points="surface", n_points=300)
    assert wrapped.derived_positives == derived.derived_positives
    assert get_dataset(f"maps:{tmp_path / 'a'}", positive_mass=0.2).checksum() \
        != derived.checksum()


def test_top_mass_rule_on_known_values():
    # a strip of 4 unit squares, 2 triangles each: vertex areas 1/6, 1/3 or 1/2
    vertices = np.array([[x, y, 0.0] for x in range(5) for y in (0, 1)])
    faces = np.array([[2 * i + a, 2 * i + b, 2 * i + c] for i in range(4)
                      for a, b, c in ((0, 2, 3), (0, 3, 1))])
    values = np.array([0, 0, 1, 1, 2, 2, 8, 8, 8, 8], dtype=float)
    masses = vertex_areas(faces, triangle_areas(vertices, faces), len(vertices)) * values
    by_hand = [0, 0, 1 / 2, 1 / 2, 1, 1, 4, 4, 8 / 6, 8 / 3]  # area x value
    np.testing.assert_allclose(masses, by_hand, rtol=1e-12)
    # the four value-8 vertices hold 12 of 15 (80 %): ties go in together, whatever the order
    np.testing.assert_array_equal(top_mass_vertices(vertices, faces, values, 0.05), [6, 7, 8, 9])
    np.testing.assert_array_equal(top_mass_vertices(vertices, faces, values, 0.81),
                                  [4, 5, 6, 7, 8, 9])
    with pytest.raises(ValueError, match="constant"):
        top_mass_vertices(vertices, faces, np.ones(10))
    with pytest.raises(ValueError, match="positive_mass"):
        top_mass_vertices(vertices, faces, values, 0.0)
    np.testing.assert_allclose(
        face_values_to_vertices(vertices, faces, np.arange(8), np.full(8, 0.3)), 0.3)


def test_classes_file(tmp_path):
    root = make_maps(tmp_path)
    (root / "classes.tsv").write_text("# id\tclass\nbunny\trabbit\ncup\tcup\ntile\tflat\n"
                                      "animals/cow\tcattle\n")
    dataset = get_dataset(f"maps:{root}")
    assert list(dataset.classes) == ["rabbit", "cup", "flat", "cattle"]
    assert dataset.load("animals/cow").class_name == "cattle"
    (root / "classes.tsv").write_text("bunny\trabbit\ncup cup\n")
    with pytest.raises(InputError, match=r"classes\.tsv:2: expected <id><TAB><class>"):
        get_dataset(f"maps:{root}")
    (root / "classes.tsv").write_text("bunny\trabbit\n")
    with pytest.raises(InputError, match=r"classes\.tsv: no class for model\(s\) cup, tile"):
        get_dataset(f"maps:{root}")
    (root / "classes.tsv").write_text("horse\tequine\n")
    with pytest.raises(InputError, match=r"classes\.tsv:1: 'horse' is not a model"):
        get_dataset(f"maps:{root}")


@pytest.mark.parametrize(("edit", "message"), [
    (lambda r: np.savetxt(r / "Maps" / "bunny.val", np.ones(41)),
     r"bunny\.val: 41 values, expected one per vertex or one per face, but bunny\.off has 42 "
     r"vertices and 80 faces"),
    (lambda r: (r / "Maps" / "bunny.val").write_text("1\n2\n-0.5\n" + "1\n" * 39),
     r"bunny\.val:3: value -0\.5 is not >= 0"),
    (lambda r: (r / "Maps" / "bunny.val").write_text("1\n2\nabc\n" + "1\n" * 39),
     r"bunny\.val:3: a field is not a number"),
])  # fmt: skip
def test_model_errors_name_the_file_and_line(tmp_path, edit, message, capsys):
    root = make_maps(tmp_path)
    edit(root)
    dataset = get_dataset(f"maps:{root}", positive_mass=0.1)
    with pytest.raises(InputError, match=message):
        dataset.load("bunny")
    assert main(["datasets", "check", f"maps:{root}"]) == 1
    out = capsys.readouterr().out
    assert "error: model bunny: " in out and "1 error(s)" in out
    assert check_dataset(dataset, ["cup"]).ok


def test_fixation_errors(tmp_path):
    root = make_maps(tmp_path, fixations=True)
    (root / "Fixations" / "cup.pid").unlink()
    with pytest.raises(InputError, match=r"Fixations: no <id>\.pid for model\(s\) cup \(give "
                                         r"every model's or none\)"):
        get_dataset(f"maps:{root}")
    (root / "Fixations" / "cup.pid").write_text("9999\n")
    with pytest.raises(InputError, match=r"cup\.pid: vertex index 9999 out of range"):
        get_dataset(f"maps:{root}").load("cup")
    (root / "Fixations" / "horse.pid").write_text("1\n")
    with pytest.raises(InputError, match=r"horse\.pid: a fixation file without a mesh"):
        get_dataset(f"maps:{root}")


def test_per_vertex_and_per_face_counts_that_coincide(tmp_path):
    root = tmp_path / "t"
    (root / "Meshes").mkdir(parents=True)
    (root / "Maps").mkdir()
    tetra = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    (root / "Meshes" / "t.off").write_text(
        off_text(tetra, [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]))
    (root / "Maps" / "t.val").write_text("1\n2\n3\n4\n")
    with pytest.raises(InputError, match="per-vertex and per-face values cannot be told apart"):
        get_dataset(f"maps:{root}").load("t")


def test_layout_errors(tmp_path):
    root = make_maps(tmp_path)
    (root / "Maps" / "horse.val").write_text("1\n")
    with pytest.raises(InputError, match=r"horse\.val: a map file without a mesh"):
        get_dataset(f"maps:{root}")
    (root / "Maps" / "horse.val").unlink()
    (root / "Maps" / "bunny.csv").write_text("1\n")
    with pytest.raises(InputError, match=r"bunny\.csv and bunny\.val are both files of model"):
        get_dataset(f"maps:{root}")
    (root / "Maps" / "bunny.csv").unlink()
    (root / "Maps" / "cup.csv").unlink()
    with pytest.raises(InputError, match=r"no map for mesh\(es\) cup"):
        get_dataset(f"maps:{root}")
    with pytest.raises(ValueError, match="positive_mass applies to the maps, meshmamba and 3dva"):
        get_dataset("synthetic", positive_mass=0.1)
    with pytest.raises(ValueError, match="maps: give the path"):
        get_dataset("maps")


def test_check_passes_and_says_the_positives_are_derived(tmp_path, capsys):
    root = make_maps(tmp_path)
    assert main(["datasets", "check", f"maps:{root}", "--positive-mass", "0.1"]) == 0
    out = capsys.readouterr().out
    assert "check: OK" in out and "4 read and valid" in out
    assert "positives derived, not observed: no fixated vertices in the data: AUC and NSS " \
        "positives are the vertices holding the top 10 %" in out
