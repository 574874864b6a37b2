"""Over-segmentation of a surface into patches, and the surface graph it grows on.

Tao et al. 2015 and Liu et al. 2016 start from "over-segmented patches": a
partition of the vertices into connected regions of similar size. Here
[choice: the papers' segmentation is not reconstructed; this is the
simplest partition with the properties their steps rely on]:

1. the **surface graph**: the mesh edges, or, on a bare point cloud, each
   point joined to its ``k`` nearest others (symmetrised), each edge weighted
   by its length;
2. ``count`` **seeds** by farthest-point sampling of the positions, from the
   point farthest from the centroid (no randomness: the seeds move with the
   shape under rotation, translation, scale and a permutation of the points);
3. each vertex joins the seed nearest along the graph (a geodesic Voronoi
   partition, one multi-source Dijkstra); a cell inherits its label along
   shortest-path predecessors, so every patch is connected. A graph
   component no seed reaches gets one seed of its own (its point farthest
   from the centroid), so every vertex has a patch.

Values are spread back from patches to vertices by Laplacian smoothing on
the same graph (:func:`smooth_on_graph`).
"""

from __future__ import annotations

import numba
import numpy as np
from scipy import sparse
from scipy.sparse import csgraph


def knn_adjacency(neighbours: np.ndarray) -> sparse.csr_matrix:
    """(N, N) symmetric 0/1 matrix joining each point to its nearest others.

    Parameters
    ----------
    neighbours : (N, k) int array, the ``k`` nearest other points of each point
    """
    neighbours = np.asarray(neighbours, dtype=np.int64)
    n, k = neighbours.shape
    rows = np.repeat(np.arange(n), k)
    cols = neighbours.ravel()
    keep = (cols >= 0) & (cols != rows)
    graph = sparse.csr_matrix((np.ones(int(keep.sum())), (rows[keep], cols[keep])), shape=(n, n))
    graph = graph.maximum(graph.T).tocsr()
    graph.data[:] = 1.0
    return graph


def edge_length_graph(points: np.ndarray, adjacency: sparse.spmatrix) -> sparse.csr_matrix:
    """The adjacency with each edge weighted by its length (point units).

    A zero-length edge (duplicate points) gets a length of ``1e-12`` times
    the mean edge length, so that the graph search still sees it.
    """
    adjacency = sparse.csr_matrix(adjacency, dtype=np.float64)
    rows, cols = adjacency.nonzero()
    lengths = np.linalg.norm(points[rows] - points[cols], axis=1)
    floor = 1e-12 * (lengths.mean() if len(lengths) else 1.0)
    return sparse.csr_matrix((np.maximum(lengths, floor), (rows, cols)), shape=adjacency.shape)


FARTHEST_TIE = 1e-9
"""Relative distance within which :func:`farthest_point_sampling` counts rows as equally far."""


def farthest_point_sampling(values: np.ndarray, count: int) -> np.ndarray:
    """Indices of ``count`` rows of ``values``, each the farthest (Euclidean) from those before.

    The first is the row farthest from the mean row. Distances within a
    relative :data:`FARTHEST_TIE` of the farthest count as ties, and a tie
    goes to the lowest row index [choice]: on a symmetric shape (a ring of
    points about an axis) many rows are equally far, and without the tolerance round-off,
    which a rotation changes, picked among them. Deterministic; the choice
    follows the rows under a rotation, a translation and a uniform scale,
    and under a permutation where no two rows tie.

    Parameters
    ----------
    values : (N, D) float array
    count : int, 1 <= count <= N

    Returns
    -------
    (count,) int64 array of distinct row indices (fewer when fewer distinct rows exist).
    """
    values = np.asarray(values, dtype=np.float64)
    n = len(values)
    if not 1 <= count <= n:
        raise ValueError(f"count: expected 1 <= count <= {n} (rows), got {count}")
    distance = np.sum((values - values.mean(axis=0)) ** 2, axis=1)
    chosen = np.empty(count, dtype=np.int64)
    found = _farthest_points(np.ascontiguousarray(values), distance, chosen, FARTHEST_TIE)
    return chosen[:found]


@numba.njit(cache=True, nogil=True)
def _farthest_points(values, distance, chosen, tie):  # pragma: no cover - compiled
    n, dims = values.shape
    for index in range(chosen.shape[0]):
        farthest = 0.0
        for i in range(n):
            farthest = max(farthest, distance[i])
        if index and farthest <= 0:
            return index
        # the first row within the tie tolerance of the farthest (squared distances)
        pick = 0
        for i in range(n):
            if distance[i] >= farthest * (1.0 - 2.0 * tie):
                pick = i
                break
        chosen[index] = pick
        for i in range(n):
            total = 0.0
            for d in range(dims):
                delta = values[i, d] - values[pick, d]
                total += delta * delta
            if index == 0 or total < distance[i]:
                distance[i] = total
    return chosen.shape[0]


