"""The one interface every dataset adapter produces: :class:`Model` and :class:`Dataset`.

A *model* is one shape to evaluate: its vertices (and faces when it is a
mesh), the points a saliency method runs on, the mapping from a per-point map
back to the vertices, and, when the dataset has them, the ground-truth map
over the vertices and every participant's selected vertex indices.

A *dataset* is an ordered collection of models with a class list; it loads
models lazily, one at a time.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeVar

import numpy as np


class IdentityTransfer:
    """``to_vertices`` when the points are the vertices: checks the length, copies nothing.

    Parameters
    ----------
    n_vertices : int
        The length a map must have.
    """

    def __init__(self, n_vertices: int) -> None:
        self.n_vertices = int(n_vertices)

    def __call__(self, point_map: np.ndarray) -> np.ndarray:
        point_map = np.asarray(point_map, dtype=np.float64)
        if point_map.shape != (self.n_vertices,):
            raise ValueError(
                f"point_map: expected one value per vertex, shape ({self.n_vertices},), "
                f"got {point_map.shape}"
            )
        return point_map


@dataclass
class Model:
    """One shape of a dataset.

    Attributes
    ----------
    id : str
        Identifier, unique in its dataset (SHREC: ``"1"`` .. ``"400"``).
    class_name : str
        Shape class (SHREC: ``"human"``, ``"cup"``, ...).
    vertices : (V, 3) float64 array
        Vertices the metrics are computed on.
    faces : (F, 3) int64 array or None
        Triangles, or ``None`` for a bare point cloud.
    points : (N, 3) float64 array
        What a method sees. Equals ``vertices`` with ``points="vertices"``.
    point_faces : (F, 3) int64 array or None
        Faces over ``points`` (only when points are the vertices); mesh
        methods (SS, Lee) need them.
    ground_truth : (V,) float64 array or None
        Ground-truth saliency over the vertices.
    participants : list of (K_u,) int64 arrays, or None
        Each participant's selected vertex indices (0-based).
    positive_vertices : (K,) int64 array or None
        The selected vertices when they are not known per participant (one
        annotation per model: landmarks, a Schelling ``<id>.pid``, gaze
        ``bin == 1``). At most one of ``participants`` and
        ``positive_vertices`` is given.
    normals : (V, 3) float64 array or None
        Unit normals shipped with the data (gaze), over the vertices, for
        methods that want them; methods estimate their own by default.
    triangle_face : (F,) int64 array or None
        The file's face (0-based, file order) each of ``faces``' triangles
        comes from, when polygons were split or a per-face map is shipped;
        None: each triangle is a face.
    face_truth : (n_faces,) float64 array or None
        The ground truth per face as shipped (Mesh Mamba, ``maps:`` per face),
        for per-face protocols (:mod:`metrics.domains`); ``ground_truth`` is
        its area-weighted average onto the vertices.
    scored_vertices : (V,) bool array or None
        The vertices a protocol scores (a 3DVA view's visible ones, SAL3D's
        matched ones); None: all.
    subject_maps : list of (V,) float64 arrays, or None
        Each participant's own continuous map (3DVA's per-subject maps), for
        the human baselines under a map protocol.
    to_vertices : callable
        ``(N,) point map -> (V,) vertex map``; the identity (checking the
        length) when omitted, i.e. when points are the vertices.

    Raises
    ------
    ValueError
        ``vertices`` not (V, 3), ``points`` not (N, 3), a ground-truth map
        whose length is not V, a selected index outside 0..V-1, or both
        ``participants`` and ``positive_vertices``.
    """

    id: str
    class_name: str
    vertices: np.ndarray
    faces: np.ndarray | None = None
    points: np.ndarray | None = None
    point_faces: np.ndarray | None = None
    ground_truth: np.ndarray | None = None
    participants: list[np.ndarray] | None = None
    positive_vertices: np.ndarray | None = None
    normals: np.ndarray | None = None
    triangle_face: np.ndarray | None = None
    face_truth: np.ndarray | None = None
    scored_vertices: np.ndarray | None = None
    subject_maps: list[np.ndarray] | None = None
    to_vertices: Callable[[np.ndarray], np.ndarray] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self.vertices = np.asarray(self.vertices, dtype=np.float64)
        if self.vertices.ndim != 2 or self.vertices.shape[1] != 3:
            raise ValueError(
                f"model {self.id}: vertices must be a V x 3 array, got shape {self.vertices.shape}"
            )
        if self.points is None:
            self.points = self.vertices
            if self.point_faces is None:
                self.point_faces = self.faces
        self.points = np.asarray(self.points, dtype=np.float64)
        if self.points.ndim != 2 or self.points.shape[1] != 3:
            raise ValueError(
                f"model {self.id}: points must be an N x 3 array, got shape {self.points.shape}"
            )
        if self.to_vertices is None:
            if len(self.points) != len(self.vertices):
                raise ValueError(
                    f"model {self.id}: {len(self.points)} points but {len(self.vertices)} "
                    "vertices, and no to_vertices mapping was given"
                )
            self.to_vertices = IdentityTransfer(len(self.vertices))
        if self.ground_truth is not None:
            self.ground_truth = np.asarray(self.ground_truth, dtype=np.float64)
            if self.ground_truth.shape != (len(self.vertices),):
                raise ValueError(
                    f"model {self.id}: ground truth has shape {self.ground_truth.shape} but the "
                    f"model has {len(self.vertices)} vertices"
                )
        if self.normals is not None:
            self.normals = np.asarray(self.normals, dtype=np.float64)
            if self.normals.shape != self.vertices.shape:
                raise ValueError(
                    f"model {self.id}: normals have shape {self.normals.shape} but the model "
                    f"has {len(self.vertices)} vertices"
                )
        self._check_per_face()
        if self.scored_vertices is not None:
            self.scored_vertices = np.asarray(self.scored_vertices, dtype=bool)
            if self.scored_vertices.shape != (len(self.vertices),):
                raise ValueError(f"model {self.id}: scored_vertices has shape "
                                 f"{self.scored_vertices.shape}, expected ({len(self.vertices)},)")
        if self.subject_maps is not None:
            self.subject_maps = [np.asarray(m, dtype=np.float64) for m in self.subject_maps]
            if any(m.shape != (len(self.vertices),) for m in self.subject_maps):
                raise ValueError(f"model {self.id}: every subject map needs one value per "
                                 f"vertex ({len(self.vertices)})")
        if self.participants is not None and self.positive_vertices is not None:
            raise ValueError(
                f"model {self.id}: give participants or positive_vertices, not both"
            )
        selections = []
        if self.participants is not None:
            self.participants = [np.asarray(p, dtype=np.int64) for p in self.participants]
            selections = [(f"participant {n}", p) for n, p in enumerate(self.participants)]
        if self.positive_vertices is not None:
            self.positive_vertices = np.unique(np.asarray(self.positive_vertices, dtype=np.int64))
            selections = [("positive_vertices", self.positive_vertices)]
        for name, selected in selections:
            if len(selected) and (selected.min() < 0 or selected.max() >= len(self.vertices)):
                raise ValueError(
                    f"model {self.id}: {name} selects vertex "
                    f"{selected.min() if selected.min() < 0 else selected.max()}, outside "
                    f"0..{len(self.vertices) - 1}"
                )

    def _check_per_face(self) -> None:
        if self.triangle_face is not None:
            self.triangle_face = np.asarray(self.triangle_face, dtype=np.int64)
            if self.faces is None or self.triangle_face.shape != (len(self.faces),):
                raise ValueError(f"model {self.id}: triangle_face needs one entry per triangle "
                                 f"of faces, got shape {self.triangle_face.shape}")
        if self.face_truth is not None:
            self.face_truth = np.asarray(self.face_truth, dtype=np.float64)
            if self.face_truth.shape != (self.n_faces,):
                raise ValueError(f"model {self.id}: face_truth has shape "
                                 f"{self.face_truth.shape}, but the model has {self.n_faces} faces")

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def n_faces(self) -> int:
        """Faces as the file counts them (a polygon once); 0 for a point cloud."""
        from metrics.domains import n_faces_of

        return n_faces_of(self)

    @property
    def positives(self) -> np.ndarray | None:
        """Sorted, deduplicated union of the participants' selections, or ``positive_vertices``."""
        if self.positive_vertices is not None:
            return self.positive_vertices
        if not self.participants:
            return None
        return np.unique(np.concatenate(self.participants))

    def content_hash(self) -> str:
        """SHA-256 (hex, first 16 chars) of the points and faces a method sees."""
        digest = hashlib.sha256()
        digest.update(np.ascontiguousarray(self.points, dtype=np.float64).tobytes())
        if self.point_faces is not None:
            digest.update(np.ascontiguousarray(self.point_faces, dtype=np.int64).tobytes())
        return digest.hexdigest()[:16]


