"""Neighbour search on a uniform grid (numba), producing CSR lists directly.

SciPy's ``cKDTree.query_ball_point`` returns one Python list per query, which
costs more than the search itself at 10^5–10^6 points with ~100 neighbours
each. Here points are sorted by the linear key of their cubic cell (side
``cell``). For a fixed ``(x, y)`` column of cells the keys along ``z`` are
consecutive, so the points of any run of cells in a column are one
contiguous slice: a query scans one slice per column its ball overlaps. The
slice bounds come from a dense table over all cells when the grid is small
(at most 16 cells per point, or 2^23 cells), otherwise from a binary search in the sorted
keys, so the memory stays O(N) however small the cells are. Ball members are
written straight into a CSR ``indices`` array (two passes: count, then fill;
one when the sizes are known), blocks of queries in threads.
:func:`floored_balls` finds the k-th neighbour and the ball of radius
``max(r, d_k)`` together, in one scan whose gathered distances serve both.

``_runs_in_reach`` is the one visit of the grid cells within reach of a
query, as runs of points in the cells' order; the ball scans here, the FPFH
density totals (:mod:`saliency.geometry._fpfh`), CS's cluster adjacency and
Wu's local contrast all scan through it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from saliency.geometry._points import column_extremes
from saliency.geometry._row_blocks import over_row_blocks, read_only

# a dense cell table is used while it has at most this many entries per point
# (or fewer than _DENSE_CELLS_ANYWAY entries, 64 MB)
_DENSE_CELLS_PER_POINT = 16
_DENSE_CELLS_ANYWAY = 2**23


@dataclass(frozen=True)
class PointGrid:
    """Points sorted by cubic cell.

    Attributes
    ----------
    points : (N, 3) float64 array
        The points in cell order (``points[k]`` is input point ``order[k]``).
    order : (N,) int64 array
        Input index of each point in cell order.
    keys : (N,) int64 array
        Sorted linear cell key of every point, ``(cx · ny + cy) · nz + cz``.
    table : (C + 1,) int64 array
        ``table[key]`` = first point with a cell key >= ``key``, over all
        ``C = nx · ny · nz`` cells; empty when the grid is too large.
    origin : (3,) float64 array
        Lower corner of cell (0, 0, 0).
    dims : (3,) int64 array
        Number of cells along each axis (``nx, ny, nz``).
    cell : float
        Cell side, in point units.
    """

    points: np.ndarray
    order: np.ndarray
    keys: np.ndarray
    table: np.ndarray
    origin: np.ndarray
    dims: np.ndarray
    cell: float


def build_grid(points: np.ndarray, cell: float) -> PointGrid:
    """Sort ``points`` (N, 3) into cubic cells of side ``cell`` (> 0, point units).

    Raises
    ------
    ValueError
        ``cell`` not positive, or so small relative to the extent of the
        cloud that cell keys would overflow 63 bits.
    """
    if not (np.isfinite(cell) and cell > 0):
        raise ValueError(f"cell: expected a positive cell size, got {cell}")
    origin, highest = column_extremes(points)
    extent = highest - origin
    if np.prod(np.floor(extent / cell) + 1.0) > 2.0**62:
        raise ValueError(f"cell: {cell} is too small for a cloud of extent {extent}")
    coords = np.floor((points - origin) / cell).astype(np.int64)
    dims = column_extremes(coords)[1] + 1
    keys = (coords[:, 0] * dims[1] + coords[:, 1]) * dims[2] + coords[:, 2]
    order = np.argsort(keys, kind="stable")
    sorted_keys = keys[order]
    n_cells = int(np.prod(dims))
    if n_cells <= max(_DENSE_CELLS_PER_POINT * len(points), _DENSE_CELLS_ANYWAY):
        table = np.zeros(n_cells + 1, dtype=np.int64)
        np.cumsum(np.bincount(sorted_keys, minlength=n_cells), out=table[1:])
    else:
        table = np.empty(0, dtype=np.int64)
    return PointGrid(
        points=np.ascontiguousarray(points[order]),
        order=order.astype(np.int64),
        keys=sorted_keys.astype(np.int64),
        table=table.astype(np.int64),
        origin=origin.astype(np.float64),
        dims=dims.astype(np.int64),
        cell=float(cell),
    )


def in_cell_order(grid: PointGrid) -> PointGrid:
    """The same grid over its points renumbered in cell order (``order`` = identity).

    Processing points in cell order keeps every neighbourhood's members close
    in memory; callers renumber with ``grid.order`` and map results back.
    """
    return PointGrid(
        points=grid.points, order=np.arange(len(grid.order), dtype=np.int64), keys=grid.keys,
        table=grid.table, origin=grid.origin, dims=grid.dims, cell=grid.cell,
    )


@numba.njit(cache=True, nogil=True)
def _first_point(keys, table, key):  # pragma: no cover - compiled
    """Index of the first point whose cell key is >= ``key``."""
    if table.shape[0] > 0:
        return table[key]
    return np.searchsorted(keys, key)


@numba.njit(cache=True, nogil=True)
def _cell_bounds(query, reach, origin, dims, cell, lo, hi):  # pragma: no cover - compiled
    """Cells overlapped by the cube of half-side ``reach`` around ``query``, clipped.

    A cube beside the grid gives ``lo > hi`` on that axis, clipped to
    ``lo <= dims`` and ``hi >= -1``: an empty range whose cell keys stay
    inside the cell table.
    """
    for a in range(3):
        low = max(np.int64(np.floor((query[a] - reach - origin[a]) / cell)), 0)
        high = min(np.int64(np.floor((query[a] + reach - origin[a]) / cell)), dims[a] - 1)
        lo[a] = min(low, dims[a])
        hi[a] = max(high, -1)


@numba.njit(cache=True, nogil=True, inline="always")
def runs_in_reach(query, reach, keys, table, origin, dims, cell, lo, hi,
                   runs):  # pragma: no cover - compiled
    """The grid points in the cells that the cube of half-side ``reach`` around ``query``
    overlaps, as ``(n_runs, runs)``: the points ``runs[j, 0]..runs[j, 1] - 1``, ``j < n_runs``.

    One run per ``(x, y)`` column of cells that holds points in reach, ``x``
    by ``x`` then ``y`` by ``y``, each in cell order: visited run by run,
    they are the points, in the order, of a nest of loops over the cells.
    The ball scans (here, FPFH's density totals, CS's cluster adjacency,
    Wu's local contrast) visit their cells through this helper::

        n_runs, runs = runs_in_reach(query, reach, keys, table, origin, dims, cell, lo, hi, runs)
        for run in range(n_runs):
            for k in range(runs[run, 0], runs[run, 1]):
                ...

    ``runs`` is a (M, 2) int64 work array, reused from query to query and
    replaced by a larger one (at least doubled) when the query's columns do
    not fit (one row per column in reach, 16 bytes, as many as the nest
    would visit); ``lo``, ``hi`` get the bounds of :func:`_cell_bounds`.
    Listing the runs first costs 5-20 % of a light scan's time against a
    nest written in the kernel (ball counting, mesh 336): the price of one
    copy of the visit.
    """
    _cell_bounds(query, reach, origin, dims, cell, lo, hi)
    columns = max(hi[0] - lo[0] + 1, 0) * max(hi[1] - lo[1] + 1, 0)
    if columns > runs.shape[0]:
        runs = np.empty((max(columns, 2 * runs.shape[0]), 2), np.int64)
    count = 0
    for cx in range(lo[0], hi[0] + 1):
        for cy in range(lo[1], hi[1] + 1):
            base = (cx * dims[1] + cy) * dims[2]
            first = _first_point(keys, table, base + lo[2])
            last = _first_point(keys, table, base + hi[2] + 1)
            runs[count, 0] = first
            runs[count, 1] = last
            # branch-free: an empty column's run is overwritten by the next
            count += first < last
    return count, runs


@numba.njit(cache=True, nogil=True, inline="always")
def squared_distance(grid_points, k, x, y, z):  # pragma: no cover - compiled
    """``|grid_points[k] - (x, y, z)|^2``, summed x, y, z (the order every scan uses)."""
    dx = grid_points[k, 0] - x
    dy = grid_points[k, 1] - y
    dz = grid_points[k, 2] - z
    return dx * dx + dy * dy + dz * dz


@numba.njit(cache=True, nogil=True)
def _ball_scan(grid_points, order, keys, table, origin, dims, cell, queries, radii,
               indptr, indices, fill):  # pragma: no cover - compiled
    """Count the members of every ball into ``indptr[q + 1]`` (``fill`` False), or write
    them at ``indices[indptr[q]:]`` (``fill`` True)."""
    lo = np.empty(3, np.int64)
    hi = np.empty(3, np.int64)
    runs = np.empty((64, 2), np.int64)
    for q in range(queries.shape[0]):
        r2 = radii[q] * radii[q]
        position = indptr[q]
        count = 0
        n_runs, runs = runs_in_reach(queries[q], radii[q], keys, table, origin, dims, cell, lo,
                                      hi, runs)
        for run in range(n_runs):
            for k in range(runs[run, 0], runs[run, 1]):
                if squared_distance(grid_points, k, queries[q, 0], queries[q, 1],
                                     queries[q, 2]) <= r2:
                    if fill:
                        indices[position] = order[k]
                        position += 1
                    else:
                        count += 1
        if not fill:
            indptr[q + 1] = count


def _prepare(queries: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    queries = np.ascontiguousarray(queries, dtype=np.float64)
    radii = np.ascontiguousarray(np.broadcast_to(radii, (len(queries),)), dtype=np.float64)
    return read_only(queries), read_only(radii)  # one compiled type of the kernel


def ball_counts(grid: PointGrid, queries: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Number of grid points within ``radii[q]`` of ``queries[q]`` (boundary included).

    Parameters
    ----------
    grid : PointGrid
    queries : (Q, 3) float array
    radii : (Q,) float array (or a scalar), point units

    Returns
    -------
    (Q,) int64 array
    """
    queries, radii = _prepare(queries, radii)
    counts = np.zeros(len(queries) + 1, dtype=np.int64)
    _ball_scan_in_blocks(grid, queries, radii, counts, np.empty(0, np.int64), False)
    return counts[1:]


def ball_members(
    grid: PointGrid, queries: np.ndarray, radii: np.ndarray, sizes: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the grid points within ``radii[q]`` of each query, as CSR.

    Parameters
    ----------
    grid : PointGrid
    queries : (Q, 3) float array
    radii : (Q,) float array (or a scalar), point units
    sizes : (Q,) int array, optional
        The ball sizes when already known (from an earlier call with the same
        queries): saves the counting pass.

    Returns
    -------
    indptr : (Q + 1,) int64 array
    indices : (nnz,) int64 array
        Input point indices; within one ball they follow the grid's cell order.
    """
    queries, radii = _prepare(queries, radii)
    indptr = np.zeros(len(queries) + 1, dtype=np.int64)
    if sizes is None:
        _ball_scan_in_blocks(grid, queries, radii, indptr, np.empty(0, np.int64), False)
    else:
        indptr[1:] = sizes
    np.cumsum(indptr, out=indptr)
    indices = np.empty(int(indptr[-1]), dtype=np.int64)
    _ball_scan_in_blocks(grid, queries, radii, indptr, indices, True)
    return indptr, indices


def _ball_scan_in_blocks(grid: PointGrid, queries: np.ndarray, radii: np.ndarray,
                         indptr: np.ndarray, indices: np.ndarray, fill: bool) -> None:
    """:func:`_ball_scan` over blocks of queries in threads (:func:`over_row_blocks`).

    Counts into ``indptr[1:]`` (``fill`` False), or writes the members at
    the offsets ``indptr`` (``fill`` True). A block of queries ``start..stop-1``
    counts into ``indptr[start + 1:stop + 1]`` or fills
    ``indices[indptr[start]:indptr[stop]]``: no two blocks write the same
    entry, and every ball is scanned as in one call over all queries, so the
    result does not depend on the number of threads.
    """
    arrays = tuple(read_only(a) for a in (grid.points, grid.order, grid.keys, grid.table,
                                          grid.origin, grid.dims))
    over_row_blocks(len(queries), lambda start, stop: _ball_scan(
        *arrays, grid.cell, queries[start:stop], radii[start:stop], indptr[start:stop + 1],
        indices, fill))


@numba.njit(cache=True, nogil=True)
def _heap_push(heap, size, value):  # pragma: no cover - compiled
    """Add ``value`` to the max-heap ``heap[:size]`` (its largest value at index 0)."""
    child = size
    while child > 0:
        parent = (child - 1) // 2
        if heap[parent] >= value:
            break
        heap[child] = heap[parent]
        child = parent
    heap[child] = value


@numba.njit(cache=True, nogil=True)
def _heap_replace_top(heap, size, value):  # pragma: no cover - compiled
    """Replace the largest value of the max-heap ``heap[:size]`` by ``value``."""
    parent = 0
    while True:
        child = 2 * parent + 1
        if child >= size:
            break
        if child + 1 < size and heap[child + 1] > heap[child]:
            child += 1
        if heap[child] <= value:
            break
        heap[parent] = heap[child]
        parent = child
    heap[parent] = value


@numba.njit(cache=True, nogil=True)
def _kth_smallest(values, n, k, work):  # pragma: no cover - compiled
    """The ``k``-th smallest of ``values[:n]`` (``1 <= k <= n``).

    A heap of the ``k`` smallest, or, when fewer values lie above the k-th
    (a search reach just above the k-th neighbour gathers ~1.2 k points),
    of the ``n - k + 1`` largest: the smaller heap does less work. ``work``
    holds at least ``min(k, n - k + 1)`` values.
    """
    top = n - k + 1
    if top <= k:
        # the top-th largest is the k-th smallest; a max-heap of negated values keeps the
        # top largest
        for g in range(top):
            _heap_push(work, g, -values[g])
        for g in range(top, n):
            if -values[g] < work[0]:
                _heap_replace_top(work, top, -values[g])
        return -work[0]
    for g in range(k):
        _heap_push(work, g, values[g])
    for g in range(k, n):
        if values[g] < work[0]:
            _heap_replace_top(work, k, values[g])
    return work[0]


def kth_neighbour_distances(grid: PointGrid, queries: np.ndarray, k: int) -> np.ndarray:
    """Distance from each query to its ``k``-th nearest grid point.

    A query that is itself a grid point counts itself (at distance 0), as
    ``cKDTree.query(queries, k)`` does.

    Parameters
    ----------
    grid : PointGrid
    queries : (Q, 3) float array
    k : int
        ``1 <= k <=`` number of grid points.

    Returns
    -------
    (Q,) float64 array, point units.
    """
    # the scan of :func:`floored_balls` with no floor and no members
    return floored_balls(grid, queries, k, 0.0, members=False)[0]


@numba.njit(cache=True, nogil=True)
def _floored_ball_scan(grid_points, order, keys, table, origin, dims, cell, queries, k,
                       radius, slack, first_query, own, kth, sizes, nearest, members,
                       used):  # pragma: no cover - compiled
    """Balls of radius ``max(radius, k-th neighbour distance) * slack``, one scan per query.

    The points within a search reach are gathered with their squared
    distances; once there are at least ``k``, the k-th smallest of them is
    the exact k-th neighbour distance (:func:`_kth_smallest`), and the ball
    is the gathered points within its radius (the reach is widened first if
    the ball pokes out of it). Fills ``kth``, ``sizes`` and the nearest members
    (point ``own[q]`` excluded; ``nearest`` may have 0 columns) from
    ``first_query`` on and, unless ``members`` is empty, appends the members
    at ``members[used:]``; stops before a query whose members do not fit.
    Returns the next query to process and the new ``used``.
    """
    fill = members.shape[0] > 0
    n_nearest = nearest.shape[1]
    closest = np.empty(n_nearest)
    closest_index = np.empty(n_nearest, np.int64)
    # a query gathers at most every point
    gathered = np.empty(grid_points.shape[0])
    gathered_index = np.empty(grid_points.shape[0], np.int64)
    best = np.empty(k)
    lo = np.empty(3, np.int64)
    hi = np.empty(3, np.int64)
    runs = np.empty((64, 2), np.int64)
    previous = cell if first_query == 0 else max(kth[first_query - 1], 1e-3 * cell)
    for q in range(first_query, queries.shape[0]):
        # queries in cell order have similar answers: start just above the last one
        reach = max(1.1 * previous, radius * slack)
        q0, q1, q2 = queries[q, 0], queries[q, 1], queries[q, 2]
        settled = False
        while True:
            n_runs, runs = runs_in_reach(queries[q], reach, keys, table, origin, dims, cell, lo,
                                          hi, runs)
            whole_grid = True
            for a in range(3):
                whole_grid = whole_grid and lo[a] == 0 and hi[a] == dims[a] - 1
            reach2 = np.inf if whole_grid else reach * reach
            n = 0
            for run in range(n_runs):
                for m in range(runs[run, 0], runs[run, 1]):
                    dist = squared_distance(grid_points, m, q0, q1, q2)
                    # branch-free: kept (n advances) only within the reach
                    gathered[n] = dist
                    gathered_index[n] = m
                    n += dist <= reach2
            if n >= k:
                if not settled:
                    kth[q] = np.sqrt(_kth_smallest(gathered, n, k, best))
                    settled = True
                ball = max(radius, kth[q]) * slack
                ball2 = ball * ball
                # every point of the ball has been gathered
                if ball2 <= reach2:
                    break
                reach = ball
            else:
                reach *= 1.5
        # the ball's points to the front (branch-free; a write never passes its read)
        count = 0
        for g in range(n):
            dist = gathered[g]
            gathered[count] = dist
            gathered_index[count] = gathered_index[g]
            count += dist <= ball2
        found = 0
        for g in range(count if n_nearest > 0 else 0):
            dist = gathered[g]
            j = order[gathered_index[g]]
            if j == own[q] or (found == n_nearest and dist >= closest[n_nearest - 1]):
                continue
            # insertion into the sorted list of the closest so far (earlier members win ties)
            slot = found if found < n_nearest else n_nearest - 1
            while slot > 0 and closest[slot - 1] > dist:
                closest[slot] = closest[slot - 1]
                closest_index[slot] = closest_index[slot - 1]
                slot -= 1
            closest[slot] = dist
            closest_index[slot] = j
            if found < n_nearest:
                found += 1
        for slot in range(n_nearest):
            nearest[q, slot] = closest_index[slot] if slot < found else -1
        if fill:
            if used + count > members.shape[0]:
                return q, used
            for g in range(count):
                members[used + g] = order[gathered_index[g]]
            used += count
        sizes[q] = count
        previous = max(kth[q], 1e-3 * cell)
    return queries.shape[0], used


def floored_balls(
    grid: PointGrid, queries: np.ndarray, k: int, radius: float, slack: float = 1.0,
    members: bool = True, nearest: int = 0, own: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
    """Balls of radius ``max(radius, d_k) · slack`` around each query, ``d_k`` its k-th neighbour.

    One scan per query gives both the k-th neighbour distance
    (:func:`kth_neighbour_distances`) and the ball (:func:`ball_members`),
    with the same distances and comparisons as those two, so the same
    values and members.

    Parameters
    ----------
    grid : PointGrid
    queries : (Q, 3) float array
    k : int
        ``1 <= k <=`` number of grid points; a query that is a grid point counts itself.
    radius : float
        Smallest ball radius, point units (>= 0).
    slack : float
        Relative enlargement of every ball (>= 1).
    members : bool
        Also return the members (otherwise only the distances and the sizes).
    nearest : int
        Also list this many members of each ball nearest to its query.
    own : (Q,) int array, optional
        Input index of each query's own point, left out of its nearest
        members (-1 or None: none).

    Returns
    -------
    kth : (Q,) float64 array
        Distance to the k-th nearest grid point, point units.
    indptr : (Q + 1,) int64 array
        CSR offsets of the balls (``np.diff(indptr)`` are their sizes).
    indices : (nnz,) int64 array, or None
        Input point indices of the members (in the grid's cell order within
        a ball); None when ``members`` is False.
    closest : (Q, nearest) int64 array
        The ``nearest`` members closest to each query, nearest first (ties:
        cell order), as :meth:`Neighbourhoods.nearest`; -1 where a ball has
        too few.
    """
    if not 1 <= k <= len(grid.order):
        raise ValueError(f"k={k}: expected 1 <= k <= {len(grid.order)} (the number of points)")
    if not (np.isfinite(radius) and radius >= 0):
        raise ValueError(f"radius: expected a distance >= 0, got {radius}")
    if not (np.isfinite(slack) and slack >= 1):
        raise ValueError(f"slack: expected a relative enlargement >= 1, got {slack}")
    if nearest < 0:
        raise ValueError(f"nearest: expected a count >= 0, got {nearest}")
    queries = np.ascontiguousarray(queries, dtype=np.float64)
    if own is not None and np.shape(own) != (len(queries),):
        raise ValueError(f"own: expected one index per query ({len(queries)}), "
                         f"got shape {np.shape(own)}")
    kth = np.empty(len(queries))
    sizes = np.empty(len(queries), dtype=np.int64)
    own = np.full(len(queries), -1, dtype=np.int64) if own is None else np.ascontiguousarray(
        own, dtype=np.int64)
    closest = np.full((len(queries), nearest), -1, dtype=np.int64)

    grid_arrays = tuple(read_only(a) for a in (grid.points, grid.order, grid.keys, grid.table,
                                               grid.origin, grid.dims))
    queries = read_only(queries)

    def scan(start: int, stop: int) -> np.ndarray:
        # balls hold about k points; the buffer grows when they hold more
        indices = np.empty((stop - start) * (k + 1) if members else 0, dtype=np.int64)
        next_query, used = 0, 0
        while True:
            next_query, used = _floored_ball_scan(
                *grid_arrays, grid.cell, queries[start:stop], k, float(radius), float(slack),
                next_query, own[start:stop], kth[start:stop], sizes[start:stop],
                closest[start:stop], indices, used)
            if next_query == stop - start:
                return indices[:used]
            indices = np.concatenate([indices, np.empty(len(indices) + 1, dtype=np.int64)])

    blocks = over_row_blocks(len(queries), scan)
    indices = blocks[0] if len(blocks) == 1 else np.concatenate(blocks)
    indptr = np.zeros(len(queries) + 1, dtype=np.int64)
    np.cumsum(sizes, out=indptr[1:])
    return kth, indptr, indices if members else None, closest
