"""Farthest-point sampling (the one sampler) and inverse-distance interpolation from a sample."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from saliency.geometry import (
    FARTHEST_TIE,
    ShapeGeometry,
    farthest_point_sampling,
    interpolate_from_sample,
)


def _brute_farthest_point_sampling(values, start, count):
    """Every row updated each step; the first row of largest squared distance next."""
    nearest = np.full(len(values), np.inf)
    out = [start]
    for _ in range(count - 1):
        gap = values - values[out[-1]]
        nearest = np.minimum(nearest, np.sum(gap**2, axis=1))
        out.append(int(np.argmax(nearest)))
    return np.array(out)


@pytest.mark.parametrize("dims", [3, 5])
@pytest.mark.parametrize("decimals", [None, 1])  # rounded coordinates: many ties
def test_pruned_sampling_is_the_brute_force_one(dims, decimals):
    values = np.random.default_rng(5).normal(size=(2000, dims))
    if decimals is not None:
        values = np.round(values, decimals)
    expected = _brute_farthest_point_sampling(values, 7, 300)
    assert np.array_equal(farthest_point_sampling(values, 300, start=7), expected)


def test_sampling_by_hand():
    line = np.arange(11.0)[:, None]
    # the first row is the one farthest from the mean (the first on a tie), then the far end
    assert farthest_point_sampling(line, 3).tolist() == [0, 10, 5]
    assert farthest_point_sampling(line, 3, start=4).tolist() == [4, 10, 0]


def test_coincident_rows_stop_the_sampling_or_repeat_the_lowest_index():
    assert farthest_point_sampling(np.ones((4, 2)), 3).tolist() == [0]
    points = np.array([[0.0, 0, 0], [1, 0, 0], [1, 0, 0]])
    assert farthest_point_sampling(points, 3, start=0).tolist() == [0, 1]
    assert farthest_point_sampling(points, 3, start=0, stop_at_coincident=False).tolist() == [
        0, 1, 0]


def test_default_start_follows_a_permutation_and_a_similarity():
    points = np.random.default_rng(2).normal(size=(500, 3))
    samples = farthest_point_sampling(points, 40)
    permutation = np.random.default_rng(3).permutation(500)
    rotation = np.linalg.qr(np.random.default_rng(4).normal(size=(3, 3)))[0]
    moved = 2.5 * points[permutation] @ rotation.T + 1.0
    assert np.array_equal(permutation[farthest_point_sampling(moved, 40)], samples)


def test_bad_count_or_start_is_refused():
    line = np.arange(11.0)[:, None]
    with pytest.raises(ValueError, match="count"):
        farthest_point_sampling(line, 12)
    with pytest.raises(ValueError, match="start"):
        farthest_point_sampling(line, 2, start=11)


def test_interpolation_keeps_sample_values_and_a_linear_field_between_close_samples():
    rng = np.random.default_rng(0)
    sample = ShapeGeometry(rng.uniform(size=(400, 3)))
    values = sample.points @ np.array([1.0, -2.0, 0.5])
    np.testing.assert_allclose(interpolate_from_sample(sample, values, sample.points), values,
                               atol=1e-9)
    constant = interpolate_from_sample(sample, np.full(400, 3.0), rng.uniform(size=(50, 3)))
    np.testing.assert_allclose(constant, 3.0, rtol=1e-12)
    # a weighted mean of the 4 nearest values: within their range
    query = rng.uniform(size=(50, 3))
    nearest = sample.tree().query(query, k=4)[1]
    out = interpolate_from_sample(sample, values, query)
    assert (out >= values[nearest].min(axis=1) - 1e-12).all()
    assert (out <= values[nearest].max(axis=1) + 1e-12).all()


def test_farthest_point_sampling_by_hand():
    line = np.column_stack([np.arange(11.0), np.zeros(11), np.zeros(11)])
    # mean at 5: the first is the farthest (0 and 10 tie, the first wins), then 10, then 5
    assert farthest_point_sampling(line, 3).tolist() == [0, 10, 5]
    assert farthest_point_sampling(np.ones((4, 2)), 3).tolist() == [0]  # no distinct others
    with pytest.raises(ValueError, match="count"):
        farthest_point_sampling(line, 12)


def test_farthest_point_sampling_breaks_near_ties_by_index_in_any_pose():
    """A regular polygon: every vertex equally far from the mean, so round-off decides the
    first pick unless near-ties go to the lowest index (and then the same in every pose)."""
    angles = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)
    ring = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(12)])
    assert farthest_point_sampling(ring, 2, tie=FARTHEST_TIE).tolist() == [0, 6]  # 6 is opposite 0
    for seed in range(5):
        turned = ring @ Rotation.random(random_state=seed).as_matrix().T + [3.0, -1.0, 2.0]
        assert (farthest_point_sampling(turned, 4, tie=FARTHEST_TIE).tolist()
                == farthest_point_sampling(ring, 4, tie=FARTHEST_TIE).tolist())
    # a real gap (beyond the tolerance) is still the farthest, whatever its index
    ring[9] *= 1.0 + 1e-6
    assert farthest_point_sampling(ring, 1, tie=FARTHEST_TIE).tolist() == [9]
    # without the tolerance round-off decides: the same only up to the ring's symmetry
    assert len(farthest_point_sampling(ring, 4)) == 4
