"""A run's report folder: tables, figures and an ``index.md`` that links them.

Layout (under ``<run>/report/`` unless told otherwise)::

    index.md                 what ran, failures, the tables inline, the figures embedded
    table1.md / .csv         per-class AUC (benchmarks.reporting.tables.table1)
    summary.md / .csv        per-method means of AUC, NSS, LCC (and the distribution metrics)
    table1_<metric>.md / .csv per-class table of each distribution metric the run scored
    cross_validation.md / .csv per-model results of learned recipes, with the fold that scored each
    sweep_<metric>.md / .csv λ x fusion grids, when the run is a sweep
    figures/*.png, *.svg
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from benchmarks.reporting import plots
from benchmarks.reporting.figure_cache import qualitative_key, reused_files
from benchmarks.reporting.folds_section import cross_validation_section
from benchmarks.reporting.published import published_columns
from benchmarks.reporting.report_sections import failure_lines, header_lines
from benchmarks.reporting.tables import (
    HEADLINE_METRICS,
    map_agreement,
    markdown_table,
    run_metrics,
    summary_table,
    sweep_scores,
    sweep_table,
    table1,
    write_table,
)
from benchmarks.runs.run_folder import UNSCORED, LoadedRun, load_run
from datasets.io import atomic_write
from metrics.protocols import get_protocol

DEFAULT_FUSION_LAM = 0.9
MAX_GROUPED_BARS = 10  # more methods per class (a sweep) make an unreadable bar chart
PUBLISHED_NOTE = (
    "AUC per class as published: the seed paper's Table 1 (SS, CS, PW, Ours, HS) and the "
    "per-class means of Tasse et al. 2016's per-model scores (RS, CS, LS, MS, PS, HS); "
    "sources in benchmarks/reference/README.md."
)


def has_qualitative() -> bool:
    """Whether ``benchmarks.figures.qualitative`` (the rendering engineer's grids) is installed."""
    return importlib.util.find_spec("benchmarks.figures.qualitative") is not None


def qualitative_figures(run_dir: Path, out_dir: Path,
                        model_ids: Sequence[str] | None = None) -> list[Path]:
    """Rendered grids of the run's maps (``benchmarks.figures.qualitative.qualitative_grid``).

    Raises
    ------
    ValueError
        ``benchmarks.figures.qualitative`` is not available.
    """
    if not has_qualitative():
        raise ValueError("qualitative figures: benchmarks.figures.qualitative is not available")
    from benchmarks.figures.qualitative import qualitative_grid

    # byte-reproducible grids: not redrawn while the run's maps and the drawing code are the same
    return reused_files(qualitative_key(run_dir, model_ids), out_dir, lambda: list(
        qualitative_grid(run_dir, model_ids=model_ids, out_path=out_dir / "qualitative.png")))


def report_index(run_dir: str | Path) -> Path:
    """Where :func:`write_report` writes a run's ``index.md`` by default."""
    return Path(run_dir) / "report" / "index.md"


def _relative(path: Path, start: Path) -> str:
    """``path`` relative to ``start`` for a Markdown link (``..`` allowed)."""
    return Path(os.path.relpath(path.resolve(), start.resolve())).as_posix()


def _is_sweep(run: LoadedRun) -> bool:
    """Whether the run holds more than one (λ, fusion) setting."""
    try:
        return len(sweep_scores(run, "auc")) > 1
    except ValueError:
        return False


def protocol_label(run: LoadedRun) -> str:
    """``protocol <name>`` of the run's scoring (:mod:`metrics.protocols`; ``mit`` when the
    manifest names none): every table header of the report carries it."""
    return f"protocol {run.manifest.get('scoring', {}).get('protocol', 'mit')}"


def _distribution_section(run: LoadedRun, summary: pd.DataFrame, names: list[str], *,
                          out: Path, figures: Path) -> list[str]:
    """Bars and per-class tables of the distribution metrics the run scored (none: no lines)."""
    if not names:
        return []
    scoring = run.manifest.get("scoring", {})
    weighting = scoring.get("weighting", "area")
    weighed = ("vertices weighted by their area (mass of vertex i = a_i s_i / sum a_j s_j)"
               if weighting == "area" else
               "every vertex weighted the same (the MIT/pysaliency formulas on vertex values)")
    plots.plot_metric_bars(summary, figures / "distribution", metrics=tuple(names))
    label = protocol_label(run)
    lines = [f"## Distribution metrics (MIT/Tübingen benchmark; {label})", "",
             f"{', '.join(plots.METRIC_NAMES.get(m, m).split(' (')[0] for m in names)} "
             "of the raw maps "
             f"(no histogram matching) against the continuous ground truth, {weighed}; "
             "KLD and EMD: lower is better. Definitions and sources: README, Metrics.", "",
             "![distribution metrics](figures/distribution.png)", ""]
    for name in names:
        table = table1(run, name, published=False)
        write_table(table.formatted(), out / f"table1_{name}",
                    title=f"{name} per class ({label}): {run.name}", notes=table.notes(),
                    csv_table=table.flat())
        stem = f"table1_{name}"
        lines.append(f"* {plots.METRIC_NAMES.get(name, name)} per class: "
                     f"[{stem}.md]({stem}.md) · [{stem}.csv]({stem}.csv)")
    return [*lines, ""]


def _header_section(run: LoadedRun) -> list[str]:
    """What ran (:func:`~benchmarks.reporting.report_sections.header_lines`), and a word when
    nothing was scored."""
    label = protocol_label(run)
    lines = header_lines(f"Benchmark report: {run.name}", run.manifest,
                         extra=[f"scoring: {label} ({get_protocol(label.split()[-1]).paper})"])
    if (run.results["status"] == UNSCORED).any():
        lines += ["**No ground truth**: maps were computed and stored, nothing was scored.", ""]
    return lines


def _agreement_section(run: LoadedRun, out: Path) -> list[str]:
    """The median correlation between methods' maps (no maps: no lines)."""
    agreement = map_agreement(run)
    if agreement.empty:
        return []
    write_table(agreement, out / "map_agreement",
                title=f"Agreement between maps ({protocol_label(run)}): {run.name}")
    return ["## Agreement between maps", "",
            "Median over models of the Pearson correlation between two methods' maps.",
            "", markdown_table(agreement),
            "[map_agreement.md](map_agreement.md) · [map_agreement.csv](map_agreement.csv)", ""]


def _summary_section(run: LoadedRun, summary: pd.DataFrame, out: Path) -> list[str]:
    """Per-method means, and the time the kernels took to compile."""
    label = protocol_label(run)
    write_table(summary, out / "summary", title=f"Summary ({label}): {run.name}")
    lines = [f"## Scores per method ({label})", "", markdown_table(summary),
             "[summary.md](summary.md) · [summary.csv](summary.csv)", ""]
    if run.manifest.get("compile_seconds"):
        lines += [f"Compiling the methods' numba kernels took "
                  f"{run.manifest['compile_seconds']:.1f} s before the first model (not in any "
                  "`seconds/model`).", ""]
    return lines


def _nss_lcc_section(summary: pd.DataFrame, present: list[str], figures: Path, *,
                     label: str) -> list[str]:
    """The bars of NSS and LCC, when scored (Fig. 10)."""
    bars = [m for m in ("nss", "lcc") if m in present]
    if not bars:
        return []
    plots.plot_metric_bars(summary, figures / "nss_lcc", metrics=tuple(bars))
    return [f"## NSS and LCC (Fig. 10; {label})", "", "![NSS and LCC](figures/nss_lcc.png)", ""]


def _table1_section(run: LoadedRun, out: Path, figures: Path, *, published: bool) -> list[str]:
    """Table 1 (AUC per class) with its bars, and the published AUC when the run's data
    has no published columns of its own."""
    table = table1(run, "auc", published=published)
    label = protocol_label(run)
    write_table(table.formatted(), out / "table1", title=f"Table 1 ({label}): {run.name}",
                notes=table.notes(), csv_table=table.flat())
    lines = [f"## Table 1: AUC per class ({label})", "", markdown_table(table.formatted()),
             *[f"* {note}" for note in table.notes()], "",
             "[table1.md](table1.md) · [table1.csv](table1.csv)", ""]
    if len(run.methods) <= MAX_GROUPED_BARS:
        plots.plot_auc_per_class(table, figures / "auc_per_class")
        lines += ["![AUC per class](figures/auc_per_class.png)", ""]
    if table.published is None and not run.manifest["dataset"].get("published_not_applicable"):
        reference = published_columns("auc")
        write_table(reference, out / "published_auc", title="Published AUC, SHREC 2007",
                    notes=[PUBLISHED_NOTE])
        lines += ["## Published reference (SHREC 2007, not this run's data)", "",
                  PUBLISHED_NOTE, "", markdown_table(reference, "{:.2f}"),
                  "[published_auc.md](published_auc.md) · "
                  "[published_auc.csv](published_auc.csv)", ""]
    return lines


def _sweep_section(run: LoadedRun, present: list[str], out: Path, figures: Path) -> list[str]:
    """λ x fusion grids and plots of every scored metric, and the fusion operators' plot."""
    lines = ["## λ and fusion sweep", ""]
    sweeps = {}
    for metric in present:
        sweeps[metric] = sweep_scores(run, metric)
        grid = sweep_table(run, metric)
        write_table(grid, out / f"sweep_{metric}",
                    title=f"{metric.upper()}: λ x fusion ({protocol_label(run)})")
        plots.plot_sweep(sweeps[metric], figures / f"sweep_{metric}", metric=metric)
        lines += [f"### {metric.upper()} ({protocol_label(run)})", "", markdown_table(grid),
                  f"![{metric} vs λ](figures/sweep_{metric}.png)", ""]
    plots.plot_fusion(sweeps, figures / "fusion", at=DEFAULT_FUSION_LAM)
    return [*lines, "### Fusion operators", "", "![fusion operators](figures/fusion.png)", ""]


def _qualitative_section(run: LoadedRun, out: Path, figures: Path,
                         model_ids: Sequence[str] | None) -> list[str]:
    """The rendered grids of the run's maps."""
    paths = qualitative_figures(run.path, figures, model_ids)
    return ["## Qualitative maps", "",
            *[f"![qualitative]({_relative(path, out)})" for path in paths if path.suffix == ".png"],
            ""]


def _links_section(links: Sequence[tuple[str, Path]], out: Path) -> list[str]:
    """Related reports, linked relative to ``out`` (none: no lines)."""
    if not links:
        return []
    return ["## See also", "",
            *[f"* [{title}]({_relative(Path(path), out)})" for title, path in links], ""]


def write_report(
    run: LoadedRun | str | Path,
    out_dir: str | Path | None = None,
    *,
    qualitative: bool = False,
    model_ids: Sequence[str] | None = None,
    published: bool = True,
    links: Sequence[tuple[str, Path]] = (),
) -> Path:
    """Write every table and figure of a run and an ``index.md`` linking them.

    The page is its sections in order: the header and failures
    (:mod:`benchmarks.reporting.report_sections`), map agreement, the
    per-method summary, the folds of learned recipes
    (:mod:`benchmarks.reporting.folds_section`), NSS and LCC, the distribution metrics, Table 1, the
    sweep, the qualitative grids and the related reports; a section with
    nothing to show is left out. An ``index.html`` is written beside it.

    Parameters
    ----------
    run : LoadedRun or path
    out_dir : path, optional
        Default ``<run>/report``.
    qualitative : bool
        Also render map grids (needs ``benchmarks.figures.qualitative``).
    model_ids : sequence of str, optional
        Models of the qualitative grids (default: its own choice).
    published : bool
        Show the published reference columns in Table 1 (SHREC runs).
    links : sequence of (title, path)
        Related reports (e.g. the sweep of a reproduction) listed at the end.

    Returns
    -------
    Path of ``index.md``.
    """
    run = run if isinstance(run, LoadedRun) else load_run(run)
    out = Path(out_dir) if out_dir is not None else report_index(run.path).parent
    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    summary = summary_table(run)
    present = [m for m in run_metrics(run) if not run.scores(m).empty]
    distribution = [m for m in present if m not in HEADLINE_METRICS]
    lines = [
        *_header_section(run),
        *_agreement_section(run, out),
        *_summary_section(run, summary, out),
        *failure_lines(run.results),
        *cross_validation_section(run, out),
        *_nss_lcc_section(summary, present, figures, label=protocol_label(run)),
        *_distribution_section(run, summary, distribution, out=out, figures=figures),
        *(_table1_section(run, out, figures, published=published) if "auc" in present else []),
        *(_sweep_section(run, present, out, figures) if _is_sweep(run) else []),
        *(_qualitative_section(run, out, figures, model_ids) if qualitative else []),
        *_links_section(links, out),
    ]
    index = out / "index.md"
    with atomic_write(index) as handle:
        handle.write("\n".join(lines))
    from benchmarks.reporting.html_report import write_html_report  # index.html beside it

    write_html_report(run, index, model_ids=model_ids)
    return index
