"""What one value of a map stands for (a vertex or a face), and maps carried between the two.

A per-vertex map (what pcsal's methods make) and a per-face map (what
Mesh Mamba's CSVs hold, a face being one ``f`` line of the OBJ in file
order, a quad staying one face) are two domains of the same surface. A
scoring protocol (:mod:`metrics.protocols`) scores in one of them;
:func:`domain_maps` puts a prediction and the model's ground truth there:

* faces -> vertices: :func:`face_values_to_vertices`, area-weighted over each
  vertex's triangles (its docstring in :mod:`datasets.continuous` says why);
* vertices -> faces: :func:`vertex_values_to_faces`, **[choice]** the plain
  mean of the face's distinct vertices (a quad's four, not its two triangles'
  six corners): a face's value is the map at its corners, the reading of a
  per-vertex map that a per-face protocol (Mesh Mamba's) compares with.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from saliency.geometry import triangle_areas

Per = Literal["vertices", "faces"]


def face_values_to_vertices(
    vertices: np.ndarray, triangles: np.ndarray, triangle_face: np.ndarray,
    face_values: np.ndarray,
) -> np.ndarray:
    """Per-face values onto the vertices, area-weighted over each vertex's triangles.

    Parameters
    ----------
    vertices : (V, 3) float array
    triangles : (T, 3) int array
    triangle_face : (T,) int array
        The face each triangle comes from (:class:`datasets.io.PolygonMesh`).
    face_values : (F,) float array
        One value per face, in file order.

    Returns
    -------
    (V,) float64 array
        ``Σ_{t ∋ i} A_t q_{face(t)} / Σ_{t ∋ i} A_t`` (see
        :mod:`datasets.continuous`); 0 for a vertex in no triangle or only in
        zero-area ones.
    """
    triangles = np.asarray(triangles, dtype=np.int64)
    per_triangle = np.asarray(face_values, dtype=np.float64)[np.asarray(triangle_face)]
    areas = triangle_areas(vertices, triangles)
    n_vertices = len(vertices)
    weighted = np.bincount(triangles.ravel(), weights=np.repeat(areas * per_triangle, 3),
                           minlength=n_vertices)
    total = np.bincount(triangles.ravel(), weights=np.repeat(areas, 3), minlength=n_vertices)
    return np.divide(weighted, total, out=np.zeros(n_vertices), where=total > 0)


def vertex_values_to_faces(values: np.ndarray, triangles: np.ndarray,
                           triangle_face: np.ndarray) -> np.ndarray:
    """Per-vertex values onto the faces: the mean over each face's distinct vertices.

    Parameters
    ----------
    values : (V,) float array
    triangles : (T, 3) int array
    triangle_face : (T,) int array
        The face each triangle comes from; faces are ``0..max``.

    Returns
    -------
    (F,) float64 array, ``F = triangle_face.max() + 1``.
    """
    corners = np.unique(np.c_[np.repeat(np.asarray(triangle_face), 3),
                              np.asarray(triangles).ravel()], axis=0)
    n_faces = int(np.max(triangle_face)) + 1
    sums = np.bincount(corners[:, 0], weights=np.asarray(values, dtype=np.float64)[corners[:, 1]],
                       minlength=n_faces)
    return sums / np.bincount(corners[:, 0], minlength=n_faces)


def n_faces_of(model: Any) -> int:
    """Faces of a model: its ``triangle_face``'s count, else its triangles; 0 for a cloud."""
    triangle_face = getattr(model, "triangle_face", None)
    if triangle_face is not None and len(triangle_face):
        return int(np.max(triangle_face)) + 1
    faces = getattr(model, "faces", None)
    return 0 if faces is None else len(faces)


def map_domain(n_values: int, model: Any, per: Per | None = None, name: str = "saliency") -> Per:
    """Whether ``n_values`` values are per vertex or per face of ``model`` (``per`` settles V = F).

    Raises
    ------
    ValueError
        A count that is neither, or V = F without ``per``, or ``per`` disagreeing with the count.
    """
    n_vertices, n_faces = len(model.vertices), n_faces_of(model)
    counts = {"vertices": n_vertices, "faces": n_faces}
    if per is not None:
        if n_values != counts[per]:
            raise ValueError(f"{name}: {n_values} values, but the mesh has {counts[per]} {per}")
        return per
    if n_values == n_vertices == n_faces:
        raise ValueError(f"{name}: {n_values} values and the mesh has {n_vertices} vertices and "
                         f"as many faces: say which they are (--domain faces|vertices)")
    if n_values == n_vertices:
        return "vertices"
    if n_values == n_faces and n_faces:
        return "faces"
    raise ValueError(f"{name}: {n_values} values, but the mesh has {n_vertices} vertices and "
                     f"{n_faces} faces (one value per vertex or per face is needed)")


def domain_maps(domain: Per, model: Any, prediction: np.ndarray, per: Per | None = None,
                ) -> tuple[np.ndarray, np.ndarray]:
    """A prediction and the model's ground truth, both on ``domain``.

    Parameters
    ----------
    domain : {"vertices", "faces"}
        Where the protocol scores.
    model : Model or an object with ``vertices``, ``faces`` (triangles),
        ``triangle_face``, ``ground_truth`` (V,) and ``face_truth`` (F,) or None
    prediction : (V,) or (F,) float array
    per : {"vertices", "faces"}, optional
        What ``prediction`` is over (None: told by its length, :func:`map_domain`).

    Returns
    -------
    prediction, truth : float64 arrays on ``domain``

    Raises
    ------
    ValueError
        See :func:`map_domain`; per-face scoring of a model without per-face
        ground truth or faces.
    """
    values = np.asarray(prediction, dtype=np.float64)
    per = map_domain(len(values), model, per)
    model_id = getattr(model, "id", "")
    if domain == "faces":
        if getattr(model, "face_truth", None) is None:
            raise ValueError(f"model {model_id}: scored per face, but its ground truth is not "
                             "per face (a per-face map: maps:PATH or meshmamba:PATH)")
        if per == "vertices":
            values = vertex_values_to_faces(values, model.faces, triangle_faces(model))
        return values, np.asarray(model.face_truth, dtype=np.float64)
    if per == "faces":
        values = face_values_to_vertices(model.vertices, model.faces, triangle_faces(model),
                                         values)
    return values, np.asarray(model.ground_truth, dtype=np.float64)


def triangle_faces(model: Any) -> np.ndarray:
    triangle_face = getattr(model, "triangle_face", None)
    if triangle_face is None:  # a triangle mesh: each triangle is its own face
        return np.arange(len(model.faces))
    return np.asarray(triangle_face)


__all__ = ["domain_maps", "face_values_to_vertices", "map_domain", "n_faces_of", "triangle_faces",
           "vertex_values_to_faces"]
