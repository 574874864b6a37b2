"""``pcsal robustness``: scores and map stability of methods under degraded input."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from benchmarks.cli.options import (
    DATASET_HELP,
    METHODS_HELP,
    add_execution_options,
    check_options,
    default_run_name,
    make_dataset,
)
from benchmarks.runs.cache import MapCache
from benchmarks.runs.robustness import DEFAULT_SCAN_RESOLUTION
from benchmarks.runs.specs import parse_spec_list
from datasets.io import check_writable

DEFAULT_METHODS = "scs,rs"


def _numbers(text: str | None, option: str, kind: type) -> tuple:
    """``"0,0.1,0.3"`` -> ``(0.0, 0.1, 0.3)``; None -> ``()``."""
    if text is None:
        return ()
    values = []
    for item in (part.strip() for part in text.split(",")):
        try:
            values.append(kind(item))
        except ValueError:
            what = "a whole number" if kind is int else "a number"
            raise ValueError(f"{option}: {item!r} is not {what} (give a comma-separated "
                             "list, e.g. 0,0.1,0.3)") from None
    return tuple(values)


def cmd_robustness(args: argparse.Namespace) -> int:
    from benchmarks.reporting.robustness_report import write_robustness_report
    from benchmarks.runs.robustness import RobustnessPlan, run_robustness

    plan = RobustnessPlan(
        noise=_numbers(args.noise, "--noise", float),
        subsample=_numbers(args.subsample, "--subsample", float),
        resample=_numbers(args.resample, "--resample", int),
        scans=args.scans, rotations=args.rotations, scan_resolution=args.scan_resolution,
        depth_noise=args.depth_noise,
    )
    specs = parse_spec_list(args.methods or [DEFAULT_METHODS])
    check_options(args, specs)
    name = args.name or default_run_name("robustness-", args.dataset)
    models = [m.strip() for m in args.models.split(",") if m.strip()] if args.models else None
    if not args.no_report:
        if args.report is not None:
            check_writable(args.report, "--report")
        if args.figure_model is not None and "noise" in plan.axes:
            known = models if models is not None else make_dataset(args.dataset, {}).ids
            if args.figure_model not in known:
                raise ValueError(f"--figure-model {args.figure_model}: not one of the run's "
                                 "models (see --models)")
    start = time.perf_counter()
    summary = run_robustness(
        args.dataset, specs, args.runs_dir / name, plan, model_ids=models, seed=args.seed,
        jobs=args.jobs, backend=args.backend, scheduler=args.scheduler,
        cache=MapCache(args.cache_dir, enabled=not args.no_cache), progress=not args.quiet,
    )
    print(summary.describe())
    print(f"wrote {summary.run_dir / 'results.csv'} in {time.perf_counter() - start:.1f} s")
    if not args.no_report:
        index = write_robustness_report(summary.run_dir, args.report, model_id=args.figure_model)
        print(f"report: {index}")
    return 1 if len(summary.failures) else 0


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "robustness", help="scores and map stability under noise, subsampling, scans, ...",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Run methods on perturbed versions of a dataset and report, per "
                    "perturbation level, their scores (against the ground truth carried onto "
                    "the perturbed input) and the stability of their maps (Pearson and "
                    "Spearman against the clean map). Writes RUNS_DIR/NAME/results.csv (the "
                    "run format plus axis and level), one ordinary run per level under "
                    "RUNS_DIR/NAME/levels/ (cached and resumable), and a report. Exit "
                    "status 1 when some model failed.\n\n" + METHODS_HELP)
    parser.add_argument("--dataset", default="synthetic", metavar="SPEC", help=DATASET_HELP)
    parser.add_argument("--methods", action="append", metavar="SPECS",
                        help=f"method specs (see pcsal run --help); default {DEFAULT_METHODS}")
    parser.add_argument("--models", metavar="IDS", help="comma-separated model ids (default all)")
    axes = parser.add_argument_group("perturbations (at least one)")
    axes.add_argument("--noise", metavar="LEVELS",
                      help="Gaussian noise levels, σ as a fraction of the mean nearest-neighbour "
                           "distance, e.g. 0,0.1,0.3,0.5")
    axes.add_argument("--subsample", metavar="LEVELS",
                      help="fractions of the points kept, in (0, 1], e.g. 1,0.5,0.25")
    axes.add_argument("--resample", metavar="N[,N...]",
                      help="area-uniform surface samples instead of the vertices")
    axes.add_argument("--scans", type=int, metavar="K",
                      help="K simulated range scans per model (Tasse et al. used 12)")
    axes.add_argument("--rotations", type=int, metavar="K", help="K random rigid rotations")
    axes.add_argument("--scan-resolution", type=int, default=DEFAULT_SCAN_RESOLUTION,
                      metavar="PIXELS",
                      help=f"rays along each side of a scan (default {DEFAULT_SCAN_RESOLUTION})")
    axes.add_argument("--depth-noise", type=float, default=0.0, metavar="FRACTION",
                      help="scan depth noise σ, fraction of the ray spacing (default 0)")
    add_execution_options(
        parser, history=False,
        seed_help="seed of the perturbations, the metrics and methods (default 0)")
    report = parser.add_argument_group("report")
    report.add_argument("--report", type=Path, metavar="DIR",
                        help="report folder (default RUNS_DIR/NAME/report)")
    report.add_argument("--figure-model", metavar="ID",
                        help="model of the maps-under-noise grid (default the first)")
    report.add_argument("--no-report", action="store_true", help="write results only")
    parser.set_defaults(func=cmd_robustness)
