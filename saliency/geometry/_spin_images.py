"""Spin images (Johnson & Hebert 1999): rotation-invariant 2-D histograms of a point's surroundings.

For an oriented point ``(p, n)`` every other point ``x`` of its support has
the two cylindrical coordinates

* ``β = n · (x - p)``, its signed height above the tangent plane, and
* ``α = sqrt(|x - p|² - β²)``, its distance from the normal line,

and the spin image is the histogram of ``(α, β)`` over the support,
``n_alpha`` bins over ``α ∈ [0, r]`` and ``n_beta`` bins over
``β ∈ [-r, r]``, each point spread over its four nearest bin centres by
bilinear interpolation (Johnson & Hebert's eq. 3). Rotating and translating
the shape (normals with it) leaves every ``(α, β)``, hence the image,
unchanged.

**[choice]** The support is the Euclidean ball of radius ``r`` (Johnson &
Hebert's is the cylinder ``α ≤ r, |β| ≤ r`` and a support angle between
normals; the ball holds the same points near a flat surface and needs only
a ball search). Points are interpolated between bin *centres*, those beyond
the outermost centre entirely into the outermost bin, so that no weight is
lost: every image sums to the number of points in its support.

:func:`ball_spin_images` bins each ball's points as the grid scan finds
them, in the scan's order, so no neighbour list is built; its images are
those of :func:`spin_images` bit for bit.
"""

from __future__ import annotations

import numba
import numpy as np

from saliency.geometry._neighbour_search import _cell_bounds, _first_point
from saliency.geometry._neighbourhoods import RADIUS_SLACK, Neighbourhoods, neighbourhood_grid
from saliency.geometry._row_blocks import over_row_blocks, read_only


def _check_image_shape(radius: float, n_alpha: int, n_beta: int) -> None:
    """Raise ``ValueError`` for a radius that is not positive or bin counts below 1."""
    if not (np.isfinite(radius) and radius > 0):
        raise ValueError(f"radius: expected a positive length, got {radius!r}")
    if int(n_alpha) < 1 or int(n_beta) < 1:
        raise ValueError(f"n_alpha, n_beta: expected >= 1 bins, got {n_alpha!r}, {n_beta!r}")


def spin_images(
    points: np.ndarray,
    normals: np.ndarray,
    neighbourhoods: Neighbourhoods,
    radius: float,
    n_alpha: int = 8,
    n_beta: int = 8,
) -> np.ndarray:
    """Spin image of every neighbourhood centre.

    Parameters
    ----------
    points : (N, 3) float array
    normals : (N, 3) float array, unit normals
    neighbourhoods : Neighbourhoods
        Candidate support of each centre (any superset of the ball of
        ``radius``; members farther than ``radius`` are ignored).
    radius : float
        Support radius, point units (> 0).
    n_alpha, n_beta : int
        Bins along ``α ∈ [0, radius]`` and ``β ∈ [-radius, radius]`` (>= 1).

    Returns
    -------
    (M, n_beta * n_alpha) float64 array
        Row ``i`` is the image of ``neighbourhoods.centres[i]``, row-major
        with ``β`` (from ``-radius`` up) as the row and ``α`` as the column;
        it sums to the number of support points (the centre included).

    Raises
    ------
    ValueError
        A radius that is not positive, or bin counts below 1.
    """
    _check_image_shape(radius, n_alpha, n_beta)
    return _spin_images(
        np.ascontiguousarray(points, dtype=np.float64),
        np.ascontiguousarray(normals, dtype=np.float64),
        neighbourhoods.indptr, neighbourhoods.indices, neighbourhoods.centres,
        float(radius), int(n_alpha), int(n_beta),
    )


@numba.njit(cache=True, nogil=True)
def _bin_point(out, row, gap_sq, beta, radius, alpha_scale, beta_scale, n_alpha,
               n_beta):  # pragma: no cover - compiled
    """Add one support point (squared distance ``gap_sq``, height ``beta`` over the centre's
    tangent plane) to image ``out[row]``, bilinearly over its four nearest bins."""
    alpha = np.sqrt(max(gap_sq - beta * beta, 0.0))
    a0, fa = _spread(alpha * alpha_scale, n_alpha)
    b0, fb = _spread((beta + radius) * beta_scale, n_beta)
    a1 = min(a0 + 1, n_alpha - 1)
    b1 = min(b0 + 1, n_beta - 1)
    out[row, b0 * n_alpha + a0] += (1.0 - fb) * (1.0 - fa)
    out[row, b0 * n_alpha + a1] += (1.0 - fb) * fa
    out[row, b1 * n_alpha + a0] += fb * (1.0 - fa)
    out[row, b1 * n_alpha + a1] += fb * fa


@numba.njit(cache=True, nogil=True)
def _spread(coordinate, n_bins):  # pragma: no cover - compiled
    """Lower bin and the weight of the upper one, interpolating between bin centres."""
    position = min(max(coordinate - 0.5, 0.0), n_bins - 1.0)
    lower = min(int(position), n_bins - 1)
    return lower, position - lower


