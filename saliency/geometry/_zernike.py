"""Zernike height-map descriptors: each point's neighbourhood as a height function on a disk.

The descriptor of Maximo et al. 2011 that Wu et al. 2013, Tao et al. 2015 and
Liu et al. 2016 build their mesh saliency on:

1. the ball of radius ``r`` around a point is projected on its tangent plane
   (the PCA plane of the ball, through the point itself);
2. the heights above that plane, in units of ``r``, are rasterised on a
   ``G x G`` grid of cells over the unit square, keeping the cells whose
   centre lies in the unit disk; a cell's height is the Gaussian-weighted
   mean of the member heights, the weight ``exp(-d² / 2s²)`` of the distance
   ``d`` from the cell centre to the projected member, ``s`` one cell width,
   cut off beyond :data:`TRUNCATION` cell widths along either axis [choice:
   Shepard interpolation, so that every cell has a height on a neighbourhood
   of a few dozen points and the raster does not depend on the sampling
   density]; a cell no member reaches takes the members' mean height;
3. the Zernike moments of the raster, ``Z_nm = (n + 1)/π Σ_cells f V*_nm ΔA``
   for ``0 <= m <= n <= order``, ``n - m`` even, and the descriptor is their
   magnitudes ``|Z_nm|``.

The magnitudes do not change under a rotation of the disk (the tangent
frame's in-plane axes are arbitrary), nor under a reflection or a flip of
the normal (the PCA normal is unoriented): ``|Z|`` of the conjugate or the
negative is ``|Z|``. Heights in units of ``r`` make them scale-free.
"""

from __future__ import annotations

from math import factorial

import numba
import numpy as np

from saliency.geometry._neighbourhoods import Neighbourhoods
from saliency.geometry._row_blocks import stacked_over_row_blocks
from saliency.geometry._small_linalg import symmetric_eigen_3x3

TRUNCATION = 3
"""Cells (in cell widths, each side) a member's Gaussian splat reaches; farther weights are 0."""


def zernike_orders(order: int) -> np.ndarray:
    """(M, 2) int64: the ``(n, m)``, ``0 <= m <= n <= order``, ``n - m`` even, by n then m."""
    if not (isinstance(order, int | np.integer) and 0 <= order <= 20):
        raise ValueError(f"order: expected an integer in [0, 20], got {order!r}")
    return np.array([(n, m) for n in range(order + 1) for m in range(n % 2, n + 1, 2)],
                    dtype=np.int64)


