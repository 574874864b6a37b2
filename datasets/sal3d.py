"""SAL3D's gaze release (``sal3d:PATH``; Visual Computer 2023).

``PATH`` holds (folder names in any letter case, or one level down)::

    Meshes/<m>.obj     the shapes
    Gaze/<m>.txt       20,000 rows ``X Y Z NX NY NZ time bin`` (the ``gaze:`` format)

The rows are points of the mesh's surface: where the OBJ has 20,000
vertices they are its vertices in another order; where it has more, a
subset of them (and coincident vertices exist, so a nearest-neighbour
query would find only one of each group); where it has fewer, they lie off
the vertices. So a model is scored in one of three domains (``transfer``):

* ``None`` (``sal3d:PATH``, the default): **the 20,000-row domain**, as
  ``gaze:`` is: points are the rows, ground truth ``time / max(time)``,
  positives ``bin == 1``, no faces;
* ``"covered"`` (``sal3d:PATH:covered``, ``--transfer covered``): on the
  mesh, rows matched to **every** vertex within :data:`MATCH_RADIUS` (a
  ball query, so coincident vertices are all matched; a vertex matched by
  several rows takes their mean time and is positive if any is), and only
  the matched vertices are scored (:attr:`~datasets.model.Model.scored_vertices`);
* ``"dense"`` (``--transfer dense``): on the mesh, every vertex takes its
  nearest row's time and bin.

The matched counts are reported per model (:meth:`Sal3dDataset.model_note`,
printed by ``pcsal datasets check``): rows off the mesh are said to be so,
never silently matched. Under ``covered``, a model where fewer than two
vertices are within reach of a row is an error saying the rows lie off the
mesh. Errors otherwise as :func:`datasets.gaze.read_gaze_points` and
:func:`datasets.io.read_polygon_mesh`.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from datasets.gaze import read_gaze_points
from datasets.io import (
    InputError,
    checksum_files,
    child_folder,
    find_folder_holding,
    read_polygon_mesh,
)
from datasets.model import Dataset, Model, model_entry

MESH_FOLDER = "Meshes"
GAZE_FOLDER = "Gaze"
TRANSFERS: tuple[str, ...] = ("covered", "dense")
MATCH_RADIUS = 1e-4
"""Distance (mesh units) within which a row is the same point as a vertex."""


def match_rows(rows: np.ndarray, vertices: np.ndarray, radius: float = MATCH_RADIUS
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every (row, vertex) pair closer than ``radius``, and each vertex's nearest row.

    Returns
    -------
    pair_rows, pair_vertices : (P,) int64 arrays
        The ball query's pairs (coincident vertices each get the row).
    nearest_distance : (V,) float64 array
        Each vertex's distance to its nearest row.
    """
    pairs = cKDTree(rows).sparse_distance_matrix(cKDTree(vertices), radius,
                                                 output_type="ndarray")
    nearest_distance, _ = cKDTree(rows).query(vertices)
    return pairs["i"].astype(np.int64), pairs["j"].astype(np.int64), nearest_distance


