"""Tables from a run: the paper's Table 1, per-method summaries, sweep grids.

Every table is a pandas DataFrame; :func:`write_table` saves it as Markdown
and CSV. Cells of Table 1 read ``mean ± standard error``, with ``*`` where
the method's per-model scores differ from the paper's method's by a
Wilcoxon rank-sum test at p < 0.05 (``scipy.stats.ranksums``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.reporting.figure_cache import maps_table_key, reused_for_run, reused_table
from benchmarks.reporting.published import AVERAGE, published_columns, shrec_class_order
from benchmarks.runs.run_folder import FAILED, OK, LoadedRun
from datasets.io import atomic_write
from metrics import DISTRIBUTION_METRICS, LOWER_IS_BETTER

PAPER_METHOD = "scs"
HEADLINE_METRICS = ("auc", "nss", "lcc")
SIGNIFICANCE = 0.05


def run_metrics(run: LoadedRun) -> tuple[str, ...]:
    """The metrics a report shows: the protocol's three, then each distribution metric scored."""
    scored = set(run.results.loc[run.results["status"] == OK, "metric"])
    return HEADLINE_METRICS + tuple(m for m in DISTRIBUTION_METRICS if m in scored)


def standard_error(values: np.ndarray) -> float:
    """Sample standard deviation / sqrt(n); NaN for fewer than two values."""
    values = np.asarray(values, dtype=np.float64)
    if len(values) < 2:
        return float("nan")
    return float(values.std(ddof=1) / np.sqrt(len(values)))


def paper_method_label(methods: list[str]) -> str | None:
    """The label of the paper's method in a run: ``scs`` itself, else the first ``scs:...``."""
    if PAPER_METHOD in methods:
        return PAPER_METHOD
    return next((m for m in methods if m.split(":", 1)[0] == PAPER_METHOD), None)


def table_class_order(run: LoadedRun) -> list[str]:
    """The paper's class order when the run's classes are SHREC's, else the dataset's."""
    classes = run.classes
    paper = shrec_class_order()
    if set(classes) <= set(paper):
        return [c for c in paper if c in classes]
    return classes


@dataclass
class Table1:
    """Table 1 of a run.

    Attributes
    ----------
    stats : DataFrame
        Index: classes then ``Average``; columns a MultiIndex
        (method, {"mean", "se", "p", "n"}); ``p`` is the rank-sum p-value
        against the paper's method (NaN for that method itself).
    published : DataFrame or None
        Published columns (:func:`benchmarks.reporting.published.published_columns`)
        on the same rows, or None when they were not asked for or do not
        apply (see ``published_note``).
    paper_method : str or None
    metric : str
    """

    stats: pd.DataFrame
    published: pd.DataFrame | None
    paper_method: str | None
    metric: str
    published_note: str = ""
    """Why the published columns are absent (empty when they are shown)."""

    def formatted(self, decimals: int = 3) -> pd.DataFrame:
        """Cells as text: ``mean ± se`` plus ``*`` when significant; published values after."""
        out = pd.DataFrame(index=self.stats.index)
        out.index.name = "class"
        for method in self.stats.columns.get_level_values(0).unique():
            means, errors, p_values = (self.stats[(method, stat)].to_numpy(dtype=np.float64)
                                       for stat in ("mean", "se", "p"))
            out[method] = [
                "" if np.isnan(m) else f"{m:.{decimals}f} ± "
                + ("n/a" if np.isnan(e) else f"{e:.{decimals}f}")
                + ("*" if p < SIGNIFICANCE else "")
                for m, e, p in zip(means, errors, p_values, strict=True)
            ]
        if self.published is not None:
            for column in self.published.columns:
                out[column] = self.published[column].map(
                    lambda v: "" if np.isnan(v) else f"{v:.2f}"
                )
        return out

    def flat(self) -> pd.DataFrame:
        """Numbers only, one column per (method, statistic), published columns appended."""
        flat = self.stats.copy()
        flat.columns = [f"{method} {stat}" for method, stat in flat.columns]
        flat.index.name = "class"
        if self.published is not None:
            flat = flat.join(self.published)
        return flat

    def notes(self) -> list[str]:
        notes = [f"{self.metric.upper()} per class, mean ± standard error over models"
                 + (" (lower is better)." if self.metric in LOWER_IS_BETTER else ".")]
        if self.paper_method:
            notes.append(
                f"`*`: differs from {self.paper_method} (Wilcoxon rank-sum, p < {SIGNIFICANCE})."
            )
        if self.published is not None:
            notes.append(
                "Columns marked (seed Table 1) and (Tasse 2016) are PUBLISHED numbers "
                "(benchmarks/reporting/reference/README.md), not computed by this run."
            )
        elif self.published_note:
            notes.append(f"Published SHREC 2007 columns omitted: {self.published_note}.")
        return notes


