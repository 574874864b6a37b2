"""RS: the seeded uniform random baseline."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from saliency import make_method
from saliency.peers import RandomSaliency
from tests.support.shapes import fibonacci_sphere


@pytest.fixture(scope="module")
def points():
    return fibonacci_sphere(5000)


def test_registered_with_a_seed_parameter():
    method = make_method("rs")
    assert isinstance(method, RandomSaliency) and not method.needs_faces
    assert method.get_params() == {"seed": 0}


def test_shape_range_and_uniformity(points):
    saliency = RandomSaliency(seed=3).compute(points)
    assert saliency.shape == (len(points),) and saliency.dtype == np.float64
    assert saliency.min() >= 0.0 and saliency.max() < 1.0
    # uniform on [0, 1]: a Kolmogorov–Smirnov test does not reject it
    assert stats.kstest(saliency, "uniform").pvalue > 0.01


def test_same_seed_same_map_other_seed_other_map(points):
    first = RandomSaliency(seed=7).compute(points)
    np.testing.assert_array_equal(RandomSaliency(seed=7).compute(points), first)
    other = RandomSaliency(seed=8).compute(points)
    assert abs(np.corrcoef(first, other)[0, 1]) < 0.05


def test_base_class_checks_grid_parameters_and_faces():
    points = fibonacci_sphere(50)
    method = RandomSaliency()
    with pytest.raises(ValueError, match=r"grid: unknown parameter.*sed.*known: seed"):
        method.compute_grid(points, None, [{"seed": 1}, {"sed": 2}])
    maps = method.compute_grid(points, None, [{"seed": 1}, {"seed": 2}])
    np.testing.assert_array_equal(maps[1], RandomSaliency(seed=2).compute(points))
    with pytest.raises(ValueError, match="faces: vertex indices must be whole numbers"):
        method.compute(points, np.array([[0, 1.7, 2.2]]))
    # integral floats are indices all the same
    assert method.compute(points, np.array([[0.0, 1.0, 2.0]])).shape == (50,)
