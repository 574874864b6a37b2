"""``pcsal run / table1 / plot / sweep / reproduce`` end to end on a few synthetic models."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from benchmarks.cli import main
from benchmarks.reporting.history import read_history
from benchmarks.reporting.report import has_qualitative
from tests.support.benchmark_fixtures import instrumented_methods  # noqa: F401

MODELS = "spiky_sphere_1,blob_2"
ONE_MODEL = "spindle_1"


@pytest.fixture
def cli_dirs(tmp_path, monkeypatch):
    monkeypatch.setenv("PCSAL_CACHE_DIR", str(tmp_path / "cache"))
    return ["--runs-dir", str(tmp_path / "runs")]


def test_run_table1_plot_and_history(tmp_path, cli_dirs, capsys):
    history = tmp_path / "history.csv"
    argv = ["run", "--models", MODELS, "--methods", "rs,hs", "--quiet", "--history", str(history),
            *cli_dirs]
    assert main([*argv, "--name", "small", "--report"]) == 0
    out = capsys.readouterr().out
    assert "run small: 2 models, 2 methods" in out
    run_dir = tmp_path / "runs" / "small"
    results = pd.read_csv(run_dir / "results.csv")
    assert set(results["method"]) == {"rs", "hs"}
    assert (results["status"] == "ok").all()
    assert {"auc", "nss", "lcc"} <= set(results["metric"])
    for name in ("index.md", "table1.md", "table1.csv", "figures/nss_lcc.svg"):
        assert (run_dir / "report" / name).stat().st_size > 0
    lines = read_history(history)
    assert list(lines["method"]) == ["rs", "hs"] and (lines["run"] == "small").all()
    # table1 prints and writes; a second run appends to the history
    assert main(["table1", "small", *cli_dirs]) == 0
    assert "Average" in capsys.readouterr().out
    assert main([*argv, "--name", "small2"]) == 0
    assert len(read_history(history)) == 4
    assert main(["plot", "--history", "--history-file", str(history)]) == 0
    assert (tmp_path / "history.png").stat().st_size > 0


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "--methods", "nosuch"], "unknown method 'nosuch'"),
        (["run", "--methods", "rs:bogus=1"], "unknown parameter"),
        (["run", "--dataset", "nosuch", "--methods", "rs"], "nosuch"),
        (["run", "--methods", "file:X=/nonexistent/folder"], "is not a folder"),
        (["reproduce", "--data", "/nonexistent/folder"], "no such folder"),
        (["table1", "nosuch"], "no such run"),
        (["plot"], "give a RUN"),
    ],
)
def test_bad_input_exits_2_with_a_clear_message(argv, message, cli_dirs, capsys):
    assert main([*argv, *cli_dirs] if argv[0] != "plot" else argv) == 2
    assert message in capsys.readouterr().err


def test_file_method_missing_maps_exits_2(tmp_path, cli_dirs, capsys):
    maps = tmp_path / "maps"
    maps.mkdir()
    (maps / "blob_2.val").write_text("0.5\n")
    argv = ["run", "--models", MODELS, "--methods", f"file:M={maps}", "--quiet", "--no-history",
            *cli_dirs]
    assert main(argv) == 2
    assert "no .val map for 1 of 2 models: spiky_sphere_1" in capsys.readouterr().err


def test_sweep_writes_the_grid_tables_and_figures(tmp_path, cli_dirs, capsys):
    argv = ["sweep", "--models", ONE_MODEL, "--lam", "0.2,0.9", "--fusion", "product,sum",
            "--name", "grid", "--quiet", "--no-history", *cli_dirs]
    assert main(argv) == 0
    report = tmp_path / "runs" / "grid" / "report"
    grid = pd.read_csv(report / "sweep_auc.csv", index_col=0)
    assert list(grid.index) == [0.2, 0.9] and list(grid.columns) == ["product", "sum"]
    results = pd.read_csv(tmp_path / "runs" / "grid" / "results.csv")
    auc = results[results["metric"] == "auc"]
    expected = auc.loc[auc["method"] == "scs:fusion=sum,lam=0.2", "value"].mean()
    assert grid.loc[0.2, "sum"] == pytest.approx(expected)
    for name in ("sweep_auc.png", "sweep_lcc.svg", "fusion.png"):
        assert (report / "figures" / name).stat().st_size > 0
    assert "λ and fusion sweep" in (report / "index.md").read_text()
    assert main(["sweep", "--lam", "x", *cli_dirs]) == 2
    assert "parameter 'lam' must be a number in [0, inf), got 'x'" in capsys.readouterr().err


def test_sweep_over_any_parameter_grid(tmp_path, cli_dirs, capsys):
    argv = ["sweep", "--models", ONE_MODEL, "--param", "atom_norm=none,l2",
            "--param", "k_min=8,12", "--lam", "0.5", "--params", "radius=0.05",
            "--name", "readings", "--quiet", "--no-history", *cli_dirs]
    assert main(argv) == 0
    results = pd.read_csv(tmp_path / "runs" / "readings" / "results.csv")
    # the cartesian product: 2 x 2 x 1 settings, each with the fixed parameter
    assert sorted(results["method"].unique()) == sorted(
        f"scs:atom_norm={a},k_min={k},lam=0.5,radius=0.05"
        for a in ("l2", "none") for k in (12, 8))
    assert "scs:atom_norm=l2,k_min=12,lam=0.5,radius=0.05" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--param", "lam"], "expected NAME=V1,V2"),
        (["--param", "lam="], "--param lam: no value given"),
        (["--param", "k_min=8", "--param", "k_min=9"], "'k_min' is given twice"),
        (["--param", "lam=0.1", "--lam", "0.2"], "--lam and --param lam"),
        (["--param", "bogus=1"], "unknown parameter"),
    ],
)
def test_sweep_grid_errors(argv, message, cli_dirs, capsys):
    assert main(["sweep", "--models", ONE_MODEL, "--quiet", "--no-history", *argv,
                 *cli_dirs]) == 2
    assert message in capsys.readouterr().err


def test_reproduce_on_one_model(tmp_path, cli_dirs, capsys, monkeypatch):
    from datasets.model import Dataset

    checksums = []
    original = Dataset.checksum
    monkeypatch.setattr(Dataset, "checksum",
                        lambda self: checksums.append(self.name) or original(self))
    argv = ["reproduce", "--models", ONE_MODEL, "--methods", "scs,rs,hs", "--quiet",
            "--no-history", *cli_dirs]
    assert main(argv) == 0
    assert len(checksums) == 1  # one dataset for the main run and the sweep, checked once
    index = tmp_path / "runs" / "reproduce" / "report" / "index.md"
    text = index.read_text()
    assert "## Table 1" in text and "`hs`" in text
    assert "reproduce-sweep/report/index.md" in text
    if has_qualitative():  # the rendering engineer's grids, embedded in the index
        assert "![qualitative](figures/qualitative.png)" in text
        assert (index.parent / "figures" / "qualitative.png").stat().st_size > 0
    sweep = pd.read_csv(tmp_path / "runs" / "reproduce-sweep" / "results.csv")
    assert sweep["method"].nunique() == 30  # 6 λ x 5 fusion operators


@pytest.mark.usefixtures("instrumented_methods")
def test_failures_are_listed_and_exit_1(cli_dirs, capsys):
    argv = ["run", "--models", MODELS, "--methods", "broken,rs", "--quiet", "--no-history",
            *cli_dirs]
    assert main(argv) == 1
    out = capsys.readouterr().out
    assert "2 failure(s)" in out
    assert "model blob_2 / broken: RuntimeError: deliberate failure" in out


def test_reproduce_method_list():
    from benchmarks.cli.run_cmd import reproduce_methods
    from saliency import available_methods
    from tests.support.benchmark_fixtures import TinyDataset

    labels = [s.label for s in reproduce_methods(TinyDataset(n=2))]
    assert labels[:4] == ["scs", "rs", "hs", "gold"]
    # every method but the learned recipe, which only --cv or --train can fit
    assert sorted(labels) == sorted([*(set(available_methods()) - {"learned"}), "hs", "gold"])
    no_people = [s.label for s in reproduce_methods(TinyDataset(n=2, with_participants=False))]
    assert "hs" not in no_people and "gold" not in no_people and no_people[:2] == ["scs", "rs"]


def test_report_names_the_data_by_a_root_the_reader_can_set(tmp_path, cli_dirs, monkeypatch):
    from tests.support.shapes import spiky_mesh

    shared = tmp_path / "machine" / "unpacked"
    (shared / "shapes").mkdir(parents=True)
    vertices, faces = spiky_mesh()[:2]
    lines = [f"OFF\n{len(vertices)} {len(faces)} 0"]
    lines += [" ".join(f"{c:.6f}" for c in v) for v in vertices]
    lines += [f"3 {a} {b} {c}" for a, b, c in faces]
    (shared / "shapes" / "spiky.off").write_text("\n".join(lines) + "\n")
    monkeypatch.setenv("PCSAL_SHARED_DATA", str(shared))
    argv = ["run", "--dataset", f"files:{shared}/shapes", "--methods", "rs", "--quiet",
            "--no-history", "--name", "portable", "--report", *cli_dirs]
    assert main(argv) == 0
    index = (tmp_path / "runs" / "portable" / "report" / "index.md").read_text()
    assert "files:$PCSAL_SHARED_DATA/shapes" in index
    assert str(tmp_path) not in index


def _lee_maps(run_dir) -> tuple[dict, np.ndarray, np.ndarray]:
    """The stored maps of ``run_dir`` on ONE_MODEL, and Lee's map with and without suppression."""
    from benchmarks.runs.run_folder import load_run
    from datasets import get_dataset
    from saliency.peers import LeeSaliency

    model = get_dataset("synthetic").load(ONE_MODEL)
    on, off = (LeeSaliency(suppression=flag).compute(model.points, model.point_faces)
               for flag in (True, False))
    assert np.abs(on - off).max() > 0.005  # the switch matters on this model (by 0.013)
    return load_run(run_dir).vertex_maps(ONE_MODEL), on, off


