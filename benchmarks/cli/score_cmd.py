"""``pcsal score``: score one saliency map against a ground truth (and participants' points).

    pcsal score --saliency S.val --truth G.val [--points P1.pid [--points P2.pid ...]]
                [--protocol mit|meshmamba|3dva|pysaliency] [--mesh SHAPE]
                [--domain faces|vertices] [--visible V.txt] [--metrics NAMES]
                [--reference hist.npy] [--seed 0] [--matching tasse] [--weighting area] [--json]

``--protocol`` says whose scoring (:mod:`metrics.protocols`): ``mit``
(default, pcsal's), ``meshmamba`` (per face: ``--saliency`` and ``--truth``
one value a line per face of ``--mesh``, a face being an OBJ ``f`` line in
file order, a quad one face; a per-vertex ``--saliency`` is averaged onto the
faces), ``3dva`` (needs ``--mesh``; ``--visible`` the 0/1 mask of the view's
visible vertices) or ``pysaliency``. A map's length tells per vertex from
per face; ``--domain`` settles a mesh with as many faces as vertices.

Each ``--points`` file is one participant's selection (one 0-based vertex
index per line); positives are their union (the fixated vertices of
AUC, NSS, AUC-Judd and IG), needed only by those metrics. ``--reference``
is the reference histogram (``.npy``, or text with one bin per line, e.g.
the ``GS`` column of Tasse's ``avg_hists.csv``); without it no histogram
matching is done and ``auc``/``nss``/``lcc`` equal their ``_raw`` versions.
Without ``--metrics`` every metric of the protocol is printed (``mit``:
every key of Tasse et al.'s score); with it, exactly the named metrics
(the ``--json`` keys are the names). ``mit``'s distribution metrics (CC,
SIM, KLD, IG, AUC-Judd, EMD) read ``--truth`` as a continuous map, need the
shape (``--mesh``) and weigh vertices by area unless ``--weighting uniform``.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from benchmarks.cli.options import protocol_weighting
from benchmarks.runs.requirements import require_for_metrics
from datasets.io import MESH_FORMATS, InputError, read_pid, read_points, read_polygon_mesh, read_val
from datasets.model import Model
from metrics import DISTRIBUTION_METRICS, METRIC_NAMES, WEIGHTINGS
from metrics.domains import face_values_to_vertices, map_domain, triangle_faces
from metrics.histogram import as_reference
from metrics.protocols import DEFAULT_PROTOCOL, get_protocol


def register(subparsers: argparse._SubParsersAction) -> None:
    from benchmarks.cli.options import add_protocol_option

    parser = subparsers.add_parser(
        "score",
        help="score a saliency map (AUC, NSS, LCC matched and raw; CC, SIM, KLD, IG, "
             "AUC-Judd, EMD; or a paper's protocol)",
        description=__doc__.split("\n\n")[0],
    )
    parser.add_argument("--saliency", required=True, type=Path,
                        help="map to score, one value a line (per vertex or per face)")
    parser.add_argument("--truth", required=True, type=Path,
                        help="ground-truth map, one value a line (per vertex or per face)")
    parser.add_argument(
        "--points",
        action="append",
        type=Path,
        help="one participant's selected vertices (.pid); repeat per participant; needed by "
             "auc, nss, ig and auc_judd only",
    )
    add_protocol_option(parser)
    parser.add_argument(
        "--domain", choices=("faces", "vertices"),
        help="what --saliency and --truth hold a value for (default: told by their length; "
             "needed when the mesh has as many faces as vertices)",
    )
    parser.add_argument("--visible", type=Path,
                        help="0/1 a line per vertex: the vertices to score (3dva: the view's "
                             "visible vertices)")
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
        help=f"comma-separated metrics to print ({', '.join(METRIC_NAMES)} under mit; a "
             "protocol's own otherwise); default: every metric of the protocol",
    )
    parser.add_argument(
        "--mesh", type=Path,
        help="the shape the maps are on (.off/.obj/.ply/...): needed by per-face maps, the "
             "meshmamba and 3dva protocols and mit's distribution metrics",
    )
    parser.add_argument(
        "--weighting", choices=WEIGHTINGS,
        help="mit only: vertex weights of the distribution metrics, area (default) or "
             "uniform (the MIT/pysaliency formula on the vertex values)",
    )
    parser.add_argument("--json", action="store_true",
                        help="print the scores as JSON (keys: the metric names)")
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


def read_mask(path: Path, n_vertices: int) -> np.ndarray:
    """A 0/1 per-vertex file as a (V,) bool mask.

    Raises
    ------
    InputError
        Another count, or a value other than 0 and 1 (naming the file).
    """
    values = read_val(path, n_expected=n_vertices)
    if not np.isin(values, (0.0, 1.0)).all():
        row = int(np.flatnonzero(~np.isin(values, (0.0, 1.0)))[0])
        raise InputError(f"{path}: value {values[row]:g} at row {row + 1}, expected 0 or 1")
    return values == 1.0


def _read_shape(path: Path) -> Model:
    """``--mesh`` as a :class:`Model` without ground truth (faces in file order when a mesh)."""
    if path.suffix.lower() in MESH_FORMATS:
        mesh = read_polygon_mesh(path)
        return Model("mesh", "", mesh.vertices, mesh.triangles, triangle_face=mesh.triangle_face)
    vertices, triangles = read_points(path)
    return Model("mesh", "", vertices, triangles)


def _with_truth(args: argparse.Namespace, shape: Model, truth: np.ndarray) -> Model:
    """``shape`` with ``--truth`` on it (per vertex or per face)."""
    try:
        per = map_domain(len(truth), shape, args.domain, name=str(args.truth))
    except ValueError as exc:
        raise InputError(f"{args.mesh}: {shape.n_vertices} vertices, but {exc}") from None
    vertex_truth = truth if per == "vertices" else face_values_to_vertices(
        shape.vertices, shape.faces, triangle_faces(shape), truth)
    return replace(shape, ground_truth=vertex_truth, face_truth=truth if per == "faces" else None)


def run(args: argparse.Namespace) -> int:
    protocol = get_protocol(args.protocol)
    try:
        names = protocol.parse_metrics(args.metrics)
        weighting = protocol_weighting(args)
    except ValueError as exc:
        raise InputError(f"--metrics/--weighting: {exc}") from exc
    require_for_metrics(names)  # before any file is read
    saliency = read_val(args.saliency)
    truth = read_val(args.truth, n_expected=None if args.mesh else len(saliency))
    surface_metrics = protocol.name == DEFAULT_PROTOCOL and any(
        name in DISTRIBUTION_METRICS for name in names)  # weighed by the vertex areas
    mesh_protocol = protocol.name not in (DEFAULT_PROTOCOL, "pysaliency")
    if args.mesh is None and surface_metrics:
        raise InputError("--mesh: the distribution metrics (" + ", ".join(
            n for n in names if n in DISTRIBUTION_METRICS) + ") need the shape the maps are on")
    if args.mesh is None and (mesh_protocol or args.domain == "faces"):
        raise InputError(f"--mesh: {protocol.label} (and --domain faces) needs the shape the "
                         "maps are on")
    model = None if args.mesh is None else _with_truth(args, _read_shape(args.mesh), truth)
    n_vertices = len(saliency) if model is None else model.n_vertices
    points = None if not args.points else [read_pid(p, n_vertices=n_vertices)
                                           for p in args.points]
    if points is None and protocol.needs_fixations(names):
        needing = ", ".join(n for n in names if n in protocol.fixation_metrics)
        raise InputError(f"--points: {needing} need the participants' selected vertices")
    visible = None if args.visible is None else read_mask(args.visible, n_vertices)
    reference = None if args.reference is None else read_reference(args.reference)
    options = {"weighting": weighting, "reference": reference, "seed": args.seed,
               "matching": args.matching}
    if model is None:
        result = protocol.score(saliency, truth, names, scored=visible,
                                positives=None if points is None else np.concatenate(points),
                                participants=points, **options)
    else:
        model = replace(model, participants=points, scored_vertices=visible)
        try:
            result = protocol.score_model(model, saliency, names, per=args.domain, **options)
        except ValueError as exc:
            raise InputError(f"{args.saliency}: {exc}") from exc
    if args.metrics is not None:
        result = {name: result[name] for name in names}
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    matched = "matched to the reference" if reference is not None else "no reference: unmatched"
    people = "no participants" if points is None else f"{len(points)} participant(s)"
    print(f"{protocol.label}: {n_vertices} vertices, {people}, histogram {matched}")
    width = max(len(key) for key in result)
    for key, value in result.items():
        print(f"{key:<{width}}  {value:.4f}")
    return 0
