"""3DVA's eye-tracking release (``3dva:PATH``; Lavoué et al., Eurographics 2018).

The release, as its public evaluation code reads it (folder names in any
letter case; ``PATH`` the folder holding them or up to two levels above)::

    3DModels-Simplif-up/<stem>.obj                           the meshes
    FixationMaps/<stem>_<view>norm.txt                       per vertex, one float a line
    CentricityAndVisibilityMaps/<stem>_<view>_visibility.txt 0/1 per vertex
    PerSubjectFixations/<stem>_<view>.csv.T<NN>.result       per subject, per vertex
    SaliencyAlgorithmMaps/<stem>_<Algo>_<level>.CSV          Lee, Leifman, Song, Tasse at
                                                             0, 1, 2 (0/10/40 smoothings)

with views ``300``, ``413`` and ``599``. Per model, one **object × view**
(id ``<stem>_<view>``, class ``<stem>``):

* vertices and faces: the OBJ's (faces in file order);
* ground truth: the view's fixation map (``norm.txt``); its visible vertices
  (``_visibility.txt``) are :attr:`~datasets.model.Model.scored_vertices`,
  which the ``3dva`` protocol scores (:mod:`metrics.protocols`);
* subject maps: the per-subject files, in ``T<NN>`` order
  (:attr:`~datasets.model.Model.subject_maps`): the human baselines (``hs``,
  ``gold``) under a map protocol come from them (leave one subject out);
* positives (AUC under ``mit``): derived, the top 5 % of the map's mass;
* the published algorithm maps, per object (the same for its three views),
  as methods ``published:<Algo>_<level>`` (:meth:`ThreeDVADataset.published_map`),
  e.g. ``published:Lee_0`` beside pcsal's ``lee``.

Every per-vertex file must have one line per vertex: a length that is not
the mesh's is an :class:`~datasets.io.InputError` naming the file and both
counts (one release file is known to hold 19,999 lines for 20,000 vertices).
A visibility value other than 0/1 is an error too; a view without a
fixation map is left out, and :meth:`ThreeDVADataset.describe` says what
was found.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from datasets.continuous import POSITIVE_MASS, derived_positives_text, top_mass_vertices
from datasets.io import (
    InputError,
    checksum_files,
    child_folder,
    find_folder_holding,
    read_polygon_mesh,
    read_table,
)
from datasets.model import Dataset, Model, model_entry

MESH_FOLDER = "3DModels-Simplif-up"
FIXATION_FOLDER = "FixationMaps"
VISIBILITY_FOLDER = "CentricityAndVisibilityMaps"
SUBJECT_FOLDER = "PerSubjectFixations"
ALGORITHM_FOLDER = "SaliencyAlgorithmMaps"
VIEWS: tuple[str, ...] = ("300", "413", "599")
ALGORITHMS: tuple[str, ...] = ("Lee", "Leifman", "Song", "Tasse")
LEVELS: tuple[str, ...] = ("0", "1", "2")
"""The published maps' smoothing levels: 0, 10 and 40 iterations."""
MAX_ROOT_DEPTH = 2


def read_vertex_file(path: Path, n_vertices: int) -> np.ndarray:
    """One number a line (a CSV row's first field), exactly ``n_vertices`` of them.

    Raises
    ------
    InputError
        Naming ``path``: another count (with both), or a value that is not a number.
    """
    values = read_table(path, 1, "one value a line")[:, 0]
    if len(values) != n_vertices:
        raise InputError(f"{path}: {len(values)} lines, but the mesh has {n_vertices} vertices "
                         "(one value per vertex is needed)")
    return values


def _files(folder: Path | None, pattern: str) -> dict[str, Path]:
    """Files of ``folder`` whose name matches ``pattern`` (case-insensitive), by match group."""
    if folder is None:
        return {}
    regex = re.compile(pattern, re.IGNORECASE)
    found = {}
    for path in sorted(folder.rglob("*")):
        match = regex.fullmatch(path.name)
        if match and path.is_file():
            found[match.group(1)] = path
    return found