@pytest.mark.parametrize(("command", "option", "good", "bad"), [
    (["run"], "--methods", "lee:suppression=0,lee:suppression=True", "lee:suppression=yes"),
    (["sweep", "--method", "lee"], "--param", "suppression=true,0", "suppression=false,yes"),
], ids=["run", "sweep"])
def test_a_boolean_parameter_is_read_by_its_constraint(tmp_path, cli_dirs, capsys, command,
                                                       option, good, bad):
    """``run --methods lee:suppression=0`` and ``sweep --param suppression=true,0``: ``0`` is
    ``False``, labelled as such, the maps are Lee's; ``yes`` is an error."""
    argv = [*command, "--models", ONE_MODEL, "--quiet", "--no-history", *cli_dirs]
    assert main([*argv, option, good, "--name", "switch"]) == 0
    maps, on, off = _lee_maps(tmp_path / "runs" / "switch")
    assert set(maps) == {"lee:suppression=false", "lee:suppression=true"}
    assert np.allclose(maps["lee:suppression=false"], off, atol=1e-6)
    assert np.allclose(maps["lee:suppression=true"], on, atol=1e-6)
    assert main([*argv, option, bad, "--name", "bad"]) == 2
    assert ("method 'lee': parameter 'suppression' must be a boolean"
            in capsys.readouterr().err)


