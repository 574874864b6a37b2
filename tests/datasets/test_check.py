"""``pcsal datasets check``: validation and summary on fixtures of each dataset kind."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.cli import main
from datasets import get_dataset
from datasets.check import check_dataset
from metrics import saliency_from_points
from tests.support.dataset_layouts import N_VERTICES, make_landmarks, make_public_layout, picks_for
from tests.support.dataset_layouts import SCHELLING_MESH as MESH


def _ship_our_maps(top, ids=(1, 2, 21), n_participants=3) -> None:
    """Replace the fixture's maps by the maps built from its participants (scaled meshes)."""
    inner = top / "SchellingData" / "SchellingData"
    for model_id in ids:
        mesh = (MESH.vertices * (1 + model_id / 100), MESH.faces)
        picks = [picks_for(model_id, k) for k in range(n_participants)]
        np.savetxt(inner / "Distributions" / f"{model_id}.val", saliency_from_points(mesh, picks))


def test_schelling_maps_built_from_the_participants_correlate_fully(tmp_path):
    make_public_layout(tmp_path)
    _ship_our_maps(tmp_path)
    report = check_dataset(get_dataset(f"shrec07:{tmp_path}"))
    assert report.ok
    np.testing.assert_allclose(report.per_model["map_r"], 1.0)
    assert report.per_model["participants"].tolist() == [3, 3, 3]
    assert report.per_model["vertices"].tolist() == [N_VERTICES] * 3
    area = MESH.area * (1 + np.array([1, 2, 21]) / 100) ** 2
    np.testing.assert_allclose(report.per_model["area"], area)
    text = report.text()
    assert "Pearson r 1.000..1.000 (median 1.000) over 3 models" in text
    assert "0 of 3 with unit area" in text
    assert text.endswith("check: OK")


def test_other_maps_show_a_lower_correlation_and_unit_area_is_recognised(tmp_path):
    make_public_layout(tmp_path)  # shipped maps unrelated to the participants
    inner = tmp_path / "SchellingData" / "SchellingData"
    for model_id in (1, 2, 21):  # unit-area copies, as in SchellingData
        path = inner / "Meshes" / f"{model_id}.off"
        text = path.read_text().splitlines()
        scale = 1 / np.sqrt(MESH.area)
        vertices = [" ".join(f"{v * scale:.12g}" for v in row) for row in MESH.vertices]
        path.write_text("\n".join([*text[:2], *vertices, *text[2 + N_VERTICES:]]) + "\n")
    report = check_dataset(get_dataset(f"shrec07:{tmp_path}"))
    assert report.ok
    assert (report.per_model["map_r"] < 0.9).all()
    assert "unit area for every model (SchellingData scale)" in report.text()
    skipped = check_dataset(get_dataset(f"shrec07:{tmp_path}"), compare_maps=False)
    assert skipped.per_model["map_r"].isna().all() and "Pearson" not in skipped.text()


def test_errors_are_collected_and_the_command_exits_1(tmp_path, capsys):
    make_public_layout(tmp_path)
    inner = tmp_path / "SchellingData" / "SchellingData"
    np.savetxt(inner / "Distributions" / "2.val", np.zeros(N_VERTICES + 1))
    (tmp_path / "SchellingData" / "RawData" / "21_1.pid").write_text(f"{N_VERTICES}\n")
    with pytest.warns(UserWarning, match="models 21"):  # the union no longer matches
        report = check_dataset(get_dataset(f"shrec07:{tmp_path}"))
    assert not report.ok
    assert report.per_model["id"].tolist() == ["1"]
    assert len(report.errors) == 2
    assert report.errors[0].startswith("model 2: ") and "2.val" in report.errors[0]
    assert report.errors[1].startswith("model 21: ") and "out of range" in report.errors[1]
    with pytest.warns(UserWarning, match="models 21"):
        assert main(["datasets", "check", f"shrec07:{tmp_path}"]) == 1
    out = capsys.readouterr().out
    assert "checked 3 model(s): 1 read and valid, 2 failed" in out
    assert out.rstrip().endswith("check: 2 error(s)")


def test_warnings_are_reported_but_are_not_errors(tmp_path, capsys):
    make_public_layout(tmp_path)
    (tmp_path / "SchellingData" / "Points" / "2.pid").write_text("0\n")
    with pytest.warns(UserWarning):
        assert main(["datasets", "check", f"shrec07:{tmp_path}", "--no-map-check"]) == 0
    assert "warning: the union of the participants' files differs" in capsys.readouterr().out


def test_landmarks_check_and_the_meshes_option(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("PCSAL_DATA_DIR", str(tmp_path / "data-cache"))  # built maps go there
    make_landmarks(tmp_path / "bim", meshes=tmp_path / "psb")
    argv = ["datasets", "check", f"landmarks:{tmp_path / 'bim'}", "--meshes", str(tmp_path / "psb")]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "positives (distinct selected vertices) per model: 1..3 (median 2)" in out
    assert "participants per model" not in out
    assert main([*argv, "--models", "2,9"]) == 2  # unknown id: a usage error
    assert "unknown id(s) 9" in capsys.readouterr().err


@pytest.mark.realdata
def test_dev_landmarks_check(shared_data, tmp_path, monkeypatch):
    monkeypatch.setenv("PCSAL_DATA_DIR", str(tmp_path))
    folder = shared_data / "shrec07-landmarks-dev"
    if not folder.is_dir():
        pytest.skip("shrec07-landmarks-dev absent")
    report = check_dataset(get_dataset(f"landmarks:{folder}"), ["2", "262", "398"])
    assert report.ok
    assert report.per_model["positives"].tolist() == [36, 2, 21]
