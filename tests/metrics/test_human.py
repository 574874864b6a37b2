"""The human baseline HS (1 vs all) on small synthetic cases with known participants."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from metrics import (
    SCORE_KEYS,
    auc_exact,
    human_one_vs_all,
    lcc,
    match_histogram,
    saliency_from_points,
    score,
)

CENTRES = (np.arange(100) + 0.5) / 100
REFERENCE = np.exp(-8 * CENTRES) + 0.01


@pytest.fixture(scope="module")
def sphere():
    return trimesh.creation.icosphere(subdivisions=3)  # 642 vertices


def poles_and_equator(sphere):
    vertices = sphere.vertices
    north, south = int(np.argmax(vertices[:, 2])), int(np.argmin(vertices[:, 2]))
    east = int(np.argmax(vertices[:, 0]))
    return north, south, east


def test_identical_participants_agree_perfectly(sphere):
    chosen = list(poles_and_equator(sphere))
    result = human_one_vs_all(sphere, [chosen] * 4, reference=REFERENCE)
    assert set(result) == {*SCORE_KEYS, "nss_per_participant"}
    # every prediction equals its ground truth, and peaks exactly at the positives
    assert result["lcc"] == pytest.approx(1.0)
    assert result["lcc_raw"] == pytest.approx(1.0)
    assert result["auc_exact"] == 1.0
    assert result["auc"] > 0.95
    assert result["nss"] > 5


def test_disjoint_participants_disagree(sphere):
    north, south, east = poles_and_equator(sphere)
    participants = [[north], [south], [east]]
    result = human_one_vs_all(sphere, participants, sigma=0.1)
    assert result["lcc"] < 0
    assert result["nss"] < 0
    # the others' vertices all score 0 in u's map: they tie with the far vertices
    assert result["auc_exact"] < 0.5


def test_matches_a_direct_loop_over_participants(sphere):
    rng = np.random.default_rng(0)
    participants = [rng.choice(len(sphere.vertices), 4, replace=False) for _ in range(4)]
    participants[1][:2] = participants[0][:2]  # some agreement
    result = human_one_vs_all(sphere, participants, reference=REFERENCE, seed=3)
    seeds = np.random.SeedSequence(3).generate_state(len(participants))
    rows = []
    for u in range(len(participants)):
        others = participants[:u] + participants[u + 1 :]
        prediction = saliency_from_points(sphere, [participants[u]])
        truth = saliency_from_points(sphere, others)
        rows.append(
            score(
                prediction,
                truth,
                np.concatenate(others),
                REFERENCE,
                participants=others,
                seed=int(seeds[u]),
                match_ground_truth=True,
            )
        )
    for key in result:
        assert result[key] == pytest.approx(np.mean([row[key] for row in rows])), key


def test_custom_metric_functions_get_matched_maps(sphere):
    rng = np.random.default_rng(1)
    participants = [rng.choice(len(sphere.vertices), 5, replace=False) for _ in range(3)]
    metric_fns = {
        "lcc": lambda prediction, truth, positives: lcc(prediction, truth),
        "auc_exact": lambda prediction, truth, positives: auc_exact(prediction, positives),
    }
    result = human_one_vs_all(sphere, participants, metric_fns, reference=REFERENCE)
    assert set(result) == {"lcc", "auc_exact"}
    expected = []
    for u in range(3):
        others = participants[:u] + participants[u + 1 :]
        prediction = match_histogram(saliency_from_points(sphere, [participants[u]]), REFERENCE)
        truth = match_histogram(saliency_from_points(sphere, others), REFERENCE)
        expected.append(lcc(prediction, truth))
    assert result["lcc"] == pytest.approx(np.mean(expected))


def test_needs_two_non_empty_participants(sphere):
    with pytest.raises(ValueError, match="at least two participants"):
        human_one_vs_all(sphere, [[0, 1]])
    with pytest.raises(ValueError, match=r"participants\[1\].*no vertex"):
        human_one_vs_all(sphere, [[0], []])
    with pytest.raises(ValueError, match=r"participants\[0\].*out of range"):
        human_one_vs_all(sphere, [[642], [1]])


@pytest.mark.parametrize("predictor", ["one", "others"])
def test_distribution_metrics_match_a_direct_loop(sphere, predictor):
    from metrics import DISTRIBUTION_METRICS, distribution_scores, emd_support

    rng = np.random.default_rng(2)
    participants = [rng.choice(len(sphere.vertices), 4, replace=False) for _ in range(4)]
    participants[2][:2] = participants[0][:2]
    support = emd_support(sphere, 64)
    result = human_one_vs_all(sphere, participants, reference=REFERENCE, seed=1,
                              distribution=DISTRIBUTION_METRICS, emd=support,
                              predictor=predictor)
    assert {*SCORE_KEYS, *DISTRIBUTION_METRICS} <= set(result)
    rows = []
    for u in range(len(participants)):
        others = participants[:u] + participants[u + 1 :]
        one_map = saliency_from_points(sphere, [participants[u]])
        others_map = saliency_from_points(sphere, others)
        if predictor == "one":  # HS: u predicts the others (unmatched maps)
            rows.append(distribution_scores(one_map, others_map, np.concatenate(others), sphere,
                                            emd=support))
        else:  # the gold standard: the others predict u
            rows.append(distribution_scores(others_map, one_map, participants[u], sphere,
                                            emd=support))
    for key in DISTRIBUTION_METRICS:
        assert result[key] == pytest.approx(np.mean([row[key] for row in rows])), key


def test_the_gold_standard_bounds_one_participant(sphere):
    # participants share a favourite region and add noise of their own: the others' map
    # (the gold standard's prediction) beats any one participant's
    rng = np.random.default_rng(5)
    north = int(np.argmax(sphere.vertices[:, 2]))
    near = np.flatnonzero(sphere.vertices[:, 2] > 0.7)
    participants = [np.concatenate([[north], rng.choice(near, 2), rng.choice(642, 2)])
                    for _ in range(8)]
    names = ("cc", "sim", "kld", "ig", "auc_judd")
    one = human_one_vs_all(sphere, participants, distribution=names, sigma=0.2)
    gold = human_one_vs_all(sphere, participants, distribution=names, sigma=0.2,
                            predictor="others")
    for name in ("ig", "auc_judd", "auc", "nss"):  # scored at the fixations: gold is better
        assert gold[name] > one[name], name
    assert gold["kld"] < one["kld"]  # the others' broad map covers one person's
    for name in ("cc", "sim", "lcc_raw"):  # symmetric in the two maps: the same
        assert gold[name] == pytest.approx(one[name]), name
    with pytest.raises(ValueError, match="predictor: expected one of one, others"):
        human_one_vs_all(sphere, participants, predictor="all")
