"""``pcsal saliency``: the saliency map of one point cloud or mesh.

    pcsal saliency INPUT [-o OUTPUT.val] [--ply OUTPUT.ply] [--method scs]
                   [--lam 0.9 --fusion product ...] [--param NAME=VALUE ...]

INPUT is PLY, OFF, OBJ, XYZ/TXT (x y z per line) or ``.npy`` (N x 3); a mesh
contributes its vertices (and its faces, for the methods that use them). The
map is written one float per line, in the order of the input points.
"""

from __future__ import annotations

import argparse
import inspect
from collections.abc import Callable
from pathlib import Path
from typing import Any

from benchmarks.runs.requirements import require_for_params
from datasets.io import check_writable, read_points, write_colored_ply, write_val
from saliency.geometry import validate_points
from saliency.registry import METHODS, available_methods, make_method
from saliency.scs import (
    ACCUMULATIONS,
    ATOM_NORMS,
    FEATURE_SCALINGS,
    FUSIONS,
    RADIUS_RULES,
    RESIDUALS,
    SCALES,
    SOLVERS,
    SparseCodingSaliency,
)

# explicit flags for every SCS parameter: name -> (choices, help); their text is read by
# SCS's parameter constraints, as --param's is
SCS_FLAGS: dict[str, tuple[tuple[str, ...] | None, str]] = {
    "scale": (SCALES, "centre and divide by the bounding radius R first, or keep input units"),
    "radius_rule": (RADIUS_RULES,
                    "neighbourhood radius: max(radius, k_min-th neighbour), or adaptive "
                    "(Mitra et al. 2004, from noise, density and curvature)"),
    "radius": (None, "base neighbourhood radius, as a fraction of R (knn_floor)"),
    "k_min": (None, "fewest neighbours besides the centre"),
    "max_neighbours": (None, "most neighbours of an adaptive neighbourhood"),
    "max_radius": (None, "largest adaptive radius, as a fraction of R"),
    "theta": (None, "degrees between tangent-plane rays (30 gives 12 atoms)"),
    "ring": (None, "marks on the rays at ring x the neighbourhood radius"),
    "lam": (None, "lambda of eq. 9: |x - D a|^2 + lambda |a|_1"),
    "fusion": (FUSIONS, "operator fusing the normalised model and data codelengths"),
    "accumulate": (ACCUMULATIONS,
                   "point saliency = sum or mean over the neighbourhoods containing it"),
    "feature_scaling": (FEATURE_SCALINGS, "per-channel scaling of the features (_joint: the "
                                          "normal's components share one, rotation invariant)"),
    "atom_norm": (ATOM_NORMS, "unit-L2 signal and atoms before coding, or as they are"),
    "atom_tolerance": (None, "atoms equal within this x each channel's range are one"),
    "code_tolerance": (None, "|a_k| counts in S_M above this x max |a|"),
    "residual": (RESIDUALS, "norm of the data codelength S_l (l2: rotation invariant; l1: the "
                            "paper's text)"),
    "solver": (SOLVERS, "lasso backend (all give the same codes)"),
    "chunk_size": (None, "neighbourhoods processed together (bounds the memory)"),
}


def scs_flag_reader(name: str) -> Callable[[str], Any]:
    """argparse ``type`` of the flag of SCS parameter ``name``: the one parser of parameter text."""

    def read(text: str) -> Any:
        try:
            return SparseCodingSaliency.parse_params({name: text})[name]
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    return read


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "saliency",
        help="saliency map of a point cloud or mesh (default: the paper's SCS)",
        description=__doc__.split("\n\n")[0] + "\n\n" + __doc__.split("\n\n")[2],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("input", type=Path, metavar="INPUT",
                        help="point cloud or mesh (.ply .off .obj .xyz .txt .npy)")
    parser.add_argument("-o", "--output", type=Path,
                        help="map to write, one float per line (default: INPUT with suffix .val)")
    parser.add_argument("--ply", type=Path, help="also write the points coloured by saliency")
    parser.add_argument("--method", default="scs", choices=available_methods(),
                        help="saliency method (default: scs, the paper's)")
    parser.add_argument(
        "--param", action="append", default=[], metavar="NAME=VALUE",
        help="a parameter of the method (repeatable), read by the method's parameter "
        "constraints: true/false for a switch, a number, an option, none, [a,b] for a list",
    )
    defaults = inspect.signature(SparseCodingSaliency.__init__).parameters
    group = parser.add_argument_group("SCS parameters (--method scs; docs/PROTOCOL.md §1)")
    for name, (choices, text) in SCS_FLAGS.items():
        group.add_argument(
            "--" + name.replace("_", "-"), dest=name, type=scs_flag_reader(name), choices=choices,
            default=argparse.SUPPRESS,
            help=f"{text} (default: {defaults[name].default})",
        )
    parser.set_defaults(func=run)


def parse_params(method: str, pairs: list[str]) -> dict[str, Any]:
    """``["lam=0.4", "fusion=sum"]`` -> ``{"lam": 0.4, "fusion": "sum"}`` for ``method``.

    The texts are read by the method's parameter constraints
    (:meth:`saliency.base.SaliencyMethod.parse_params`).

    Raises
    ------
    ValueError
        An entry without ``=``, an empty name, a name given twice, an
        unknown parameter or text that is no allowed value.
    """
    texts: dict[str, str] = {}
    for pair in pairs:
        name, sep, text = pair.partition("=")
        name = name.strip().replace("-", "_")
        if not sep or not name:
            raise ValueError(f"--param: expected NAME=VALUE, got {pair!r}")
        if name in texts:
            raise ValueError(f"--param: {name!r} is given twice")
        texts[name] = text
    try:
        return METHODS[method].parse_params(texts)
    except ValueError as exc:
        raise ValueError(f"--param: {exc}") from None


def run(args: argparse.Namespace) -> int:
    params = parse_params(args.method, args.param)
    flags = {name: getattr(args, name) for name in SCS_FLAGS if hasattr(args, name)}
    if flags and args.method != "scs":
        raise ValueError(
            f"--{', --'.join(n.replace('_', '-') for n in flags)}: SCS parameters, but "
            f"--method is {args.method!r} (use --param NAME=VALUE for its parameters)"
        )
    method = make_method(args.method, **{**params, **flags})
    require_for_params(method.get_params(), f"method {args.method}")
    output = args.output or args.input.with_suffix(".val")
    check_writable(output, "--output", folder=False)
    if args.ply:
        check_writable(args.ply, "--ply", folder=False)
    points, faces = read_points(args.input)
    min_points = method.min_points
    if isinstance(method, SparseCodingSaliency):
        min_points = max(min_points, int(method.k_min) + 1)
    points = validate_points(points, min_points=min_points, name=str(args.input))
    try:
        saliency = method.compute(points, faces)
    except ValueError as exc:
        raise ValueError(f"{args.input}: {exc}") from exc
    write_val(output, saliency)
    if args.ply:
        write_colored_ply(args.ply, points, saliency)
    print(f"{args.method}: {len(saliency)} values written to {output}"
          + (f" and {args.ply}" if args.ply else ""))
    return 0
