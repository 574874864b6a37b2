"""The CS-vs-published benchmark script on a tiny fake data folder."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from benchmarks.studies import cs_vs_published as script
from datasets.io import write_val
from tests.support.shapes import spiky_mesh


def test_parse_ids():
    assert script.parse_ids("1..3, 7,10..10") == [1, 2, 3, 7, 10]
    with pytest.raises(ValueError, match="'x'"):
        script.parse_ids("1,x")


def test_pearson():
    a = np.array([1.0, 2.0, 3.0, 4.0])
    assert script.pearson(a, 2 * a + 1) == pytest.approx(1.0)
    assert script.pearson(a, -a) == pytest.approx(-1.0)
    assert script.pearson(a, np.ones(4)) == 0.0


def fake_data(root, ids):
    vertices, faces, height = spiky_mesh(subdivisions=3)
    meshes = root / "shrec07-psb" / "Meshes"
    maps = root / "tasse2016" / "CS" / "Saliency"
    meshes.mkdir(parents=True)
    maps.mkdir(parents=True)
    for model_id in ids:
        lines = ["OFF", f"{len(vertices)} {len(faces)} 0"]
        lines += [" ".join(f"{c:.9g}" for c in v) for v in vertices * model_id]
        lines += [f"3 {a} {b} {c}" for a, b, c in faces]
        (meshes / f"{model_id}.off").write_text("\n".join(lines) + "\n")
        write_val(maps / f"{model_id}.val", height / height.max())
    return root


def test_main_writes_the_tables_and_resumes(tmp_path, capsys):
    data = fake_data(tmp_path / "data", [1, 21])
    out = tmp_path / "out"
    assert script.main(["--data", str(data), "--out", str(out), "--configs", "ps,rs"]) == 0
    per_model = pd.read_csv(out / "per_model.csv")
    assert sorted(per_model["model_id"].unique()) == [1, 21]
    assert set(per_model["class"]) == {"human", "cup"}
    # the spike heights are a map that PS, not RS, resembles
    wide = per_model.pivot(index="model_id", columns="config", values="pearson")
    assert (wide["ps"] > wide["rs"] + 0.3).all()
    summary = pd.read_csv(out / "summary.csv")
    assert set(summary["class"]) == {"human", "cup", "all"}
    sanity = pd.read_csv(out / "sanity.csv")
    assert sanity.loc[sanity["config"] == "ps", "share_above_rs"].item() == 1.0
    assert (out / "summary.md").read_text().startswith("# Our maps against the published CS")
    assert '<table class="sortable">' in (out / "summary.html").read_text()
    # a rerun with one more configuration computes only the missing rows
    capsys.readouterr()
    assert script.main(["--data", str(data), "--out", str(out), "--configs", "ps,rs,cs"]) == 0
    again = pd.read_csv(out / "per_model.csv")
    assert len(again) == 6
    pd.testing.assert_frame_equal(
        again[again["config"] != "cs"].reset_index(drop=True), per_model.reset_index(drop=True)
    )


def test_main_reports_bad_arguments(tmp_path, capsys):
    assert script.main(["--data", str(tmp_path / "nowhere")]) == 2
    assert "no meshes with published CS maps" in capsys.readouterr().err
    data = fake_data(tmp_path / "data", [1])
    assert script.main(["--data", str(data), "--configs", "bogus"]) == 2
    assert "unknown ['bogus']" in capsys.readouterr().err
    assert script.main(["--data", str(data), "--ids", "1..x"]) == 2
    assert "--ids" in capsys.readouterr().err
