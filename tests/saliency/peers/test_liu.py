"""Liu et al. 2016 double absorbing Markov chain saliency: absorbed time by hand, the contract."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import sparse

from saliency import make_method
from saliency.peers._liu import LiuSaliency, absorbed_time


def test_registered_with_defaults():
    method = make_method("liu")
    assert isinstance(method, LiuSaliency) and not method.needs_faces and method.cloud_variant
    assert method.get_params() == {"n_patches": 300, "radius": 0.05, "background": 0.2,
                                   "foreground": 0.1, "neighbours": 10}


def test_absorbed_time_on_a_path_by_hand():
    # path 0 - 1 - 2 - 3 with unit weights, 0 absorbing: the gambler's ruin with a reflecting
    # end, t_k = k (2n - k) for n = 3 transient steps: t = (5, 8, 9)
    n = 4
    i = np.arange(n - 1)
    path = sparse.csr_matrix((np.ones(2 * (n - 1)), (np.r_[i, i + 1], np.r_[i + 1, i])),
                             shape=(n, n))
    times = absorbed_time(path, np.array([True, False, False, False]))
    np.testing.assert_allclose(times, [0, 5, 8, 9])
    # both ends absorbing: t_k = k (n - 1 - k)
    np.testing.assert_allclose(absorbed_time(path, np.array([True, False, False, True])),
                               [0, 2, 2, 0])
    with pytest.raises(ValueError, match="absorbing"):
        absorbed_time(path, np.zeros(n, dtype=bool))





def test_bad_input_is_rejected():
    with pytest.raises(ValueError, match="fewer than the 20 required"):
        LiuSaliency().compute(np.random.default_rng(0).normal(size=(10, 3)))
