"""Shortest paths on the surface graph, and an embedding that keeps them.

:func:`geodesic_landmarks` spreads landmarks over a graph by farthest-point
sampling of its own (graph) metric and returns the distances from them (one
Dijkstra each, in a numba kernel); :func:`landmark_mds` embeds every point
from those distances (de Silva & Tenenbaum 2004). Leifman's extremities are
found in that embedding, in which a bent limb is straightened.
"""

from __future__ import annotations

import numba
import numpy as np
from scipy import sparse

from saliency.geometry._row_blocks import one_blas_thread


def geodesic_landmarks(
    graph: sparse.csr_matrix, start: int, n_landmarks: int
) -> tuple[np.ndarray, np.ndarray]:
    """Farthest-point landmarks of the graph metric, and the distances from them.

    Parameters
    ----------
    graph : (N, N) symmetric, connected csr graph of edge lengths
    start : int
        First landmark.
    n_landmarks : int
        At most N.

    Returns
    -------
    landmarks : (L,) int64 array
    distances : (L, N) float64 array, graph geodesic distance from each landmark

    Notes
    -----
    One Dijkstra per landmark, in a numba kernel (binary heap): each
    distance is the smallest ``d(u) + w(u, v)`` over the neighbours ``u``,
    the same sums as scipy's ``csgraph.dijkstra``, so the same values,
    without its per-call conversions (5 ms a call on 15,505 vertices).
    """
    n = graph.shape[0]
    n_landmarks = min(int(n_landmarks), n)
    graph = graph.tocsr()
    return _geodesic_landmarks(
        graph.indptr.astype(np.int64), graph.indices.astype(np.int64),
        graph.data.astype(np.float64), int(start), n_landmarks)


@numba.njit(cache=True, nogil=True)
def _geodesic_landmarks(indptr, indices, weights, start, n_landmarks):
    # pragma: no cover - compiled
    """:func:`geodesic_landmarks` on the csr arrays of the graph."""
    n = indptr.shape[0] - 1
    landmarks = np.empty(n_landmarks, dtype=np.int64)
    distances = np.empty((n_landmarks, n))
    nearest = np.full(n, np.inf)
    heap_key = np.empty(indices.shape[0] + 1)
    heap_node = np.empty(indices.shape[0] + 1, np.int64)
    done = np.empty(n, np.bool_)
    landmarks[0] = start
    for i in range(n_landmarks):
        _dijkstra(indptr, indices, weights, landmarks[i], distances[i], heap_key, heap_node,
                  done)
        for v in range(n):
            nearest[v] = min(nearest[v], distances[i, v])
        if i + 1 < n_landmarks:
            landmarks[i + 1] = np.argmax(nearest)
    return landmarks, distances


@numba.njit(cache=True, nogil=True)
def _dijkstra(indptr, indices, weights, source, dist, heap_key, heap_node, done):
    # pragma: no cover - compiled
    """Graph distances from ``source`` into ``dist`` (binary heap, stale entries skipped)."""
    dist[:] = np.inf
    done[:] = False
    dist[source] = 0.0
    heap_key[0], heap_node[0] = 0.0, source
    size = 1
    while size > 0:
        d, u = heap_key[0], heap_node[0]
        size -= 1
        if size > 0:  # the last entry sifted down from the root
            key, node = heap_key[size], heap_node[size]
            slot = 0
            while True:
                child = 2 * slot + 1
                if child >= size:
                    break
                if child + 1 < size and heap_key[child + 1] < heap_key[child]:
                    child += 1
                if heap_key[child] >= key:
                    break
                heap_key[slot], heap_node[slot] = heap_key[child], heap_node[child]
                slot = child
            heap_key[slot], heap_node[slot] = key, node
        if done[u]:
            continue
        done[u] = True
        for m in range(indptr[u], indptr[u + 1]):
            v = indices[m]
            candidate = d + weights[m]
            if not done[v] and candidate < dist[v]:
                dist[v] = candidate
                slot = size  # sift up
                size += 1
                while slot > 0:
                    parent = (slot - 1) // 2
                    if heap_key[parent] <= candidate:
                        break
                    heap_key[slot], heap_node[slot] = heap_key[parent], heap_node[parent]
                    slot = parent
                heap_key[slot], heap_node[slot] = candidate, v


def landmark_mds(distances: np.ndarray, landmarks: np.ndarray, dim: int = 3) -> np.ndarray:
    """Landmark MDS (de Silva & Tenenbaum 2004): an embedding in which distances are kept.

    Classical MDS of the landmarks' own distances, then every point placed by
    distance-based triangulation from its distances to the landmarks.

    Parameters
    ----------
    distances : (L, N) float array, distances of every point from each landmark
    landmarks : (L,) int array, the landmarks' point indices
    dim : int
        Embedding dimension (at most the number of positive eigenvalues is used).

    Returns
    -------
    (N, dim) float64 array, distance units (columns past the positive
    eigenvalues are zero).
    """
    squared = distances**2
    among = squared[:, landmarks]
    among = 0.5 * (among + among.T)
    n_land = len(landmarks)
    centring = np.eye(n_land) - 1.0 / n_land
    gram = -0.5 * centring @ among @ centring
    # (L, L) with L = 32: BLAS threads cost more than they save (65 ms, not 1, on a busy machine)
    with one_blas_thread():
        values, vectors = np.linalg.eigh(gram)
    order = np.argsort(values)[::-1][:dim]
    values, vectors = values[order], vectors[:, order]
    keep = values > 1e-12 * max(values[0], 1e-300)
    pseudo = np.zeros_like(vectors)
    pseudo[:, keep] = vectors[:, keep] / np.sqrt(values[keep])
    # in place: at 10^6 points an (L, N) temporary is 0.26 GB (the same values)
    np.subtract(squared, among.mean(axis=1)[:, None], out=squared)
    squared *= -0.5
    embedding = squared.T @ pseudo
    return np.ascontiguousarray(embedding)
