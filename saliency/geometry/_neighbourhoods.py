"""Radius and k-nearest neighbourhoods in CSR form, and their per-neighbourhood reductions.

Balls are found on a uniform grid (:mod:`saliency.geometry._neighbour_search`);
reductions are numba kernels over the CSR lists (no Python loop over points,
no per-entry temporaries).

:class:`Neighbourhoods` (``indptr``, ``indices``) reduces over its lists
(``mean``, ``scatter_sum``, ``nearest``); :func:`ball_neighbourhoods`,
:func:`radius_neighbourhoods` (balls of :func:`effective_radii`, the radius
floored at the ``k_min``-th neighbour's distance) and
:func:`knn_neighbourhoods` build them, on a grid from
:func:`neighbourhood_grid` or :func:`floored_grid`; :func:`tie_ordered_nearest`
is the k-nearest query whose ties do not turn with round-off.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numba
import numpy as np
from scipy.spatial import cKDTree

from saliency.geometry._neighbour_search import (
    PointGrid,
    ball_members,
    build_grid,
    kth_neighbour_distances,
)
from saliency.geometry._points import column_extremes
from saliency.geometry._row_blocks import (
    kernel_threads,
    over_row_blocks,
    stacked_over_row_blocks,
)

KNN_QUERY_ENTRIES = 1 << 22
"""(query, neighbour) entries of one k-nearest query chunk (bounds its distance temporaries)."""

# points sampled to estimate the typical k-th neighbour distance (:func:`floored_grid`)
_PILOT_QUERIES = 1024


@dataclass(frozen=True)
class Neighbourhoods:
    """Radius neighbourhoods in CSR form.

    Neighbourhood ``i`` (of centre ``centres[i]``) holds the point indices
    ``indices[indptr[i]:indptr[i + 1]]`` (the centre itself included).

    Attributes
    ----------
    indptr : (M + 1,) int64 array
    indices : (nnz,) int64 array
    radii : (M,) float64 array
        Effective radius of each neighbourhood, in point units.
    centres : (M,) int64 array
        Index of the centre point of each neighbourhood.
    """

    indptr: np.ndarray
    indices: np.ndarray
    radii: np.ndarray
    centres: np.ndarray

    @property
    def sizes(self) -> np.ndarray:
        """(M,) number of points per neighbourhood."""
        return np.diff(self.indptr)

    @property
    def owner(self) -> np.ndarray:
        """(nnz,) the neighbourhood each entry of ``indices`` belongs to."""
        return np.repeat(np.arange(len(self.radii)), self.sizes)

    def mean(self, values: np.ndarray) -> np.ndarray:
        """Mean of ``values`` (N, ...) over each neighbourhood -> (M, ...)."""
        values = np.asarray(values, dtype=np.float64)
        flat = np.ascontiguousarray(values.reshape(len(values), -1))
        means = stacked_over_row_blocks(len(self.radii), lambda start, stop: _csr_mean(
            flat, self.indptr[start:stop + 1], self.indices))
        return means.reshape((len(self.radii), *values.shape[1:]))

    def scatter_sum(self, values: np.ndarray, n_points: int) -> np.ndarray:
        """Sum over neighbourhoods onto their members: ``out[j] = Σ_{i : j ∈ N_i} values[i]``.

        Parameters
        ----------
        values : (M,) float array, one value per neighbourhood
        n_points : int
            Length of the output (number of points indexed).

        Returns
        -------
        (n_points,) float64 array
        """
        values = np.ascontiguousarray(values, dtype=np.float64)
        if values.shape != (len(self.radii),):
            raise ValueError(
                f"values: expected one value per neighbourhood ({len(self.radii)}), "
                f"got shape {values.shape}"
            )
        out = np.zeros(n_points, dtype=np.float64)
        _csr_scatter_add(values, self.indptr, self.indices, out)
        return out

    def nearest(self, points: np.ndarray, k: int) -> np.ndarray:
        """The ``k`` members of each neighbourhood nearest to its centre (centre excluded).

        Parameters
        ----------
        points : (N, 3) float array the indices refer to
        k : int

        Returns
        -------
        (M, k) int64 array, nearest first; -1 where a neighbourhood has
        fewer than ``k + 1`` members. These are the exact ``k`` nearest
        neighbours whenever the ball holds more than ``k`` points.
        """
        points = np.ascontiguousarray(points, dtype=np.float64)
        out = np.full((len(self.radii), k), -1, dtype=np.int64)
        over_row_blocks(len(self.radii), lambda start, stop: _nearest_members(
            points, self.indptr[start:stop + 1], self.indices, self.centres[start:stop],
            out[start:stop]))
        return out


@numba.njit(cache=True, nogil=True)
def _csr_mean(values, indptr, indices):  # pragma: no cover - compiled
    out = np.zeros((indptr.shape[0] - 1, values.shape[1]))
    for i in range(indptr.shape[0] - 1):
        size = indptr[i + 1] - indptr[i]
        if size == 0:
            continue
        # one channel at a time, the sum in a register (the same additions in the same order)
        for c in range(values.shape[1]):
            total = 0.0
            for k in range(indptr[i], indptr[i + 1]):
                total += values[indices[k], c]
            out[i, c] = total / size
    return out


@numba.njit(cache=True, nogil=True)
def _nearest_members(points, indptr, indices, centres, out):  # pragma: no cover - compiled
    k = out.shape[1]
    best = np.empty(k)
    for i in range(indptr.shape[0] - 1):
        centre = centres[i]
        found = 0
        for m in range(indptr[i], indptr[i + 1]):
            j = indices[m]
            if j == centre:
                continue
            d0 = points[j, 0] - points[centre, 0]
            d1 = points[j, 1] - points[centre, 1]
            d2 = points[j, 2] - points[centre, 2]
            dist = d0 * d0 + d1 * d1 + d2 * d2
            if found == k and dist >= best[k - 1]:
                continue
            # insertion into the sorted list of the best so far
            slot = found if found < k else k - 1
            while slot > 0 and best[slot - 1] > dist:
                best[slot] = best[slot - 1]
                out[i, slot] = out[i, slot - 1]
                slot -= 1
            best[slot] = dist
            out[i, slot] = j
            if found < k:
                found += 1


@numba.njit(cache=True, nogil=True)
def _csr_scatter_add(values, indptr, indices, out):  # pragma: no cover - compiled
    for i in range(indptr.shape[0] - 1):
        for k in range(indptr[i], indptr[i + 1]):
            out[indices[k]] += values[i]


# relative slack of every ball: the k_min-th neighbour is inside its ball despite rounding,
# and so are points tied with it at the same distance (regular meshes have many) after a
# perturbation far below the sampling (1e-9 R moves a distance by ~1e-7 relative)
RADIUS_SLACK = 1 + 1e-6


def _search_grid(points: np.ndarray, cell: float) -> PointGrid:
    """Grid of side ``cell``, enlarged when needed so that keys stay small (1e5 cells/axis)."""
    lowest, highest = column_extremes(points)
    extent = float((highest - lowest).max())
    return build_grid(points, max(cell, extent * 1e-5, np.finfo(float).tiny))


def effective_radii(
    points: np.ndarray, radius: float, k_min: int, centres: np.ndarray | None = None,
    grid: PointGrid | None = None,
) -> np.ndarray:
    """Per-point radius ``r_i = max(radius, distance to the k_min-th nearest neighbour)``.

    The point itself does not count as a neighbour: the ``k_min``-th
    nearest *other* point sets the floor, so every neighbourhood holds at
    least ``k_min + 1`` points.

    Parameters
    ----------
    points : (N, 3) float array
    radius : float
        Base radius, in point units (> 0).
    k_min : int
        Minimum number of neighbours besides the centre.
    centres : (M,) int array, optional
        Only these points (default: all).
    grid : PointGrid, optional
        Prebuilt search grid over ``points``.

    Returns
    -------
    (M,) float64 array
    """
    if not (np.isfinite(radius) and radius > 0):
        raise ValueError(f"radius: expected a positive distance, got {radius}")
    if not 0 <= k_min < len(points):
        raise ValueError(f"k_min={k_min} needs more than {k_min} points, got {len(points)}")
    query = points if centres is None else points[centres]
    if k_min == 0:
        return np.full(len(query), float(radius))
    grid = _search_grid(points, radius) if grid is None else grid
    # the centre is a grid point at distance 0: the (k_min + 1)-th is its k_min-th neighbour
    return np.maximum(radius, kth_neighbour_distances(grid, query, k_min + 1))


def radius_neighbourhoods(
    points: np.ndarray,
    radius: float,
    k_min: int = 8,
    *,
    centres: np.ndarray | None = None,
    grid: PointGrid | None = None,
) -> Neighbourhoods:
    """Ball neighbourhoods ``{p_j : |p_j - p_i| <= r_i}`` with the ``k_min`` fallback.

    ``r_i`` is :func:`effective_radii`; the balls are :func:`ball_neighbourhoods`.

    Parameters
    ----------
    points : (N, 3) float array
    radius : float
        Base radius in point units (see :func:`effective_radii`).
    k_min : int
        Fewest neighbours besides the centre.
    centres : (M,) int array, optional
        Centres to build neighbourhoods for (default: every point).
    grid : PointGrid, optional
        Prebuilt search grid over ``points`` (:func:`neighbourhood_grid`).

    Returns
    -------
    Neighbourhoods
        Members of each ball in the grid's cell order (not sorted).
    """
    centres = np.arange(len(points)) if centres is None else np.asarray(centres, dtype=np.int64)
    radii = effective_radii(points, radius, k_min, centres=centres)
    return ball_neighbourhoods(points, radii, centres=centres, grid=grid)


def ball_neighbourhoods(
    points: np.ndarray,
    radii: np.ndarray,
    *,
    centres: np.ndarray | None = None,
    grid: PointGrid | None = None,
    sizes: np.ndarray | None = None,
) -> Neighbourhoods:
    """Ball neighbourhoods of given radii ``r_i``, ``{p_j : |p_j - p_i| <= r_i}`` (with slack).

    Parameters
    ----------
    points : (N, 3) float array
    radii : (M,) float array
        Radius of each ball, point units (e.g. :func:`effective_radii`).
    centres : (M,) int array, optional
        Centre point of each ball (default: every point, ``M = N``).
    grid : PointGrid, optional
        Prebuilt search grid over ``points`` (default :func:`neighbourhood_grid`).
    sizes : (M,) int array, optional
        The ball sizes when already known (:func:`ball_counts` with the
        slack): saves the counting pass.

    Returns
    -------
    Neighbourhoods
        Members of each ball in the grid's cell order (not sorted).
    """
    centres = np.arange(len(points)) if centres is None else np.asarray(centres, dtype=np.int64)
    radii = np.asarray(radii, dtype=np.float64)
    if radii.shape != centres.shape:
        raise ValueError(f"radii: expected shape {centres.shape}, got {radii.shape}")
    grid = neighbourhood_grid(points, radii) if grid is None else grid
    indptr, indices = ball_members(grid, points[centres], radii * RADIUS_SLACK, sizes)
    return Neighbourhoods(indptr=indptr, indices=indices, radii=radii, centres=centres)


def entry_blocks(sizes: np.ndarray, limit: int) -> list[tuple[int, int]]:
    """Consecutive ``(start, stop)`` row ranges covering ``sizes`` (entries a row), each of at
    most ``limit`` entries in all (or one row, when a single row holds more)."""
    ends = np.cumsum(np.asarray(sizes, dtype=np.int64))
    bounds = [0]
    while bounds[-1] < len(ends):
        start = bounds[-1]
        before = int(ends[start - 1]) if start else 0
        stop = int(np.searchsorted(ends, before + limit, side="right"))
        bounds.append(max(stop, start + 1))
    return list(itertools.pairwise(bounds))


def neighbourhood_grid(
    points: np.ndarray, radii: np.ndarray, ball_size: float | None = None
) -> PointGrid:
    """Search grid suited to balls of the given radii.

    The cell side is the median radius, enlarged up to 2x when the balls
    hold few points: scanning a column of cells has a fixed cost, so with
    ~10 points per ball fewer, larger cells are faster (2x measured best),
    while with ~100 the cell should match the radius.

    Parameters
    ----------
    points : (N, 3) float array
    radii : (M,) float array, point units
    ball_size : float, optional
        Typical number of points per ball (default: assume many).
    """
    factor = 1.0 if ball_size is None else float(np.clip(np.sqrt(40.0 / ball_size), 1.0, 2.0))
    return _search_grid(points, factor * float(np.median(radii)))


def floored_grid(points: np.ndarray, radius: float, k: int) -> PointGrid:
    """Search grid suited to balls of radius ``max(radius, d_k)``, ``d_k`` the k-th neighbour.

    ``d_k`` is estimated on an evenly strided sample of about 1024 points
    (deterministic for a given point order), then the cell follows
    :func:`neighbourhood_grid`'s rule for the estimated radii and ball sizes.

    Parameters
    ----------
    points : (N, 3) float array
    radius : float
        Smallest ball radius, point units (> 0).
    k : int
        ``1 <= k <= N``; a point counts itself.
    """
    pilot_grid = _search_grid(points, 2 * radius)
    sample = points[:: max(1, len(points) // _PILOT_QUERIES)]
    kth = kth_neighbour_distances(pilot_grid, sample, k)
    radii = np.maximum(radius, kth)
    # on a surface a ball of radius r holds about k (r / d_k)² points
    ball_size = k * float(np.median((radii / np.maximum(kth, np.finfo(float).tiny)) ** 2))
    return neighbourhood_grid(points, radii, ball_size)


TIE_RESOLUTION = 1e-9
"""Distances nearer than this fraction of the coordinates' scale tie (see tie_ordered_nearest)."""


