"""What a method sees of each model: the vertices, or surface samples, perturbed or not.

:class:`PointOptions` holds the dataset options of ``get_dataset``
(``points``, ``n_points``, ``noise``, ``subsample``, ``seed``, ``transfer``,
``k``); :func:`apply_point_options` turns a model whose points are its
vertices into the model a method runs on; :class:`PointOptionsDataset` wraps
any dataset so that every model it loads gets the same treatment.

Order of operations, each seeded from ``(seed, model id)`` so that a model's
points do not depend on which other models were loaded, or in what order:

1. ``points="vertices"`` keeps the mesh vertices (the published evaluation);
   ``points="surface"`` draws ``n_points`` area-weighted samples (default:
   as many as the mesh has vertices).
2. ``subsample`` keeps that fraction of the points, uniformly at random.
3. ``noise`` adds Gaussian noise, σ = ``noise`` x the mean nearest-neighbour
   distance of the points from steps 1–2.

Faces stay with the points (``point_faces``) only when the points are still
the vertices one to one (vertices, possibly noisy, not subsampled); then
``to_vertices`` is the identity. Otherwise ``point_faces`` is None and
``to_vertices`` is a :class:`~datasets.sampling.PointTransfer` from the
clean point positions.
"""

from __future__ import annotations

import hashlib
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from datasets.model import Dataset, Model
from datasets.sampling import (
    TRANSFERS,
    PointTransfer,
    add_noise,
    sample_surface,
    subsample_indices,
)

POINT_MODES = ("vertices", "surface")


@dataclass(frozen=True)
class PointOptions:
    """Dataset options that decide the points a method runs on.

    Attributes
    ----------
    points : {"vertices", "surface"}
    n_points : int or None
        Surface samples per model (``points="surface"`` only); None: the
        model's vertex count.
    noise : float
        σ of the Gaussian noise as a fraction of the mean nearest-neighbour
        distance; 0 for none.
    subsample : float
        Fraction of the points kept, in (0, 1]; 1 keeps all.
    seed : int
    transfer : {"idw", "nearest"}
        How a point map returns to the vertices (see :class:`PointTransfer`).
    k : int
        Neighbours of the ``"idw"`` transfer.
    """

    points: str = "vertices"
    n_points: int | None = None
    noise: float = 0.0
    subsample: float = 1.0
    seed: int = 0
    transfer: str = "idw"
    k: int = 4

    def __post_init__(self) -> None:
        if self.points not in POINT_MODES:
            raise ValueError(f"points must be one of {', '.join(POINT_MODES)}, got {self.points!r}")
        if self.n_points is not None:
            if self.points != "surface":
                raise ValueError('n_points applies to points="surface" only')
            if int(self.n_points) < 1:
                raise ValueError(f"n_points must be >= 1, got {self.n_points!r}")
        if not (np.isfinite(self.noise) and self.noise >= 0):
            raise ValueError(f"noise must be a finite fraction >= 0, got {self.noise!r}")
        if not (0 < self.subsample <= 1):
            raise ValueError(
                f"subsample is the fraction of points kept, in (0, 1]; got {self.subsample!r}"
            )
        if self.transfer not in TRANSFERS:
            raise ValueError(
                f"transfer must be one of {', '.join(TRANSFERS)}, got {self.transfer!r}"
            )
        if int(self.k) < 1:
            raise ValueError(f"k must be >= 1, got {self.k!r}")

    @property
    def is_identity(self) -> bool:
        """True when the method sees the vertices unchanged."""
        return self.points == "vertices" and self.noise == 0 and self.subsample == 1

    def describe(self) -> str:
        parts = [f"points={self.points}"]
        if self.points == "surface":
            parts.append(f"n_points={self.n_points or 'V'}")
        if self.subsample != 1:
            parts.append(f"subsample={self.subsample:g}")
        if self.noise:
            parts.append(f"noise={self.noise:g}")
        if not self.is_identity:
            parts.append(f"seed={self.seed}")
            if self.points == "surface" or self.subsample != 1:
                k = f"(k={self.k})" if self.transfer == "idw" else ""
                parts.append(f"transfer={self.transfer}{k}")
        return ", ".join(parts)


def apply_point_options(model: Model, options: PointOptions) -> Model:
    """The model a method runs on under ``options`` (``model`` is not modified).

    Parameters
    ----------
    model : Model
        Its points must be its vertices (as every adapter loads them).
    options : PointOptions

    Raises
    ------
    ValueError
        ``points="surface"`` on a model without faces.
    """
    if options.is_identity:
        return model
    streams = np.random.SeedSequence([options.seed, zlib.crc32(model.id.encode())]).spawn(3)
    clean = model.vertices
    faces = model.faces
    if options.points == "surface":
        if model.faces is None:
            raise ValueError(
                f'model {model.id}: points="surface" needs a mesh, but it is a point cloud'
            )
        n_points = options.n_points or model.n_vertices
        clean, _ = sample_surface(model.vertices, model.faces, n_points, seed=streams[0])
        faces = None
    if options.subsample != 1:
        kept = subsample_indices(len(clean), options.subsample, seed=streams[1])
        clean = clean[kept]
        faces = None
    seen = add_noise(clean, options.noise, seed=streams[2]) if options.noise else clean
    if faces is not None:  # still the vertices, one to one
        return replace(model, points=seen, point_faces=faces, to_vertices=None)
    transfer = PointTransfer(model.vertices, clean, method=options.transfer, k=options.k)
    return replace(model, points=seen, point_faces=None, to_vertices=transfer)


class PointOptionsDataset(Dataset):
    """Models of ``base``, each passed through :func:`apply_point_options`.

    Attributes the wrapper does not define (e.g. ``root``,
    ``salient_vertices``) are looked up on ``base``.
    """

    def __init__(self, base: Dataset, options: PointOptions) -> None:
        self.base = base
        self.options = options
        self.name = base.name
        self.classes: Sequence[str] = base.classes
        self.ids: Sequence[str] = base.ids

    def __getattr__(self, attribute: str) -> Any:
        if attribute == "base":  # not yet set (e.g. during unpickling)
            raise AttributeError(attribute)
        return getattr(self.base, attribute)

    def load(self, model_id: str) -> Model:
        return apply_point_options(self.base.load(model_id), self.options)

    def class_of(self, model_id: str) -> str:
        return self.base.class_of(model_id)

    def ground_truth(self, model_id: str) -> np.ndarray | None:
        return self.base.ground_truth(model_id)  # on the vertices: the options do not touch it

    @property
    def has_ground_truth(self) -> bool:
        return self.base.has_ground_truth

    @property
    def no_human_baseline(self) -> str | None:
        return self.base.no_human_baseline

    @property
    def derived_positives(self) -> str | None:
        return self.base.derived_positives

    @property
    def published_not_applicable(self) -> str | None:
        return self.base.published_not_applicable

    @property
    def split_leakage(self) -> str | None:
        return self.base.split_leakage

    def checksum(self) -> str:
        """Hash of the base dataset's checksum and the options (points derive from both)."""
        digest = hashlib.sha256(f"{self.base.checksum()}|{self.options!r}".encode())
        return digest.hexdigest()[:16]

    def describe(self) -> str:
        return f"{self.base.describe()}\npoints: {self.options.describe()}"