def test_reports_written_side_by_side_are_the_ones_written_in_turn(tmp_path, cli_dirs):
    from benchmarks.cli.run_cmd import write_reports
    from benchmarks.runs.run_folder import load_run

    for name in ("a", "b"):
        argv = ["run", "--models", MODELS, "--methods", "rs,uniform", "--quiet", "--no-history",
                "--name", name, *cli_dirs]
        assert main(argv) == 0
    runs = [load_run(tmp_path / "runs" / name) for name in ("a", "b")]
    reports = [(runs[0], {}), (runs[1], {"links": [("a", tmp_path / "runs/a/report/index.md")]})]

    def written(folder: str) -> dict[str, bytes]:
        files = sorted((tmp_path / "runs" / folder / "report").rglob("*"))
        return {p.name: p.read_bytes() for p in files if p.is_file()}

    in_turn = write_reports(reports, workers=1)
    first = {name: written(name) for name in ("a", "b")}
    for name in ("a", "b"):  # drawn again, not reused from the figure records
        for path in (tmp_path / "runs" / name / "report").rglob("*.*"):
            path.unlink()
    assert write_reports(reports, workers=2) == in_turn
    assert {name: written(name) for name in ("a", "b")} == first
    assert "runs/a/report/index.md" not in first["a"]["index.md"].decode()
    assert "../../a/report/index.md" in first["b"]["index.md"].decode()


@pytest.fixture
def clone(tmp_path, monkeypatch):
    """A copy of the repository's tracked history as a fresh clone has it, the working
    directory there, and the user's data directory apart."""
    from tests.support.paths import REPO

    tracked = tmp_path / "clone" / "reports" / "history.csv"
    tracked.parent.mkdir(parents=True)
    tracked.write_bytes((REPO / "reports" / "history.csv").read_bytes())
    monkeypatch.chdir(tmp_path / "clone")
    monkeypatch.setenv("PCSAL_DATA_DIR", str(tmp_path / "data"))
    monkeypatch.setenv("PCSAL_CACHE_DIR", str(tmp_path / "cache"))
    return tracked


@pytest.mark.parametrize("command", [
    ["run", "--models", MODELS, "--methods", "rs"],
    ["reproduce", "--models", ONE_MODEL, "--methods", "rs", "--no-sweep", "--no-qualitative",
     "--jobs", "1"],
], ids=["run", "reproduce"])
def test_a_first_run_leaves_the_clone_clean_and_history_goes_to_the_data_directory(
        clone, tmp_path, command):
    before = clone.read_bytes()
    assert main([*command, "--quiet", "--name", "first"]) == 0
    assert clone.read_bytes() == before
    own = read_history(tmp_path / "data" / "history.csv")
    assert list(own["method"]) == ["rs"] and list(own["run"]) == ["first"]
    assert main(["plot", "--history", "--out", str(tmp_path / "plot")]) == 0  # the user's own
    assert (tmp_path / "plot.png").stat().st_size > 0


def test_history_option_appends_to_the_committed_history_or_a_path(clone, tmp_path):
    before = clone.read_bytes()
    committed = len(read_history(clone))
    argv = ["run", "--models", MODELS, "--methods", "rs", "--quiet"]
    assert main([*argv, "--name", "asked", "--history"]) == 0
    text = clone.read_bytes()
    assert text.startswith(before) and len(read_history(clone)) == committed + 1
    assert read_history(clone).iloc[-1]["run"] == "asked"
    assert main([*argv, "--name", "elsewhere", "--history", str(tmp_path / "mine.csv")]) == 0
    assert clone.read_bytes() == text
    assert list(read_history(tmp_path / "mine.csv")["run"]) == ["elsewhere"]
    assert not (tmp_path / "data" / "history.csv").exists()  # asked for: not the user's too
