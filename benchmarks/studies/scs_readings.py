"""The study behind SCS's defaults: the paper's open readings, scored, timed and shaken.

Each *reading* is a set of SCS parameters (:data:`READINGS`): the first
build, each open reading of docs/PROTOCOL.md §1 alone (``atom_norm``,
``feature_scaling``, ``radius_rule``), their combinations, and the
neighbourhood scale, which the study found to matter most. CS and PW are the
references. For every configuration the study measures:

* **scores**: AUC, NSS and LCC on the synthetic benchmark and on the
  landmark ground truth (dev half, even ids), through the ordinary runner
  (``reports/runs/scs_readings-*``, cached and resumable);
* **stability**: on every real mesh, for every configuration, the Pearson
  and Spearman correlation (:func:`metrics.stability.map_stability`)
  between the map of the clean vertices and the map of the same vertices
  perturbed by Gaussian noise of
  the paper's Fig. 9 (σ = 30 % of the mean nearest-neighbour distance,
  :func:`datasets.sampling.add_noise`) or by a jitter of σ = 1e-3 R per
  coordinate; no correspondence is needed, a vertex keeps its index;
* **invariance gates**, for every SCS reading, on one landmark dev mesh per
  class (:func:`gate_model_ids`): the Pearson r between the map of the mesh
  and the map of the mesh turned by each of :data:`ROTATIONS` seeded random
  rotations (:mod:`datasets.rotations`), and between the map of the mesh
  and the map of a 1/4 subsample carried back to the vertices, the
  subsample and the carrying those of the robustness suite's
  ``subsample-0.25`` level (:func:`benchmarks.runs.robustness.level_dataset`);
* **speed**: the fastest of seven runs on mesh 336 (15,505 vertices), the
  SCS readings interleaved among themselves in a rotating order
  (:func:`measure_speed`), and the 10^6-point cost of the candidates.

The default rule (:func:`choose_default`): among the SCS readings that pass
every gate (:func:`gate_table`: median stability at Fig. 9 noise over the
real meshes at least 0.9, minimum rotation r at least 0.999, median
subsample r at least 0.8, time on mesh 336 and on 10^6 points at most 1.5x
the first build's), the best mean of the landmark and synthetic mean AUCs;
if none passes every gate, the same among those that miss the fewest.

Outputs in ``--out``: ``stability_per_model.csv`` and ``gates_per_model.csv``
(reused on a rerun: only missing rows are computed), ``landmarks_{auc,nss,lcc}_per_class.csv/.md``,
``speed.csv``, ``summary.csv`` / ``summary.md`` (one row per configuration,
the choice marked) and ``lambda.csv`` / ``lambda.md`` (λ under the chosen
reading).

Run: ``python -m benchmarks.studies.scs_readings [--out reports/scs_readings]
[--meshes FOLDER] [--landmarks FOLDER] [--stability-ids 1..400] [--gate-ids IDS]
[--carry-scores SUMMARY_CSV] [--no-lambda] [--lambda-ids IDS] [--jobs 1]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from joblib import Parallel, delayed

from benchmarks.reporting.html_report import write_markdown_html
from benchmarks.reporting.tables import markdown_table
from benchmarks.runs.cache import MapCache, code_version
from benchmarks.runs.robustness import RobustnessPlan, level_dataset
from benchmarks.runs.run_folder import OK, load_run
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import parse_spec
from benchmarks.studies.cs_vs_published import parse_ids
from datasets import get_dataset
from datasets.io import atomic_write, read_points
from datasets.io.storage import shared_data_home
from datasets.rotations import RotatedDataset, random_rotations
from datasets.sampling import add_noise
from datasets.shrec07 import class_of_id
from datasets.synthetic import bumpy_sphere_cloud
from metrics.stability import map_stability
from saliency import make_method
from saliency.base import SaliencyMethod
from saliency.geometry import bounding_radius

FIRST_BUILD = {"radius_rule": "knn_floor", "radius": 0.02, "k_min": 8,
               "atom_norm": "none", "feature_scaling": "raw", "residual": "l1"}
# the rotation-invariant choices (a normal scaling shared by the three components, the
# L2 residual; saliency/scs/_features.py, saliency/scs/_sparse_coding.py)
INVARIANT = {"feature_scaling": "minmax_joint", "residual": "l2"}


def _reading(**changes: Any) -> dict[str, Any]:
    return {**FIRST_BUILD, **changes}


# name -> SCS parameters; every reading spells out all six study parameters
READINGS: dict[str, dict[str, Any]] = {
    "first_build": _reading(),
    "l2": _reading(atom_norm="l2"),
    "standard": _reading(feature_scaling="standard"),
    "adaptive": _reading(radius_rule="adaptive"),
    "l2_standard": _reading(atom_norm="l2", feature_scaling="standard"),
    "l2_minmax": _reading(atom_norm="l2", feature_scaling="minmax"),
    "first_build_k30": _reading(k_min=30),
    "l2_standard_k30": _reading(atom_norm="l2", feature_scaling="standard", k_min=30),
    "l2_minmax_k30": _reading(atom_norm="l2", feature_scaling="minmax", k_min=30),
    "l2_minmax_adaptive_k30": _reading(atom_norm="l2", feature_scaling="minmax",
                                       radius_rule="adaptive", k_min=30),
    "first_build_r0.08": _reading(radius=0.08),
    "l2_standard_r0.08": _reading(atom_norm="l2", feature_scaling="standard", radius=0.08),
    "l2_minmax_r0.05": _reading(atom_norm="l2", feature_scaling="minmax", radius=0.05),
    "l2_minmax_r0.08": _reading(atom_norm="l2", feature_scaling="minmax", radius=0.08),
    # the normal's components scaled jointly (the L1 residual kept) ...
    "l2_minmax_k30_joint": _reading(atom_norm="l2", feature_scaling="minmax_joint", k_min=30),
    # ... and with the L2 residual too: "_inv", rotation invariant
    "l2_minmax_k30_inv": _reading(atom_norm="l2", k_min=30, **INVARIANT),
    "l2_standard_k30_inv": _reading(atom_norm="l2", k_min=30,
                                    **{**INVARIANT, "feature_scaling": "standard_joint"}),
    # the density-adaptive radius, and radii fixed in R (neighbourhoods whose size
    # does not follow the sampling density wherever the k_min floor is not reached)
    "l2_minmax_adaptive_k30_inv": _reading(atom_norm="l2", radius_rule="adaptive", k_min=30,
                                           **INVARIANT),
    "l2_minmax_r0.05_inv": _reading(atom_norm="l2", radius=0.05, **INVARIANT),
    "l2_minmax_r0.08_inv": _reading(atom_norm="l2", radius=0.08, **INVARIANT),
}
REFERENCES: dict[str, tuple[str, dict[str, Any]]] = {"cs": ("cs", {}), "pw": ("pw", {})}
PERTURBATIONS = ("fig9_noise", "jitter_1e-3R")
FIG9_NOISE = 0.3  # σ as a fraction of the mean nearest-neighbour distance
JITTER = 1e-3  # σ as a fraction of the bounding radius R
STABILITY_GATE = 0.9
ROTATIONS = 5  # seeded random rotations per gate mesh
ROTATION_SEED = 0
ROTATION_GATE = 0.999  # least Pearson r over the gate meshes x rotations
SUBSAMPLE = 0.25  # fraction of the points kept, as the robustness suite's level
SUBSAMPLE_SEED = 0  # the robustness suite's default seed
SUBSAMPLE_GATE = 0.8  # median Pearson r over the gate meshes
GATE_PERTURBATIONS = (*(f"rotation_{j}" for j in range(1, ROTATIONS + 1)),
                      f"subsample_{SUBSAMPLE:g}")
COST_GATE = 1.5  # at most this times the first build's time, on mesh 336 and on 10^6 points
DENSE_POINTS = 1_000_000
SPEED_MESH = 336
LAMS = (0.1, 0.2, 0.4, 0.6, 0.8, 0.9)
STABILITY_COLUMNS = ["model_id", "class", "config", "perturbation", "stability_pearson",
                     "stability_spearman", "code"]


def configurations() -> dict[str, tuple[str, dict[str, Any]]]:
    """Every configuration of the study: name -> (method, parameters)."""
    return {**{name: ("scs", params) for name, params in READINGS.items()}, **REFERENCES}


def spec_text(method: str, params: dict[str, Any]) -> str:
    """``("scs", {"lam": 0.5})`` -> ``"scs:lam=0.5"``."""
    if not params:
        return method
    return f"{method}:" + ",".join(f"{k}={v}" for k, v in params.items())


def perturbed(points: np.ndarray, perturbation: str, seed: int) -> np.ndarray:
    """The vertices under one of :data:`PERTURBATIONS`, seeded.

    Parameters
    ----------
    points : (N, 3) float array
    perturbation : {"fig9_noise", "jitter_1e-3R"}
    seed : int

    Returns
    -------
    (N, 3) float64 array, same order as ``points``.
    """
    if perturbation == "fig9_noise":
        return add_noise(points, FIG9_NOISE, seed=seed)
    if perturbation == "jitter_1e-3R":
        rng = np.random.default_rng(seed)
        return points + rng.normal(0.0, JITTER * bounding_radius(points), points.shape)
    raise ValueError(f"perturbation: unknown {perturbation!r}; expected one of {PERTURBATIONS}")


def stability_rows(mesh: Path, model_id: int, configs: dict[str, tuple[str, dict]]
                   ) -> list[dict[str, Any]]:
    """Stability of every configuration on one mesh, both perturbations."""
    points, _ = read_points(mesh)
    shaken = {name: perturbed(points, name, seed=model_id) for name in PERTURBATIONS}
    rows = []
    for config, (method, params) in configs.items():
        clean = make_method(method, **params).compute(points)
        for name, moved in shaken.items():
            scores = map_stability(clean, make_method(method, **params).compute(moved))
            rows.append({"model_id": model_id, "class": class_of_id(model_id),
                         "config": config, "perturbation": name, **scores,
                         "code": code_version(SaliencyMethod)})
    return rows


def gate_rows(dataset_spec: str, model_id: int, configs: dict[str, tuple[str, dict]]
              ) -> list[dict[str, Any]]:
    """The rotation and subsample gates of every configuration on one model.

    Rows as :func:`stability_rows`, one per :data:`GATE_PERTURBATIONS`: the
    map of the model against the map of the model turned by each of
    :data:`ROTATIONS` seeded random rotations, and against the map of its
    robustness-suite 1/4 subsample carried back to the vertices.
    """
    base = get_dataset(dataset_spec)
    key = str(model_id)
    clean = base.load(key)
    turned = [RotatedDataset(base, rotation).load(key)
              for rotation in random_rotations(ROTATIONS, ROTATION_SEED)]
    plan = RobustnessPlan(subsample=(SUBSAMPLE,))
    small = level_dataset(dataset_spec, "subsample", SUBSAMPLE, plan=plan,
                          seed=SUBSAMPLE_SEED)[0].load(key)
    rows = []
    for config, (method, params) in configs.items():
        reference = make_method(method, **params).compute(clean.points)
        maps = [make_method(method, **params).compute(model.points) for model in turned]
        maps.append(small.to_vertices(make_method(method, **params).compute(small.points)))
        for name, moved in zip(GATE_PERTURBATIONS, maps, strict=True):
            rows.append({"model_id": model_id, "class": class_of_id(model_id),
                         "config": config, "perturbation": name,
                         **map_stability(reference, moved),
                         "code": code_version(SaliencyMethod)})
    return rows


def gate_model_ids(ids: list[int]) -> list[int]:
    """The first of ``ids`` in each SHREC 2007 class (20 classes: 20 meshes at most)."""
    first: dict[str, int] = {}
    for model_id in sorted(ids):
        first.setdefault(class_of_id(model_id), model_id)
    return sorted(first.values())


def measure_gates(dataset_spec: str, ids: list[int], configs: dict[str, tuple[str, dict]],
                  out: Path, jobs: int = 1) -> pd.DataFrame:
    """:func:`gate_rows` of the models ``ids`` of ``dataset_spec``, resumable as
    :func:`measure_stability`."""
    return measure_per_model(gate_rows, {i: dataset_spec for i in ids}, configs, out, jobs)


def measure_stability(meshes: Path, ids: list[int], configs: dict[str, tuple[str, dict]],
                      out: Path, jobs: int = 1) -> pd.DataFrame:
    """Per-model stability (:func:`stability_rows`) of the meshes ``<meshes>/<id>.off``
    that exist, resumable (:func:`measure_per_model`)."""
    sources = {i: meshes / f"{i}.off" for i in ids if (meshes / f"{i}.off").exists()}
    return measure_per_model(stability_rows, sources, configs, out, jobs)


def measure_per_model(rows_of, sources: dict[int, Any], configs: dict[str, tuple[str, dict]],
                      out: Path, jobs: int = 1) -> pd.DataFrame:
    """Rows ``rows_of(source, model_id, configs)`` of every model, appended to ``out``
    model by model (a rerun resumes).

    Rows made by other code (their ``code``, :func:`benchmarks.runs.cache.code_version`
    of the method package, differs from the current one) are dropped and
    computed again. With ``jobs`` > 1 the models are computed in that many
    processes; this process alone writes ``out``.

    Parameters
    ----------
    rows_of : callable
        As :func:`stability_rows` or :func:`gate_rows`.
    sources : dict
        Model id -> the first argument of ``rows_of`` (a mesh file, a dataset spec).
    configs, out, jobs
        Configurations, the CSV file, processes.
    """
    ids = list(sources)
    table = pd.read_csv(out, dtype={"code": str}) if out.exists() else None
    if table is not None:
        table = table[table.get("code", pd.Series(index=table.index, dtype=str))
                      == code_version(SaliencyMethod)]
    done = (set() if table is None
            else set(zip(table["model_id"].astype(int), table["config"], strict=True)))
    todo = [(model_id, {name: c for name, c in configs.items() if (model_id, name) not in done})
            for model_id in ids]
    todo = [(model_id, missing) for model_id, missing in todo if missing]
    computed = Parallel(n_jobs=jobs, return_as="generator")(
        delayed(rows_of)(sources[model_id], model_id, missing) for model_id, missing in todo)
    for count, ((model_id, _), rows) in enumerate(zip(todo, computed, strict=True), 1):
        rows = pd.DataFrame(rows, columns=STABILITY_COLUMNS)
        table = rows if table is None else pd.concat([table, rows], ignore_index=True)
        with atomic_write(out) as handle:
            table.to_csv(handle, index=False)
        print(f"{out.stem}: model {model_id} ({count}/{len(todo)})", file=sys.stderr,
              flush=True)
    if table is None:
        return pd.DataFrame(columns=STABILITY_COLUMNS)
    return table[table["config"].isin(configs) & table["model_id"].isin(ids)]


def measure_scores(dataset_spec: str, configs: dict[str, tuple[str, dict]], runs_dir: Path,
                   jobs: int, reuse: bool = False) -> pd.DataFrame:
    """Run every configuration on a dataset; the tidy results with a ``config`` column.

    With ``reuse``, an existing run is read as it is (not resumed: a resume
    recomputes everything once the ``saliency`` code has changed, e.g. after
    the defaults were set from this study).
    """
    specs = [parse_spec(spec_text(*c)) for c in configs.values()]
    run_dir = runs_dir / ("scs_readings-" + dataset_spec.split(":")[0])
    if not (reuse and (run_dir / "results.csv").exists()):
        run_benchmark(get_dataset(dataset_spec), specs, run_dir, dataset_spec=dataset_spec,
                      jobs=jobs, cache=MapCache(), progress=False)
    results = load_run(run_dir).results
    labels = {spec.label: config for spec, config in zip(specs, configs, strict=True)}
    results = results[results["status"] == OK].copy()
    results["config"] = results["method"].map(labels)
    return results


def measure_speed(mesh: Path, configs: dict[str, tuple[str, dict]], repeats: int = 7
                  ) -> pd.DataFrame:
    """Fastest of ``repeats`` runs of every configuration on one mesh, seconds.

    The SCS readings are timed among themselves and the references (CS, PW)
    afterwards, each group after one untimed warm-up round (compiled kernels
    loaded, caches warm). Within a group the runs are interleaved (every
    configuration once per round) and the order is rotated every round, so
    that all see the same machine load and none always follows a heavier
    one. ``ratio`` is to the first build.
    """
    points, _ = read_points(mesh)
    best = dict.fromkeys(configs, np.inf)
    readings = [c for c, (method, _) in configs.items() if method == "scs"]
    references = [c for c in configs if c not in readings]
    for group in (readings, references):
        for round_index in range(repeats + 1):
            shift = round_index % max(len(group), 1)
            for config in group[shift:] + group[:shift]:
                method, params = configs[config]
                start = time.perf_counter()
                make_method(method, **params).compute(points)
                if round_index > 0:
                    best[config] = min(best[config], time.perf_counter() - start)
    return pd.DataFrame({"config": list(best), "seconds": list(best.values()),
                         "ratio": [seconds / best["first_build"] for seconds in best.values()],
                         "n_points": len(points)})


def dense_cost(params: dict[str, Any], points: np.ndarray) -> float:
    """Time of SCS with ``params`` over the first build's on ``points``.

    The faster of two runs each, in the order first build, reading, reading,
    first build (each run takes tens of seconds at 10^6 points).
    """
    times: dict[str, list[float]] = {"first_build": [], "reading": []}
    for name in ("first_build", "reading", "reading", "first_build"):
        start = time.perf_counter()
        make_method("scs", **(FIRST_BUILD if name == "first_build" else params)).compute(points)
        times[name].append(time.perf_counter() - start)
    return min(times["reading"]) / min(times["first_build"])


GATES = ("stability", "rotation", "subsample", "cost")


def gate_table(summary: pd.DataFrame, dense: dict[str, float] | None = None) -> pd.DataFrame:
    """Whether each SCS reading passes each gate of the rule (one boolean column per
    :data:`GATES`).

    * ``stability``: median Pearson stability at Fig. 9 noise >= :data:`STABILITY_GATE`;
    * ``rotation``: least rotation r >= :data:`ROTATION_GATE`;
    * ``subsample``: median 1/4-subsample r >= :data:`SUBSAMPLE_GATE`;
    * ``cost``: time at most :data:`COST_GATE` x the first build's on mesh 336 and,
      where measured (``dense``), on 10^6 points.

    A measure that is missing (NaN) fails its gate.

    Parameters
    ----------
    summary : DataFrame indexed by config, with columns ``stability_fig9_noise``,
        ``rotation_min``, ``subsample_median`` and ``cost_vs_first_build``.
    dense : dict, optional
        Cost at 10^6 points over the first build's, per reading measured.
    """
    readings = summary.loc[[c for c in summary.index if c in READINGS]]
    dense = dense or {}
    cost = pd.Series([cost_ratio(readings, c, dense) for c in readings.index],
                     index=readings.index, dtype=float)
    return pd.DataFrame({
        "stability": readings["stability_fig9_noise"] >= STABILITY_GATE,
        "rotation": readings["rotation_min"] >= ROTATION_GATE,
        "subsample": readings["subsample_median"] >= SUBSAMPLE_GATE,
        "cost": cost <= COST_GATE,
    })


def choose_default(summary: pd.DataFrame, dense: dict[str, float] | None = None) -> str:
    """The default reading (the rule of the study; see ``reports/scs_readings/README.md``).

    1. Gates (:func:`gate_table`): noise stability, rotation, 1/4 subsampling, cost.
    2. Among the readings that pass every gate, the best mean of the landmark and
       synthetic mean AUCs.
    3. If none passes every gate, the same among the readings that miss the
       fewest gates (the closest); the caller reports the gates missed.

    Parameters
    ----------
    summary : DataFrame indexed by config, the columns of :func:`gate_table` and
        ``landmarks_auc``, ``synthetic_auc``.
    dense : dict, optional
        Cost at 10^6 points over the first build's, per reading measured.

    Raises
    ------
    ValueError
        ``summary`` holds no SCS reading.
    """
    gates = gate_table(summary, dense)
    if gates.empty:
        raise ValueError("no SCS reading in the summary")
    missed = (~gates).sum(axis=1)
    closest = summary.loc[missed.index[missed == missed.min()]]
    return str(closest[["landmarks_auc", "synthetic_auc"]].mean(axis=1).idxmax())


def cost_ratio(summary: pd.DataFrame, config: str, dense: dict[str, float]) -> float:
    """The larger of ``config``'s measured costs over the first build's: on mesh 336
    (``summary``) and, where measured (``dense``), on 10^6 points."""
    return max(float(summary.loc[config, "cost_vs_first_build"]), dense.get(config, 0.0))


def select_default(summary: pd.DataFrame) -> tuple[str, dict[str, float]]:
    """:func:`choose_default`, measuring the dense cost of each candidate it would pick.

    The 10^6-point cost is measured only for the readings the rule would
    choose, one after another, until the choice is stable (each costs two
    runs of tens of seconds).
    """
    dense: dict[str, float] = {}
    points = bumpy_sphere_cloud(DENSE_POINTS)
    make_method("scs").compute(points[:2000])  # load the compiled kernels
    while True:
        choice = choose_default(summary, dense)
        if choice in dense or choice == "first_build":
            return choice, dense
        dense[choice] = dense_cost(READINGS[choice], points)
        print(f"scs_readings: {choice} costs {dense[choice]:.2f}x the first build at "
              f"{DENSE_POINTS} points", file=sys.stderr, flush=True)


def summarise(scores: dict[str, pd.DataFrame], stability: pd.DataFrame,
              speed: pd.DataFrame, gates: pd.DataFrame) -> pd.DataFrame:
    """One row per configuration: mean scores per dataset, median stabilities over the
    meshes, the rotation (least r) and subsample (median r) gate measures, seconds."""
    columns: dict[str, pd.Series] = {}
    for dataset, results in scores.items():
        for metric in ("auc", "nss", "lcc"):
            rows = results[results["metric"] == metric]
            columns[f"{dataset}_{metric}"] = rows.groupby("config")["value"].mean()
    for perturbation in PERTURBATIONS:
        for measure in ("pearson", "spearman"):
            rows = stability[stability["perturbation"] == perturbation]
            key = "stability_" + perturbation + ("" if measure == "pearson" else "_spearman")
            columns[key] = rows.groupby("config")[f"stability_{measure}"].median()
    columns["stability_models"] = stability.groupby("config")["model_id"].nunique()
    turned = gates[gates["perturbation"].str.startswith("rotation_")]
    columns["rotation_min"] = turned.groupby("config")["stability_pearson"].min()
    columns["rotation_median"] = turned.groupby("config")["stability_pearson"].median()
    small = gates[gates["perturbation"] == f"subsample_{SUBSAMPLE:g}"]
    columns["subsample_median"] = small.groupby("config")["stability_pearson"].median()
    columns["gate_models"] = gates.groupby("config")["model_id"].nunique()
    columns["seconds_mesh_336"] = speed.set_index("config")["seconds"]
    columns["cost_vs_first_build"] = speed.set_index("config")["ratio"]
    summary = pd.DataFrame(columns).reindex(list(configurations()))
    summary.index.name = "config"
    return summary


def lambda_table(dataset_specs: dict[str, str], params: dict[str, Any], runs_dir: Path,
                 jobs: int, meshes: Path, ids: list[int], stability_file: Path,
                 reuse: bool = False) -> pd.DataFrame:
    """Per λ of the paper's Fig. 5 (product fusion) under ``params``: mean AUC per
    dataset and median stability at Fig. 9 noise over the meshes ``ids``."""
    configs = {f"lam={lam}": ("scs", {**params, "lam": lam}) for lam in LAMS}
    table = {}
    for dataset, spec in dataset_specs.items():
        results = measure_scores(spec, configs, runs_dir / "lambda", jobs, reuse)
        table[f"{dataset}_auc"] = (results[results["metric"] == "auc"]
                                   .groupby("config")["value"].mean())
    stability = measure_stability(meshes, ids, configs, stability_file, jobs)
    noisy = stability[stability["perturbation"] == "fig9_noise"]
    table["stability_fig9_noise"] = noisy.groupby("config")["stability_pearson"].median()
    frame = pd.DataFrame(table).reindex(list(configs))
    frame.index.name = "lam"
    return frame


SCORE_COLUMNS = tuple(f"{dataset}_{metric}" for dataset in ("synthetic", "landmarks")
                      for metric in ("auc", "nss", "lcc"))


def carry_scores(summary: pd.DataFrame, previous: pd.DataFrame) -> pd.DataFrame:
    """``summary`` with the mean scores of the configurations of ``previous`` (a
    ``summary.csv`` of an earlier run, indexed by config) taken from it.

    Only for configurations whose maps have not changed since ``previous``
    was written (the caller checks); ``scores_from`` says which rows are
    carried.
    """
    summary = summary.copy()
    carried = [c for c in summary.index if c in previous.index]
    for column in SCORE_COLUMNS:
        summary.loc[carried, column] = previous.loc[carried, column]
    summary["scores_from"] = ["previous run" if c in carried else "this run"
                              for c in summary.index]
    return summary


def per_class_means(results: pd.DataFrame, configs: list[str]) -> dict[str, pd.DataFrame]:
    """Per metric (AUC, NSS, LCC), the mean per class (rows) and config (columns)."""
    tables = {}
    for metric in ("auc", "nss", "lcc"):
        rows = results[results["metric"] == metric]
        table = rows.pivot_table(index="class", columns="config", values="value",
                                 aggfunc="mean")
        table = table[[c for c in configs if c in table.columns]]
        table.loc["Average"] = rows.groupby("config")["value"].mean()
        tables[metric] = table
    return tables


def missed_gates(gates: pd.DataFrame) -> pd.Series:
    """Per reading, the gates it misses (comma-separated, ``"none"`` if it passes all)."""
    return pd.Series({config: ", ".join(g for g in GATES if not row[g]) or "none"
                      for config, row in gates.iterrows()}, dtype=str)


def write_outputs(out: Path, summary: pd.DataFrame, choice: str | None,
                  per_class: dict[str, pd.DataFrame], lambdas: pd.DataFrame | None) -> None:
    """``summary.csv/.md``, ``landmarks_<metric>_per_class.csv/.md``, ``lambda.csv/.md``."""
    shown = summary.copy()
    shown.insert(0, "params", [json.dumps(configurations()[c][1]) for c in shown.index])
    shown["chosen"] = ["yes" if c == choice else "" for c in shown.index]
    with atomic_write(out / "summary.csv") as handle:
        shown.to_csv(handle)
    brief = summary[[c for c in ("synthetic_auc", "synthetic_nss", "synthetic_lcc",
                                 "landmarks_auc", "landmarks_nss", "landmarks_lcc",
                                 "stability_fig9_noise", "stability_jitter_1e-3R",
                                 "rotation_min", "subsample_median",
                                 "seconds_mesh_336",
                                 "cost_vs_first_build", "cost_vs_first_build_1e6",
                                 "gates_missed", "scores_from")
                  if c in summary]].copy()
    brief.index = [f"**{c}**" if c == choice else c for c in brief.index]
    brief.index.name = "config"
    with atomic_write(out / "summary.md") as handle:
        handle.write(markdown_table(brief))
    write_markdown_html(out / "summary.md", "SCS readings: summary")  # summary.html
    for metric, table in per_class.items():
        with atomic_write(out / f"landmarks_{metric}_per_class.csv") as handle:
            table.to_csv(handle)
        with atomic_write(out / f"landmarks_{metric}_per_class.md") as handle:
            handle.write(markdown_table(table.T))
    if lambdas is not None:
        with atomic_write(out / "lambda.csv") as handle:
            lambdas.to_csv(handle)
        with atomic_write(out / "lambda.md") as handle:
            handle.write(markdown_table(lambdas))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    data = shared_data_home()
    parser.add_argument("--out", type=Path, default=Path("reports/scs_readings"))
    parser.add_argument("--meshes", type=Path, default=data / "shrec07-psb" / "Meshes",
                        help="SHREC 2007 meshes for stability and speed")
    parser.add_argument("--landmarks", type=Path, default=data / "shrec07-landmarks-dev",
                        help="landmark dev data (Corrs/, Meshes/)")
    parser.add_argument("--stability-ids", default="1..400",
                        help="meshes for the stability measure (ids; missing files skipped)")
    parser.add_argument("--lambda", dest="lambdas", action=argparse.BooleanOptionalAction,
                        default=True,
                        help="write the λ table under the chosen reading (--no-lambda: keep "
                             "lambda.csv/.md as they are)")
    parser.add_argument("--lambda-ids", default=None,
                        help="meshes of the λ table's stability (ids; default: --stability-ids)")
    parser.add_argument("--gate-ids", default=None,
                        help="landmark dev meshes of the rotation and subsample gates (ids; "
                             "default: the first of each class)")
    parser.add_argument("--carry-scores", type=Path, default=None,
                        help="summary.csv of an earlier run: its configurations are not "
                             "scored again, their mean scores are read from it (only for "
                             "configurations whose maps have not changed since)")
    parser.add_argument("--runs-dir", type=Path, default=Path("reports/runs"))
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--part", choices=("all", "scores", "stability", "report"),
                        default="all",
                        help="'scores' or 'stability' alone (to run the two in parallel); "
                             "'report' reads existing runs as they are and writes the report; "
                             "'all' computes what is missing and writes the report")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    configs = configurations()

    datasets = {"synthetic": "synthetic", "landmarks": f"landmarks:{args.landmarks}"}
    previous = (pd.read_csv(args.carry_scores, index_col="config")
                if args.carry_scores is not None else pd.DataFrame())
    scored = {name: c for name, c in configs.items() if name not in previous.index}
    if args.part != "stability":
        scores = {name: measure_scores(spec, scored, args.runs_dir, args.jobs,
                                       reuse=args.part == "report")
                  for name, spec in datasets.items()}
    ids = [i for i in parse_ids(args.stability_ids) if (args.meshes / f"{i}.off").exists()]
    stability_file = args.out / "stability_per_model.csv"
    if args.part != "scores":
        stability = measure_stability(args.meshes, ids, configs, stability_file, args.jobs)
        dev_ids = [int(i) for i in get_dataset(datasets["landmarks"]).ids]
        gate_ids = (gate_model_ids(dev_ids) if args.gate_ids is None
                    else [i for i in parse_ids(args.gate_ids) if i in set(dev_ids)])
        readings = {name: c for name, c in configs.items() if name in READINGS}
        gates = measure_gates(datasets["landmarks"], gate_ids, readings,
                              args.out / "gates_per_model.csv", args.jobs)
    if args.part in ("scores", "stability"):
        return 0
    speed = measure_speed(args.meshes / f"{SPEED_MESH}.off", configs)
    with atomic_write(args.out / "speed.csv") as handle:
        speed.to_csv(handle, index=False)
    summary = carry_scores(summarise(scores, stability, speed, gates), previous)
    try:
        choice, dense = select_default(summary)
    except ValueError as exc:
        print(f"scs_readings: {exc}", file=sys.stderr)
        choice, dense = None, {}
    summary["cost_vs_first_build_1e6"] = pd.Series(dense)
    summary["gates_missed"] = missed_gates(gate_table(summary, dense))
    per_class = per_class_means(scores["landmarks"], list(configs))
    lambda_ids = (ids if args.lambda_ids is None else
                  [i for i in parse_ids(args.lambda_ids) if (args.meshes / f"{i}.off").exists()])
    lambdas = (lambda_table(datasets, READINGS[choice], args.runs_dir, args.jobs, args.meshes,
                            lambda_ids, args.out / "lambda_stability_per_model.csv",
                            reuse=args.part == "report")
               if choice and args.lambdas else None)
    write_outputs(args.out, summary, choice, per_class, lambdas)
    print(markdown_table(summary))
    if choice is not None:
        row = summary.loc[choice]
        print(f"chosen reading: {choice}; stability {row['stability_fig9_noise']:.4f} "
              f"(gate {STABILITY_GATE}), rotation min r {row['rotation_min']:.6f} (gate "
              f"{ROTATION_GATE}), subsample median r {row['subsample_median']:.4f} (gate "
              f"{SUBSAMPLE_GATE}), cost {row['cost_vs_first_build']:.3f}x on mesh "
              f"{SPEED_MESH}, {dense.get(choice, float('nan')):.2f}x at {DENSE_POINTS} points "
              f"(gate {COST_GATE}x); gates missed: {row['gates_missed']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
