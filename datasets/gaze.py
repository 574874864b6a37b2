"""VR eye-tracking fixations on point clouds (``gaze:PATH``; Fandos 2022).

A public master's-thesis dataset (University of Zaragoza; repository
``FandosA/3D_Mesh_Saliency_Prediction_PyTorch``): 32 participants viewed 58
meshes in VR while an eye tracker recorded their gaze. The repository holds::

    dataset_train/<name>.txt   one point a line: X Y Z NX NY NZ time bin
    dataset_val/<name>.txt     (20,000 points a model, whitespace-separated floats)
    dataset_test/<name>.txt
    Models_3D/<name>.obj       the source meshes (not read)

``time`` is the accumulated fixation time of the point and ``bin`` is 1 for
the most-fixated points, else 0. The normals of the files are not of unit
length; they are normalised on reading. Per model:

* points: ``X Y Z``, no faces (metrics take their point-cloud paths);
* ground truth: ``time / max(time)``, the continuous fixation map the
  distribution metrics (CC, SIM, KLD, IG) take, proportional to the fixation
  time. **[choice]** Divided by its maximum, not min–max scaled: subtracting
  the least-fixated point's time would move mass between points. The
  published files hold points with time 0 (``dataset_val/cart.txt``), for
  which the two are the same numbers bit for bit; the protocol's LCC and
  reference histogram are unchanged either way (they are invariant to
  ``a t + b``), and AUC and NSS use the positives only;
* positives (AUC, NSS, AUC-Judd's fixations): ``bin == 1``;
* normals: the files' (unit length) as :attr:`~datasets.model.Model.normals`,
  for methods that want them; methods estimate their own by default;
* class: the split (``train``, ``val``, ``test``); id: the file name
  without ``.txt``;
* no participants (the files aggregate the viewers), hence no human baseline.

``PATH`` is the folder holding the split folders, or holding one folder
that does (the GitHub archive unpacks as
``3D_Mesh_Saliency_Prediction_PyTorch-master/``). Any of the three splits
may be absent (the shared training archive holds ``dataset_train/`` only:
validation and test are held out); :attr:`GazeDataset.splits` and
``describe()`` say which were found, and ``classes`` are those. Errors
(:class:`~datasets.io.InputError`, naming the file and line where there is
one): no split folder at all, a split without ``.txt`` files, one name in two
splits, a line without exactly 8 numbers, a ``bin`` other than 0 or 1, a
negative time, a zero normal, a model without any ``bin == 1`` point or
without fixation time.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from datasets.io import InputError, checksum_files, find_folder_holding, line_of_row, read_table
from datasets.model import Dataset, Model, ignored_note, model_entry

SPLITS: tuple[str, ...] = ("train", "val", "test")
SPLIT_FOLDER = "dataset_{}"
MESH_FOLDER = "Models_3D"
COLUMNS = "X Y Z NX NY NZ time bin"


def find_gaze_root(folder: str | os.PathLike) -> Path:
    """The folder holding a ``dataset_<split>/``: ``folder`` or the only one a level below.

    Raises
    ------
    InputError
        No folder there holds any of the split folders.
    """
    for split in SPLITS:
        try:
            return find_folder_holding(folder, SPLIT_FOLDER.format(split), 1,
                                       "the gaze repository folder")
        except InputError:
            continue
    names = ", ".join(f"{SPLIT_FOLDER.format(split)}/" for split in SPLITS)
    raise InputError(f"{Path(folder).expanduser()}: no gaze split folder ({names}) in it or "
                     "a level below")


def read_gaze_points(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                       np.ndarray]:
    """Read one model file: ``X Y Z NX NY NZ time bin`` a line.

    Returns
    -------
    points : (N, 3) float64 array
    normals : (N, 3) float64 array, unit length
    time : (N,) float64 array
        Accumulated fixation time, >= 0.
    selected : (N,) bool array
        ``bin == 1``.

    Raises
    ------
    InputError
        See the module docstring; each names ``path:line``.
    """
    path = Path(path)
    table = read_table(path, 8, COLUMNS)
    normals = table[:, 3:6]
    lengths = np.linalg.norm(normals, axis=1)
    time, flags = table[:, 6], table[:, 7]
    for bad, problem in (
        (lengths == 0, "zero normal (NX NY NZ all 0)"),
        (time < 0, "negative fixation time"),
        ((flags != 0) & (flags != 1), "bin must be 0 or 1"),
    ):
        if bad.any():
            row = int(np.argmax(bad))
            raise InputError(f"{path}:{line_of_row(path, row)}: {problem}")
    return table[:, :3], normals / lengths[:, None], time, flags == 1


class GazeDataset(Dataset):
    """Fandos 2022's VR fixations as a point-cloud dataset.

    Parameters
    ----------
    folder : path-like
        See the module docstring.

    Attributes
    ----------
    root : Path
        The folder holding the split folders.
    ids : list of str
        Model names, by split (train, val, test) then by name.
    splits, classes : tuple of str
        The splits found (their folders exist), in train, val, test order.
    """

    name = "gaze"
    no_human_baseline = (
        "gaze: the files hold fixations accumulated over all viewers, no participant's own, "
        "so there is no 1-vs-all human baseline"
    )
    published_not_applicable = "they are scores on other shapes, against Schelling points"

    def __init__(self, folder: str | os.PathLike) -> None:
        self.root = find_gaze_root(folder)
        self._files: dict[str, tuple[str, Path]] = {}
        self.ignored: list[Path] = []
        self.splits = tuple(split for split in SPLITS
                            if (self.root / SPLIT_FOLDER.format(split)).is_dir())
        self.classes = self.splits
        for split in self.splits:
            split_folder = self.root / SPLIT_FOLDER.format(split)
            files = []
            for path in sorted(split_folder.iterdir()):
                if path.is_dir() or path.name.startswith("."):
                    continue
                (files if path.suffix.lower() == ".txt" else self.ignored).append(path)
            if not files:
                raise InputError(f"{split_folder}: no <name>.txt model files")
            for path in files:
                if path.stem in self._files:
                    raise InputError(
                        f"{path}: model {path.stem!r} is also in "
                        f"{self._files[path.stem][1].parent.name}/ (ids are file names)"
                    )
                self._files[path.stem] = (split, path)
        self.ids = list(self._files)

    @property
    def has_ground_truth(self) -> bool:
        return True

    def _entry(self, model_id: str) -> tuple[str, Path]:
        return model_entry(self._files, model_id, f"gaze at {self.root}")

    def class_of(self, model_id: str) -> str:
        return self._entry(model_id)[0]

    def load(self, model_id: str) -> Model:
        split, path = self._entry(model_id)
        points, normals, time, selected = read_gaze_points(path)
        if not selected.any():
            raise InputError(f"{path}: no point has bin == 1, so there are no positives")
        if not time.max() > 0:
            raise InputError(f"{path}: every fixation time is 0, so there is no fixation map")
        return Model(
            id=str(model_id),
            class_name=split,
            vertices=points,
            ground_truth=time / time.max(),
            positive_vertices=np.flatnonzero(selected),
            normals=normals,
        )

    def checksum(self) -> str:
        """Hash of the model files (bytes, not parsed)."""
        return checksum_files(self.name, [path for _, path in self._files.values()], self.root)

    def describe(self) -> str:
        counts = dict.fromkeys(self.splits, 0)
        for split, _ in self._files.values():
            counts[split] += 1
        meshes = "present, not read" if (self.root / MESH_FOLDER).is_dir() else "absent"
        absent = [split for split in SPLITS if split not in self.splits]
        lines = [
            f"gaze at {self.root}: {len(self.ids)} point clouds ("
            + ", ".join(f"{split} {n}" for split, n in counts.items()) + ")"
            + (f"; splits found: {', '.join(self.splits)}; absent: {', '.join(absent)}"
               if absent else ""),
            f"  ground truth: fixation time / its maximum; positives: bin == 1; no faces "
            f"(point-cloud metrics); {MESH_FOLDER}/ {meshes}",
            "  human baseline (HS): not available, fixations are aggregated over viewers",
        ]
        lines.extend(ignored_note(self.ignored,
                                  lambda path: path.relative_to(self.root).as_posix()))
        return "\n".join(lines)


__all__ = ["SPLITS", "GazeDataset", "find_gaze_root", "read_gaze_points"]
