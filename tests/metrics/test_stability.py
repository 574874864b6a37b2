"""Stability measures: map_stability, values_at_points, values_at_vertices."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import pearsonr, spearmanr

from metrics.stability import (
    STABILITY_KEYS,
    map_stability,
    values_at_points,
    values_at_vertices,
)


def test_a_map_against_itself_is_perfectly_stable():
    values = np.random.default_rng(0).random(500)
    assert map_stability(values, values) == {"stability_pearson": 1.0,
                                             "stability_spearman": 1.0}


def test_values_agree_with_scipy_including_ties():
    rng = np.random.default_rng(1)
    clean = rng.random(300)
    perturbed = np.round(clean + rng.normal(0, 0.2, 300), 1)  # ties in the ranks
    got = map_stability(clean, perturbed)
    assert set(got) == set(STABILITY_KEYS)
    assert got["stability_pearson"] == pytest.approx(pearsonr(clean, perturbed)[0], abs=1e-12)
    assert got["stability_spearman"] == pytest.approx(spearmanr(clean, perturbed)[0], abs=1e-12)


def test_spearman_ignores_an_increasing_transform_pearson_does_not():
    clean = np.linspace(0.01, 1, 200)
    got = map_stability(clean, np.exp(8 * clean))
    assert got["stability_spearman"] == pytest.approx(1.0, abs=1e-12)
    assert got["stability_pearson"] < 0.9


def test_reversed_map_is_minus_one_and_one_constant_map_is_zero():
    clean = np.arange(10.0)
    assert map_stability(clean, -clean) == {"stability_pearson": -1.0,
                                            "stability_spearman": -1.0}
    assert map_stability(clean, np.full(10, 0.5)) == {"stability_pearson": 0.0,
                                                      "stability_spearman": 0.0}
    assert map_stability(np.zeros(10), clean)["stability_spearman"] == 0.0


def test_two_constant_maps_are_perfectly_stable():
    """A method without contrast is stable against itself too (its map is the same)."""
    assert map_stability(np.zeros(8), np.zeros(8)) == {"stability_pearson": 1.0,
                                                       "stability_spearman": 1.0}
    assert map_stability(np.zeros(8), np.ones(8))["stability_pearson"] == 1.0


@pytest.mark.parametrize(
    ("clean", "perturbed", "message"),
    [
        (np.ones(5), np.ones(4), "clean_map has 5 values but perturbed_map has 4"),
        (np.array([0.0, np.nan, 1.0]), np.ones(3), "clean_map: 1 NaN"),
        (np.ones((2, 3)), np.ones(6), "clean_map: expected a 1-D"),
    ],
)
def test_bad_maps_are_refused_by_name(clean, perturbed, message):
    with pytest.raises(ValueError, match=message):
        map_stability(clean, perturbed)


def test_values_at_points_take_the_nearest_vertex():
    vertices = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    vertex_map = np.array([10.0, 20.0, 30.0])
    points = np.array([[0.9, 0.1, 0.0], [0.1, 0.0, 0.05], [0.2, 0.7, 0.0], [1.0, 0.0, 0.0]])
    np.testing.assert_array_equal(values_at_points(vertex_map, vertices, points),
                                  [20.0, 10.0, 30.0, 20.0])
    with pytest.raises(ValueError, match="vertex_map has 2 values but there are 3 vertices"):
        values_at_points(vertex_map[:2], vertices, points)
    with pytest.raises(ValueError, match=r"points: expected an \(N, 3\) array"):
        values_at_points(vertex_map, vertices, points[:, :2])


def test_values_at_vertices_follow_the_correspondence():
    vertex_map = np.array([1.0, 2.0, 3.0])
    np.testing.assert_array_equal(values_at_vertices(vertex_map, np.array([2, 2, 0])),
                                  [3.0, 3.0, 1.0])
    with pytest.raises(ValueError, match="vertex_indices: vertex index 3 is out of range"):
        values_at_vertices(vertex_map, np.array([0, 3]))
