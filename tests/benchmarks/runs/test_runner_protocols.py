"""``run_benchmark(protocol=...)``: a paper's protocol end to end, per face under meshmamba."""

from __future__ import annotations

import json

import numpy as np
import pytest

from benchmarks.cli import main
from benchmarks.runs.cache import MapCache
from benchmarks.runs.run_folder import load_run
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import parse_spec_list
from datasets import get_dataset
from datasets.io import read_polygon_mesh, write_val
from metrics.domains import vertex_values_to_faces
from tests.datasets.test_meshmamba import face_values, make_meshmamba
from tests.metrics.test_protocols import reference_meshmamba


def faces_by_loop(values, mesh) -> np.ndarray:
    """Each face's value: the mean over its distinct corners, face by face."""
    out = []
    for face in range(mesh.n_faces):
        corners = sorted(set(mesh.triangles[mesh.triangle_face == face].ravel()))
        out.append(np.mean([values[c] for c in corners]))
    return np.array(out)


@pytest.fixture(scope="module")
def release(tmp_path_factory):
    top = tmp_path_factory.mktemp("meshmamba")
    root = make_meshmamba(top)
    predictions = top / "predictions"
    predictions.mkdir()
    dataset = get_dataset(f"meshmamba:{root}")
    for model_id in dataset.ids:
        model = dataset.load(model_id)
        rng = np.random.default_rng(len(model_id))
        write_val(predictions / f"{model_id}.val", rng.random(model.n_faces))
    return root, predictions, dataset


def test_meshmamba_protocol_scores_faces_of_files_and_methods(release, tmp_path):
    _, predictions, dataset = release
    summary = run_benchmark(dataset, parse_spec_list([f"rs,file:pred={predictions}"]),
                            tmp_path / "run", cache=MapCache(tmp_path / "cache"),
                            progress=False, protocol="meshmamba")
    results = summary.results
    assert set(results["status"]) == {"ok"} and set(results["metric"]) == {"cc", "sim", "kld"}
    run = load_run(tmp_path / "run")
    assert run.manifest["scoring"]["protocol"] == "meshmamba"
    for model_id, (_, obj, _) in dataset._entries.items():
        mesh = read_polygon_mesh(obj)
        truth = face_values(model_id, mesh.n_faces, "non_texture")  # as shipped, no averaging
        rows = results[results["model_id"] == model_id].set_index(["method", "metric"])["value"]
        prediction = np.loadtxt(predictions / f"{model_id}.val")
        for name, value in reference_meshmamba(prediction, truth).items():
            assert rows["pred", name] == pytest.approx(value, abs=1e-9)
        rs_faces = faces_by_loop(run.vertex_map(model_id, "rs"), mesh)
        np.testing.assert_allclose(
            vertex_values_to_faces(run.vertex_map(model_id, "rs"), mesh.triangles,
                                   mesh.triangle_face), rs_faces, rtol=1e-12)
        for name, value in reference_meshmamba(rs_faces, truth).items():
            assert rows["rs", name] == pytest.approx(value, abs=1e-6)  # stored map is float32


def test_protocols_refuse_metrics_they_do_not_define(release, tmp_path):
    _, _, dataset = release
    with pytest.raises(ValueError, match="protocol meshmamba: does not define auc"):
        run_benchmark(dataset, parse_spec_list(["rs"]), tmp_path / "run", progress=False,
                      protocol="meshmamba", metric_names=("auc",))


def test_score_command_reads_one_value_a_face(release, tmp_path, capsys):
    root, predictions, _ = release
    obj = next(root.glob("dataset/MeshFile/non_texture/Box_Wood_v2_L2/*.obj"))
    mesh = read_polygon_mesh(obj)  # six quads: six faces, twelve triangles
    truth = root / "dataset/SaliencyMap/non_texture/box_v02.csv"
    prediction = predictions / "box_v02.val"
    command = ["score", "--protocol", "meshmamba", "--mesh", str(obj), "--saliency",
               str(prediction), "--truth", str(truth), "--json"]
    assert main(command) == 0
    printed = json.loads(capsys.readouterr().out)
    expected = reference_meshmamba(np.loadtxt(prediction), np.loadtxt(truth))
    assert list(printed) == ["cc", "sim", "kld"] and mesh.n_faces == 6
    for name, value in expected.items():
        assert printed[name] == pytest.approx(value, abs=1e-9)
    # a per-vertex prediction is averaged onto each quad's four corners
    vertex_map = tmp_path / "vertex.val"
    values = np.linspace(0, 1, mesh.vertices.shape[0])
    write_val(vertex_map, values)
    command[command.index("--saliency") + 1] = str(vertex_map)
    assert main(command) == 0
    got = json.loads(capsys.readouterr().out)
    faces = faces_by_loop(values, mesh)
    assert got["cc"] == pytest.approx(reference_meshmamba(faces, np.loadtxt(truth))["cc"],
                                      abs=1e-9)
    # a wrong count names the file and both counts
    short = tmp_path / "short.val"
    write_val(short, np.ones(5))
    command[command.index("--saliency") + 1] = str(short)
    assert main(command) == 2
    assert "5 values, but the mesh has 9 vertices and 6 faces" in capsys.readouterr().err


def test_domain_settles_a_mesh_with_as_many_faces_as_vertices(tmp_path, capsys):
    # a tetrahedron: 4 vertices, 4 faces
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]
    obj = tmp_path / "tet.obj"
    obj.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in vertices)
                   + "".join("f " + " ".join(str(i + 1) for i in f) + "\n" for f in faces))
    write_val(tmp_path / "s.val", [0.1, 0.5, 0.2, 0.9])
    write_val(tmp_path / "g.val", [0.0, 0.4, 0.3, 1.0])
    command = ["score", "--protocol", "meshmamba", "--mesh", str(obj), "--saliency",
               str(tmp_path / "s.val"), "--truth", str(tmp_path / "g.val"), "--json"]
    assert main(command) == 2
    assert "--domain faces|vertices" in capsys.readouterr().err
    assert main([*command, "--domain", "faces"]) == 0
    got = json.loads(capsys.readouterr().out)
    expected = reference_meshmamba(np.array([0.1, 0.5, 0.2, 0.9]), np.array([0.0, 0.4, 0.3, 1]))
    assert got["kld"] == pytest.approx(expected["kld"], abs=1e-9)