@reused_for_run()
def table1(run: LoadedRun, metric: str = "auc", published: bool = True) -> Table1:
    """Per-class table of ``metric`` in the paper's layout (classes as rows, methods as columns).

    Parameters
    ----------
    run : LoadedRun
    metric : str
        A metric key of the results (the protocol's ``auc`` by default).
    published : bool
        Join the published reference columns when the classes are SHREC's
        and the run's dataset does not declare them not applicable (its
        manifest's ``published_not_applicable``, e.g. another ground truth).

    Raises
    ------
    ValueError
        The run has no successful rows of ``metric``.
    """
    from scipy.stats import ranksums  # scipy.stats costs a second to import: only here

    scores = run.scores(metric)
    if scores.empty:
        raise ValueError(f"run {run.name}: no successful {metric!r} scores to tabulate")
    methods = [m for m in run.methods if m in set(scores["method"])]
    classes = table_class_order(run)
    paper = paper_method_label(methods)
    groups = {
        key: group["value"].to_numpy()
        for key, group in scores.groupby(["class", "method"], sort=False)
    }
    rows = {}
    for row_name in [*classes, AVERAGE]:
        def values_of(method: str, row_name: str = row_name) -> np.ndarray:
            if row_name == AVERAGE:
                return scores.loc[scores["method"] == method, "value"].to_numpy()
            return groups.get((row_name, method), np.empty(0))

        reference = values_of(paper) if paper else np.empty(0)
        cells = {}
        for method in methods:
            values = values_of(method)
            p_value = np.nan
            if paper and method != paper and len(values) and len(reference):
                p_value = float(ranksums(values, reference).pvalue)
            cells.update({
                (method, "mean"): float(values.mean()) if len(values) else np.nan,
                (method, "se"): standard_error(values),
                (method, "p"): p_value,
                (method, "n"): len(values),
            })
        rows[row_name] = cells
    stats = pd.DataFrame.from_dict(rows, orient="index")
    stats.columns = pd.MultiIndex.from_tuples(stats.columns)
    reference_columns = None
    not_applicable = run.manifest["dataset"].get("published_not_applicable")
    if not published:
        note = "not asked for"
    elif metric in DISTRIBUTION_METRICS:
        note = f"nothing was published for {metric} on SHREC 2007"
    elif not set(classes) & set(shrec_class_order()):
        note = "this run's classes are not SHREC's"
    elif not_applicable:
        note = f"not applicable, {not_applicable}"
    else:
        note = ""
        reference_columns = published_columns(metric if metric in HEADLINE_METRICS else "auc")
        reference_columns = reference_columns.reindex(stats.index)
    return Table1(stats=stats, published=reference_columns, paper_method=paper, metric=metric,
                  published_note=note)


@reused_for_run()
def summary_table(run: LoadedRun, metrics: tuple[str, ...] | None = None) -> pd.DataFrame:
    """Per method: mean and standard error of each metric over models, failures, seconds.

    ``metrics`` defaults to :func:`run_metrics` (the protocol's three, plus
    any distribution metric the run scored).

    Returns
    -------
    DataFrame indexed by method label (run order), columns ``<metric> mean``,
    ``<metric> se``, ``models``, ``failures``, ``seconds/model`` (mean
    compute time of a map, cached or not).
    """
    results = run.results
    table = pd.DataFrame(index=pd.Index(run.methods, name="method"))
    for metric in run_metrics(run) if metrics is None else metrics:
        scores = run.scores(metric)
        grouped = scores.groupby("method")["value"]
        table[f"{metric} mean"] = grouped.mean()
        table[f"{metric} se"] = grouped.agg(standard_error)
    done = results[results["status"] != FAILED]  # scored or, without ground truth, unscored
    first_metric = done.drop_duplicates(["model_id", "method"])
    table["models"] = first_metric.groupby("method")["model_id"].nunique()
    table["failures"] = results[results["status"] == FAILED].groupby("method").size()
    table["seconds/model"] = first_metric.groupby("method")["seconds"].mean()
    table["models"] = table["models"].fillna(0).astype(int)
    table["failures"] = table["failures"].fillna(0).astype(int)
    return table


def map_agreement(run: LoadedRun) -> pd.DataFrame:
    """How alike the methods' maps are: median per-model Pearson correlation.

    This is what a run without ground truth (e.g. the meshes-only SHREC
    folder) can still compare. Per model, every pair of stored vertex maps
    is correlated (:func:`metrics.lcc`, 0 when a map is constant; all pairs of a model
    at once with :func:`metrics.lcc.pairwise_lcc`); each cell
    is the median over the models that have both maps.

    Returns
    -------
    DataFrame, methods x methods (labels with a stored map, in run order),
    1 on the diagonal; empty when fewer than two methods stored maps.
    Recomputed only when the run's stored maps, methods or models, or this
    code, changed since the last time (:func:`benchmarks.reporting.figure_cache.reused_table`).
    """
    key = maps_table_key(run.path, "map_agreement", labels=run.methods, model_ids=run.model_ids,
                         module_names=(__name__, "metrics.lcc"))
    return reused_table(key, lambda: _map_agreement(run))


