"""Goferman-style distinctness against a reference set, shared by LS and Leifman et al.

``D(p_i) = 1 - exp(-mean of the L smallest d(p_i, p_j))`` over reference
points ``j != i``, ``d(p_i, p_j) = δ(h_i, h_j) / (1 + alpha |p_i - p_j|)``,
``δ`` the chi-square distance of two histograms (LS, :mod:`._shtrom`) or the
Euclidean distance of two descriptors (Leifman et al., :mod:`._leifman`).

One numba kernel over blocks of query rows in threads (``nogil``); each row
is computed on its own, so the result is the same for any number of threads.
A row whose descriptor (the same bits) is that of ``L`` references other
than its own point has ``L`` dissimilarities of exactly 0: its mean is 0 and
it costs nothing (found by hashing the rows, then comparing them; 54 % of
LS's low-scale rows on SHREC mesh 336, whose flat regions have equal FPFH).
Any other row costs three passes over the ``M`` references, each vectorised:

* ``δ``. Chi-square terms of a query bin that is zero,
  ``(0 - b)² / (0 + b)``, depend on the reference only: they are computed
  once per call, and a query's zero bins (86 % of the FPFH bins at LS's low
  scale on SHREC mesh 336) cost an addition, not a division; bins that are
  zero in every reference add exact zeros and are skipped;
* the spatial discount ``δ / (1 + alpha |p_i - p_j|)``;
* the ``L`` smallest: a threshold ``t`` with ``L <= #{d <= t} <= 1.125 L + 4``
  is found by counting passes (galloping from the previous row's ``L``-th
  value, then bisecting on the bit patterns, which order non-negative
  floats), the values under it are gathered and bucket-sorted (counting
  sort on ``d / max d``, then insertion sort) and the first ``L`` summed in
  increasing order. A row whose ``L``-th smallest is 0 sums to 0 at once.

Every term, and every sum, is taken in the same order and with the same
operations as the direct loop (bins in order, the ``L`` smallest values in
increasing order), so the maps are bit-identical to it; rows with NaN or
negative values, or with too many ties at the threshold, take the direct
``np.partition`` path.
"""

from __future__ import annotations

import numba
import numpy as np

from saliency.geometry import over_row_blocks, read_only

_INF_BITS = np.int64(0x7FF0000000000000)
"""Bit pattern of ``+inf``; non-negative floats are ordered as their int64 bit patterns."""
_ONE_BITS = np.int64(0x3FF0000000000000)
"""Bit pattern of 1.0, the first row's guess of its ``L``-th smallest value."""
_FIRST_STEP = np.int64(1) << 48
"""First galloping step of the threshold, in bit patterns: 1/16 of a binade (~4 %)."""


