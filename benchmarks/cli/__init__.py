"""``pcsal``: the command line. Each sub-command lives in its own module here.

The modules: ``saliency_cmd``, ``score_cmd``, ``datasets_cmd``, ``run_cmd`` (run,
reproduce), ``sweep_cmd``, ``reports_cmd`` (table1, plot, compare, baseline),
``render_cmd``, ``robustness_cmd``, ``view_cmd``; ``options`` holds what they share.

A command module defines ``register(subparsers)``, which adds its parser(s)
and sets ``func`` (a callable taking the parsed namespace and returning the
exit code). Errors that are the user's (bad input, unknown names) are
``ValueError`` (including :class:`datasets.io.InputError`),
``FileNotFoundError`` or, for an option whose optional dependency is not
installed, :class:`benchmarks.runs.requirements.MissingDependencyError`
(checked before any work starts): they are printed as one ``pcsal: error: ...`` line and
exit with status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from benchmarks import __version__
from benchmarks.cli import (
    datasets_cmd,
    fit_cmd,
    render_cmd,
    reports_cmd,
    robustness_cmd,
    run_cmd,
    saliency_cmd,
    score_cmd,
    sweep_cmd,
    view_cmd,
)
from benchmarks.runs.requirements import MissingDependencyError

COMMAND_MODULES = (saliency_cmd, score_cmd, datasets_cmd, run_cmd, fit_cmd, sweep_cmd,
                   reports_cmd, render_cmd, robustness_cmd, view_cmd)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pcsal",
        description="Point-cloud saliency: methods, metrics, datasets and benchmark reports.",
    )
    parser.add_argument("--version", action="version", version=f"pcsal {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMAND_MODULES:
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError, MissingDependencyError) as exc:
        print(f"pcsal: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pcsal: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
