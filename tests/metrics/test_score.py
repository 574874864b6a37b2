"""score(): every metric of one map, matched and raw, with the keys the runner relies on."""

from __future__ import annotations

import numpy as np
import pytest

from metrics import (
    SCORE_KEYS,
    auc_borji,
    auc_exact,
    lcc,
    match_histogram,
    nss,
    nss_per_participant,
    score,
)

CENTRES = (np.arange(100) + 0.5) / 100
REFERENCE = np.exp(-8 * CENTRES) + 0.01


@pytest.fixture(scope="module")
def problem():
    rng = np.random.default_rng(0)
    truth = rng.random(4000) ** 6
    saliency = truth + 0.3 * rng.random(4000)
    participants = [rng.choice(4000, 12, replace=False) for _ in range(5)]
    positives = np.concatenate(participants)
    return saliency, truth, positives, participants


def test_keys_are_exactly_the_contract(problem):
    saliency, truth, positives, participants = problem
    assert tuple(score(saliency, truth, positives, REFERENCE)) == SCORE_KEYS
    with_participants = score(saliency, truth, positives, REFERENCE, participants=participants)
    assert set(with_participants) == {*SCORE_KEYS, "nss_per_participant"}
    assert SCORE_KEYS == (
        "auc",
        "nss",
        "lcc",
        "auc_raw",
        "nss_raw",
        "lcc_raw",
        "auc_exact",
        "lcc_abs",
    )


def test_matched_and_raw_values_come_from_the_metric_functions(problem):
    saliency, truth, positives, participants = problem
    result = score(saliency, truth, positives, REFERENCE, participants=participants, seed=4)
    matched = match_histogram(saliency, REFERENCE)
    assert result["auc"] == auc_borji(matched, positives, seed=4)
    assert result["nss"] == pytest.approx(nss(matched, positives))
    assert result["lcc"] == pytest.approx(lcc(matched, truth))  # the ground truth is not matched
    assert result["auc_raw"] == auc_borji(saliency, positives, seed=4)
    assert result["nss_raw"] == pytest.approx(nss(saliency, positives))
    assert result["lcc_raw"] == pytest.approx(lcc(saliency, truth))
    assert result["auc_exact"] == pytest.approx(auc_exact(saliency, positives))  # ranks kept
    assert result["lcc_abs"] == abs(result["lcc"])
    assert result["nss_per_participant"] == pytest.approx(
        nss_per_participant(matched, participants)
    )
    assert result["lcc"] != pytest.approx(result["lcc_raw"])  # matching does change LCC


def test_without_reference_matched_equals_raw(problem):
    saliency, truth, positives, _ = problem
    result = score(saliency, truth, positives)
    for key in ("auc", "nss", "lcc"):
        assert result[key] == result[f"{key}_raw"]


def test_match_ground_truth_and_quantile_option(problem):
    saliency, truth, positives, _ = problem
    result = score(
        saliency, truth, positives, REFERENCE, match_ground_truth=True, matching="quantile"
    )
    matched = match_histogram(saliency, REFERENCE, method="quantile")
    matched_truth = match_histogram(truth, REFERENCE, method="quantile")
    assert result["lcc"] == pytest.approx(lcc(matched, matched_truth))
    assert result["lcc_raw"] == pytest.approx(lcc(saliency, truth))


def test_affine_rescaling_of_the_map_changes_nothing(problem):
    saliency, truth, positives, _ = problem
    base = score(saliency, truth, positives, REFERENCE)
    assert score(4.0 * saliency + 1.0, truth, positives, REFERENCE) == pytest.approx(base)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((np.ones(5), np.ones(4), [0]), "saliency has 5 values but ground_truth has 4"),
        ((np.array([0, 1, np.nan]), np.ones(3), [0]), "saliency.*NaN"),
        ((np.ones(3), np.array([0, np.inf, 1]), [0]), "ground_truth.*NaN"),
        ((np.arange(3.0), np.arange(3.0), []), "positives.*no vertex"),
        ((np.arange(3.0), np.arange(3.0), [7]), "positives.*out of range"),
        ((np.ones(1), np.ones(1), [0]), "saliency.*at least 2"),
    ],
)
def test_bad_input_is_named(args, message):
    with pytest.raises(ValueError, match=message):
        score(*args)


def test_bad_reference_and_participants_are_named(problem):
    saliency, truth, positives, _ = problem
    with pytest.raises(ValueError, match=r"reference.*negative"):
        score(saliency, truth, positives, -REFERENCE)
    with pytest.raises(ValueError, match=r"participants\[0\].*out of range"):
        score(saliency, truth, positives, participants=[[4000]])


def test_quantile_matched_scores_ignore_any_increasing_transform(problem):
    # Tasse's Borji AUC thresholds values, so on a raw map it changes under a
    # non-affine increasing transform; exact quantile matching depends on
    # ranks only, so every matched score (AUC included) must not change.
    saliency, truth, positives, _ = problem
    plain = score(saliency, truth, positives, REFERENCE, matching="quantile")
    warped = score(np.exp(5 * saliency) ** 3, truth, positives, REFERENCE, matching="quantile")
    for key in ("auc", "nss", "lcc", "auc_exact"):
        assert warped[key] == pytest.approx(plain[key], abs=1e-12), key
    assert abs(warped["auc_raw"] - plain["auc_raw"]) > 1e-3
