"""CS: cluster-based point-set saliency (Tasse, Kosinka & Dodgson, ICCV 2015).

Reimplemented from the paper and the authors' public code
(``ftasse/ClusterBasedSaliency``, ``generate_pcl_saliency.cc`` and
``saliency/clustering_saliency_detection.cpp``), which produced the published
maps of Tasse et al. 2016:

1.-3. ``r = radius * R``; oriented PCA normals and FPFH with absolute pair
   features over density-sized k-nearest neighbourhoods
   (:func:`saliency.geometry.point_set_fpfh`).
4. Supervoxel clustering on position + FPFH into about ``n_clusters``
   clusters (:mod:`saliency.peers._supervoxels`).
5. Soft assignment: point ``i`` in cluster ``j`` gets, for every cluster
   ``k`` within 3 adjacency steps of ``j``,
   ``w_ik = exp(-|x_i - c_k|^2 / (2 s) - 5 chi2(h_i, m_k) / (2 f))``
   (``s``, ``f``: mean squared distance of cluster centroids to their mean,
   mean chi-square distance of cluster descriptors to their mean); columns
   are normalised (their sums, normalised, are the cluster weights ``w_k``),
   then rows: ``P(i in k)``.
6. Uniqueness ``U_j = sum_k w_k chi2(m_j, m_k) / (1 + |c_j - c_k|^2) /
   sum_k 1 / (1 + |c_j - c_k|^2)``; spatial distribution
   ``D_j = sum_k w_k e_jk |c_k - mu_j|^2 / sum_k e_jk`` with
   ``e_jk = exp(-chi2(m_j, m_k) / f)`` and ``mu_j`` the ``e``-weighted mean
   centroid. Both min-max normalised, then ``U <- 1 - exp(-U)``,
   ``D <- exp(-D)``; cluster saliency ``(1 - a) U + a D`` (``a`` =
   ``distribution_weight``), min-max normalised.
7. Point saliency ``sum_k P(i in k) S_k``, min-max normalised.

The ``1 + d^2`` of the uniqueness is not scale-invariant: the authors ran it
on SchellingData meshes (unit surface area) in their units. **[choice]**
distances are measured in units of ``sqrt(surface area)``
(``distance_unit="sqrt_area"``): the exact mesh area when faces are given,
else an estimate from the points (:func:`saliency.geometry.estimated_surface_area`), so
that the method sees the authors' geometry at any input scale;
``distance_unit="radius"`` uses ``R`` instead.

**A surface FPFH cannot tell apart.** On a smooth, evenly meshed surface
(the synthetic ``blob`` models) every pair feature of every neighbourhood
falls in the middle bin of its 11, so every point, and every cluster, has
the same FPFH: the descriptor variance ``f`` is 0 and the descriptor terms
of steps 5 and 6 are 0/0 (the authors' code returns NaN there). Their limit
is a cluster saliency equal for all clusters: the map is constant, 0
everywhere after min–max normalisation (:func:`saliency.base.minmax`), and
scores chance. :meth:`ClusterSaliency._compute` returns that constant map
explicitly rather than through the 0/0.

Its inner loops are numba kernels over blocks of rows in threads, like
SCS's: the cluster adjacency is one grid ball scan (:func:`cluster_adjacency`),
and the point-to-cluster weights take each bin for all of a point's clusters
at once (vector lanes) and are normalised in place as scipy's diagonal
products would be, bit for bit.
"""

from __future__ import annotations

from numbers import Integral, Real
from typing import ClassVar, Literal

import numba
import numpy as np
from scipy import sparse

from saliency.base import SaliencyMethod, minmax
from saliency.geometry import (
    FRAMES,
    ShapeGeometry,
    bounding_radius,
    build_grid,
    chi_square,
    chi_square_rows,
    estimated_surface_area,
    over_row_blocks,
    principal_coordinates,
    read_only,
    runs_in_reach,
    squared_distance,
    surface_area,
)
from saliency.params import Interval, Options, ParameterConstraints
from saliency.peers._supervoxels import group_means, supervoxel_clusters

