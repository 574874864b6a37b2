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
* **speed**: the fastest of seven runs on mesh 336 (15,505 vertices), the
  SCS readings interleaved among themselves in a rotating order
  (:func:`measure_speed`), and the 10^6-point cost of the candidates.

The default rule (:func:`choose_default`): among the SCS readings whose
median stability at Fig. 9 noise over the real meshes is at least 0.9 and
whose time on mesh 336 and on 10^6 points is at most 1.5x the first
build's, the best mean of the landmark and synthetic mean AUCs.

Outputs in ``--out``: ``stability_per_model.csv`` (reused on a rerun: only
missing rows are computed), ``landmarks_{auc,nss,lcc}_per_class.csv/.md``,
``speed.csv``, ``summary.csv`` / ``summary.md`` (one row per configuration,
the choice marked) and ``lambda.csv`` / ``lambda.md`` (λ under the chosen
reading).

Run: ``python -m benchmarks.studies.scs_readings [--out reports/scs_readings]
[--meshes FOLDER] [--landmarks FOLDER] [--stability-ids 1..400] [--jobs 1]``.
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
from benchmarks.runs.run_folder import OK, load_run
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import parse_spec
from benchmarks.studies.cs_vs_published import parse_ids
from datasets import get_dataset
from datasets.io import atomic_write, read_points
from datasets.io.storage import shared_data_home
from datasets.sampling import add_noise
from datasets.shrec07 import class_of_id
from datasets.synthetic import bumpy_sphere_cloud
from metrics.stability import map_stability
from saliency import make_method
from saliency.base import SaliencyMethod
from saliency.geometry import bounding_radius

FIRST_BUILD = {"radius_rule": "knn_floor", "radius": 0.02, "k_min": 8,
               "atom_norm": "none", "feature_scaling": "raw"}


def _reading(**changes: Any) -> dict[str, Any]:
    return {**FIRST_BUILD, **changes}


# name -> SCS parameters; every reading spells out all five study parameters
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
}
REFERENCES: dict[str, tuple[str, dict[str, Any]]] = {"cs": ("cs", {}), "pw": ("pw", {})}
PERTURBATIONS = ("fig9_noise", "jitter_1e-3R")
FIG9_NOISE = 0.3  # σ as a fraction of the mean nearest-neighbour distance
JITTER = 1e-3  # σ as a fraction of the bounding radius R
STABILITY_GATE = 0.9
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


def measure_stability(meshes: Path, ids: list[int], configs: dict[str, tuple[str, dict]],
                      out: Path, jobs: int = 1) -> pd.DataFrame:
    """Per-model stability, appended to ``out`` model by model (a rerun resumes).

    Rows made by other code (their ``code``, :func:`benchmarks.runs.cache.code_version`
    of the method package, differs from the current one) are dropped and
    computed again. With ``jobs`` > 1 the models are computed in that many
    processes; this process alone writes ``out``.
    """
    table = pd.read_csv(out, dtype={"code": str}) if out.exists() else None
    if table is not None:
        table = table[table.get("code", pd.Series(index=table.index, dtype=str))
                      == code_version(SaliencyMethod)]
    done = (set() if table is None
            else set(zip(table["model_id"].astype(int), table["config"], strict=True)))
    todo = [(model_id, {name: c for name, c in configs.items() if (model_id, name) not in done})
            for model_id in ids if (meshes / f"{model_id}.off").exists()]
    todo = [(model_id, missing) for model_id, missing in todo if missing]
    computed = Parallel(n_jobs=jobs, return_as="generator")(
        delayed(stability_rows)(meshes / f"{model_id}.off", model_id, missing)
        for model_id, missing in todo)
    for count, ((model_id, _), rows) in enumerate(zip(todo, computed, strict=True), 1):
        rows = pd.DataFrame(rows, columns=STABILITY_COLUMNS)
        table = rows if table is None else pd.concat([table, rows], ignore_index=True)
        with atomic_write(out) as handle:
            table.to_csv(handle, index=False)
        print(f"stability: model {model_id} ({count}/{len(todo)})", file=sys.stderr, flush=True)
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


