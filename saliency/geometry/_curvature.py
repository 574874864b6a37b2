"""Curvature of point sets: quadric height-field fits in each neighbourhood's PCA frame."""

from __future__ import annotations

import numba
import numpy as np

from saliency.geometry._neighbourhoods import Neighbourhoods
from saliency.geometry._row_blocks import stacked_over_row_blocks
from saliency.geometry._small_linalg import cholesky_solve


def quadric_curvatures(
    points: np.ndarray, hoods: Neighbourhoods, frames: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Gaussian and mean curvature from a height-field quadric fit per neighbourhood.

    In each neighbourhood's PCA frame (origin at the centre point, ``z``
    along the normal ``frames[:, :, 0]``), least squares fit
    ``z = a x² + b xy + c y² + d x + e y``; then

    ``K = (4ac - b²) / (1 + d² + e²)²`` and
    ``H = ((1 + e²) a - b d e + (1 + d²) c) / (1 + d² + e²)^{3/2}``.

    Neighbourhoods with fewer than 5 points, or whose fit stays singular
    despite a 1e-12 relative ridge, get 0.

    Parameters
    ----------
    points : (N, 3) float array
    hoods : Neighbourhoods
    frames : (M, 3, 3) float array
        Eigenvectors from :func:`pca_frames` (columns: normal, tangent, tangent).
        The sign of ``H`` follows the sign of the normal column; ``K`` does
        not depend on it.

    Returns
    -------
    gaussian : (M,) float64 array, in 1 / units²
    mean : (M,) float64 array, in 1 / units
    """
    a, b, c, d, e = quadric_coefficients(points, hoods, frames).T
    g = 1.0 + d * d + e * e
    gaussian = (4 * a * c - b * b) / g**2
    mean = ((1 + e * e) * a - b * d * e + (1 + d * d) * c) / g**1.5
    return gaussian, mean


def quadric_coefficients(
    points: np.ndarray, hoods: Neighbourhoods, frames: np.ndarray
) -> np.ndarray:
    """Per neighbourhood, the least-squares quadric ``z = a x² + b xy + c y² + d x + e y``.

    The fit of :func:`quadric_curvatures`, in each neighbourhood's PCA frame
    with the origin at the centre point; 0 where it is undefined.

    Returns
    -------
    (M, 5) float64 array
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    frames = np.ascontiguousarray(frames, dtype=np.float64)
    return stacked_over_row_blocks(len(hoods.radii), lambda start, stop: _quadric_fits(
        points, hoods.indptr[start:stop + 1], hoods.indices, hoods.centres[start:stop],
        frames[start:stop]))


