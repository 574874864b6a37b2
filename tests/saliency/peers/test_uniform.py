"""The uniform baseline: a constant map, AUC 0.5 and IG 0 by construction."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import metrics
from metrics import auc_borji, auc_exact, score
from saliency import make_method
from saliency.geometry import triangle_areas, vertex_areas
from saliency.peers import UniformSaliency
from tests.support.shapes import spiky_mesh

try:  # the distribution metrics (issue 18's metrics side); a local IG until they land
    from metrics import ig as information_gain
    IG_SOURCE = "metrics.ig"
except ImportError:  # pragma: no cover - depends on the branch
    IG_SOURCE = "local formula"

    def information_gain(saliency, fixations, areas):
        """IG in bits per fixation over the uniform density 1/A (Kümmerer et al. 2015)."""
        values = np.asarray(saliency, dtype=np.float64)
        span = np.ptp(values)
        values = (values - values.min()) / span if span > 0 else np.zeros_like(values)
        mass = areas * values
        p = mass / mass.sum() if mass.sum() > 0 else areas / areas.sum()
        baseline = areas / areas.sum()
        chosen = np.unique(fixations)
        eps = 2.2204e-16
        return float(np.mean(np.log2(eps + p[chosen]) - np.log2(eps + baseline[chosen])))


@pytest.fixture(scope="module")
def spiky():
    vertices, faces, height = spiky_mesh(subdivisions=3)
    return vertices, faces, np.flatnonzero(height > 0.3)  # the spike tips


def test_the_map_is_constant_in_range_for_any_shape(spiky):
    vertices, faces, _ = spiky
    method = make_method("uniform")
    assert isinstance(method, UniformSaliency) and method.get_params() == {}
    assert UniformSaliency.constant_by_design is True
    for points, mesh_faces in ((vertices, faces), (vertices, None), (vertices[:1], None)):
        values = method.compute(points, mesh_faces)
        assert values.shape == (len(points),) and values.dtype == np.float64
        assert np.ptp(values) == 0 and 0 <= values[0] <= 1


def test_auc_is_one_half_exactly_nss_and_lcc_zero(spiky):
    """Every threshold keeps every vertex or none: the ROC is the diagonal, for any positives."""
    vertices, faces, tips = spiky
    flat = make_method("uniform").compute(vertices, faces)
    truth = np.zeros(len(vertices))
    truth[tips] = 1.0
    reference = metrics.reference_histogram([truth + np.linspace(0, 0.01, len(truth))])
    rng = np.random.default_rng(3)
    for seed in range(5):
        positives = rng.choice(len(vertices), size=rng.integers(1, 50), replace=False)
        assert auc_borji(flat, positives, seed=seed) == 0.5
        assert auc_exact(flat, positives) == 0.5
        scores = score(flat, truth, positives, reference, seed=seed)  # the protocol's path
        assert scores["auc"] == scores["auc_raw"] == scores["auc_exact"] == 0.5
        assert scores["nss"] == scores["lcc"] == 0.0


def test_information_gain_over_the_uniform_baseline_is_zero(spiky):
    """The constant map's density per unit area is 1/A everywhere: the baseline itself."""
    vertices, faces, tips = spiky
    flat = make_method("uniform").compute(vertices, faces)
    areas = vertex_areas(faces, triangle_areas(vertices, faces), len(vertices))
    assert abs(information_gain(flat, tips, areas)) < 1e-12, IG_SOURCE
    uneven = trimesh.creation.icosphere(subdivisions=2)
    v, f = np.asarray(uneven.vertices) * [1, 1, 3], np.asarray(uneven.faces)
    weights = vertex_areas(f, triangle_areas(v, f), len(v))
    flat = make_method("uniform").compute(v, f)
    assert abs(information_gain(flat, np.arange(0, len(v), 7), weights)) < 1e-12, IG_SOURCE
    # and a map that concentrates on the fixations gains information over it
    peaked = np.zeros(len(vertices))
    peaked[tips] = 1.0
    assert information_gain(peaked, tips, areas) > 1.0
