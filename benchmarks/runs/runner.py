"""The benchmark runner: method specs x dataset -> a run folder of tidy per-model scores.

:func:`run_benchmark` is five stages, each a function here:

1. :func:`check_arguments`: every option, metric, optional dependency and
   method spec is checked before any work (a missing extra fails here with
   its install hint, not after every map is computed);
2. :func:`resume`: what an earlier run in the same folder left
   (:func:`benchmarks.runs.run_folder.resume_state`; rows made by other
   code, another seed or other metrics are discarded);
3. :func:`plan`: the reference histogram, the manifest, and one
   :class:`~benchmarks.runs.evaluation.ModelTask` per model with specs left to do;
4. :func:`compute`: the kernels compiled once, then the tasks in joblib or
   Dask workers (:func:`benchmarks.runs.evaluation.evaluate_model`), each
   model's rows saved as soon as it is done, so an interrupted run resumes;
5. :func:`collect`: every part into ``results.csv``, the manifest finished.

The folder's layout and reading it back (:func:`~benchmarks.runs.run_folder.load_run`)
are :mod:`benchmarks.runs.run_folder`'s; what one model's work is,
:mod:`benchmarks.runs.evaluation`'s.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

import metrics
from benchmarks.runs import requirements
from benchmarks.runs.cache import MapCache, code_version
from benchmarks.runs.cross_validation import FoldSpecs, check_not_trained_on
from benchmarks.runs.evaluation import ModelOutcome, ModelTask, evaluate_model
from benchmarks.runs.manifest import build_manifest, write_manifest
from benchmarks.runs.run_folder import (
    FAILED,
    UNSCORED,
    ResumeState,
    part_path,
    pending_specs,
    read_model_part,
    read_rows,
    resume_state,
    save_model_part,
    write_reference_histogram,
    write_results,
)
from benchmarks.runs.specs import MethodSpec
from benchmarks.runs.warm_up import warm_up, warm_up_in_workers
from datasets.io import InputError, check_writable
from datasets.model import Dataset, Model
from metrics.protocols import DEFAULT_PROTOCOL, PROTOCOLS, Protocol, get_protocol
from metrics.surface import WEIGHTINGS, Weighting
from saliency import SaliencyMethod

BACKENDS = ("joblib", "dask")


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


# ----------------------------------------------------------------------------- 1. check


@dataclass(frozen=True)
class RunArguments:
    """What :func:`check_arguments` settled: the models, the scoring and the execution.

    Attributes
    ----------
    model_ids : list of str
        The models to run, in the dataset's order.
    metrics : tuple of str
        Checked names of :data:`metrics.METRIC_NAMES`.
    weighting : {"area", "uniform"}
    jobs : int
    backend : {"joblib", "dask"}
    scheduler : str or None
    """

    model_ids: list[str]
    metrics: tuple[str, ...]
    weighting: Weighting
    jobs: int
    backend: str
    scheduler: str | None
    protocol: Protocol = PROTOCOLS[DEFAULT_PROTOCOL]

    @property
    def scoring(self) -> dict[str, Any]:
        """The manifest's ``scoring``: what a resumed run must share to keep its rows
        (``protocol`` absent for ``mit``, so that earlier runs still resume)."""
        scoring: dict[str, Any] = {"metrics": list(self.metrics), "weighting": self.weighting}
        if self.protocol.name != DEFAULT_PROTOCOL:
            scoring["protocol"] = self.protocol.name
        return scoring


def _check_specs(dataset: Dataset, specs: Sequence[MethodSpec], first: Model,
                 model_ids: Sequence[str], protocol: Protocol) -> None:
    """File maps present for every model; published maps the dataset ships; a human
    baseline that the dataset and the protocol allow."""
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


def check_execution(*, jobs: int, backend: str, scheduler: str | None) -> None:
    """The execution options: a known backend, installed, with its scheduler; a job count.

    Raises
    ------
    ValueError
        Unknown backend, Dask without a scheduler, ``jobs`` 0 or below -1.
    benchmarks.runs.requirements.MissingDependencyError
        ``backend="dask"`` without dask and distributed.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "dask" and not scheduler:
        raise ValueError("backend dask: give the scheduler address (--scheduler ADDRESS)")
    requirements.require_for_backend(backend)
    if jobs == 0 or jobs < -1:
        raise ValueError(f"jobs: expected a positive number or -1, got {jobs}")


