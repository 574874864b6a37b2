"""File formats of datasets.io: readers, writers, their errors."""

from __future__ import annotations

import os

import numpy as np
import pytest
import trimesh

from datasets.io import (
    InputError,
    atomic_write,
    read_pid,
    read_points,
    read_polygon_mesh,
    read_val,
    write_colored_ply,
    write_json,
    write_pid,
    write_val,
)
from tests.support.dataset_layouts import off_text

TETRA_VERTICES = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
TETRA_FACES = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])




@pytest.mark.parametrize("counts_on_first_line", [False, True])
@pytest.mark.parametrize("edges", [False, True])
def test_off_header_variants(tmp_path, counts_on_first_line, edges):
    path = tmp_path / "t.off"
    path.write_text(off_text(TETRA_VERTICES, TETRA_FACES, counts_on_first_line=counts_on_first_line,
                             edges=edges))
    vertices, faces = read_points(path)
    np.testing.assert_array_equal(vertices, TETRA_VERTICES)
    np.testing.assert_array_equal(faces, TETRA_FACES)


def test_off_trailing_content_comments_and_colour_columns(tmp_path):
    # PSB copies of SHREC meshes end with MeshLab's XML filter log
    text = "# a comment\n" + off_text(TETRA_VERTICES, TETRA_FACES, extra_vertex_cols=" 255 0 0")
    text = text.replace("3 1 2 3\n", "3 1 2 3 0.5 0.5 0.5\n")  # a face with a colour
    text += '<!DOCTYPE FilterScript>\n<filter name="Quadric Edge Collapse">\n</filter>\n'
    path = tmp_path / "t.off"
    path.write_text(text)
    vertices, faces = read_points(path)
    np.testing.assert_array_equal(vertices, TETRA_VERTICES)
    np.testing.assert_array_equal(faces, TETRA_FACES)


def test_off_polygons_are_fan_triangulated(tmp_path):
    square = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    path = tmp_path / "q.off"
    rows = "".join(f"{a} {b} {c}\n" for a, b, c in square)
    path.write_text(f"OFF\n4 1 0\n{rows}4 0 1 2 3\n")
    _, faces = read_points(path)
    np.testing.assert_array_equal(faces, [[0, 1, 2], [0, 2, 3]])


def test_off_agrees_with_trimesh(tmp_path):
    mesh = trimesh.creation.icosphere(subdivisions=2)
    path = tmp_path / "s.off"
    mesh.export(path)
    vertices, faces = read_points(path)
    np.testing.assert_allclose(vertices, mesh.vertices, atol=1e-6)
    np.testing.assert_array_equal(faces, mesh.faces)


