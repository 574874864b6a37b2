"""AUC: Borji's shuffled-negatives AUC of Tasse et al. and the exact ROC AUC."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.metrics import roc_auc_score

from metrics import auc_borji, auc_exact


def borji_reference(values, positives, negatives_per_split, n_thresholds=20):
    """Direct transcription of Tasse et al.'s ``computeROC`` for given negative draws."""
    values = (values - values.min()) / (values.max() - values.min())
    at_positives = values[np.unique(positives)]
    total = 0.0
    for negatives in negatives_per_split:
        at_negatives = values[negatives]
        thresholds = np.linspace(0, max(at_negatives.max(), at_positives.max()), n_thresholds)
        fpr = [1.0] + [np.mean(at_negatives >= t) for t in thresholds] + [0.0]
        tpr = [1.0] + [np.mean(at_positives >= t) for t in thresholds] + [0.0]
        total += -np.trapezoid(tpr, fpr)
    return total / len(negatives_per_split)


def planted_problem(n_vertices=20_000, n_positives=400, shift=1.0, seed=3):
    rng = np.random.default_rng(seed)
    values = rng.normal(size=n_vertices)
    positives = rng.choice(n_vertices, n_positives, replace=False)
    values[positives] += shift
    return values, positives


def test_auc_exact_equals_sklearn_with_ties():
    rng = np.random.default_rng(0)
    values = np.round(rng.random(3000), 1)  # 11 distinct values: many ties
    positives = rng.choice(3000, 200, replace=False)
    values[positives[:100]] += 0.2
    labels = np.zeros(3000)
    labels[positives] = 1
    assert auc_exact(values, positives) == pytest.approx(roc_auc_score(labels, values), abs=1e-12)


def test_auc_exact_ignores_duplicate_positives_and_is_rank_invariant():
    values, positives = planted_problem(n_vertices=2000, n_positives=50)
    base = auc_exact(values, positives)
    assert auc_exact(values, np.concatenate([positives, positives[:10]])) == base
    assert auc_exact(np.exp(3 * values), positives) == pytest.approx(base, abs=1e-12)


def test_auc_borji_matches_transcription_of_tasse_code():
    values, positives = planted_problem(n_vertices=3000, n_positives=60)
    draws = np.random.default_rng(7).integers(0, 3000, size=(100, 60))
    expected = borji_reference(values, positives, draws)
    assert auc_borji(values, positives, seed=7) == pytest.approx(expected, abs=1e-12)


def test_auc_borji_converges_to_its_expectation():
    values, positives = planted_problem()
    values[positives[0]] = values.max() + 1.0  # the maximum is a positive: fixed thresholds
    scaled = (values - values.min()) / np.ptp(values)
    thresholds = np.linspace(0, 1, 20)
    # expected FPR at a threshold = share of all vertices above it (negatives are uniform)
    fpr = np.r_[1.0, [np.mean(scaled >= t) for t in thresholds], 0.0]
    tpr = np.r_[1.0, [np.mean(scaled[positives] >= t) for t in thresholds], 0.0]
    expectation = -np.trapezoid(tpr, fpr)
    many = auc_borji(values, positives, n_splits=4000, seed=1)
    assert abs(many - expectation) < 0.002
    assert abs(auc_borji(values, positives, seed=1) - expectation) < 0.01


@pytest.mark.parametrize("shift", [0.0, 0.5, 1.0, 2.0])
def test_auc_borji_close_to_exact_auc(shift):
    values, positives = planted_problem(shift=shift)
    assert abs(auc_borji(values, positives) - auc_exact(values, positives)) < 0.02


def test_perfect_and_constant_maps():
    positives = np.arange(0, 5000, 100)
    perfect = np.zeros(5000)
    perfect[positives] = 1.0
    assert auc_borji(perfect, positives) > 0.95
    assert auc_exact(perfect, positives) == 1.0
    constant = np.full(5000, 0.3)
    assert auc_borji(constant, positives) == 0.5
    assert auc_exact(constant, positives) == 0.5


def test_auc_borji_invariant_to_positive_affine_maps_only():
    values, positives = planted_problem(n_vertices=5000, n_positives=100)
    base = auc_borji(values, positives)
    assert auc_borji(3.0 * values - 7.0, positives) == pytest.approx(base, abs=1e-12)
    # thresholds are evenly spaced in value, so a non-linear increasing map changes the score
    assert abs(auc_borji(np.exp(4 * values), positives) - base) > 0.05
    assert auc_exact(np.exp(4 * values), positives) == pytest.approx(auc_exact(values, positives))


def test_auc_borji_is_seeded():
    values, positives = planted_problem(n_vertices=5000, n_positives=100)
    assert auc_borji(values, positives, seed=5) == auc_borji(values, positives, seed=5)
    assert auc_borji(values, positives, seed=5) != auc_borji(values, positives, seed=6)


@pytest.mark.parametrize("fn", [auc_borji, auc_exact])
@pytest.mark.parametrize(
    ("values", "positives", "message"),
    [
        (np.array([0.1, np.nan, 0.3]), [0], "saliency.*NaN"),
        (np.array([0.1, 0.2, 0.3]), [], "positives.*no vertex"),
        (np.array([0.1, 0.2, 0.3]), [3], "positives.*out of range"),
        (np.array([0.1, 0.2, 0.3]), [-1], "positives.*out of range"),
        (np.array([0.1, 0.2, 0.3]), [0.5], "positives.*whole numbers"),
        (np.array([0.1]), [0], "saliency.*at least 2"),
        (np.ones((3, 2)), [0], "saliency.*1-D"),
    ],
)
def test_bad_input_is_named(fn, values, positives, message):
    with pytest.raises(ValueError, match=message):
        fn(values, positives)


def test_auc_exact_needs_negatives_and_borji_needs_splits():
    with pytest.raises(ValueError, match="no negatives"):
        auc_exact(np.array([0.1, 0.2]), [0, 1])
    with pytest.raises(ValueError, match="n_splits"):
        auc_borji(np.array([0.1, 0.2]), [0], n_splits=0)