DistanceUnit = Literal["sqrt_area", "radius"]
DISTANCE_UNITS = ("sqrt_area", "radius")
Frame = Literal["axes", "principal"]


class ClusterSaliency(SaliencyMethod):
    """Cluster-based point-set saliency (CS).

    Parameters
    ----------
    n_clusters : int
        Desired number of clusters, ``K = 100`` (docs/PROTOCOL.md §5). The authors'
        program defaults to 500, and 500 reproduces their published maps
        better (median correlation 0.98 against 0.95 for 100, see
        ``reports/cs_vs_published``).
    radius : float
        Neighbourhood radius as a fraction of the bounding radius ``R``,
        ``0.02`` (docs/PROTOCOL.md §5).
    fpfh_importance : float
        Weight of the FPFH term in the clustering (the authors' program: 2).
    distribution_weight : float
        Weight of the spatial distribution in the cluster saliency, 0.5.
    distance_unit : {"sqrt_area", "radius"}
        Unit of the distances in the uniqueness weight ``1 / (1 + d^2)``
        (see the module docstring), **[choice]** ``"sqrt_area"``.
    frame : {"axes", "principal"}
        Axes of the voxel and seed grids of the supervoxel clustering.
        ``"axes"`` (default, the authors' code): the coordinate axes, so the
        clusters, and the map, change when the shape is turned: over 20 SHREC
        dev meshes (the smallest of each class) x 5 random rotations the map
        of the turned mesh correlates with the original's at min r 0.854,
        median 0.982. ``"principal"``: the shape's own principal axes
        (:func:`saliency.geometry.principal_coordinates`), a rotation-invariant
        reading (min r 0.99999 there) that is not the authors'.
    """

    name = "cs"
    min_points = 16
    _parameter_constraints: ClassVar[ParameterConstraints] = {
        "n_clusters": [Interval(Integral, 2, None, closed="left")],
        "radius": [Interval(Real, 0, None, closed="neither")],
        "fpfh_importance": [Interval(Real, 0, None, closed="left")],
        "distribution_weight": [Interval(Real, 0, 1, closed="both")],
        "distance_unit": [Options(DISTANCE_UNITS)],
        "frame": [Options(FRAMES)],
    }

    def __init__(
        self,
        n_clusters: int = 100,
        radius: float = 0.02,
        fpfh_importance: float = 2.0,
        distribution_weight: float = 0.5,
        distance_unit: DistanceUnit = "sqrt_area",
        frame: Frame = "axes",
    ):
        self.n_clusters = n_clusters
        self.radius = radius
        self.fpfh_importance = fpfh_importance
        self.distribution_weight = distribution_weight
        self.distance_unit = distance_unit
        self.frame = frame

    def _compute(self, shape: ShapeGeometry) -> np.ndarray:
        faces = shape.faces
        centroid = shape.points.mean(axis=0)
        centred = shape.points - centroid
        bound = bounding_radius(centred)
        if self.distance_unit == "radius":
            unit = bound
        else:
            area = surface_area(centred, faces) if faces is not None and len(faces) else 0.0
            # degenerate (zero-area) faces say nothing: estimate from the points then
            unit = np.sqrt(area if area > 0 else estimated_surface_area(centred))
        scaled = shape.transformed(centroid, unit)
        # every distance below is the same in either frame: only the grids differ
        x = principal_coordinates(scaled.points) if self.frame == "principal" else scaled.points
        described = scaled.point_set_fpfh(self.radius * bound / unit)
        descriptors, radius = described.descriptors, described.radius
        labels = supervoxel_clusters(
            x, descriptors, int(self.n_clusters), voxel_size=radius, search_radius=radius,
            fpfh_importance=self.fpfh_importance,
        )
        statistics = cluster_statistics(x, descriptors, labels)
        if statistics[3] == 0:  # one descriptor for every cluster: nothing to tell apart
            return np.zeros(shape.n_points)
        probabilities, cluster_weights = cluster_probabilities(
            x, descriptors, labels, statistics, radius)
        cluster_saliency = self._cluster_saliency(statistics, cluster_weights)
        return minmax(probabilities @ cluster_saliency)

    def _cluster_saliency(
        self, statistics: ClusterStatistics, weights: np.ndarray
    ) -> np.ndarray:
        centroids, means, _, descriptor_var = statistics
        chi2 = chi_square(means, means)
        squared = ((centroids[:, None, :] - centroids[None, :, :]) ** 2).sum(axis=2)
        near = 1.0 / (1.0 + squared)
        uniqueness = (near * chi2) @ weights / near.sum(axis=1)
        similar = np.exp(-chi2 / max(descriptor_var, 1e-300))
        mu = similar @ centroids / similar.sum(axis=1, keepdims=True)
        spread = ((centroids[None, :, :] - mu[:, None, :]) ** 2).sum(axis=2)
        distribution = (similar * spread) @ weights / similar.sum(axis=1)
        uniqueness = 1.0 - np.exp(-minmax(uniqueness))
        distribution = np.exp(-minmax(distribution))
        a = self.distribution_weight
        return minmax(a * distribution + (1 - a) * uniqueness)


