"""PCA frames of neighbourhoods and normals with a consistent outward orientation.

:func:`neighbourhood_covariances` (of any per-point values over CSR
neighbourhoods), :func:`pca_frames` (means, eigenvalues and axes of each
neighbourhood) and :func:`orient_normals` (signs made consistent along a
spanning forest of the k-nearest graph, outward on closed surfaces).
"""

from __future__ import annotations

import numba
import numpy as np
from scipy.spatial import cKDTree

from saliency.geometry._neighbourhoods import Neighbourhoods, tie_ordered_nearest
from saliency.geometry._row_blocks import read_only, stable_argsort, stacked_over_row_blocks
from saliency.geometry._small_linalg import symmetric_eigen_3x3


def neighbourhood_covariances(
    values: np.ndarray, hoods: Neighbourhoods
) -> tuple[np.ndarray, np.ndarray]:
    """Mean and population covariance of per-point values over every neighbourhood.

    One pass over the CSR lists, no per-entry temporaries (memory
    ``O(M D²)``); sums are taken of the offsets from each neighbourhood's
    centre, against cancellation. Points (``D = 3``, the PCA of every
    neighbourhood) take a kernel with the sums in scalars, 4x faster than
    the general one and equal to it bit for bit.

    Parameters
    ----------
    values : (N, D) float array, e.g. the points (D = 3) or per-point features
    hoods : Neighbourhoods

    Returns
    -------
    means : (M, D) float64 array
    covariances : (M, D, D) float64 array
    """
    values = np.ascontiguousarray(values, dtype=np.float64)
    kernel = _centred_moments_3d if values.ndim == 2 and values.shape[1] == 3 else (
        _centred_moments)
    values, indptr, indices, centres = (read_only(a) for a in (
        values, hoods.indptr, hoods.indices, hoods.centres))
    return stacked_over_row_blocks(len(hoods.radii), lambda start, stop: kernel(
        values, indptr[start:stop + 1], indices, centres[start:stop]))


@numba.njit(cache=True, nogil=True)
def _centred_moments_3d(values, indptr, indices, centres):  # pragma: no cover - compiled
    m = indptr.shape[0] - 1
    means = np.empty((m, 3))
    covs = np.empty((m, 3, 3))
    for i in range(m):
        c0, c1, c2 = values[centres[i], 0], values[centres[i], 1], values[centres[i], 2]
        s0 = s1 = s2 = s00 = s01 = s02 = s11 = s12 = s22 = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            o0, o1, o2 = values[j, 0] - c0, values[j, 1] - c1, values[j, 2] - c2
            s0 += o0
            s1 += o1
            s2 += o2
            s00 += o0 * o0
            s01 += o0 * o1
            s02 += o0 * o2
            s11 += o1 * o1
            s12 += o1 * o2
            s22 += o2 * o2
        n = max(indptr[i + 1] - indptr[i], 1)
        m0, m1, m2 = s0 / n, s1 / n, s2 / n
        means[i, 0], means[i, 1], means[i, 2] = c0 + m0, c1 + m1, c2 + m2
        covs[i, 0, 0] = s00 / n - m0 * m0
        covs[i, 1, 1] = s11 / n - m1 * m1
        covs[i, 2, 2] = s22 / n - m2 * m2
        covs[i, 0, 1] = covs[i, 1, 0] = s01 / n - m0 * m1
        covs[i, 0, 2] = covs[i, 2, 0] = s02 / n - m0 * m2
        covs[i, 1, 2] = covs[i, 2, 1] = s12 / n - m1 * m2
    return means, covs


