"""The run folder: its files, its rows, resuming into it, and reading a run back.

A run lives in one folder (``reports/runs/<RUN>/``)::

    manifest.json            what ran, on what, with which versions (benchmarks.runs.manifest)
    reference_histogram.csv  the matching histogram (mean of all ground-truth histograms)
    parts/<id>.csv           one model's rows, written as soon as the model is done
    maps/<id>.npz            that model's vertex maps, one array per method label
    results.csv              every part, in dataset order (and results.parquet with pyarrow)

Rows are tidy: one per (model, method, metric) with the columns of
:data:`RESULT_COLUMNS`; ``status`` is :data:`OK`, :data:`FAILED` (one row
with the error) or :data:`UNSCORED` (a dataset without ground truth). This
module writes and reads those files (:func:`save_model_part`,
:func:`write_results`, :func:`load_run`) and says what an existing folder
leaves to do (:func:`resume_state`, :func:`pending_specs`); what is computed
is :mod:`benchmarks.runs.evaluation`'s, the order of the work
:mod:`benchmarks.runs.runner`'s.
"""

from __future__ import annotations

import functools
import hashlib
import re
import shutil
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import metrics
from benchmarks.runs import requirements
from benchmarks.runs.manifest import read_manifest
from benchmarks.runs.specs import MethodSpec
from datasets.io import atomic_write
from datasets.model import Dataset, Model

RESULT_COLUMNS = [
    "run",
    "model_id",
    "class",
    "method",
    "params",
    "seed",
    "metric",
    "value",
    "seconds",
    "cached",
    "status",
    "error",
]
OK, FAILED, UNSCORED = "ok", "failed", "unscored"
DEFAULT_SCORING = {"metrics": list(metrics.PROTOCOL_METRICS), "weighting": "area"}
"""What a run scores when nothing else is asked (and what a manifest without ``scoring`` did)."""
MANIFEST = "manifest.json"
RESULTS = "results.csv"
REFERENCE_HISTOGRAM = "reference_histogram.csv"


def model_file_stem(model_id: str) -> str:
    """A file name for a model id (the id itself when it is a safe name)."""
    if re.fullmatch(r"[A-Za-z0-9._-]{1,100}", model_id) and not model_id.startswith("."):
        return model_id
    return "id-" + hashlib.sha256(model_id.encode()).hexdigest()[:16]


def part_path(run_dir: Path, model_id: str) -> Path:
    """``parts/<id>.csv``: the rows of one model."""
    return run_dir / "parts" / f"{model_file_stem(model_id)}.csv"


def maps_path(run_dir: Path, model_id: str) -> Path:
    """``maps/<id>.npz``: the vertex maps of one model."""
    return run_dir / "maps" / f"{model_file_stem(model_id)}.npz"


def read_rows(path: Path) -> pd.DataFrame:
    """A part or ``results.csv`` as written (ids and errors as text, empty values NaN)."""
    return pd.read_csv(path, dtype={"model_id": str, "method": str, "error": str},
                       keep_default_na=False, na_values={"value": ["", "nan", "NaN"]})


def _write_table(path: Path, table: pd.DataFrame) -> None:
    with atomic_write(path) as handle:
        table.to_csv(handle, index=False)


def _read_maps(path: Path) -> dict[str, np.ndarray]:
    if not path.exists():
        return {}
    with np.load(path) as stored:
        return {key: stored[key] for key in stored.files}


def _write_maps(path: Path, maps: dict[str, np.ndarray]) -> None:
    with atomic_write(path, "wb") as handle:
        np.savez_compressed(handle, **maps)


