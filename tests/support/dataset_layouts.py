"""Dataset folders the tests write: the Schelling / SHREC 2007 layouts and the landmarks layout.

The one home of these builders (no test module imports another).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

SCHELLING_MESH = trimesh.creation.icosphere(subdivisions=1)  # 42 vertices
N_VERTICES = len(SCHELLING_MESH.vertices)


def write_mesh(path: Path, scale: float = 1.0) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    vertices = SCHELLING_MESH.vertices * scale
    lines = ["OFF", f"{len(vertices)} {len(SCHELLING_MESH.faces)} 0"]
    lines += [f"{x:.9g} {y:.9g} {z:.9g}" for x, y, z in vertices]
    lines += [f"3 {a} {b} {c}" for a, b, c in SCHELLING_MESH.faces]
    path.write_text("\n".join(lines) + "\n")


def truth_for(model_id: int) -> np.ndarray:
    return np.linspace(0, 1, N_VERTICES) ** (1 + model_id % 3)


def picks_for(model_id: int, k: int) -> list[int]:
    return [(model_id + 7 * k) % N_VERTICES, (3 * model_id + k) % N_VERTICES]


def make_schelling(
    root: Path,
    ids=(1, 2, 21),
    maps: str | None = "Distributions",
    points: str | None = "Points",
    n_participants: int = 3,
) -> Path:
    for model_id in ids:
        write_mesh(root / "Meshes" / f"{model_id}.off", scale=1 + model_id / 100)
        if maps:
            (root / maps).mkdir(parents=True, exist_ok=True)
            np.savetxt(root / maps / f"{model_id}.val", truth_for(model_id))
        if points:
            (root / points).mkdir(parents=True, exist_ok=True)
            for k in range(n_participants):
                np.savetxt(root / points / f"{model_id}_{k}.pid", picks_for(model_id, k), fmt="%d")
    return root


def make_public_layout(top: Path, raw_data: str | None = "outer", unions: bool = True,
                       ids=(1, 2, 21), n_participants: int = 3) -> Path:
    """The archive as public code reads it: ``SchellingData/SchellingData/{Meshes,Distributions}``,
    ``SchellingData/Points/<id>.pid`` (each model's union) and, when ``raw_data`` is
    ``"outer"`` or ``"inner"``, ``RawData/<id>_<k>.pid`` at that level."""
    outer = top / "SchellingData"
    inner = outer / "SchellingData"
    make_schelling(inner, ids=ids, points=None)
    for model_id in ids:
        picks = [picks_for(model_id, k) for k in range(n_participants)]
        if unions:
            (outer / "Points").mkdir(parents=True, exist_ok=True)
            union = sorted(set(np.concatenate(picks).tolist()))
            np.savetxt(outer / "Points" / f"{model_id}.pid", union, fmt="%d")
        if raw_data:
            folder = (outer if raw_data == "outer" else inner) / "RawData"
            folder.mkdir(parents=True, exist_ok=True)
            for k, selected in enumerate(picks):
                np.savetxt(folder / f"{model_id}_{k}.pid", selected, fmt="%d")
    return top


LANDMARK_MESH = trimesh.creation.icosphere(subdivisions=3)  # 642 vertices
MESH_ARRAYS = (LANDMARK_MESH.vertices, LANDMARK_MESH.faces)
LANDMARKS = {2: [0, 17, 300], 22: [5, 600], 24: [41]}  # id -> vertex ids; 22, 24 are cups


def write_off(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = ["OFF", f"{len(vertices)} {len(faces)} 0"]
    lines += [f"{x:.9g} {y:.9g} {z:.9g}" for x, y, z in vertices]
    lines += [f"3 {a} {b} {c}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n")


def write_vts(path: Path, vertex_ids: list[int], vertices: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        "".join(f"{v:6d} {x:12.6f} {y:12.6f} {z:12.6f}\n" for v, (x, y, z) in
                zip(vertex_ids, vertices[vertex_ids], strict=True))
    )


def make_landmarks(root: Path, meshes: Path | None = None, unlabelled=(4,)) -> Path:
    """``Corrs/`` (with a ``.sym.info``) and meshes in ``root/Meshes`` or ``meshes/Meshes``."""
    mesh_root = root if meshes is None else meshes
    for model_id, vertex_ids in LANDMARKS.items():
        write_off(mesh_root / "Meshes" / f"{model_id}.off", *MESH_ARRAYS)
        write_vts(root / "Corrs" / f"{model_id}.vts", vertex_ids, LANDMARK_MESH.vertices)
    for model_id in unlabelled:
        write_off(mesh_root / "Meshes" / f"{model_id}.off", *MESH_ARRAYS)
    (root / "Corrs" / "2.sym.info").write_text("1 2\n")
    return root


def off_text(vertices, faces, *, counts_on_first_line=False, edges=True, extra_vertex_cols=""):
    """ASCII OFF text of a mesh, with the header variants the readers accept."""
    counts = f"{len(vertices)} {len(faces)}" + (" 0" if edges else "")
    head = f"OFF {counts}\n" if counts_on_first_line else f"OFF\n{counts}\n"
    body = "".join(f"{x} {y} {z}{extra_vertex_cols}\n" for x, y, z in vertices)
    body += "".join(f"{len(f)} " + " ".join(map(str, f)) + "\n" for f in faces)
    return head + body
