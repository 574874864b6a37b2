"""The benchmark runner: method specs x dataset -> tidy per-model scores.

A run lives in one folder (``reports/runs/<RUN>/``)::

    manifest.json            what ran, on what, with which versions (benchmarks.runs.manifest)
    reference_histogram.csv  the matching histogram (mean of all ground-truth histograms)
    parts/<id>.csv           one model's rows, written as soon as the model is done
    maps/<id>.npz            that model's vertex maps, one array per method label
    results.csv              every part, in dataset order (and results.parquet with pyarrow)

Rows are tidy: one per (model, method, metric) with the columns of
:data:`RESULT_COLUMNS`. Which metrics: ``metrics`` of :func:`run_benchmark`
(default the protocol's ``auc, nss, lcc``, which give every key of
:func:`metrics.score`); the distribution metrics (``cc, sim, kld, ig,
auc_judd, emd``) add one row each, weighted by vertex area unless
``weighting="uniform"``. A method that fails on a model gives one row with
``status="failed"`` and the error, and the run goes on. Rerunning into the
same folder skips every (model, method) already scored, so an interrupted
run resumes; method maps come from a content-addressed cache
(:mod:`benchmarks.runs.cache`), so rescoring recomputes no map.
"""

from __future__ import annotations

import functools
import hashlib
import re
import shutil
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

import metrics
from benchmarks.runs.cache import MapCache, cache_key, code_version
from benchmarks.runs.cross_validation import FoldSpecs, check_not_trained_on
from benchmarks.runs.manifest import build_manifest, read_manifest, write_manifest
from benchmarks.runs.specs import GOLD, HUMAN, MethodSpec
from benchmarks.runs.warm_up import warm_up, warm_up_in_workers
from datasets.io import InputError, atomic_write, read_val
from datasets.model import Dataset, Model
from metrics.domains import face_values_to_vertices, n_faces_of, triangle_faces
from metrics.protocols import DEFAULT_PROTOCOL, PROTOCOLS, Protocol, get_protocol
from metrics.surface import WEIGHTINGS, Weighting
from saliency import METHODS, SaliencyMethod, make_method
from saliency.geometry import ShapeGeometry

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
BACKENDS = ("joblib", "dask")


@dataclass
class ModelTask:
    """Everything a worker needs to score one model (picklable).

    ``reference`` is None for a dataset without ground truth: maps are then
    computed and stored but not scored. ``metrics``: names from
    :data:`metrics.METRIC_NAMES`; ``weighting``: the distribution metrics'
    vertex weights; ``scoring_protocol``: how they are scored
    (:mod:`metrics.protocols`).
    """

    dataset: Dataset
    model_id: str
    specs: list[MethodSpec]
    reference: np.ndarray | None
    seed: int
    cache_root: str
    cache_enabled: bool
    metrics: tuple[str, ...] = metrics.PROTOCOL_METRICS
    weighting: Weighting = "area"
    scoring_protocol: Protocol = PROTOCOLS[DEFAULT_PROTOCOL]

    @property
    def distribution_metrics(self) -> tuple[str, ...]:
        return tuple(m for m in self.metrics if m in metrics.DISTRIBUTION_METRICS)

    @property
    def protocol(self) -> bool:
        """Whether the protocol's metrics (every key of :func:`metrics.score`) are asked."""
        return any(m in metrics.PROTOCOL_METRICS for m in self.metrics)


@dataclass
class ModelOutcome:
    """A worker's answer: the model's rows and its vertex maps (label -> (V,) float32)."""

    model_id: str
    rows: list[dict[str, Any]]
    maps: dict[str, np.ndarray] = field(default_factory=dict)


