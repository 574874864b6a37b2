"""PS (FPFH projected on its first principal axis): contract, invariances, salient spikes."""

from __future__ import annotations

import numpy as np
import pytest

from datasets import get_dataset
from saliency import make_method
from saliency.peers._pca import PcaSaliency, first_principal_coordinate
from tests.support.shapes import spiky_sphere


@pytest.fixture(scope="module")
def spiky():
    return spiky_sphere(2500)


@pytest.fixture(scope="module")
def spiky_map(spiky):
    return PcaSaliency().compute(spiky[0])


def test_registered_with_protocol_defaults():
    method = make_method("ps")
    assert isinstance(method, PcaSaliency)
    assert method.get_params() == {"radius": 0.01, "absolute_features": True}


def test_spike_tips_are_more_salient_than_the_body(spiky, spiky_map):
    _, height = spiky
    tips, body = height > 0.3, height == 0
    assert spiky_map[tips].mean() > spiky_map[body].mean() + 0.4
    assert np.median(spiky_map[tips]) > np.percentile(spiky_map[body], 90)


def test_first_principal_coordinate_on_a_line():
    # rows spread along one direction (plus a tiny orthogonal wiggle): the coordinate is the
    # signed position along it, centred
    t = np.linspace(-2.0, 3.0, 11)
    direction = np.array([3.0, 4.0, 0.0]) / 5.0
    data = t[:, None] * direction + 1e-3 * np.array([0, 0, 1.0]) * np.cos(7 * t)[:, None] + 5.0
    coordinate = first_principal_coordinate(data)
    expected = t - t.mean()
    np.testing.assert_allclose(coordinate, expected * np.sign(expected[-1]), atol=1e-6)
    assert first_principal_coordinate(np.ones((5, 3))) == pytest.approx(0.0)


def test_descriptors_constant_up_to_round_off_have_no_axis():
    # every row the same 33-bin histogram plus 1e-14 of round-off (as on the smooth blobs):
    # the map is the constant 0, not the round-off's eigenvector, and a jitter does not move it
    rng = np.random.default_rng(0)
    row = rng.random(33) * 100.0
    data = row + 1e-14 * rng.standard_normal((400, 33))
    jittered = data + 1e-12 * rng.standard_normal(data.shape)
    assert np.array_equal(first_principal_coordinate(data), np.zeros(400))
    assert np.array_equal(first_principal_coordinate(jittered), np.zeros(400))
    # a real spread well above round-off keeps its axis
    spread = data.copy()
    spread[:200, 0] += 1e-6 * row.max()
    assert np.abs(first_principal_coordinate(spread)).max() > 0


def test_ps_is_constant_on_a_smooth_blob():
    blob = get_dataset("synthetic").load("blob_1")
    saliency = PcaSaliency().compute(blob.points, blob.point_faces)
    assert np.array_equal(saliency, np.zeros(len(blob.points)))
