"""Table 1, summaries, sweep grids, Markdown/CSV output and the figures."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.stats import ranksums

from benchmarks.reporting import plots
from benchmarks.reporting.report import write_report
from benchmarks.reporting.tables import (
    map_agreement,
    markdown_table,
    standard_error,
    summary_table,
    sweep_scores,
    sweep_table,
    table1,
    write_table,
)
from benchmarks.runs.cache import MapCache
from benchmarks.runs.run_folder import load_run, model_file_stem
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import parse_spec_list
from tests.support.benchmark_fixtures import TinyDataset, instrumented_methods  # noqa: F401

pytestmark = pytest.mark.usefixtures("instrumented_methods")


@pytest.fixture
def tiny_run(tmp_path):
    specs = parse_spec_list("height,height:power=4,rs")
    run_benchmark(TinyDataset(n=6), specs, tmp_path / "run", cache=MapCache(tmp_path / "c"),
                  progress=False)
    return load_run(tmp_path / "run")


@pytest.fixture
def sweep_run(tmp_path):
    specs = parse_spec_list("height:power=1,offset=1,height:power=1,offset=2,"
                            "height:power=3,offset=1,height:power=3,offset=2")
    run_benchmark(TinyDataset(n=4), specs, tmp_path / "sweep", cache=MapCache(tmp_path / "c"),
                  progress=False)
    return load_run(tmp_path / "sweep")


def test_standard_error():
    assert standard_error(np.array([1.0, 3.0])) == pytest.approx(1.0)
    assert np.isnan(standard_error(np.array([1.0])))


def test_table1_cells_match_an_independent_computation(tiny_run, monkeypatch):
    # make "height" the paper's method of this run
    monkeypatch.setattr("benchmarks.reporting.tables.PAPER_METHOD", "height")
    table = table1(tiny_run, "auc")
    scores = tiny_run.scores("auc")
    assert list(table.stats.index) == ["alpha", "beta", "Average"]
    assert table.paper_method == "height"
    for class_name in ("alpha", "beta"):
        rows = scores[scores["class"] == class_name]
        for method in ("height", "height:power=4", "rs"):
            values = rows.loc[rows["method"] == method, "value"].to_numpy()
            assert table.stats.loc[class_name, (method, "mean")] == pytest.approx(values.mean())
            assert table.stats.loc[class_name, (method, "se")] == pytest.approx(
                values.std(ddof=1) / np.sqrt(len(values)))
    everything = scores.groupby("method")["value"]
    paper = scores.loc[scores["method"] == "height", "value"]
    random = scores.loc[scores["method"] == "rs", "value"]
    assert table.stats.loc["Average", ("rs", "mean")] == pytest.approx(everything.mean()["rs"])
    assert table.stats.loc["Average", ("rs", "p")] == pytest.approx(
        ranksums(random, paper).pvalue)
    assert np.isnan(table.stats.loc["Average", ("height", "p")])
    text = table.formatted(3)
    cell = text.loc["Average", "rs"]
    expected = f"{random.mean():.3f} ± {standard_error(random.to_numpy()):.3f}"
    assert cell.startswith(expected)
    assert cell.endswith("*") == (ranksums(random, paper).pvalue < 0.05)
    # the tiny dataset's classes are not SHREC's: no published columns
    assert table.published is None
    assert any("omitted" in note for note in table.notes())


def test_table1_shows_published_columns_for_shrec_classes(tiny_run):
    tiny_run.results["class"] = tiny_run.results["class"].map({"alpha": "fish", "beta": "cup"})
    tiny_run.manifest["dataset"]["classes"] = ["fish", "cup"]
    table = table1(tiny_run, "auc")
    assert list(table.stats.index) == ["cup", "fish", "Average"]  # the paper's order
    assert table.published.loc["fish", "Ours (seed Table 1)"] == pytest.approx(0.66)
    assert table.published.loc["Average", "SS (seed Table 1)"] == pytest.approx(0.57)
    assert "Ours (seed Table 1)" in table.formatted().columns
    assert table.paper_method is None  # no scs in this run: no markers
    assert not table.formatted()["rs"].str.endswith("*").any()
    assert table1(tiny_run, "auc", published=False).published is None


def test_table1_without_scores_is_an_error(tiny_run):
    with pytest.raises(ValueError, match="no successful 'nosuch' scores"):
        table1(tiny_run, "nosuch")


def test_summary_table(tiny_run):
    summary = summary_table(tiny_run)
    scores = tiny_run.scores("nss")
    assert list(summary.index) == ["height", "height:power=4", "rs"]
    assert summary.loc["rs", "nss mean"] == pytest.approx(
        scores.loc[scores["method"] == "rs", "value"].mean())
    assert (summary["models"] == 6).all() and (summary["failures"] == 0).all()


def test_sweep_grid(sweep_run):
    grid = sweep_table(sweep_run, "auc", row="power", column="offset")
    assert grid.shape == (2, 2)
    scores = sweep_run.scores("auc")
    value = scores.loc[scores["method"] == "height:offset=2,power=3", "value"].mean()
    assert grid.loc[3, 2] == pytest.approx(value)
    stats = sweep_scores(sweep_run, "auc", row="power", column="offset")
    assert (stats["n"] == 4).all()
    with pytest.raises(ValueError, match="not a sweep run"):
        sweep_table(sweep_run, "auc", row="lam", column="fusion")


def test_markdown_and_csv_outputs(tmp_path):
    table = pd.DataFrame({"a": [0.5, np.nan], "b": ["x|y", "z"]}, index=pd.Index(["r1", "r2"],
                                                                                 name="row"))
    text = markdown_table(table)
    assert text.splitlines()[0] == "| row | a | b |"
    assert "| r1 | 0.500 | x\\|y |" in text and "| r2 |  | z |" in text
    md, csv = write_table(table, tmp_path / "t", title="T", notes=["note"])
    assert md.read_text().startswith("# T\n") and "* note" in md.read_text()
    assert pd.read_csv(csv, index_col=0).loc["r1", "a"] == 0.5


def test_figures_are_written_as_png_and_svg(tiny_run, sweep_run, tmp_path):
    summary = summary_table(tiny_run)
    outputs = plots.plot_metric_bars(summary, tmp_path / "bars")
    outputs += plots.plot_auc_per_class(table1(tiny_run), tmp_path / "classes")
    stats = sweep_scores(sweep_run, "auc", row="power", column="offset")
    outputs += plots.plot_sweep(stats, tmp_path / "sweep", row="power", column="offset")
    outputs += plots.plot_fusion({"auc": stats}, tmp_path / "fusion", at=3, row="power",
                                 column="offset")
    assert [p.suffix for p in outputs] == [".png", ".svg"] * 4
    for path in outputs:
        assert path.stat().st_size > 1000
        if path.suffix == ".png":
            assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        else:
            assert "<svg" in path.read_text()


def test_report_index_links_tables_and_embeds_figures(tiny_run):
    index = write_report(tiny_run)
    text = index.read_text()
    for link in ("table1.md", "summary.csv", "figures/nss_lcc.png", "figures/auc_per_class.png"):
        assert link in text
        assert (index.parent / link).stat().st_size > 0
    assert "## Table 1" in text and "`rs`" in text
    # the run is not on SHREC: the published numbers are shown apart, labelled
    assert "## Published reference (SHREC 2007, not this run's data)" in text
    published = pd.read_csv(index.parent / "published_auc.csv", index_col=0)
    assert published.loc["Average", "Ours (seed Table 1)"] == pytest.approx(0.61)


def test_history_plot_and_its_errors(tmp_path):
    history = pd.DataFrame({
        "date": ["d1", "d1", "d2", "d2"], "version": "0.1.0", "commit": "abc1234",
        "run": ["r1", "r1", "r2", "r2"], "dataset": "synthetic", "checksum": "x",
        "method": ["scs", "rs", "scs", "rs"], "models": 24,
        "auc": [0.6, 0.5, 0.61, 0.5], "nss": 0.0, "lcc": 0.0,
    })
    paths = plots.plot_history(history, tmp_path / "history")
    assert all(p.stat().st_size > 1000 for p in paths)
    with pytest.raises(ValueError, match="no run of dataset 'shrec07'"):
        plots.plot_history(history, tmp_path / "h", dataset="shrec07")
    with pytest.raises(ValueError, match="no runs recorded"):
        plots.plot_history(history.iloc[:0], tmp_path / "h")


def test_map_agreement_is_the_median_per_model_correlation(tiny_run):
    table = map_agreement(tiny_run)
    assert list(table.index) == ["height", "height:power=4", "rs"]
    np.testing.assert_allclose(np.diag(table.to_numpy()), 1.0)
    np.testing.assert_allclose(table.to_numpy(), table.to_numpy().T)
    expected = np.median([
        np.corrcoef(tiny_run.vertex_map(i, "height"), tiny_run.vertex_map(i, "rs"))[0, 1]
        for i in tiny_run.model_ids
    ])
    assert table.loc["height", "rs"] == pytest.approx(expected, abs=1e-12)
    # a monotone transform of the same map agrees more than a random map does
    assert table.loc["height", "height:power=4"] > abs(table.loc["height", "rs"])


def test_map_agreement_is_reused_until_a_map_changes(tiny_run, tmp_path, monkeypatch):
    import importlib

    lcc_module = importlib.import_module("metrics.lcc")  # ``metrics.lcc`` is also a function
    monkeypatch.setenv("PCSAL_CACHE_DIR", str(tmp_path / "records"))
    first = map_agreement(tiny_run)
    assert list((tmp_path / "records" / "tables").glob("*.json"))
    calls = []
    original = lcc_module.pairwise_lcc
    monkeypatch.setattr(lcc_module, "pairwise_lcc",
                        lambda maps: calls.append(1) or original(maps))
    again = map_agreement(tiny_run)
    assert calls == []  # nothing recomputed
    pd.testing.assert_frame_equal(again, first)  # exactly the same floats and labels
    for model in tiny_run.model_ids:  # now rs is height's map
        maps = tiny_run.vertex_maps(model)
        maps["rs"] = maps["height"]
        np.savez_compressed(tiny_run.path / "maps" / f"{model_file_stem(model)}.npz",
                            **{label: m.astype(np.float32) for label, m in maps.items()})
    changed = map_agreement(tiny_run)
    assert calls  # recomputed from the new maps
    assert changed.loc["height", "rs"] == pytest.approx(1.0) != first.loc["height", "rs"]


def test_figures_are_byte_identical_on_a_rerun(tiny_run, tmp_path):
    summary = summary_table(tiny_run)
    first = plots.plot_metric_bars(summary, tmp_path / "a" / "bars")
    second = plots.plot_metric_bars(summary, tmp_path / "b" / "bars")
    for one, two in zip(first, second, strict=True):
        assert one.read_bytes() == two.read_bytes(), one.name


def test_report_and_tables_of_the_distribution_metrics(tmp_path):
    specs = parse_spec_list("height,rs")
    run_benchmark(TinyDataset(n=4), specs, tmp_path / "dist", cache=MapCache(tmp_path / "c"),
                  progress=False, metric_names=("auc", "nss", "lcc", "cc", "kld", "auc_judd"))
    run = load_run(tmp_path / "dist")
    summary = summary_table(run)
    for metric in ("auc", "cc", "kld", "auc_judd"):
        assert f"{metric} mean" in summary.columns
    assert "sim mean" not in summary.columns  # not scored, not shown
    kld = run.scores("kld")
    assert summary.loc["rs", "kld mean"] == pytest.approx(
        kld.loc[kld["method"] == "rs", "value"].mean())
    table = table1(run, "kld")
    assert table.published is None and "nothing was published for kld" in table.published_note
    assert "(lower is better)" in table.notes()[0]
    index = write_report(run)
    text = index.read_text()
    assert "## Distribution metrics (MIT/Tübingen benchmark; protocol mit)" in text
    assert "vertices weighted by their area" in text
    for link in ("figures/distribution.png", "table1_cc.md", "table1_kld.csv",
                 "table1_auc_judd.md", "table1.md"):
        assert link in text
        assert (index.parent / link).stat().st_size > 0
    flat = pd.read_csv(index.parent / "table1_cc.csv", index_col=0)
    cc = run.scores("cc")
    assert flat.loc["Average", "height mean"] == pytest.approx(
        cc.loc[cc["method"] == "height", "value"].mean())


def test_a_protocol_run_has_no_distribution_section(tiny_run):
    text = write_report(tiny_run).read_text()
    assert "Distribution metrics" not in text and "table1_cc" not in text
    assert list(summary_table(tiny_run).columns[:6]) == [
        "auc mean", "auc se", "nss mean", "nss se", "lcc mean", "lcc se"]