@numba.njit(cache=True, nogil=True)
def _spin_images(points, normals, indptr, indices, centres, radius, n_alpha, n_beta):
    # pragma: no cover - compiled
    out = np.zeros((len(centres), n_beta * n_alpha))
    radius_sq = radius * radius
    alpha_scale = n_alpha / radius
    beta_scale = n_beta / (2.0 * radius)
    for row in range(len(centres)):
        c = centres[row]
        for m in range(indptr[row], indptr[row + 1]):
            j = indices[m]
            dx = points[j, 0] - points[c, 0]
            dy = points[j, 1] - points[c, 1]
            dz = points[j, 2] - points[c, 2]
            gap_sq = dx * dx + dy * dy + dz * dz
            if gap_sq > radius_sq:
                continue
            beta = normals[c, 0] * dx + normals[c, 1] * dy + normals[c, 2] * dz
            _bin_point(out, row, gap_sq, beta, radius, alpha_scale, beta_scale, n_alpha, n_beta)
    return out


def ball_spin_images(
    points: np.ndarray,
    normals: np.ndarray,
    centres: np.ndarray,
    radius: float,
    n_alpha: int = 8,
    n_beta: int = 8,
) -> np.ndarray:
    """:func:`spin_images` of the balls of ``radius`` around ``centres``, found and binned at once.

    The same images as ``spin_images(points, normals, ball_neighbourhoods(points,
    np.full(M, radius), centres=centres), radius, ...)``, bit for bit: the
    ball scan visits the support in the same (grid cell) order and every
    point is binned as it is found, so no neighbour list is built. Each
    block of centres runs on its own thread (nogil).

    Parameters
    ----------
    points : (N, 3) float array
    normals : (N, 3) float array, unit normals
    centres : (M,) int array, point indices
    radius : float
        Support radius, point units (> 0).
    n_alpha, n_beta : int
        Bins along ``α`` and ``β`` (>= 1).

    Returns
    -------
    (M, n_beta * n_alpha) float64 array, as :func:`spin_images`.

    Raises
    ------
    ValueError
        A radius that is not positive, or bin counts below 1.
    """
    _check_image_shape(radius, n_alpha, n_beta)
    points = np.ascontiguousarray(points, dtype=np.float64)
    centres = np.asarray(centres, dtype=np.int64)
    grid = neighbourhood_grid(points, np.full(len(centres), float(radius)))
    out = np.zeros((len(centres), int(n_beta) * int(n_alpha)))
    args = tuple(read_only(a) for a in (
        grid.points, grid.order, grid.keys, grid.table, grid.origin, grid.dims,
        points, np.ascontiguousarray(normals, dtype=np.float64), centres))
    over_row_blocks(len(centres), lambda start, stop: _ball_spin_images(
        *args, grid.cell, start, stop, float(radius), float(radius) * RADIUS_SLACK,
        int(n_alpha), int(n_beta), out))
    return out


@numba.njit(cache=True, nogil=True)
def _ball_spin_images(grid_points, order, keys, table, origin, dims, points, normals, centres,
                      cell, start, stop, radius, reach, n_alpha, n_beta, out):
    # pragma: no cover - compiled
    """Rows ``start..stop-1`` of :func:`ball_spin_images` into ``out``: the scan of
    :func:`saliency.geometry._neighbour_search._ball_scan` (cube of half-side
    ``reach``, only the cells of each column the ball of ``reach`` meets),
    binning as :func:`_spin_images` does."""
    lo = np.empty(3, np.int64)
    hi = np.empty(3, np.int64)
    radius_sq = radius * radius
    reach_sq = reach * reach
    alpha_scale = n_alpha / radius
    beta_scale = n_beta / (2.0 * radius)
    for row in range(start, stop):
        c = centres[row]
        _cell_bounds(points[c], reach, origin, dims, cell, lo, hi)
        nx, ny, nz = normals[c, 0], normals[c, 1], normals[c, 2]
        qx, qy, qz = points[c, 0], points[c, 1], points[c, 2]
        for cx in range(lo[0], hi[0] + 1):
            gx = max(origin[0] + cx * cell - qx, 0.0, qx - (origin[0] + (cx + 1) * cell))
            for cy in range(lo[1], hi[1] + 1):
                # only the cells of the column the ball reaches: the members within
                # ``radius`` are the same, in the same order (``reach`` has slack)
                gy = max(origin[1] + cy * cell - qy, 0.0, qy - (origin[1] + (cy + 1) * cell))
                left = reach_sq - gx * gx - gy * gy
                if left < 0.0:
                    continue
                half = np.sqrt(left)
                z_lo = max(np.int64(np.floor((qz - half - origin[2]) / cell)), lo[2])
                z_hi = min(np.int64(np.floor((qz + half - origin[2]) / cell)), hi[2])
                if z_lo > z_hi:
                    continue
                base = (cx * dims[1] + cy) * dims[2]
                first = _first_point(keys, table, base + z_lo)
                last = _first_point(keys, table, base + z_hi + 1)
                for k in range(first, last):
                    dx = grid_points[k, 0] - points[c, 0]
                    dy = grid_points[k, 1] - points[c, 1]
                    dz = grid_points[k, 2] - points[c, 2]
                    gap_sq = dx * dx + dy * dy + dz * dz
                    if gap_sq > radius_sq:
                        continue
                    beta = nx * dx + ny * dy + nz * dz
                    _bin_point(out, row, gap_sq, beta, radius, alpha_scale, beta_scale,
                               n_alpha, n_beta)