def _map_agreement(run: LoadedRun) -> pd.DataFrame:
    from metrics.lcc import pairwise_lcc

    per_pair: dict[tuple[str, str], list[float]] = {}
    for model_id in run.model_ids:
        maps = run.vertex_maps(model_id)
        labels = [m for m in run.methods if m in maps]
        correlations = pairwise_lcc([maps[label] for label in labels])
        for i, first in enumerate(labels):
            for j, second in enumerate(labels[i + 1 :], start=i + 1):
                per_pair.setdefault((first, second), []).append(float(correlations[i, j]))
    labels = [m for m in run.methods if any(m in pair for pair in per_pair)]
    table = pd.DataFrame(np.eye(len(labels)), index=labels, columns=labels)
    for (first, second), values in per_pair.items():
        table.loc[first, second] = table.loc[second, first] = float(np.median(values))
    table.index.name = "method"
    return table


@reused_for_run()
def sweep_scores(run: LoadedRun, metric: str = "auc", row: str = "lam",
                 column: str = "fusion") -> pd.DataFrame:
    """Mean and standard error of ``metric`` for each setting of a two-parameter grid.

    Returns
    -------
    DataFrame with columns ``row``, ``column``, ``mean``, ``se``, ``n``; sorted by
    ``row``, then ``column`` values in the order the run gave them.

    Raises
    ------
    ValueError
        No successful row of ``metric`` whose parameters contain both ``row``
        and ``column``.
    """
    scores = run.scores(metric)
    params = run.results.loc[
        (run.results["metric"] == metric) & (run.results["status"] == OK), "params"
    ].map(json.loads).reset_index(drop=True)
    keep = params.map(lambda p: row in p and column in p)
    if not keep.any():
        raise ValueError(
            f"run {run.name}: no {metric!r} scores of methods with parameters {row!r} "
            f"and {column!r} (not a sweep run?)"
        )
    frame = pd.DataFrame({
        row: params[keep].map(lambda p: p[row]),
        column: params[keep].map(lambda p: p[column]),
        "value": scores.loc[keep, "value"],
    })
    grouped = frame.groupby([row, column], sort=False)["value"]
    stats = pd.DataFrame({"mean": grouped.mean(), "se": grouped.agg(standard_error),
                          "n": grouped.size()}).reset_index()
    # rows in increasing order, columns in the order the run gave them
    column_order = {value: i for i, value in enumerate(frame[column].unique())}
    stats["_column"] = stats[column].map(column_order)
    return stats.sort_values([row, "_column"], ignore_index=True).drop(columns="_column")


def sweep_table(run: LoadedRun, metric: str = "auc", row: str = "lam",
                column: str = "fusion") -> pd.DataFrame:
    """Mean ``metric`` over models on the grid: ``row`` values as rows, ``column`` as columns."""
    stats = sweep_scores(run, metric, row, column)
    grid = stats.pivot(index=row, columns=column, values="mean")
    return grid[list(dict.fromkeys(stats[column]))]


def markdown_table(table: pd.DataFrame, float_format: str = "{:.3f}") -> str:
    """A GitHub-flavoured Markdown table of ``table`` (index as the first column)."""
    def cell(value: object) -> str:
        if isinstance(value, float | np.floating):
            return "" if np.isnan(value) else float_format.format(value)
        return str(value).replace("|", "\\|")

    header = [table.index.name or "", *map(str, table.columns)]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for index, values in zip(table.index, table.itertuples(index=False), strict=True):
        lines.append("| " + " | ".join([cell(index), *map(cell, values)]) + " |")
    return "\n".join(lines) + "\n"


def write_table(table: pd.DataFrame, stem: str | Path, title: str = "",
                notes: list[str] | None = None, csv_table: pd.DataFrame | None = None
                ) -> list[Path]:
    """Write ``<stem>.md`` (title, table, notes) and ``<stem>.csv`` atomically.

    Parameters
    ----------
    table : DataFrame
        What the Markdown shows.
    csv_table : DataFrame, optional
        What the CSV holds (default ``table``), e.g. unformatted numbers.
    """
    stem = Path(stem)
    markdown = (f"# {title}\n\n" if title else "") + markdown_table(table)
    if notes:
        markdown += "\n" + "\n".join(f"* {note}" for note in notes) + "\n"
    md_path, csv_path = stem.with_suffix(".md"), stem.with_suffix(".csv")
    with atomic_write(md_path) as handle:
        handle.write(markdown)
    with atomic_write(csv_path) as handle:
        (table if csv_table is None else csv_table).to_csv(handle)
    return [md_path, csv_path]