ClusterStatistics = tuple[np.ndarray, np.ndarray, float, float]
"""What :func:`cluster_statistics` returns: centroids, means, spatial and descriptor variance."""


def cluster_statistics(
    x: np.ndarray, descriptors: np.ndarray, labels: np.ndarray
) -> ClusterStatistics:
    """Centroids, mean descriptors and the two global variances of the clusters.

    Returns
    -------
    centroids : (K, 3) float64
    means : (K, 33) float64
    spatial_var : float
        Mean squared distance of the centroids to their mean.
    descriptor_var : float
        Mean chi-square distance of the mean descriptors to their mean.
    """
    k = int(labels.max()) + 1
    centroids, _ = group_means(labels, x, k)
    means, _ = group_means(labels, descriptors, k)
    spatial_var = float(((centroids - centroids.mean(axis=0)) ** 2).sum(axis=1).mean())
    overall = np.broadcast_to(means.mean(axis=0), means.shape)
    descriptor_var = float(chi_square_rows(overall, means).mean())
    return centroids, means, spatial_var, descriptor_var


def cluster_probabilities(
    x: np.ndarray, descriptors: np.ndarray, labels: np.ndarray, statistics: ClusterStatistics,
    radius: float, levels: int = 3,
) -> tuple[sparse.csr_matrix, np.ndarray]:
    """Soft point-to-cluster assignment over the clusters near each point's own.

    Parameters
    ----------
    x : (N, 3) float array
    descriptors : (N, 33) float array
    labels : (N,) int array, hard cluster labels ``0..K-1``
    statistics : tuple
        :func:`cluster_statistics` of ``x``, ``descriptors`` and ``labels``.
    radius : float
        Neighbourhood radius that defines cluster adjacency (:func:`cluster_adjacency`).
    levels : int
        Adjacency steps (the authors' ``nlevels = 3``).

    Returns
    -------
    probabilities : (N, K) sparse matrix, rows summing to 1
    cluster_weights : (K,) float64, summing to 1
    """
    n, k = len(x), int(labels.max()) + 1
    centroids, means, spatial_var, descriptor_var = statistics
    adjacency = cluster_adjacency(x, labels, radius)
    reach_indptr, reach_indices = clusters_within(adjacency, levels)
    # every point against every cluster reachable from its own (point-major), rows in threads
    labels = labels.astype(np.int64)
    sizes = np.diff(reach_indptr)[labels]
    total = int(sizes.sum())
    # 32-bit CSR while it fits (the weights are the only other array of that length)
    index = np.int32 if max(total, k) < 2**31 - 1 else np.int64
    indptr = np.zeros(n + 1, dtype=index)
    np.cumsum(sizes, out=indptr[1:])
    cluster = np.empty(total, dtype=index)
    weight = np.empty(total)
    x = np.ascontiguousarray(x, dtype=np.float64)
    descriptors = np.ascontiguousarray(descriptors, dtype=np.float64)
    # each cluster's reachable clusters' centroids and means, one bin after the other
    reach_centroids = _runs_by_column(centroids, reach_indptr, reach_indices)
    reach_means = _runs_by_column(means, reach_indptr, reach_indices)
    longest = int(np.diff(reach_indptr).max(initial=0))
    over_row_blocks(n, lambda start, stop: _assignment_exponents(
        x, descriptors, labels, reach_indptr, reach_indices, reach_centroids, reach_means,
        max(spatial_var, 1e-300), max(descriptor_var, 1e-300), indptr, cluster, weight,
        longest, start, stop))
    np.exp(weight, out=weight)
    weight[np.repeat(sizes <= 1, sizes)] = 1.0
    # columns, then rows, normalised in place: the values and sums of the sparse products
    # ``W @ diag(1 / column)`` and ``diag(1 / row) @ (...)`` to the last bit (see _row_sums)
    column = np.bincount(cluster, weights=weight, minlength=k)
    cluster_weights = column / column.sum()
    inverse_column = np.where(column > 0, 1.0 / np.maximum(column, 1e-300), 0.0)
    over_row_blocks(n, lambda start, stop: _normalise_rows(
        weight, cluster, indptr, inverse_column, int(sizes.max(initial=0)), start, stop))
    return sparse.csr_matrix((weight, cluster, indptr), shape=(n, k)), cluster_weights