@pytest.mark.parametrize(
    ("name", "text", "message"),
    [
        ("bad.off", "PLY\n3 1 0\n", "not an OFF file"),
        ("bad.off", "OFF\nthree 1 0\n", "bad OFF header"),
        ("bad.off", "OFF\n4 4 0\n0 0 0\n1 0 0\n", "file ends early"),
        ("bad.off", "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "file ends early"),
        ("bad.off", "OFF\n3 1 0\n0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n", "non-numeric"),
        ("bad.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "outside 0..2"),
        ("bad.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n", "polygon of 3 or more"),
        ("bad.off", "OFF\n3 1 0\n0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n", "NaN or infinite"),
        ("bad.off", "OFF BINARY\n", "binary OFF"),
        ("bad.off", "OFF\n0 0 0\n", "holds no points"),
        ("bad.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1.5 2\n", "non-integer index"),
        ("bad.off", "OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n", "fewer than 3 coordinates"),
        ("bad.obj", "v 0 0\n", "needs x y z"),
        ("bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", "bad face index"),
        ("bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "at least 3 vertices"),
        ("bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "outside"),
        ("bad.obj", "v 0 0 a\n", "not a number"),
    ],
)
def test_off_and_obj_errors_name_the_file(tmp_path, name, text, message):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(InputError, match=message) as info:
        read_points(path)
    assert name in str(info.value)


def test_read_points_errors(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_points(tmp_path / "missing.off")
    (tmp_path / "a.stl").write_text("solid")
    with pytest.raises(InputError, match="unknown point-cloud format"):
        read_points(tmp_path / "a.stl")
    (tmp_path / "empty.xyz").write_text("")
    with pytest.raises(InputError, match="empty"):
        read_points(tmp_path / "empty.xyz")
    with pytest.raises(InputError, match="is a folder"):
        read_points(tmp_path)


def test_xyz_npy_and_ply_point_clouds(tmp_path):
    points = np.random.default_rng(0).normal(size=(50, 3))
    np.savetxt(tmp_path / "p.xyz", np.column_stack([points, np.ones(50)]))  # extra column ignored
    np.save(tmp_path / "p.npy", points)
    trimesh.PointCloud(points).export(tmp_path / "p.ply")
    for name in ("p.xyz", "p.npy", "p.ply"):
        vertices, faces = read_points(tmp_path / name)
        np.testing.assert_allclose(vertices, points, rtol=1e-6, atol=1e-6)
        assert faces is None


def test_val_round_trip_and_errors(tmp_path):
    values = np.linspace(0, 1, 7)
    write_val(tmp_path / "m.val", values)
    np.testing.assert_allclose(read_val(tmp_path / "m.val", n_expected=7), values)
    with pytest.raises(InputError, match="map has 7 values but the model has 8 vertices"):
        read_val(tmp_path / "m.val", n_expected=8)
    (tmp_path / "bad.val").write_text("0.1\nabc\n")
    with pytest.raises(InputError, match=r"bad\.val: not one number per line"):
        read_val(tmp_path / "bad.val")
    (tmp_path / "inf.val").write_text("0.1\ninf\n")
    with pytest.raises(InputError, match="NaN or infinite"):
        read_val(tmp_path / "inf.val")


def test_pid_round_trip_and_errors(tmp_path):
    write_pid(tmp_path / "1_0.pid", np.array([4, 0, 4]))
    np.testing.assert_array_equal(read_pid(tmp_path / "1_0.pid", n_vertices=5), [4, 0, 4])
    with pytest.raises(InputError, match=r"vertex index 4 out of range .* 4 vertices"):
        read_pid(tmp_path / "1_0.pid", n_vertices=4)
    (tmp_path / "neg.pid").write_text("-1\n")
    with pytest.raises(InputError, match="negative vertex index"):
        read_pid(tmp_path / "neg.pid")
    (tmp_path / "frac.pid").write_text("1.5\n")
    with pytest.raises(InputError, match="whole numbers"):
        read_pid(tmp_path / "frac.pid")


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_write(target) as handle:
        handle.write("new")
        raise RuntimeError("boom")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_atomic_write_gives_the_mode_a_plain_open_would(tmp_path):
    old = os.umask(0o022)
    try:
        write_val(tmp_path / "m.val", np.ones(3))
        (tmp_path / "plain.txt").write_text("x")
    finally:
        os.umask(old)
    assert (tmp_path / "m.val").stat().st_mode & 0o777 == 0o644
    assert (tmp_path / "plain.txt").stat().st_mode & 0o777 == 0o644


def test_colored_ply_round_trip(tmp_path):
    points = np.random.default_rng(1).normal(size=(20, 3))
    values = np.linspace(0, 1, 20)
    write_colored_ply(tmp_path / "c.ply", points, values)
    vertices, _ = read_points(tmp_path / "c.ply")
    np.testing.assert_allclose(vertices, points, rtol=1e-6, atol=1e-6)
    with pytest.raises(ValueError, match="points has 20 rows but values has 3"):
        write_colored_ply(tmp_path / "d.ply", points, values[:3])


def test_obj_keeps_every_vertex_in_file_order(tmp_path):
    # a vertex no face references must survive (trimesh's loader drops it,
    # which would misalign per-vertex maps)
    path = tmp_path / "m.obj"
    path.write_text(
        "# comment\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nv 0 0 1\nv 5 5 5\n"
        "vn 0 0 1\nf 1/1/1 2/1/1 3/1/1\nf 1//1 3//1 4//1\nf -5 -4 -2 -1\n"
    )
    vertices, faces = read_points(path)
    assert vertices.shape == (5, 3)
    np.testing.assert_array_equal(vertices[4], [5, 5, 5])
    # the quad "-5 -4 -2 -1" is fan-triangulated into (0,1,3) and (0,3,4)
    np.testing.assert_array_equal(faces, [[0, 1, 2], [0, 2, 3], [0, 1, 3], [0, 3, 4]])


def test_polygon_mesh_maps_each_triangle_to_its_face_in_file_order(tmp_path):
    obj = tmp_path / "m.obj"
    obj.write_text("v 0 0 0 1 1 1\nv 1 0 0 1 1 1\nv 1 1 0 0.5 0 0\nv 0 1 0 0 0 0\n"
                   "v 2 0 0 0 0 0\nv 2 1 0 0 0 0\nv 3 0 0 0 0 0\n"
                   "f 1//1 2//2 3//3\nf 2//2 5//5 6//6 3//3\nf 5 7 6\n")
    mesh = read_polygon_mesh(obj)
    assert mesh.n_faces == 3 and len(mesh.vertices) == 7  # v x y z r g b: colour dropped
    np.testing.assert_array_equal(mesh.triangles, [[0, 1, 2], [1, 4, 5], [1, 5, 2], [4, 6, 5]])
    np.testing.assert_array_equal(mesh.triangle_face, [0, 1, 1, 2])
    np.testing.assert_array_equal(read_points(obj)[1], mesh.triangles)
    off = tmp_path / "p.off"
    off.write_text("OFF\n6 3 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 0 0\n2 1 0\n"
                   "3 0 1 3\n5 1 4 5 2 3\n3 1 2 3\n")
    mesh = read_polygon_mesh(off)
    np.testing.assert_array_equal(mesh.triangle_face, [0, 1, 1, 1, 2])
    np.testing.assert_array_equal(mesh.triangles[1:4], [[1, 4, 5], [1, 5, 2], [1, 2, 3]])
    cloud = tmp_path / "c.ply"
    trimesh.PointCloud(np.eye(3)).export(cloud)
    assert read_polygon_mesh(cloud).triangles is None and read_polygon_mesh(cloud).n_faces == 0
    with pytest.raises(InputError, match=r"unknown mesh format '\.xyz'"):
        (tmp_path / "a.xyz").write_text("0 0 0\n")
        read_polygon_mesh(tmp_path / "a.xyz")


@pytest.mark.parametrize(("text", "message"), [
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n", r"m\.obj:5: face indexes a vertex "
     r"outside 1\.\.3"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", r"m\.obj:4: face index 0"),
])  # fmt: skip
def test_obj_face_errors_name_the_line(tmp_path, text, message):
    (tmp_path / "m.obj").write_text(text)
    for reader in (read_points, read_polygon_mesh):
        with pytest.raises(InputError, match=message):
            reader(tmp_path / "m.obj")


def test_obj_round_trip_with_trimesh_export(tmp_path):
    rng = np.random.default_rng(0)
    mesh = trimesh.Trimesh(rng.random((10, 3)), [[0, 1, 2]], process=False)
    path = tmp_path / "partial.obj"
    mesh.export(path)
    vertices, faces = read_points(path)
    np.testing.assert_allclose(vertices, mesh.vertices, atol=1e-7)
    np.testing.assert_array_equal(faces, [[0, 1, 2]])


def test_write_json_round_trip_with_options(tmp_path):
    import json

    path = write_json(tmp_path / "sub" / "m.json", {"b": 1, "a": [1.5]}, indent=1, sort_keys=True)
    text = path.read_text()
    assert text.endswith("}\n") and text.index('"a"') < text.index('"b"')
    assert json.loads(text) == {"a": [1.5], "b": 1}


@pytest.mark.parametrize(
    ("reader", "text", "message"),
    [
        (read_val, "0.1 0.2 0.3\n", "one number per line, got 3 per line"),
        (read_pid, "1 2 3\n", "one vertex index per line, got 3 per line"),
        (read_pid, "", "selected no vertices"),
        (read_pid, "\n  \n", "selected no vertices"),
        (read_val, "\n", "the map is empty"),
    ],
)
def test_maps_and_selections_must_be_one_value_per_line(tmp_path, reader, text, message):
    path = tmp_path / "f.txt"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as info:
        reader(path)
    assert "f.txt" in str(info.value)