def quadric_residuals(
    points: np.ndarray, hoods: Neighbourhoods, frames: np.ndarray, coefficients: np.ndarray
) -> np.ndarray:
    """Root-mean-square height residual of each neighbourhood's quadric fit.

    Parameters
    ----------
    points : (N, 3) float array
    hoods : Neighbourhoods
    frames : (M, 3, 3) float array, from :func:`pca_frames`
    coefficients : (M, 5) float array, from :func:`quadric_coefficients`

    Returns
    -------
    (M,) float64 array, point units: ``sqrt(mean_j (z_j - q(x_j, y_j))²)``.
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    frames = np.ascontiguousarray(frames, dtype=np.float64)
    coefficients = np.ascontiguousarray(coefficients, dtype=np.float64)
    return stacked_over_row_blocks(len(hoods.radii), lambda start, stop: _quadric_rms(
        points, hoods.indptr[start:stop + 1], hoods.indices, hoods.centres[start:stop],
        frames[start:stop], coefficients[start:stop]))


@numba.njit(cache=True, nogil=True)
def _quadric_rms(points, indptr, indices, centres, frames, coef):  # pragma: no cover - compiled
    m = indptr.shape[0] - 1
    out = np.zeros(m)
    for i in range(m):
        count = indptr[i + 1] - indptr[i]
        if count == 0:
            continue
        c = points[centres[i]]
        f = frames[i]
        total = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            p = points[indices[k]]
            o0, o1, o2 = p[0] - c[0], p[1] - c[1], p[2] - c[2]
            z = o0 * f[0, 0] + o1 * f[1, 0] + o2 * f[2, 0]
            x = o0 * f[0, 1] + o1 * f[1, 1] + o2 * f[2, 1]
            y = o0 * f[0, 2] + o1 * f[1, 2] + o2 * f[2, 2]
            fit = (coef[i, 0] * x * x + coef[i, 1] * x * y + coef[i, 2] * y * y
                   + coef[i, 3] * x + coef[i, 4] * y)
            total += (z - fit) ** 2
        out[i] = np.sqrt(total / count)
    return out


@numba.njit(cache=True, nogil=True)
def _quadric_fits(points, indptr, indices, centres, frames):  # pragma: no cover - compiled
    """Per neighbourhood, the least-squares ``(a, b, c, d, e)`` of the height-field fit.

    The normal equations of the rows ``(x², xy, y², x, y)`` need only the
    sums of the monomials ``x^p y^q`` (``p + q <= 4``) and of ``z x^p y^q``
    (``p + q <= 2``), accumulated in scalars.
    """
    m = indptr.shape[0] - 1
    coef = np.zeros((m, 5))
    normal_matrix = np.empty((5, 5))
    rhs = np.empty(5)
    factor = np.empty((5, 5))
    for i in range(m):
        if indptr[i + 1] - indptr[i] < 5:
            continue
        ci = centres[i]
        c0, c1, c2 = points[ci, 0], points[ci, 1], points[ci, 2]
        n0, n1, n2 = frames[i, 0, 0], frames[i, 1, 0], frames[i, 2, 0]
        t0, t1, t2 = frames[i, 0, 1], frames[i, 1, 1], frames[i, 2, 1]
        u0, u1, u2 = frames[i, 0, 2], frames[i, 1, 2], frames[i, 2, 2]
        x4 = x3y = x2y2 = xy3 = y4 = x3 = x2y = xy2 = y3 = x2 = xy = y2 = 0.0
        zx2 = zxy = zy2 = zx = zy = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            o0, o1, o2 = points[j, 0] - c0, points[j, 1] - c1, points[j, 2] - c2
            z = o0 * n0 + o1 * n1 + o2 * n2
            x = o0 * t0 + o1 * t1 + o2 * t2
            y = o0 * u0 + o1 * u1 + o2 * u2
            xx, xy1, yy = x * x, x * y, y * y
            x4 += xx * xx
            x3y += xx * xy1
            x2y2 += xx * yy
            xy3 += xy1 * yy
            y4 += yy * yy
            x3 += xx * x
            x2y += xx * y
            xy2 += x * yy
            y3 += yy * y
            x2 += xx
            xy += xy1
            y2 += yy
            zx2 += z * xx
            zxy += z * xy1
            zy2 += z * yy
            zx += z * x
            zy += z * y
        upper = ((x4, x3y, x2y2, x3, x2y), (x3y, x2y2, xy3, x2y, xy2),
                 (x2y2, xy3, y4, xy2, y3), (x3, x2y, xy2, x2, xy), (x2y, xy2, y3, xy, y2))
        for a in range(5):
            for b in range(5):
                normal_matrix[a, b] = upper[a][b]
        rhs[0], rhs[1], rhs[2], rhs[3], rhs[4] = zx2, zxy, zy2, zx, zy
        trace = x4 + x2y2 + y4 + x2 + y2
        # a tiny ridge keeps degenerate (e.g. collinear) neighbourhoods solvable
        for a in range(5):
            normal_matrix[a, a] += 1e-12 * max(trace, 1e-300)
        if not cholesky_solve(normal_matrix, rhs, 5, factor, coef[i]):
            coef[i, :] = 0.0
    return coef
