"""Figures from a run, saved as PNG and SVG.

* :func:`plot_metric_bars`: any metrics per method with standard-error bars
  (NSS and LCC: the paper's Fig. 10);
* :func:`plot_auc_per_class`: Table 1 (of any metric) as grouped bars;
* :func:`plot_sweep`: λ-vs-score curves, one per fusion operator;
* :func:`plot_fusion`: the fusion operators side by side at one λ;
* :func:`plot_history`: headline scores over versions.

The report's plots are skipped when their files are already current
(:mod:`benchmarks.reporting.figure_cache`).

Colours are the Okabe–Ito palette (distinguishable with the common
colour-vision deficiencies); lines also differ by marker.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # before pyplot is imported, by whichever module imports it first
import numpy as np
import pandas as pd

from benchmarks.figures.files import save_figure
from benchmarks.reporting.figure_cache import reused_when_unchanged
from benchmarks.reporting.tables import Table1

OKABE_ITO = (
    "#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#D55E00", "#F0E442", "#000000",
)
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
METRIC_NAMES = {"auc": "AUC", "nss": "NSS", "lcc": "LCC", "cc": "CC", "sim": "SIM",
                "kld": "KLD (lower is better)", "ig": "IG (bits/fixation)",
                "auc_judd": "AUC-Judd", "emd": "EMD (lower is better)"}
"""Axis and panel titles; any other metric key is shown as it is."""
ROC_METRICS = ("auc", "auc_judd")
"""Metrics on [0, 1] with chance at 0.5 (bars start near their lowest value)."""
MAX_HISTORY_METHODS = len(OKABE_ITO)
MAX_PANELS_PER_ROW = 3  # plot_metric_bars wraps more metrics onto further rows
PLOT_FILES = {"formats": ("png", "svg"), "dpi": 150, "tight": True}
"""How every plot is saved (:func:`~benchmarks.figures.files.save_figure` options)."""


def subplots(*args, **kwargs):
    """``matplotlib.pyplot.subplots``, with pyplot imported on first use **[choice]**: it
    costs about half a second, which a report whose figures are all current
    (:mod:`benchmarks.reporting.figure_cache`) does not pay."""
    import matplotlib.pyplot as plt

    return plt.subplots(*args, **kwargs)


def colour(i: int) -> str:
    return OKABE_ITO[i % len(OKABE_ITO)]


@reused_when_unchanged
def plot_metric_bars(summary: pd.DataFrame, stem: str | Path,
                     metrics: tuple[str, ...] = ("nss", "lcc"), title: str = "") -> list[Path]:
    """Bars of each metric's mean per method with ± standard-error bars (Fig. 10).

    Parameters
    ----------
    summary : DataFrame
        :func:`benchmarks.reporting.tables.summary_table` (columns ``<metric> mean/se``).
    """
    methods = list(summary.index)
    columns = min(len(metrics), MAX_PANELS_PER_ROW)
    rows = -(-len(metrics) // columns)
    figure, axes = subplots(rows, columns, figsize=(max(4, 1 + 0.7 * len(methods))
                                                        * columns, 3.6 * rows), squeeze=False)
    for ax in axes.ravel()[len(metrics):]:
        ax.set_visible(False)
    for ax, metric in zip(axes.ravel(), metrics, strict=False):
        means = summary[f"{metric} mean"].to_numpy(dtype=float)
        errors = np.nan_to_num(summary[f"{metric} se"].to_numpy(dtype=float))
        ax.bar(range(len(methods)), means, yerr=errors, capsize=4,
               color=[colour(i) for i in range(len(methods))], edgecolor="black", linewidth=0.5)
        ax.set_xticks(range(len(methods)), methods, rotation=30, ha="right")
        ax.set_ylabel(METRIC_NAMES.get(metric, metric))
        ax.axhline(0, color="black", linewidth=0.6)
        ax.set_title(METRIC_NAMES.get(metric, metric))
        ax.grid(axis="y", alpha=0.3)
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    return save_figure(figure, stem, **PLOT_FILES)


@reused_when_unchanged
def plot_auc_per_class(table: Table1, stem: str | Path, title: str = "") -> list[Path]:
    """Grouped bars: one group per class, one bar per computed method, ± standard error."""
    stats = table.stats
    methods = list(stats.columns.get_level_values(0).unique())
    classes = list(stats.index)
    width = 0.8 / max(len(methods), 1)
    figure, ax = subplots(figsize=(max(6, 0.6 * len(classes) * max(1, len(methods) / 3)), 4))
    x = np.arange(len(classes))
    for i, method in enumerate(methods):
        ax.bar(x + (i - (len(methods) - 1) / 2) * width, stats[(method, "mean")],
               width=width, yerr=np.nan_to_num(stats[(method, "se")].to_numpy(dtype=float)),
               capsize=2, color=colour(i), label=method, edgecolor="black", linewidth=0.3)
    ax.set_xticks(x, classes, rotation=45, ha="right")
    ax.set_ylabel(METRIC_NAMES.get(table.metric, table.metric))
    values = stats.xs("mean", axis=1, level=1).to_numpy(dtype=float)
    if np.isfinite(values).any():
        low = np.nanmin(values)
        ax.set_ylim(max(0.0, low - 0.1) if table.metric in ROC_METRICS else None)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax.set_title(title or f"{METRIC_NAMES.get(table.metric, table.metric)} per class")
    figure.tight_layout()
    return save_figure(figure, stem, **PLOT_FILES)


@reused_when_unchanged
def plot_sweep(sweep: pd.DataFrame, stem: str | Path, metric: str = "auc",
               row: str = "lam", column: str = "fusion", title: str = "") -> list[Path]:
    """Score vs ``row`` (λ), one line per ``column`` value (fusion), ± standard error.

    Parameters
    ----------
    sweep : DataFrame
        :func:`benchmarks.reporting.tables.sweep_scores`.
    """
    figure, ax = subplots(figsize=(5.5, 3.8))
    for i, (value, group) in enumerate(sweep.groupby(column, sort=False)):
        group = group.sort_values(row)
        ax.errorbar(group[row], group["mean"], yerr=np.nan_to_num(group["se"].to_numpy(float)),
                    color=colour(i), marker=MARKERS[i % len(MARKERS)], capsize=3,
                    label=f"{column}={value}")
    ax.set_xlabel("λ" if row == "lam" else row)
    ax.set_ylabel(METRIC_NAMES.get(metric, metric))
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title(title or f"{METRIC_NAMES.get(metric, metric)} vs {'λ' if row == 'lam' else row}")
    figure.tight_layout()
    return save_figure(figure, stem, **PLOT_FILES)


@reused_when_unchanged
def plot_fusion(sweeps: dict[str, pd.DataFrame], stem: str | Path, at: float,
                row: str = "lam", column: str = "fusion") -> list[Path]:
    """The fusion operators side by side at ``row == at``, one panel per metric.

    Parameters
    ----------
    sweeps : dict metric -> DataFrame
        :func:`benchmarks.reporting.tables.sweep_scores` of each metric.
    at : float
        The λ to compare at (the sweep value closest to it is used).
    """
    figure, axes = subplots(1, len(sweeps), figsize=(3.6 * len(sweeps), 3.6), squeeze=False)
    for ax, (metric, sweep) in zip(axes[0], sweeps.items(), strict=True):
        values = np.asarray(sorted(sweep[row].unique()), dtype=float)
        chosen = values[np.argmin(np.abs(values - at))]
        rows = sweep[np.isclose(sweep[row].astype(float), chosen)]
        ax.bar(range(len(rows)), rows["mean"], yerr=np.nan_to_num(rows["se"].to_numpy(float)),
               capsize=4, color=[colour(i) for i in range(len(rows))], edgecolor="black",
               linewidth=0.5)
        ax.set_xticks(range(len(rows)), rows[column].astype(str), rotation=30, ha="right")
        ax.set_title(f"{METRIC_NAMES.get(metric, metric)} ({'λ' if row == 'lam' else row}"
                     f"={chosen:g})")
        ax.grid(axis="y", alpha=0.3)
    figure.tight_layout()
    return save_figure(figure, stem, **PLOT_FILES)


def plot_history(history: pd.DataFrame, stem: str | Path, metric: str = "auc",
                 dataset: str | None = None) -> list[Path]:
    """``metric`` per method over the runs of the history, oldest first.

    Parameters
    ----------
    history : DataFrame
        :func:`benchmarks.reporting.history.read_history`.
    dataset : str, optional
        Keep only runs of this dataset (default: the most frequent one); of
        those, only the runs on the most models are drawn, and at most
        ``MAX_HISTORY_METHODS`` methods (those without parameters first).

    Raises
    ------
    ValueError
        Empty history, or no line of ``dataset``.
    """
    if history.empty:
        raise ValueError("history: no runs recorded yet")
    dataset = dataset or history["dataset"].mode().iloc[0]
    lines = history[history["dataset"] == dataset]
    if lines.empty:
        raise ValueError(f"history: no run of dataset {dataset!r}")
    # runs on a subset of the models are not comparable with full runs: keep the largest
    n_models = lines["models"].max()
    lines = lines[lines["models"] == n_models]
    # at most MAX_HISTORY_METHODS lines, methods with default parameters first (not a sweep)
    methods = sorted(lines["method"].unique(), key=lambda m: ":" in m)[:MAX_HISTORY_METHODS]
    lines = lines[lines["method"].isin(methods)]
    runs = lines.drop_duplicates(["date", "run"])[["date", "run", "version", "commit"]]
    labels = [f"{v}@{str(c)[:7]}\n{str(d)[:10]}" for v, c, d in
              zip(runs["version"], runs["commit"], runs["date"], strict=True)]
    position = {key: i for i, key in enumerate(zip(runs["date"], runs["run"], strict=True))}
    figure, ax = subplots(figsize=(max(5, 0.8 * len(runs)), 3.8))
    for i, (method, group) in enumerate(lines.groupby("method", sort=False)):
        x = [position[key] for key in zip(group["date"], group["run"], strict=True)]
        ax.plot(x, group[metric], color=colour(i), marker=MARKERS[i % len(MARKERS)],
                label=method)
    ax.set_xticks(range(len(runs)), labels, fontsize="small")
    ax.set_ylabel(METRIC_NAMES.get(metric, metric))
    ax.set_title(f"{METRIC_NAMES.get(metric, metric)} over versions ({dataset}, runs on "
                 f"{n_models} models)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    figure.tight_layout()
    return save_figure(figure, stem, **PLOT_FILES)

