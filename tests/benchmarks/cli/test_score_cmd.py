"""``pcsal score``: the metrics from the command line, and clean errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from benchmarks.cli import main
from datasets.io import write_pid, write_val
from metrics import score

CENTRES = (np.arange(100) + 0.5) / 100
REFERENCE = np.exp(-8 * CENTRES) + 0.01


@pytest.fixture
def files(tmp_path):
    rng = np.random.default_rng(0)
    truth = rng.random(500) ** 4
    saliency = truth + 0.2 * rng.random(500)
    participants = [np.array([3, 7, 7, 120]), np.array([7, 300, 499])]
    write_val(tmp_path / "s.val", saliency)
    write_val(tmp_path / "g.val", truth)
    for k, chosen in enumerate(participants):
        write_pid(tmp_path / f"p{k}.pid", chosen)
    np.save(tmp_path / "hist.npy", REFERENCE)
    np.savetxt(tmp_path / "hist.txt", REFERENCE)
    return tmp_path, participants


def arguments(folder, *extra):
    return [
        "score",
        "--saliency", str(folder / "s.val"),
        "--truth", str(folder / "g.val"),
        "--points", str(folder / "p0.pid"),
        "--points", str(folder / "p1.pid"),
        *extra,
    ]  # fmt: skip


def test_json_output_equals_score(files, capsys):
    folder, participants = files
    assert (
        main(arguments(folder, "--reference", str(folder / "hist.npy"), "--json", "--seed", "2"))
        == 0
    )
    printed = json.loads(capsys.readouterr().out)
    saliency = np.loadtxt(folder / "s.val")
    truth = np.loadtxt(folder / "g.val")
    expected = score(
        saliency, truth, np.concatenate(participants), REFERENCE, participants=participants, seed=2
    )
    assert printed == pytest.approx(expected)


def test_text_reference_and_table_output(files, capsys):
    folder, _ = files
    assert main(arguments(folder, "--reference", str(folder / "hist.txt"), "--json")) == 0
    from_text = json.loads(capsys.readouterr().out)
    assert main(arguments(folder, "--reference", str(folder / "hist.npy"), "--json")) == 0
    assert json.loads(capsys.readouterr().out) == pytest.approx(from_text)
    assert main(arguments(folder)) == 0
    table = capsys.readouterr().out
    assert "no reference: unmatched" in table
    for key in ("auc", "nss_raw", "lcc_abs", "nss_per_participant"):
        assert any(line.split()[0] == key for line in table.splitlines()[1:])


@pytest.mark.filterwarnings("ignore:loadtxt. input contained no data")
def test_bad_files_give_a_clean_error(files, capsys):
    folder, _ = files
    write_pid(folder / "far.pid", np.array([500]))
    write_val(folder / "short.val", np.ones(10))
    (folder / "nan.val").write_text("0.1\nnan\n0.3\n")
    (folder / "empty.pid").write_text("")
    np.save(folder / "negative.npy", -REFERENCE)
    cases = [
        (["--points", str(folder / "far.pid")], "far.pid: vertex index 500 out of range"),
        (
            ["--points", str(folder / "empty.pid")],
            "empty.pid: the participant selected no vertices",
        ),
        (["--reference", str(folder / "missing.npy")], "missing.npy: no such file"),
        (["--reference", str(folder / "negative.npy")], "negative.npy: the histogram has negative"),
    ]
    for extra, message in cases:
        assert main(arguments(folder, *extra)) == 2
        assert message in capsys.readouterr().err
    short = arguments(folder)
    short[short.index("--truth") + 1] = str(folder / "short.val")
    assert main(short) == 2
    assert "short.val: map has 10 values but the model has 500 vertices" in capsys.readouterr().err
    bad = arguments(folder)
    bad[bad.index("--saliency") + 1] = str(folder / "nan.val")
    assert main(bad) == 2
    assert "nan.val" in capsys.readouterr().err


def write_grid_off(path, height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """A flat grid mesh of ``height * width`` vertices, written as OFF."""
    rows, columns = np.divmod(np.arange(height * width), width)
    vertices = np.column_stack([columns, rows ** 1.5, np.zeros(height * width)]).astype(float)
    corner = (np.arange(height - 1)[:, None] * width + np.arange(width - 1)[None, :]).ravel()
    faces = np.concatenate([np.column_stack([corner, corner + 1, corner + width]),
                            np.column_stack([corner + 1, corner + width + 1, corner + width])])
    lines = ["OFF", f"{len(vertices)} {len(faces)} 0"]
    lines += [" ".join(f"{x:.17g}" for x in v) for v in vertices]
    lines += [f"3 {a} {b} {c}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n")
    return vertices, faces


def test_named_metrics_json_keys_and_weighting(files, capsys):
    from metrics import distribution_scores

    folder, participants = files
    mesh = write_grid_off(folder / "grid.off", 20, 25)  # rows unevenly spaced: areas differ
    names = "auc,cc,sim,kld,ig,auc_judd,emd"
    saliency, truth = np.loadtxt(folder / "s.val"), np.loadtxt(folder / "g.val")
    positives = np.concatenate(participants)
    printed = {}
    for weighting in ("area", "uniform"):
        assert main(arguments(folder, "--mesh", str(folder / "grid.off"), "--metrics", names,
                              "--weighting", weighting, "--json")) == 0
        printed[weighting] = json.loads(capsys.readouterr().out)
        assert list(printed[weighting]) == names.split(",")
        expected = distribution_scores(saliency, truth, positives, mesh,
                                       names.split(",")[1:], weighting=weighting)
        assert {k: v for k, v in printed[weighting].items() if k != "auc"} == pytest.approx(
            expected)
        assert printed[weighting]["auc"] == pytest.approx(
            score(saliency, truth, positives, participants=participants)["auc"])
    assert printed["area"]["sim"] != pytest.approx(printed["uniform"]["sim"], abs=1e-4)
    # the protocol's metrics alone need no mesh, and print only their names
    assert main(arguments(folder, "--metrics", "nss,lcc", "--json")) == 0
    assert list(json.loads(capsys.readouterr().out)) == ["nss", "lcc"]


def test_named_metrics_errors(files, capsys):
    folder, _ = files
    write_grid_off(folder / "small.off", 5, 5)
    cases = [
        (["--metrics", "cc,sim"], "--mesh: the distribution metrics (cc, sim) need the shape"),
        (["--metrics", "cc,bogus"], "unknown metric(s) bogus"),
        (["--metrics", "cc", "--mesh", str(folder / "small.off")],
         "small.off: 25 vertices, but"),
    ]
    for extra, message in cases:
        assert main(arguments(folder, *extra)) == 2
        assert message in capsys.readouterr().err
