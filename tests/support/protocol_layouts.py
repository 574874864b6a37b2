"""Small 3DVA and SAL3D releases in their exact layouts, with answers known by construction."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

VIEWS = ("300", "413", "599")
STEMS = ("bunny", "Cup")


def obj_text(vertices: np.ndarray, faces: np.ndarray) -> str:
    return ("".join(f"v {x:.9f} {y:.9f} {z:.9f}\n" for x, y, z in vertices)
            + "".join("f " + " ".join(str(i + 1) for i in face) + "\n" for face in faces))


def shape_3dva(stem: str) -> tuple[np.ndarray, np.ndarray]:
    mesh = trimesh.creation.icosphere(subdivisions=2)
    scale = [1.0, 0.7, 1.3] if stem == "bunny" else [0.8, 0.8, 1.0]
    return np.asarray(mesh.vertices) * scale, np.asarray(mesh.faces)


def view_truth(stem: str, view: str, n: int) -> np.ndarray:
    return np.random.default_rng(sum(map(ord, stem + view))).random(n) ** 3


def subject_map(stem: str, view: str, subject: int, n: int) -> np.ndarray:
    rng = np.random.default_rng(1000 * subject + sum(map(ord, stem + view)))
    return view_truth(stem, view, n) + 0.3 * rng.random(n)


def visibility(vertices: np.ndarray, view: str) -> np.ndarray:
    angle = int(view) / 100.0
    return (vertices @ [np.cos(angle), np.sin(angle), 0.2]) > -0.2


def published(stem: str, algorithm: str, level: int, n: int) -> np.ndarray:
    return np.random.default_rng(len(stem) + 7 * level + len(algorithm)).random(n)


def make_3dva(top: Path, *, lower_case: bool = False, short_file: bool = False) -> Path:
    """The release one folder down (``top/3DVA-release/...``); ``lower_case`` renames the
    folders; ``short_file`` writes 19,999-style map one line short for ``bunny_413``."""
    root = top / "3DVA-release"
    names = ["3DModels-Simplif-up", "FixationMaps", "CentricityAndVisibilityMaps",
             "PerSubjectFixations", "SaliencyAlgorithmMaps"]
    folders = {name: root / (name.lower() if lower_case else name) for name in names}
    for folder in folders.values():
        folder.mkdir(parents=True)
    for stem in STEMS:
        vertices, faces = shape_3dva(stem)
        n = len(vertices)
        (folders["3DModels-Simplif-up"] / f"{stem}.obj").write_text(obj_text(vertices, faces))
        for view in VIEWS:
            truth = view_truth(stem, view, n)
            if short_file and f"{stem}_{view}" == "bunny_413":
                truth = truth[:-1]
            np.savetxt(folders["FixationMaps"] / f"{stem}_{view}norm.txt", truth, fmt="%.9f")
            np.savetxt(folders["CentricityAndVisibilityMaps"] / f"{stem}_{view}_visibility.txt",
                       visibility(vertices, view).astype(int), fmt="%d")
            for subject in (1, 2, 3):
                np.savetxt(folders["PerSubjectFixations"] / f"{stem}_{view}.csv.T{subject:02d}"
                           ".result", subject_map(stem, view, subject, n), fmt="%.9f")
        for algorithm in ("Lee", "Leifman", "Song", "Tasse"):
            for level in (0, 1, 2):
                np.savetxt(folders["SaliencyAlgorithmMaps"] / f"{stem}_{algorithm}_{level}.CSV",
                           published(stem, algorithm, level, n), fmt="%.9f")
    return top


def sal3d_meshes() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Three OBJs: ``same`` (the rows' points, shuffled), ``more`` (the rows plus a
    coincident duplicate of each of the first 5 and extra vertices), ``fewer`` (a coarse
    sphere whose vertices no row is on)."""
    rows = gaze_rows()[:, :3]
    n = len(rows)
    order = np.random.default_rng(5).permutation(n)
    faces = np.array([[i, (i + 1) % n, (i + 2) % n] for i in range(n)])
    more = np.vstack([rows, rows[:5], rows[:3] * 1.5])
    more_faces = np.vstack([faces, [[n + i, (i + 1) % n, (i + 2) % n] for i in range(5)],
                            [[n + 5 + i, i, (i + 1) % n] for i in range(3)]])
    coarse = trimesh.creation.icosphere(subdivisions=0)
    return {"same": (rows[order], np.argsort(order)[faces]),
            "more": (more, more_faces),
            "fewer": (np.asarray(coarse.vertices) * 0.93, np.asarray(coarse.faces))}


def gaze_rows() -> np.ndarray:
    """60 rows ``X Y Z NX NY NZ time bin`` on a unit sphere (the real files have 20,000)."""
    rng = np.random.default_rng(11)
    points = rng.normal(size=(60, 3))
    points /= np.linalg.norm(points, axis=1)[:, None]
    time = np.round(rng.random(60) * 3, 4)
    time[:4] = 0.0
    flags = (time > 2.2).astype(float)
    return np.c_[points, points * 2, time, flags]


def make_sal3d(top: Path) -> Path:
    (top / "Meshes").mkdir(parents=True)
    (top / "Gaze").mkdir()
    rows = gaze_rows()
    for name, (vertices, faces) in sal3d_meshes().items():
        (top / "Meshes" / f"{name}.obj").write_text(obj_text(vertices, faces))
        np.savetxt(top / "Gaze" / f"{name}.txt", rows, fmt="%.9f")
    return top
