"""Triangle areas: known values, numpy's formula to the last bit, bad faces."""

from __future__ import annotations

import numpy as np
import pytest

from saliency.geometry import surface_area, triangle_areas


def test_known_triangle_areas():
    vertices = np.array([[0, 0, 0], [3, 0, 0], [0, 4, 0], [0, 0, 2]], dtype=float)
    faces = np.array([[0, 1, 2], [0, 1, 3], [1, 2, 3], [0, 0, 1]])
    # legs 3, 4 and 3, 2; the slanted face has sides (-3, 4, 0) and (-3, 0, 2): |cross| = sqrt(244)
    np.testing.assert_allclose(triangle_areas(vertices, faces),
                               [6.0, 3.0, 0.5 * np.sqrt(244.0), 0.0], rtol=1e-15)
    assert surface_area(vertices, faces[:2]) == 9.0


def test_areas_are_numpys_cross_and_norm_bit_for_bit():
    rng = np.random.default_rng(3)
    vertices = rng.normal(size=(300, 3)) * 10.0 ** rng.uniform(-3, 3, size=(300, 1))
    faces = rng.integers(-300, 300, size=(1000, 3))  # negative indices count from the end

    def numpy_areas(v, f):
        corners = np.asarray(v, dtype=np.float64)[f]
        return 0.5 * np.linalg.norm(
            np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)

    assert np.array_equal(triangle_areas(vertices, faces), numpy_areas(vertices, faces))
    single = vertices.astype(np.float32)
    assert np.array_equal(triangle_areas(single, faces.astype(np.int32)),
                          numpy_areas(single, faces))
    assert triangle_areas(vertices, np.empty((0, 3), int)).shape == (0,)


@pytest.mark.parametrize("faces, message", [
    (np.array([[0, 1, 4]]), r"faces: indices must lie in \[-4, 4\)"),
    (np.array([[0, -5, 1]]), r"faces: indices must lie in \[-4, 4\)"),
    (np.array([[0, 1]]), r"faces: expected an \(F, 3\) array"),
])
def test_bad_faces_are_refused(faces, message):
    with pytest.raises(ValueError, match=message):
        triangle_areas(np.zeros((4, 3)), faces)
