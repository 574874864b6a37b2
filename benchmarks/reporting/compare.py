"""Regression tracking: baseline files and comparing a run against one.

A baseline (``reports/baselines/<name>.json``) holds, per method and
metric, the per-model scores of a reference run and their mean, plus the
dataset's name and checksum. :func:`compare_run` recomputes the means of the
current run over the baseline's models and flags every score that dropped by
more than the tolerance, every method or model that is missing, and a run of
another dataset. A metric of :data:`metrics.LOWER_IS_BETTER` (KLD, EMD) is
worse when it rises; every other one when it drops.

Two thresholds, kept apart:

* the **regression threshold** (``tolerance``, :data:`DEFAULT_TOLERANCE`): a mean
  that drops by more fails the comparison;
* the **cross-machine tolerance** (:data:`CROSS_MACHINE_TOLERANCE`): a mean within
  it of the baseline's is the baseline's score reproduced (status ``same``), the
  round-off another CPU, BLAS or library build leaves on the maps. A run from
  another machine (the manifests' :mod:`~benchmarks.runs.machine` records differ)
  is still compared; the comparison says where the machines differ.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from benchmarks.reporting.tables import HEADLINE_METRICS
from benchmarks.runs.machine import numerical_differences
from benchmarks.runs.run_folder import LoadedRun
from datasets.io import InputError, write_json
from metrics import LOWER_IS_BETTER

BASELINE_FORMAT = "pcsal-baseline/1"
DEFAULT_TOLERANCE = 0.005
"""Regression threshold: the largest drop of a mean score (metric units) that still passes."""

CROSS_MACHINE_TOLERANCE = 5e-4
"""Largest |change| of a mean score that is round-off of another machine, not a change.

Measured: ``pcsal reproduce --no-sweep`` on the synthetic benchmark on an AVX-512 machine
with its defaults, and again with numpy's SIMD dispatch off (its X86_V2 baseline), numba
compiled for a generic CPU and one BLAS thread. 303 of the 360 (method, model, metric)
scores were identical or within 1e-13; Tao and Liu moved on the rounded boxes (a few
vertices of near-tied maps): per model up to 1.4e-4 AUC, 9.0e-4 NSS, 9.7e-5 LCC, and
their means by 5.8e-6 AUC, 6.3e-5 NSS, 6.0e-6 LCC. 5e-4 is 8x the largest mean change,
half the last digit a report prints (3 decimals) and a tenth of the regression threshold."""


def make_baseline(run: LoadedRun, metrics: tuple[str, ...] = HEADLINE_METRICS) -> dict[str, Any]:
    """The baseline of a run: per-method, per-metric per-model scores and means."""
    methods: dict[str, Any] = {}
    for method in run.methods:
        entry: dict[str, Any] = {"means": {}, "models": {}}
        for metric in metrics:
            scores = run.scores(metric)
            scores = scores[scores["method"] == method]
            if scores.empty:
                continue
            entry["means"][metric] = float(scores["value"].mean())
            entry["models"][metric] = dict(zip(scores["model_id"], map(float, scores["value"]),
                                               strict=True))
        if entry["means"]:
            methods[method] = entry
    dataset = run.manifest["dataset"]
    return {
        "format": BASELINE_FORMAT,
        "run": run.name,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "pcsal_version": run.manifest.get("pcsal_version"),
        "git_commit": run.manifest.get("git_commit"),
        "dataset": {key: dataset.get(key) for key in ("name", "spec", "options", "checksum")},
        "seed": run.manifest.get("seed"),
        "machine": run.manifest.get("machine"),
        "metrics": list(metrics),
        "methods": methods,
    }


def write_baseline(baseline: dict[str, Any], path: str | Path) -> Path:
    return write_json(path, baseline, indent=1, sort_keys=True)


def read_baseline(path: str | Path) -> dict[str, Any]:
    """Parse a baseline file.

    Raises
    ------
    InputError
        Missing file, not JSON, or not a pcsal baseline.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such baseline file")
    try:
        with open(path) as handle:
            baseline = json.load(handle)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not a JSON file ({exc})") from exc
    if not isinstance(baseline, dict) or baseline.get("format") != BASELINE_FORMAT:
        raise InputError(f"{path}: not a pcsal baseline (expected format {BASELINE_FORMAT!r})")
    dataset, methods = baseline.get("dataset"), baseline.get("methods")
    if not isinstance(dataset, dict) or not {"name", "checksum"} <= set(dataset):
        raise InputError(f"{path}: baseline has no dataset name and checksum")
    if not isinstance(methods, dict) or not all(
        isinstance(entry, dict) and isinstance(entry.get("models"), dict)
        for entry in methods.values()
    ):
        raise InputError(f"{path}: baseline has no per-model scores under 'methods'")
    return baseline


