"""``pcsal sweep``: a method over the cartesian product of parameter values."""

from __future__ import annotations

import argparse

from benchmarks.cli.options import (
    add_dataset_options,
    add_execution_options,
    check_options,
    default_run_name,
    execute,
    print_summary,
)
from benchmarks.runs.specs import grid_specs, grid_values, parse_grid

SWEEP_LAMS = "0.1,0.2,0.4,0.6,0.8,0.9"
SWEEP_FUSIONS = "product,sum,max,min,sparsity"


def sweep_grid(args: argparse.Namespace) -> dict[str, list[str]]:
    """The grid of ``pcsal sweep``: ``--param``s, plus ``--lam``/``--fusion`` when given.

    Without any of them, the paper's λ x fusion grid.
    """
    grid = parse_grid(args.param or [])
    for name in ("lam", "fusion"):
        given = getattr(args, name)
        if given is not None:
            if name in grid:
                raise ValueError(f"--{name} and --param {name}=... both given")
            grid[name] = grid_values(given, f"--{name}")
    if not grid:
        grid = {"lam": grid_values(SWEEP_LAMS, "--lam"),
                "fusion": grid_values(SWEEP_FUSIONS, "--fusion")}
    return grid


def cmd_sweep(args: argparse.Namespace) -> int:
    from benchmarks.reporting.report import write_report

    grid = sweep_grid(args)
    specs = grid_specs(args.method, grid, args.params or "")
    check_options(args, specs)
    run, summary = execute(args, specs, args.name or default_run_name("sweep-", args.dataset),
                            extra_manifest={"sweep": {k: ",".join(v) for k, v in grid.items()}})
    print(f"report: {write_report(run)}")
    if set(grid) == {"lam", "fusion"}:
        from benchmarks.reporting.tables import sweep_table

        print(sweep_table(run, "auc").to_string(float_format=lambda v: f"{v:.3f}"))
    else:
        print_summary(run)
    return 1 if len(summary.failures) else 0



def register(subparsers: argparse._SubParsersAction) -> None:
    formatter = argparse.RawDescriptionHelpFormatter

    sweep = subparsers.add_parser(
        "sweep", help="parameter grid of a method (default: SCS's λ x fusion)",
        formatter_class=formatter,
        description="Run a method over the cartesian product of parameter values (SCS "
                    "computes features once per model and reuses them across λ and fusion), "
                    "then write the comparison tables and plots. Without --param, --lam or "
                    f"--fusion: λ = {SWEEP_LAMS} x fusion = {SWEEP_FUSIONS}.")
    add_dataset_options(sweep)
    sweep.add_argument("--method", default="scs", help="registered method (default scs)")
    sweep.add_argument("--param", action="append", metavar="NAME=V1,V2,...",
                       help="one axis of the grid (repeat for more axes), e.g. "
                            "--param atom_norm=none,l2 --param radius_rule=knn_floor,adaptive")
    sweep.add_argument("--lam", help="λ values (same as --param lam=...)")
    sweep.add_argument("--fusion", help="fusion operators (same as --param fusion=...)")
    sweep.add_argument("--params", metavar="KEY=VALUE,...",
                       help="other parameters fixed for the whole grid")
    add_execution_options(sweep)
    sweep.set_defaults(func=cmd_sweep)
