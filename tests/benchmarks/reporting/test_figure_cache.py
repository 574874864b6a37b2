"""Report figures are not redrawn when their inputs and code are unchanged."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from benchmarks.reporting import plots
from benchmarks.reporting.figure_cache import reused_when_unchanged

calls: list[str] = []


@reused_when_unchanged
def fake_plot(data: pd.DataFrame, stem: str | Path, title: str = "") -> list[Path]:
    calls.append(title)
    paths = []
    for suffix in (".png", ".svg"):
        path = Path(stem).with_suffix(suffix)
        path.write_text(f"{title}:{data.to_csv()}")
        paths.append(path)
    return paths


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PCSAL_CACHE_DIR", str(tmp_path / "cache"))
    calls.clear()


def test_same_inputs_reuse_the_files_other_inputs_redraw(tmp_path):
    data = pd.DataFrame({"a": [1.0, 2.0]})
    first = fake_plot(data, tmp_path / "fig", title="x")
    assert fake_plot(data, tmp_path / "fig", title="x") == first
    assert calls == ["x"]
    fake_plot(data, tmp_path / "fig", title="y")  # another option
    fake_plot(pd.DataFrame({"a": [1.0, 3.0]}), tmp_path / "fig", title="y")  # other data
    assert calls == ["x", "y", "y"]


def test_a_changed_or_missing_file_is_redrawn(tmp_path):
    data = pd.DataFrame({"a": [1.0]})
    png, svg = fake_plot(data, tmp_path / "fig")
    svg.write_text("edited")
    fake_plot(data, tmp_path / "fig")
    png.unlink()
    fake_plot(data, tmp_path / "fig")
    fake_plot(data, tmp_path / "elsewhere")  # same inputs, no files there yet
    assert len(calls) == 4


def test_report_plot_gives_the_same_bytes_when_reused(tmp_path):
    summary = pd.DataFrame({"nss mean": [0.1, 0.5], "nss se": [0.01, 0.02]}, index=["scs", "rs"])
    drawn = [p.read_bytes() for p in plots.plot_metric_bars(summary, tmp_path / "a",
                                                            metrics=("nss",))]
    reused = plots.plot_metric_bars(summary, tmp_path / "a", metrics=("nss",))
    assert [p.read_bytes() for p in reused] == drawn
    fresh = plots.plot_metric_bars(summary, tmp_path / "b", metrics=("nss",))  # drawn again
    assert [p.read_bytes() for p in fresh] == drawn


def test_reused_files_keeps_the_order_and_redraws_for_another_key(tmp_path):
    from benchmarks.reporting.figure_cache import reused_files

    def draw() -> list[Path]:
        calls.append("draw")
        paths = [tmp_path / "page_2.png", tmp_path / "page_1.png"]
        for path in paths:
            path.write_bytes(path.name.encode())
        return paths

    first = reused_files("k1", tmp_path, draw)
    assert reused_files("k1", tmp_path, draw) == first  # same order, not drawn
    reused_files("k2", tmp_path, draw)
    assert calls == ["draw", "draw"]


def _tiny_run(path: Path, value: float = 0.5):
    from benchmarks.runs.run_folder import LoadedRun

    results = pd.DataFrame({"model_id": ["m1", "m2"], "method": ["scs", "scs"],
                            "metric": ["auc", "auc"], "value": [value, 0.25],
                            "status": ["ok", "ok"]})
    manifest = {"methods": [{"label": "scs"}], "model_ids": ["m1", "m2"],
                "dataset": {"checksum": "c"}, "started": "t0", "finished": "t1"}
    (path / "maps").mkdir(parents=True, exist_ok=True)
    return LoadedRun(path, manifest, results)


def test_a_function_of_a_run_is_computed_once_for_the_same_content(tmp_path):
    from benchmarks.reporting.figure_cache import reused_for_run

    @reused_for_run()
    def mean_score(run, metric: str) -> pd.DataFrame:
        calls.append(metric)
        return run.results.groupby("method")[["value"]].mean()

    run = _tiny_run(tmp_path)
    first = mean_score(run, "auc")
    run.manifest.update(started="t2", finished="t3")  # a resumed run: other times only
    again = mean_score(run, "auc")
    pd.testing.assert_frame_equal(again, first)
    assert again is not first and calls == ["auc"]
    mean_score(run, "nss")  # other arguments
    assert mean_score(_tiny_run(tmp_path, value=0.75), "auc")["value"].iloc[0] == 0.5
    run.manifest["model_ids"] = ["m2", "m1"]  # what a report reads of the manifest
    mean_score(run, "auc")
    assert calls == ["auc", "nss", "auc", "auc"]


def test_a_function_of_the_stored_maps_is_recomputed_when_they_change(tmp_path):
    from benchmarks.reporting.figure_cache import reused_for_run

    @reused_for_run(maps=True)
    def stored(run) -> list[str]:
        calls.append("read")
        return sorted(p.name for p in (run.path / "maps").iterdir())

    run = _tiny_run(tmp_path)
    (tmp_path / "maps" / "m1.npz").write_bytes(b"a")
    assert stored(run) == stored(run) == ["m1.npz"]
    (tmp_path / "maps" / "m1.npz").write_bytes(b"b")
    stored(run)
    assert calls == ["read", "read"]


def test_an_unreadable_record_is_recomputed(tmp_path):
    from benchmarks.reporting.figure_cache import reused_value
    from datasets.io.storage import cache_home

    assert reused_value("k", lambda: calls.append("x") or 1) == 1
    (cache_home() / "values" / "k.pickle").write_bytes(b"not a pickle")
    assert reused_value("k", lambda: calls.append("y") or 2) == 2
    assert reused_value("k", lambda: calls.append("z") or 3) == 2
    assert calls == ["x", "y"]