def choose_default(summary: pd.DataFrame, dense: dict[str, float] | None = None) -> str:
    """The default reading (the rule of the study; see ``reports/scs_readings/README.md``).

    1. Gates: median Pearson stability at Fig. 9 noise >= :data:`STABILITY_GATE`;
       time at most :data:`COST_GATE` x the first build's on mesh 336 and, where
       measured (``dense``), on 10^6 points (the performance bound a default must
       meet).
    2. Among the readings that pass both, the best mean of the landmark and
       synthetic mean AUCs.
    3. If none passes both, the stability target comes first: the cheapest of
       the stable readings (its largest measured cost ratio), and the cost
       bound is missed (the caller reports it). A reading is not given up
       for speed at the price of the issue's target; how far it is over the
       bound is an engineering gap, reported.
    4. If no reading is stable, the target is missed and the default is the
       most stable reading within the cost gates.

    Parameters
    ----------
    summary : DataFrame indexed by config, with columns ``landmarks_auc``,
        ``synthetic_auc``, ``stability_fig9_noise`` and ``cost_vs_first_build``.
    dense : dict, optional
        Cost at 10^6 points over the first build's, per reading measured.

    Raises
    ------
    ValueError
        No SCS reading is stable, and none is within the cost gates.
    """
    readings = summary.loc[[c for c in summary.index if c in READINGS]]
    dense = dense or {}
    cost = pd.Series([cost_ratio(readings, c, dense) for c in readings.index],
                     index=readings.index, dtype=float)
    affordable = cost <= COST_GATE
    stable = readings["stability_fig9_noise"] >= STABILITY_GATE
    if not (affordable.any() or stable.any()):
        raise ValueError(f"no SCS reading is stable or within {COST_GATE}x the first build's "
                         "time")
    passing = readings[stable & affordable]
    if len(passing):
        return str(passing[["landmarks_auc", "synthetic_auc"]].mean(axis=1).idxmax())
    if stable.any():
        return str(cost[stable].idxmin())
    return str(readings.loc[affordable, "stability_fig9_noise"].idxmax())


def cost_ratio(summary: pd.DataFrame, config: str, dense: dict[str, float]) -> float:
    """The larger of ``config``'s measured costs over the first build's: on mesh 336
    (``summary``) and, where measured (``dense``), on 10^6 points."""
    return max(float(summary.loc[config, "cost_vs_first_build"]), dense.get(config, 0.0))


def passes_gates(summary: pd.DataFrame, config: str, dense: dict[str, float]) -> bool:
    """Whether ``config`` meets both gates of :func:`choose_default`."""
    return bool(summary.loc[config, "stability_fig9_noise"] >= STABILITY_GATE
                and cost_ratio(summary, config, dense) <= COST_GATE)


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
              speed: pd.DataFrame) -> pd.DataFrame:
    """One row per configuration: mean scores per dataset, median stabilities over the
    meshes, seconds."""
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
                                 "seconds_mesh_336",
                                 "cost_vs_first_build", "cost_vs_first_build_1e6")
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
    if args.part != "stability":
        scores = {name: measure_scores(spec, configs, args.runs_dir, args.jobs,
                                       reuse=args.part == "report")
                  for name, spec in datasets.items()}
    ids = [i for i in parse_ids(args.stability_ids) if (args.meshes / f"{i}.off").exists()]
    stability_file = args.out / "stability_per_model.csv"
    if args.part != "scores":
        stability = measure_stability(args.meshes, ids, configs, stability_file, args.jobs)
    if args.part in ("scores", "stability"):
        return 0
    speed = measure_speed(args.meshes / f"{SPEED_MESH}.off", configs)
    with atomic_write(args.out / "speed.csv") as handle:
        speed.to_csv(handle, index=False)
    summary = summarise(scores, stability, speed)
    try:
        choice, dense = select_default(summary)
    except ValueError as exc:
        print(f"scs_readings: {exc}", file=sys.stderr)
        choice, dense = None, {}
    summary["cost_vs_first_build_1e6"] = pd.Series(dense)
    per_class = per_class_means(scores["landmarks"], list(configs))
    lambdas = (lambda_table(datasets, READINGS[choice], args.runs_dir, args.jobs, args.meshes,
                            ids, args.out / "lambda_stability_per_model.csv",
                            reuse=args.part == "report")
               if choice else None)
    write_outputs(args.out, summary, choice, per_class, lambdas)
    print(markdown_table(summary))
    if choice is not None:
        row = summary.loc[choice]
        stable = row["stability_fig9_noise"] >= STABILITY_GATE
        within = cost_ratio(summary, choice, dense) <= COST_GATE
        print(f"chosen reading: {choice}; stability {row['stability_fig9_noise']:.4f} "
              f"({'meets' if stable else 'misses'} the target {STABILITY_GATE}); cost "
              f"{row['cost_vs_first_build']:.3f}x on mesh {SPEED_MESH}, "
              f"{dense.get(choice, float('nan')):.2f}x at {DENSE_POINTS} points "
              f"({'within' if within else 'over'} the bound {COST_GATE}x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
