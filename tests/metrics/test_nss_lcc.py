"""NSS and LCC on hand-computed cases, sign conventions and constant maps."""

from __future__ import annotations

import numpy as np
import pytest

from metrics import lcc, nss, nss_per_participant

RAMP = np.array([0.0, 1.0, 2.0, 3.0])  # mean 1.5, population std sqrt(1.25)
Z3 = 1.5 / np.sqrt(1.25)


def test_nss_hand_computed_on_deduplicated_union():
    assert nss(RAMP, [3]) == pytest.approx(Z3)
    assert nss(RAMP, [3, 3, 3]) == pytest.approx(Z3)  # duplicates count once
    assert nss(RAMP, [0, 3]) == pytest.approx(0.0)
    assert nss(RAMP, [0]) == pytest.approx(-Z3)  # an anti-saliency map scores negative
    assert nss(10 * RAMP + 4, [3]) == pytest.approx(Z3)  # affine invariant


def test_nss_per_participant_weighs_participants_equally():
    # participant A picks vertex 3 (z = Z3); participant B picks 0 and 3 (mean z = 0)
    assert nss_per_participant(RAMP, [[3], [0, 3]]) == pytest.approx(Z3 / 2)
    # the union variant sees {0, 3} only
    assert nss(RAMP, [3, 0, 3]) == pytest.approx(0.0)
    assert nss_per_participant(RAMP, [[3, 3], [3]]) == pytest.approx(Z3)


def test_constant_maps_score_zero():
    constant = np.full(50, 0.1)  # 0.1 is not exact in binary: the std is not exactly 0
    assert nss(constant, [1, 2]) == 0.0
    assert nss_per_participant(constant, [[1], [2]]) == 0.0
    assert lcc(constant, np.arange(50.0)) == 0.0
    assert lcc(np.arange(50.0), constant) == 0.0


def test_lcc_hand_computed():
    # deviations (-1.5, -.5, .5, 1.5) and (-1.5, .5, -.5, 1.5): dot 4, norms^2 5 and 5
    assert lcc(np.array([1.0, 2, 3, 4]), np.array([1.0, 3, 2, 4])) == pytest.approx(0.8)
    assert lcc(np.array([1.0, 2, 3]), np.array([3.0, 2, 1])) == pytest.approx(-1.0)
    assert lcc(np.array([1.0, 2, 3]), np.array([3.0, 2, 1]), absolute=True) == pytest.approx(1.0)


def test_lcc_agrees_with_numpy_on_random_maps():
    rng = np.random.default_rng(0)
    first, second = rng.random(1000), rng.random(1000)
    second += first
    assert lcc(first, second) == pytest.approx(np.corrcoef(first, second)[0, 1], abs=1e-12)


def test_errors_name_the_argument():
    with pytest.raises(ValueError, match="saliency has 3 values but ground_truth has 2"):
        lcc(np.ones(3), np.ones(2))
    with pytest.raises(ValueError, match=r"ground_truth.*NaN"):
        lcc(np.ones(3), np.array([1.0, np.inf, 2.0]))
    with pytest.raises(ValueError, match=r"positives.*out of range"):
        nss(RAMP, [4])
    with pytest.raises(ValueError, match=r"participants\[1\].*no vertex"):
        nss_per_participant(RAMP, [[1], []])
    with pytest.raises(ValueError, match=r"participants.*one flat array"):
        nss_per_participant(RAMP, np.array([1, 2]))
    with pytest.raises(ValueError, match="participants: no participants"):
        nss_per_participant(RAMP, [])


def test_pairwise_lcc_is_exactly_lcc_of_every_pair():
    from metrics.lcc import pairwise_lcc

    rng = np.random.default_rng(11)
    maps = [rng.random(300), rng.random(300).astype(np.float32), np.full(300, 0.5),
            np.linspace(0, 1, 300)]
    table = pairwise_lcc(maps)
    for i in range(4):
        assert table[i, i] == 1.0
        for j in range(4):
            if i != j:
                assert table[i, j] == lcc(maps[i], maps[j])  # bit for bit
    with pytest.raises(ValueError, match="maps"):
        pairwise_lcc([rng.random(300), rng.random(299)])