@numba.njit(cache=True, nogil=True)
def _normalise_rows(weight, cluster, indptr, inverse_column, largest, start, stop
                    ):  # pragma: no cover - compiled
    """Rows ``start..stop-1`` of ``weight`` (CSR) scaled by ``inverse_column``, then by one
    over their sum, in place.

    Bit for bit what scipy gives for ``diag(1 / row) @ (W @ diag(inverse_column))``: its
    product keeps the non-zero entries of a row in reverse order, and its row sum is
    ``np.add.reduceat`` over them (the first entry plus numpy's pairwise sum of the rest);
    the second product restores the order. Each entry is one product.
    """
    kept = np.empty(max(largest, 1))
    for i in range(start, stop):
        count = 0
        for m in range(indptr[i + 1] - 1, indptr[i] - 1, -1):
            weight[m] = weight[m] * inverse_column[cluster[m]]
            if weight[m] != 0.0:
                kept[count] = weight[m]
                count += 1
        total = 0.0
        if count > 0:
            total = kept[0] + _pairwise_sum(kept, 1, count - 1)
        scale = 1.0 / max(total, 1e-300)
        for m in range(indptr[i], indptr[i + 1]):
            weight[m] = scale * weight[m]


@numba.njit(cache=True, nogil=True)
def _pairwise_sum(values, first, n):  # pragma: no cover - compiled
    """numpy's pairwise summation of ``values[first:first + n]`` (its ``pairwise_sum``: 8
    accumulators up to 128 values, beyond that the sum of the two halves, the first half a
    multiple of 8 long). The halving runs on an explicit stack: numba cannot cache recursion."""
    if n <= 128:
        return _block_sum(values, first, n)
    firsts = np.empty(64, np.int64)
    sizes = np.empty(64, np.int64)
    left_done = np.zeros(64, np.bool_)
    left = np.empty(64)
    depth = 0
    firsts[0], sizes[0] = first, n
    while True:
        if sizes[depth] > 128:  # descend into the first half
            half = sizes[depth] // 2
            half -= half % 8
            left_done[depth] = False
            firsts[depth + 1], sizes[depth + 1] = firsts[depth], half
            depth += 1
            continue
        value = _block_sum(values, firsts[depth], sizes[depth])
        while True:  # hand the value up: a first half waits for its second
            depth -= 1
            if depth < 0:
                return value
            if not left_done[depth]:
                left_done[depth] = True
                left[depth] = value
                half = sizes[depth] // 2
                half -= half % 8
                firsts[depth + 1], sizes[depth + 1] = firsts[depth] + half, sizes[depth] - half
                depth += 1
                break
            value = left[depth] + value


@numba.njit(cache=True, nogil=True)
def _block_sum(values, first, n):  # pragma: no cover - compiled
    """numpy's ``pairwise_sum`` of at most 128 values."""
    if n < 8:
        total = 0.0
        for i in range(first, first + n):
            total += values[i]
        return total
    r = values[first:first + 8].copy()
    i = 8
    while i < n - n % 8:
        for j in range(8):
            r[j] += values[first + i + j]
        i += 8
    total = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    while i < n:
        total += values[first + i]
        i += 1
    return total


