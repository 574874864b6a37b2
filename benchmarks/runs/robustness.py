"""The robustness suite: scores and map stability of methods as their input degrades.

One robustness run is a set of ordinary runs (:func:`benchmarks.runs.runner.run_benchmark`,
so cache, resume, ``jobs`` and Dask come with them), one per perturbation
level, in ``<run>/levels/``::

    levels/clean/            the unperturbed dataset: every axis's reference level
    levels/noise-0.3/        Gaussian noise, σ = 0.3 x mean nearest-neighbour distance
    levels/subsample-0.25/   a quarter of the points kept
    levels/resample-5000/    5000 area-uniform surface samples instead of the vertices
    levels/scan/             K range scans of every model (ids ``<id>.scan<j>``)
    levels/rotation-3/       the third random rotation

and ``<run>/results.csv``: every level's tidy rows (:data:`ROBUSTNESS_COLUMNS`,
the run format plus ``axis`` and ``level``) and the stability rows
(metrics ``stability_pearson`` and ``stability_spearman``, see
:mod:`metrics.stability`).

Levels: ``noise`` σ fraction (clean: 0), ``subsample`` fraction kept (clean:
1), ``resample`` number of surface samples (clean: 0, the vertices), ``scan``
the viewpoint 1..K (clean: 0, the whole mesh), ``rotation`` the rotation
1..K (clean: 0). Every axis includes its clean level, whose rows are the
clean run's.

Scores are against the ground truth carried onto the perturbed input: on
the vertices for noise, subsampling, resampling and rotation (a map made on
other points is carried back to the vertices first, as in any run), on the
scan's points for scans. Stability compares a perturbed map with the same
method's clean map at corresponding points: the vertices (one to one), or,
for a scan, each scan point against the clean map at its hit vertex.
Stability needs no ground truth, so it is computed on datasets without one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from benchmarks.runs.cache import MapCache
from benchmarks.runs.manifest import build_manifest, write_manifest
from benchmarks.runs.run_folder import (
    FAILED,
    OK,
    RESULT_COLUMNS,
    LoadedRun,
    load_run,
    write_results,
)
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import MethodSpec
from datasets import get_dataset
from datasets.model import Dataset
from datasets.range_scans import RangeScanDataset
from datasets.rotations import RotatedDataset, random_rotations
from metrics.stability import map_stability, values_at_vertices

AXES = ("noise", "subsample", "resample", "scan", "rotation")
CLEAN_LEVEL = {"noise": 0.0, "subsample": 1.0, "resample": 0.0, "scan": 0.0, "rotation": 0.0}
ROBUSTNESS_COLUMNS = [*RESULT_COLUMNS, "axis", "level"]
CLEAN = "clean"
DEFAULT_SCAN_RESOLUTION = 64


@dataclass(frozen=True)
class RobustnessPlan:
    """Which perturbation levels to run.

    Attributes
    ----------
    noise : tuple of float
        σ of Gaussian noise as fractions (>= 0) of the mean nearest-neighbour distance.
    subsample : tuple of float
        Fractions of the points kept, in (0, 1].
    resample : tuple of int
        Numbers of area-uniform surface samples (>= 1) used instead of the vertices.
    scans : int or None
        Range scans per model (>= 1), None for none.
    rotations : int or None
        Random rigid rotations (>= 1), None for none.
    scan_resolution : int
        Pixels along each side of a scan's image (:func:`datasets.range_scans.scan_mesh`).
    depth_noise : float
        Depth noise of the scans, fraction of the pixel size.

    Raises
    ------
    ValueError
        A bad level (negative noise, a subsample fraction outside (0, 1],
        0 scans, ...), or no axis at all.
    """

    noise: tuple[float, ...] = ()
    subsample: tuple[float, ...] = ()
    resample: tuple[int, ...] = ()
    scans: int | None = None
    rotations: int | None = None
    scan_resolution: int = DEFAULT_SCAN_RESOLUTION
    depth_noise: float = 0.0

    def __post_init__(self) -> None:
        for value in self.noise:
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"noise level {value!r}: σ must be a finite fraction >= 0 of "
                                 "the mean nearest-neighbour distance")
        for value in self.subsample:
            if not 0 < value <= 1:
                raise ValueError(f"subsample level {value!r}: the fraction of points kept must "
                                 "be in (0, 1]")
        for value in self.resample:
            if int(value) != value or value < 1:
                raise ValueError(f"resample level {value!r}: the number of surface samples must "
                                 "be a whole number >= 1")
        for name in ("scans", "rotations"):
            value = getattr(self, name)
            if value is not None and (int(value) != value or value < 1):
                raise ValueError(f"{name}: {value!r} {name} per model; give a whole number "
                                 f">= 1 (or leave --{name} out)")
        if int(self.scan_resolution) != self.scan_resolution or self.scan_resolution < 2:
            raise ValueError(f"scan resolution must be a whole number of pixels >= 2, got "
                             f"{self.scan_resolution!r}")
        if not (np.isfinite(self.depth_noise) and self.depth_noise >= 0):
            raise ValueError(f"depth noise must be a finite fraction >= 0, got "
                             f"{self.depth_noise!r}")
        if not self.axes:
            raise ValueError("robustness: no perturbation given (use --noise, --subsample, "
                             "--resample, --scans or --rotations)")

    @property
    def axes(self) -> list[str]:
        """The requested axes, in :data:`AXES` order."""
        given = {"noise": self.noise, "subsample": self.subsample, "resample": self.resample,
                 "scan": self.scans, "rotation": self.rotations}
        return [axis for axis in AXES if given[axis]]

    def levels(self) -> list[tuple[str, float]]:
        """(axis, level) of every perturbed level, clean levels excluded, in order."""
        out: list[tuple[str, float]] = []
        for axis, values in (("noise", self.noise), ("subsample", self.subsample),
                             ("resample", self.resample)):
            out += [(axis, float(v)) for v in dict.fromkeys(values) if v != CLEAN_LEVEL[axis]]
        out += [("scan", float(j)) for j in range(1, (self.scans or 0) + 1)]
        out += [("rotation", float(j)) for j in range(1, (self.rotations or 0) + 1)]
        return out


def level_folder(axis: str, level: float) -> str:
    """Sub-run folder of a level under ``levels/`` (all scans share ``scan``)."""
    if level == CLEAN_LEVEL[axis]:
        return CLEAN
    return "scan" if axis == "scan" else f"{axis}-{level:g}"


def level_dataset(dataset_spec: str, axis: str, level: float, *, plan: RobustnessPlan,
                  seed: int) -> tuple[Dataset, dict[str, Any]]:
    """The dataset a level runs on (for ``scan``, all K views at once) and its options.

    The options are those of :func:`datasets.get_dataset` that rebuild it, so
    that the level's run folder can be reloaded; scans and rotations are not
    expressible so, and say what they are under ``derived`` (which
    ``get_dataset`` refuses, rather than rebuilding the clean dataset).
    """
    if level == CLEAN_LEVEL[axis]:
        options: dict[str, Any] = {}
    elif axis == "noise":
        options = {"noise": level, "seed": seed}
    elif axis == "subsample":
        options = {"subsample": level, "seed": seed}
    elif axis == "resample":
        options = {"points": "surface", "n_points": int(level), "seed": seed}
    else:
        base = get_dataset(dataset_spec)
        if axis == "scan":
            dataset: Dataset = RangeScanDataset(
                base, int(plan.scans), resolution=plan.scan_resolution,
                depth_noise=plan.depth_noise, seed=seed)
        else:
            rotation = random_rotations(int(plan.rotations), seed)[int(level) - 1]
            dataset = RotatedDataset(base, rotation)
        return dataset, {"derived": dataset.derivation()}
    return get_dataset(dataset_spec, **options), options


def _stability_rows(clean: LoadedRun, perturbed: LoadedRun, dataset: Dataset,
                    labels: Sequence[str]) -> list[dict[str, Any]]:
    """Stability rows of every (model, method) with a map in both runs.

    For scans the clean map is read at each scan point's hit vertex.
    """
    rows = []
    params = (perturbed.results.drop_duplicates("method").set_index("method")["params"]
              if len(perturbed.results) else pd.Series(dtype=str))
    for model_id in perturbed.model_ids:
        maps = perturbed.vertex_maps(model_id)
        if not maps:
            continue
        if isinstance(dataset, RangeScanDataset):
            base_id, _ = dataset.scan_of(model_id)
            hit_vertices = dataset.hit_vertices(model_id)
        else:
            base_id, hit_vertices = model_id, None
        clean_maps = clean.vertex_maps(base_id)
        class_name = dataset.class_of(model_id)
        for label in labels:
            if label not in maps or label not in clean_maps:
                continue
            reference = clean_maps[label]
            if hit_vertices is not None:
                reference = values_at_vertices(reference, hit_vertices)
            for metric, value in map_stability(reference, maps[label]).items():
                rows.append({"run": perturbed.name, "model_id": model_id, "class": class_name,
                             "method": label, "params": params.get(label, ""),
                             "seed": perturbed.manifest["seed"], "metric": metric,
                             "value": value, "seconds": 0.0, "cached": False, "status": OK,
                             "error": ""})
    return rows


def _level_rows(clean: LoadedRun, run: LoadedRun, dataset: Dataset, *, labels: Sequence[str],
                axis: str, level: float) -> pd.DataFrame:
    """A level's score and stability rows with ``axis`` and ``level``.

    Scan rows get their base model id and their view as the level.
    """
    rows = pd.concat([run.results, pd.DataFrame(_stability_rows(clean, run, dataset, labels),
                                                columns=RESULT_COLUMNS)], ignore_index=True)
    rows["axis"] = axis
    rows["level"] = float(level)
    if isinstance(dataset, RangeScanDataset) and len(rows):
        split = rows["model_id"].map(dataset.scan_of)
        rows["model_id"] = split.map(lambda pair: pair[0])
        rows["level"] = split.map(lambda pair: float(pair[1]))
    return rows[ROBUSTNESS_COLUMNS]


@dataclass
class RobustnessSummary:
    """What :func:`run_robustness` did."""

    run_dir: Path
    results: pd.DataFrame
    failures: pd.DataFrame

    def describe(self) -> str:
        ok = self.results[self.results["status"] == OK]
        lines = [f"robustness {self.run_dir.name}: {ok['model_id'].nunique()} models, "
                 f"{ok['method'].nunique()} methods, axes "
                 f"{', '.join(dict.fromkeys(self.results['axis']))}"]
        if len(self.failures):
            lines.append(f"{len(self.failures)} failure(s):")
            lines.extend(f"  {r.axis} {r.level:g} model {r.model_id} / {r.method}: {r.error}"
                         for r in self.failures.head(20).itertuples())
        return "\n".join(lines)


def run_robustness(
    dataset_spec: str,
    specs: Sequence[MethodSpec],
    run_dir: str | Path,
    plan: RobustnessPlan,
    *,
    model_ids: Sequence[str] | None = None,
    seed: int = 0,
    jobs: int = 1,
    backend: str = "joblib",
    scheduler: str | None = None,
    cache: MapCache | None = None,
    progress: bool = True,
) -> RobustnessSummary:
    """Run ``specs`` on every level of ``plan`` and write ``<run_dir>/results.csv``.

    Parameters
    ----------
    dataset_spec : str
        As :func:`datasets.get_dataset` (without point options: the plan
        sets them per level).
    specs : sequence of MethodSpec
        Methods or ``file:`` maps with one map each; ``hs`` has none and is refused.
    run_dir : path
        The robustness run folder; rerunning resumes every level.
    plan : RobustnessPlan
    model_ids, seed, jobs, backend, scheduler, cache, progress
        As :func:`benchmarks.runs.runner.run_benchmark`; ``seed`` also seeds the
        perturbations (noise, subsampling, resampling, rotations, scan depth noise).

    Returns
    -------
    RobustnessSummary
    """
    if any(spec.kind == "human" for spec in specs):
        raise ValueError("method hs: the human baseline has no map, so it has no stability; "
                         "leave it out of a robustness run")
    if any(spec.kind == "file" for spec in specs):
        raise ValueError("file: maps are fixed files; they cannot be recomputed on perturbed "
                         "input, so they have no place in a robustness run")
    run_dir = Path(run_dir)
    labels = [spec.label for spec in specs]
    base = get_dataset(dataset_spec)
    ids = list(base.ids) if model_ids is None else list(model_ids)
    common = dict(seed=seed, jobs=jobs, backend=backend, scheduler=scheduler, cache=cache,
                  progress=progress)
    # every level's dataset before the first map, so that a bad level fails at once
    levels: dict[str, tuple[str, float, Dataset, dict[str, Any]]] = {}
    for axis, level in plan.levels():
        folder = level_folder(axis, level)
        if folder not in levels and folder != CLEAN:
            levels[folder] = (axis, level,
                              *level_dataset(dataset_spec, axis, level, plan=plan, seed=seed))
    started = datetime.now(UTC)
    clean_summary = run_benchmark(base, specs, run_dir / "levels" / CLEAN,
                                  dataset_spec=dataset_spec, model_ids=model_ids, **common)
    clean = load_run(clean_summary.run_dir)
    parts = [_level_rows(clean, clean, base, labels=labels, axis=axis, level=CLEAN_LEVEL[axis])
             for axis in plan.axes]
    for folder, (axis, level, dataset, options) in levels.items():
        level_ids = model_ids
        if model_ids is not None and isinstance(dataset, RangeScanDataset):
            wanted = set(model_ids)
            level_ids = [i for i in dataset.ids if dataset.scan_of(i)[0] in wanted]
        summary = run_benchmark(dataset, specs, run_dir / "levels" / folder,
                                dataset_spec=dataset_spec, dataset_options=options,
                                model_ids=level_ids, **common)
        parts.append(_level_rows(clean, load_run(summary.run_dir), dataset, labels=labels,
                                 axis=axis, level=level))
    results = pd.concat(parts, ignore_index=True)
    results["run"] = run_dir.name
    write_results(run_dir, results)
    manifest = build_manifest(
        run_name=run_dir.name, dataset=base, dataset_spec=dataset_spec, dataset_options={},
        checksum=base.checksum(), model_ids=ids, specs=specs, seed=seed,
        settings={"jobs": jobs, "backend": backend, "scheduler": scheduler},
        started=started, extra={"robustness": {**asdict(plan), "axes": plan.axes}},
    )
    manifest["finished"] = datetime.now(UTC).isoformat(timespec="seconds")
    write_manifest(run_dir, manifest)
    return RobustnessSummary(run_dir, results, results[results["status"] == FAILED])


def read_robustness(run: str | Path) -> pd.DataFrame:
    """``results.csv`` of a robustness run, with ``level`` as float.

    Raises
    ------
    FileNotFoundError
        Not a robustness run folder.
    """
    loaded = load_run(run)
    if "robustness" not in loaded.manifest:
        raise FileNotFoundError(f"{run}: not a robustness run (its manifest has no plan)")
    results = loaded.results.copy()
    results["level"] = results["level"].astype(float)
    return results

