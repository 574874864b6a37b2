"""``manifest.json``: everything needed to say what a run was and to redo it.

Package version and git commit, dependency versions, the dataset (spec,
options, checksum, classes, model ids), every method with all its
parameters, the seed, the execution settings, start and end time and the
machine (:mod:`benchmarks.runs.machine`: CPU, numpy's SIMD level, BLAS, numba's target).
"""

from __future__ import annotations

import json
import subprocess
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path
from typing import Any

from benchmarks import __version__
from benchmarks.runs.machine import installed_versions, machine
from benchmarks.runs.specs import MethodSpec
from datasets.io import write_json
from datasets.model import Dataset

DEPENDENCIES = (
    "numpy", "scipy", "scikit-learn", "trimesh", "pandas", "matplotlib", "joblib", "tqdm",
    "numba", "tvb-gdist", "spams-bin", "potpourri3d", "pyarrow", "dask", "distributed",
)
REPO = Path(__file__).resolve().parents[2]


def git_commit(repo: Path = REPO) -> str:
    """``HEAD``'s hash with ``+dirty`` when the tree has changes; ``"unknown"`` outside git."""
    def git(*args: str) -> str:
        return subprocess.run(
            ["git", "-C", str(repo), *args], capture_output=True, text=True, check=True,
            timeout=10,
        ).stdout.strip()

    try:
        commit = git("rev-parse", "HEAD")
        dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return commit + ("+dirty" if dirty else "")


def build_manifest(
    *,
    run_name: str,
    dataset: Dataset,
    dataset_spec: str,
    dataset_options: dict[str, Any],
    checksum: str,
    model_ids: Sequence[str],
    specs: Sequence[MethodSpec],
    seed: int,
    settings: dict[str, Any],
    started: datetime,
    previous: dict[str, Any] | None = None,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The manifest of a run that starts now (``finished`` is added at the end).

    When resuming (``previous`` given), the first start time is kept under
    ``first_started``.
    """
    methods = [
        {"label": s.label, "kind": s.kind, "name": s.name, "params": s.resolved_params(seed)}
        for s in specs
    ]
    manifest: dict[str, Any] = {
        "run": run_name,
        "pcsal_version": __version__,
        "git_commit": git_commit(),
        "dependencies": installed_versions(DEPENDENCIES),
        "dataset": {
            "name": dataset.name,
            "spec": dataset_spec or dataset.name,
            "options": dataset_options,
            "checksum": checksum,
            "description": dataset.describe(),
            "classes": list(dataset.classes),
            "n_models": len(model_ids),
            "no_human_baseline": dataset.no_human_baseline,
            "derived_positives": dataset.derived_positives,
            "published_not_applicable": dataset.published_not_applicable,
            "split_leakage": dataset.split_leakage,
        },
        "model_ids": list(model_ids),
        "methods": methods,
        "seed": seed,
        "settings": settings,
        "started": started.isoformat(timespec="seconds"),
        "finished": None,
        "machine": machine(),
    }
    if previous is not None:
        manifest["first_started"] = previous.get("first_started", previous.get("started"))
    if extra:
        manifest.update(extra)
    return manifest


def write_manifest(run_dir: Path, manifest: dict[str, Any]) -> Path:
    return write_json(Path(run_dir) / "manifest.json", manifest, indent=2, default=str)


def read_manifest(run_dir: str | Path) -> dict[str, Any]:
    """Parse ``run_dir/manifest.json``.

    Raises
    ------
    FileNotFoundError
        No manifest there.
    """
    path = Path(run_dir) / "manifest.json"
    if not path.is_file():
        raise FileNotFoundError(f"{run_dir}: not a run folder (no manifest.json)")
    with open(path) as handle:
        return json.load(handle)