def clusters_within(adjacency: sparse.csr_matrix, levels: int) -> tuple[np.ndarray, np.ndarray]:
    """The clusters at most ``levels`` adjacency steps from each cluster (itself included).

    Parameters
    ----------
    adjacency : (K, K) sparse matrix, non-zero where two clusters are adjacent
    levels : int

    Returns
    -------
    indptr : (K + 1,) int64 array
    indices : int64 array
        Row ``j`` (``indices[indptr[j]:indptr[j + 1]]``) lists the clusters
        reachable from ``j``, in increasing order.
    """
    adjacency = sparse.csr_matrix(adjacency)
    adjacency.eliminate_zeros()
    k = adjacency.shape[0]
    neighbours_indptr = adjacency.indptr.astype(np.int64)
    neighbours = adjacency.indices.astype(np.int64)
    indptr = np.zeros(k + 1, dtype=np.int64)
    _breadth_first(neighbours_indptr, neighbours, int(levels), indptr, np.empty(0, np.int64))
    np.cumsum(indptr, out=indptr)
    indices = np.empty(indptr[-1], dtype=np.int64)
    _breadth_first(neighbours_indptr, neighbours, int(levels), indptr, indices)
    return indptr, indices


@numba.njit(cache=True, nogil=True)
def _breadth_first(neighbours_indptr, neighbours, levels, indptr, indices
                   ):  # pragma: no cover - compiled
    """Count into ``indptr[j + 1]`` (``indices`` empty), or write sorted into ``indices``, the
    nodes within ``levels`` steps of every node ``j``."""
    k = neighbours_indptr.shape[0] - 1
    stamp = np.full(k, -1, np.int64)
    queue = np.empty(k, np.int64)
    for j in range(k):
        stamp[j] = j
        queue[0] = j
        head, tail = 0, 1
        for _ in range(levels):
            end = tail
            while head < end:
                a = queue[head]
                head += 1
                for m in range(neighbours_indptr[a], neighbours_indptr[a + 1]):
                    b = neighbours[m]
                    if stamp[b] != j:
                        stamp[b] = j
                        queue[tail] = b
                        tail += 1
        if indices.shape[0] == 0:
            indptr[j + 1] = tail
        else:
            found = np.sort(queue[:tail])
            indices[indptr[j]:indptr[j] + tail] = found


@numba.njit(cache=True, nogil=True)
def _runs_by_column(values, reach_indptr, reach_indices):  # pragma: no cover - compiled
    """``values[reach_indices[a:b]].T`` of every run ``a:b`` of ``reach_indptr``, flattened
    one after the other: run ``j``'s column ``c`` starts at ``D * a + c * (b - a)``."""
    out = np.empty(values.shape[1] * reach_indices.shape[0])
    for j in range(reach_indptr.shape[0] - 1):
        first, count = reach_indptr[j], reach_indptr[j + 1] - reach_indptr[j]
        run = out[values.shape[1] * first:values.shape[1] * (first + count)]
        for c in range(values.shape[1]):
            for m in range(count):
                run[c * count + m] = values[reach_indices[first + m], c]
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _assignment_exponents(x, descriptors, labels, reach_indptr, reach_indices, reach_centroids,
                          reach_means, spatial_var, descriptor_var, indptr, cluster, exponent,
                          longest, start, stop):  # pragma: no cover - compiled
    """``-|x_i - c_k|^2 / (2 s) - 5 chi2(h_i, m_k) / (2 f)`` for the points ``start..stop-1``
    and every cluster ``k`` reachable from their own, into their CSR slots (``indptr``;
    clusters in ``reach`` order).

    ``reach_centroids`` and ``reach_means`` are the centroids and means of the reachable
    clusters by :func:`_runs_by_column`: a bin is taken for all of a point's clusters at
    once (vector lanes), each chi-square still summed in bin order. A bin of zero sum adds
    0, as the chi-square skips it: the descriptors are non-negative (FPFH percentages), so
    both sides are 0 there.
    """
    spatial = np.empty(max(longest, 1))
    chi2 = np.empty(max(longest, 1))
    dims = descriptors.shape[1]
    for i in range(start, stop):
        g = labels[i]
        first = reach_indptr[g]
        count = reach_indptr[g + 1] - first
        run = reach_centroids[3 * first:3 * (first + count)]
        for m in range(count):
            d = x[i, 0] - run[m]
            spatial[m] = d * d
            chi2[m] = 0.0
        for a in range(1, 3):
            column = run[a * count:(a + 1) * count]
            for m in range(count):
                d = x[i, a] - column[m]
                spatial[m] += d * d
        run = reach_means[dims * first:dims * (first + count)]
        for b in range(dims):
            h = descriptors[i, b]
            column = run[b * count:(b + 1) * count]
            for m in range(count):
                t = h + column[m]
                d = h - column[m]
                chi2[m] += d * d / (t if t > 0.0 else 1.0)
        slot = indptr[i]
        out_cluster = cluster[slot:slot + count]
        out_exponent = exponent[slot:slot + count]
        clusters = reach_indices[first:first + count]
        for m in range(count):
            out_cluster[m] = clusters[m]
            out_exponent[m] = -0.5 * spatial[m] / spatial_var - 2.5 * chi2[m] / descriptor_var