def zernike_radial(n: int, m: int, rho: np.ndarray) -> np.ndarray:
    """The radial polynomial ``R_nm(ρ)`` (``n - |m|`` even, ``|m| <= n``).

    ``R_nm(ρ) = Σ_k (-1)^k (n - k)! / (k! ((n + m)/2 - k)! ((n - m)/2 - k)!) ρ^(n - 2k)``,
    ``k = 0 .. (n - m)/2``; ``R_nm(1) = 1``.

    Parameters
    ----------
    rho : float array, radii in [0, 1]

    Returns
    -------
    float64 array of ``rho``'s shape
    """
    m = abs(m)
    if m > n or (n - m) % 2:
        raise ValueError(f"zernike_radial: (n, m) = ({n}, {m}) needs |m| <= n and n - |m| even")
    rho = np.asarray(rho, dtype=np.float64)
    total = np.zeros_like(rho)
    for k in range((n - m) // 2 + 1):
        coefficient = (-1) ** k * factorial(n - k) / (
            factorial(k) * factorial((n + m) // 2 - k) * factorial((n - m) // 2 - k))
        total += coefficient * rho ** (n - 2 * k)
    return total


def disk_cells(grid: int) -> np.ndarray:
    """(C, 2) float64: centres of the ``grid x grid`` cells of ``[-1, 1]²`` inside the unit disk."""
    if not (isinstance(grid, int | np.integer) and 2 <= grid <= 256):
        raise ValueError(f"grid: expected an integer in [2, 256], got {grid!r}")
    centres = -1.0 + (2.0 * np.arange(grid) + 1.0) / grid
    x, y = np.meshgrid(centres, centres, indexing="ij")
    inside = x**2 + y**2 <= 1.0
    return np.column_stack([x[inside], y[inside]])


def zernike_basis(order: int, grid: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The conjugate Zernike functions times the quadrature weight, at the disk cells.

    Returns
    -------
    cells : (C, 2) float64
        Cell centres (:func:`disk_cells`).
    real, imaginary : (C, M) float64
        ``(n + 1)/π R_nm(ρ) cos(mθ) ΔA`` and ``-(n + 1)/π R_nm(ρ) sin(mθ) ΔA``
        for the orders of :func:`zernike_orders`, ``ΔA = (2 / grid)²``: the
        moment of a raster ``f`` (C,) is ``f @ real + i f @ imaginary``.
    """
    orders = zernike_orders(order)
    cells = disk_cells(grid)
    rho = np.hypot(cells[:, 0], cells[:, 1])
    theta = np.arctan2(cells[:, 1], cells[:, 0])
    cell_area = (2.0 / grid) ** 2
    real = np.empty((len(cells), len(orders)))
    imaginary = np.empty((len(cells), len(orders)))
    for column, (n, m) in enumerate(orders):
        weight = (n + 1) / np.pi * zernike_radial(int(n), int(m), rho) * cell_area
        real[:, column] = weight * np.cos(m * theta)
        imaginary[:, column] = -weight * np.sin(m * theta)
    return cells, real, imaginary


def zernike_moments(heights: np.ndarray, order: int, grid: int) -> np.ndarray:
    """Complex Zernike moments of rasters given at the cells of :func:`disk_cells`.

    Parameters
    ----------
    heights : (..., C) float array, one value per disk cell

    Returns
    -------
    (..., M) complex128, in the order of :func:`zernike_orders`
    """
    _, real, imaginary = zernike_basis(order, grid)
    heights = np.asarray(heights, dtype=np.float64)
    if heights.shape[-1] != len(real):
        raise ValueError(f"heights: expected {len(real)} cells per raster for grid {grid}, "
                         f"got {heights.shape[-1]}")
    return heights @ real + 1j * (heights @ imaginary)


def zernike_descriptors(
    points: np.ndarray, hoods: Neighbourhoods, order: int = 6, grid: int = 16,
) -> np.ndarray:
    """Zernike height-map descriptor of every neighbourhood (see the module docstring).

    Parameters
    ----------
    points : (N, 3) float array
    hoods : Neighbourhoods
        One ball per descriptor, its radius ``hoods.radii`` the disk's
        (members farther than it in the tangent plane are left out).
    order : int
        Highest Zernike order ``n``.
    grid : int
        Raster cells per side.

    Returns
    -------
    (M, K) float64 array of ``|Z_nm|``, ``K = len(zernike_orders(order))``;
    a neighbourhood of fewer than 3 points gives zeros.
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    cells, real, imaginary = zernike_basis(order, grid)
    basis = np.ascontiguousarray(np.concatenate([real, imaginary], axis=1))
    cell_index = np.rint((cells + 1.0) * grid / 2.0 - 0.5).astype(np.int64)
    return stacked_over_row_blocks(len(hoods.radii), lambda start, stop: _height_map_moments(
        points, hoods.indptr[start:stop + 1], hoods.indices, hoods.centres[start:stop],
        hoods.radii[start:stop], cell_index, basis, int(grid)))


@numba.njit(cache=True, nogil=True)
def _height_map_moments(points, indptr, indices, centres, radii, cell_index, basis,
                        grid):  # pragma: no cover - compiled
    spread = 2.0 / grid
    n_moments = basis.shape[1] // 2
    out = np.zeros((indptr.shape[0] - 1, n_moments))
    covariance = np.empty((3, 3))
    values = np.empty(3)
    vectors = np.empty((3, 3))
    work = np.empty((3, 3))
    heights = np.empty(cell_index.shape[0])
    moments = np.empty(2 * n_moments)
    mean = np.empty(3)
    largest = 0
    for i in range(indptr.shape[0] - 1):
        largest = max(largest, indptr[i + 1] - indptr[i])
    members = np.empty((largest, 3))  # the ball's points, gathered once for three passes
    local = np.empty((largest, 3))
    weighted = np.empty((grid, grid))
    total = np.empty((grid, grid))
    row_weight = np.empty(grid)
    for i in range(indptr.shape[0] - 1):
        start, stop = indptr[i], indptr[i + 1]
        size = stop - start
        if size < 3:
            continue
        centre = centres[i]
        mean[:] = 0.0
        for k in range(size):
            j = indices[start + k]
            for a in range(3):
                members[k, a] = points[j, a]
                mean[a] += members[k, a]
        for a in range(3):
            mean[a] /= size
        covariance[:, :] = 0.0
        for k in range(size):
            for a in range(3):
                da = members[k, a] - mean[a]
                for b in range(a + 1):
                    covariance[a, b] += da * (members[k, b] - mean[b])
        for a in range(3):
            for b in range(a):
                covariance[b, a] = covariance[a, b]
        symmetric_eigen_3x3(covariance, values, vectors, work)
        # members in the tangent frame (u, v, normal) of the centre, in units of the radius
        kept = 0
        scale = 1.0 / radii[i]
        for k in range(size):
            dx = members[k, 0] - points[centre, 0]
            dy = members[k, 1] - points[centre, 1]
            dz = members[k, 2] - points[centre, 2]
            u = (dx * vectors[0, 2] + dy * vectors[1, 2] + dz * vectors[2, 2]) * scale
            v = (dx * vectors[0, 1] + dy * vectors[1, 1] + dz * vectors[2, 1]) * scale
            if u * u + v * v > 1.0:
                continue
            local[kept, 0] = u
            local[kept, 1] = v
            local[kept, 2] = (dx * vectors[0, 0] + dy * vectors[1, 0] + dz * vectors[2, 0]) * scale
            kept += 1
        if kept == 0:
            continue
        # splat each member on the cells within TRUNCATION cell widths (separable Gaussian)
        weighted[:, :] = 0.0
        total[:, :] = 0.0
        mean_height = 0.0
        for k in range(kept):
            mean_height += local[k, 2]
            fu = (local[k, 0] + 1.0) / spread - 0.5
            fv = (local[k, 1] + 1.0) / spread - 0.5
            a0 = max(0, int(np.floor(fu)) - TRUNCATION + 1)
            a1 = min(grid, int(np.floor(fu)) + TRUNCATION + 1)
            b0 = max(0, int(np.floor(fv)) - TRUNCATION + 1)
            b1 = min(grid, int(np.floor(fv)) + TRUNCATION + 1)
            for b in range(b0, b1):
                dv = fv - b
                row_weight[b] = np.exp(-0.5 * dv * dv)
            for a in range(a0, a1):
                du = fu - a
                wu = np.exp(-0.5 * du * du)
                for b in range(b0, b1):
                    w = wu * row_weight[b]
                    weighted[a, b] += w * local[k, 2]
                    total[a, b] += w
        mean_height /= kept
        for c in range(cell_index.shape[0]):
            a, b = cell_index[c, 0], cell_index[c, 1]
            heights[c] = weighted[a, b] / total[a, b] if total[a, b] > 1e-12 else mean_height
        # cells outer, moments inner: each sum still runs over the cells in order, but the
        # 2 x n_moments sums are independent chains (vectorised) instead of one at a time
        moments[:] = 0.0
        for c in range(cell_index.shape[0]):
            height = heights[c]
            for q in range(2 * n_moments):
                moments[q] += height * basis[c, q]
        for q in range(n_moments):
            re = moments[q]
            im = moments[n_moments + q]
            out[i, q] = np.sqrt(re * re + im * im)
    return out
