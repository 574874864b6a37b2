"""The contract of every registered method, after scikit-learn's ``parametrize_with_checks``.

Each check runs over ``saliency.METHODS``, so a method registered later is
checked without a line here. Mesh methods (``needs_faces``, and the mesh
methods with a point-cloud variant, ``cloud_variant``) get a spiky icosphere
mesh, the others the bare cloud of its vertices; its six conical
spikes are salient features, so a constant map is a failure.

Checks: shape, range [0, 1] and finite values; a map with real spread;
determinism; permutation; translation with uniform scale; rotation (of the
synthetic shape, and of real SHREC meshes under several random rotations
when the shared data is there); bad input; parameter declarations, values
and their text round trip.

Documented exceptions (what a method cannot keep, and why) are the tables
below; a method not in a table keeps the check exactly (to round-off).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from sklearn.metrics import roc_auc_score

from datasets.io import read_points
from saliency import METHODS, make_method
from saliency.params import format_value
from tests.support.learned import fitted_model_file
from tests.support.shapes import spiky_mesh, spiky_sphere

NAMES = sorted(METHODS)

FAST_PARAMS = {"ss": {"max_vertices": 600}, "ls": {"n_reference": 512}}
"""Cheaper settings for slow methods (every other method runs with its defaults)."""

EXACT = 1e-9
"""Tolerance of the checks a method keeps exactly (maps agree to round-off)."""

PERMUTATION_EXCEPTIONS = {
    # the map is drawn by index: the permuted cloud gets the same values, not permuted ones
    "rs": "same map",
    # the seeded reference sample picks point indices, so a permutation picks other points
    "ls": 0.9,
    # its features are equivariant to round-off (1e-14), but a tree's threshold can be a
    # training value itself (a bin edge at a quantile): round-off flips that split for a few
    # points (max difference 0.06, r > 0.999 measured)
    "learned": 0.99,
}
"""Method -> what holds instead of exact equivariance (a minimum Pearson r, or "same map")."""

SIMILARITY_TOLERANCE = {
    # the icosphere has vertex pairs exactly 2σ apart: rounding moves a few in or out of
    # the truncated Gaussian (max difference 4e-4 measured)
    "lee": 5e-3,
    "learned": 0.1,  # round-off at a tree threshold (PERMUTATION_EXCEPTIONS)
}
"""Method -> absolute tolerance under translation with uniform scale (default :data:`EXACT`)."""

ROTATION_CORRELATION = {
    "cs": 0.98,  # axis-aligned voxel and seed grids of the supervoxels (r 0.995 measured)
    "lee": 0.98,  # ε is a fraction of the axis-aligned bounding-box diagonal (r 0.999)
    "learned": 0.95,  # invariant features (FPFH, PCA, quadrics, geodesics); trees as above
}
"""Method -> minimum Pearson r of the map of a rotated shape (default: equal to ``EXACT``)."""

REAL_MESHES = (342, 398, 52)
"""SHREC 2007 dev ids of the real rotation check: a bearing (342, a symmetric CAD part), a
four-legged animal (398) and glasses (52), where round-off decided ties before issue 28;
1,480-1,663 vertices."""

REAL_ROTATIONS = (0, 1, 2)
"""Seeds of the random rotations (``Rotation.random(random_state=seed)``) of each real mesh."""

REAL_ROTATION_MINIMUM = {
    # the paper's own constructs (Tasse's axis-aligned voxel grid, Lee's axis-aligned
    # bounding box), kept as defaults; min r over 20 dev meshes x 5 rotations 0.854 and 0.956,
    # their README Known limits; the invariant readings are frame="principal"
    "cs": 0.85,
    "lee": 0.95,
}
"""Method -> documented least Pearson r of a real mesh's map under rotation (default 0.99).

