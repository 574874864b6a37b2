"""``pcsal datasets fetch|list|info|check``: get the real data, see what is available."""

from __future__ import annotations

import argparse
from pathlib import Path

from datasets import get_dataset
from datasets.fetch import SOURCES, fetch_dataset
from datasets.io import InputError
from datasets.io.storage import data_home
from datasets.registry import DATASET_SPECS


def _fetch(args: argparse.Namespace) -> int:
    folder = fetch_dataset(
        args.name, args.dest, args.url, force=args.force, attempts=args.attempts,
        timeout=args.timeout,
    )  # fmt: skip
    spec = args.name if args.dest is None else f"{args.name}:{folder}"
    try:
        print(get_dataset(spec).describe())
    except InputError as exc:
        print(f"{folder}: unpacked, but not readable as {args.name}: {exc}")
        return 1
    print(f"use it as --dataset {spec}")
    return 0


def _list(args: argparse.Namespace) -> int:
    cache = Path(args.dest).expanduser() if args.dest else data_home()
    print(get_dataset("synthetic").describe() + "  [built in: --dataset synthetic]")
    for name, (_, _, folder_name) in SOURCES.items():
        folder = cache / folder_name
        if not folder.is_dir():
            print(f"{name}: not in {cache} (run `pcsal datasets fetch {name}`)")
            continue
        spec = name if args.dest is None else f"{name}:{folder}"
        try:
            print(f"{get_dataset(spec).describe()}  [--dataset {spec}]")
        except InputError as exc:
            print(f"{name} at {folder}: unreadable ({exc})")
    for part in sorted(cache.glob("*.part")) if cache.is_dir() else []:
        print(f"partial download: {part} ({part.stat().st_size} bytes; fetch again to resume)")
    return 0


def _info(args: argparse.Namespace) -> int:
    dataset = get_dataset(
        args.spec, points=args.points, n_points=args.n_points, noise=args.noise,
        subsample=args.subsample, seed=args.seed, meshes=args.meshes,
    )  # fmt: skip
    print(dataset.describe())
    for class_name in dataset.classes:
        members = [i for i in dataset.ids if dataset.class_of(i) == class_name]
        if members:
            print(f"  {class_name}: {len(members)} models ({members[0]} .. {members[-1]})")
    return 0


def _check(args: argparse.Namespace) -> int:
    from datasets.check import check_dataset

    dataset = get_dataset(args.spec, meshes=args.meshes, positive_mass=args.positive_mass,
                          sal3d_transfer=args.sal3d_transfer)
    model_ids = [i.strip() for i in args.models.split(",") if i.strip()] if args.models else None
    report = check_dataset(dataset, model_ids, compare_maps=not args.no_map_check)
    print(report.text())
    return 0 if report.ok else 1


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "datasets", help="fetch the real data, list what is available",
        description="Fetch SHREC 2007 / Schelling, list local datasets, describe a dataset spec.",
    )  # fmt: skip
    commands = parser.add_subparsers(dest="datasets_command", metavar="ACTION", required=True)

    fetch = commands.add_parser(
        "fetch", help="download and unpack a dataset into the cache",
        description="Download a dataset's archive (resuming an interrupted transfer), check its "
        "size and zip integrity, and unpack it atomically into DEST/NAME. shrec07: Chen et "
        "al.'s SchellingData.zip; gaze: the GitHub archive of Fandos 2022's repository.",
    )  # fmt: skip
    fetch.add_argument("name", choices=tuple(SOURCES), help="dataset to fetch")
    fetch.add_argument("--dest", type=Path, default=None,
                       help=f"folder to unpack into (default {data_home()})")
    fetch.add_argument("--url", default=None,
                       help="source (default: the dataset's own, "
                       + "; ".join(f"{name}: {url}" for name, (url, _, _) in SOURCES.items())
                       + ")")
    fetch.add_argument("--force", action="store_true", help="fetch again even if present")
    fetch.add_argument("--attempts", type=int, default=3,
                       help="requests tried, each resuming the last (default 3)")
    fetch.add_argument("--timeout", type=float, default=60.0,
                       help="socket timeout in seconds (default 60)")
    fetch.set_defaults(func=_fetch)

    listing = commands.add_parser("list", help="show the datasets available locally")
    listing.add_argument("--dest", type=Path, default=None,
                         help=f"cache folder to look in (default {data_home()})")
    listing.set_defaults(func=_list)

    info = commands.add_parser("info", help="describe a dataset spec (what was found on disk)")
    info.add_argument("spec", help="a dataset spec: " + ", ".join(DATASET_SPECS))
    info.add_argument("--points", choices=("vertices", "surface"))
    info.add_argument("--n-points", type=int)
    info.add_argument("--noise", type=float)
    info.add_argument("--subsample", type=float)
    info.add_argument("--seed", type=int)
    info.add_argument("--meshes", help="landmarks only: the SHREC folder with Meshes/")
    info.set_defaults(func=_info)

    check = commands.add_parser(
        "check", help="read and validate every model of a dataset, print a summary",
        description="Load every model (map lengths, index ranges, faces), summarise counts, "
        "selections and the surface-area scale, and for data with participants correlate the "
        "shipped map with the map built from the participants. Exits 1 on any error.",
    )  # fmt: skip
    check.add_argument("spec", help="a dataset spec: " + ", ".join(DATASET_SPECS))
    check.add_argument("--meshes", help="landmarks only: the SHREC folder with Meshes/")
    check.add_argument("--positive-mass", type=float, metavar="FRACTION",
                       help="maps and meshmamba: share of the ground truth's mass the derived "
                       "positives hold (default 0.05)")
    check.add_argument("--transfer", choices=("covered", "dense"), dest="sal3d_transfer",
                       help="sal3d only: check the mesh domain by this transfer (the matched "
                       "counts per model)")
    check.add_argument("--models", metavar="IDS", help="comma-separated model ids (default all)")
    check.add_argument("--no-map-check", action="store_true",
                       help="skip rebuilding maps from the participants (the slow part)")
    check.set_defaults(func=_check)