def cluster_adjacency(x: np.ndarray, labels: np.ndarray, radius: float) -> sparse.csr_matrix:
    """(K, K) 0/1 matrix of the clusters met within ``radius`` of each other's points.

    Clusters ``a`` and ``b`` are adjacent when a point of ``a`` and a point
    of ``b`` are at most ``radius`` apart (``|p - q|^2 <= radius^2``, as
    ``cKDTree.query_pairs`` tests it); the diagonal holds every cluster with
    a point within ``radius`` of another of its points. Found on a grid, each
    point's ball at a time, so no list of point pairs is ever held.

    Parameters
    ----------
    x : (N, 3) float array
    labels : (N,) int array of clusters ``0..K-1``
    radius : float, point units (> 0)
    """
    k = int(labels.max()) + 1
    grid = build_grid(x, radius)
    labels = np.ascontiguousarray(labels, dtype=np.int64)
    arrays = tuple(read_only(a) for a in (grid.points, grid.order, grid.keys, grid.table,
                                          grid.origin, grid.dims))
    parts = over_row_blocks(len(x), lambda start, stop: _met_clusters(
        *arrays, grid.cell, read_only(labels), float(radius), k, start, stop))
    pairs = np.unique(np.concatenate(parts))
    return sparse.csr_matrix((np.ones(len(pairs)), (pairs // k, pairs % k)), shape=(k, k))


@numba.njit(cache=True, nogil=True)
def _met_clusters(grid_points, order, keys, table, origin, dims, cell, labels, radius, k, start,
                  stop):  # pragma: no cover - compiled
    """``a * k + b`` for the clusters ``b`` met in the ball of each point of cluster ``a`` among
    the grid's points ``start..stop-1`` (each point's distinct clusters once, self excluded)."""
    lo = np.empty(3, np.int64)
    hi = np.empty(3, np.int64)
    seen = np.full(k, -1, np.int64)
    out = np.empty(max(16, 2 * (stop - start)), np.int64)
    count = 0
    r2 = radius * radius
    runs = np.empty((64, 2), np.int64)
    for p in range(start, stop):
        i = order[p]
        query = grid_points[p]
        n_runs, runs = runs_in_reach(query, radius, keys, table, origin, dims, cell, lo, hi,
                                      runs)
        for run in range(n_runs):
            for q in range(runs[run, 0], runs[run, 1]):
                if q == p:
                    continue
                d2 = squared_distance(grid_points, q, query[0], query[1], query[2])
                b = labels[order[q]]
                if d2 <= r2 and seen[b] != p:
                    seen[b] = p
                    if count == out.shape[0]:
                        out = np.concatenate((out, np.empty(out.shape[0], np.int64)))
                    out[count] = labels[i] * k + b
                    count += 1
    return out[:count]
