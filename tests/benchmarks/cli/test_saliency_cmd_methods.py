"""SS, Lee and PW through ``pcsal saliency --method NAME`` and ``pcsal run --methods``."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from benchmarks.cli import main
from datasets.io import read_val
from saliency import make_method
from tests.support.shapes import spiky_mesh

# fast settings for SS (a coarser simplification); the others run with their defaults
PARAMS = {"ss": {"max_vertices": 300}, "lee": {}, "pw": {}}


@pytest.fixture(scope="module")
def mesh_file(tmp_path_factory):
    vertices, faces, _ = spiky_mesh(subdivisions=3)
    path = tmp_path_factory.mktemp("mesh") / "spiky.off"
    with open(path, "w") as handle:
        handle.write(f"OFF\n{len(vertices)} {len(faces)} 0\n")
        np.savetxt(handle, vertices, fmt="%.17g")
        np.savetxt(handle, np.column_stack([np.full(len(faces), 3), faces]), fmt="%d")
    return path, vertices, faces


@pytest.mark.parametrize("name", sorted(PARAMS))
def test_saliency_command_writes_the_methods_map(name, mesh_file, tmp_path, capsys):
    path, vertices, faces = mesh_file
    output = tmp_path / f"{name}.val"
    params = [f"--param={key}={value}" for key, value in PARAMS[name].items()]
    assert main(["saliency", str(path), "--method", name, "-o", str(output), *params]) == 0
    assert f"{name}: {len(vertices)} values written" in capsys.readouterr().out
    written = read_val(output, len(vertices))
    expected = make_method(name, **PARAMS[name]).compute(vertices, faces)
    np.testing.assert_allclose(written, expected, atol=1e-6)


@pytest.mark.parametrize("name", ["ss", "lee"])
def test_mesh_methods_refuse_a_bare_point_cloud(name, mesh_file, tmp_path, capsys):
    _, vertices, _ = mesh_file
    cloud = tmp_path / "cloud.xyz"
    np.savetxt(cloud, vertices)
    assert main(["saliency", str(cloud), "--method", name, "-o", str(tmp_path / "x.val")]) == 2
    error = capsys.readouterr().err
    assert "cloud.xyz" in error and "needs a triangle mesh" in error
    assert not (tmp_path / "x.val").exists()


def test_unknown_parameter_exits_2(mesh_file, capsys):
    assert main(["saliency", str(mesh_file[0]), "--method", "pw", "--param", "radius=0.1"]) == 2
    assert "unknown parameter" in capsys.readouterr().err


def test_run_scores_the_three_methods(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PCSAL_CACHE_DIR", str(tmp_path / "cache"))
    argv = ["run", "--models", "creature_1", "--methods", "ss:max_vertices=300,lee,pw",
            "--quiet", "--no-history", "--runs-dir", str(tmp_path / "runs"), "--name", "mesh"]
    assert main(argv) == 0
    results = pd.read_csv(tmp_path / "runs" / "mesh" / "results.csv")
    assert (results["status"] == "ok").all()
    auc = results[results["metric"] == "auc"].groupby("method")["value"].first()
    assert set(auc.index) == {"ss:max_vertices=300", "lee", "pw"}
    # the limbs' tips are what the simulated participants pick: every method beats chance
    # (Lee only just: its peaks are sharper than the participants' spread around a tip)
    assert (auc > 0.52).all()


@pytest.mark.parametrize(("text", "flag"), [("false", False), ("False", False), ("0", False),
                                            ("true", True), ("True", True), ("1", True)])
def test_saliency_param_reads_a_boolean_by_its_constraint(text, flag, mesh_file, tmp_path):
    """``--param suppression=false`` once gave the ``true`` map (the string is truthy)."""
    path, vertices, faces = mesh_file
    output = tmp_path / "lee.val"
    assert main(["saliency", str(path), "--method", "lee", "--param", f"suppression={text}",
                 "-o", str(output)]) == 0
    on, off = (make_method("lee", suppression=value).compute(vertices, faces)
               for value in (True, False))
    assert np.abs(on - off).max() > 0.01  # the switch matters on this mesh (by 0.04)
    np.testing.assert_allclose(read_val(output, len(vertices)), on if flag else off, atol=1e-6)


def test_saliency_param_rejects_a_non_boolean_text(mesh_file, tmp_path, capsys):
    assert main(["saliency", str(mesh_file[0]), "--method", "lee", "--param", "suppression=yes",
                 "-o", str(tmp_path / "x.val")]) == 2
    assert ("method 'lee': parameter 'suppression' must be a boolean (true/false, True/False "
            "or 1/0), got 'yes'") in capsys.readouterr().err
    assert not (tmp_path / "x.val").exists()