@numba.njit(cache=True, nogil=True)
def _centred_moments(values, indptr, indices, centres):  # pragma: no cover - compiled
    m = indptr.shape[0] - 1
    d = values.shape[1]
    means = np.empty((m, d))
    covs = np.empty((m, d, d))
    s1 = np.empty(d)
    s2 = np.empty((d, d))
    offset = np.empty(d)
    for i in range(m):
        c = values[centres[i]]
        s1[:] = 0.0
        s2[:, :] = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            p = values[indices[k]]
            for a in range(d):
                offset[a] = p[a] - c[a]
            for a in range(d):
                s1[a] += offset[a]
                for b in range(a, d):
                    s2[a, b] += offset[a] * offset[b]
        n = max(indptr[i + 1] - indptr[i], 1)
        for a in range(d):
            means[i, a] = c[a] + s1[a] / n
            for b in range(a, d):
                value = s2[a, b] / n - (s1[a] / n) * (s1[b] / n)
                covs[i, a, b] = value
                covs[i, b, a] = value
    return means, covs


def pca_frames(
    points: np.ndarray, hoods: Neighbourhoods
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """PCA of every neighbourhood (eq. 8 of the paper).

    Returns
    -------
    means : (M, 3) float64 array
    eigenvalues : (M, 3) float64 array, ascending
    eigenvectors : (M, 3, 3) float64 array
        Column ``k`` is the unit eigenvector of ``eigenvalues[:, k]``; column 0
        is the (unoriented) normal, columns 1–2 span the tangent plane.
    """
    means, cov = neighbourhood_covariances(points, hoods)
    eigenvalues, eigenvectors = stacked_over_row_blocks(
        len(cov), lambda start, stop: _eigen_batch(cov[start:stop]))
    return means, eigenvalues, eigenvectors


@numba.njit(cache=True, nogil=True)
def _eigen_batch(matrices):  # pragma: no cover - compiled
    values = np.empty((matrices.shape[0], 3))
    vectors = np.empty((matrices.shape[0], 3, 3))
    work = np.empty((3, 3))
    for i in range(matrices.shape[0]):
        symmetric_eigen_3x3(matrices[i], values[i], vectors[i], work)
    return values, vectors


def orient_normals(
    points: np.ndarray, normals: np.ndarray, k: int = 10, *, neighbours: np.ndarray | None = None
) -> np.ndarray:
    """Flip normals to a consistent orientation, outward on closed surfaces.

    Hoppe et al.'s propagation: build a symmetric k-nearest-neighbour graph
    weighted by ``1 - |n_i . n_j|``, take its minimum spanning forest, and
    make every normal agree in sign with its parent in the forest (signs are
    propagated breadth-first from each component's first point). Each
    connected component is then flipped as a whole if
    ``Σ_i n_i · (p_i - g) < 0``, with ``g`` the centroid of the whole cloud:
    by the divergence theorem that sum is ``3 x volume > 0`` for the outward
    normals of a closed surface, and as a sum over all points it does not
    hinge on one point (a test on a single point is decided by round-off when
    its normal is perpendicular to its offset, e.g. on a planar component).

    Parameters
    ----------
    points : (N, 3) float array
    normals : (N, 3) float array, unit length, any signs
    k : int
        Neighbours of the orientation graph.
    neighbours : (N, k') int array, optional
        The graph's neighbours of every point (-1 = none), e.g. from
        :meth:`Neighbourhoods.nearest`; default: the ``k`` nearest
        (:func:`~saliency.geometry.tie_ordered_nearest`).

    Returns
    -------
    (N, 3) float64 array, the same normals with consistent signs.
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    normals = np.ascontiguousarray(normals, dtype=np.float64)
    n = len(points)
    if n == 1:
        return normals.copy()
    if neighbours is None:
        k = min(k, n - 1)
        neighbours = tie_ordered_nearest(cKDTree(points), points, k + 1, own=np.arange(n))[1][:, 1:]
    elif neighbours.ndim != 2 or len(neighbours) != n:
        raise ValueError(
            f"neighbours: expected an (N, k) array with N = {n}, got {neighbours.shape}"
        )
    # 32-bit edge ends while they fit: the edge list is the largest temporary (N k entries);
    # converted before flattening, so a strided (N, k) view is copied once, in 32 bits
    index = edge_index_type(n)
    rows = np.repeat(np.arange(n, dtype=index), neighbours.shape[1])
    cols = neighbours.astype(index, copy=False).ravel()
    present = cols >= 0
    if not present.all():
        rows, cols = rows[present], cols[present]
    del present
    # stable: equal weights (flat regions) keep the row-major edge order
    by_weight = stable_argsort(_edge_weights(normals, rows, cols))
    rows, cols = rows[by_weight], cols[by_weight]
    del by_weight
    return _orient_along_spanning_forest(read_only(points), read_only(normals), rows, cols)


def edge_index_type(n_points: int) -> type[np.signedinteger]:
    """The integer type of :func:`orient_normals`' edge ends: 32 bits while they fit."""
    return np.int32 if n_points < 2**31 else np.int64


@numba.njit(cache=True, nogil=True)
def _edge_weights(normals, rows, cols):  # pragma: no cover - compiled
    """``1 - |n_i · n_j| + 1e-6`` per edge: small where the normals agree up to sign."""
    weight = np.empty(rows.shape[0])
    for e in range(rows.shape[0]):
        i, j = rows[e], cols[e]
        dot = normals[i, 0] * normals[j, 0] + normals[i, 1] * normals[j, 1]
        dot += normals[i, 2] * normals[j, 2]
        weight[e] = 1.0 - abs(dot) + 1e-6
    return weight


@numba.njit(cache=True, nogil=True)
def _find(parent, i):  # pragma: no cover - compiled
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@numba.njit(cache=True, nogil=True)
def _orient_along_spanning_forest(points, normals, rows, cols):  # pragma: no cover - compiled
    """Kruskal's minimum spanning forest over edges sorted by weight, sign propagation
    from each component's first point, then the outward vote of each component."""
    n = points.shape[0]
    parent = np.arange(n)
    degree = np.zeros(n + 1, np.int64)
    kept = np.zeros(rows.shape[0], np.bool_)
    for e in range(rows.shape[0]):
        a = _find(parent, rows[e])
        b = _find(parent, cols[e])
        if a != b:
            parent[a] = b
            kept[e] = True
            degree[rows[e] + 1] += 1
            degree[cols[e] + 1] += 1
    # forest adjacency (CSR)
    for i in range(n):
        degree[i + 1] += degree[i]
    fill = degree[:-1].copy()
    adjacency = np.empty(degree[n], np.int64)
    for e in range(rows.shape[0]):
        if kept[e]:
            adjacency[fill[rows[e]]] = cols[e]
            fill[rows[e]] += 1
            adjacency[fill[cols[e]]] = rows[e]
            fill[cols[e]] += 1
    # components and their roots (first point of each)
    label = np.empty(n, np.int64)
    root = np.full(n, -1, np.int64)
    for i in range(n):
        label[i] = _find(parent, i)
        if root[label[i]] < 0:
            root[label[i]] = i
    # breadth-first sign propagation from every root
    oriented = normals.copy()
    seen = np.zeros(n, np.bool_)
    queue = np.empty(n, np.int64)
    for c in range(n):
        r = root[c]
        if r < 0:
            continue
        seen[r] = True
        head, tail = 0, 1
        queue[0] = r
        while head < tail:
            i = queue[head]
            head += 1
            for m in range(degree[i], degree[i + 1]):
                j = adjacency[m]
                if seen[j]:
                    continue
                seen[j] = True
                dot = 0.0
                for a in range(3):
                    dot += oriented[i, a] * normals[j, a]
                if dot < 0:
                    for a in range(3):
                        oriented[j, a] = -normals[j, a]
                queue[tail] = j
                tail += 1
    # outward vote per component: sign of Σ n_i · (p_i - g), g the centroid of the cloud
    centre = np.zeros(3)
    for i in range(n):
        for a in range(3):
            centre[a] += points[i, a] / n
    vote = np.zeros(n)
    for i in range(n):
        for a in range(3):
            vote[label[i]] += oriented[i, a] * (points[i, a] - centre[a])
    for i in range(n):
        if vote[label[i]] < 0:
            for a in range(3):
                oriented[i, a] = -oriented[i, a]
    return oriented