def _error_text(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def _row(model_id: str, class_name: str, spec: MethodSpec, params_json: str, seed: int,
         metric: str, value: float, seconds: float, cached: bool, status: str = OK,
         error: str = "") -> dict[str, Any]:
    """One tidy result row (without the ``run`` column, added when saved)."""
    return {
        "model_id": model_id,
        "class": class_name,
        "method": spec.label,
        "params": params_json,
        "seed": seed,
        "metric": metric,
        "value": value,
        "seconds": seconds,
        "cached": cached,
        "status": status,
        "error": error,
    }


def _method_point_maps(
    model: Model, specs: list[MethodSpec], seed: int, cache: MapCache,
    geometry: Callable[[], ShapeGeometry],
) -> dict[str, tuple[np.ndarray | BaseException, float, bool]]:
    """Point maps of specs that share one registered method, via the cache.

    Uncached settings are computed together with ``compute_grid``, so a
    sweep reuses whatever the method shares between settings; every method
    gets the model's one :class:`ShapeGeometry` (``geometry()``, built on
    first use), so neighbourhoods, normals and FPFH are computed once per
    model.

    Returns
    -------
    dict label -> (map or the exception raised, seconds, cached)
    """
    name = specs[0].name
    code = code_version(METHODS[name])
    content = model.content_hash()
    out: dict[str, tuple[np.ndarray | BaseException, float, bool]] = {}
    todo: list[tuple[MethodSpec, dict[str, Any], str]] = []
    for spec in specs:
        params = spec.resolved_params(seed)
        key = cache_key(name, params, content, code)
        hit = cache.get(key)
        if hit is not None:
            out[spec.label] = (hit.values, hit.seconds, True)
        else:
            todo.append((spec, params, key))
    if not todo:
        return out
    start = time.perf_counter()
    try:
        shape = geometry()
        if len(todo) == 1:
            method = make_method(name, **todo[0][1])
            maps = [method.compute(model.points, model.point_faces, geometry=shape)]
        else:
            method = make_method(name)
            maps = method.compute_grid(model.points, model.point_faces,
                                       [p for _, p, _ in todo], geometry=shape)
    except Exception as exc:  # a failing method is recorded, the run goes on
        seconds = time.perf_counter() - start
        for spec, _, _ in todo:
            out[spec.label] = (exc, seconds / len(todo), False)
        return out
    seconds = (time.perf_counter() - start) / len(todo)
    for (spec, _, key), point_map in zip(todo, maps, strict=True):
        cache.put(key, point_map, seconds)
        out[spec.label] = (point_map, seconds, False)
    return out


def _human_scores(model: Model, task: ModelTask, cache: MapCache,
                  emd: Callable[[], metrics.EmdSupport | None], name: str = HUMAN,
                  ) -> tuple[dict[str, float], float, bool]:
    """HS (1 vs all) or gold-standard (``name="gold"``, all others vs 1) scores of a model,
    via the cache (keyed by mesh, participants, reference and, when asked, the
    distribution metrics and their weighting).

    Returns
    -------
    (scores, seconds, cached)
    """
    if not model.participants:
        raise ValueError(f"model {model.id}: {name} needs participants' selections")
    digest = hashlib.sha256()
    digest.update(np.ascontiguousarray(model.vertices, dtype=np.float64).tobytes())
    if model.faces is not None:
        digest.update(np.ascontiguousarray(model.faces, dtype=np.int64).tobytes())
    for selected in model.participants:
        digest.update(np.asarray(selected, dtype=np.int64).tobytes() + b"|")
    params: dict[str, Any] = {
        "seed": task.seed,
        "reference": hashlib.sha256(np.asarray(task.reference).tobytes()).hexdigest(),
    }
    if task.distribution_metrics:  # absent otherwise, so protocol-only keys stay as they were
        params.update(distribution=list(task.distribution_metrics), weighting=task.weighting)
    key = cache_key(name, params, digest.hexdigest(), code_version(metrics.human_one_vs_all))
    hit = cache.get_scores(key)
    if hit is not None:
        return hit.values, hit.seconds, True
    start = time.perf_counter()
    scores = metrics.human_one_vs_all(
        model, model.participants, reference=task.reference, seed=task.seed,
        distribution=task.distribution_metrics, weighting=task.weighting, emd=emd(),
        predictor="others" if name == GOLD else "one",
    )
    if not task.protocol:
        scores = {key: scores[key] for key in task.distribution_metrics}
    seconds = time.perf_counter() - start
    cache.put_scores(key, scores, seconds)
    return scores, seconds, False


def _subject_map_scores(model: Model, task: ModelTask, name: str,
                        ) -> tuple[dict[str, float], float, bool]:
    """HS or the gold standard from each participant's own map, under a map protocol.

    Returns
    -------
    (scores, seconds, cached): :meth:`metrics.protocols.Protocol.subject_scores`, not cached.
    """
    start = time.perf_counter()
    scores = task.scoring_protocol.subject_scores(model, task.metrics,
                                                  predictor="others" if name == GOLD else "one")
    return scores, time.perf_counter() - start, False


def _score_rows(
    model: Model, spec: MethodSpec, prediction: np.ndarray, task: ModelTask, seconds: float,
    cached: bool, emd: Callable[[], metrics.EmdSupport | None],
    areas: Callable[[], np.ndarray | None], per: str = "vertices",
) -> list[dict[str, Any]]:
    scores = task.scoring_protocol.score_model(
        model,
        prediction,
        task.metrics,
        per=per,
        weighting=task.weighting,
        reference=task.reference,
        seed=task.seed,
        emd=emd(),
        areas=areas(),
    )
    params_json = spec.params_json(task.seed)
    return [
        _row(model.id, model.class_name, spec, params_json, task.seed, key, float(value),
             seconds, cached)
        for key, value in scores.items()
    ]


def evaluate_model(task: ModelTask) -> ModelOutcome:
    """Compute and score every spec of ``task`` on one model (runs in a worker).

    Failures are caught per spec and returned as ``failed`` rows. Without a
    reference (no ground truth) each spec gives one ``unscored`` row.
    """
    cache = MapCache(task.cache_root, enabled=task.cache_enabled)
    warm_up(task.specs)  # a worker's first model: load the compiled kernels before timing
    try:
        model = task.dataset.load(task.model_id)
        if task.reference is not None and model.ground_truth is None:
            raise ValueError(f"model {task.model_id}: no ground truth to score against")
    except Exception as exc:
        rows = [
            _row(task.model_id, "", spec, spec.params_json(task.seed), task.seed, "", np.nan,
                 0.0, False, FAILED, _error_text(exc))
            for spec in task.specs
        ]
        return ModelOutcome(task.model_id, rows)
    rows: list[dict[str, Any]] = []
    maps: dict[str, np.ndarray] = {}

    def fail(spec: MethodSpec, exc: BaseException, seconds: float = 0.0) -> None:
        rows.append(_row(model.id, model.class_name, spec, spec.params_json(task.seed),
                         task.seed, "", np.nan, seconds, False, FAILED, _error_text(exc)))

    by_method: dict[str, list[MethodSpec]] = {}
    for spec in task.specs:
        if spec.kind == "method":
            by_method.setdefault(spec.name, []).append(spec)
    point_maps: dict[str, tuple[np.ndarray | BaseException, float, bool]] = {}
    # one geometry for every method; a model whose points are invalid raises for each
    geometry = functools.cache(lambda: ShapeGeometry(model.points, model.point_faces))
    # EMD's cells and geodesics, and the vertex areas: once per model, shared by every method
    emd = functools.cache(
        lambda: metrics.emd_support(model, seed=task.seed) if "emd" in task.metrics else None)
    areas = functools.cache(
        lambda: metrics.vertex_weights(model, task.weighting)
        if task.distribution_metrics and task.scoring_protocol.name == DEFAULT_PROTOCOL
        else None)
    for group in by_method.values():
        point_maps.update(_method_point_maps(model, group, task.seed, cache, geometry))

    for spec in task.specs:
        start = time.perf_counter()
        try:
            if spec.kind == "human":
                scores, seconds, cached = (
                    _human_scores(model, task, cache, emd, spec.name)
                    if task.scoring_protocol.name == DEFAULT_PROTOCOL else
                    _subject_map_scores(model, task, spec.name))
                params_json = spec.params_json(task.seed)
                rows.extend(
                    _row(model.id, model.class_name, spec, params_json, task.seed, key,
                         float(value), seconds, cached)
                    for key, value in scores.items()
                )
                continue
            per = "vertices"
            if spec.kind == "published":
                vertex_map = prediction = task.dataset.published_map(model.id, spec.name)
                seconds, cached = time.perf_counter() - start, False
            elif spec.kind == "file":
                prediction = _file_prediction(spec.directory / f"{model.id}.val", model, task)
                per = "faces" if len(prediction) != model.n_vertices else per
                vertex_map = prediction if per == "vertices" else face_values_to_vertices(
                    model.vertices, model.faces, triangle_faces(model), prediction)
                seconds, cached = time.perf_counter() - start, False
            else:
                point_map, seconds, cached = point_maps[spec.label]
                if isinstance(point_map, BaseException):
                    fail(spec, point_map, seconds)
                    continue
                vertex_map = np.asarray(model.to_vertices(point_map), dtype=np.float64)
                prediction = vertex_map
            if task.reference is None:
                rows.append(_row(model.id, model.class_name, spec, spec.params_json(task.seed),
                                 task.seed, "", np.nan, seconds, cached, UNSCORED))
            else:
                rows.extend(_score_rows(model, spec, prediction, task, seconds, cached, emd,
                                        areas, per))
            maps[spec.label] = vertex_map.astype(np.float32)
        except Exception as exc:
            fail(spec, exc, time.perf_counter() - start)
    return ModelOutcome(model.id, rows, maps)


def _file_prediction(path: Path, model: Model, task: ModelTask) -> np.ndarray:
    """A ``file:`` map: one value per vertex or, under a per-face protocol, per face (a face
    count equal to the vertex count is read as faces there)."""
    if task.scoring_protocol.domain != "faces":
        return read_val(path, model.n_vertices)
    values = read_val(path)
    if len(values) not in (model.n_vertices, n_faces_of(model)):
        raise InputError(f"{path}: {len(values)} values, but model {model.id} has "
                         f"{n_faces_of(model)} faces and {model.n_vertices} vertices (protocol "
                         f"{task.scoring_protocol.name} scores one value per face)")
    return values


# ----------------------------------------------------------------------------- run folder


def model_file_stem(model_id: str) -> str:
    """A file name for a model id (the id itself when it is a safe name)."""
    if re.fullmatch(r"[A-Za-z0-9._-]{1,100}", model_id) and not model_id.startswith("."):
        return model_id
    return "id-" + hashlib.sha256(model_id.encode()).hexdigest()[:16]


def _read_part(path: Path) -> pd.DataFrame:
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


def _pending_specs(done: pd.DataFrame | None, specs: Sequence[MethodSpec]) -> list[MethodSpec]:
    """Specs not yet scored successfully in a model's part (``done``; None: no part yet)."""
    if done is None:
        return list(specs)
    ok = set(done.loc[done["status"].isin([OK, UNSCORED]), "method"])
    return [spec for spec in specs if spec.label not in ok]


def _save_outcome(run_dir: Path, run_name: str, outcome: ModelOutcome,
                  specs: Sequence[MethodSpec]) -> pd.DataFrame:
    """Merge a model's new rows and maps into its part files (atomically); return its rows."""
    stem = model_file_stem(outcome.model_id)
    part_path = run_dir / "parts" / f"{stem}.csv"
    maps_path = run_dir / "maps" / f"{stem}.npz"
    new = pd.DataFrame(outcome.rows, columns=RESULT_COLUMNS[1:])
    new.insert(0, "run", run_name)
    if part_path.exists():
        old = _read_part(part_path)
        old = old[~old["method"].isin(new["method"])]
        new = pd.concat([old, new], ignore_index=True)
    order = {spec.label: i for i, spec in enumerate(specs)}
    new = new.sort_values("method", key=lambda s: s.map(order).fillna(len(order)), kind="stable")
    if outcome.maps:
        _write_maps(maps_path, {**_read_maps(maps_path), **outcome.maps})
    _write_table(part_path, new[RESULT_COLUMNS])
    return new


def write_results(run_dir: Path, results: pd.DataFrame) -> list[Path]:
    """``results.csv`` and, when pyarrow is importable, ``results.parquet``."""
    written = [run_dir / "results.csv"]
    _write_table(written[0], results)
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return written
    with atomic_write(run_dir / "results.parquet", "wb") as handle:
        results.to_parquet(handle, index=False)
    written.append(run_dir / "results.parquet")
    return written


# ----------------------------------------------------------------------------- running


def _check_specs(dataset: Dataset, specs: Sequence[MethodSpec], first: Model,
                 model_ids: Sequence[str], protocol: Protocol) -> None:
    for spec in specs:
        if spec.kind == "file":
            missing = [i for i in model_ids if not (spec.directory / f"{i}.val").is_file()]
            if missing:
                shown = ", ".join(missing[:10]) + (" ..." if len(missing) > 10 else "")
                raise InputError(
                    f"method file:{spec.name}: {spec.directory} has no .val map for "
                    f"{len(missing)} of {len(model_ids)} models: {shown}"
                )
        shipped = getattr(dataset, "published_methods", ())
        if spec.kind == "published" and spec.name not in shipped:
            raise ValueError(f"method {spec.label}: dataset {dataset.name!r} ships no such map "
                             f"(it has: {', '.join(shipped) or 'none'})")
        if spec.kind == "human" and protocol.name != DEFAULT_PROTOCOL and not first.subject_maps:
            raise ValueError(f"method {spec.name}: under protocol {protocol.name} the human "
                             "baselines need each participant's own map (subject maps)")
        if spec.kind == "human" and dataset.no_human_baseline:
            raise ValueError(f"method {spec.name}: {dataset.no_human_baseline}")
        if spec.kind == "human" and protocol.name == DEFAULT_PROTOCOL and not first.participants:
            raise ValueError(
                f"method {spec.name}: dataset {dataset.name!r} has no participants' "
                "selections, so the human baseline cannot be computed"
            )


def code_versions() -> dict[str, str]:
    """:func:`benchmarks.runs.cache.code_version` of the method and metric packages.

    Recorded in the manifest; resuming a run folder made by other code
    discards its rows instead of mixing old and new numbers.
    """
    return {"saliency": code_version(SaliencyMethod), "metrics": code_version(metrics.score)}


def compute_reference(dataset: Dataset, model_ids: Iterable[str]) -> np.ndarray:
    """The matching histogram: :func:`metrics.reference_histogram` of all ground truths.

    Raises
    ------
    ValueError
        When a model has no ground truth.
    """
    truths = []
    for model_id in model_ids:
        truth = dataset.ground_truth(model_id)
        if truth is None:
            raise ValueError(
                f"dataset {dataset.name!r}: model {model_id} has no ground truth, "
                "so there is nothing to score against"
            )
        truths.append(truth)
    return np.asarray(metrics.reference_histogram(truths), dtype=np.float64)


def _joblib_workers(jobs: int, n_tasks: int) -> int:
    """Workers for ``n_tasks`` models: ``jobs`` (-1: every core), no more than the models
    (each worker imports the packages and loads the kernels), at least one."""
    from joblib import effective_n_jobs

    return max(1, min(effective_n_jobs(jobs), n_tasks))


def _outcomes(tasks: list[ModelTask], jobs: int, backend: str,
              scheduler: str | None) -> Iterator[ModelOutcome]:
    if backend == "dask":
        from distributed import Client, as_completed

        with Client(scheduler) as client:
            futures = client.map(evaluate_model, tasks, pure=False)
            for future in as_completed(futures):
                yield future.result()
        return
    if jobs == 1 or not tasks:
        yield from map(evaluate_model, tasks)
        return
    from joblib import Parallel, delayed

    parallel = Parallel(n_jobs=jobs, return_as="generator_unordered")
    yield from parallel(delayed(evaluate_model)(task) for task in tasks)


@dataclass
class RunSummary:
    """What :func:`run_benchmark` did."""

    run_dir: Path
    results: pd.DataFrame
    computed_models: int
    skipped_models: int
    failures: pd.DataFrame
    discarded_stale: bool = False

    def describe(self) -> str:
        lines = [
            f"run {self.run_dir.name}: {self.results['model_id'].nunique()} models, "
            f"{self.results['method'].nunique()} methods; {self.computed_models} models "
            f"computed, {self.skipped_models} already done"
        ]
        if self.discarded_stale:
            lines.append("earlier results in this folder were made by other method or metric "
                         "code, another seed or other metrics: discarded and recomputed")
        if (self.results["status"] == UNSCORED).any():
            lines.append("no ground truth: maps computed and stored, nothing scored")
        if len(self.failures):
            lines.append(f"{len(self.failures)} failure(s):")
            lines.extend(
                f"  model {r.model_id} / {r.method}: {r.error}"
                for r in self.failures.head(20).itertuples()
            )
        return "\n".join(lines)


def run_benchmark(
    dataset: Dataset,
    specs: Sequence[MethodSpec],
    run_dir: str | Path,
    *,
    dataset_spec: str = "",
    dataset_options: dict[str, Any] | None = None,
    model_ids: Sequence[str] | None = None,
    seed: int = 0,
    jobs: int = 1,
    backend: str = "joblib",
    scheduler: str | None = None,
    cache: MapCache | None = None,
    progress: bool = True,
    extra_manifest: dict[str, Any] | None = None,
    metric_names: Sequence[str] | None = None,
    weighting: Weighting = "area",
    protocol: str | Protocol = DEFAULT_PROTOCOL,
    folds: FoldSpecs | None = None,
) -> RunSummary:
    """Score ``specs`` on ``dataset`` and write the run folder.

    A dataset without ground truth (``has_ground_truth`` False, e.g. a
    meshes-only SHREC folder or the user's files) is run in maps-only mode:
    every map is computed and stored, each (model, method) gets one
    ``unscored`` row, and ``hs`` is refused.

    Parameters
    ----------
    dataset : Dataset
    specs : sequence of MethodSpec
        From :func:`benchmarks.runs.specs.parse_spec_list`.
    run_dir : path
        The run folder; an existing run there is resumed (it must be of the
        same dataset; if the method or metric code or the seed changed since, its rows
        are discarded and everything is recomputed).
    dataset_spec, dataset_options
        How ``dataset`` was made (recorded in the manifest so that the run
        can be reloaded).
    model_ids : sequence of str, optional
        Subset of the dataset's ids (default all).
    seed : int
        Seed of the metrics' random splits and of methods' ``seed`` parameter
        when the spec does not set it.
    jobs : int
        joblib workers (``-1``: all cores).
    backend : {"joblib", "dask"}
        ``"dask"`` sends the models to the ``distributed`` scheduler at
        ``scheduler`` (an address such as ``tcp://host:8786``).
    cache : MapCache, optional
        Map cache (default: :class:`MapCache` at its default folder).
    progress : bool
        Show a tqdm bar (models done, rate, ETA).
    metric_names : sequence of str, optional
        Metrics to score (those ``protocol`` defines). The default, ``mit``'s
        ``auc, nss, lcc``, writes every key of :func:`metrics.score`
        as always; each distribution metric adds its own rows (also for ``hs``).
        Recorded in the manifest; resuming with other metrics rescores.
    weighting : {"area", "uniform"}
        Vertex weights of ``mit``'s distribution metrics.
    protocol : str or Protocol
        The scoring protocol (:mod:`metrics.protocols`; default ``mit``),
        recorded in the manifest's ``scoring`` when it is not the default.
    folds : FoldSpecs, optional
        The fits of the learned recipes among ``specs``
        (:func:`benchmarks.runs.cross_validation.prepare_learned`): each model
        is scored by its fold's; recorded in the manifest's ``cross_validation``.
        A recipe without one, or a model file fitted on a scored shape, is
        refused (:func:`~benchmarks.runs.cross_validation.check_not_trained_on`).

    Returns
    -------
    RunSummary
    """
    run_dir = Path(run_dir)
    if backend not in BACKENDS:
        raise ValueError(f"backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "dask" and not scheduler:
        raise ValueError("backend dask: give the scheduler address (--scheduler ADDRESS)")
    if jobs == 0 or jobs < -1:
        raise ValueError(f"jobs: expected a positive number or -1, got {jobs}")
    if not specs:
        raise ValueError("specs: no method to run")
    protocol = get_protocol(protocol)
    chosen_metrics = list(protocol.parse_metrics(metric_names))
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting: expected one of {', '.join(WEIGHTINGS)}, got {weighting!r}")
    scoring: dict[str, Any] = {"metrics": chosen_metrics, "weighting": weighting}
    if protocol.name != DEFAULT_PROTOCOL:  # absent for mit, so earlier runs still resume
        scoring["protocol"] = protocol.name
    ids = list(dataset.ids)
    if model_ids is not None:
        unknown = sorted(set(model_ids) - set(ids))
        if unknown:
            raise ValueError(f"models: unknown id(s) {', '.join(unknown[:10])} in {dataset.name}")
        wanted = set(model_ids)
        ids = [i for i in ids if i in wanted]
    if not ids:
        raise ValueError(f"dataset {dataset.name!r} has no models to run")
    cache = cache if cache is not None else MapCache()

    scored = dataset.has_ground_truth
    human = [spec.name for spec in specs if spec.kind == "human"]
    if not scored and human:
        raise ValueError(f"method {human[0]}: dataset {dataset.name!r} has no ground truth")
    _check_specs(dataset, specs, dataset.load(ids[0]), ids, protocol)
    check_not_trained_on(dataset, ids, specs, folds)
    if folds is not None:
        extra_manifest = {**(extra_manifest or {}), "cross_validation": folds.manifest()}
    checksum = dataset.cached_checksum()
    previous = read_manifest(run_dir) if (run_dir / "manifest.json").exists() else None
    if previous is not None and previous["dataset"]["checksum"] != checksum:
        raise ValueError(
            f"{run_dir}: holds a run of dataset {previous['dataset']['name']!r} "
            f"(checksum {previous['dataset']['checksum']}), not of {dataset.name!r} "
            f"(checksum {checksum}); choose another run name"
        )
    code = code_versions()
    stale = previous is not None and (
        previous.get("code_versions") != code or previous.get("seed") != seed
        or previous.get("scoring", DEFAULT_SCORING) != scoring
    )
    if stale:  # rows made by other code must not be mixed with new ones
        for folder in ("parts", "maps"):
            shutil.rmtree(run_dir / folder, ignore_errors=True)
    run_dir.mkdir(parents=True, exist_ok=True)
    reference = None
    if scored:
        reference = compute_reference(dataset, dataset.ids)  # all models, also for a subset
        with atomic_write(run_dir / "reference_histogram.csv") as handle:
            np.savetxt(handle, reference, header="density (100 bins on [0,1])", fmt="%.10g")

    started = datetime.now(UTC)
    manifest = build_manifest(
        run_name=run_dir.name,
        dataset=dataset,
        dataset_spec=dataset_spec,
        dataset_options=dataset_options or {},
        checksum=checksum,
        model_ids=ids,
        specs=specs,
        seed=seed,
        settings={"jobs": jobs, "backend": backend, "scheduler": scheduler,
                  "cache": str(cache.root) if cache.enabled else None},
        started=started,
        previous=previous,
        extra={"code_versions": code, "scoring": scoring, **(extra_manifest or {})},
    )
    write_manifest(run_dir, manifest)

    tasks = []
    done: dict[str, pd.DataFrame] = {}  # parts with nothing left to do, read once
    for model_id in ids:
        part = run_dir / "parts" / f"{model_file_stem(model_id)}.csv"
        rows = _read_part(part) if part.exists() else None
        pending = _pending_specs(rows, specs)
        if not pending:
            done[model_id] = rows
        else:
            pending = folds(model_id, pending) if folds is not None else pending
            tasks.append(ModelTask(dataset, model_id, pending, reference, seed,
                                   str(cache.root), cache.enabled, tuple(chosen_metrics),
                                   weighting, protocol))
    # compile the kernels once before the models (in the joblib workers, each its own
    # methods, or here for dask; later workers load them from numba's cache), and keep that
    # time out of every model's seconds; a resumed run with nothing left to compute keeps the
    # time of the run that compiled
    if tasks and backend == "joblib":  # (nothing to compute: joblib is not even imported)
        jobs = _joblib_workers(jobs, len(tasks))
        manifest["compile_seconds"] = round(warm_up_in_workers(specs, jobs), 2)
    elif tasks:
        manifest["compile_seconds"] = round(warm_up(specs), 2)
    elif previous is not None and "compile_seconds" in previous:
        manifest["compile_seconds"] = previous["compile_seconds"]
    bar = tqdm(total=len(tasks), desc=f"{run_dir.name}", unit="model", disable=not progress)
    with bar:
        for outcome in _outcomes(tasks, jobs, backend, scheduler):
            _save_outcome(run_dir, run_dir.name, outcome, specs)
            bar.update(1)

    labels = [spec.label for spec in specs]
    results = pd.concat([
        done[i] if i in done else _read_part(run_dir / "parts" / f"{model_file_stem(i)}.csv")
        for i in ids
    ], ignore_index=True)
    results = results[results["method"].isin(labels)].reset_index(drop=True)
    results["run"] = run_dir.name
    write_results(run_dir, results)
    failures = results[results["status"] == FAILED]
    manifest["finished"] = datetime.now(UTC).isoformat(timespec="seconds")
    manifest["failures"] = len(failures)
    write_manifest(run_dir, manifest)
    return RunSummary(run_dir, results, len(tasks), len(ids) - len(tasks), failures, stale)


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
        maps = _read_maps(self.path / "maps" / f"{model_file_stem(model_id)}.npz")
        if method not in maps:
            raise KeyError(f"run {self.name}: no map of {method!r} for model {model_id!r}")
        return maps[method].astype(np.float64)

    def vertex_maps(self, model_id: str) -> dict[str, np.ndarray]:
        """Every stored vertex map of ``model_id`` (label -> (V,) float64)."""
        maps = _read_maps(self.path / "maps" / f"{model_file_stem(model_id)}.npz")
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
    """Read a run folder written by :func:`run_benchmark`.

    Raises
    ------
    FileNotFoundError
        ``path`` is not a run folder (no ``manifest.json`` or ``results.csv``).
    """
    path = Path(path)
    for name in ("manifest.json", "results.csv"):
        if not (path / name).is_file():
            raise FileNotFoundError(f"{path}: not a run folder (no {name})")
    return LoadedRun(path, read_manifest(path), _read_part(path / "results.csv"))