Entry = TypeVar("Entry")


def model_entry(table: Mapping[str, Entry], model_id: str, where: str) -> Entry:
    """``table[str(model_id)]``, the entry a folder adapter keeps for one model.

    Raises
    ------
    ValueError
        ``model_id`` is not in ``table``; the message starts with ``where``
        (the dataset and its folder, e.g. ``"maps at /data/x"``).
    """
    try:
        return table[str(model_id)]
    except KeyError:
        raise ValueError(f"{where}: no model with id {model_id!r}") from None


def ignored_note(ignored: Sequence[Path], shown: Callable[[Path], str]) -> list[str]:
    """The ``describe()`` line on the files an adapter passed over: none, or one line
    with their count and the first three as ``shown`` names them."""
    if not ignored:
        return []
    examples = ", ".join(shown(path) for path in ignored[:3])
    return [f"  ignored {len(ignored)} other file(s) (e.g. {examples})"]


class Dataset:
    """Base class of the adapters: an ordered, lazily loaded collection of models.

    Subclasses set ``name``, ``classes`` and ``ids`` and implement
    :meth:`load`. ``describe()`` says what was found on disk (or generated).
    """

    name: str = "dataset"
    classes: Sequence[str] = ()
    ids: Sequence[str] = ()

    def load(self, model_id: str) -> Model:  # pragma: no cover - abstract
        raise NotImplementedError

    def class_of(self, model_id: str) -> str:
        return self.load(model_id).class_name

    def ground_truth(self, model_id: str) -> np.ndarray | None:
        """The (V,) ground-truth map of one model, or None.

        The base loads the whole model; adapters that can read the map alone
        (SHREC) override it, so that building the dataset's reference
        histogram does not parse every mesh.
        """
        return self.load(model_id).ground_truth

    no_human_baseline: str | None = None
    """Why the human baseline (HS, 1 vs all) cannot be computed, or None if it can."""
    derived_positives: str | None = None
    """How AUC and NSS positives were derived from the ground truth when the data holds no
    selected or fixated vertices (``maps:PATH`` without ``Fixations/``, Mesh Mamba), or None
    when they are the data's own."""
    published_not_applicable: str | None = None
    """Why published SHREC 2007 scores do not compare with this dataset's, even when its
    classes are SHREC's (another ground truth), or None."""
    split_leakage: str | None = None
    """Where the dataset's published train/test split overlaps, and what the published
    protocol chose on its test set (``datasets check`` and the report warn), or None."""

    def __len__(self) -> int:
        return len(self.ids)

    def check_ids(self, model_ids: Sequence[str], option: str = "models") -> None:
        """``ValueError`` naming ``option`` and up to ten of ``model_ids`` not in the dataset."""
        unknown = sorted(set(model_ids) - set(self.ids))
        if unknown:
            raise ValueError(f"{option}: unknown id(s) {', '.join(unknown[:10])} in {self.name}")

    def __iter__(self) -> Iterator[Model]:
        for model_id in self.ids:
            yield self.load(model_id)

    @property
    def has_ground_truth(self) -> bool:
        return False

    def describe(self) -> str:
        return f"{self.name}: {len(self)} models in {len(self.classes)} classes"

    def cached_checksum(self) -> str:
        """:meth:`checksum`, computed once per dataset object **[choice]**: a run reads its
        dataset as it is when the run starts (``pcsal reproduce`` checks it once for its main
        run and its sweep, not once each); build a new dataset to see files changed since."""
        if "_checksum" not in self.__dict__:
            self.__dict__["_checksum"] = self.checksum()
        return self.__dict__["_checksum"]

    def checksum(self) -> str:
        """A short hash identifying the dataset's content (for manifests and caches)."""
        digest = hashlib.sha256()
        digest.update(self.name.encode())
        for model in self:
            digest.update(model.id.encode())
            digest.update(model.content_hash().encode())
            if model.ground_truth is not None:
                digest.update(np.ascontiguousarray(model.ground_truth).tobytes())
        return digest.hexdigest()[:16]
