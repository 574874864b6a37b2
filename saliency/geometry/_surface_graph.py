"""The surface graph: the points joined along the surface, each edge weighted by its length.

The mesh edges, or, on a bare point cloud, each point joined to its ``k``
nearest others (symmetrised). The shape's
:meth:`~saliency.geometry.ShapeGeometry.surface_graph` (Tao's and Liu's
patches), Leifman's geodesics and the EMD metric's cells
(:func:`metrics.emd.emd_support`) all use :func:`surface_graph`; only
Leifman asks for its parts to be joined (``join_components=True``), so that
every geodesic distance is finite. (:mod:`metrics.geodesic`'s ``"graph"``
distances keep their own k-nearest graph, unsymmetrised and weighted by the
k-d tree's distances, so that no geodesic ground truth moves.)
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph
from scipy.spatial import cKDTree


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


def surface_graph(
    points: np.ndarray, adjacency: sparse.spmatrix, *, join_components: bool = False
) -> sparse.csr_matrix:
    """The adjacency with each edge weighted by its length (point units).

    A zero-length edge (duplicate points) gets a length of ``1e-12`` times
    the mean edge length, so that the graph search still sees it.

    Parameters
    ----------
    points : (N, 3) float array
    adjacency : (N, N) symmetric sparse matrix
        Its nonzeros are the edges: the mesh's
        (:func:`saliency.geometry.vertex_adjacency`) or a cloud's
        :func:`knn_adjacency` (:meth:`ShapeGeometry.surface_adjacency` gives either).
    join_components : bool
        False (default): the graph as the edges make it, possibly in several
        parts. True: each part is joined to another by its shortest Euclidean
        bridge, round after round, until the graph is connected
        (:func:`join_components`).

    Returns
    -------
    (N, N) symmetric scipy.sparse.csr_matrix of edge lengths.
    """
    adjacency = sparse.csr_matrix(adjacency, dtype=np.float64)
    rows, cols = adjacency.nonzero()
    graph = _edge_lengths(points, rows, cols, adjacency.shape)
    return _joined(graph, points) if join_components else graph


def _edge_lengths(points: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                  shape: tuple[int, int]) -> sparse.csr_matrix:
    """csr matrix of the lengths of the edges ``(rows[e], cols[e])`` (zero lengths floored)."""
    lengths = np.linalg.norm(points[rows] - points[cols], axis=1)
    floor = 1e-12 * (lengths.mean() if len(lengths) else 1.0)
    return sparse.csr_matrix((np.maximum(lengths, floor), (rows, cols)), shape=shape)


def _joined(graph: sparse.csr_matrix, points: np.ndarray) -> sparse.csr_matrix:
    """``graph`` with each disconnected part joined to another by its shortest Euclidean bridge.

    Each round links every part but the largest to its nearest point outside
    it, which at least halves the number of parts; the bridges are weighted
    like the other edges.
    """
    n_parts, label = csgraph.connected_components(graph, directed=False)
    while n_parts > 1:
        largest = np.argmax(np.bincount(label))
        bridges = []
        for part in range(n_parts):  # a loop over parts, few
            if part == largest:
                continue
            inside = np.flatnonzero(label == part)
            outside = np.flatnonzero(label != part)
            gap, nearest = cKDTree(points[outside]).query(points[inside])
            best = np.argmin(gap)
            bridges.append((inside[best], outside[nearest[best]]))
        bridges = np.unique(np.sort(np.array(bridges), axis=1), axis=0)  # two parts, one bridge
        upper = np.vstack([np.column_stack(sparse.triu(graph).nonzero()), bridges])
        rows = np.concatenate([upper[:, 0], upper[:, 1]])
        cols = np.concatenate([upper[:, 1], upper[:, 0]])
        graph = _edge_lengths(points, rows, cols, graph.shape)
        n_parts, label = csgraph.connected_components(graph, directed=False)
    return graph
