"""Qualitative grid figures from a run: one row per model, one column per method.

The paper's evidence is mostly pictures (Figs. 3–9): the same shape coloured
by each fusion operator, a row of λ values, methods side by side, clean vs
noisy. :func:`qualitative_grid` draws them from a run folder written by
:func:`benchmarks.runs.runner.run_benchmark`:

* a run of several methods: one column per method label (ground truth first,
  when the dataset has one; HS has no map and gets no column);
* a sweep of one parameter (``scs:lam=0.1`` … ``scs:lam=0.9``): one column
  per setting, titled by what varies (``lam=0.1``);
* a sweep over two or more parameters (``pcsal sweep``'s λ x fusion grid):
  one figure per parameter, the others held at the method's default
  (:func:`sweep_slices`: the fusion operators at λ = 0.9 as in Fig. 3, the λ
  values with the product fusion as in Fig. 5);
* a folder holding several run folders (e.g. one per noise level, Fig. 9):
  every run's methods side by side, titled by the dataset options that
  differ between the runs.

Maps are drawn on each model's vertices (meshes as shaded faces, clouds as
splats) with :mod:`benchmarks.figures.render`, one shared colour bar per figure, by
default from the viewpoint that shows most of the model's ground truth.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from benchmarks.figures.files import save_figure
from benchmarks.figures.render import (
    BEST,
    Panel,
    View,
    best_view,
    figure_size,
    render_grid,
    view_label,
)

GROUND_TRUTH = "ground truth"
#: Models drawn when none are named: the first model of each class, in order.
DEFAULT_MAX_MODELS = 4
ROWS_PER_FIGURE = 4
QUALITATIVE_PANEL = (240, 240)


class RunLike(Protocol):
    """What :func:`qualitative_figures` needs of a run (a ``LoadedRun``)."""

    path: Path
    manifest: dict[str, Any]

    @property
    def name(self) -> str: ...

    @property
    def methods(self) -> list[str]: ...

    @property
    def model_ids(self) -> list[str]: ...

    def vertex_maps(self, model_id: str) -> dict[str, np.ndarray]: ...

    def load_model(self, model_id: str): ...


@dataclass(frozen=True)
class Column:
    """One column of a grid: a method label of one run (or that run's ground truth)."""

    run: RunLike
    method: str
    title: str


def _split_label(label: str) -> tuple[str, dict[str, str]]:
    """``"scs:lam=0.1,fusion=sum"`` -> ``("scs", {"lam": "0.1", "fusion": "sum"})``."""
    name, _, params = label.partition(":")
    pairs = (item.partition("=") for item in params.split(",") if item)
    return name, {key: value for key, _, value in pairs}


def method_titles(labels: Sequence[str]) -> list[str]:
    """Column titles for method labels: for a sweep of one method, only what varies.

    ``["scs:lam=0.1", "scs:lam=0.9"]`` gives ``["lam=0.1", "lam=0.9"]``;
    labels of different methods are kept as they are.
    """
    parsed = [_split_label(label) for label in labels]
    names = {name for name, _ in parsed}
    if len(labels) < 2 or len(names) != 1 or any(":" in name for name in names):
        return list(labels)
    keys = sorted({key for _, params in parsed for key in params})
    varying = [k for k in keys if len({params.get(k) for _, params in parsed}) > 1]
    titles = []
    for name, params in parsed:
        shown = [f"{k}={params[k]}" for k in varying if k in params]
        titles.append(", ".join(shown) if shown else f"{name} (defaults)")
    return titles


def _same_value(a: str, b: str) -> bool:
    try:
        return float(a) == float(b)
    except ValueError:
        return a.lower() == b.lower()


def _defaults(method: str) -> dict[str, str]:
    """A registered method's default parameters as strings (empty if it is not registered)."""
    from saliency import make_method

    try:
        params = make_method(method).get_params()
    except ValueError:
        return {}
    return {key: str(value) for key, value in params.items()}


def sweep_slices(labels: Sequence[str]) -> list[tuple[str, list[str]]]:
    """Split a multi-parameter sweep of one method into one-parameter series.

    A λ x fusion grid (``scs:fusion=sum,lam=0.1`` …) is too wide for one
    figure; the paper shows one parameter at a time (Fig. 3: the fusion
    operators at λ = 0.9; Fig. 5: the λ values at the default fusion). For
    each varying parameter, the other varying ones are held at the method's
    default when the sweep has it, else at their first value.

    Returns
    -------
    list of (name, labels)
        ``name`` is the varying parameter (``""`` when there is nothing to
        split: different methods, or a single varying parameter).
    """
    parsed = [_split_label(label) for label in labels]
    names = {name for name, _ in parsed}
    keys = sorted({key for _, params in parsed for key in params})
    varying = [k for k in keys if len({params.get(k) for _, params in parsed}) > 1]
    if len(names) != 1 or len(varying) < 2:
        return [("", list(labels))]
    defaults = _defaults(names.pop())
    held = {}
    for key in varying:
        values = [params.get(key) for _, params in parsed]
        wanted = defaults.get(key)
        matching = [v for v in values if v is not None and wanted is not None
                    and _same_value(v, wanted)]
        held[key] = matching[0] if matching else values[0]
    slices = []
    for key in varying:
        chosen = [
            label for label, (_, params) in zip(labels, parsed, strict=True)
            if all(params.get(other) == held[other] for other in varying if other != key)
        ]
        slices.append((key, chosen))
    return slices


def _dataset_tags(runs: Sequence[RunLike]) -> list[str]:
    """Per run, the dataset options that differ between ``runs`` (else the run's name)."""
    options = [r.manifest.get("dataset", {}).get("options", {}) or {} for r in runs]
    keys = sorted({key for opts in options for key in opts})
    varying = [k for k in keys if len({repr(opts.get(k)) for opts in options}) > 1]
    if not varying:
        return [r.name for r in runs]
    return [", ".join(f"{k}={opts.get(k)}" for k in varying) for opts in options]


def choose_models(run: RunLike, max_models: int = DEFAULT_MAX_MODELS) -> list[str]:
    """A few models to draw: the first of each class in the run's order, then the next ones.

    Classes come from the run's ``results`` table (column ``class``) when it
    has one; otherwise the first ``max_models`` ids are taken.
    """
    if max_models < 1:
        raise ValueError(f"max_models {max_models!r}: expected at least 1")
    ids = list(run.model_ids)
    results = getattr(run, "results", None)
    if results is None or "class" not in results:
        return ids[:max_models]
    class_of = dict(zip(results["model_id"].astype(str), results["class"], strict=False))
    firsts, seen = [], set()
    for model_id in ids:
        if class_of.get(model_id) not in seen:
            seen.add(class_of.get(model_id))
            firsts.append(model_id)
    rest = [m for m in ids if m not in firsts]
    return (firsts + rest)[:max_models]


def grid_columns(
    runs: Sequence[RunLike],
    model_ids: Sequence[str],
    *,
    methods: Sequence[str] | None = None,
    ground_truth: bool = True,
) -> list[Column]:
    """The columns of a grid: ground truth first (when wanted), then each run's methods.

    A method label with no stored map for any of ``model_ids`` (HS, or a
    method that failed everywhere) gets no column. With several runs the
    titles start with the dataset options that tell the runs apart.

    Raises
    ------
    ValueError
        A name in ``methods`` that a run does not have, or nothing to draw.
    """
    tags = _dataset_tags(runs) if len(runs) > 1 else [""]
    columns: list[Column] = []
    for run, tag in zip(runs, tags, strict=True):
        wanted = list(methods) if methods is not None else run.methods
        unknown = sorted(set(wanted) - set(run.methods))
        if unknown:
            raise ValueError(
                f"methods: {', '.join(unknown)} not in run {run.name} "
                f"(its methods: {', '.join(run.methods)})"
            )
        stored = set()
        for model_id in model_ids:
            stored.update(run.vertex_maps(model_id))
        labels = [m for m in wanted if m in stored]
        if ground_truth and run is runs[0]:
            columns.append(Column(run, GROUND_TRUTH, GROUND_TRUTH))
        for label, title in zip(labels, method_titles(labels), strict=True):
            columns.append(Column(run, label, f"{tag}: {title}" if tag else title))
    if not any(c.method != GROUND_TRUTH for c in columns):
        raise ValueError(
            f"run {runs[0].name} holds no vertex maps for models {', '.join(model_ids)}; "
            "nothing to draw"
        )
    return columns


def _output_paths(out_path: Path, n_pages: int) -> list[Path]:
    if n_pages == 1:
        return [out_path]
    return [out_path.with_name(f"{out_path.stem}-{k}.png") for k in range(1, n_pages + 1)]


def qualitative_figures(
    runs: Sequence[RunLike],
    out_path: str | os.PathLike,
    *,
    model_ids: Sequence[str] | None = None,
    methods: Sequence[str] | None = None,
    views: Sequence[View] = (BEST,),
    ground_truth: bool = True,
    max_models: int = DEFAULT_MAX_MODELS,
    rows_per_figure: int = ROWS_PER_FIGURE,
    panel: tuple[int, int] = QUALITATIVE_PANEL,
    **options,
) -> list[Path]:
    """Grid figures (PNG) of models x methods for one run, or several runs side by side.

    Parameters
    ----------
    runs : sequence of run objects (:class:`benchmarks.runs.run_folder.LoadedRun`)
        One run: columns are its methods. Several (a sweep over dataset
        options, e.g. noise): columns are each run's methods in turn.
    out_path : path
        A ``.png`` file, or a folder (``qualitative.png`` inside it). With
        more pages than one, ``-1``, ``-2``, … are appended to the stem.
    model_ids : sequence of str, optional
        Models (rows) to draw; default :func:`choose_models` on the first run.
    methods : sequence of str, optional
        Method labels to draw (default: every label with stored maps).
    views : sequence of views
        Each model gets one row per view (see :func:`benchmarks.figures.render.parse_view`).
        The default ``"best"`` picks, per model, the viewpoint that shows the
        most of its ground truth (else of its first map):
        :func:`benchmarks.figures.render.best_view`.
    ground_truth : bool
        Add a ground-truth column first when the dataset has one.
    max_models : int
        How many models :func:`choose_models` picks when ``model_ids`` is None.
    rows_per_figure : int
        Rows per PNG; more rows go to further pages.
    panel : (int, int)
        Panel size in pixels.
    **options
        Passed to :func:`benchmarks.figures.render.render_grid` (``cmap``, ``up``, ...).

    Returns
    -------
    list of Path
        The PNG files written, in page order.
    """
    if not runs:
        raise ValueError("runs: expected at least one run")
    if rows_per_figure < 1:
        raise ValueError(f"rows_per_figure {rows_per_figure!r}: expected at least 1")
    if not views:
        raise ValueError("views: expected at least one view")
    first = runs[0]
    if model_ids is None:
        model_ids = choose_models(first, max_models)
    model_ids = [str(m) for m in model_ids]
    for run in runs:
        missing = [m for m in model_ids if m not in run.model_ids]
        if missing:
            raise ValueError(f"models {', '.join(missing)} are not in run {run.name}")
    if not model_ids:
        raise ValueError("model_ids: expected at least one model")
    models = {(run.name, m): run.load_model(m) for run in runs for m in model_ids}
    has_truth = any(models[first.name, m].ground_truth is not None for m in model_ids)
    out_path = Path(out_path)
    if out_path.suffix.lower() != ".png":
        out_path = out_path / "qualitative.png"
    series = [("", methods)]
    if methods is None and len(runs) == 1:
        series = sweep_slices(first.methods)
    paths = []
    for key, labels in series:
        columns = grid_columns(runs, model_ids, methods=labels,
                               ground_truth=ground_truth and has_truth)
        target = out_path.with_name(f"{out_path.stem}-{key}.png") if key else out_path
        heading = " + ".join(run.name for run in runs) + ": saliency maps"
        if key:
            held = {k: v for k, v in _split_label(labels[0])[1].items() if k != key}
            heading += f", {key} series" + "".join(f", {k}={v}" for k, v in held.items())
        paths += _draw_series(columns, models, model_ids, views, target, heading,
                              rows_per_figure, panel, options)
    return paths


def _best_view(model, cells, up: str) -> View:
    """Resolve ``"best"`` for one model: the view that shows most of its ground truth,
    else of its first map; ``"front"`` when the model has neither."""
    if model.ground_truth is not None:
        return best_view(model.vertices, model.faces, model.ground_truth, up=up)
    for shape, values in cells:
        if values is not None:
            return best_view(shape.vertices, shape.faces, values, up=up)
    return "front"


def _draw_series(columns, models, model_ids, views, out_path, heading, rows_per_figure, panel,
                 options) -> list[Path]:
    """Pages of one grid (rows = models x views, columns = ``columns``)."""
    first = columns[0].run
    rows, labels = [], []
    for model_id in model_ids:
        maps = {c.run.name: c.run.vertex_maps(model_id) for c in columns}
        cells = []
        for column in columns:
            model = models[column.run.name, model_id]
            values = (model.ground_truth if column.method == GROUND_TRUTH
                      else maps[column.run.name].get(column.method))
            cells.append((model, values))
        for view in views:
            shown = (_best_view(models[first.name, model_id], cells, options.get("up", "y"))
                     if view == BEST else view)
            rows.append([None if values is None else
                         Panel(model.vertices, model.faces, values, shown)
                         for model, values in cells])
            class_name = models[first.name, model_id].class_name
            label = model_id if class_name in model_id else f"{model_id} ({class_name})"
            labels.append(f"{label}, {view_label(shown)}" if len(views) > 1 else label)
    titles = [c.title for c in columns]
    pages = range(0, len(rows), rows_per_figure)
    paths = _output_paths(out_path, len(pages))
    for k, (start, path) in enumerate(zip(pages, paths, strict=True)):
        page_rows = rows[start:start + rows_per_figure]
        suffix = f" ({k + 1}/{len(paths)})" if len(paths) > 1 else ""
        figure = render_grid(
            page_rows,
            column_titles=titles,
            row_labels=labels[start:start + rows_per_figure],
            title=f"{heading}{suffix}",
            size=figure_size(len(page_rows), len(columns), panel, row_labels=True),
            **options,
        )
        save_figure(figure, path)
    return paths


def _runs_in(path: Path) -> list:
    """The run at ``path``, or the run folders directly inside it (a sweep), sorted by name."""
    from benchmarks.runs.run_folder import load_run

    if (path / "manifest.json").is_file():
        return [load_run(path)]
    if not path.is_dir():
        raise FileNotFoundError(f"{path}: no such run folder")
    runs = [load_run(p) for p in sorted(path.iterdir()) if (p / "manifest.json").is_file()]
    if not runs:
        raise FileNotFoundError(f"{path}: not a run folder, and holds no run folders")
    return runs


def qualitative_grid(
    run_dir: str | os.PathLike,
    model_ids: Sequence[str] | None = None,
    out_path: str | os.PathLike | None = None,
    **options,
) -> list[Path]:
    """Grid figures for a run folder (or a folder of runs): rows = models, columns = methods.

    Parameters
    ----------
    run_dir : path
        A run folder written by ``pcsal run``/``pcsal sweep``, or a folder
        whose sub-folders are runs (columns then span the runs).
    model_ids : sequence of str, optional
        Models to draw (default: the first of each class, up to 4).
    out_path : path, optional
        PNG file or folder; default ``<run_dir>/figures/qualitative.png``.
    **options
        See :func:`qualitative_figures`.

    Returns
    -------
    list of Path
        The PNG files written.
    """
    run_dir = Path(run_dir)
    runs = _runs_in(run_dir)
    target = Path(out_path) if out_path is not None else run_dir / "figures" / "qualitative.png"
    return qualitative_figures(runs, target, model_ids=model_ids, **options)

