"""The shared distinctness kernel (LS, Leifman): bit-identical to the direct loop it replaces."""

from __future__ import annotations

import numpy as np
import pytest

from saliency.peers._distinctness import distinctness


def direct(points, descriptors, reference, n_similar, alpha, metric):
    """The definition, term by term in bin order, the smallest summed in increasing order."""
    ref_points, ref_descriptors = points[reference], descriptors[reference]
    means = np.empty(len(points))
    for i in range(len(points)):  # a reference implementation: one row at a time
        delta = np.zeros(len(reference))
        for k in range(descriptors.shape[1]):
            h, b = descriptors[i, k], ref_descriptors[:, k]
            if metric == "euclidean":
                delta += (h - b) * (h - b)
            else:
                with np.errstate(divide="ignore", invalid="ignore"):
                    delta += np.where(h + b > 0.0, (h - b) * (h - b) / (h + b), 0.0)
        if metric == "euclidean":
            delta = np.sqrt(delta)
        gap = ref_points - points[i]
        squared = gap[:, 0] * gap[:, 0] + gap[:, 1] * gap[:, 1] + gap[:, 2] * gap[:, 2]
        distance = delta / (1.0 + alpha * np.sqrt(squared))
        distance[reference == i] = np.inf
        total = 0.0
        for value in np.sort(distance)[:n_similar]:
            total += value
        means[i] = total / n_similar
    return 1.0 - np.exp(-means)


def sparse_histograms(rng, n, bins=33, keep=0.15):
    """Histograms of mass 1 with most bins zero, some rows repeated (ties, zero distances)."""
    values = rng.random((n, bins)) * (rng.random((n, bins)) < keep)
    values[:, 0] += 1e-3  # no empty row
    values[n // 2:n // 2 + n // 8] = values[0]  # identical descriptors: chi2 = 0
    return values / values.sum(axis=1, keepdims=True)


@pytest.mark.parametrize("metric", ["chi2", "euclidean"])
@pytest.mark.parametrize("n_similar", [1, 7, 40])
def test_bit_identical_to_the_direct_loop(metric, n_similar):
    rng = np.random.default_rng(3)
    n = 300
    points = rng.normal(size=(n, 3))
    descriptors = sparse_histograms(rng, n) if metric == "chi2" else rng.normal(size=(n, 5))
    reference = np.sort(rng.choice(n, size=120, replace=False))
    got = distinctness(points, descriptors, reference, n_similar, 3.0, metric)
    want = direct(points, descriptors, reference, n_similar, 3.0, metric)
    np.testing.assert_array_equal(got, want)


def test_rows_whose_smallest_are_ties_or_zeros():
    # every descriptor equal: every dissimilarity is 0, so every distinctness is 0
    rng = np.random.default_rng(0)
    points = rng.normal(size=(50, 3))
    same = np.tile(sparse_histograms(rng, 1), (50, 1))
    assert not distinctness(points, same, np.arange(50), 5, 3.0).any()
    # two descriptor values on a grid of equal gaps: many exact ties among the smallest
    points = np.column_stack([np.arange(60.0), np.zeros(60), np.zeros(60)]) % 4
    descriptors = np.where(np.arange(60)[:, None] % 2 == 0, [[1.0, 0.0]], [[0.5, 0.5]])
    for metric in ("chi2", "euclidean"):
        got = distinctness(points, descriptors, np.arange(0, 60, 2), 9, 1.0, metric)
        want = direct(points, descriptors, np.arange(0, 60, 2), 9, 1.0, metric)
        np.testing.assert_array_equal(got, want)


def test_nan_descriptors_take_the_direct_path():
    rng = np.random.default_rng(1)
    points = rng.normal(size=(40, 3))
    descriptors = rng.normal(size=(40, 3))
    descriptors[5, 1] = np.nan
    got = distinctness(points, descriptors, np.arange(40), 4, 3.0, "euclidean")
    assert np.isnan(got).sum() == 1 and np.isnan(got[5])
    clean = np.delete(np.arange(40), 5)
    np.testing.assert_array_equal(
        got[clean], direct(points, descriptors, np.arange(40), 4, 3.0, "euclidean")[clean])


def test_unknown_metric_is_refused():
    with pytest.raises(ValueError, match="metric"):
        distinctness(np.zeros((4, 3)), np.zeros((4, 2)), np.arange(4), 1, 1.0, "cosine")


def test_rows_with_enough_equal_references_are_found_by_counting():
    from saliency.peers._distinctness import _duplicated_rows

    rng = np.random.default_rng(5)
    descriptors = sparse_histograms(rng, 200)  # rows 100..124 equal row 0
    descriptors[110, 3] = np.nan  # a repeated row that is not finite: never a shortcut
    reference = np.sort(rng.choice(200, size=80, replace=False))
    equal = (descriptors[:, None, :] == descriptors[None, reference, :]).all(axis=2)
    equal[reference, np.arange(len(reference))] = False  # a point is not its own reference
    for n_similar in (1, 3, 8, 50):
        want = (equal.sum(axis=1) >= n_similar) & np.isfinite(descriptors).all(axis=1)
        np.testing.assert_array_equal(_duplicated_rows(descriptors, reference, n_similar), want)
    assert _duplicated_rows(descriptors, reference, 3).any()