def distinctness(
    points: np.ndarray,
    descriptors: np.ndarray,
    reference: np.ndarray,
    n_similar: int,
    alpha: float,
    metric: str = "chi2",
) -> np.ndarray:
    """``1 - exp(-mean of the n_similar smallest d(p_i, p_j))`` over reference points ``j != i``.

    ``d(p_i, p_j) = δ(h_i, h_j) / (1 + alpha |p_i - p_j|)``; see the module
    docstring for how it is computed.

    Parameters
    ----------
    points : (N, 3) float array, in units of ``R``
    descriptors : (N, D) float array (FPFH: D = 33)
    reference : (M,) int array, indices of the reference points, M > n_similar
    n_similar : int
    alpha : float
        Weight of the spatial distance, >= 0.
    metric : {"chi2", "euclidean"}
        The descriptor distance ``δ``: chi-square (LS's histograms) or
        Euclidean (Leifman et al.'s PCA-reduced spin images).

    Returns
    -------
    (N,) float64 array in [0, 1)
    """
    if metric not in ("chi2", "euclidean"):
        raise ValueError(f"metric: expected 'chi2' or 'euclidean', got {metric!r}")
    points = np.ascontiguousarray(points, dtype=np.float64)
    descriptors = np.ascontiguousarray(descriptors, dtype=np.float64)
    reference = np.asarray(reference, dtype=np.int64)
    # reference coordinates and descriptors by column, so the kernel runs along the references
    ref_points = np.ascontiguousarray(points[reference].T)
    ref_descriptors = np.ascontiguousarray(descriptors[reference].T)
    if metric == "euclidean":  # the chi-square's zero-bin terms are not used
        zero_terms, zero_used = np.zeros((0, 0)), np.zeros(0, dtype=bool)
    else:
        zero_terms = _zero_bin_terms(ref_descriptors)
        zero_used = (zero_terms != 0.0).any(axis=1)
    means = np.empty(len(points))
    points, descriptors, ref_points, ref_descriptors, zero_terms, zero_used, reference = (
        read_only(a) for a in (points, descriptors, ref_points, ref_descriptors, zero_terms,
                               zero_used, reference))
    # alpha >= 0: a discount >= 1, so an equal descriptor gives a dissimilarity of exactly 0
    duplicated = (_duplicated_rows(descriptors, reference, int(n_similar)) if alpha >= 0
                  else np.zeros(len(points), dtype=bool))
    over_row_blocks(len(points), lambda start, stop: _mean_smallest_dissimilarities(
        points, descriptors, start, stop, ref_points, ref_descriptors, zero_terms, zero_used,
        reference, float(alpha), int(n_similar), metric == "euclidean", duplicated, means))
    return 1.0 - np.exp(-means)


def _duplicated_rows(descriptors: np.ndarray, reference: np.ndarray, n_similar: int
                     ) -> np.ndarray:
    """(N,) bool: rows whose descriptor (finite, the same bits) is that of at least
    ``n_similar`` references other than the row's own point.

    Their ``n_similar`` smallest dissimilarities are exact zeros (every term
    of ``δ`` is), so their mean is 0 without computing the row. **[choice]**
    Flat regions make many: 54 % of the rows at LS's low scale on SHREC mesh 336.
    """
    keys = _row_keys(descriptors)
    order = np.argsort(keys[reference], kind="stable")
    sorted_keys = keys[reference][order]
    first = np.searchsorted(sorted_keys, keys, side="left")
    last = np.searchsorted(sorted_keys, keys, side="right")
    # only keys shared by n_similar references can qualify
    candidates = np.flatnonzero(last - first >= n_similar)
    out = np.zeros(len(descriptors), dtype=bool)
    _count_duplicates(descriptors, reference, read_only(reference[order]), candidates, first,
                      last, n_similar, out)
    return out


@numba.njit(cache=True, nogil=True)
def _row_keys(descriptors):  # pragma: no cover - compiled
    """A 64-bit hash of the bits of every row (-1 for a row with a value that is not finite)."""
    keys = np.empty(descriptors.shape[0], np.int64)
    bits = descriptors.view(np.uint64) if descriptors.shape[0] > 0 else np.zeros(
        (0, descriptors.shape[1]), np.uint64)
    for i in range(descriptors.shape[0]):
        key = np.uint64(1469598103934665603)
        finite = True
        for k in range(descriptors.shape[1]):
            finite = finite and np.isfinite(descriptors[i, k])
            key = (key ^ bits[i, k]) * np.uint64(1099511628211)
            key ^= key >> np.uint64(29)
        keys[i] = np.int64(key >> np.uint64(1)) if finite else -1
    return keys


@numba.njit(cache=True, nogil=True)
def _count_duplicates(descriptors, reference, sorted_reference, candidates, first, last,
                      n_similar, out):  # pragma: no cover - compiled
    """``out[i] = True`` for the candidate rows with ``n_similar`` references other than
    ``i`` of the same bits, among the references ``sorted_reference[first[i]:last[i]]``."""
    bits = descriptors.view(np.uint64)
    for c in range(candidates.shape[0]):
        i = candidates[c]
        found = 0
        for r in range(first[i], last[i]):
            j = sorted_reference[r]
            if j == i:
                continue
            same = True
            for k in range(descriptors.shape[1]):
                if bits[i, k] != bits[j, k]:
                    same = False
                    break
            found += same
            if found >= n_similar:
                out[i] = np.isfinite(descriptors[i]).all()
                break