class Sal3dDataset(Dataset):
    """SAL3D's meshes and gaze rows (see the module docstring).

    Parameters
    ----------
    folder : path-like
    transfer : {None, "covered", "dense"}
        The scoring domain: the rows (None) or the mesh.
    """

    name = "sal3d"
    no_human_baseline = ("sal3d: the gaze files aggregate the viewers, no participant's own, so "
                         "there is no 1-vs-all human baseline")
    published_not_applicable = "they are scores on other shapes, against Schelling points"

    def __init__(self, folder: str | os.PathLike, transfer: str | None = None) -> None:
        if transfer is not None and transfer not in TRANSFERS:
            raise ValueError(f"sal3d: unknown transfer {transfer!r} (expected "
                             f"{' or '.join(TRANSFERS)}, or none for the row domain)")
        self.transfer = transfer
        self.root = find_folder_holding(folder, GAZE_FOLDER, 1, "the SAL3D folder",
                                        ignore_case=True)
        gaze_folder = child_folder(self.root, GAZE_FOLDER)
        mesh_folder = child_folder(self.root, MESH_FOLDER)
        gaze = {p.stem: p for p in sorted(gaze_folder.iterdir()) if p.suffix.lower() == ".txt"}
        meshes = {} if mesh_folder is None else {
            p.stem: p for p in sorted(mesh_folder.iterdir()) if p.suffix.lower() == ".obj"}
        if transfer is not None and mesh_folder is None:
            raise InputError(f"{self.root}: no {MESH_FOLDER}/ folder, needed by transfer "
                             f"{transfer!r}")
        if not gaze:
            raise InputError(f"{gaze_folder}: no <m>.txt gaze files")
        lacking = sorted(set(gaze) - set(meshes))
        if transfer is not None and lacking:
            raise InputError(f"{mesh_folder}: no mesh for gaze file(s) {', '.join(lacking[:10])}")
        self._entries = {stem: (path, meshes.get(stem)) for stem, path in gaze.items()}
        self.ids = list(self._entries)
        self.classes = ("sal3d",)
        self._notes: dict[str, str] = {}

    @property
    def has_ground_truth(self) -> bool:
        return True

    def _entry(self, model_id: str) -> tuple[Path, Path | None]:
        return model_entry(self._entries, model_id, f"sal3d at {self.root}")

    def class_of(self, model_id: str) -> str:
        return "sal3d"

    def load(self, model_id: str) -> Model:
        gaze, obj = self._entry(model_id)
        rows, normals, time, selected = read_gaze_points(gaze)
        if not time.max() > 0 or not selected.any():
            raise InputError(f"{gaze}: no fixation time or no bin == 1 row")
        if self.transfer is None:
            return Model(id=str(model_id), class_name="sal3d", vertices=rows,
                         ground_truth=time / time.max(), positive_vertices=np.flatnonzero(selected),
                         normals=normals)
        mesh = read_polygon_mesh(obj)
        pair_rows, pair_vertices, nearest = match_rows(rows, mesh.vertices)
        n_vertices = len(mesh.vertices)
        matched_vertices = np.unique(pair_vertices)
        off = len(rows) - len(np.unique(pair_rows))
        self._notes[str(model_id)] = (
            f"{len(np.unique(pair_rows))} of {len(rows)} rows on a vertex (within "
            f"{MATCH_RADIUS:g}), {len(matched_vertices)} of {n_vertices} vertices matched"
            + (f"; {off} rows off the mesh's vertices" if off else "")
            + (f"; dense: every vertex takes its nearest row (farthest {nearest.max():.3g})"
               if self.transfer == "dense" else ""))
        if self.transfer == "dense":
            _, nearest_row = cKDTree(rows).query(mesh.vertices)
            truth, positive = time[nearest_row], selected[nearest_row]
            scored = None
        else:
            if len(matched_vertices) < 2:
                raise InputError(f"{gaze}: the rows lie off the mesh {obj.name} (no vertex within "
                                 f"{MATCH_RADIUS:g} of a row); score the row domain "
                                 f"(sal3d:PATH) or use --transfer dense")
            counts = np.bincount(pair_vertices, minlength=n_vertices)
            truth = np.divide(np.bincount(pair_vertices, weights=time[pair_rows],
                                          minlength=n_vertices), counts,
                              out=np.zeros(n_vertices), where=counts > 0)
            positive = np.bincount(pair_vertices, weights=selected[pair_rows],
                                   minlength=n_vertices) > 0
            scored = counts > 0
        if not truth.max() > 0 or not positive.any():
            raise InputError(f"{gaze}: after the {self.transfer} transfer to {obj.name}, no "
                             "fixation time or no positive vertex is left")
        return Model(id=str(model_id), class_name="sal3d", vertices=mesh.vertices,
                     faces=mesh.triangles, triangle_face=mesh.triangle_face,
                     ground_truth=truth / truth.max(), positive_vertices=np.flatnonzero(positive),
                     scored_vertices=scored)

    def model_note(self, model_id: str) -> str | None:
        """How a model's rows met its mesh (after :meth:`load`; None in the row domain)."""
        return self._notes.get(str(model_id))

    def checksum(self) -> str:
        paths = [path for entry in self._entries.values() for path in entry
                 if path is not None and (self.transfer or path.suffix.lower() == ".txt")]
        return checksum_files(f"{self.name}|{self.transfer}", paths, self.root)

    def describe(self) -> str:
        with_mesh = sum(obj is not None for _, obj in self._entries.values())
        domain = {None: "the 20,000-row domain (as gaze:)",
                  "covered": f"the mesh, covered transfer (rows within {MATCH_RADIUS:g} of a "
                             "vertex, matched vertices only)",
                  "dense": "the mesh, dense transfer (each vertex its nearest row)"}[self.transfer]
        return "\n".join([
            f"sal3d at {self.root}: {len(self.ids)} gaze files, {with_mesh} with a mesh",
            f"  scored on {domain}; ground truth time / max(time); positives bin == 1",
            "  human baseline (HS): not available (aggregated viewers)",
        ])


__all__ = ["MATCH_RADIUS", "TRANSFERS", "Sal3dDataset", "match_rows"]
