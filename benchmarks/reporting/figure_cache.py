"""Skip redrawing a report figure whose inputs have not changed.

Drawing and saving the report's matplotlib figures is most of the time of a
report (a resumed ``pcsal reproduce`` spends it redrawing figures identical to
the ones on disk). The figures are byte-for-byte reproducible
(:func:`benchmarks.figures.files.save_figure`), so a figure made from the
same inputs by the same code is the same file. :func:`reused_when_unchanged`
wraps a plot function ``plot(data, stem, **options) -> [png, svg]``: it keys
the call on the pickled inputs, the source of the plotting module, the
matplotlib version and its rc parameters, and records the sha256 of the files
written under that key in ``<map cache>/figures/`` (``$PCSAL_CACHE_DIR``, see
:func:`datasets.io.storage.cache_home`). A later call with the same key
whose files still hold those bytes returns their paths without drawing.
:func:`reused_files` is the same for any drawing keyed by its caller (the
report's qualitative grids, keyed on the run's maps). :func:`reused_table`
does the same for a table computed from a run's stored maps (the agreement
between maps: every pair of maps of every model correlated), which a resumed
run would otherwise recompute from the same files. :func:`reused_for_run`
does it for any function of a run (Table 1 with its rank-sum tests, the
summary, the sweep grids, the HTML charts and 3-D viewers): keyed on the
run's results (every cell), the manifest entries a report reads (methods,
models, dataset), optionally its stored maps, the arguments, the sources of
the code that computes it and the versions of numpy, pandas, scipy and
matplotlib; the value is pickled.
**[choice]** The record lives in the user's cache, not in the report folder,
so reports stay exactly what they were.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import json
import pickle
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import pandas as pd

from benchmarks.runs.manifest import read_manifest
from datasets.io import atomic_write, write_json
from datasets.io.storage import cache_home
from saliency._kernel_cache import sources_hash

PlotFunction = Callable[..., list[Path]]

#: the manifest entries a report's tables, charts and viewers read (the rest, e.g. the start
#: and end times a resumed run rewrites, only go into the report's header)
RUN_CONTENT = ("methods", "model_ids", "dataset")
#: the code a function of a run depends on besides its own module **[choice]**: the run
#: reader (scores, maps), the reporting and figure code with the published reference data
#: and the viewer's assets, the metric names
RUN_CODE_PACKAGES = ("benchmarks/runs", "benchmarks/reporting", "benchmarks/figures", "metrics")
#: whose versions can change a computed table or chart
RUN_LIBRARIES = ("numpy", "pandas", "scipy", "matplotlib")


def _file_digest(path: Path) -> str | None:
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None


@functools.cache
def _source_digest(module_name: str) -> str:
    module = importlib.import_module(module_name)
    return hashlib.sha256(Path(module.__file__).read_bytes()).hexdigest()


def _drawing_code(digest: Any, module_names: tuple[str, ...]) -> None:
    """Feed the sources of ``module_names``, matplotlib's version and rcParams to ``digest``."""
    for name in module_names:
        digest.update(_source_digest(name).encode())
    digest.update(matplotlib.__version__.encode())
    digest.update(repr(sorted((k, repr(v)) for k, v in matplotlib.rcParams.items())).encode())


def figure_key(plot: PlotFunction, args: tuple, kwargs: dict[str, Any]) -> str:
    """sha256 of what a plot call's files depend on (its inputs, its code, matplotlib)."""
    digest = hashlib.sha256()
    digest.update(f"{plot.__module__}.{plot.__qualname__}".encode())
    _drawing_code(digest, (plot.__module__,))
    digest.update(pickle.dumps((args, sorted(kwargs.items())), protocol=4))
    return digest.hexdigest()


def _stored_maps(digest: Any, run_dir: Path) -> None:
    """Feed the names and bytes of the run's stored maps (``maps/*.npz``) to ``digest``."""
    for path in sorted((Path(run_dir) / "maps").glob("*.npz")):
        digest.update(path.name.encode())
        digest.update(hashlib.sha256(path.read_bytes()).digest())


def qualitative_key(run_dir: Path, model_ids: Sequence[str] | None) -> str:
    """sha256 of what a run's qualitative grids depend on.

    The run's stored maps (``maps/*.npz``, bytes), its dataset checksum and
    methods, the models asked for, and the drawing code
    (``benchmarks.figures.qualitative`` and ``render``, matplotlib).
    """
    manifest = read_manifest(run_dir)
    digest = hashlib.sha256(json.dumps(
        [manifest["dataset"]["checksum"], manifest.get("methods"),
         None if model_ids is None else list(model_ids)], default=str).encode())
    _drawing_code(digest, ("benchmarks.figures.qualitative", "benchmarks.figures.render"))
    _stored_maps(digest, run_dir)
    return digest.hexdigest()


def maps_table_key(run_dir: Path, name: str, labels: Sequence[str], model_ids: Sequence[str],
                   module_names: tuple[str, ...]) -> str:
    """sha256 of what table ``name`` of a run's maps depends on: the stored maps (bytes),
    the method ``labels`` and ``model_ids`` in their order, and the sources of
    ``module_names`` (the code that computes it)."""
    digest = hashlib.sha256(json.dumps([name, list(labels), list(model_ids)]).encode())
    for module_name in module_names:
        digest.update(_source_digest(module_name).encode())
    _stored_maps(digest, run_dir)
    return digest.hexdigest()


