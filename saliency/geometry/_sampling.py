"""Subsampling a point set: farthest-point sampling, and values carried back from a sample.

The one farthest-point sampler of the package: Tao's and Liu's patch seeds
(:func:`saliency.geometry.over_segment`), Wu's cluster centres, Leifman's
query and reference vertices and the EMD metric's cells all draw their
samples with :func:`farthest_point_sampling`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba
import numpy as np

from saliency.geometry._row_blocks import kernel_threads

if TYPE_CHECKING:  # the shape imports this module's users
    from saliency.geometry._shape import ShapeGeometry

FPS_BLOCK = 32
"""Points per block of :func:`farthest_point_sampling`'s pruning."""

FARTHEST_TIE = 1e-9
"""Relative distance within which the patches' and Wu's samplers count rows as equally far
(``tie=FARTHEST_TIE``; issue 28): on a symmetric shape many rows are equally far, and
without the tolerance round-off, which a rotation changes, picked among them."""


def farthest_point_sampling(
    values: np.ndarray, count: int, *, start: int | None = None, stop_at_coincident: bool = True,
    tie: float = 0.0,
) -> np.ndarray:
    """Indices of ``count`` rows of ``values``, each the farthest (Euclidean) from those before.

    Each next sample is the row of largest squared distance to the samples so
    far, the first such row (lowest index) on a tie. Deterministic; with the
    default start the choice follows the rows under a permutation, a
    rotation, a translation and a uniform scale (with ``tie > 0``, under a
    permutation only where no two rows tie).

    Parameters
    ----------
    values : (N, D) float array
        Points (D = 3) or descriptors, any units.
    count : int, 1 <= count <= N
    start : int, optional
        The first sample. Default: the row farthest from the mean row (the
        first on a tie).
    stop_at_coincident : bool
        True (default): stop when every row left coincides with a sample, so
        fewer than ``count`` distinct rows may come back (the patches' and
        Wu's seeds). False: always ``count`` samples; once the distinct rows
        are exhausted the rest repeat the lowest index at distance 0
        (Leifman's samples and the EMD cells: what their own samplers did,
        kept so that no map or score moves).
    tie : float
        Relative tolerance **[choice]**: distances within ``tie`` of the largest
        (relative, on the distance; ``1 - 2 tie`` on its square) count as equal, and the
        lowest row index among them is taken, for the default start too. 0 (default):
        exact ties only (Leifman, EMD). The patches and Wu pass :data:`FARTHEST_TIE`.

    Returns
    -------
    (count,) int64 array of row indices (fewer with ``stop_at_coincident``
    when fewer distinct rows exist).

    Raises
    ------
    ValueError
        ``count`` outside ``1 .. N`` or ``start`` outside ``0 .. N - 1``.

    Notes
    -----
    The rows are kept in blocks of :data:`FPS_BLOCK`, consecutive in Morton
    order for points (D = 3) so that each block is compact; a new sample
    updates only the blocks whose bounding box it is nearer to than the
    block's largest distance so far (the others cannot change), which gives
    the same samples as updating every row, at a fraction of the cost.
    """
    values = np.asarray(values, dtype=np.float64)
    n = len(values)
    if not 1 <= count <= n:
        raise ValueError(f"count: expected 1 <= count <= {n} (rows), got {count}")
    if not 0 <= tie < 0.5:
        raise ValueError(f"tie: expected a relative tolerance in [0, 0.5), got {tie}")
    if start is None:
        from_mean = np.sum((values - values.mean(axis=0)) ** 2, axis=1)
        start = int(np.flatnonzero(from_mean >= from_mean.max() * (1.0 - 2.0 * tie))[0])
    elif not 0 <= start < n:
        raise ValueError(f"start: expected a row index in 0 .. {n - 1}, got {start}")
    if values.shape[1] == 3:
        order = np.argsort(_morton_keys(values), kind="stable")
    else:  # no compact order of descriptors: the blocks are the rows in input order
        order = np.arange(n)
    rows = np.ascontiguousarray(values[order])
    chosen = np.empty(int(count), dtype=np.int64)
    found = _farthest_point_sampling(rows, order, int(start), chosen, FPS_BLOCK,
                                     bool(stop_at_coincident), float(tie))
    return chosen[:found]