def check_scoring(metric_names: Sequence[str] | str | None, weighting: str,
                  protocol: Protocol = PROTOCOLS[DEFAULT_PROTOCOL]) -> tuple[str, ...]:
    """The checked metric names (those ``protocol`` defines; None: its defaults), each with
    its extra installed.

    Raises
    ------
    ValueError
        An unknown metric or weighting.
    benchmarks.runs.requirements.MissingDependencyError
        ``emd`` without POT.
    """
    chosen = tuple(protocol.parse_metrics(metric_names))
    requirements.require_for_metrics(chosen)
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting: expected one of {', '.join(WEIGHTINGS)}, got {weighting!r}")
    return chosen


def check_arguments(
    dataset: Dataset,
    specs: Sequence[MethodSpec],
    run_dir: Path,
    *,
    model_ids: Sequence[str] | None,
    metric_names: Sequence[str] | None,
    weighting: Weighting,
    protocol: str | Protocol = DEFAULT_PROTOCOL,
    folds: FoldSpecs | None = None,
    jobs: int,
    backend: str,
    scheduler: str | None,
) -> RunArguments:
    """Check every argument of :func:`run_benchmark` before any work.

    Raises
    ------
    ValueError
        A bad backend, scheduler, job count, metric, weighting or model id; no
        spec; ``hs`` on a dataset without ground truth or participants; a
        ``file:`` spec missing maps; an unwritable ``run_dir``.
    benchmarks.runs.requirements.MissingDependencyError
        A metric (``emd``), the backend (``dask``) or a method parameter
        (``solver=spams``) needs an extra that is not installed.
    """
    check_execution(jobs=jobs, backend=backend, scheduler=scheduler)
    if not specs:
        raise ValueError("specs: no method to run")
    protocol = get_protocol(protocol)
    chosen_metrics = check_scoring(metric_names, weighting, protocol)
    requirements.require_for_specs(specs)
    check_writable(run_dir, "run folder")
    ids = list(dataset.ids)
    if model_ids is not None:
        dataset.check_ids(model_ids)
        wanted = set(model_ids)
        ids = [i for i in ids if i in wanted]
    if not ids:
        raise ValueError(f"dataset {dataset.name!r} has no models to run")
    human = [spec.name for spec in specs if spec.kind == "human"]
    if not dataset.has_ground_truth and human:
        raise ValueError(f"method {human[0]}: dataset {dataset.name!r} has no ground truth")
    _check_specs(dataset, specs, dataset.load(ids[0]), ids, protocol)
    check_not_trained_on(dataset, ids, specs, folds)
    return RunArguments(model_ids=ids, metrics=chosen_metrics, weighting=weighting, jobs=jobs,
                        backend=backend, scheduler=scheduler, protocol=protocol)


# ----------------------------------------------------------------------------- 2. resume


def resume(run_dir: Path, dataset: Dataset, arguments: RunArguments, seed: int) -> ResumeState:
    """What the run already in ``run_dir`` leaves (rows of other code, seed or metrics
    discarded), with the checksum and code versions the new run records."""
    return resume_state(run_dir, dataset=dataset, code_versions=code_versions(), seed=seed,
                        scoring=arguments.scoring)


# ----------------------------------------------------------------------------- 3. plan


@dataclass
class RunPlan:
    """What :func:`plan` leaves to :func:`compute` and :func:`collect`.

    Attributes
    ----------
    tasks : list of ModelTask
        One per model with specs left to do.
    done : dict model id -> DataFrame
        The parts of models with nothing left to do, read once.
    manifest : dict
        Written at the start; :func:`compute` and :func:`collect` complete it.
    """

    tasks: list[ModelTask]
    done: dict[str, pd.DataFrame]
    manifest: dict[str, Any]


def plan(
    dataset: Dataset,
    specs: Sequence[MethodSpec],
    run_dir: Path,
    arguments: RunArguments,
    *,
    state: ResumeState,
    seed: int,
    cache: MapCache,
    dataset_spec: str,
    dataset_options: dict[str, Any],
    extra_manifest: dict[str, Any],
    folds: FoldSpecs | None = None,
) -> RunPlan:
    """Write the reference histogram and the manifest; one task per model left to do."""
    run_dir.mkdir(parents=True, exist_ok=True)
    reference = None
    if dataset.has_ground_truth:
        reference = compute_reference(dataset, dataset.ids)  # all models, also for a subset
        write_reference_histogram(run_dir, reference)
    manifest = build_manifest(
        run_name=run_dir.name,
        dataset=dataset,
        dataset_spec=dataset_spec,
        dataset_options=dataset_options,
        checksum=state.checksum,
        model_ids=arguments.model_ids,
        specs=specs,
        seed=seed,
        settings={"jobs": arguments.jobs, "backend": arguments.backend,
                  "scheduler": arguments.scheduler,
                  "cache": str(cache.root) if cache.enabled else None},
        started=datetime.now(UTC),
        previous=state.previous,
        extra={"code_versions": state.code_versions, "scoring": arguments.scoring,
               **extra_manifest},
    )
    write_manifest(run_dir, manifest)
    tasks = []
    done: dict[str, pd.DataFrame] = {}
    for model_id in arguments.model_ids:
        rows = read_model_part(run_dir, model_id)
        pending = pending_specs(rows, specs)
        if not pending:
            done[model_id] = rows
            continue
        pending = folds(model_id, pending) if folds is not None else pending  # per-fold fits
        tasks.append(ModelTask(dataset=dataset, model_id=model_id, specs=pending,
                               reference=reference, seed=seed, cache_root=str(cache.root),
                               cache_enabled=cache.enabled, metrics=arguments.metrics,
                               weighting=arguments.weighting,
                               scoring_protocol=arguments.protocol))
    return RunPlan(tasks, done, manifest)


