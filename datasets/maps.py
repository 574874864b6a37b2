"""Meshes with continuous ground-truth maps (``maps:PATH``): eye-tracking densities and the like.

``PATH`` holds (or holds one folder, a level down, that holds)::

    Meshes/<name>.{off,obj,ply}     the shapes (or Meshes/<class>/<name>.<ext>)
    Maps/<name>.{val,txt,csv}       one number a line: per vertex or per face
    Fixations/<name>.pid            optional: fixated vertices, 0-based, one a line
    classes.tsv                     optional: ``<id><TAB><class>`` a line, ``#`` comments

A model's id is its mesh's path under ``Meshes/`` without the extension
(``bunny``, ``animals/cow``); its map and fixations have the same relative
path under ``Maps/`` and ``Fixations/``.

* **Per vertex or per face**, told apart by the count: V values are per
  vertex (in file order), F values per face (the file's faces, in file
  order: a polygon counts once). Per-face values go to the vertices by
  area-weighted averaging (:func:`datasets.continuous.face_values_to_vertices`,
  which says why), and are kept per face too (:attr:`~datasets.model.Model.face_truth`,
  scored as they are by a per-face protocol, ``--protocol meshmamba``). Any
  other count is an error naming the file and both counts, and so is V == F
  (the two cannot be told apart).
* **Values** are a density: finite and >= 0, not all 0; kept as they are
  (no rescaling: the distribution metrics normalise, and the protocol's
  LCC and reference histogram are unchanged by scale).
* **Positives** (AUC, NSS): the fixated vertices of ``Fixations/`` when the
  folder exists (then for every model); without it, **[choice]** the
  vertices holding the top ``positive_mass`` (5 %) of the map's mass
  (:func:`datasets.continuous.top_mass_vertices`), and
  :attr:`~datasets.model.Dataset.derived_positives` says so (manifest, report).
* **Class** **[choice]**: ``classes.tsv``'s when it is there (it must list
  every model), else the sub-folder of ``Meshes/``, else ``"maps"``:
  a folder of maps has no classes unless it says so.
* No participants, hence no human baseline (HS).

Errors (:class:`~datasets.io.InputError`, naming the file and, where there
is one, the line): no ``Meshes/`` or ``Maps/``, a mesh without a map (or
with two), a map or fixation file without a mesh, fixations for some
models only, a value that is not a number, negative, NaN or infinite, a bad
count, a fixated index out of range, a ``classes.tsv`` line without two
fields or naming an unknown model, a model ``classes.tsv`` does not list.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

import numpy as np

from datasets.continuous import (
    POSITIVE_MASS,
    derived_positives_text,
    face_values_to_vertices,
    top_mass_vertices,
)
from datasets.io import (
    MESH_FORMATS,
    InputError,
    PolygonMesh,
    checksum_files,
    find_folder_holding,
    line_of_row,
    read_pid,
    read_polygon_mesh,
    read_table,
)
from datasets.model import Dataset, Model, ignored_note, model_entry

MESH_FOLDER = "Meshes"
MAP_FOLDER = "Maps"
FIXATION_FOLDER = "Fixations"
CLASSES_FILE = "classes.tsv"
MAP_FORMATS = (".val", ".txt", ".csv")
DEFAULT_CLASS = "maps"


def read_map_values(path: Path, upper: float | None = None) -> np.ndarray:
    """One number a line (blank lines skipped): finite, >= 0 and, with ``upper``, <= upper.

    Raises
    ------
    InputError
        Naming ``path:line``: a line with several fields or one that is not
        a number, NaN or infinity, a value out of range; or an empty file.
    """
    values = read_table(path, 1, "one value a line")[:, 0]
    bad = values < 0 if upper is None else (values < 0) | (values > upper)
    if bad.any():
        row = int(np.argmax(bad))
        expected = ">= 0" if upper is None else f"in [0, {upper:g}]"
        raise InputError(f"{path}:{line_of_row(path, row)}: value {values[row]:g} is not "
                         f"{expected} (a saliency density)")
    return values


def vertex_values(mesh: PolygonMesh, values: np.ndarray, mesh_path: Path, map_path: Path,
                  per: Literal["count", "face"] = "count") -> np.ndarray:
    """A map of ``map_path`` on ``mesh``'s vertices: as is per vertex, area-averaged per face.

    ``per="count"`` tells per-vertex from per-face values by their count;
    ``per="face"`` accepts per-face values only.

    Raises
    ------
    InputError
        A count that is neither (naming both files and the counts), or V == F
        with ``per="count"``.
    """
    n_vertices, n_faces = len(mesh.vertices), mesh.n_faces
    polygons = "" if mesh.triangles is None or len(mesh.triangles) == n_faces else (
        f", split into {len(mesh.triangles)} triangles")
    counts = f"{mesh_path.name} has {n_vertices} vertices and {n_faces} faces{polygons}"
    if per == "count" and len(values) == n_vertices:
        if n_vertices == n_faces:
            raise InputError(f"{map_path}: {len(values)} values, and {counts}: per-vertex and "
                             "per-face values cannot be told apart")
        return values
    if len(values) == n_faces and n_faces > 0:
        return face_values_to_vertices(mesh.vertices, mesh.triangles, mesh.triangle_face, values)
    expected = "one per face" if per == "face" else "one per vertex or one per face"
    raise InputError(f"{map_path}: {len(values)} values, expected {expected}, but {counts}")


def positives_or_derived(model_id: str, map_path: Path, mesh: PolygonMesh, truth: np.ndarray,
                         fixations: Path | None, positive_mass: float) -> np.ndarray:
    """The fixated vertices of ``fixations``, or those derived from the map's mass.

    Raises
    ------
    InputError
        A bad ``.pid``; a map positives cannot be derived from (constant,
        without mass), naming ``map_path``.
    """
    if fixations is not None:
        return read_pid(fixations, len(mesh.vertices))
    try:
        return top_mass_vertices(mesh.vertices, mesh.triangles, truth, positive_mass)
    except ValueError as exc:
        raise InputError(f"{map_path}: model {model_id}: {exc}") from None


def _files_by_id(folder: Path, formats: tuple[str, ...], ignored: list[Path]) -> dict[str, Path]:
    """Files of ``folder`` and its sub-folders (one level) by id (relative path, no suffix).

    Raises
    ------
    InputError
        Two files for one id (``a.off`` and ``a.obj``).
    """
    found: dict[str, Path] = {}
    subfolders = sorted(p for p in folder.iterdir() if p.is_dir() and not p.name.startswith("."))
    for directory in (folder, *subfolders):
        for path in sorted(directory.iterdir()):
            if path.is_dir() or path.name.startswith("."):
                continue
            if path.suffix.lower() not in formats:
                ignored.append(path)
                continue
            model_id = path.relative_to(folder).with_suffix("").as_posix()
            if model_id in found:
                raise InputError(f"{directory}: {found[model_id].name} and {path.name} are both "
                                 f"files of model {model_id!r}")
            found[model_id] = path
    return found


def read_classes(path: Path, ids: list[str]) -> dict[str, str]:
    """``classes.tsv``: ``<id><TAB><class>`` a line, every id once.

    Raises
    ------
    InputError
        Naming ``path:line``: not two tab-separated fields, an id twice or an
        id that is not a model; or a model the file does not list.
    """
    classes: dict[str, str] = {}
    known = set(ids)
    for number, line in enumerate(path.read_text(errors="replace").splitlines(), start=1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        fields = [field.strip() for field in text.split("\t")]
        if len(fields) != 2 or not all(fields):
            raise InputError(f"{path}:{number}: expected <id><TAB><class>, got {line!r}")
        model_id, class_name = fields
        if model_id not in known:
            raise InputError(f"{path}:{number}: {model_id!r} is not a model (no mesh "
                             f"{MESH_FOLDER}/{model_id}.<ext>)")
        if model_id in classes:
            raise InputError(f"{path}:{number}: model {model_id!r} is listed twice")
        classes[model_id] = class_name
    missing = [model_id for model_id in ids if model_id not in classes]
    if missing:
        raise InputError(f"{path}: no class for model(s) {', '.join(missing[:10])}")
    return classes


def _check_matched(kind: str, found: dict[str, Path], ids: list[str], folder: Path,
                   missing: str) -> None:
    """Raise :class:`InputError` unless ``found`` holds one file for every id and no other.

    ``missing`` is the message for the ids without a file, after ``folder:``;
    ``{ids}`` in it stands for the first ten of them.
    """
    extra = sorted(set(found) - set(ids))
    if extra:
        raise InputError(f"{found[extra[0]]}: a {kind} file without a mesh (no "
                         f"{MESH_FOLDER}/{extra[0]}.<ext>; {len(extra)} such file(s) in {folder})")
    lacking = [model_id for model_id in ids if model_id not in found]
    if lacking:
        raise InputError(f"{folder}: " + missing.format(ids=", ".join(lacking[:10])))


class MapsDataset(Dataset):
    """Meshes with continuous ground-truth maps (see the module docstring).

    Parameters
    ----------
    folder : path-like
    positive_mass : float
        Fraction of the ground-truth mass the derived positives hold (when
        there is no ``Fixations/``).
    """

    name = "maps"
    no_human_baseline = (
        "maps: one ground-truth map a model, no participant's own selections, so there is no "
        "1-vs-all human baseline"
    )
    published_not_applicable = "they are scores on other shapes, against Schelling points"

    def __init__(self, folder: str | os.PathLike, positive_mass: float = POSITIVE_MASS) -> None:
        if not 0 < positive_mass <= 1:
            raise ValueError(f"positive_mass must be in (0, 1], got {positive_mass!r}")
        self.positive_mass = float(positive_mass)
        self.root = find_folder_holding(folder, MESH_FOLDER, 1, "a maps folder")
        self.ignored: list[Path] = []
        meshes = _files_by_id(self.root / MESH_FOLDER, MESH_FORMATS, self.ignored)
        if not meshes:
            raise InputError(f"{self.root / MESH_FOLDER}: no meshes "
                             f"({', '.join(MESH_FORMATS)}) here or one folder down")
        map_folder = self.root / MAP_FOLDER
        if not map_folder.is_dir():
            raise InputError(f"{self.root}: no {MAP_FOLDER}/ folder (one map a mesh)")
        maps = _files_by_id(map_folder, MAP_FORMATS, self.ignored)
        self.ids = list(meshes)
        _check_matched("map", maps, self.ids, map_folder,
                       f"no map for mesh(es) {{ids}} (expected {MAP_FOLDER}/<id>"
                       f"{'|'.join(MAP_FORMATS)})")
        fixation_folder = self.root / FIXATION_FOLDER
        fixations: dict[str, Path] = {}
        if fixation_folder.is_dir():
            fixations = _files_by_id(fixation_folder, (".pid",), self.ignored)
            _check_matched("fixation", fixations, self.ids, fixation_folder,
                           "no <id>.pid for model(s) {ids} (give every model's or none)")
        classes_file = self.root / CLASSES_FILE
        if classes_file.is_file():
            classes = read_classes(classes_file, self.ids)
            self.class_source = CLASSES_FILE
        else:
            classes = {model_id: model_id.rpartition("/")[0] or DEFAULT_CLASS
                       for model_id in self.ids}
            self.class_source = f"{MESH_FOLDER}/ sub-folders, else {DEFAULT_CLASS!r}"
        self._entries = {
            model_id: (classes[model_id], meshes[model_id], maps[model_id],
                       fixations.get(model_id))
            for model_id in self.ids
        }
        self.classes = list(dict.fromkeys(classes[model_id] for model_id in self.ids))
        self.derived_positives = None if fixations else derived_positives_text(positive_mass)

    @property
    def has_ground_truth(self) -> bool:
        return True

    def _entry(self, model_id: str) -> tuple[str, Path, Path, Path | None]:
        return model_entry(self._entries, model_id, f"maps at {self.root}")

    def class_of(self, model_id: str) -> str:
        return self._entry(model_id)[0]

    def load(self, model_id: str) -> Model:
        class_name, mesh_path, map_path, fixations = self._entry(model_id)
        mesh = read_polygon_mesh(mesh_path)
        values = read_map_values(map_path)
        truth = vertex_values(mesh, values, mesh_path, map_path)
        per_face = len(values) != len(mesh.vertices)  # vertex_values checked it is n_faces
        return Model(
            id=str(model_id), class_name=class_name, vertices=mesh.vertices,
            faces=mesh.triangles, ground_truth=truth, triangle_face=mesh.triangle_face,
            face_truth=values if per_face else None,
            positive_vertices=positives_or_derived(str(model_id), map_path, mesh, truth,
                                                   fixations, self.positive_mass),
        )  # fmt: skip

    def checksum(self) -> str:
        """Hash of the meshes, maps, fixations and classes file (bytes) and ``positive_mass``."""
        paths = [path for entry in self._entries.values() for path in entry[1:] if path]
        if (self.root / CLASSES_FILE).is_file():
            paths.append(self.root / CLASSES_FILE)
        return checksum_files(f"{self.name}|{self.positive_mass!r}", paths, self.root)

    def describe(self) -> str:
        fixations = sum(entry[3] is not None for entry in self._entries.values())
        positives = (f"{fixations} fixation files in {FIXATION_FOLDER}/" if fixations
                     else f"derived ({self.derived_positives})")
        lines = [
            f"maps at {self.root}: {len(self.ids)} meshes in {len(self.classes)} classes "
            f"(classes from {self.class_source})",
            f"  ground truth: {MAP_FOLDER}/<id>{'|'.join(MAP_FORMATS)}, one value per vertex or "
            "per face (face values area-averaged onto the vertices)",
            f"  positives: {positives}",
            "  human baseline (HS): not available (no participants)",
        ]
        lines.extend(ignored_note(self.ignored,
                                  lambda path: path.relative_to(self.root).as_posix()))
        return "\n".join(lines)


__all__ = [
    "MapsDataset",
    "positives_or_derived",
    "read_classes",
    "read_map_values",
    "vertex_values",
]
