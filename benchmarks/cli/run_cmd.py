"""``pcsal run`` (score methods on a dataset) and ``pcsal reproduce`` (the paper's experiments)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from benchmarks.cli.options import (
    DEFAULT_METHODS,
    METHODS_HELP,
    add_dataset_options,
    add_execution_options,
    add_metric_options,
    check_options,
    dataset_options,
    default_run_name,
    execute,
    make_dataset,
    model_ids,
    print_summary,
)
from benchmarks.cli.sweep_cmd import SWEEP_FUSIONS, SWEEP_LAMS
from benchmarks.runs.specs import (
    GOLD,
    HUMAN,
    MethodSpec,
    lam_fusion_specs,
    parse_spec,
    parse_spec_list,
)
from saliency import available_methods

if TYPE_CHECKING:
    from benchmarks.runs.run_folder import LoadedRun


def cmd_run(args: argparse.Namespace) -> int:
    specs = parse_spec_list(args.methods or [DEFAULT_METHODS])
    check_options(args, specs)
    name = args.name or default_run_name("", args.dataset)
    dataset = folds = None
    if args.cv is not None or args.train is not None:
        from benchmarks.runs.cache import MapCache
        from benchmarks.runs.cross_validation import prepare_learned

        dataset = make_dataset(args.dataset, dataset_options(args))
        train = make_dataset(args.train, {}) if args.train else None
        folds = prepare_learned(
            dataset, model_ids(args) or list(dataset.ids), specs, args.runs_dir / name,
            cv=args.cv, group=args.group, train=train, train_spec=args.train or "",
            seed=args.seed, cache=MapCache(args.cache_dir, enabled=not args.no_cache),
            dataset_spec=args.dataset)
        print(f"fitted {len(folds.fits)} learned model(s): " + (
            f"{folds.plan.k} folds grouped by {folds.plan.group}" if args.cv else
            f"on {args.train}") + f" (folds: {args.runs_dir / name / 'folds.csv'})")
    run, summary = execute(args, specs, name, dataset=dataset, folds=folds)
    print_summary(run)
    if args.report:
        from benchmarks.reporting.report import write_report

        index = write_report(run)
        print(f"report: {index}  (explore it: {index.with_suffix('.html')})")
    return 1 if len(summary.failures) else 0


def reproduce_methods(dataset) -> list[MethodSpec]:
    """The paper's method, RS, HS and the gold standard (when the data has participants and
    allows a human baseline), then every other method but the learned recipes (a recipe is
    fitted per fold: ``pcsal run --cv``, ``reports/learned/``)."""
    from benchmarks.runs.cross_validation import is_recipe

    names = ["scs", "rs"] + [m for m in available_methods() if m not in ("scs", "rs")]
    specs = [spec for spec in (parse_spec(name) for name in names if name in available_methods())
             if not is_recipe(spec)]
    first = dataset.load(dataset.ids[0])
    if first.participants and not dataset.no_human_baseline:
        specs[2:2] = [parse_spec(HUMAN), parse_spec(GOLD)]
    return specs


def write_reports(reports: list[tuple[LoadedRun, dict[str, Any]]], workers: int
                  ) -> list[Path]:
    """``write_report(run, **options)`` of each ``(run, options)``; their ``index.md`` paths.

    With ``workers`` > 1 the reports are written side by side in joblib's
    workers **[choice]**: on a first ``pcsal reproduce`` the sweep's report
    and the main one (figures drawn, qualitative grids rendered: about 14 and
    11 s of CPU) would otherwise take turns on one core while the others idle.
    A resumed run, whose figures and tables are reused, writes them here, one
    after the other, rather than start workers.
    """
    from benchmarks.reporting.report import write_report

    if workers <= 1 or len(reports) <= 1:
        return [write_report(run, **options) for run, options in reports]
    from joblib import Parallel, delayed

    return Parallel(n_jobs=min(workers, len(reports)))(
        delayed(write_report)(run, **options) for run, options in reports)


def cmd_reproduce(args: argparse.Namespace) -> int:
    from benchmarks.reporting.report import has_qualitative, report_index

    if args.data is not None:
        if not Path(args.data).is_dir():
            raise FileNotFoundError(f"--data {args.data}: no such folder")
        args.dataset = f"shrec07:{args.data}"
    given = parse_spec_list(args.methods) if args.methods else []
    check_options(args, given)  # the default methods, at their defaults, need no extra
    start = time.perf_counter()
    dataset = make_dataset(args.dataset, dataset_options(args))
    specs = given or reproduce_methods(dataset)
    kind = args.dataset.split(":", 1)[0]
    base = args.name or ("reproduce" if kind == "synthetic" else f"reproduce-{kind}")
    run, summary = execute(args, specs, base, dataset=dataset)
    failures, computed = len(summary.failures), summary.computed_models
    reports: list[tuple[LoadedRun, dict[str, Any]]] = []
    links = []
    if not args.no_sweep and "scs" in available_methods():
        sweep_run, sweep_summary = execute(
            args, lam_fusion_specs("scs", SWEEP_LAMS, SWEEP_FUSIONS), f"{base}-sweep",
            extra_manifest={"sweep": {"lam": SWEEP_LAMS, "fusion": SWEEP_FUSIONS}},
            history=False,  # 30 variants of scs: the main run's lines are the headline
            dataset=dataset,
        )
        failures += len(sweep_summary.failures)
        computed = max(computed, sweep_summary.computed_models)
        reports.append((sweep_run, {}))
        links.append(("λ and fusion sweep of scs", report_index(sweep_run.path)))
    reports.append((run, {"qualitative": has_qualitative() and not args.no_qualitative,
                          "links": links}))
    # side by side only when this call ran models in workers (a first run: figures to draw)
    workers = 1 if args.jobs == 1 or args.backend != "joblib" else min(2, computed)
    index = write_reports(reports, workers)[-1]
    print_summary(run)
    print(f"report: {index}  ({time.perf_counter() - start:.1f} s in all; explore it: "
          f"{index.with_suffix('.html')})")
    return 1 if failures else 0



def register(subparsers: argparse._SubParsersAction) -> None:
    formatter = argparse.RawDescriptionHelpFormatter

    run = subparsers.add_parser(
        "run", help="score methods on a dataset", formatter_class=formatter,
        description="Score method specs on a dataset; writes reports/runs/RUN/ (results.csv, "
                    "manifest.json, maps). Exit status 1 when some model failed.\n\n"
                    + METHODS_HELP)
    add_dataset_options(run)
    run.add_argument("--methods", action="append", metavar="SPECS", help=METHODS_HELP)
    add_metric_options(run)
    add_execution_options(run)
    run.add_argument("--report", action="store_true", help="also write the report folder")
    learned = run.add_argument_group(
        "learned methods", "a learned recipe (learned:features=...,target=...,estimator=..., "
        "no model=) is fitted by the run, never on the models it scores")
    learned.add_argument("--cv", type=int, metavar="K",
                         help="K-fold cross-validation: each fold's models are scored by a fit "
                              "on the other folds")
    learned.add_argument("--group", choices=("model", "class"), default="model",
                         help="what a fold keeps together (default model; class: no class is "
                              "in a fold's training and scored models at once)")
    learned.add_argument("--train", metavar="SPEC",
                         help="fit on this dataset instead, and score every run model")
    run.set_defaults(func=cmd_run)

    reproduce = subparsers.add_parser(
        "reproduce", help="the paper's experiments and the full report",
        formatter_class=formatter,
        description="Without --data: the paper's method, RS, HS and every registered method "
                    "on the synthetic benchmark, the λ/fusion sweep of scs and the full "
                    "report (reports/runs/reproduce/report/index.md). With --data PATH (a "
                    "SchellingData folder), or --dataset shrec07 after 'pcsal datasets fetch "
                    "shrec07': the same on SHREC 2007, i.e. Table 1 beside the published "
                    "columns.")
    reproduce.add_argument("--data", type=Path, metavar="PATH", help="SchellingData folder")
    add_dataset_options(reproduce)
    reproduce.add_argument("--methods", action="append", metavar="SPECS",
                           help="override the method list (see pcsal run --help)")
    reproduce.add_argument("--no-sweep", action="store_true", help="skip the λ/fusion sweep")
    add_metric_options(reproduce)
    reproduce.add_argument("--no-qualitative", action="store_true",
                           help="skip the rendered map grids")
    # the main job uses the machine: all cores, one worker per model at most **[choice]**
    add_execution_options(reproduce, default_jobs=-1)
    reproduce.set_defaults(func=cmd_reproduce)
