"""LS (Shtrom et al. 2013 two-scale distinctness): contract, invariances, its distinctness."""

from __future__ import annotations

import numpy as np
import pytest

from saliency import make_method
from saliency.peers._distinctness import distinctness
from saliency.peers._shtrom import ShtromSaliency
from tests.support.shapes import spiky_sphere


@pytest.fixture(scope="module")
def spiky():
    return spiky_sphere(2500)


@pytest.fixture(scope="module")
def spiky_map(spiky):
    return ShtromSaliency(n_reference=512).compute(spiky[0])


def test_registered_with_protocol_defaults():
    method = make_method("ls")
    assert isinstance(method, ShtromSaliency)
    params = method.get_params()
    radii = (params["radius_low"], params["radius_high"])
    assert radii == (0.01, 0.1) and params["foci_fraction"] == 0.2
    assert params["seed"] == 0


def test_the_seed_picks_the_reference_sample(spiky, spiky_map):
    points = spiky[0]
    other = ShtromSaliency(n_reference=512, seed=1).compute(points)
    assert not np.array_equal(other, spiky_map)
    assert np.corrcoef(other, spiky_map)[0, 1] > 0.8  # the seed only picks the reference sample


def test_spike_tips_are_more_salient_than_the_body(spiky, spiky_map):
    _, height = spiky
    tips, body = height > 0.3, height == 0
    assert spiky_map[tips].mean() > spiky_map[body].mean() + 0.3
    assert np.median(spiky_map[tips]) > np.median(spiky_map[body]) + 0.3


def test_distinctness_by_hand():
    # three points on a line; descriptors (2 bins): A and B alike, C different
    points = np.array([[0.0, 0, 0], [1.0, 0, 0], [3.0, 0, 0]])
    descriptors = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    result = distinctness(points, descriptors, np.arange(3), n_similar=1, alpha=1.0)
    # A: nearest-in-d is B with chi2 0 -> 0; C: min(chi2=2 / (1 + 3), 2 / (1 + 2)) = 0.5
    np.testing.assert_allclose(result, [0.0, 0.0, 1 - np.exp(-0.5)])
    both = distinctness(points, descriptors, np.arange(3), n_similar=2, alpha=1.0)
    # A: mean(0, 2 / 4) = 0.25
    assert both[0] == pytest.approx(1 - np.exp(-0.25))
