"""Lee et al. 2005 mesh saliency: centre–surround of mean curvature with Itti's suppression."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import datasets
from saliency import make_method
from saliency.peers._lee import LeeSaliency, itti_suppression, local_maxima
from tests.support.shapes import lopsided_spiky_mesh, path_graph, spiky_mesh


@pytest.fixture(scope="module")
def mesh():
    return spiky_mesh(subdivisions=4)


@pytest.fixture(scope="module")
def mesh_map(mesh):
    return LeeSaliency().compute(mesh[0], mesh[1])


def test_registered_with_protocol_defaults():
    method = make_method("lee")
    assert isinstance(method, LeeSaliency) and method.needs_faces
    assert method.get_params() == {"epsilon": 0.003, "scales": (2, 3, 4, 5, 6),
                                   "suppression": True, "frame": "axes"}


def test_local_maxima_and_itti_suppression_by_hand():
    values = np.array([0.0, 5.0, 1.0, 3.0, 2.0, 10.0])
    adjacency = path_graph(6)
    assert local_maxima(values, adjacency).tolist() == [False, True, False, True, False, True]
    # normalised: [0, .5, .1, .3, .2, 1]; other local maxima .5 and .3, mean .4 -> factor .36
    np.testing.assert_allclose(itti_suppression(values, adjacency),
                               np.array([0, 0.5, 0.1, 0.3, 0.2, 1.0]) * 0.36)
    # a single peak is kept as it is
    np.testing.assert_allclose(itti_suppression(np.array([0.0, 1.0, 4.0]), path_graph(3)),
                               [0, 0.25, 1.0])


@pytest.mark.parametrize("model_id", ["spiky_sphere_1", "creature_1", "bumpy_torus_1"])
def test_protrusion_tips_are_more_salient_than_the_body(model_id):
    data = datasets.get_dataset("synthetic")
    model = data.load(model_id)
    tips = data.salient_vertices(model_id)
    saliency = LeeSaliency().compute(model.vertices, model.faces)
    beaten = (saliency[tips][:, None] > saliency[None, :]).mean(axis=1)
    assert beaten.min() > 0.9


def test_suppression_changes_the_map(mesh, mesh_map):
    plain = LeeSaliency(suppression=False).compute(mesh[0], mesh[1])
    assert plain.shape == mesh_map.shape and not np.allclose(plain, mesh_map)


def test_the_principal_frame_reading_turns_with_the_shape():
    """``frame="principal"`` takes ε from the box along the shape's axes: a turned shape,
    the same map; Lee's axis-aligned box (the default) changes with the pose."""
    vertices, faces = lopsided_spiky_mesh()
    principal = LeeSaliency(frame="principal")
    original = principal.compute(vertices, faces)
    turned = vertices @ Rotation.random(random_state=3).as_matrix().T
    # icosphere vertex pairs exactly 2σ apart move in or out of the truncated Gaussian by
    # round-off (as under a translation, see the contract's SIMILARITY_TOLERANCE)
    np.testing.assert_allclose(principal.compute(turned, faces), original, atol=5e-3)
    axes = LeeSaliency()
    assert np.abs(axes.compute(turned, faces) - axes.compute(vertices, faces)).max() > 1e-2
