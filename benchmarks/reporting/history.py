"""The history of scores: one line per (run, method) with the headline scores.

Every run appends its lines, so scores can be followed across versions and
commits (``pcsal plot --history``). A run appends to the user's own history
(:func:`default_history_path`, in the data directory), so a first run leaves
a clone of the repository clean; the committed ``reports/history.csv``
changes only when asked (``pcsal run --history``).
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import pandas as pd

from benchmarks.reporting.tables import HEADLINE_METRICS, summary_table
from benchmarks.runs.run_folder import LoadedRun
from datasets.io.storage import data_home

HISTORY_COLUMNS = ["date", "version", "commit", "run", "dataset", "checksum", "method",
                   "models", *HEADLINE_METRICS]


def default_history_path() -> Path:
    """The user's history: ``history.csv`` in :func:`datasets.io.storage.data_home`."""
    return data_home() / "history.csv"


def history_rows(run: LoadedRun) -> pd.DataFrame:
    """The lines a run contributes: its per-method means of the headline metrics."""
    summary = summary_table(run)
    manifest = run.manifest
    rows = pd.DataFrame({
        "date": manifest.get("finished") or manifest.get("started"),
        "version": manifest.get("pcsal_version"),
        "commit": manifest.get("git_commit"),
        "run": run.name,
        "dataset": manifest["dataset"]["name"],
        "checksum": manifest["dataset"]["checksum"],
        "method": summary.index,
        "models": summary["models"].to_numpy(),
        **{metric: summary[f"{metric} mean"].round(6).to_numpy() for metric in HEADLINE_METRICS},
    })
    return rows[HISTORY_COLUMNS]


def append_history(run: LoadedRun, path: str | Path) -> Path:
    """Append the run's lines to ``path`` (created with a header when new).

    Lines are appended in one ``write`` call with ``O_APPEND``, so runs
    finishing at the same time do not interleave lines.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = history_rows(run)
    new_file = not path.exists() or path.stat().st_size == 0
    text = rows.to_csv(index=False, header=new_file, quoting=csv.QUOTE_MINIMAL)
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, text.encode())
    finally:
        os.close(fd)
    return path


def read_history(path: str | Path) -> pd.DataFrame:
    """The history table (``FileNotFoundError`` when there is none yet)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no history yet (it is written by pcsal run)")
    return pd.read_csv(path, dtype={"commit": str, "version": str, "run": str})
