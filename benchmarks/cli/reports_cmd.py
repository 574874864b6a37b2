"""``pcsal table1``, ``plot``, ``compare`` and ``baseline``: what is read off a finished run."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from benchmarks.cli.options import BASELINES, HISTORY, RUNS_DIR, resolve_run
from benchmarks.reporting.compare import CROSS_MACHINE_TOLERANCE, DEFAULT_TOLERANCE
from benchmarks.reporting.history import default_history_path


def cmd_table1(args: argparse.Namespace) -> int:
    from benchmarks.reporting.tables import table1, write_table
    from benchmarks.runs.run_folder import load_run

    run = load_run(resolve_run(args.run, args.runs_dir))
    table = table1(run, args.metric, published=not args.no_published)
    text = table.formatted(args.decimals)
    print(text.to_string())
    for note in table.notes():
        print(note)
    suffix = "" if args.metric == "auc" else f"_{args.metric}"
    stem = args.out or run.path / "report" / f"table1{suffix}"
    paths = write_table(text, stem, title=f"Table 1 ({args.metric}): {run.name}",
                        notes=table.notes(), csv_table=table.flat())
    print("wrote " + ", ".join(map(str, paths)))
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from benchmarks.reporting import plots
    from benchmarks.reporting.history import read_history

    if args.run is None and not args.history:
        raise ValueError("plot: give a RUN, --history, or both")
    if args.history:
        history_path = args.history_file or default_history_path()
        out = args.out or history_path.parent / "history"
        paths = plots.plot_history(read_history(history_path), out, metric=args.metric)
        print("wrote " + ", ".join(map(str, paths)))
    if args.run is not None:
        from benchmarks.reporting.report import write_report

        models = [m.strip() for m in args.models.split(",")] if args.models else None
        run_dir = resolve_run(args.run, args.runs_dir)
        print(f"report: {write_report(run_dir, qualitative=args.qualitative, model_ids=models)}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from benchmarks.reporting.compare import compare_run, read_baseline
    from benchmarks.runs.run_folder import load_run

    baseline = read_baseline(args.baseline)  # a bad baseline fails before the run is read
    run = load_run(resolve_run(args.run, args.runs_dir))
    comparison = compare_run(run, baseline, args.tolerance, args.subset,
                             cross_machine_tolerance=args.cross_machine_tolerance)
    print(comparison.table.to_string(index=False, float_format=lambda v: f"{v:+.4f}"
                                     if abs(v) < 0.1 else f"{v:.4f}"))
    if comparison.machine_differences:
        print("compare: the run and the baseline come from different machines (compared all "
              "the same; round-off up to the cross-machine tolerance "
              f"{args.cross_machine_tolerance:g} is expected):")
        for difference in comparison.machine_differences:
            print(f"  {difference}")
    same = int((comparison.table["status"] == "same").sum())
    print(f"compare: {same} of {len(comparison.table)} scores equal the baseline's within "
          f"{args.cross_machine_tolerance:g}")
    if comparison.passed:
        print(f"compare: OK, no score dropped by more than {args.tolerance}")
        return 0
    for problem in comparison.problems:
        print(f"compare: {problem}", file=sys.stderr)
    return 1


def cmd_baseline(args: argparse.Namespace) -> int:
    from benchmarks.reporting.compare import make_baseline, write_baseline
    from benchmarks.runs.run_folder import load_run

    run = load_run(resolve_run(args.run, args.runs_dir))
    out = args.out or BASELINES / f"{run.manifest['dataset']['name']}.json"
    print(f"wrote {write_baseline(make_baseline(run), out)}")
    return 0



def register(subparsers: argparse._SubParsersAction) -> None:
    table = subparsers.add_parser("table1", help="per-class table of a run (the paper's Table 1)")
    table.add_argument("run", metavar="RUN", help="run folder or run name")
    table.add_argument("--metric", default="auc",
                       help="metric key of the results (default auc; any of auc, nss, lcc, "
                            "auc_raw, ..., or a distribution metric the run scored: cc, sim, "
                            "kld, ig, auc_judd, emd)")
    table.add_argument("--decimals", type=int, default=3)
    table.add_argument("--no-published", action="store_true",
                       help="hide the published reference columns")
    table.add_argument("--out", type=Path, metavar="STEM",
                       help="output path without suffix (default RUN/report/table1[_METRIC])")
    table.add_argument("--runs-dir", type=Path, default=RUNS_DIR)
    table.set_defaults(func=cmd_table1)

    plot = subparsers.add_parser("plot", help="figures and report folder of a run, or history")
    plot.add_argument("run", metavar="RUN", nargs="?", help="run folder or run name")
    plot.add_argument("--qualitative", action="store_true", help="also render map grids")
    plot.add_argument("--models", metavar="IDS", help="models of the qualitative grids")
    plot.add_argument("--history", action="store_true", help="plot scores over versions")
    plot.add_argument("--history-file", type=Path, default=None, metavar="PATH",
                      help="history to plot (default your own, the one pcsal run appends to: "
                           f"{default_history_path()}; the committed one is {HISTORY})")
    plot.add_argument("--metric", default="auc", choices=("auc", "nss", "lcc"),
                      help="metric of the history plot (default auc)")
    plot.add_argument("--out", type=Path, metavar="STEM", help="history figure path stem")
    plot.add_argument("--runs-dir", type=Path, default=RUNS_DIR)
    plot.set_defaults(func=cmd_plot)

    compare = subparsers.add_parser(
        "compare", help="compare a run with a baseline (exit 1 on regressions)")
    compare.add_argument("run", metavar="RUN", help="run folder or run name")
    compare.add_argument("--baseline", required=True, type=Path, help="baseline JSON file")
    compare.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE,
                         help="regression threshold: largest allowed drop of a mean score "
                              f"(default {DEFAULT_TOLERANCE})")
    compare.add_argument("--cross-machine-tolerance", type=float,
                         default=CROSS_MACHINE_TOLERANCE,
                         help="a mean within this of the baseline's is reproduced, the "
                              "round-off of another machine (status 'same'; default "
                              f"{CROSS_MACHINE_TOLERANCE:g})")
    compare.add_argument("--subset", action="store_true",
                         help="compare only the methods and models present in the run")
    compare.add_argument("--runs-dir", type=Path, default=RUNS_DIR)
    compare.set_defaults(func=cmd_compare)

    baseline = subparsers.add_parser("baseline", help="write a baseline file from a run")
    baseline.add_argument("run", metavar="RUN", help="run folder or run name")
    baseline.add_argument("--out", type=Path,
                          help=f"default {BASELINES}/<dataset name>.json")
    baseline.add_argument("--runs-dir", type=Path, default=RUNS_DIR)
    baseline.set_defaults(func=cmd_baseline)
