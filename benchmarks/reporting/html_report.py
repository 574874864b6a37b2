"""``index.html`` beside a report's ``index.md``: the same content, made to be explored.

The Markdown is converted as it is (:mod:`benchmarks.reporting.markdown_html`:
every table sortable, figures embedded), then

* the bar-chart figures of a run (AUC per class, NSS and LCC) are replaced by
  interactive charts of every headline metric per class (hover: method,
  class, value ± s.e.);
* the map-agreement table is shaded by value;
* a section of 3-D viewers (:mod:`benchmarks.figures.viewer`) shows the
  qualitative models: by default the first model of each class, else the
  models asked for; each with every method's map, the ground truth and the
  selected points, two linked views side by side.

One file, no network request: see :mod:`benchmarks.figures.html_page`.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from benchmarks.figures.html_page import chart_html, write_html
from benchmarks.figures.qualitative import choose_models
from benchmarks.figures.viewer import (
    DISPLAY_MAX_VERTICES,
    GROUND_TRUTH,
    SELECTED_POINTS,
    ViewerMap,
    scene_data,
    viewer_html,
)
from benchmarks.reporting.figure_cache import reused_for_run
from benchmarks.reporting.markdown_html import markdown_to_html
from benchmarks.reporting.published import AVERAGE
from benchmarks.reporting.tables import HEADLINE_METRICS, standard_error, table_class_order
from benchmarks.runs.run_folder import OK, LoadedRun

#: Vertices shown over all the viewers of one page (keeps ``pcsal reproduce``'s page small);
#: each shape gets an equal share, between :data:`MIN_SHAPE_VERTICES` and the display maximum.
PAGE_VERTEX_BUDGET = 150_000
MIN_SHAPE_VERTICES = 4_000
#: Figures of ``index.md`` that the interactive charts replace.
CHART_FIGURES = {"auc": "figures/auc_per_class.png", "nss": "figures/nss_lcc.png"}
AGREEMENT_HEADING = "Agreement between maps"
DECIMATION_NOTE = (
    "Shapes larger than the display budget are decimated for display only (vertex "
    "clustering; a map is averaged over each cluster); every score is computed on the full "
    "shape."
)


@reused_for_run()
def metric_chart(run: LoadedRun, metric: str, chart_id: str) -> str:
    """Per-class bars of ``metric`` (mean ± s.e. over models; then all models), one per method.

    The same numbers as Table 1's cells (:func:`benchmarks.reporting.tables.table1`),
    without its rank-sum tests, which a chart does not show.
    """
    scores = run.scores(metric)
    methods = [m for m in run.methods if m in set(scores["method"])]
    groups = [*table_class_order(run), AVERAGE]
    per_class = scores.groupby(["method", "class"])["value"].agg(["mean", standard_error])
    overall = scores.groupby("method")["value"].agg(["mean", standard_error])
    series = []
    for method in methods:
        rows = per_class.loc[method].reindex(groups[:-1])
        series.append((method, [*rows["mean"], overall.loc[method, "mean"]],
                       [*rows["standard_error"], overall.loc[method, "standard_error"]]))
    return chart_html(chart_id, f"{metric.upper()} per class (mean ± s.e. over models)",
                      groups, series, ylabel=metric.upper())


def score_captions(run: LoadedRun, model_ids: Sequence[str]) -> dict[tuple[str, str], str]:
    """(model, method) -> ``"cs on this model: AUC 0.812 · NSS 1.234 · LCC 0.456"``.

    The headline scores of each successful (model, method) among ``model_ids``.
    """
    results = run.results
    rows = results[results["model_id"].astype(str).isin(set(map(str, model_ids)))
                   & (results["status"] == OK) & results["metric"].isin(HEADLINE_METRICS)]
    values = {(str(r.model_id), r.method, r.metric): r.value for r in rows.itertuples()}
    captions = {}
    for model_id, method in {(m, k) for m, k, _ in values}:
        shown = [f"{metric.upper()} {values[model_id, method, metric]:.3f}"
                 for metric in HEADLINE_METRICS if (model_id, method, metric) in values]
        captions[model_id, method] = f"{method} on this model: " + " · ".join(shown)
    return captions


def model_maps(run: LoadedRun, model, captions: dict[tuple[str, str], str]) -> list[ViewerMap]:
    """A viewer's choices for one model: every stored method map, the ground truth, the points.

    ``captions``: :func:`score_captions` of the run.
    """
    stored = run.vertex_maps(model.id)
    maps = [ViewerMap(label, stored[label],
                      caption=captions.get((str(model.id), label),
                                           f"{label}: not scored on this model"))
            for label in run.methods if label in stored]
    if model.ground_truth is not None:
        maps.append(ViewerMap(GROUND_TRUTH, model.ground_truth,
                              caption="ground-truth map (from the selected points)"))
    if model.participants:
        selected = np.unique(np.concatenate(model.participants))
        caption = (f"{len(selected)} vertices selected by {len(model.participants)} "
                   "participants")
    elif model.positive_vertices is not None:
        selected = np.unique(model.positive_vertices)
        caption = f"{len(selected)} selected vertices"
    else:
        selected = None
    if selected is not None:
        maps.append(ViewerMap(SELECTED_POINTS, points=selected, caption=caption))
    return maps


@reused_for_run(maps=True)
def viewers_section(run: LoadedRun, model_ids: Sequence[str] | None = None) -> str:
    """The "3-D maps" section: one viewer per model (default: the first of each class)."""
    ids = ([str(m) for m in model_ids] if model_ids
           else choose_models(run, max_models=max(1, len(run.classes))))
    budget = int(np.clip(PAGE_VERTEX_BUDGET // max(1, len(ids)), MIN_SHAPE_VERTICES,
                         DISPLAY_MAX_VERTICES))
    captions = score_captions(run, ids)
    parts = ['<h2 id="3-d-maps">3-D maps</h2>',
             '<p class="note">Choose a map for each view; the two views share one camera. '
             f"{DECIMATION_NOTE}</p>"]
    for k, model_id in enumerate(ids):
        try:
            model = run.load_model(model_id)
        except (OSError, ValueError, KeyError) as exc:
            parts.append(f'<p class="note">model {html.escape(model_id)}: not shown '
                         f"({html.escape(str(exc))})</p>")
            continue
        maps = model_maps(run, model, captions)
        if not any(m.values is not None for m in maps):
            parts.append(f'<p class="note">model {html.escape(model_id)}: no stored map</p>')
            continue
        scene = scene_data(model.vertices, model.faces, maps, max_vertices=budget)
        title = model_id if model.class_name in model_id else f"{model_id} ({model.class_name})"
        parts.append(viewer_html(f"scene-{k}", f"model {title}", scene))
    return "\n".join(parts)


def _insert_before(body: str, anchor: str, section: str) -> str:
    marker = f'<h2 id="{anchor}">'
    return body.replace(marker, section + "\n" + marker, 1) if marker in body else (
        body + "\n" + section)


def _agreement_class(heading: str) -> str:
    return "heat" if heading.startswith(AGREEMENT_HEADING) else ""


def write_html_report(run: LoadedRun, index_md: str | Path,
                      model_ids: Sequence[str] | None = None, *, viewers: bool = True) -> Path:
    """Write ``index.html`` beside a run's ``index.md`` (written by ``write_report``).

    Parameters
    ----------
    run : LoadedRun
    index_md : path
        The run's ``index.md``.
    model_ids : sequence of str, optional
        Models of the 3-D viewers (default: the first model of each class).
    viewers : bool
        Include the 3-D viewers.

    Returns
    -------
    Path of ``index.html``.
    """
    index_md = Path(index_md)
    present = [m for m in HEADLINE_METRICS if not run.scores(m).empty]
    charts = {}
    if "auc" in present:
        charts[CHART_FIGURES["auc"]] = metric_chart(run, "auc", "chart-auc")
    others = [metric_chart(run, m, f"chart-{m}") for m in present if m != "auc"]
    if others:
        charts[CHART_FIGURES["nss"]] = "\n".join(others)
    body = markdown_to_html(index_md.read_text(encoding="utf-8"), index_md.parent,
                            replace_images=charts, table_classes=_agreement_class)
    if viewers:
        body = _insert_before(body, "see-also", viewers_section(run, model_ids))
    return write_html(index_md.with_suffix(".html"), f"Benchmark report: {run.name}", body,
                      viewers=viewers)


def write_markdown_html(index_md: str | Path, title: str) -> Path:
    """``index.html`` of any report's ``index.md``: sortable tables, embedded figures."""
    index_md = Path(index_md)
    body = markdown_to_html(index_md.read_text(encoding="utf-8"), index_md.parent)
    return write_html(index_md.with_suffix(".html"), title, body)


__all__ = ["write_html_report", "write_markdown_html"]
