"""Reference histograms and histogram matching (Tasse et al. 2016)."""

from __future__ import annotations

import numpy as np
import pytest

from metrics import match_histogram, reference_histogram

CENTRES = (np.arange(100) + 0.5) / 100
SKEWED = np.exp(-8 * CENTRES) + 0.01  # most mass near 0, like a ground-truth map


def total_variation(values, reference):
    counts, _ = np.histogram(values, bins=len(reference), range=(0.0, 1.0))
    return 0.5 * np.abs(counts / counts.sum() - reference / reference.sum()).sum()


def test_reference_histogram_is_mean_density_of_min_max_scaled_maps():
    rng = np.random.default_rng(0)
    first, second = rng.random(500), rng.random(800) ** 3
    first, second = [(x - x.min()) / np.ptp(x) for x in (first, second)]
    expected = (
        np.histogram(first, bins=10, range=(0, 1))[0] / 500 * 10
        + np.histogram(second, bins=10, range=(0, 1))[0] / 800 * 10
    ) / 2
    # scaling the inputs changes nothing: each map is min-max scaled first
    result = reference_histogram([first * 5 + 2, second], bins=10)
    assert result == pytest.approx(expected)
    assert result.sum() / 10 == pytest.approx(1.0)  # a density on [0, 1]


def test_reference_histogram_rejects_bad_maps():
    with pytest.raises(ValueError, match="no maps"):
        reference_histogram([])
    with pytest.raises(ValueError, match=r"ground_truth_maps\[1\].*constant"):
        reference_histogram([np.arange(5.0), np.ones(5)])
    with pytest.raises(ValueError, match=r"ground_truth_maps\[0\].*NaN"):
        reference_histogram([np.array([0.0, np.nan, 1.0])])
    with pytest.raises(ValueError, match="bins"):
        reference_histogram([np.arange(5.0)], bins=0)


@pytest.mark.parametrize("method", ["tasse", "quantile"])
@pytest.mark.parametrize("reference", [SKEWED, np.ones(100)], ids=["skewed", "flat"])
def test_matched_histogram_equals_reference_at_ten_thousand_vertices(method, reference):
    values = np.random.default_rng(1).random(10_000)
    assert total_variation(match_histogram(values, reference, method=method), reference) < 0.02


@pytest.mark.parametrize("power", [4, 20])
def test_quantile_matching_handles_maps_concentrated_in_one_bin(power):
    values = np.random.default_rng(2).random(10_000) ** power
    matched = match_histogram(values, SKEWED, method="quantile")
    assert total_variation(matched, SKEWED) < 0.02
    # Tasse's scheme interpolates linearly inside the map's own bins and cannot
    # follow a map whose density varies strongly inside one (documented)
    assert total_variation(match_histogram(values, SKEWED), SKEWED) > 0.1


@pytest.mark.parametrize("method", ["tasse", "quantile"])
def test_matching_is_monotone_rank_preserving_and_keeps_ties(method):
    rng = np.random.default_rng(3)
    values = np.round(rng.normal(size=5000), 2)  # many ties
    matched = match_histogram(values, SKEWED, method=method)
    order = np.argsort(values, kind="stable")
    step_in, step_out = np.diff(values[order]), np.diff(matched[order])
    assert np.all(step_out[step_in > 0] > 0)  # strictly increasing where the input is
    assert np.all(step_out[step_in == 0] == 0)  # ties stay tied
    assert matched.min() >= 0.0 and matched.max() <= 1.0


def test_tasse_matching_transcribes_their_code():
    values = np.random.default_rng(4).gamma(2.0, size=3000)
    scaled = (values - values.min()) / np.ptp(values)
    # Tasse et al.: histogram with density, cumsum, interpolate bin edges, interpolate values
    hist, edges = np.histogram(scaled, bins=100, density=True)
    new_edges = np.interp(
        np.insert(hist.cumsum(), 0, 0),
        np.insert((SKEWED / SKEWED.sum() * 100).cumsum(), 0, 0),
        edges,
    )
    expected = np.interp(scaled, edges, new_edges)
    assert match_histogram(values, SKEWED) == pytest.approx(expected, abs=1e-9)


def test_reference_scale_is_irrelevant_and_constant_maps_stay_constant():
    values = np.random.default_rng(5).random(1000)
    assert match_histogram(values, SKEWED * 37) == pytest.approx(match_histogram(values, SKEWED))
    for method in ("tasse", "quantile"):
        assert np.ptp(match_histogram(np.full(20, 0.4), SKEWED, method=method)) == 0


@pytest.mark.parametrize(
    ("reference", "message"),
    [
        (np.array([1.0, -1.0, 1.0]), "negative bins"),
        (np.array([1.0, np.nan]), "NaN"),
        (np.zeros(5), "every bin"),
        (np.ones((2, 2)), "1-D"),
        (np.array([]), "at least one bin"),
    ],
)
def test_bad_reference_is_rejected(reference, message):
    with pytest.raises(ValueError, match=f"reference.*{message}"):
        match_histogram(np.arange(10.0), reference)


def test_unknown_method_and_bad_map():
    with pytest.raises(ValueError, match=r"method.*'nearest'"):
        match_histogram(np.arange(10.0), SKEWED, method="nearest")
    with pytest.raises(ValueError, match=r"saliency.*NaN"):
        match_histogram(np.array([0.0, np.nan]), SKEWED)