@dataclass
class Comparison:
    """Outcome of :func:`compare_run`.

    Attributes
    ----------
    table : DataFrame
        One row per (method, metric): baseline, current, delta (current -
        baseline), models compared, status (``same``: within the cross-machine
        tolerance; ``ok``: moved, within the regression threshold; ``better``,
        ``WORSE``, ``MISSING``, ``new``).
    problems : list of str
        Everything that makes the comparison fail, in words.
    machine_differences : list of str
        Where the run's machine differs from the baseline's (not a failure).
    """

    table: pd.DataFrame
    problems: list[str] = field(default_factory=list)
    machine_differences: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return not self.problems


def compare_run(run: LoadedRun, baseline: dict[str, Any], tolerance: float = DEFAULT_TOLERANCE,
                subset: bool = False,
                cross_machine_tolerance: float = CROSS_MACHINE_TOLERANCE) -> Comparison:
    """Compare a run's scores with a baseline.

    Parameters
    ----------
    run : LoadedRun
    baseline : dict
        From :func:`read_baseline`.
    tolerance : float
        A mean may drop by at most this much (absolute, metric units).
    subset : bool
        Compare only the methods and models the run has (a quick check on a
        few models); by default every baseline method and model must be
        there.
    cross_machine_tolerance : float
        A mean within this of the baseline's is reproduced (status ``same``); must not
        exceed ``tolerance``.

    Returns
    -------
    Comparison
    """
    if tolerance < 0 or not np.isfinite(tolerance):
        raise ValueError(f"tolerance: expected a finite number >= 0, got {tolerance}")
    if not 0 <= cross_machine_tolerance <= tolerance:
        raise ValueError(f"cross-machine tolerance: expected a number in [0, tolerance "
                         f"{tolerance}], got {cross_machine_tolerance}")
    problems: list[str] = []
    ours, theirs = run.manifest["dataset"], baseline["dataset"]
    if (ours["name"], ours["checksum"]) != (theirs["name"], theirs["checksum"]):
        problems.append(
            f"different dataset: run {run.name} is {ours['name']!r} (checksum "
            f"{ours['checksum']}), the baseline is {theirs['name']!r} (checksum "
            f"{theirs['checksum']})"
        )
    rows = []
    for method, entry in baseline["methods"].items():
        if not subset and method not in run.methods:
            problems.append(f"{method}: in the baseline but not in run {run.name}")
            rows.extend({"method": method, "metric": metric, "models": 0, "baseline": np.nan,
                         "current": np.nan, "delta": np.nan, "status": "MISSING"}
                        for metric in entry["models"])
            continue
        for metric, per_model in entry["models"].items():
            scores = run.scores(metric)
            current = scores[scores["method"] == method].set_index("model_id")["value"]
            if subset and current.empty:
                continue
            wanted = [m for m in per_model if m in current.index] if subset else list(per_model)
            missing = [m for m in wanted if m not in current.index]
            row = {"method": method, "metric": metric, "models": len(wanted) - len(missing)}
            if missing or not wanted:
                problems.append(
                    f"{method} / {metric}: {len(missing)} of the baseline's models have no "
                    f"score in run {run.name} (e.g. {', '.join(missing[:5])})"
                    if missing else f"{method} / {metric}: no model in common with the baseline"
                )
                rows.append({**row, "baseline": np.nan, "current": np.nan, "delta": np.nan,
                             "status": "MISSING"})
                continue
            before = float(np.mean([per_model[m] for m in wanted]))
            now = float(current.loc[wanted].mean())
            delta = now - before
            gain = -delta if metric in LOWER_IS_BETTER else delta
            status = "same" if abs(delta) <= cross_machine_tolerance else "ok"
            if gain < -tolerance:
                status = "WORSE"
                moved = "rose" if metric in LOWER_IS_BETTER else "dropped"
                problems.append(
                    f"{method} / {metric}: {now:.4f} vs baseline {before:.4f} "
                    f"({moved} {abs(delta):.4f} > tolerance {tolerance})"
                )
            elif gain > tolerance:
                status = "better"
            rows.append({**row, "baseline": before, "current": now, "delta": delta,
                         "status": status})
    if not subset:
        extra = [m for m in run.methods if m not in baseline["methods"]]
        for method in extra:
            rows.append({"method": method, "metric": "", "models": 0, "baseline": np.nan,
                         "current": np.nan, "delta": np.nan, "status": "new"})
    if subset and not rows:
        problems.append(f"run {run.name} has no method in common with the baseline")
    table = pd.DataFrame(rows, columns=["method", "metric", "baseline", "current", "delta",
                                        "models", "status"])
    return Comparison(table, problems,
                      numerical_differences(run.manifest.get("machine"), baseline.get("machine")))
