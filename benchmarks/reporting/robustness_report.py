"""The report of a robustness run: tables per axis, line plots, and the Fig. 9 grid.

``write_robustness_report(run_dir)`` writes ``index.md`` with, for every axis,
one table per measure (method x level, mean ± s.e. over models) and a line
plot of every measure against the level (one line per method, ± s.e.); the
scan tables carry Tasse et al.'s published range-scan means as a labelled
reference column; and a grid of maps like the paper's Fig. 9 (rows: methods,
columns: noise levels, one model).

For ``scan`` and ``rotation``, whose levels are views rather than degrees,
the tables pool the views: each model's mean over its K views, then mean
± s.e. over models (the plots keep the views apart).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.figures.files import save_figure
from benchmarks.figures.qualitative import QUALITATIVE_PANEL
from benchmarks.figures.render import Panel, best_view, figure_size, render_grid
from benchmarks.reporting import published
from benchmarks.reporting.plots import MARKERS, METRIC_NAMES, PLOT_FILES, colour, subplots
from benchmarks.reporting.report_sections import failure_lines, header_lines
from benchmarks.reporting.tables import markdown_table, standard_error, write_table
from benchmarks.runs.robustness import CLEAN_LEVEL, level_folder, read_robustness
from benchmarks.runs.run_folder import OK, load_run
from datasets.io import atomic_write
from metrics.stability import STABILITY_KEYS

MEASURES = ("auc", "nss", "lcc", *STABILITY_KEYS)
MEASURE_NAMES = {**METRIC_NAMES, "stability_pearson": "stability (Pearson)",
                 "stability_spearman": "stability (Spearman)"}
LEVEL_NAMES = {"noise": "noise σ (fraction of mean NN distance)",
               "subsample": "fraction of points kept", "resample": "surface samples (0: vertices)",
               "scan": "viewpoint (0: whole mesh)", "rotation": "rotation (0: none)"}
POOLED_AXES = ("scan", "rotation")
POOLED_LABELS = {"scan": "range scans (all views)", "rotation": "rotated (all rotations)"}
TASSE_NAMES = {"rs": "RS", "cs": "CS", "ls": "LS", "ss": "MS", "ps": "PS"}
PUBLISHED_SCANS = "published scans (Tasse 2016, SHREC 2007, vs Schelling)"


def _per_model(results: pd.DataFrame, axis: str, measure: str) -> pd.DataFrame:
    """OK rows of one axis and measure, one value per (method, level, model).

    Pooled axes average each model's views into one level (:data:`POOLED_LABELS`).
    """
    rows = results[(results["axis"] == axis) & (results["metric"] == measure)
                   & (results["status"] == OK)]
    rows = rows[["method", "level", "model_id", "value"]].copy()
    if axis in POOLED_AXES:
        clean = rows["level"] == CLEAN_LEVEL[axis]
        rows["level"] = np.where(clean, "clean", POOLED_LABELS[axis])
    return rows.groupby(["method", "level", "model_id"], sort=False)["value"].mean().reset_index()


def level_table(results: pd.DataFrame, axis: str, measure: str) -> pd.DataFrame:
    """Method x level of one measure: columns ``(level, "mean")`` and ``(level, "se")``.

    Methods and levels keep their order in ``results`` (levels sorted for
    graded axes).
    """
    per_model = _per_model(results, axis, measure)
    if per_model.empty:
        return pd.DataFrame()
    stats = per_model.groupby(["method", "level"], sort=False)["value"].agg(
        mean="mean", se=standard_error).unstack("level")
    levels = list(dict.fromkeys(per_model["level"]))
    if axis not in POOLED_AXES:
        levels = sorted(levels, reverse=axis == "subsample")
    methods = list(dict.fromkeys(results["method"]))
    stats = stats.reindex(index=[m for m in methods if m in stats.index])
    return stats.reindex(columns=pd.MultiIndex.from_product([["mean", "se"], levels]))


def _level_label(axis: str, level: object) -> str:
    if axis in POOLED_AXES:
        return str(level)
    if level == CLEAN_LEVEL[axis]:
        return f"{level:g} (clean)"
    return f"{level:g}"


def _mean_se(mean: float, se: float, decimals: int = 3) -> str:
    if np.isnan(mean):
        return ""
    return f"{mean:.{decimals}f}" + ("" if np.isnan(se) else f" ± {se:.{decimals}f}")


def formatted_table(table: pd.DataFrame, axis: str, decimals: int = 3) -> pd.DataFrame:
    """``mean ± se`` strings, one column per level."""
    levels = list(dict.fromkeys(table.columns.get_level_values(1)))
    out = pd.DataFrame(index=table.index)
    out.index.name = "method"
    for level in levels:
        out[_level_label(axis, level)] = [
            _mean_se(m, e, decimals)
            for m, e in zip(table[("mean", level)], table[("se", level)], strict=True)
        ]
    return out


def published_scan_column(methods: list[str], measure: str, model_ids: list[str]) -> list[str]:
    """Tasse et al.'s published mean over scans for each method that they scored, else ``""``.

    Over the run's models when they are SHREC ids, else over all 400 models.
    """
    scans = published.tasse_scan_means(measure)
    wanted = [i for i in model_ids if i in scans.index] or list(scans.index)
    column = []
    for method in methods:
        name = TASSE_NAMES.get(method.split(":", 1)[0])
        values = scans.loc[wanted, name] if name else None
        column.append("" if values is None else
                      _mean_se(values.mean(), standard_error(values.to_numpy())))
    return column


def plot_axis(results: pd.DataFrame, axis: str, stem: str | Path, title: str = "") -> list[Path]:
    """Every measure against the level, one line per method with ± s.e. bars."""
    measures = [m for m in MEASURES
                if not results[(results["axis"] == axis) & (results["metric"] == m)
                               & (results["status"] == OK)].empty]
    figure, axes = subplots(1, len(measures), figsize=(3.4 * len(measures), 3.4),
                                squeeze=False)
    methods = list(dict.fromkeys(results["method"]))
    for ax, measure in zip(axes[0], measures, strict=True):
        rows = results[(results["axis"] == axis) & (results["metric"] == measure)
                       & (results["status"] == OK)]
        per_model = rows.groupby(["method", "level", "model_id"])["value"].mean().reset_index()
        for i, method in enumerate(methods):
            stats = (per_model[per_model["method"] == method].groupby("level")["value"]
                     .agg(mean="mean", se=standard_error).sort_index())
            if stats.empty:
                continue
            ax.errorbar(stats.index, stats["mean"], yerr=np.nan_to_num(stats["se"].to_numpy()),
                        color=colour(i), marker=MARKERS[i % len(MARKERS)], capsize=3,
                        label=method)
        ax.set_xlabel(LEVEL_NAMES[axis])
        ax.set_title(MEASURE_NAMES[measure])
        ax.grid(alpha=0.3)
    axes[0][-1].legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0),
                       frameon=False)
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    return save_figure(figure, stem, **PLOT_FILES)


def noise_grid(run_dir: Path, model_id: str, *, methods: list[str], levels: list[float],
               path: Path) -> Path:
    """Fig. 9 as a grid: rows methods, columns noise levels, maps on the clean shape.

    Each map is min-max normalised for display (the colour bar is the
    relative saliency of that panel).
    """
    clean = load_run(run_dir / "levels" / level_folder("noise", 0.0))
    model = clean.load_model(model_id)
    columns = [load_run(run_dir / "levels" / level_folder("noise", level)).vertex_maps(model_id)
               for level in levels]

    def shown(values: np.ndarray) -> np.ndarray:
        spread = np.ptp(values)
        return (values - values.min()) / spread if spread > 0 else np.zeros_like(values)

    first = columns[0].get(methods[0])
    view = best_view(model.vertices, model.faces, first) if first is not None else "front"
    panels = [[Panel(model.vertices, model.faces, shown(maps[method]), view)
               if method in maps else None for maps in columns] for method in methods]
    figure = render_grid(panels, column_titles=[f"noise {level:g}" for level in levels],
                         row_labels=methods, title=f"Maps under noise: model {model_id}",
                         value_range=(0.0, 1.0), colorbar_label="saliency (min-max per map)",
                         size=figure_size(len(methods), len(levels), QUALITATIVE_PANEL,
                                          row_labels=True))
    return save_figure(figure, path)[0]


def write_robustness_report(run_dir: str | Path, out_dir: str | Path | None = None, *,
                            model_id: str | None = None) -> Path:
    """Write the tables, plots and the noise grid of a robustness run, and ``index.md``.

    Parameters
    ----------
    run_dir : path
        Written by :func:`benchmarks.runs.robustness.run_robustness`.
    out_dir : path, optional
        Default ``<run_dir>/report``.
    model_id : str, optional
        Model of the noise grid (default the run's first).

    Returns
    -------
    Path of ``index.md``.
    """
    run_dir = Path(run_dir)
    results = read_robustness(run_dir)
    manifest = load_run(run_dir).manifest
    plan = manifest["robustness"]
    out = Path(out_dir) if out_dir is not None else run_dir / "report"
    (out / "figures").mkdir(parents=True, exist_ok=True)
    methods = list(dict.fromkeys(results["method"]))
    lines = [
        *header_lines(f"Robustness report: {run_dir.name}", manifest, extra=[
            f"scans: orthographic camera, {plan['scan_resolution']} x {plan['scan_resolution']} "
            "rays over the bounding sphere, viewpoints on a Fibonacci sphere, depth noise "
            f"{plan['depth_noise']:g} px"] if plan.get("scans") else []),
        "Scores (AUC, NSS, LCC) are against the ground truth carried onto the perturbed "
        "input; stability is the Pearson / Spearman correlation of the perturbed map with "
        "the same method's clean map at corresponding points (needs no ground truth). "
        "Cells: mean ± standard error over models"
        + (" (scans and rotations: each model's mean over its views first)."
           if set(plan["axes"]) & set(POOLED_AXES) else "."),
        "",
        *failure_lines(results, limit=5, distinct_errors=True,
                       note=", left out of the means; first errors"),
    ]
    for axis in plan["axes"]:
        lines += [f"## {axis}", ""]
        stem = out / "figures" / f"{axis}"
        plot_axis(results, axis, stem, title=f"{axis}: {run_dir.name}")
        lines += [f"![{axis}](figures/{axis}.png)", ""]
        for measure in MEASURES:
            table = level_table(results, axis, measure)
            if table.empty:
                continue
            text = formatted_table(table, axis)
            if axis == "scan" and measure in published.TASSE_METRICS:
                text[PUBLISHED_SCANS] = published_scan_column(list(text.index), measure,
                                                              manifest["model_ids"])
            name = f"{axis}_{measure}"
            write_table(text, out / name, title=f"{axis}: {MEASURE_NAMES[measure]}",
                        csv_table=table)
            lines += [f"### {MEASURE_NAMES[measure]}", "", markdown_table(text),
                      f"[{name}.csv]({name}.csv)", ""]
        if axis == "scan":
            views = results[(results["axis"] == "scan") & (results["level"] > 0)]
            expected = int(plan["scans"]) * len(manifest["model_ids"])
            seen = len(views[["model_id", "level"]].drop_duplicates())
            if seen < expected:
                lines += [f"{expected - seen} of {expected} scans see no selected vertex: they "
                          "cannot be scored and are left out.", ""]
            lines += [f"The column *{PUBLISHED_SCANS}* is Tasse et al.'s published mean over "
                      "12 range scans of each SHREC 2007 model (RS, CS, LS, PS; MS is their "
                      "Song et al. = our `ss`), scored against the Schelling points carried "
                      "onto their scans: a reference for the size of the drop, not the same "
                      "data as this run unless the dataset is SHREC 2007.", ""]
    if "noise" in plan["axes"]:
        levels = sorted({0.0, *map(float, plan["noise"])})
        figure_model = model_id or manifest["model_ids"][0]
        grid = noise_grid(run_dir, figure_model, methods=methods, levels=levels,
                          path=out / "figures" / "noise_grid.png")
        lines += ["## Maps under noise (Fig. 9)", "", f"![noise grid](figures/{grid.name})", ""]
    index = out / "index.md"
    with atomic_write(index) as handle:
        handle.write("\n".join(lines) + "\n")
    from benchmarks.reporting.html_report import write_markdown_html  # index.html beside it

    write_markdown_html(index, f"Robustness report: {run_dir.name}")
    return index
