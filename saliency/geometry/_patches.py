"""Over-segmentation of a surface into patches, and smoothing on the surface graph.

Tao et al. 2015 and Liu et al. 2016 start from "over-segmented patches": a
partition of the vertices into connected regions of similar size. Here
[choice: the papers' segmentation is not reconstructed; this is the
simplest partition with the properties their steps rely on]:

1. the **surface graph** (:func:`saliency.geometry.surface_graph`): the mesh
   edges, or, on a bare point cloud, each point joined to its ``k`` nearest
   others (symmetrised), each edge weighted by its length;
2. ``count`` **seeds** by farthest-point sampling
   (:func:`saliency.geometry.farthest_point_sampling`) of the positions, from the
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

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from saliency.geometry._sampling import FARTHEST_TIE, farthest_point_sampling


def over_segment(points: np.ndarray, graph: sparse.spmatrix, count: int) -> np.ndarray:
    """Partition the points into about ``count`` connected patches (see the module docstring).

    Parameters
    ----------
    points : (N, 3) float array
    graph : (N, N) sparse matrix
        Edge lengths of the surface graph (:func:`saliency.geometry.surface_graph`).
    count : int
        Seeds of the farthest-point sampling, ``1 <= count <= N``; a graph
        component without a seed adds one.

    Returns
    -------
    (N,) int64 array of patch labels ``0 .. P - 1``, numbered by seed order;
    every label is used and every patch is connected in ``graph``.
    """
    points = np.asarray(points, dtype=np.float64)
    seeds = farthest_point_sampling(points, count, tie=FARTHEST_TIE)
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