def _morton_keys(points: np.ndarray) -> np.ndarray:
    """(N,) int64 Morton (z-order) keys of ``points`` (N, 3) quantised to 2^10 cells a side."""
    low = points.min(axis=0)
    span = max(float((points.max(axis=0) - low).max()), 1e-300)
    cells = np.minimum((points - low) * (1023.0 / span), 1023.0).astype(np.int64)
    keys = np.zeros(len(points), dtype=np.int64)
    for bit in range(10):  # a loop over the bits of a coordinate
        for axis in range(3):
            keys |= ((cells[:, axis] >> bit) & 1) << (3 * bit + axis)
    return keys


@numba.njit(cache=True, nogil=True)
def _farthest_point_sampling(rows, order, start, chosen, block, stop_at_coincident, tie):
    # pragma: no cover - compiled
    """:func:`farthest_point_sampling` on the (N, D) rows in block order.

    ``order[k]`` is the input index of row ``k``; ``start`` and ``chosen``
    are input indices. Returns the number of samples written to ``chosen``.
    """
    n, dims = rows.shape
    n_blocks = (n + block - 1) // block
    position = np.empty(n, np.int64)  # input index -> block-order position
    for k in range(n):
        position[order[k]] = k
    low = np.empty((n_blocks, dims))
    high = np.empty((n_blocks, dims))
    for b in range(n_blocks):
        first, last = b * block, min((b + 1) * block, n)
        for d in range(dims):
            low[b, d], high[b, d] = rows[first:last, d].min(), rows[first:last, d].max()
    nearest = np.full(n, np.inf)
    block_top = np.full(n_blocks, np.inf)
    current = position[start]
    here = np.empty(dims)
    for s in range(chosen.shape[0]):
        chosen[s] = order[current]
        here[:] = rows[current]
        for b in range(n_blocks):
            box = 0.0
            for d in range(dims):
                gap = max(low[b, d] - here[d], 0.0, here[d] - high[b, d])
                box += gap * gap
            # the margin covers the rounding of both the bound and the distances
            if box > block_top[b] * (1.0 + 1e-9):
                continue  # every row of the block is at least as near another sample
            top = -np.inf
            for i in range(b * block, min((b + 1) * block, n)):
                total = 0.0
                for d in range(dims):
                    delta = rows[i, d] - here[d]
                    total += delta * delta
                nearest[i] = min(nearest[i], total)
                top = max(top, nearest[i])
            block_top[b] = top
        top = block_top.max()
        if stop_at_coincident and top <= 0.0:
            return s + 1
        # the first input index among the rows at the top (within the tie tolerance);
        # a block's top is the exact largest distance of its rows, so no row is missed
        floor = top * (1.0 - 2.0 * tie) if tie > 0.0 else top
        current = -1
        for b in range(n_blocks):
            if block_top[b] >= floor:
                for i in range(b * block, min((b + 1) * block, n)):
                    if nearest[i] >= floor and (current < 0 or order[i] < order[current]):
                        current = i
    return chosen.shape[0]


def interpolate_from_sample(
    sample: ShapeGeometry, values: np.ndarray, points: np.ndarray, k: int = 4
) -> np.ndarray:
    """Values known at ``sample``'s points carried to ``points``: inverse-distance weighting.

    Parameters
    ----------
    sample : ShapeGeometry
        The sample (its k-d tree is built once and kept).
    values : (S,) float array, one value per sample point
    points : (N, 3) float array, sample units
    k : int
        Nearest sample points averaged, weights ``1 / distance`` (capped at S).

    Returns
    -------
    (N,) float64 array; a point on a sample point gets (very nearly) its value.
    """
    k = min(k, sample.n_points)
    gap, nearest = sample.tree().query(points, k=k, workers=kernel_threads())
    gap, nearest = gap.reshape(len(points), k), nearest.reshape(len(points), k)
    weight = 1.0 / np.maximum(gap, 1e-12)
    return (weight * values[nearest]).sum(axis=1) / weight.sum(axis=1)
