"""Zernike height-map descriptors: radial polynomials, moments of known functions, invariances."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from saliency.geometry import (
    ShapeGeometry,
    ball_neighbourhoods,
    disk_cells,
    zernike_descriptors,
    zernike_moments,
    zernike_orders,
    zernike_radial,
)
from tests.support.shapes import spiky_mesh


def test_orders_and_radial_polynomials_by_hand():
    assert zernike_orders(3).tolist() == [[0, 0], [1, 1], [2, 0], [2, 2], [3, 1], [3, 3]]
    assert len(zernike_orders(6)) == 16
    rho = np.linspace(0, 1, 7)
    np.testing.assert_allclose(zernike_radial(0, 0, rho), 1.0)
    np.testing.assert_allclose(zernike_radial(2, 0, rho), 2 * rho**2 - 1)
    np.testing.assert_allclose(zernike_radial(3, 1, rho), 3 * rho**3 - 2 * rho)
    np.testing.assert_allclose(zernike_radial(4, 0, rho), 6 * rho**4 - 6 * rho**2 + 1)
    np.testing.assert_allclose(zernike_radial(4, -2, rho), 4 * rho**4 - 3 * rho**2)
    with pytest.raises(ValueError, match=r"n - \|m\| even"):
        zernike_radial(3, 0, rho)
    with pytest.raises(ValueError, match="order"):
        zernike_orders(-1)


def test_disk_cells_cover_the_disk():
    cells = disk_cells(64)
    assert (np.hypot(cells[:, 0], cells[:, 1]) <= 1).all()
    np.testing.assert_allclose(len(cells) * (2 / 64) ** 2, np.pi, rtol=0.01)
    with pytest.raises(ValueError, match="grid"):
        disk_cells(1)


def test_moments_of_known_functions():
    grid, order = 128, 4
    cells = disk_cells(grid)
    rho = np.hypot(cells[:, 0], cells[:, 1])
    theta = np.arctan2(cells[:, 1], cells[:, 0])
    orders = [tuple(o) for o in zernike_orders(order)]
    # rho² = (R_20 + R_00) / 2: Z_00 = Z_20 = 1/2, every other moment 0
    moments = zernike_moments(rho**2, order, grid)
    expected = np.zeros(len(orders), dtype=complex)
    expected[orders.index((0, 0))] = expected[orders.index((2, 0))] = 0.5
    np.testing.assert_allclose(moments, expected, atol=0.01)
    # rho cos(θ - 0.3) = (V_11 e^{-0.3i} + conj) / 2: Z_11 = (2/π) ∫ ½ ρ² e^{-0.3i} dA
    moments = zernike_moments(rho * np.cos(theta - 0.3), order, grid)
    expected = np.zeros(len(orders), dtype=complex)
    expected[orders.index((1, 1))] = 0.5 * np.exp(-0.3j)
    np.testing.assert_allclose(moments, expected, atol=0.01)
    with pytest.raises(ValueError, match="cells per raster"):
        zernike_moments(rho[:-1], order, grid)


def paraboloid(curvature: float, n: int = 161) -> np.ndarray:
    """Points of ``z = curvature (x² + y²)`` on a regular grid over ``[-1, 1]²``, the apex first."""
    x, y = np.meshgrid(np.linspace(-1, 1, n), np.linspace(-1, 1, n))
    points = np.column_stack([x.ravel(), y.ravel(), curvature * (x.ravel() ** 2 + y.ravel() ** 2)])
    apex = np.argmin(np.linalg.norm(points, axis=1))
    return np.concatenate([points[[apex]], np.delete(points, apex, axis=0)])


def test_descriptor_of_a_paraboloid_apex():
    # heights / r = c ρ² in the unit disk: |Z_00| = |Z_20| = c / 2, all others ~0
    c = 0.1
    points = paraboloid(c)
    hoods = ball_neighbourhoods(points, np.array([1.0]), centres=np.array([0]))
    descriptor = zernike_descriptors(points, hoods, order=4, grid=32)[0]
    orders = [tuple(o) for o in zernike_orders(4)]
    expected = np.zeros(len(orders))
    expected[orders.index((0, 0))] = expected[orders.index((2, 0))] = c / 2
    np.testing.assert_allclose(descriptor, expected, atol=0.05 * c)
    # a flat disk has no height at all
    flat = points * [1, 1, 0]
    assert np.abs(zernike_descriptors(flat, hoods, order=4, grid=32)).max() < 1e-12


def test_descriptors_are_invariant_to_rigid_motion_scale_and_reflection():
    vertices, _, _ = spiky_mesh(subdivisions=3)
    rng = np.random.default_rng(3)
    vertices = vertices + 0.01 * rng.normal(size=vertices.shape)
    descriptors = ShapeGeometry(vertices).zernike_descriptors(0.3)
    moved = 2.5 * vertices @ Rotation.from_euler("xyz", [0.3, -1.1, 2.0]).as_matrix().T + 4.0
    np.testing.assert_allclose(ShapeGeometry(moved).zernike_descriptors(0.75), descriptors,
                               atol=1e-9)
    mirrored = vertices * [-1, 1, 1]
    np.testing.assert_allclose(ShapeGeometry(mirrored).zernike_descriptors(0.3), descriptors,
                               atol=1e-9)
    assert descriptors.shape == (len(vertices), 16) and descriptors.std(axis=0).min() > 0
