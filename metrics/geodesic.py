"""Geodesic distances from a few source vertices, truncated at a maximum distance.

The ground-truth and human maps of docs/PROTOCOL.md §3 only need distances up to
``3 sigma`` around each selected vertex, so every method here returns, per
source, the vertices within ``max_distance`` and their distances, as one
row of a sparse matrix.

Methods
-------
``"exact"`` (default for meshes)
    Exact polyhedral geodesics (Mitchell–Mount–Papadimitriou, via
    ``tvb-gdist``). Every geodesic path of length ``<= max_distance`` stays
    inside the Euclidean ball of that radius around its source, so each
    source is solved on the small patch of faces whose vertices all lie
    within ``max_distance + longest edge`` of it: the distances are those of
    the whole mesh, at a fraction of the cost (checked identical to
    whole-mesh ``gdist``). On a unit icosphere of 2,562 vertices they are
    within 0.07 % of great-circle distances.
``"heat"`` (meshes; needs the ``fast-geodesic`` extra, ``potpourri3d``)
    The heat method (Crane et al. 2013) on the whole mesh, factored once,
    default time step. It underestimates short distances. Measured against
    ``"exact"`` within 3 sigma (sigma = 0.01 sqrt(area)) of 250 random
    sources: SHREC mesh 2 (10,050 vertices) median relative error 5.5 %,
    95th percentile 17 %; icosphere of 10,242 vertices 4.7 % and 15 %. Within
    0.5 of 4 sources on a unit icosphere of 2,562 vertices, against
    great-circle distances: median 2.4 %, 95th percentile 7 %. Maps from
    25 x 10 random points correlate with the exact maps at r = 0.996 (mesh 2)
    and 0.997 (icosphere). At the default sigma it is *slower* than
    ``"exact"`` (1.0 s against 0.16 s for that map on mesh 2), because the
    exact solver only visits a small patch; it pays off for large sigma.
``"graph"`` (default for point clouds, ``faces=None``)
    Shortest paths on the symmetrised 8-nearest-neighbour graph of the
    vertices with Euclidean edge lengths; paths zig-zag, so distances are
    overestimated. Within 0.5 of 4 sources on a 3,000-point Fibonacci unit
    sphere, against great-circle distances: median +2.6 %, 95th percentile
    +6.9 %. Within 3 sigma on SHREC mesh 2, against ``"exact"``: median
    1 %, 95th percentile 12 %; its maps correlate with the exact ones at
    r = 0.997.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph
from scipy.spatial import cKDTree

from metrics.surface import as_surface
from metrics.validation import as_indices

GeodesicMethod = Literal["exact", "heat", "graph"]
GRAPH_NEIGHBOURS = 8
"""Neighbours per vertex of the graph used by ``method="graph"``."""
_GRAPH_CHUNK = 64  # sources per Dijkstra call: bounds the dense (chunk, V) buffer


def resolve_method(method: GeodesicMethod | None, faces: np.ndarray | None) -> GeodesicMethod:
    """The method to use: ``method`` itself, or ``"exact"``/``"graph"`` when None.

    Raises
    ------
    ValueError
        Unknown method, or a mesh method asked for a point cloud.
    """
    if method is None:
        return "exact" if faces is not None else "graph"
    if method not in ("exact", "heat", "graph"):
        raise ValueError(
            f"method: unknown geodesic method {method!r} (expected exact, heat or graph)"
        )
    if method != "graph" and faces is None:
        raise ValueError(
            f"method: {method!r} geodesics need faces; a point cloud only supports 'graph'"
        )
    return method


def truncated_geodesic_distances(
    mesh: Any,
    sources: np.ndarray | Sequence[int],
    max_distance: float,
    *,
    method: GeodesicMethod | None = None,
) -> sparse.csr_matrix:
    """Geodesic distance from each source to every vertex within ``max_distance``.

    Parameters
    ----------
    mesh : (vertices, faces) tuple or object with ``.vertices``/``.faces``
        ``faces`` may be None (point cloud: graph geodesics).
    sources : (S,) int array
        Source vertices (0-based).
    max_distance : float
        Truncation radius, in the units of the vertices.
    method : {"exact", "heat", "graph"} or None
        See the module docstring; None picks ``"exact"`` for a mesh and
        ``"graph"`` for a point cloud.

    Returns
    -------
    (S, V) scipy.sparse.csr_matrix of float64
        Row ``i`` stores exactly the vertices within ``max_distance`` of
        ``sources[i]`` and their distances; the source itself is stored as
        an *explicit* zero, so read rows through ``indptr``/``indices``/
        ``data`` (a missing entry means "farther than ``max_distance``").

    Raises
    ------
    ValueError
        Bad mesh or sources, ``max_distance`` not positive and finite,
        unknown method.
    """
    vertices, faces = as_surface(mesh)
    chosen = as_indices(sources, len(vertices), "sources")
    if not np.isfinite(max_distance) or max_distance <= 0:
        raise ValueError(f"max_distance must be positive and finite, got {max_distance}")
    method = resolve_method(method, faces)
    if method == "exact":
        rows = _exact_rows(vertices, faces, chosen, max_distance)
    elif method == "heat":
        rows = _heat_rows(vertices, faces, chosen, max_distance)
    else:
        rows = _graph_rows(vertices, chosen, max_distance)
    lengths = np.array([len(columns) for columns, _ in rows], dtype=np.int64)
    indptr = np.concatenate([[0], np.cumsum(lengths)])
    indices = np.concatenate([columns for columns, _ in rows]).astype(np.int64)
    data = np.concatenate([distances for _, distances in rows]).astype(np.float64)
    return sparse.csr_matrix((data, indices, indptr), shape=(len(chosen), len(vertices)))


Row = tuple[np.ndarray, np.ndarray]


def _exact_rows(
    vertices: np.ndarray, faces: np.ndarray, sources: np.ndarray, max_distance: float
) -> list[Row]:
    import gdist

    corners = vertices[faces]
    longest_edge = float(np.max(np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2)))
    near_lists = cKDTree(vertices).query_ball_point(vertices[sources], max_distance + longest_edge)
    n_faces = len(faces)
    vertex_faces = sparse.csr_matrix(
        (np.ones(3 * n_faces, dtype=np.int8), (faces.ravel(), np.repeat(np.arange(n_faces), 3))),
        shape=(len(vertices), n_faces),
    )
    inside = np.zeros(len(vertices), dtype=bool)
    rows = []
    for source, near in zip(sources, near_lists, strict=True):
        near = np.asarray(near, dtype=np.int64)
        inside[near] = True
        patch = np.unique(vertex_faces[near].indices)
        patch = patch[inside[faces[patch]].all(axis=1)]
        inside[near] = False
        if len(patch) == 0:  # an isolated vertex: only itself is reachable
            rows.append((np.array([source]), np.zeros(1)))
            continue
        patch_vertices, patch_faces = np.unique(faces[patch], return_inverse=True)
        local_source = np.searchsorted(patch_vertices, source)
        distances = gdist.compute_gdist(
            np.ascontiguousarray(vertices[patch_vertices]),
            patch_faces.reshape(-1, 3).astype(np.int32),
            source_indices=np.array([local_source], dtype=np.int32),
            max_distance=max_distance,
        )
        keep = distances <= max_distance
        rows.append((patch_vertices[keep], distances[keep]))
    return rows


def _heat_rows(
    vertices: np.ndarray, faces: np.ndarray, sources: np.ndarray, max_distance: float
) -> list[Row]:
    try:
        import potpourri3d
    except ImportError as exc:  # pragma: no cover - depends on the installed extras
        raise ImportError(
            "method='heat' needs potpourri3d: pip install 'pcsal[fast-geodesic]'"
        ) from exc
    solver = potpourri3d.MeshHeatMethodDistanceSolver(vertices, faces)
    rows = []
    for source in sources:
        distances = solver.compute_distance(int(source))
        distances[source] = 0.0
        keep = np.flatnonzero(distances <= max_distance)
        rows.append((keep, distances[keep]))
    return rows


def _graph_rows(vertices: np.ndarray, sources: np.ndarray, max_distance: float) -> list[Row]:
    k = min(GRAPH_NEIGHBOURS, len(vertices) - 1)
    lengths, neighbours = cKDTree(vertices).query(vertices, k=k + 1)
    graph = sparse.csr_matrix(
        (
            lengths[:, 1:].ravel(),
            (np.repeat(np.arange(len(vertices)), k), neighbours[:, 1:].ravel()),
        ),
        shape=(len(vertices), len(vertices)),
    )
    rows = []
    for start in range(0, len(sources), _GRAPH_CHUNK):
        chunk = sources[start : start + _GRAPH_CHUNK]
        distances = csgraph.dijkstra(graph, directed=False, indices=chunk, limit=max_distance)
        for row in np.atleast_2d(distances):
            keep = np.flatnonzero(row <= max_distance)
            rows.append((keep, row[keep]))
    return rows