# ----------------------------------------------------------------------------- 4. compute


def compute(run_plan: RunPlan, specs: Sequence[MethodSpec], run_dir: Path,
            arguments: RunArguments, *, previous: dict[str, Any] | None,
            progress: bool) -> None:
    """Compile the kernels, then evaluate every task, saving each model's part when done.

    The kernels are compiled once before the models (in the joblib workers,
    each its own methods, or here for Dask; later workers load them from
    numba's cache) and that time is kept out of every model's seconds, as
    the manifest's ``compile_seconds``; a resumed run with nothing left to
    compute keeps the time of the run that compiled (``previous``).
    """
    tasks, manifest, jobs = run_plan.tasks, run_plan.manifest, arguments.jobs
    if tasks and arguments.backend == "joblib":  # (nothing to compute: joblib not imported)
        jobs = _joblib_workers(jobs, len(tasks))
        manifest["compile_seconds"] = round(warm_up_in_workers(specs, jobs), 2)
    elif tasks:
        manifest["compile_seconds"] = round(warm_up(specs), 2)
    elif previous is not None and "compile_seconds" in previous:
        manifest["compile_seconds"] = previous["compile_seconds"]
    labels = [spec.label for spec in specs]
    bar = tqdm(total=len(tasks), desc=f"{run_dir.name}", unit="model", disable=not progress)
    with bar:
        for outcome in _outcomes(tasks, jobs, arguments.backend, arguments.scheduler):
            save_model_part(run_dir, outcome.model_id, rows=outcome.rows, maps=outcome.maps,
                            labels=labels)
            bar.update(1)


# ----------------------------------------------------------------------------- 5. collect


def collect(run_plan: RunPlan, specs: Sequence[MethodSpec], run_dir: Path,
            arguments: RunArguments, *, state: ResumeState) -> RunSummary:
    """Every model's part, in dataset order, into ``results.csv``; the manifest finished."""
    ids = arguments.model_ids
    labels = [spec.label for spec in specs]
    results = pd.concat([
        run_plan.done[i] if i in run_plan.done else read_rows(part_path(run_dir, i))
        for i in ids
    ], ignore_index=True)
    results = results[results["method"].isin(labels)].reset_index(drop=True)
    results["run"] = run_dir.name
    write_results(run_dir, results)
    failures = results[results["status"] == FAILED]
    manifest = run_plan.manifest
    manifest["finished"] = datetime.now(UTC).isoformat(timespec="seconds")
    manifest["failures"] = len(failures)
    write_manifest(run_dir, manifest)
    computed = len(run_plan.tasks)
    return RunSummary(run_dir=run_dir, results=results, computed_models=computed,
                      skipped_models=len(ids) - computed, failures=failures,
                      discarded_stale=state.stale)


# ----------------------------------------------------------------------------- the run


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

    Raises
    ------
    ValueError, benchmarks.runs.requirements.MissingDependencyError
        From :func:`check_arguments`, before any map is computed; a ``run_dir``
        holding a run of another dataset (:func:`resume`).
    """
    run_dir = Path(run_dir)
    arguments = check_arguments(dataset, specs, run_dir, model_ids=model_ids,
                                metric_names=metric_names, weighting=weighting,
                                protocol=protocol, folds=folds, jobs=jobs, backend=backend,
                                scheduler=scheduler)
    cache = cache if cache is not None else MapCache()
    state = resume(run_dir, dataset, arguments, seed)
    run_plan = plan(dataset, specs, run_dir, arguments, state=state, seed=seed, cache=cache,
                    dataset_spec=dataset_spec, dataset_options=dataset_options or {},
                    extra_manifest={**(extra_manifest or {}), **(
                        {"cross_validation": folds.manifest()} if folds is not None else {})},
                    folds=folds)
    compute(run_plan, specs, run_dir, arguments, previous=state.previous, progress=progress)
    return collect(run_plan, specs, run_dir, arguments, state=state)
