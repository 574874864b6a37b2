"""Supervoxel clustering on position + FPFH, after Tasse et al.'s ``EnhancedSupervoxelClustering``.

The clustering CS (Tasse et al. ICCV 2015) starts from, reimplemented from
the authors' public code (``ftasse/ClusterBasedSaliency``):

1. points are binned in a voxel grid of side ``voxel_size``; a voxel carries
   the mean position and mean FPFH of its points;
2. seeds: a coarser grid whose cell side is twice the median distance from
   a voxel to its ``n_voxels // n_clusters``-th nearest voxel; each voxel
   starts in the cell holding its centroid;
3. local k-means (at most 30 passes): each cluster looks at the voxels within
   ``2 sqrt(max spatial distance)`` of its centre and takes those for which
   ``|x - c|^2 / s + fpfh_importance * chi2(h, m) / f`` is below the best
   distance the voxel has seen so far; ``s`` and ``f`` are the largest
   spatial and descriptor distances of voxels to their own cluster in the
   previous pass;
4. connectivity: a voxel with fewer than 3 of its 9 nearest voxels in its own
   cluster moves to the nearest differing cluster.

The authors' passes update labels in place in cluster order (and in
parallel); here each pass is evaluated from the labels at its start, which
differs only in ties and in the order of relabelling.

The k-means pass runs over blocks of voxels in threads; each block tests
only the clusters whose window reaches its bounding box, and sums a
candidate's chi-square only while it can still win, with the labels of the
full evaluation bit for bit.
"""

from __future__ import annotations

import numba
import numpy as np
from scipy.spatial import cKDTree

from saliency.geometry import chi_square_rows, kernel_threads, over_row_blocks, read_only

MAX_PASSES = 30
"""K-means passes (the authors' ``max_iters``)."""


def group_means(
    labels: np.ndarray, values: np.ndarray, n_groups: int
) -> tuple[np.ndarray, np.ndarray]:
    """Mean of ``values`` per label, and the counts (shared with CS's clusters).

    Parameters
    ----------
    labels : (M,) int array, ``0 .. n_groups - 1``; rows labelled < 0 are ignored
    values : (M, D) float array
    n_groups : int

    Returns
    -------
    means : (n_groups, D) float64 array (0 for an empty group)
    counts : (n_groups,) float64 array
    """
    sums, counts = _group_sums(read_only(np.asarray(labels, dtype=np.int64)),
                               read_only(np.ascontiguousarray(values, dtype=np.float64)), n_groups)
    return sums / np.maximum(counts, 1)[:, None], counts


@numba.njit(cache=True, nogil=True)
def _group_sums(labels, values, n_groups):  # pragma: no cover - compiled
    """Sums and counts per label, added in row order (as ``np.add.at`` adds them)."""
    sums = np.zeros((n_groups, values.shape[1]))
    counts = np.zeros(n_groups)
    for i in range(labels.shape[0]):
        g = labels[i]
        if g < 0:
            continue
        counts[g] += 1.0
        for c in range(values.shape[1]):
            sums[g, c] += values[i, c]
    return sums, counts


