"""One model's work, in a worker: compute every method's map (via the cache) and score it.

:func:`evaluate_model` takes a :class:`ModelTask` (picklable, so joblib and
Dask ship it) and returns a :class:`ModelOutcome`: the model's tidy rows
(:data:`benchmarks.runs.run_folder.RESULT_COLUMNS` but ``run``) and its
vertex maps. Which metrics: the task's ``metrics`` (default the protocol's
``auc, nss, lcc``, which give every key of :func:`metrics.score`); the
distribution metrics (``cc, sim, kld, ig, auc_judd, emd``) add one row each,
weighted by vertex area unless ``weighting="uniform"``. A method that fails
on a model gives one row with ``status="failed"`` and the error; method maps
come from a content-addressed cache (:mod:`benchmarks.runs.cache`), so
rescoring recomputes no map.
"""

from __future__ import annotations

import functools
import hashlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import metrics
from benchmarks.runs.cache import MapCache, cache_key, code_version
from benchmarks.runs.run_folder import FAILED, OK, UNSCORED
from benchmarks.runs.specs import GOLD, HUMAN, MethodSpec
from benchmarks.runs.warm_up import warm_up
from datasets.io import InputError, read_val
from datasets.model import Dataset, Model
from metrics.domains import face_values_to_vertices, n_faces_of, triangle_faces
from metrics.protocols import DEFAULT_PROTOCOL, PROTOCOLS, Protocol
from metrics.surface import Weighting
from saliency import METHODS, make_method
from saliency.geometry import ShapeGeometry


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


def _row(*, model_id: str, class_name: str, spec: MethodSpec, params_json: str, seed: int,
         metric: str = "", value: float = np.nan, seconds: float = 0.0, cached: bool = False,
         status: str = OK, error: str = "") -> dict[str, Any]:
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


def _failed_row(model_id: str, class_name: str, spec: MethodSpec, *, seed: int,
                exc: BaseException, seconds: float = 0.0) -> dict[str, Any]:
    """The one row of a spec that failed on a model."""
    return _row(model_id=model_id, class_name=class_name, spec=spec,
                params_json=spec.params_json(seed), seed=seed, seconds=seconds,
                status=FAILED, error=_error_text(exc))


def _scored_rows(model: Model, spec: MethodSpec, *, seed: int, scores: dict[str, float],
                 seconds: float, cached: bool) -> list[dict[str, Any]]:
    """One ``ok`` row per score of a spec on a model."""
    params_json = spec.params_json(seed)
    return [
        _row(model_id=model.id, class_name=model.class_name, spec=spec,
             params_json=params_json, seed=seed, metric=key, value=float(value),
             seconds=seconds, cached=cached)
        for key, value in scores.items()
    ]


def _method_point_maps(
    model: Model, specs: list[MethodSpec], *, seed: int, cache: MapCache,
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
        key = cache_key(name, METHODS[name].map_identity(params), content, code)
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


def _human_scores(model: Model, task: ModelTask, *, cache: MapCache,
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
    model: Model, spec: MethodSpec, prediction: np.ndarray, task: ModelTask, *, seconds: float,
    cached: bool, emd: Callable[[], metrics.EmdSupport | None],
    areas: Callable[[], np.ndarray | None], per: str = "vertices",
) -> list[dict[str, Any]]:
    """The rows of one spec's map (per vertex or, ``per="faces"``, per face) on a model:
    every score the task asks for, under the task's scoring protocol."""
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
    return _scored_rows(model, spec, seed=task.seed, scores=scores, seconds=seconds,
                        cached=cached)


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
        rows = [_failed_row(task.model_id, "", spec, seed=task.seed, exc=exc)
                for spec in task.specs]
        return ModelOutcome(task.model_id, rows)
    rows: list[dict[str, Any]] = []
    maps: dict[str, np.ndarray] = {}

    def fail(spec: MethodSpec, exc: BaseException, seconds: float = 0.0) -> None:
        rows.append(_failed_row(model.id, model.class_name, spec, seed=task.seed, exc=exc,
                                seconds=seconds))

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
        point_maps.update(_method_point_maps(model, group, seed=task.seed, cache=cache,
                                             geometry=geometry))

    for spec in task.specs:
        start = time.perf_counter()
        try:
            if spec.kind == "human":
                scores, seconds, cached = (
                    _human_scores(model, task, cache=cache, emd=emd, name=spec.name)
                    if task.scoring_protocol.name == DEFAULT_PROTOCOL else
                    _subject_map_scores(model, task, spec.name))
                rows.extend(_scored_rows(model, spec, seed=task.seed, scores=scores,
                                         seconds=seconds, cached=cached))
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
                rows.append(_row(model_id=model.id, class_name=model.class_name, spec=spec,
                                 params_json=spec.params_json(task.seed), seed=task.seed,
                                 seconds=seconds, cached=cached, status=UNSCORED))
            else:
                rows.extend(_score_rows(model, spec, prediction, task, seconds=seconds,
                                        cached=cached, emd=emd, areas=areas, per=per))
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
