"""Fast Point Feature Histograms (FPFH, Rusu et al. 2009), as PCL computes them.

Shared by CS, PS and LS. For a pair of oriented points ``(p_s, n_s)``,
``(p_t, n_t)`` PCL's ``computePairFeatures`` picks as source the point whose
normal makes the smaller angle with the line joining them, builds the
Darboux frame ``u = n_s``, ``v = (p_t - p_s) x u / |...|``, ``w = u x v`` and
returns three angle features

* ``f1 = atan2(w . n_t, u . n_t)`` in [-pi, pi],
* ``f2 = v . n_t`` in [-1, 1],
* ``f3 = u . (p_t - p_s) / |p_t - p_s|`` in [-1, 1].

The SPFH of a point bins ``f1``, ``f2``, ``f3`` of the pairs it forms with
each of its neighbours into 11 bins each (33 values, each pair adds
``100 / (n - 1)``, ``n`` the neighbourhood size including the point). The
FPFH of ``p`` is then, as in PCL's ``weightPointSPFHSignature``,

    FPFH(p) = sum_{q in N(p), q != p} SPFH(q) / |p - q|^2

with each of the three 11-bin sub-histograms rescaled to sum to 100. Note
that PCL's code differs from the formula of the paper (``SPFH(p) + 1/k
sum_q SPFH(q) / |p - q|``): it leaves out ``SPFH(p)`` and weights by the
*squared* distance. ``weighting="rusu2009"`` gives the paper's formula.

Everything is vectorised over the (point, neighbour) pairs of a CSR
:class:`~saliency.geometry.Neighbourhoods`.

The pair features, the SPFH and the weighting are numba kernels over blocks
of rows in threads (:mod:`saliency.geometry._row_blocks`), in the operation
order of the numpy form they replaced, so the descriptors are unchanged bit
for bit (see ``_pair_feature``). :func:`density_neighbours` is Tasse et
al.'s density-sized neighbourhood: the first 10 % step of the radius that
reaches the density, predicted, then checked by one pair count on a grid.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numba
import numpy as np
from scipy.spatial import cKDTree

from saliency.geometry._neighbour_search import (
    build_grid,
    in_cell_order,
    runs_in_reach,
    squared_distance,
)
from saliency.geometry._neighbourhoods import Neighbourhoods
from saliency.geometry._row_blocks import kernel_threads, over_row_blocks, read_only

N_BINS = 11
"""Bins per angle feature (PCL's ``FPFHSignature33``)."""

N_FEATURES = 3 * N_BINS
"""Length of an FPFH descriptor (33)."""

Weighting = Literal["pcl", "rusu2009"]

TIE_TOLERANCE = 1e-12
"""Cosines closer than this count as equal when choosing the source point of a pair."""

PARALLEL_TOLERANCE = 1e-5
"""Sine of the angle between the source normal and the joining line at or below which a pair
is rejected as parallel (PCL: ``|d x u| == 0`` exactly).

**[choice]** PCL's exact zero is decided by round-off: where a pair's joining line is
parallel to the source normal (across a thin wall), the exact zero of an axis-aligned model
becomes ~1e-16 once it is turned, and the pair then counts with an arbitrary Darboux frame
(``f1``, ``f2`` of the round-off, ``f3 = -1``). On SHREC mesh 342 (a bearing) 96 of 9,978
low-scale pairs are exact zeros, ~1e-16 under a rotation, and the next sine is 0.011;
counting them moved 96 SPFH and LS's map to r = 0.983 with its turned copy. Once turned,
the sines of those pairs were 1e-17 to 1.3e-7 (the larger where a PCA normal is fixed by a
near-collinear neighbourhood, eigenvalues 0 and 5e-14 of 3e-5, so it is off by ~1e-7): the
tolerance sits between that and the next sine of the turned mesh (4.3e-3), 77 and 430 times
away (the angle between the line and the normal 6e-4 degrees)."""

HALF_TURN_TOLERANCE = 1e-5
"""``f1`` within this of ``-pi`` (radians) is taken as ``pi``.

**[choice]** ``f1 = atan2(w . n_t, u . n_t)`` of two opposite normals (across a thin wall,
a pair not on the normal's line) is ``-pi`` or ``pi`` by the sign of a zero ``w . n_t``,
which round-off decides once the model is turned; PCL bins them in its first and last bins
of ``f1``. One angle, one bin: the last. The tolerance is :data:`PARALLEL_TOLERANCE`'s (the
error of a PCA normal). Likewise a target normal along ``v`` (``|f2| = 1``) has no angle in
the ``(u, w)`` plane: ``atan2(0, 0) = 0`` on an axis-aligned model, any angle of the
round-off once turned (233 of 88,872 pairs of SHREC mesh 324); where that plane's component
is at most this long, ``f1 = 0``."""


def pair_features(
    p1: np.ndarray, n1: np.ndarray, p2: np.ndarray, n2: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """PCL's ``computePairFeatures`` for many pairs at once.

    Parameters
    ----------
    p1, n1, p2, n2 : (P, 3) float arrays
        Positions and unit normals of the two points of each pair.

    Returns
    -------
    f1 : (P,) float64, angle in radians in (-pi, pi], 0 where it is undefined (see
        :data:`HALF_TURN_TOLERANCE`)
    f2 : (P,) float64 in [-1, 1]
    f3 : (P,) float64 in [-1, 1]
    valid : (P,) bool
        False where PCL rejects the pair (coincident points, or the line
        joining them parallel to the source normal, up to
        :data:`PARALLEL_TOLERANCE`); features are 0 there.
    """
    arrays = [np.ascontiguousarray(a, dtype=np.float64) for a in (p1, n1, p2, n2)]
    features = np.empty((len(arrays[0]), 3))
    valid = np.empty(len(arrays[0]), dtype=np.bool_)
    _pair_features_kernel(*arrays, features, valid)
    return features[:, 0], features[:, 1], features[:, 2], valid


@numba.njit(cache=True, nogil=True)
def _pair_features_kernel(p1, n1, p2, n2, features, valid):  # pragma: no cover - compiled
    for p in range(p1.shape[0]):
        valid[p] = _pair_feature(p1[p], n1[p], p2[p], n2[p], features[p])


@numba.njit(cache=True, nogil=True, inline="always")
def _pair_feature(p1, n1, p2, n2, out):  # pragma: no cover - compiled
    """One pair's ``(f1, f2, f3)`` into ``out`` (zeros if rejected); True if valid.

    The operations and their order are numpy's in the vectorised form this
    replaced (``norm``, ``einsum`` dot products, ``cross``), so every value
    but ``f1`` is bit-identical to it; ``f1`` is libm's ``atan2`` where numpy
    has its own SIMD one (they differ in the last bits, which move a bin only
    for an angle within ~1e-15 of a bin edge, none of which is a special angle).
    """
    d0, d1, d2 = p2[0] - p1[0], p2[1] - p1[1], p2[2] - p1[2]
    distance = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    safe = distance if distance > 0 else 1.0
    angle1 = _dot(n1[0], n1[1], n1[2], d0, d1, d2) / safe
    angle2 = _dot(n2[0], n2[1], n2[2], d0, d1, d2) / safe
    # the source is the point whose normal is closer to the joining line; on a tie (equal
    # normals give |angle1| = |angle2| exactly) PCL keeps p1, whatever the rounding says
    if abs(angle1) < abs(angle2) - TIE_TOLERANCE:
        u, target = n2, n1
        d0, d1, d2 = -d0, -d1, -d2
        f3 = -angle2
    else:
        u, target = n1, n2
        f3 = angle1
    v0 = d1 * u[2] - d2 * u[1]
    v1 = d2 * u[0] - d0 * u[2]
    v2 = d0 * u[1] - d1 * u[0]
    v_norm = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    # |d x u| = distance sin(angle): parallel up to round-off is rejected, as exactly parallel
    if not (distance > 0 and v_norm > PARALLEL_TOLERANCE * distance):
        out[0] = out[1] = out[2] = 0.0
        return False
    v0, v1, v2 = v0 / v_norm, v1 / v_norm, v2 / v_norm
    w0 = u[1] * v2 - u[2] * v1
    w1 = u[2] * v0 - u[0] * v2
    w2 = u[0] * v1 - u[1] * v0
    out[1] = _dot(v0, v1, v2, target[0], target[1], target[2])
    along_w = _dot(w0, w1, w2, target[0], target[1], target[2])
    along_u = _dot(u[0], u[1], u[2], target[0], target[1], target[2])
    f1 = np.arctan2(along_w, along_u)
    # -pi and pi are one angle (opposite normals) in PCL's first and last bins: pi for both;
    # a target normal along v has no angle in the (u, w) plane: 0, atan2(0, 0)
    if along_w * along_w + along_u * along_u <= HALF_TURN_TOLERANCE * HALF_TURN_TOLERANCE:
        f1 = 0.0
    out[0] = np.pi if f1 < HALF_TURN_TOLERANCE - np.pi else f1
    out[2] = f3
    return True


@numba.njit(cache=True, nogil=True, inline="always")
def _dot(a0, a1, a2, b0, b1, b2):  # pragma: no cover - compiled
    """``a . b`` summed as ``np.einsum("ij,ij->i")`` sums 3 terms: ``(a0 b0 + a2 b2) + a1 b1``
    added to a +0 (so never -0). The order and the zero's sign matter: ``atan2(0, -0)`` is pi,
    ``atan2(0, 0)`` is 0."""
    return 0.0 + ((a0 * b0 + a2 * b2) + a1 * b1)


def feature_bins(f1: np.ndarray, f2: np.ndarray, f3: np.ndarray) -> np.ndarray:
    """Bin indices of the three features, as PCL bins them.

    Returns
    -------
    (P, 3) int64 array of bins in ``0..10`` (``f1`` over [-pi, pi], ``f2``
    and ``f3`` over [-1, 1], each in 11 equal bins).
    """
    features = np.ascontiguousarray(np.stack([f1, f2, f3], axis=1), dtype=np.float64)
    bins = np.empty(features.shape, dtype=np.int64)
    _feature_bins_kernel(features, bins)
    return bins


@numba.njit(cache=True, nogil=True)
def _feature_bins_kernel(features, bins):  # pragma: no cover - compiled
    for p in range(features.shape[0]):
        _feature_bins(features[p], bins[p])


@numba.njit(cache=True, nogil=True, inline="always")
def _feature_bins(features, bins):  # pragma: no cover - compiled
    """The three bins of one pair's ``(f1, f2, f3)`` (PCL's binning)."""
    scaled = ((features[0] + np.pi) / (2 * np.pi), (features[1] + 1.0) * 0.5,
              (features[2] + 1.0) * 0.5)
    for a in range(3):
        bins[a] = min(max(int(np.floor(N_BINS * scaled[a])), 0), N_BINS - 1)


def spfh(
    points: np.ndarray,
    normals: np.ndarray,
    hoods: Neighbourhoods,
    *,
    absolute: bool = False,
) -> np.ndarray:
    """Simplified Point Feature Histograms of the neighbourhood centres.

    Parameters
    ----------
    points : (N, 3) float array
    normals : (N, 3) float array, unit length, consistently oriented
    hoods : Neighbourhoods
        One neighbourhood per point (``hoods.centres`` is ``0..N-1``), the
        centre included (PCL's searches return it).
    absolute : bool
        Take the absolute value of the three features before binning, as
        Tasse et al.'s CS code does (its ``computeCustomFPFHs``); only the
        upper halves of the bins are then used.

    Returns
    -------
    (N, 33) float64 array; each valid pair adds ``100 / (n - 1)`` to one bin
    of each sub-histogram, ``n`` the size of the owner's neighbourhood.
    Rows are computed in blocks in threads (:func:`saliency.geometry.over_row_blocks`).
    """
    _check_hoods(points, normals, hoods)
    points, normals = _contiguous(points), _contiguous(normals)
    out = np.empty((len(points), N_FEATURES))
    over_row_blocks(len(points), lambda start, stop: _spfh_rows(
        points, normals, hoods.indptr, hoods.indices, bool(absolute), start, out[start:stop]))
    return out


def _contiguous(values: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(values, dtype=np.float64)


@numba.njit(cache=True, nogil=True)
def _spfh_rows(points, normals, indptr, indices, absolute, start, out
               ):  # pragma: no cover - compiled
    """SPFH of the neighbourhoods ``start..start + len(out) - 1`` (centres = rows) into ``out``."""
    features = np.empty(3)
    bins = np.empty(3, np.int64)
    for row in range(out.shape[0]):
        i = start + row
        for b in range(N_FEATURES):
            out[row, b] = 0.0
        increment = 100.0 / max(float(indptr[i + 1] - indptr[i]) - 1.0, 1.0)
        for m in range(indptr[i], indptr[i + 1]):
            j = indices[m]
            if j == i or not _pair_feature(points[i], normals[i], points[j], normals[j],
                                           features):
                continue
            if absolute:
                for a in range(3):
                    features[a] = abs(features[a])
            _feature_bins(features, bins)
            for a in range(3):
                out[row, a * N_BINS + bins[a]] += increment


def fpfh(
    points: np.ndarray,
    normals: np.ndarray,
    hoods: Neighbourhoods,
    *,
    absolute: bool = False,
    weighting: Weighting = "pcl",
) -> np.ndarray:
    """FPFH descriptor of every point.

    Parameters
    ----------
    points : (N, 3) float array
    normals : (N, 3) float array, unit length, consistently oriented
    hoods : Neighbourhoods
        One neighbourhood per point, centre included (radius or k-nearest).
        The same neighbourhoods serve for the SPFH and for the weighting.
    absolute : bool
        See :func:`spfh` (True reproduces Tasse et al.'s descriptor).
    weighting : {"pcl", "rusu2009"}
        ``"pcl"`` (default): ``sum_{q != p} SPFH(q) / |p - q|^2``, PCL's code.
        ``"rusu2009"``: ``SPFH(p) + 1/k sum_{q != p} SPFH(q) / |p - q|``,
        the paper's formula (``k`` the number of neighbours); not invariant
        to the scale of the input.

    Returns
    -------
    (N, 33) float64 array; each 11-bin sub-histogram sums to 100 (all zeros
    for a point without a valid neighbour). Each point's neighbours are
    summed in increasing index order (as a sparse matrix product sums them).
    """
    if weighting not in ("pcl", "rusu2009"):
        raise ValueError(f"weighting: expected 'pcl' or 'rusu2009', got {weighting!r}")
    simple = spfh(points, normals, hoods, absolute=absolute)
    points = _contiguous(points)
    out = np.empty((len(points), N_FEATURES))

    over_row_blocks(len(points), lambda start, stop: _weighted_rows(
        points, simple, hoods.indptr, hoods.indices, weighting == "pcl", start, out[start:stop]))
    return out


@numba.njit(cache=True, nogil=True)
def _weighted_rows(points, simple, indptr, indices, squared, start, out
                   ):  # pragma: no cover - compiled
    """FPFH of the neighbourhoods ``start..start + len(out) - 1``: the weighting
    (``squared`` PCL's ``1 / d^2``, else Rusu 2009's), then the sub-histogram normalisation."""
    largest = 0
    for row in range(out.shape[0]):
        largest = max(largest, indptr[start + row + 1] - indptr[start + row])
    members = np.empty(largest, indices.dtype)
    for row in range(out.shape[0]):
        i = start + row
        for b in range(N_FEATURES):
            out[row, b] = 0.0
        size = indptr[i + 1] - indptr[i]
        members[:size] = indices[indptr[i]:indptr[i + 1]]
        members[:size].sort()
        others = 0
        for m in range(size):
            j = members[m]
            if j != i and _distance(points, i, j) > 0:
                others += 1
        for m in range(size):
            j = members[m]
            if j == i:
                continue
            distance = _distance(points, i, j)
            if not distance > 0:
                continue
            weight = 1.0 / distance**2 if squared else 1.0 / (distance * max(others, 1))
            for b in range(N_FEATURES):
                out[row, b] += weight * simple[j, b]
        if not squared:
            for b in range(N_FEATURES):
                out[row, b] = out[row, b] + simple[i, b]
        _normalise_row(out[row])


@numba.njit(cache=True, nogil=True, inline="always")
def _distance(points, i, j):  # pragma: no cover - compiled
    d0 = points[i, 0] - points[j, 0]
    d1 = points[i, 1] - points[j, 1]
    d2 = points[i, 2] - points[j, 2]
    return np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)


def normalise_subhistograms(histogram: np.ndarray) -> np.ndarray:
    """Rescale each 11-bin sub-histogram of (N, 33) rows to sum to 100 (zeros stay zeros).

    Each sum is taken as numpy's ``sum`` over the 11 bins takes it (see
    :func:`_normalise_row`), so the result is numpy's
    ``100 * part / part.sum()`` bit for bit.
    """
    out = np.array(histogram, dtype=np.float64, order="C")
    if out.ndim != 2 or out.shape[1] != N_FEATURES:
        raise ValueError(f"histogram: expected an (N, {N_FEATURES}) array, got {out.shape}")
    _normalise_rows(out)
    return out


@numba.njit(cache=True, nogil=True)
def _normalise_rows(histograms):  # pragma: no cover - compiled
    for i in range(histograms.shape[0]):
        _normalise_row(histograms[i])


@numba.njit(cache=True, nogil=True, inline="always")
def _normalise_row(row):  # pragma: no cover - compiled
    """Each 11-bin part of one FPFH row times 100 over its sum, in place (0 if the sum is not > 0).

    The sum is numpy's pairwise summation of 11 values: eight partial sums
    combined as a tree, then the last three added one by one.
    """
    for a in range(3):
        v = row[a * N_BINS:(a + 1) * N_BINS]
        total = (((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7])))
        total = ((total + v[8]) + v[9]) + v[10]
        for b in range(N_BINS):
            v[b] = (100.0 * v[b]) / total if total > 0 else 0.0


def chi_square(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """FLANN's chi-square distance ``sum_k (a_k - b_k)^2 / (a_k + b_k)`` (0/0 terms count 0).

    For non-negative histograms.

    Parameters
    ----------
    a : (M, D) float array
    b : (K, D) float array

    Returns
    -------
    (M, K) float64 array of distances between every row of ``a`` and of ``b``.
    """
    return _chi_square_matrix(
        np.ascontiguousarray(a, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64)
    )


@numba.njit(cache=True, nogil=True)
def _chi_square_matrix(a, b):  # pragma: no cover - compiled
    out = np.empty((a.shape[0], b.shape[0]))
    for i in range(a.shape[0]):
        for j in range(b.shape[0]):
            total = 0.0
            for k in range(a.shape[1]):
                s = a[i, k] + b[j, k]
                if s > 0.0:
                    d = a[i, k] - b[j, k]
                    total += d * d / s
            out[i, j] = total
    return out


def chi_square_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Chi-square distance between matching rows of two (M, D) arrays -> (M,)."""
    rows = np.arange(len(a))
    return chi_square_pairs(a, rows, b, rows)


def chi_square_pairs(
    a: np.ndarray, rows_a: np.ndarray, b: np.ndarray, rows_b: np.ndarray
) -> np.ndarray:
    """Chi-square distance between ``a[rows_a[p]]`` and ``b[rows_b[p]]`` for every pair ``p``.

    Parameters
    ----------
    a : (M, D) float array
    rows_a : (P,) int array of rows of ``a``
    b : (K, D) float array
    rows_b : (P,) int array of rows of ``b``

    Returns
    -------
    (P,) float64 array
    """
    return _chi_square_pairs(
        np.ascontiguousarray(a, dtype=np.float64), np.asarray(rows_a, dtype=np.int64),
        np.ascontiguousarray(b, dtype=np.float64), np.asarray(rows_b, dtype=np.int64),
    )


@numba.njit(cache=True, nogil=True)
def _chi_square_pairs(a, rows_a, b, rows_b):  # pragma: no cover - compiled
    out = np.empty(len(rows_a))
    for p in range(len(rows_a)):
        x = a[rows_a[p]]
        y = b[rows_b[p]]
        total = 0.0
        for k in range(x.shape[0]):
            s = x[k] + y[k]
            if s > 0.0:
                d = x[k] - y[k]
                total += d * d / s
        out[p] = total
    return out


MIN_DENSITY = 6
"""Fewest mean neighbours within the radius (Tasse et al. grow ``r`` until this holds)."""


@dataclass(frozen=True)
class PointSetDescriptors:
    """FPFH of a bare point set, as Tasse et al.'s code computes it.

    See :meth:`saliency.geometry.ShapeGeometry.point_set_fpfh`.

    Attributes
    ----------
    descriptors : (N, 33) float64 array
    normals : (N, 3) float64 array, oriented
    n_neighbours : int
        Mean number of other points within ``radius``.
    radius : float
        Radius actually used (grown until ``n_neighbours >= 6``), point units.
    """

    descriptors: np.ndarray
    normals: np.ndarray
    n_neighbours: int
    radius: float


DENSITY_GROWTH = 1.1
"""Factor the radius grows by, step after step, until :data:`MIN_DENSITY` is reached."""

_DENSITY_PILOT = 4096
"""Points whose nearest neighbours predict the step at which the density is reached."""


def density_neighbours(tree: cKDTree, points: np.ndarray, radius: float) -> tuple[int, float]:
    """Tasse et al.'s neighbourhood size: mean (floored) count of other points within ``radius``.

    ``radius`` grows by 10 % (:data:`DENSITY_GROWTH`) until the count
    reaches :data:`MIN_DENSITY`. The count is monotone in the radius, so the
    first step that reaches it is found from a prediction (the nearest
    neighbours of a strided sample of points) checked against the exact
    counts at that step and the one before, both from one grid
    (:func:`ordered_pairs_within`): the same ``(n, radius)`` as counting at
    every step, in one count instead of one per step.

    Returns
    -------
    n : int
        The mean neighbour count.
    radius : float
        The radius that gave it.
    """
    radii = [float(radius)]  # radius at every step, grown by the same multiplications

    def at(step: int) -> float:
        while len(radii) <= step:
            radii.append(radii[-1] * DENSITY_GROWTH)
        return radii[step]

    counted: dict[int, int] = {}

    def mean_count(step: int) -> int:
        if step not in counted:
            steps = [s for s in (step - 1, step, step + 1) if s >= 0 and s not in counted]
            pairs = ordered_pairs_within(points, [at(s) for s in steps])
            for s, total in zip(steps, pairs, strict=True):
                counted[s] = int((int(total) - len(points)) // len(points))
        return counted[step]

    step = _predicted_density_step(tree, points, at)
    while mean_count(step) < MIN_DENSITY:
        step += 1
    while step > 0 and mean_count(step - 1) >= MIN_DENSITY:
        step -= 1
    return mean_count(step), at(step)


def ordered_pairs_within(points: np.ndarray, radii: list[float]) -> list[int]:
    """Ordered point pairs at most each radius apart, self-pairs included (the sum of the
    ball counts): ``cKDTree.count_neighbors(tree, radii)`` of the tree with itself.

    One scan of a grid counts every radius at once, in blocks of points in
    threads, with the same test as the tree, ``|p - q|^2 <= r^2``.
    """
    grid = in_cell_order(build_grid(points, max(radii)))
    radii = np.asarray(radii, dtype=np.float64)
    arrays = tuple(read_only(a) for a in (grid.points, grid.keys, grid.table, grid.origin,
                                          grid.dims))
    parts = over_row_blocks(len(points), lambda start, stop: _ball_totals(
        *arrays, grid.cell, read_only(radii), start, stop))
    return [int(total) for total in np.sum(parts, axis=0)]


@numba.njit(cache=True, nogil=True)
def _ball_totals(grid_points, keys, table, origin, dims, cell, radii, start, stop
                 ):  # pragma: no cover - compiled
    """Sum over the grid points ``start..stop-1`` of their ball counts at every radius."""
    lo = np.empty(3, np.int64)
    hi = np.empty(3, np.int64)
    squared = radii * radii
    reach = radii.max()
    totals = np.zeros(radii.shape[0], np.int64)
    runs = np.empty((64, 2), np.int64)
    for p in range(start, stop):
        query = grid_points[p]
        n_runs, runs = runs_in_reach(query, reach, keys, table, origin, dims, cell, lo, hi,
                                      runs)
        for run in range(n_runs):
            for q in range(runs[run, 0], runs[run, 1]):
                d2 = squared_distance(grid_points, q, query[0], query[1], query[2])
                for r in range(radii.shape[0]):
                    if d2 <= squared[r]:
                        totals[r] += 1
    return totals


def _predicted_density_step(tree: cKDTree, points: np.ndarray, at) -> int:
    """First step at which the sample's mean count of its ``2 MIN_DENSITY`` nearest others
    within ``at(step)`` reaches :data:`MIN_DENSITY` (a guess, checked by the caller)."""
    k = min(2 * MIN_DENSITY, len(points) - 1)
    sample = points[:: max(1, len(points) // _DENSITY_PILOT)]
    distances = tree.query(sample, k=k + 1, workers=kernel_threads())[0][:, 1:]
    step = 0
    while (distances <= at(step)).sum() < MIN_DENSITY * len(sample):
        step += 1
    return step


def _check_hoods(points: np.ndarray, normals: np.ndarray, hoods: Neighbourhoods) -> None:
    if normals.shape != points.shape:
        raise ValueError(f"normals: expected shape {points.shape}, got {normals.shape}")
    if len(hoods.centres) != len(points) or not np.array_equal(
        hoods.centres, np.arange(len(points))
    ):
        raise ValueError(
            "hoods: expected one neighbourhood per point, centred on points 0..N-1 in order"
        )