A method not in the table is held to r >= 0.99 on every mesh and rotation, so a newly
registered method inherits the check."""


@dataclass(frozen=True)
class Case:
    """A method, the shape it is checked on, and its map there."""

    name: str
    params: dict
    points: np.ndarray
    faces: np.ndarray | None
    height: np.ndarray
    map: np.ndarray

    def compute(self, points: np.ndarray, faces: np.ndarray | None = None) -> np.ndarray:
        return make_method(self.name, **self.params).compute(points, faces)


@pytest.fixture(scope="module")
def shape() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The spiky icosphere (2562 vertices), jittered radially so that no distance ties."""
    vertices, faces, height = spiky_mesh(subdivisions=4)
    jitter = 1 + 1e-3 * np.random.default_rng(0).standard_normal(len(vertices))
    return vertices * jitter[:, None], faces, height


@pytest.fixture(scope="module")
def learned_model(shape, tmp_path_factory) -> str:
    """A ``learned`` model file fitted on the shape itself (target: the spikes' height), so
    that the checks see a real map; the method's own tests check fitting and the file."""
    vertices, _, height = shape
    return fitted_model_file(vertices, height / height.max(), tmp_path_factory.mktemp("learned"))


@pytest.fixture(scope="module", params=NAMES)
def case(request, shape) -> Case:
    name = request.param
    params = FAST_PARAMS.get(name, {})
    if name == "learned":
        params = {"model": request.getfixturevalue("learned_model")}
    vertices, faces, height = shape
    mesh_method = METHODS[name].needs_faces or METHODS[name].cloud_variant
    faces = faces if mesh_method else None
    saliency = make_method(name, **params).compute(vertices, faces)
    return Case(name, params, vertices, faces, height, saliency)


def test_shape_range_and_finite_values(case):
    assert case.map.shape == (len(case.points),) and case.map.dtype == np.float64
    assert np.isfinite(case.map).all()
    assert case.map.min() >= 0.0 and case.map.max() <= 1.0


def test_the_map_has_real_spread(case):
    """A constant or all-zero map of a shape with six spikes is a failure, not a result."""
    if getattr(METHODS[case.name], "constant_by_design", False):
        assert np.ptp(case.map) == 0.0  # the uniform baseline: constant is its whole point
        return
    assert case.map.max() - case.map.min() > 0.5
    assert case.map.std() > 0.05
    assert len(np.unique(case.map)) > len(case.map) // 10


def test_same_input_same_map(case):
    np.testing.assert_array_equal(case.compute(case.points, case.faces), case.map)


def test_permuting_the_input_permutes_the_map(case):
    order = np.random.default_rng(1).permutation(len(case.points))
    inverse = np.argsort(order)
    faces = None if case.faces is None else inverse[case.faces]
    permuted = case.compute(case.points[order], faces)
    expected = PERMUTATION_EXCEPTIONS.get(case.name)
    if expected == "same map":
        np.testing.assert_array_equal(permuted, case.map)
    elif expected is not None:
        assert np.corrcoef(permuted, case.map[order])[0, 1] > expected
    else:
        np.testing.assert_allclose(permuted, case.map[order], atol=EXACT)


def test_invariant_to_translation_and_uniform_scale(case):
    moved = case.compute(7.5 * case.points + [3.0, -40.0, 2.0], case.faces)
    np.testing.assert_allclose(moved, case.map, atol=SIMILARITY_TOLERANCE.get(case.name, EXACT))


def test_invariant_to_rotation(case):
    minimum = ROTATION_CORRELATION.get(case.name, "exact")
    rotation = Rotation.from_euler("zyx", [0.4, 1.2, -0.7]).as_matrix()
    rotated = case.compute(case.points @ rotation.T, case.faces)
    if minimum == "exact":
        np.testing.assert_allclose(rotated, case.map, atol=EXACT)
    else:
        assert np.corrcoef(rotated, case.map)[0, 1] > minimum