def save_model_part(run_dir: Path, model_id: str, *, rows: list[dict[str, Any]],
                    maps: dict[str, np.ndarray], labels: Sequence[str]) -> pd.DataFrame:
    """Merge a model's new rows and maps into its part files (atomically); return its rows.

    Parameters
    ----------
    run_dir : Path
    model_id : str
    rows : list of dict
        Rows with every column of :data:`RESULT_COLUMNS` but ``run`` (the folder's name).
    maps : dict label -> (V,) float32
        New vertex maps; stored maps of other labels are kept.
    labels : sequence of str
        The run's method labels, the order of the part's rows (others after them).
    """
    new = pd.DataFrame(rows, columns=RESULT_COLUMNS[1:])
    new.insert(0, "run", run_dir.name)
    part = part_path(run_dir, model_id)
    if part.exists():
        old = read_rows(part)
        old = old[~old["method"].isin(new["method"])]
        new = pd.concat([old, new], ignore_index=True)
    order = {label: i for i, label in enumerate(labels)}
    new = new.sort_values("method", key=lambda s: s.map(order).fillna(len(order)), kind="stable")
    if maps:
        stored = maps_path(run_dir, model_id)
        _write_maps(stored, {**_read_maps(stored), **maps})
    _write_table(part, new[RESULT_COLUMNS])
    return new


def write_results(run_dir: Path, results: pd.DataFrame) -> list[Path]:
    """``results.csv`` and, when pyarrow is installed (``pcsal[parquet]``), ``results.parquet``."""
    written = [run_dir / RESULTS]
    _write_table(written[0], results)
    if not requirements.installed("pyarrow"):
        return written
    with atomic_write(run_dir / "results.parquet", "wb") as handle:
        results.to_parquet(handle, index=False)
    written.append(run_dir / "results.parquet")
    return written


def write_reference_histogram(run_dir: Path, reference: np.ndarray) -> Path:
    """``reference_histogram.csv``: the (100,) matching histogram of the run."""
    path = run_dir / REFERENCE_HISTOGRAM
    with atomic_write(path) as handle:
        np.savetxt(handle, reference, header="density (100 bins on [0,1])", fmt="%.10g")
    return path


# ----------------------------------------------------------------------------- resuming


@dataclass(frozen=True)
class ResumeState:
    """What an existing run folder brings to a new run into it.

    Attributes
    ----------
    previous : dict or None
        Its manifest (None: a new folder).
    stale : bool
        Its rows were made by other code, another seed or other metrics, and
        were discarded.
    checksum : str
        The dataset's checksum, which the folder's run (if any) shares.
    code_versions : dict
        The method and metric code versions the new run records.
    """

    previous: dict[str, Any] | None
    stale: bool
    checksum: str
    code_versions: dict[str, str]


def resume_state(run_dir: Path, *, dataset: Dataset, code_versions: dict[str, str], seed: int,
                 scoring: dict[str, Any]) -> ResumeState:
    """Read the run already in ``run_dir`` and discard its parts and maps when stale.

    Raises
    ------
    ValueError
        ``run_dir`` holds a run of another dataset (another checksum).
    """
    checksum = dataset.cached_checksum()
    previous = read_manifest(run_dir) if (run_dir / MANIFEST).exists() else None
    if previous is not None and previous["dataset"]["checksum"] != checksum:
        raise ValueError(
            f"{run_dir}: holds a run of dataset {previous['dataset']['name']!r} "
            f"(checksum {previous['dataset']['checksum']}), not of {dataset.name!r} "
            f"(checksum {checksum}); choose another run name"
        )
    stale = previous is not None and (
        previous.get("code_versions") != code_versions or previous.get("seed") != seed
        or previous.get("scoring", DEFAULT_SCORING) != scoring
    )
    if stale:  # rows made by other code must not be mixed with new ones
        for folder in ("parts", "maps"):
            shutil.rmtree(run_dir / folder, ignore_errors=True)
    return ResumeState(previous, stale, checksum, code_versions)


def pending_specs(done: pd.DataFrame | None, specs: Sequence[MethodSpec]) -> list[MethodSpec]:
    """Specs not yet scored successfully in a model's part (``done``; None: no part yet)."""
    if done is None:
        return list(specs)
    ok = set(done.loc[done["status"].isin([OK, UNSCORED]), "method"])
    return [spec for spec in specs if spec.label not in ok]