class ThreeDVADataset(Dataset):
    """3DVA's release as object × view models (see the module docstring).

    Parameters
    ----------
    folder : path-like
    positive_mass : float
        Share of the map's mass the derived positives hold (``mit``'s AUC/NSS).
    """

    name = "3dva"
    published_not_applicable = "they are scores on other shapes, against Schelling points"

    def __init__(self, folder: str | os.PathLike, positive_mass: float = POSITIVE_MASS) -> None:
        self.positive_mass = float(positive_mass)
        self.root = find_folder_holding(folder, MESH_FOLDER, MAX_ROOT_DEPTH,
                                        "the 3DVA release folder", ignore_case=True)
        folders = {name: child_folder(self.root, name) for name in (
            MESH_FOLDER, FIXATION_FOLDER, VISIBILITY_FOLDER, SUBJECT_FOLDER, ALGORITHM_FOLDER)}
        if folders[FIXATION_FOLDER] is None:
            raise InputError(f"{self.root}: no {FIXATION_FOLDER}/ folder (the ground truth)")
        meshes = _files(folders[MESH_FOLDER], r"(.+)\.obj")
        views = "|".join(VIEWS)
        fixations = _files(folders[FIXATION_FOLDER], rf"(.+_(?:{views}))norm\.txt")
        visibility = _files(folders[VISIBILITY_FOLDER], rf"(.+_(?:{views}))_visibility\.txt")
        subjects: dict[str, list[Path]] = {}
        for path in sorted(folders[SUBJECT_FOLDER].rglob("*")) if folders[SUBJECT_FOLDER] else []:
            match = re.fullmatch(rf"(.+_(?:{views}))\.csv\.T(\d+)\.result", path.name, re.I)
            if match:
                subjects.setdefault(match.group(1), []).append(path)
        self.published = _files(folders[ALGORITHM_FOLDER], rf"(.+_(?:{'|'.join(ALGORITHMS)})_"
                                rf"(?:{'|'.join(LEVELS)}))\.csv")
        self._entries: dict[str, tuple[str, Path, Path, Path | None, list[Path]]] = {}
        self.lacking: list[str] = []
        for stem, obj in meshes.items():
            for view in VIEWS:
                model_id = f"{stem}_{view}"
                if model_id not in fixations:
                    self.lacking.append(model_id)
                    continue
                self._entries[model_id] = (stem, obj, fixations[model_id],
                                           visibility.get(model_id), subjects.get(model_id, []))
        if not self._entries:
            raise InputError(f"{self.root}: no <stem>.obj with a <stem>_<view>norm.txt map "
                             f"(views {', '.join(VIEWS)})")
        self.ids = list(self._entries)
        self.classes = list(dict.fromkeys(entry[0] for entry in self._entries.values()))
        self.derived_positives = derived_positives_text(positive_mass)
        self.published_methods = tuple(dict.fromkeys(
            key.rsplit("_", 2)[-2] + "_" + key.rsplit("_", 1)[-1] for key in self.published))
        self.folders = folders

    @property
    def has_ground_truth(self) -> bool:
        return True

    def _entry(self, model_id: str) -> tuple[str, Path, Path, Path | None, list[Path]]:
        return model_entry(self._entries, model_id, f"3dva at {self.root}")

    def class_of(self, model_id: str) -> str:
        return self._entry(model_id)[0]

    def load(self, model_id: str) -> Model:
        stem, obj, fixation, visibility, subjects = self._entry(model_id)
        mesh = read_polygon_mesh(obj)
        n = len(mesh.vertices)
        truth = read_vertex_file(fixation, n)
        visible = None
        if visibility is not None:
            flags = read_vertex_file(visibility, n)
            if not np.isin(flags, (0.0, 1.0)).all():
                raise InputError(f"{visibility}: visibility must be 0 or 1 per vertex")
            visible = flags == 1.0
        try:
            positives = top_mass_vertices(mesh.vertices, mesh.triangles, truth, self.positive_mass)
        except ValueError as exc:
            raise InputError(f"{fixation}: model {model_id}: {exc}") from None
        return Model(
            id=str(model_id), class_name=stem, vertices=mesh.vertices, faces=mesh.triangles,
            triangle_face=mesh.triangle_face, ground_truth=truth, positive_vertices=positives,
            scored_vertices=visible,
            subject_maps=[read_vertex_file(path, n) for path in subjects] or None,
        )  # fmt: skip

    def published_map(self, model_id: str, method: str) -> np.ndarray:
        """The published map ``method`` (``<Algo>_<level>``, e.g. ``Lee_0``) of a model's object.

        Raises
        ------
        InputError
            No such map in ``SaliencyAlgorithmMaps/``, or one whose length is not the mesh's.
        """
        stem, obj, *_ = self._entry(model_id)
        path = self.published.get(f"{stem}_{method}")
        if path is None:
            raise InputError(f"{self.root}: no {ALGORITHM_FOLDER}/{stem}_{method}.CSV (published "
                             f"maps here: {', '.join(self.published_methods) or 'none'})")
        return read_vertex_file(path, len(read_polygon_mesh(obj).vertices))

    def checksum(self) -> str:
        paths = [path for entry in self._entries.values()
                 for path in (entry[1], entry[2], entry[3], *entry[4]) if path is not None]
        return checksum_files(f"{self.name}|{self.positive_mass!r}",
                              [*dict.fromkeys(paths), *self.published.values()], self.root)

    def describe(self) -> str:
        found = ", ".join(f"{name}/ {'found as ' + path.name if path else 'absent'}"
                          for name, path in self.folders.items())
        with_visibility = sum(entry[3] is not None for entry in self._entries.values())
        with_subjects = sum(bool(entry[4]) for entry in self._entries.values())
        lines = [
            f"3dva at {self.root}: {len(self.ids)} object x view models of {len(self.classes)} "
            f"objects (views {', '.join(VIEWS)})",
            f"  folders: {found}",
            f"  visibility masks: {with_visibility} of {len(self.ids)} views (the 3dva "
            "protocol scores the visible vertices)",
            f"  per-subject maps: {with_subjects} of {len(self.ids)} views (hs, gold)",
            f"  published algorithm maps: {len(self.published)} files, methods "
            + (", ".join(f"published:{m}" for m in self.published_methods) or "none"),
            f"  positives (mit's AUC/NSS): derived ({self.derived_positives})",
        ]
        if self.lacking:
            lines.append(f"  views without a fixation map, left out: {', '.join(self.lacking[:6])}")
        return "\n".join(lines)


__all__ = ["ALGORITHMS", "VIEWS", "ThreeDVADataset", "read_vertex_file"]