def _grid_cells(points: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Integer grid cell of every point and the inverse map to unique occupied cells."""
    keys = np.floor(points / cell).astype(np.int64)
    low = keys.min(axis=0)
    # one integer per cell, increasing with the cell's (x, y, z) in lexicographic order
    linear = np.ravel_multi_index((keys - low).T, keys.max(axis=0) - low + 1)
    unique, inverse = np.unique(linear, return_inverse=True)
    return np.column_stack(np.unravel_index(unique, keys.max(axis=0) - low + 1)) + low, inverse


def supervoxel_clusters(
    points: np.ndarray,
    descriptors: np.ndarray,
    n_clusters: int,
    voxel_size: float,
    search_radius: float,
    fpfh_importance: float = 2.0,
) -> np.ndarray:
    """Cluster label of every point.

    Parameters
    ----------
    points : (N, 3) float array
    descriptors : (N, 33) float array, FPFH
    n_clusters : int
        Desired number of clusters (the result has roughly this many).
    voxel_size : float
        Side of the voxel grid, in point units (the authors use the
        neighbourhood radius).
    search_radius : float
        Radius used to attach unlabelled voxels to a nearby cluster.
    fpfh_importance : float
        Weight of the descriptor term against the spatial term.

    Returns
    -------
    (N,) int64 array of labels ``0..K-1``, every label used.
    """
    _, point_voxel = _grid_cells(points, voxel_size)
    n_voxels = int(point_voxel.max()) + 1
    # each column is summed on its own: no (N, 36) copy of the points and descriptors
    centroids, _ = group_means(point_voxel, points, n_voxels)
    histograms, _ = group_means(point_voxel, descriptors, n_voxels)
    tree = cKDTree(centroids)

    labels = _seed_labels(points, centroids, tree, n_clusters, search_radius)
    n_seeds = int(labels.max()) + 1
    labels = _local_kmeans(centroids, histograms, labels, n_seeds, fpfh_importance)
    labels = _enforce_connectivity(centroids, tree, labels)

    # drop empty clusters, and give voxels left without a cluster their nearest labelled voxel's
    labelled = np.flatnonzero(labels >= 0)
    if len(labelled) < n_voxels:
        _, nearest = cKDTree(centroids[labelled]).query(centroids[labels < 0])
        labels[labels < 0] = labels[labelled[nearest]]
    _, labels = np.unique(labels, return_inverse=True)
    return labels.ravel()[point_voxel].astype(np.int64)


def _seed_labels(
    points: np.ndarray, centroids: np.ndarray, tree: cKDTree, n_clusters: int, search_radius: float
) -> np.ndarray:
    """Initial cluster of every voxel: the seed-grid cell holding its centroid."""
    n_voxels = len(centroids)
    if n_voxels > 2 * n_clusters:
        per_seed = n_voxels // n_clusters
        sample = centroids[:: max(1, n_voxels // 100)]
        distances, _ = tree.query(sample, k=per_seed)
        distances = np.sort(distances[:, -1] ** 2)
        seed_size = 2.0 * np.sqrt(distances[len(distances) // 2])
    else:
        distances, _ = tree.query(centroids, k=min(9, n_voxels))
        seed_size = float(np.sqrt((distances[:, 1:] ** 2).mean()))
    labels = _occupied_cell_index(points, centroids, seed_size)
    missing = np.flatnonzero(labels < 0)
    if len(missing):
        neighbours = tree.query_ball_point(centroids[missing], search_radius, return_sorted=True)
        for voxel, candidates in zip(missing, neighbours, strict=True):
            found = [c for c in candidates if labels[c] >= 0]
            if found:
                labels[voxel] = labels[found[0]]
    return labels


def _occupied_cell_index(points: np.ndarray, queries: np.ndarray, cell: float) -> np.ndarray:
    """Index, among the grid cells occupied by ``points``, of the cell of each query (-1: empty).

    Cells are numbered in the lexicographic order of their integer coordinates
    (the order of :func:`_grid_cells`).
    """
    point_cells = np.floor(points / cell).astype(np.int64)
    query_cells = np.floor(queries / cell).astype(np.int64)
    low = np.minimum(point_cells.min(axis=0), query_cells.min(axis=0))
    shape = np.maximum(point_cells.max(axis=0), query_cells.max(axis=0)) - low + 1
    occupied = np.unique(np.ravel_multi_index((point_cells - low).T, shape))
    keys = np.ravel_multi_index((query_cells - low).T, shape)
    position = np.minimum(np.searchsorted(occupied, keys), len(occupied) - 1)
    return np.where(occupied[position] == keys, position, -1).astype(np.int64)


def _local_kmeans(
    centroids: np.ndarray,
    histograms: np.ndarray,
    labels: np.ndarray,
    n_clusters: int,
    fpfh_importance: float,
) -> np.ndarray:
    """The authors' ``runKmeans``: windowed assignment, normalisers from the previous pass."""
    labels = labels.copy()
    features = np.hstack([centroids, histograms])
    centroids, histograms = np.ascontiguousarray(centroids), np.ascontiguousarray(histograms)
    means, counts = group_means(labels, features, n_clusters)
    own = labels >= 0
    spatial_scale = float(((centroids[own] - means[labels[own], :3]) ** 2).sum(axis=1).max())
    fpfh_scale = float(chi_square_rows(histograms[own], means[labels[own], 3:]).max())
    step = 2.0 * np.sqrt(spatial_scale)
    best = np.full(len(centroids), np.inf)
    previous_error = 0.0
    for _ in range(MAX_PASSES):
        found_own, next_spatial, next_fpfh = _assignment_pass(
            centroids, histograms, means, counts, labels, best, step * step,
            max(spatial_scale, 1e-300), max(fpfh_scale, 1e-300), float(fpfh_importance))
        if found_own:
            spatial_scale, fpfh_scale = next_spatial, next_fpfh
        old = means[:, :3].copy()
        means, counts = group_means(labels, features, n_clusters)
        error = float(np.abs(old - means[:, :3]).sum())
        if error < 1e-4 or abs(error - previous_error) < np.finfo(np.float32).tiny:
            break
        previous_error = error
    return labels


def _assignment_pass(
    centroids: np.ndarray, histograms: np.ndarray, means: np.ndarray, counts: np.ndarray,
    labels: np.ndarray, best: np.ndarray, window_squared: float, spatial_scale: float,
    fpfh_scale: float, fpfh_importance: float,
) -> tuple[bool, float, float]:
    """One k-means pass: every voxel against the clusters whose window holds it, labels in place.

    Each non-empty cluster looks at the voxels within ``sqrt(window_squared)``
    of its centre; every voxel takes the candidate of least distance
    ``spatial / spatial_scale + fpfh_importance * chi2 / fpfh_scale`` (the
    lowest label on ties) if that beats ``best``. Blocks of voxels run in
    threads (each voxel on its own: the same result for any thread count).

    Returns
    -------
    found_own : bool
        Whether any voxel was in the window of its own cluster.
    next_spatial, next_fpfh : float
        Largest spatial and chi-square distances of those voxels to their own cluster.
    """
    live = np.flatnonzero(counts > 0)
    # the non-empty clusters' centres, one contiguous array per axis: the window test vectorises
    centres = [np.ascontiguousarray(means[live, axis]) for axis in range(3)]
    parts = over_row_blocks(len(centroids), lambda start, stop: _assign_voxels(
        centroids, histograms, means, labels, best, live, *centres, window_squared,
        spatial_scale, fpfh_scale, fpfh_importance, start, stop))
    own = [part for part in parts if part[0]]
    if not own:
        return False, 0.0, 0.0
    return True, max(part[1] for part in own), max(part[2] for part in own)


VOXEL_BLOCK = 16
"""Consecutive voxels (neighbours in the grid's cell order) that share one list of the
clusters whose window may hold them, in :func:`_assign_voxels`."""


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _assign_voxels(centroids, histograms, means, labels, best, live, centre_x, centre_y,
                   centre_z, window_squared, spatial_scale, fpfh_scale, fpfh_importance, start,
                   stop):  # pragma: no cover - compiled
    """Voxels ``start..stop-1`` of :func:`_assignment_pass`; ``live`` the non-empty clusters
    (increasing), ``centre_*`` their centres.

    A voxel looks only at the clusters of its block (:data:`VOXEL_BLOCK`) whose centre is
    within the window of the block's bounding box (:func:`_clusters_near_box`: the others
    are outside the window of every voxel of the block), in label order. A candidate whose
    spatial term alone reaches ``best[v]`` or the own cluster's distance cannot win and is
    passed over on a test of its squared distance, widened by 1e-9 against round-off. A
    candidate's chi-square is summed only while it can still win: the
    distance grows with every term, so a candidate stops once its partial
    distance reaches the best one so far (or ``best[v]``, which it must beat,
    or, for a lower label, exceeds the voxel's own cluster's). The labels and
    the scales are those of the full evaluation, bit for bit.
    """
    found_own = False
    next_spatial = 0.0
    next_fpfh = 0.0
    near = np.empty(live.shape[0], np.int64)
    near_x = np.empty(live.shape[0])
    near_y = np.empty(live.shape[0])
    near_z = np.empty(live.shape[0])
    spatial = np.empty(live.shape[0])
    for block in range(start, stop, VOXEL_BLOCK):
        block_stop = min(block + VOXEL_BLOCK, stop)
        count = _clusters_near_box(centroids, block, block_stop, centre_x, centre_y, centre_z,
                                   window_squared, near)
        for j in range(count):
            near_x[j] = centre_x[near[j]]
            near_y[j] = centre_y[near[j]]
            near_z[j] = centre_z[near[j]]
        for v in range(block, block_stop):
            x0, x1, x2 = centroids[v, 0], centroids[v, 1], centroids[v, 2]
            for j in range(count):
                d0 = x0 - near_x[j]
                d1 = x1 - near_y[j]
                d2 = x2 - near_z[j]
                spatial[j] = d0 * d0 + d1 * d1 + d2 * d2
            own = labels[v]
            own_distance = np.inf
            in_own_window = False
            own_slot = np.searchsorted(live, own) if own >= 0 else live.shape[0]
            own_near = np.searchsorted(near[:count], own_slot)
            if (own_slot < live.shape[0] and live[own_slot] == own and own_near < count
                    and near[own_near] == own_slot and spatial[own_near] <= window_squared):
                chi2 = _chi2_below(histograms, means, v, own, spatial[own_near], np.inf,
                                   spatial_scale, fpfh_scale, fpfh_importance)
                own_distance = (spatial[own_near] / spatial_scale
                                + fpfh_importance * chi2 / fpfh_scale)
                in_own_window = True
                if not found_own or spatial[own_near] > next_spatial:
                    next_spatial = spatial[own_near]
                if not found_own or chi2 > next_fpfh:
                    next_fpfh = chi2
                found_own = True
            bound = best[v]
            if in_own_window:
                bound = min(bound, np.nextafter(own_distance, np.inf))
            limit = bound * spatial_scale * (1.0 + 1e-9)
            if not limit >= 1e-290:  # underflow (or nan): no shortcut
                limit = np.inf
            limit = min(limit, window_squared)
            candidate = -1
            candidate_distance = np.inf
            for j in range(count):
                if not spatial[j] <= limit and j != own_near:
                    continue
                if not spatial[j] <= window_squared:
                    continue
                c = live[near[j]]
                if c == own:
                    if own_distance < candidate_distance:
                        candidate_distance = own_distance
                        candidate = c
                    continue
                # a lower label than the own cluster's wins a tie with it, a higher one after
                bound = min(candidate_distance, best[v])
                if c < own and in_own_window:
                    bound = min(bound, np.nextafter(own_distance, np.inf))
                chi2 = _chi2_below(histograms, means, v, c, spatial[j], bound, spatial_scale,
                                   fpfh_scale, fpfh_importance)
                distance = spatial[j] / spatial_scale + fpfh_importance * chi2 / fpfh_scale
                if distance < candidate_distance and distance < bound:
                    candidate_distance = distance
                    candidate = c
            if candidate >= 0 and candidate_distance < best[v]:
                labels[v] = candidate
                best[v] = candidate_distance
    return found_own, next_spatial, next_fpfh


@numba.njit(cache=True, nogil=True, inline="always")
def _clusters_near_box(centroids, start, stop, centre_x, centre_y, centre_z, window_squared,
                       near):  # pragma: no cover - compiled
    """Write into ``near`` (increasing) the slots of the centres whose squared distance to the
    bounding box of ``centroids[start:stop]`` is at most ``window_squared``; return their
    number. The squared distance of any voxel of the box to a centre is at least the box's,
    in floating point too (each rounded step is monotone): the others are in no window."""
    low = np.empty(3)
    high = np.empty(3)
    for a in range(3):
        low[a] = centroids[start, a]
        high[a] = centroids[start, a]
    for v in range(start + 1, stop):
        for a in range(3):
            low[a] = min(low[a], centroids[v, a])
            high[a] = max(high[a], centroids[v, a])
    count = 0
    for m in range(centre_x.shape[0]):
        g0 = _gap(low[0], high[0], centre_x[m])
        g1 = _gap(low[1], high[1], centre_y[m])
        g2 = _gap(low[2], high[2], centre_z[m])
        near[count] = m
        count += g0 * g0 + g1 * g1 + g2 * g2 <= window_squared
    return count


@numba.njit(cache=True, nogil=True, inline="always")
def _gap(low, high, centre):  # pragma: no cover - compiled
    """``x - centre`` of the ``x`` in ``[low, high]`` nearest ``centre`` (0 inside)."""
    if centre < low:
        return low - centre
    if centre > high:
        return high - centre
    return 0.0


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _chi2_below(histograms, means, v, c, spatial, bound, spatial_scale, fpfh_scale,
                fpfh_importance):  # pragma: no cover - compiled
    """Chi-square of voxel ``v`` to cluster ``c``, summed in bin order; the partial sum as
    soon as the distance ``spatial / s + w chi2 / f`` reaches ``bound`` (every term is >= 0,
    so the partial distance never exceeds the full one).

    The distance is evaluated, exactly as the caller does, only once the partial sum passes
    a slightly lower estimate of the chi-square at ``bound``: the estimate decides when to
    look, never the result.
    """
    base = spatial / spatial_scale
    if not base < bound:
        return 0.0
    look = np.inf
    if fpfh_importance > 0 and bound < np.inf:
        look = (bound - base) * fpfh_scale / fpfh_importance * (1.0 - 1e-9)
    chi2 = 0.0
    for k in range(histograms.shape[1]):
        s = histograms[v, k] + means[c, 3 + k]
        if s > 0.0:
            d = histograms[v, k] - means[c, 3 + k]
            chi2 += d * d / s
            if chi2 > look:
                if not base + fpfh_importance * chi2 / fpfh_scale < bound:
                    return chi2
                look = np.inf
    return chi2


def _enforce_connectivity(centroids: np.ndarray, tree: cKDTree, labels: np.ndarray) -> np.ndarray:
    """Move voxels with fewer than 3 of their 9 nearest voxels in their own cluster."""
    k = min(9, len(centroids))
    _, neighbours = tree.query(centroids, k=k, workers=kernel_threads())
    neighbour_labels = labels[neighbours]
    similar = (neighbour_labels == labels[:, None]).sum(axis=1)
    move = (labels >= 0) & (similar < k // 3)
    differs = neighbour_labels != labels[:, None]
    has_other = differs.any(axis=1)
    first_other = neighbour_labels[np.arange(len(labels)), differs.argmax(axis=1)]
    move &= has_other
    result = labels.copy()
    result[move] = first_other[move]
    return result
