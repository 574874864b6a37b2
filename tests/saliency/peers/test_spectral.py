"""SS: Song et al. 2014 spectral mesh saliency."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import datasets
import saliency.peers._spectral as module
from saliency import make_method
from saliency.peers._spectral import (
    SpectralSaliency,
    laplacian_spectrum,
    spectral_irregularity,
)
from tests.support.shapes import spiky_mesh

# a coarser simplification than the default keeps the tests fast
FAST = {"max_vertices": 600}


@pytest.fixture(scope="module")
def mesh():
    vertices, faces, height = spiky_mesh(subdivisions=3)
    return vertices, faces, height


@pytest.fixture(scope="module")
def mesh_map(mesh):
    return SpectralSaliency(**FAST).compute(mesh[0], mesh[1])


def test_registered_with_protocol_defaults():
    method = make_method("ss")
    assert isinstance(method, SpectralSaliency) and method.needs_faces
    assert method.get_params() == {
        "epsilon": 0.004, "n": 9, "laplacian": "cotangent", "max_vertices": 2000, "n_eigen": 200,
    }


def test_spectral_irregularity_by_hand():
    eigenvalues = np.exp(np.array([0.0, 0.0, 3.0, 0.0, 0.0]))
    # centred 3-tap average of log λ = [0, 0, 3, 0, 0] with edge repetition: [0, 1, 1, 1, 0]
    np.testing.assert_allclose(spectral_irregularity(eigenvalues, 3), [0, 1, 2, 1, 0])
    # a uniform scaling of the spectrum (a scaled mesh) changes nothing
    np.testing.assert_allclose(spectral_irregularity(7.5 * eigenvalues, 3), [0, 1, 2, 1, 0])
    with pytest.raises(ValueError, match="moving-average"):
        spectral_irregularity(eigenvalues, 0)


def test_dense_and_lanczos_spectra_agree(mesh, monkeypatch):
    vertices, faces, _ = mesh
    dense_values, dense_vectors = laplacian_spectrum(vertices, faces, "cotangent", None)
    monkeypatch.setattr(module, "DENSE_FRACTION", 1.0)  # Lanczos for any n_eigen < n
    values, vectors = laplacian_spectrum(vertices, faces, "cotangent", 12)
    np.testing.assert_allclose(values, dense_values[:12], atol=1e-8)
    # orthonormal columns (M^½ φ), equal to the dense ones up to sign in each 1-D eigenspace
    np.testing.assert_allclose(vectors.T @ vectors, np.eye(12), atol=1e-8)
    assert abs(vectors[:, 0] @ dense_vectors[:, 0]) == pytest.approx(1.0, abs=1e-8)


def test_invariant_to_rotation_without_simplification(mesh):
    # the clustering grid is axis-aligned, so only the unsimplified map is rotation-invariant
    vertices, faces, _ = mesh
    method = SpectralSaliency(max_vertices=len(vertices), n_eigen=100)
    rotation = Rotation.from_euler("zyx", [0.4, 1.2, -0.7]).as_matrix()
    np.testing.assert_allclose(method.compute(vertices @ rotation.T, faces),
                               method.compute(vertices, faces), atol=1e-6)


@pytest.mark.parametrize(
    ("model_id", "laplacian"),
    [("spiky_sphere_2", "cotangent"), ("creature_1", "cotangent"),
     ("spiky_sphere_2", "inverse_distance")],
)
def test_spike_tips_are_more_salient_than_the_body(model_id, laplacian):
    data = datasets.get_dataset("synthetic")
    model = data.load(model_id)
    tips = data.salient_vertices(model_id)
    method = SpectralSaliency(laplacian=laplacian, max_vertices=1000)
    saliency = method.compute(model.vertices, model.faces)
    # each tip beats at least 90 % of the vertices
    beaten = (saliency[tips][:, None] > saliency[None, :]).mean(axis=1)
    assert beaten.min() > 0.9