@pytest.fixture(scope="module")
def real_meshes(shared_data) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(id, vertices, faces) of every mesh in :data:`REAL_MESHES`."""
    folder = shared_data / "shrec07-psb" / "Meshes"
    return [(mesh, *read_points(folder / f"{mesh}.off")) for mesh in REAL_MESHES]


@pytest.mark.parametrize("name", NAMES)
def test_invariant_to_rotation_on_real_meshes(name, real_meshes, request):
    """The map of a randomly turned real mesh against the original's, every method, no skip
    (``learned``: the model fitted on the synthetic spiky shape, its invariant features)."""
    minimum = REAL_ROTATION_MINIMUM.get(name, 0.99)
    params = FAST_PARAMS.get(name, {})
    if name == "learned":
        params = {"model": request.getfixturevalue("learned_model")}
    for mesh, vertices, faces in real_meshes:
        method = make_method(name, **params)
        original = method.compute(vertices, faces)
        for seed in REAL_ROTATIONS:
            rotation = Rotation.random(random_state=seed).as_matrix()
            turned = method.compute(vertices @ rotation.T, faces)
            if getattr(METHODS[name], "constant_by_design", False):
                np.testing.assert_array_equal(turned, original)
                continue
            r = np.corrcoef(turned, original)[0, 1]
            assert r >= minimum, f"{name} on mesh {mesh}, rotation seed {seed}: r {r:.4f}"


@pytest.mark.parametrize("name", NAMES)
def test_bad_input_is_a_clear_error(name, shape):
    vertices, faces, _ = shape
    method = make_method(name, **FAST_PARAMS.get(name, {}))
    mesh_faces = faces if method.needs_faces else None
    nan = vertices.copy()
    nan[7, 1] = np.nan
    cases = [
        (np.zeros((0, 3)), None, "empty|fewer than"),
        (nan, mesh_faces, "NaN"),
        (vertices[:, :2], None, "N x 3"),
        (vertices[: method.min_points - 1], None, "fewer than|empty"),
        (vertices, faces + len(vertices), "faces"),
    ]
    if method.needs_faces:
        cases.append((vertices, None, "needs a triangle mesh"))
    for points, given_faces, message in cases:
        with pytest.raises(ValueError, match=message):
            method.compute(points, given_faces)


@pytest.mark.parametrize("name", NAMES)
def test_every_parameter_is_declared_and_its_default_allowed(name):
    cls = METHODS[name]
    assert list(cls._parameter_constraints) == cls.param_names()
    cls.check_params(cls().get_params())


@pytest.mark.parametrize("name", NAMES)
def test_parameters_round_trip_in_python_and_in_text(name):
    params = make_method(name).get_params()
    assert make_method(name, **params).get_params() == params
    texts = {key: format_value(value) for key, value in params.items()}
    assert METHODS[name].parse_params(texts) == params


@pytest.mark.parametrize("name", NAMES)
def test_a_bad_parameter_is_an_error_naming_method_and_parameter(name, shape):
    with pytest.raises(ValueError, match=rf"unknown parameter.*not_a_parameter.*'{name}'"):
        make_method(name, not_a_parameter=1)
    for param in METHODS[name].param_names():
        message = rf"method '{name}': parameter '{param}' must be"
        with pytest.raises(ValueError, match=message):
            make_method(name, **{param: object()})
        with pytest.raises(ValueError, match=message):
            make_method(name).set_params(**{param: object()})
        with pytest.raises(ValueError, match=message):
            METHODS[name].parse_params({param: "not-a-value"})
        # a value set on the attribute is checked when the map is computed
        method = make_method(name)
        setattr(method, param, object())
        with pytest.raises(ValueError, match=message):
            method.compute(*shape[:2])


CLOUD_VARIANT_AUC = {
    "tao": 0.95, "liu": 0.95, "wu": 0.85,
    # spin images of PCA normals on a 3000-point cloud: AUC 0.78 measured (0.95+ on the mesh)
    "leifman": 0.75,
}
"""Method -> least AUC of its point-cloud variant on a bare spiky cloud (default 0.9)."""


@pytest.mark.parametrize("name", [name for name in NAMES if METHODS[name].cloud_variant])
def test_the_point_cloud_variant_finds_the_spikes(name):
    """A mesh method's k-nearest-graph variant: in [0, 1], the spike tips salient."""
    points, height = spiky_sphere(3000)
    saliency = make_method(name, **FAST_PARAMS.get(name, {})).compute(points)
    assert saliency.min() == 0.0 and saliency.max() == 1.0
    assert roc_auc_score(height > 0.2, saliency) > CLOUD_VARIANT_AUC.get(name, 0.9)
