"""``pcsal score``: score one saliency map against a ground truth and participants' points.

    pcsal score --saliency S.val --truth G.val --points P1.pid [--points P2.pid ...]
                [--reference hist.npy] [--seed 0] [--matching tasse] [--json]
                [--mesh SHAPE --metrics cc,sim,kld,ig,auc_judd,emd [--weighting area]]

Each ``--points`` file is one participant's selection (one 0-based vertex
index per line); positives are their union (the fixated vertices of
AUC-Judd and IG). ``--reference`` is the reference histogram (``.npy``, or
text with one bin per line, e.g. the ``GS`` column of Tasse's
``avg_hists.csv``); without it no histogram matching is done and
``auc``/``nss``/``lcc`` equal their ``_raw`` versions. Without
``--metrics`` every key of the protocol's score is printed; with it,
exactly the named metrics (the ``--json`` keys are the names). The
distribution metrics (CC, SIM, KLD, IG, AUC-Judd, EMD) read ``--truth`` as a
continuous map, need the shape (``--mesh``, the mesh or point cloud the
maps are on) and weigh vertices by area unless ``--weighting uniform``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from benchmarks.runs.requirements import require_for_metrics
from datasets.io import InputError, read_pid, read_points, read_val
from metrics import DISTRIBUTION_METRICS, METRIC_NAMES, WEIGHTINGS, parse_metrics, score_metrics
from metrics.histogram import as_reference


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "score",
        help="score a saliency map (AUC, NSS, LCC matched and raw; CC, SIM, KLD, IG, "
             "AUC-Judd, EMD)",
        description=__doc__.split("\n\n")[0],
    )
    parser.add_argument("--saliency", required=True, type=Path, help="map to score (.val)")
    parser.add_argument("--truth", required=True, type=Path, help="ground-truth map (.val)")
    parser.add_argument(
        "--points",
        required=True,
        action="append",
        type=Path,
        help="one participant's selected vertices (.pid); repeat per participant",
    )
    parser.add_argument(
        "--reference", type=Path, help="reference histogram (.npy or one bin per line)"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the AUC's random negatives")
    parser.add_argument(
        "--matching",
        choices=("tasse", "quantile"),
        default="tasse",
        help="histogram matching method (default: tasse, as in Tasse et al.)",
    )
    parser.add_argument(
        "--metrics",
        help=f"comma-separated metrics to print ({', '.join(METRIC_NAMES)}); default: every "
             "key of the protocol's score",
    )
    parser.add_argument(
        "--mesh", type=Path,
        help="the shape the maps are on (.off/.obj/.ply/...): needed by the distribution metrics",
    )
    parser.add_argument(
        "--weighting", choices=WEIGHTINGS, default="area",
        help="vertex weights of the distribution metrics: area (default) or uniform (the "
             "MIT/pysaliency formula on the vertex values)",
    )
    parser.add_argument("--json", action="store_true", help="print the scores as JSON")
    parser.set_defaults(func=run)


def read_reference(path: Path) -> np.ndarray:
    """A reference histogram from ``.npy`` or a text file (one bin per line)."""
    if path.suffix.lower() == ".npy":
        if not path.is_file():
            raise InputError(f"{path}: no such file")
        try:
            histogram = np.load(path, allow_pickle=False)
        except (ValueError, OSError) as exc:
            raise InputError(f"{path}: not a readable .npy array ({exc})") from exc
    else:
        histogram = read_val(path)
    try:
        return as_reference(histogram, name=str(path))
    except ValueError as exc:
        raise InputError(str(exc)) from exc


def run(args: argparse.Namespace) -> int:
    try:
        names = parse_metrics(args.metrics) if args.metrics is not None else ("auc",)
    except ValueError as exc:
        raise InputError(f"--metrics: {exc}") from exc
    require_for_metrics(names)
    saliency = read_val(args.saliency)
    truth = read_val(args.truth, n_expected=len(saliency))
    participants = [read_pid(path, n_vertices=len(saliency)) for path in args.points]
    reference = None if args.reference is None else read_reference(args.reference)
    mesh = None
    if any(name in DISTRIBUTION_METRICS for name in names):
        if args.mesh is None:
            raise InputError(
                "--mesh: the distribution metrics (" + ", ".join(
                    n for n in names if n in DISTRIBUTION_METRICS
                ) + ") need the shape the maps are on"
            )
        mesh = read_points(args.mesh)
        if len(mesh[0]) != len(saliency):
            raise InputError(
                f"{args.mesh}: {len(mesh[0])} vertices, but {args.saliency} has "
                f"{len(saliency)} values (one per vertex is needed)"
            )
    result = score_metrics(
        saliency,
        truth,
        np.concatenate(participants),
        mesh,
        names=names,
        weighting=args.weighting,
        reference=reference,
        participants=participants,
        seed=args.seed,
        matching=args.matching,
    )
    if args.metrics is not None:
        result = {name: result[name] for name in names}
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    matched = "matched to the reference" if reference is not None else "no reference: unmatched"
    print(f"{len(saliency)} vertices, {len(participants)} participant(s), histogram {matched}")
    width = max(len(key) for key in result)
    for key, value in result.items():
        print(f"{key:<{width}}  {value:.4f}")
    return 0
