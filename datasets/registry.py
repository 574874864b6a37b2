"""``get_dataset(spec, **options)``: one entry point for every dataset.

Specs:

``synthetic`` or ``synthetic:seed=N``
    The generated benchmark (:mod:`datasets.synthetic`), the default.
``shrec07``
    SHREC 2007 / Schelling in the cache folder ``pcsal datasets fetch``
    fills (:func:`datasets.io.storage.data_home` / ``shrec07``).
``shrec07:PATH``
    A SchellingData folder anywhere (or a folder of meshes only).
``files:PATH``
    The user's shape file or folder of them (:mod:`datasets.files`).
``landmarks:PATH``
    Kim et al. 2011 landmarks on the SHREC 2007 meshes
    (:mod:`datasets.landmarks`); option ``meshes`` names the SHREC folder
    when ``PATH`` holds ``Corrs/`` only. Built maps are kept in
    ``data_home() / "ground_truth"`` (``$PCSAL_DATA_DIR``).
``gaze`` or ``gaze:PATH``
    Fandos 2022's VR fixations on point clouds (:mod:`datasets.gaze`), in the
    cache folder ``pcsal datasets fetch gaze`` fills, or anywhere.
``maps:PATH``
    Meshes with continuous ground-truth maps, per vertex or per face, and
    optional fixations (:mod:`datasets.maps`).
``meshmamba:PATH`` or ``meshmamba:PATH:non_texture|rgb_texture``
    Mesh Mamba's release (Zhang et al. 2025; :mod:`datasets.meshmamba`), one
    viewing condition (default ``non_texture``).
``3dva:PATH``
    3DVA's release (Lavoué et al. 2018; :mod:`datasets.threedva`): object x
    view models with visibility masks, per-subject and published maps.
``sal3d:PATH`` or ``sal3d:PATH:covered|dense``
    SAL3D's meshes and gaze rows (:mod:`datasets.sal3d`), in the row domain
    or on the mesh by either transfer (option ``sal3d_transfer``, ``--transfer``).

Options (all adapters): ``points`` ("vertices" or "surface"), ``n_points``,
``noise``, ``subsample``, ``seed``, ``transfer``, ``k``
(see :class:`datasets.point_options.PointOptions`); ``synthetic`` also takes
``n_participants``, ``landmarks`` takes ``meshes``, ``maps`` and ``meshmamba``
take ``positive_mass`` (the share of the ground truth's mass the derived
positives hold, :data:`datasets.continuous.POSITIVE_MASS`). An option given as None
takes its default. The option ``seed`` seeds the point options (sampling,
subsampling, noise); the synthetic generator's own seed is part of the spec
(``synthetic:seed=N``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from datasets.fetch import SOURCES
from datasets.files import FilesDataset
from datasets.gaze import GazeDataset
from datasets.io.storage import data_home
from datasets.landmarks import LandmarksDataset
from datasets.maps import MapsDataset
from datasets.meshmamba import CONDITIONS, MeshMambaDataset
from datasets.model import Dataset
from datasets.point_options import PointOptions, PointOptionsDataset
from datasets.sal3d import TRANSFERS, Sal3dDataset
from datasets.shrec07 import Shrec07Dataset
from datasets.synthetic import SyntheticDataset
from datasets.threedva import ThreeDVADataset

DATASET_KINDS = ("synthetic", "shrec07", "files", "landmarks", "gaze", "maps", "meshmamba",
                 "3dva", "sal3d")
DATASET_SPECS = ("synthetic", "shrec07", "shrec07:PATH", "files:PATH", "landmarks:PATH", "gaze",
                 "gaze:PATH", "maps:PATH", "meshmamba:PATH[:non_texture|rgb_texture]",
                 "3dva:PATH", "sal3d:PATH[:covered|dense]")
"""Every form of spec :func:`get_dataset` takes, for help texts."""
GROUND_TRUTH_CACHE = "ground_truth"
"""Folder of the data cache where built ground-truth maps are kept (landmarks)."""


def _synthetic_arguments(argument: str) -> dict[str, int]:
    """``"seed=3"`` -> ``{"seed": 3}``; empty -> ``{}``."""
    parsed: dict[str, int] = {}
    for item in filter(None, (part.strip() for part in argument.split(","))):
        key, equals, value = item.partition("=")
        if not equals or key.strip() not in ("seed", "n_participants"):
            raise ValueError(
                f"synthetic: bad argument {item!r} (expected synthetic:seed=N or "
                "synthetic:seed=N,n_participants=M)"
            )
        try:
            parsed[key.strip()] = int(value)
        except ValueError:
            raise ValueError(
                f"synthetic: {key.strip()} must be an integer, got {value!r}"
            ) from None
    return parsed


def _fetchable_folder(kind: str, argument: str) -> Path:
    """``PATH`` of ``kind:PATH``, or the cache folder ``pcsal datasets fetch KIND`` fills.

    Raises
    ------
    ValueError
        No folder there (with what to do about it).
    """
    folder = Path(argument).expanduser() if argument else data_home() / SOURCES[kind][2]
    if not folder.is_dir():
        hint = (
            f"pass {kind}:PATH, or run `pcsal datasets fetch {kind}` first"
            if not argument
            else "check the path"
        )
        raise ValueError(f"{kind}: no folder at {folder} ({hint})")
    return folder


def _meshmamba_arguments(argument: str) -> tuple[str, str]:
    """``"PATH"`` or ``"PATH:CONDITION"`` -> ``(PATH, CONDITION)`` (default condition)."""
    path, colon, condition = argument.rpartition(":")
    if colon and condition in CONDITIONS:
        return path, condition
    return argument, CONDITIONS[0]


def get_dataset(spec: str, **options: Any) -> Dataset:
    """Build the dataset named by ``spec`` (see the module docstring).

    Parameters
    ----------
    spec : str
    **options
        Point options, plus ``n_participants`` for ``synthetic``,
        ``meshes`` for ``landmarks``, ``positive_mass`` for ``maps`` and ``meshmamba``.

    Returns
    -------
    Dataset
        The adapter itself when the options leave the vertices unchanged,
        else a :class:`~datasets.point_options.PointOptionsDataset` around it.

    Raises
    ------
    ValueError
        Unknown spec or option, a bad option value, or a missing folder
        (with what to do about it).
    """
    if not isinstance(spec, str) or not spec.strip():
        raise ValueError(f"dataset spec must be a non-empty string, got {spec!r}")
    kind, _, argument = spec.strip().partition(":")
    options = {key: value for key, value in options.items() if value is not None}
    n_participants = options.pop("n_participants", None)
    meshes = options.pop("meshes", None)
    positive_mass = options.pop("positive_mass", None)
    sal3d_transfer = options.pop("sal3d_transfer", None)
    allowed = set(PointOptions.__dataclass_fields__)
    unknown = sorted(set(options) - allowed)
    if unknown:
        known = allowed | {"n_participants", "meshes", "positive_mass", "sal3d_transfer"}
        raise ValueError(
            f"unknown dataset option(s) {', '.join(unknown)} (known: {', '.join(sorted(known))})"
        )
    if n_participants is not None and kind != "synthetic":
        raise ValueError("n_participants applies to the synthetic dataset only")
    if meshes is not None and kind != "landmarks":
        raise ValueError("meshes applies to the landmarks dataset only")
    if positive_mass is not None and kind not in ("maps", "meshmamba", "3dva"):
        raise ValueError("positive_mass applies to the maps, meshmamba and 3dva datasets only")
    if sal3d_transfer is not None and kind != "sal3d":
        raise ValueError("--transfer covered|dense (sal3d_transfer) applies to sal3d only")
    mass = {} if positive_mass is None else {"positive_mass": float(positive_mass)}
    point_options = PointOptions(**options)

    if kind == "synthetic":
        arguments = _synthetic_arguments(argument)
        if n_participants is not None:
            arguments["n_participants"] = int(n_participants)
        dataset: Dataset = SyntheticDataset(**arguments)
    elif kind == "shrec07":
        dataset = Shrec07Dataset(_fetchable_folder(kind, argument))
    elif kind == "gaze":
        dataset = GazeDataset(_fetchable_folder(kind, argument))
    elif kind == "files":
        if not argument:
            raise ValueError("files: give the path, as files:PATH")
        dataset = FilesDataset(argument)
    elif kind == "landmarks":
        if not argument:
            raise ValueError("landmarks: give the path, as landmarks:PATH (a folder with Corrs/)")
        dataset = LandmarksDataset(argument, meshes=meshes,
                                   cache_dir=data_home() / GROUND_TRUTH_CACHE)
    elif kind in ("maps", "meshmamba"):
        if not argument:
            raise ValueError(f"{kind}: give the path, as {kind}:PATH")
        if kind == "maps":
            dataset = MapsDataset(argument, **mass)
        else:
            path, condition = _meshmamba_arguments(argument)
            dataset = MeshMambaDataset(path, condition, **mass)
    elif kind == "3dva":
        if not argument:
            raise ValueError("3dva: give the path, as 3dva:PATH")
        dataset = ThreeDVADataset(argument, **mass)
    elif kind == "sal3d":
        if not argument:
            raise ValueError("sal3d: give the path, as sal3d:PATH[:covered|dense]")
        path, colon, suffix = argument.rpartition(":")
        if colon and suffix in TRANSFERS:
            argument, sal3d_transfer = path, sal3d_transfer or suffix
        dataset = Sal3dDataset(argument, sal3d_transfer)
    else:
        raise ValueError(
            f"unknown dataset {kind!r} in spec {spec!r} (known: {', '.join(DATASET_SPECS)})"
        )
    if point_options.is_identity:
        return dataset
    return PointOptionsDataset(dataset, point_options)