def _zero_bin_terms(ref_descriptors: np.ndarray) -> np.ndarray:
    """(D, M) chi-square terms ``(0 - b)² / (0 + b)`` of a zero query bin (0 where ``b <= 0``)."""
    total = 0.0 + ref_descriptors
    gap = 0.0 - ref_descriptors
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(total > 0.0, gap * gap / np.where(total > 0.0, total, 1.0), 0.0)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _mean_smallest_dissimilarities(
    points, descriptors, start, stop, ref_points, ref_descriptors, zero_terms, zero_used,
    reference, alpha, n_similar, euclidean, duplicated, out,
):  # pragma: no cover - compiled
    """Mean of the ``n_similar`` smallest ``δ(h_i, h_j) / (1 + alpha |p_i - p_j|)`` over
    references ``j != i``, for queries ``start..stop-1``, into ``out[start:stop]``.

    ``ref_points`` (3, M) and ``ref_descriptors`` (D, M) hold the references
    by column; ``zero_terms`` (D, M) are the chi-square terms of a zero query
    bin, ``zero_used`` (D,) whether a bin has any nonzero one; ``duplicated``
    (N,) the rows with ``n_similar`` references of the same descriptor
    (:func:`_duplicated_rows`), whose mean is 0.
    """
    m = reference.shape[0]
    delta = np.empty(m)
    distance = np.empty(m)
    candidates = np.empty(m)
    ordered = np.empty(m)
    guess = _ONE_BITS
    for i in range(start, stop):
        if duplicated[i]:  # n_similar exact zeros
            out[i] = 0.0
            continue
        if euclidean:
            _euclidean_row(descriptors[i], ref_descriptors, delta)
        else:
            _chi2_row(descriptors[i], ref_descriptors, zero_terms, zero_used, delta)
        _discounted_row(points[i], ref_points, alpha, delta, reference, i, distance)
        total, guess = _sum_smallest(distance, n_similar, guess, candidates, ordered)
        out[i] = total / n_similar


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _chi2_row(h, ref_descriptors, zero_terms, zero_used, out):  # pragma: no cover - compiled
    """``out[j] = sum over the bins k in order of (h_k - b_kj)² / (h_k + b_kj)``.

    A term is 0 where ``h_k + b_kj <= 0``.
    """
    out[:] = 0.0
    m = out.shape[0]
    for k in range(h.shape[0]):
        hk = h[k]
        if hk == 0.0:
            # the precomputed terms; adding exact zeros (b = 0 in every reference) changes nothing
            if zero_used[k]:
                row = zero_terms[k]
                for j in range(m):
                    out[j] += row[j]
        else:
            row = ref_descriptors[k]
            for j in range(m):
                s = hk + row[j]
                d = hk - row[j]
                out[j] += d * d / s if s > 0.0 else 0.0


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _euclidean_row(h, ref_descriptors, out):  # pragma: no cover - compiled
    """``out[j] = sqrt(sum over k in order of (h_k - b_kj)²)``."""
    out[:] = 0.0
    m = out.shape[0]
    for k in range(h.shape[0]):
        hk = h[k]
        row = ref_descriptors[k]
        for j in range(m):
            d = hk - row[j]
            out[j] += d * d
    for j in range(m):
        out[j] = np.sqrt(out[j])


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _discounted_row(p, ref_points, alpha, delta, reference, i, out):  # pragma: no cover
    """``out[j] = delta[j] / (1 + alpha |p - r_j|)``, ``inf`` where ``reference[j] == i``."""
    x, y, z = p[0], p[1], p[2]
    rx, ry, rz = ref_points[0], ref_points[1], ref_points[2]
    for j in range(out.shape[0]):
        dx = x - rx[j]
        dy = y - ry[j]
        dz = z - rz[j]
        out[j] = delta[j] / (1.0 + alpha * np.sqrt(dx * dx + dy * dy + dz * dz))
    for j in range(out.shape[0]):
        if reference[j] == i:
            out[j] = np.inf


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _count_at_most(bits, t):  # pragma: no cover - compiled
    """Number of entries of ``bits`` that are <= ``t``."""
    count = 0
    for j in range(bits.shape[0]):
        count += bits[j] <= t
    return count


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _sum_smallest(values, k, guess, candidates, ordered):  # pragma: no cover - compiled
    """``(sum of the k smallest values in increasing order, next guess)``.

    ``guess`` is the bit pattern of the previous row's ``k``-th smallest
    value, where the threshold search starts; ``candidates`` and
    ``ordered`` are work arrays of ``len(values)``.
    """
    m = values.shape[0]
    usable = 0
    zeros = 0
    for j in range(m):
        v = values[j]
        usable += v >= 0.0  # false for NaN
        zeros += v <= 0.0
    if usable == m and zeros >= k:
        return 0.0, guess  # the k smallest are zeros
    if usable == m:
        bits = values.view(np.int64)
        cap = k + k // 8 + 4
        lo, hi = np.int64(0), _INF_BITS  # count(<= lo) < k <= count(<= hi)
        t = guess if 0 < guess < _INF_BITS else _ONE_BITS
        count = _count_at_most(bits, t)
        step = _FIRST_STEP
        if count < k:  # gallop up
            lo = t
            while True:
                t = min(lo + step, _INF_BITS)
                count = _count_at_most(bits, t)
                if count >= k:
                    hi = t
                    break
                lo = t
                step *= 2
        elif count > cap:  # gallop down
            hi = t
            while True:
                t = max(hi - step, np.int64(0))
                count = _count_at_most(bits, t)
                if count <= cap:
                    if count < k:
                        lo = t
                    break
                hi = t
                step *= 2
        while count < k or count > cap:  # bisect
            if hi - lo <= 1:  # ties at hi
                t = hi
                count = _count_at_most(bits, t)
                break
            t = lo + (hi - lo) // 2
            count = _count_at_most(bits, t)
            if count < k:
                lo = t
            elif count > cap:
                hi = t
        if count <= 4 * k:
            n = 0
            for j in range(m):
                candidates[n] = values[j]
                n += bits[j] <= t
            _bucket_sort(candidates, n, ordered)
            total = 0.0
            for r in range(k):
                total += ordered[r]
            return total, ordered[k - 1:k].view(np.int64)[0]
    smallest = np.sort(np.partition(values, k - 1)[:k])
    total = 0.0
    for v in smallest:
        total += v
    return total, guess


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _bucket_sort(values, n, out):  # pragma: no cover - compiled
    """``values[:n]`` (finite, >= 0) in increasing order into ``out[:n]``.

    A counting sort into ``n`` buckets of ``v / max v`` (monotone in ``v``,
    so the buckets are in order), then an insertion sort of the nearly
    sorted result.
    """
    top = 0.0
    for a in range(n):
        top = max(top, values[a])
    scale = n / top if top > 0.0 else 0.0
    starts = np.zeros(n + 1, np.int64)
    bucket = np.empty(n, np.int64)
    for a in range(n):
        x = values[a] * scale
        b = np.int64(x) if x < n - 1 else n - 1
        bucket[a] = b
        starts[b + 1] += 1
    for b in range(n):
        starts[b + 1] += starts[b]
    for a in range(n):
        b = bucket[a]
        out[starts[b]] = values[a]
        starts[b] += 1
    for a in range(1, n):
        v = out[a]
        b = a
        while b > 0 and out[b - 1] > v:
            out[b] = out[b - 1]
            b -= 1
        out[b] = v