@functools.cache
def _run_code_digest() -> str:
    """sha256 of every file under :data:`RUN_CODE_PACKAGES` (sources, reference data, assets)."""
    root = Path(__file__).resolve().parents[2]
    digest = hashlib.sha256()
    for package in RUN_CODE_PACKAGES:
        digest.update(f"{package}={sources_hash(root / package, '*')}".encode())
    for name in RUN_LIBRARIES:
        module = sys.modules.get(name) or importlib.import_module(name)
        digest.update(f"{name}={module.__version__}".encode())
    return digest.hexdigest()


def run_key(run: Any, name: str, arguments: tuple, *, maps: bool = False) -> str:
    """sha256 of what function ``name`` of a run (``LoadedRun``) computes from.

    The run's results (``LoadedRun.results_digest``: every cell, hashed once per
    run read), its manifest's
    :data:`RUN_CONTENT`, ``arguments`` (pickled), the code
    (:func:`_run_code_digest`) and, with ``maps``, the stored maps' bytes.
    """
    digest = hashlib.sha256(name.encode())
    digest.update(_run_code_digest().encode())
    digest.update(run.results_digest.encode())
    digest.update(json.dumps([run.manifest.get(k) for k in RUN_CONTENT], sort_keys=True,
                             default=str).encode())
    digest.update(pickle.dumps(arguments, protocol=4))
    if maps:
        _stored_maps(digest, run.path)
    return digest.hexdigest()


def reused_value(key: str, compute: Callable[[], Any]) -> Any:
    """``compute()``, or the value pickled for ``key`` by an earlier call.

    ``key`` must identify everything the value depends on (:func:`run_key`).
    A record that cannot be read back (truncated, written by other library
    versions) is recomputed and replaced.
    """
    record = cache_home() / "values" / f"{key}.pickle"
    if record.is_file():
        try:
            return pickle.loads(record.read_bytes())
        except Exception:  # any unreadable record is recomputed
            pass
    value = compute()
    record.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(record, "wb") as handle:
        pickle.dump(value, handle, protocol=pickle.HIGHEST_PROTOCOL)
    return value


def reused_for_run(*, maps: bool = False) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Decorate ``function(run, *args, **kwargs)``: reuse its value while its inputs are the same.

    ``maps``: the function also reads the run's stored maps (and, through
    the manifest's dataset, its models).
    """
    def decorate(function: Callable[..., Any]) -> Callable[..., Any]:
        name = f"{function.__module__}.{function.__qualname__}"

        @functools.wraps(function)
        def wrapper(run: Any, *args: Any, **kwargs: Any) -> Any:
            key = run_key(run, name, (args, sorted(kwargs.items())), maps=maps)
            return reused_value(key, lambda: function(run, *args, **kwargs))

        return wrapper

    return decorate


def reused_table(key: str, compute: Callable[[], pd.DataFrame]) -> pd.DataFrame:
    """``compute()``, or the float table recorded for ``key`` (exactly: floats as JSON reprs).

    ``key`` must identify everything the table depends on
    (:func:`maps_table_key`); the table has float cells and string labels.
    """
    record = cache_home() / "tables" / f"{key}.json"
    if record.is_file():
        stored = json.loads(record.read_text())
        table = pd.DataFrame(stored["data"], index=stored["index"], columns=stored["columns"],
                             dtype=np.float64)
        table.index.name = stored["index_name"]
        return table
    table = compute()
    write_json(record, {"index": list(table.index), "columns": list(table.columns),
                        "index_name": table.index.name,
                        "data": table.to_numpy(dtype=np.float64).tolist()})
    return table


def reused_files(key: str, folder: Path, draw: Callable[[], list[Path]]) -> list[Path]:
    """The files ``draw()`` writes into ``folder``, or the ones already there for ``key``.

    ``key`` must identify everything the files depend on. When a record for it
    exists and every file it names still holds the recorded bytes, the files
    are returned without calling ``draw``; otherwise ``draw`` runs and its files
    are recorded.
    """
    record = cache_home() / "figures" / f"{key}.json"
    if record.is_file():
        written = json.loads(record.read_text())
        paths = [folder / name for name in written]
        if all(_file_digest(path) == written[path.name] for path in paths):
            return paths
    paths = draw()
    write_json(record, {path.name: _file_digest(path) for path in paths
                        if path.parent == folder})
    return paths


def reused_when_unchanged(plot: PlotFunction) -> PlotFunction:
    """Decorate ``plot(data, stem, **options)``: skip it when its files are already current."""

    @functools.wraps(plot)
    def wrapper(data: Any, stem: str | Path, *args: Any, **kwargs: Any) -> list[Path]:
        try:
            key = figure_key(plot, (Path(stem).name, data, *args), kwargs)
        except (pickle.PicklingError, TypeError, AttributeError):
            return plot(data, stem, *args, **kwargs)
        return reused_files(key, Path(stem).parent,
                            lambda: plot(data, stem, *args, **kwargs))

    return wrapper