def tie_ordered_nearest(
    tree: cKDTree, queries: np.ndarray, k: int, *, own: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` nearest tree points of each query, nearest first, ties broken by index.

    **[choice]** A k-d tree returns equidistant points in an order set by
    its own splits, and round-off decides which of them a turned copy of
    the cloud finds nearer: on a mirror-symmetric mesh the k-th neighbour
    often ties, and another one changes that point's PCA normal and,
    through the spanning forest of :func:`~saliency.geometry.orient_normals`,
    the signs of many (SHREC mesh 398, 1,480 vertices: 21 exact ties at the
    16th neighbour; under 5 random rotations 7-16 neighbourhoods differed and
    up to 34 normals flipped, PW's map at r 0.903 with the original's).
    Here distances are rounded to a grid of :data:`TIE_RESOLUTION` times the
    largest distance of a tree point from the origin (the scale of the
    coordinates' round-off, unchanged by a rotation about the origin), and
    points are ordered by ``(rounded distance, not the query's own point,
    index)``. The lists are prefixes of one total order (the ``k`` nearest
    are the first ``k`` of the ``k' > k`` nearest) and the same under a
    rotation unless a distance lies within round-off of a grid boundary.
    Lists with no tie keep the tree's order, which is this one; a tie is
    broken by index, so a permuted cloud may break it otherwise.

    Parameters
    ----------
    tree : cKDTree
        Over the ``N`` points.
    queries : (Q, 3) float array
    k : int
        ``1 <= k <= N``.
    own : (Q,) int array, optional
        The tree point each query is, or -1: first among the points that tie
        with it (its duplicates).

    Returns
    -------
    distances : (Q, k) float64 array, point units, non-decreasing to within
        the tie grid
    indices : (Q, k) int64 array
    """
    n, n_queries = tree.n, len(queries)
    if not 1 <= k <= n:
        raise ValueError(f"k={k}: need 1 <= k <= number of points ({n})")
    data = np.asarray(tree.data)
    step = TIE_RESOLUTION * float(np.sqrt(np.einsum("ij,ij->i", data, data).max()))
    own = np.full(n_queries, -1, np.int64) if own is None else np.asarray(own, np.int64)
    # one more than asked, to see whether a tie at the k-th goes on past it
    width = min(k + 1, n)
    distances, indices = _query(tree, queries, width)
    rounded = _rounded(distances, step)
    out_distances, out_indices = distances[:, :k].copy(), indices[:, :k].astype(np.int64)
    pending = np.flatnonzero((np.diff(rounded, axis=1) == 0).any(axis=1))
    distances, indices, rounded = distances[pending], indices[pending], rounded[pending]
    while len(pending):
        # the k-th one's tie reaches the end of the list, and more points lie beyond it
        cut = (rounded[:, -1] == rounded[:, k - 1]) & (width < n)
        done = ~cut
        order = np.lexsort((indices[done], indices[done] != own[pending[done], None],
                            rounded[done]), axis=1)[:, :k]
        out_distances[pending[done]] = np.take_along_axis(distances[done], order, axis=1)
        out_indices[pending[done]] = np.take_along_axis(indices[done], order, axis=1)
        pending, width = pending[cut], min(2 * width, n)
        distances, indices = _query(tree, queries[pending], width)
        rounded = _rounded(distances, step)
    return out_distances, out_indices


def _query(tree: cKDTree, queries: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """``tree.query(queries, k)`` as (Q, k) arrays, also for ``k = 1`` and no queries."""
    if len(queries) == 0:
        return np.empty((0, k)), np.empty((0, k), np.int64)
    distances, indices = tree.query(queries, k=k, workers=kernel_threads())
    return distances.reshape(len(queries), k), indices.reshape(len(queries), k)


def _rounded(distances: np.ndarray, step: float) -> np.ndarray:
    """Distances in units of the tie grid, rounded (exact when the grid is 0)."""
    return np.rint(distances / step) if step > 0 else distances


def knn_neighbourhoods(
    points: np.ndarray, k: int, *, tree: cKDTree | None = None
) -> Neighbourhoods:
    """Each point with its ``k`` nearest other points (PCL's ``nearestKSearch`` with ``k + 1``).

    Ties are broken by index (:func:`tie_ordered_nearest`).

    Parameters
    ----------
    points : (N, 3) float array
    k : int
        Neighbours besides the centre, ``1 <= k < N``.
    tree : cKDTree, optional
        Prebuilt tree over ``points``.

    Returns
    -------
    Neighbourhoods
        ``k + 1`` entries per point, the centre first; ``radii`` is the
        largest distance to a neighbour.
    """
    if not 1 <= k < len(points):
        raise ValueError(f"k={k}: need 1 <= k < number of points ({len(points)})")
    tree = cKDTree(points) if tree is None else tree
    n = len(points)
    indices = np.empty((n, k + 1), dtype=np.int64)
    radii = np.empty(n, dtype=np.float64)
    # queries in chunks: only the indices and the largest distance are kept
    step = max(1, KNN_QUERY_ENTRIES // (k + 1))
    for start in range(0, n, step):
        stop = min(start + step, n)
        distances, indices[start:stop] = tie_ordered_nearest(
            tree, points[start:stop], k + 1, own=np.arange(start, stop))
        radii[start:stop] = distances.max(axis=1)
    return Neighbourhoods(
        indptr=np.arange(0, n * (k + 1) + 1, k + 1, dtype=np.int64),
        indices=indices.ravel(),
        radii=radii,
        centres=np.arange(n, dtype=np.int64),
    )
