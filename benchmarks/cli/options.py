"""What the commands that run methods share: dataset and execution options, run names, running.

``run``, ``sweep``, ``reproduce`` and ``robustness`` take the same dataset and
execution options; ``table1``, ``plot``, ``compare`` and ``baseline`` find a
run folder the same way (:func:`resolve_run`).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from benchmarks.reporting.history import default_history_path
from benchmarks.runs.cache import MapCache
from benchmarks.runs.specs import MethodSpec
from datasets.io import check_writable
from datasets.io.storage import cache_home
from datasets.registry import DATASET_SPECS
from saliency import available_methods

RUNS_DIR = Path("reports") / "runs"
HISTORY = Path("reports") / "history.csv"
BASELINES = Path("reports") / "baselines"
DEFAULT_METHODS = "scs,rs"

METHODS_HELP = f"""\
comma-separated method specs. NAME (a registered method: {', '.join(available_methods())}),
NAME:KEY=VALUE[,KEY=VALUE...] (parameters; a KEY=VALUE item without ':' continues the
previous spec, e.g. 'scs,scs:lam=0.5,fusion=sum,rs' is three specs), file:LABEL=DIR
(precomputed vertex maps DIR/<id>.val), hs (the human baseline, needs participants),
gold (the gold standard: all other participants predict the one left out).
May be repeated. Default: {DEFAULT_METHODS}"""

DATASET_HELP = "dataset spec, default synthetic: " + ", ".join(DATASET_SPECS)


def add_dataset_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("dataset")
    group.add_argument("--dataset", default="synthetic", metavar="SPEC", help=DATASET_HELP)
    group.add_argument("--meshes", metavar="PATH",
                       help="landmarks only: the SHREC folder with Meshes/, when PATH holds "
                       "Corrs/ alone")
    group.add_argument("--points", choices=("vertices", "surface"),
                       help="what methods see: the mesh vertices or a surface sampling")
    group.add_argument("--n-points", type=int, help="points sampled with --points surface")
    group.add_argument("--noise", type=float,
                       help="Gaussian noise, fraction of the mean nearest-neighbour distance")
    group.add_argument("--subsample", type=float, help="fraction of the points kept")
    group.add_argument("--positive-mass", type=float, metavar="FRACTION",
                       help="maps and meshmamba: share of the ground truth's mass the derived "
                       "AUC/NSS positives hold, when the data has no fixations (default 0.05)")
    group.add_argument("--transfer", choices=("covered", "dense"), dest="sal3d_transfer",
                       help="sal3d only: score on the mesh, rows matched to vertices within "
                       "1e-4 (covered: matched vertices only) or each vertex its nearest row "
                       "(dense); default: the 20,000-row domain")
    group.add_argument("--models", metavar="IDS", help="comma-separated model ids (default all)")


def add_execution_options(
    parser: argparse.ArgumentParser, *, history: bool = True,
    seed_help: str = "seed of the metrics and of methods' seed parameter (default 0)",
    default_jobs: int = 1,
) -> None:
    """The execution options of every command that runs methods on a dataset.

    ``history``: also ``--history`` / ``--no-history`` (runs that append to
    the history of scores). ``default_jobs``: ``--jobs`` when not given.
    """
    group = parser.add_argument_group("execution")
    group.add_argument("--name", metavar="RUN",
                       help="run name (folder under --runs-dir); an existing run is resumed")
    group.add_argument("--runs-dir", type=Path, default=RUNS_DIR,
                       help=f"where run folders go (default {RUNS_DIR})")
    group.add_argument("--seed", type=int, default=0, help=seed_help)
    group.add_argument("--jobs", type=int, default=default_jobs,
                       help="parallel workers, -1 = all cores (default "
                            f"{'all cores' if default_jobs == -1 else default_jobs})")
    group.add_argument("--backend", choices=("joblib", "dask"), default="joblib",
                       help="joblib (default) or dask (needs --scheduler)")
    group.add_argument("--scheduler", metavar="ADDRESS",
                       help="Dask scheduler address, e.g. tcp://host:8786")
    group.add_argument("--cache-dir", type=Path,
                       help=f"map cache (default $PCSAL_CACHE_DIR or {cache_home()})")
    group.add_argument("--no-cache", action="store_true", help="neither read nor write the cache")
    if history:
        where = group.add_mutually_exclusive_group()
        where.add_argument("--history", type=Path, nargs="?", const=HISTORY, metavar="PATH",
                           help="append the run's scores to the committed history "
                                f"{HISTORY} (or to PATH) instead of your own "
                                "(default: history.csv in $PCSAL_DATA_DIR, "
                                f"{default_history_path()})")
        where.add_argument("--no-history", action="store_true",
                           help="do not append to any history")
    group.add_argument("--quiet", action="store_true", help="no progress bar")


def add_protocol_option(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """``--protocol``: whose scoring (:mod:`metrics.protocols`; default ``mit``, pcsal's own)."""
    from metrics.protocols import DEFAULT_PROTOCOL, PROTOCOL_NAMES

    parser.add_argument(
        "--protocol", choices=PROTOCOL_NAMES, default=DEFAULT_PROTOCOL,
        help="scoring protocol: mit (default: pcsal's area-weighted scoring, Tasse et al.'s "
             "AUC/NSS/LCC and the MIT metrics on the surface), meshmamba (Mesh Mamba's per-face "
             "CC/SIM/KLD), 3dva (3DVA's visible-vertex LCC/AUC, best of 4 smoothings), "
             "pysaliency (pysaliency's CC/SIM/KLD on the values); README, Protocols",
    )


def add_metric_options(parser: argparse.ArgumentParser) -> None:
    """``--protocol``, ``--metrics`` and ``--weighting``: what a run scores and how."""
    from metrics import METRIC_NAMES, PROTOCOL_METRICS, WEIGHTINGS

    group = parser.add_argument_group("metrics")
    add_protocol_option(group)
    group.add_argument(
        "--metrics", metavar="NAMES",
        help=f"comma-separated metrics ({', '.join(METRIC_NAMES)}; default "
             f"{','.join(PROTOCOL_METRICS)} under mit, Tasse et al.'s, every key of their score; "
             "under another protocol, every metric it defines); the distribution metrics need "
             "a continuous ground truth; emd needs pcsal[emd]",
    )
    group.add_argument(
        "--weighting", choices=WEIGHTINGS,
        help="mit only: vertex weights of the distribution metrics, area (default) or uniform "
             "(the MIT/pysaliency formula on the vertex values)",
    )


def protocol_weighting(args: argparse.Namespace) -> str:
    """``--weighting`` (default area), refused with a protocol that fixes its own weights.

    Raises
    ------
    ValueError
        ``--weighting`` given with a protocol other than ``mit``.
    """
    from metrics.protocols import DEFAULT_PROTOCOL

    protocol = getattr(args, "protocol", DEFAULT_PROTOCOL)
    weighting = getattr(args, "weighting", None)
    if weighting is not None and protocol != DEFAULT_PROTOCOL:
        raise ValueError(f"--weighting: protocol {protocol} fixes its own weights (only mit "
                         "takes --weighting)")
    return weighting or "area"


def metric_options(args: argparse.Namespace) -> dict[str, Any]:
    """``run_benchmark``'s ``metric_names``, ``weighting`` and ``protocol`` from
    :func:`add_metric_options` (no ``--metrics``: the protocol's own)."""
    from metrics.protocols import DEFAULT_PROTOCOL

    return {
        "metric_names": getattr(args, "metrics", None),
        "weighting": protocol_weighting(args),
        "protocol": getattr(args, "protocol", DEFAULT_PROTOCOL),
    }


def dataset_options(args: argparse.Namespace) -> dict[str, Any]:
    names = ("points", "n_points", "noise", "subsample", "meshes", "positive_mass",
             "sal3d_transfer")
    return {name: getattr(args, name) for name in names if getattr(args, name) is not None}


def model_ids(args: argparse.Namespace) -> list[str] | None:
    if not args.models:
        return None
    return [item.strip() for item in args.models.split(",") if item.strip()]


def make_dataset(spec: str, options: dict[str, Any]):
    from datasets import get_dataset

    return get_dataset(spec, **options)


def default_run_name(prefix: str, dataset_spec: str) -> str:
    stamp = datetime.now(UTC).strftime("%Y%m%d-%H%M%S")
    return f"{prefix}{dataset_spec.split(':', 1)[0]}-{stamp}"


def resolve_run(text: str, runs_dir: Path = RUNS_DIR) -> Path:
    """A run folder given as a path or as a name under ``runs_dir``."""
    for candidate in (Path(text), runs_dir / text):
        if (candidate / "manifest.json").is_file():
            return candidate
    raise FileNotFoundError(f"{text}: no such run (neither a run folder nor a run in {runs_dir})")


def history_path(args: argparse.Namespace) -> Path | None:
    """The history file a run appends to: none with ``--no-history``, the committed
    ``reports/history.csv`` (or PATH) with ``--history [PATH]``, else the user's own
    (:func:`benchmarks.reporting.history.default_history_path`), so that a run leaves a
    clone of the repository as it was."""
    if getattr(args, "no_history", True):
        return None
    return args.history if args.history is not None else default_history_path()


def check_options(args: argparse.Namespace, specs: Sequence[MethodSpec] = ()) -> None:
    """Fail fast: check the execution, metric and output options of ``args`` and the extras
    that ``specs`` need, before any dataset is built or map computed.

    Raises
    ------
    ValueError
        A bad backend, scheduler, job count, metric or weighting; an output
        (``--runs-dir``, the history file) that cannot be written.
    benchmarks.runs.requirements.MissingDependencyError
        An option needs an extra that is not installed (the message says how to install it).
    """
    from benchmarks.runs import requirements
    from benchmarks.runs.runner import check_execution, check_scoring
    from metrics.protocols import get_protocol

    check_execution(jobs=args.jobs, backend=args.backend, scheduler=args.scheduler)
    if hasattr(args, "metrics"):
        check_scoring(args.metrics, protocol_weighting(args),
                      get_protocol(getattr(args, "protocol", None) or "mit"))
    requirements.require_for_specs(specs)
    check_writable(args.runs_dir, "--runs-dir")
    history = history_path(args)
    if history is not None:
        check_writable(history, "--history", folder=False)


def execute(args: argparse.Namespace, specs: list[MethodSpec], name: str,
             extra_manifest: dict[str, Any] | None = None, history: bool = True,
             dataset=None, folds=None):
    """Run ``specs`` with the dataset and execution options of ``args``; print the summary.

    The run's lines go to :func:`history_path` unless ``history=False``.
    ``dataset``: the one ``args`` names, when the caller has built it already
    (``pcsal reproduce``'s runs share one, so its checksum is computed once).
    ``folds``: the fits of learned recipes (:mod:`benchmarks.runs.cross_validation`).
    """
    from benchmarks.reporting.history import append_history
    from benchmarks.runs.run_folder import OK, load_run
    from benchmarks.runs.runner import run_benchmark

    options = dataset_options(args)
    dataset = dataset if dataset is not None else make_dataset(args.dataset, options)
    cache = MapCache(args.cache_dir, enabled=not args.no_cache)
    start = time.perf_counter()
    summary = run_benchmark(
        dataset, specs, args.runs_dir / name, dataset_spec=args.dataset,
        dataset_options=options, model_ids=model_ids(args), seed=args.seed, jobs=args.jobs,
        backend=args.backend, scheduler=args.scheduler, cache=cache, progress=not args.quiet,
        extra_manifest=extra_manifest, folds=folds, **metric_options(args),
    )
    print(summary.describe())
    print(f"wrote {summary.run_dir} in {time.perf_counter() - start:.1f} s")
    run = load_run(summary.run_dir)
    history_file = history_path(args) if history else None
    if history_file is not None and (run.results["status"] == OK).any():
        append_history(run, history_file)
    return run, summary


def print_summary(run) -> None:
    from benchmarks.reporting.tables import map_agreement, summary_table
    from benchmarks.runs.run_folder import UNSCORED

    if (run.results["status"] == UNSCORED).all():
        agreement = map_agreement(run)
        if not agreement.empty:
            print("agreement between maps (median per-model Pearson r):")
            print(agreement.to_string(float_format=lambda v: f"{v:.3f}"))
        return
    print(summary_table(run).to_string(float_format=lambda v: f"{v:.3f}"))