def read_model_part(run_dir: Path, model_id: str) -> pd.DataFrame | None:
    """A model's rows so far (None: no part yet)."""
    part = part_path(run_dir, model_id)
    return read_rows(part) if part.exists() else None


# ----------------------------------------------------------------------------- reading back


@dataclass
class LoadedRun:
    """A run folder read back by :func:`load_run`.

    Attributes
    ----------
    path : Path
    manifest : dict
    results : DataFrame
        Tidy rows (:data:`RESULT_COLUMNS`).
    """

    path: Path
    manifest: dict[str, Any]
    results: pd.DataFrame
    _dataset: Dataset | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def name(self) -> str:
        return self.path.name

    @functools.cached_property
    def results_digest(self) -> str:
        """sha256 of the results' column names, dtypes and every cell
        (``pandas.util.hash_pandas_object``), computed once: what the report's
        reused values are keyed on (:func:`benchmarks.reporting.figure_cache.run_key`)."""
        digest = hashlib.sha256(repr([list(map(str, self.results.columns)),
                                      [str(t) for t in self.results.dtypes]]).encode())
        digest.update(pd.util.hash_pandas_object(self.results, index=True).to_numpy().tobytes())
        return digest.hexdigest()

    @property
    def methods(self) -> list[str]:
        """Method labels in the order they were given."""
        return [spec["label"] for spec in self.manifest["methods"]]

    @property
    def model_ids(self) -> list[str]:
        return list(self.manifest["model_ids"])

    @property
    def classes(self) -> list[str]:
        """Classes of the run's models, in the dataset's order."""
        present = set(self.results["class"])
        return [c for c in self.manifest["dataset"]["classes"] if c in present]

    def scores(self, metric: str = "auc") -> pd.DataFrame:
        """Successful rows of one metric: columns model_id, class, method, value."""
        rows = self.results[(self.results["metric"] == metric) & (self.results["status"] == OK)]
        return rows[["model_id", "class", "method", "value"]].reset_index(drop=True)

    def vertex_map(self, model_id: str, method: str) -> np.ndarray:
        """The (V,) vertex map ``method`` (a label) gave ``model_id``, float64.

        Raises
        ------
        KeyError
            No map stored for that model and method (it failed, or is HS,
            which has no single map).
        """
        maps = _read_maps(maps_path(self.path, model_id))
        if method not in maps:
            raise KeyError(f"run {self.name}: no map of {method!r} for model {model_id!r}")
        return maps[method].astype(np.float64)

    def vertex_maps(self, model_id: str) -> dict[str, np.ndarray]:
        """Every stored vertex map of ``model_id`` (label -> (V,) float64)."""
        maps = _read_maps(maps_path(self.path, model_id))
        return {key: value.astype(np.float64) for key, value in maps.items()}

    def dataset(self) -> Dataset:
        """The run's dataset, rebuilt once from the manifest (for geometry in figures)."""
        if self._dataset is None:
            from datasets import get_dataset

            info = self.manifest["dataset"]
            self._dataset = get_dataset(info["spec"], **info.get("options", {}))
        return self._dataset

    def load_model(self, model_id: str) -> Model:
        return self.dataset().load(model_id)


def load_run(path: str | Path) -> LoadedRun:
    """Read a run folder written by :func:`benchmarks.runs.runner.run_benchmark`.

    Raises
    ------
    FileNotFoundError
        ``path`` is not a run folder (no ``manifest.json`` or ``results.csv``).
    """
    path = Path(path)
    for name in (MANIFEST, RESULTS):
        if not (path / name).is_file():
            raise FileNotFoundError(f"{path}: not a run folder (no {name})")
    return LoadedRun(path, read_manifest(path), read_rows(path / RESULTS))