def over_segment(points: np.ndarray, graph: sparse.spmatrix, count: int) -> np.ndarray:
    """Partition the points into about ``count`` connected patches (see the module docstring).

    Parameters
    ----------
    points : (N, 3) float array
    graph : (N, N) sparse matrix
        Edge lengths of the surface graph (:func:`edge_length_graph`).
    count : int
        Seeds of the farthest-point sampling, ``1 <= count <= N``; a graph
        component without a seed adds one.

    Returns
    -------
    (N,) int64 array of patch labels ``0 .. P - 1``, numbered by seed order;
    every label is used and every patch is connected in ``graph``.
    """
    points = np.asarray(points, dtype=np.float64)
    seeds = farthest_point_sampling(points, count)
    n_components, component = csgraph.connected_components(graph, directed=False)
    if n_components > 1:
        seeded = np.zeros(n_components, dtype=bool)
        seeded[component[seeds]] = True
        spread = np.sum((points - points.mean(axis=0)) ** 2, axis=1)
        # each component's point farthest from the centroid: first by component, then spread
        by_component = np.lexsort((-spread, component))
        firsts = by_component[np.searchsorted(component[by_component], np.arange(n_components))]
        seeds = np.concatenate([seeds, firsts[~seeded]])
    _, _, sources = csgraph.dijkstra(graph, directed=False, indices=seeds, min_only=True,
                                     return_predecessors=True)
    seed_label = np.full(len(points), -1, dtype=np.int64)
    seed_label[seeds] = np.arange(len(seeds))
    labels = seed_label[sources]
    _, labels = np.unique(labels, return_inverse=True)  # seeds swallowed by a tie drop out
    return labels.astype(np.int64)


def patch_means(labels: np.ndarray, values: np.ndarray, weights: np.ndarray | None = None
                ) -> np.ndarray:
    """Weighted mean of ``values`` (N, ...) over each patch -> (P, ...).

    Parameters
    ----------
    labels : (N,) int array, patch labels ``0 .. P - 1``
    values : (N, ...) float array
    weights : (N,) float array, optional; default all ones
    """
    labels = np.asarray(labels, dtype=np.int64)
    values = np.asarray(values, dtype=np.float64)
    weights = np.ones(len(labels)) if weights is None else np.asarray(weights, dtype=np.float64)
    n_patches = int(labels.max()) + 1
    flat = values.reshape(len(values), -1)
    totals = np.stack([np.bincount(labels, weights=column * weights, minlength=n_patches)
                       for column in flat.T], axis=1)
    mass = np.bincount(labels, weights=weights, minlength=n_patches)
    return (totals / np.maximum(mass, 1e-300)[:, None]).reshape((n_patches, *values.shape[1:]))


def patch_adjacency(labels: np.ndarray, adjacency: sparse.spmatrix) -> sparse.csr_matrix:
    """(P, P) 0/1 matrix of patches that share a graph edge (no diagonal)."""
    labels = np.asarray(labels, dtype=np.int64)
    rows, cols = sparse.csr_matrix(adjacency).nonzero()
    a, b = labels[rows], labels[cols]
    keep = a != b
    n_patches = int(labels.max()) + 1
    graph = sparse.csr_matrix((np.ones(int(keep.sum())), (a[keep], b[keep])),
                              shape=(n_patches, n_patches))
    graph.data[:] = 1.0
    return graph


def smooth_on_graph(values: np.ndarray, adjacency: sparse.spmatrix, iterations: int,
                    step: float = 0.5) -> np.ndarray:
    """Explicit Laplacian smoothing: ``x <- (1 - step) x + step · mean of the neighbours' x``.

    Parameters
    ----------
    values : (N,) float array
    adjacency : (N, N) sparse 0/1 matrix (no diagonal); isolated points keep their value
    iterations : int >= 0
    step : float in (0, 1]

    Returns
    -------
    (N,) float64 array; its minimum and maximum lie within those of ``values``.
    """
    if iterations < 0 or not 0 < step <= 1:
        raise ValueError(f"smooth_on_graph: need iterations >= 0 and 0 < step <= 1, got "
                         f"{iterations} and {step}")
    adjacency = sparse.csr_matrix(adjacency, dtype=np.float64)
    degree = np.asarray(adjacency.sum(axis=1)).ravel()
    isolated = degree == 0
    walk = sparse.diags(np.where(isolated, 0.0, 1.0 / np.maximum(degree, 1e-300))) @ adjacency
    x = np.asarray(values, dtype=np.float64).copy()
    for _ in range(int(iterations)):
        x = np.where(isolated, x, (1.0 - step) * x + step * (walk @ x))
    return x


def spread_patch_values(patch_values: np.ndarray, labels: np.ndarray,
                        adjacency: sparse.spmatrix) -> np.ndarray:
    """Patch values onto the vertices, smoothed across patch borders (Tao et al.'s last step).

    Every vertex starts with its patch's value; :func:`smooth_on_graph` with
    step ½ then runs ``round(2 sqrt(N / P))`` times [choice: about the radius
    of a patch in graph rings, twice, so that a border is blended over the
    width of a patch and no farther].

    Parameters
    ----------
    patch_values : (P,) float array
    labels : (N,) int array of patch labels ``0 .. P - 1``
    adjacency : (N, N) sparse 0/1 surface graph

    Returns
    -------
    (N,) float64 array
    """
    labels = np.asarray(labels, dtype=np.int64)
    patch_values = np.asarray(patch_values, dtype=np.float64)
    iterations = round(2.0 * np.sqrt(len(labels) / len(patch_values)))
    return smooth_on_graph(patch_values[labels], adjacency, iterations)
