"""The learned method's own checks: feature sets, the model file, fitting, and its errors."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from sklearn.ensemble import HistGradientBoostingClassifier, HistGradientBoostingRegressor
from sklearn.linear_model import LogisticRegression

from saliency import make_method
from saliency.geometry import ShapeGeometry
from saliency.learned import (
    FeatureSet,
    feature_matrix,
    fit_model,
    parse_feature_set,
    read_model,
    write_model,
)
from saliency.learned import _model as model_module
from tests.support.shapes import fibonacci_sphere, spiky_mesh


@pytest.fixture(scope="module")
def spiky():
    vertices, faces, height = spiky_mesh(subdivisions=3)
    jitter = 1 + 1e-3 * np.random.default_rng(0).standard_normal(len(vertices))
    return vertices * jitter[:, None], faces, height


@pytest.fixture(scope="module")
def rows(spiky):
    vertices, _, height = spiky
    features = parse_feature_set("invariant,pose")
    return features, feature_matrix(ShapeGeometry(vertices), features), height / height.max()


def test_feature_sets_read_and_write_their_canonical_text():
    assert parse_feature_set("invariant").text() == "invariant"
    assert parse_feature_set("pose,invariant").text() == "invariant+pose"
    stacked = parse_feature_set("invariant,maps:lee,cs")
    assert stacked == FeatureSet(("invariant",), ("lee", "cs"))
    assert parse_feature_set(stacked.text()) == stacked
    assert stacked.names[-2:] == ["map:lee", "map:cs"]
    for bad, message in [("", "no feature set"), ("height", "unknown item 'height'"),
                         ("maps:nope", "unknown item 'nope'"), ("pose,pose", "given twice")]:
        with pytest.raises(ValueError, match=message):
            parse_feature_set(bad)


def test_the_default_set_is_rotation_invariant_and_pose_is_not():
    assert parse_feature_set("invariant").rotation_invariant
    assert not parse_feature_set("invariant,pose").rotation_invariant
    assert not parse_feature_set("maps:scs").rotation_invariant
    pose = {c.name: c.invariant for c in parse_feature_set("pose").columns}
    assert pose == {"pose_x": False, "pose_y": False, "pose_z": False, "centre_distance": True}
    assert not parse_feature_set("invariant,view").rotation_invariant
    view = {c.name: c.invariant for c in parse_feature_set("view").columns}
    assert view == {f"{kind}_{axis}": False for kind in ("normal", "frame") for axis in "xyz"}
    assert parse_feature_set("view,pose,invariant").text() == "invariant+pose+view"


def test_declared_invariance_holds_under_rotation(spiky):
    """Columns declared invariant keep their values on the rotated shape; coordinates and
    normals do not."""
    vertices = spiky[0]
    features = parse_feature_set("invariant,pose,view")
    rotation = Rotation.from_euler("zyx", [0.4, 1.2, -0.7]).as_matrix()
    before = feature_matrix(ShapeGeometry(vertices), features)
    after = feature_matrix(ShapeGeometry(vertices @ rotation.T), features)
    for j, column in enumerate(features.columns):
        r = np.corrcoef(before[:, j], after[:, j])[0, 1]
        if column.invariant:
            assert r > 0.95, column.name
        else:  # the coordinates and the normals move with the rotation
            assert np.abs(before[:, j] - after[:, j]).max() > 0.2, column.name


def test_geodesic_centrality_turns_with_a_symmetric_shape():
    """On an exactly symmetric shape many points are equally far: the sources, and so the
    centrality, must not follow the round-off of a rotation (issue 28)."""
    vertices, faces, _ = spiky_mesh(subdivisions=3)  # no jitter: ties everywhere
    features = parse_feature_set("invariant")
    column = features.names.index("geodesic_centrality")
    before = feature_matrix(ShapeGeometry(vertices, faces), features)[:, column]
    for seed in range(3):
        rotation = Rotation.random(random_state=seed).as_matrix()
        after = feature_matrix(ShapeGeometry(vertices @ rotation.T, faces), features)[:, column]
        np.testing.assert_allclose(after, before, rtol=0, atol=1e-9)


def test_pose_columns_are_the_normalised_coordinates(spiky):
    vertices, _, _ = spiky
    matrix = feature_matrix(ShapeGeometry(vertices), parse_feature_set("pose"))
    centred = vertices - vertices.mean(axis=0)
    radius = np.linalg.norm(centred, axis=1).max()
    np.testing.assert_allclose(matrix[:, :3], centred / radius, atol=1e-12)
    np.testing.assert_allclose(matrix[:, 3], np.linalg.norm(centred, axis=1) / radius, atol=1e-12)


def test_view_columns_turn_and_move_with_the_shape(spiky):
    """The normals turn with a rotation (n -> R n) and ignore a shift and a scale; the frame
    coordinates are the points as given."""
    vertices = spiky[0]
    view = parse_feature_set("view")
    rotation = Rotation.from_euler("zyx", [0.4, 1.2, -0.7]).as_matrix()
    before = feature_matrix(ShapeGeometry(vertices), view)
    moved_points = 3.0 * vertices @ rotation.T + np.array([5.0, -2.0, 1.0])
    moved = feature_matrix(ShapeGeometry(moved_points), view)
    turned = before[:, :3] @ rotation.T
    assert np.einsum("ij,ij->i", turned, moved[:, :3]).min() > 1 - 1e-6
    np.testing.assert_allclose(before[:, 3:], vertices, atol=1e-12)
    np.testing.assert_allclose(moved[:, 3:], moved_points, atol=1e-12)


def test_view_normals_of_a_sphere_point_outward():
    """On a sphere (off the origin, radius 4) every normal is the outward radial direction."""
    centre = np.array([1.0, -2.0, 0.5])
    points = fibonacci_sphere(3000, radius=4.0) + centre
    matrix = feature_matrix(ShapeGeometry(points), parse_feature_set("view"))
    radial = (points - centre) / 4.0
    np.testing.assert_allclose(np.linalg.norm(matrix[:, :3], axis=1), 1.0, atol=1e-9)
    assert np.einsum("ij,ij->i", matrix[:, :3], radial).min() > 0.999
    np.testing.assert_allclose(matrix[:, 3:], points, atol=1e-12)


@pytest.mark.parametrize("target", ["map", "positives"])
def test_stored_trees_predict_what_scikit_learn_predicts(rows, target, tmp_path):
    features, matrix, height = rows
    y = height if target == "map" else (height > 0.5).astype(float)
    fitted = fit_model(matrix, y, estimator="hgb", target_kind=target, features=features.text(),
                       columns=features.names, seed=3)
    cls = HistGradientBoostingRegressor if target == "map" else HistGradientBoostingClassifier
    reference = cls(**model_module.HGB_SETTINGS, random_state=3).fit(
        model_module.rounded(matrix), y)
    expected = (np.clip(reference.predict(model_module.rounded(matrix)), 0, 1) if target == "map"
                else reference.predict_proba(model_module.rounded(matrix))[:, 1])
    read_back = read_model(write_model(fitted, tmp_path / "m.npz"))
    np.testing.assert_allclose(read_back.predict(matrix), expected, atol=1e-12)
    assert abs(sum(read_back.importances().values()) - 1) < 1e-9
    # rows it was not fitted on, NaN in some (each split sends NaN its stored way)
    rng = np.random.default_rng(5)
    probe = model_module.rounded(matrix + 0.05 * rng.standard_normal(matrix.shape)
                                 * matrix.std(axis=0))
    probe[::7, 0] = np.nan
    probe[::5, rng.integers(matrix.shape[1], size=len(probe[::5]))] = np.nan
    expected = (np.clip(reference.predict(probe), 0, 1) if target == "map"
                else reference.predict_proba(probe)[:, 1])
    np.testing.assert_allclose(read_back.predict(probe), expected, atol=1e-12)


def test_the_linear_model_is_scikit_learns(rows, tmp_path):
    features, matrix, height = rows
    y = (height > 0.5).astype(float)
    fitted = fit_model(matrix, y, estimator="linear", target_kind="positives",
                       features=features.text(), columns=features.names)
    x = model_module.rounded(matrix)
    scale = x.std(axis=0)
    scale[scale == 0] = 1
    reference = LogisticRegression(max_iter=1000).fit((x - x.mean(axis=0)) / scale, y)
    np.testing.assert_allclose(read_model(write_model(fitted, tmp_path / "l.npz")).predict(matrix),
                               reference.predict_proba((x - x.mean(axis=0)) / scale)[:, 1],
                               atol=1e-9)


def test_fitting_is_deterministic_under_a_seed(rows, tmp_path):
    features, matrix, height = rows
    files = [write_model(fit_model(matrix, height, estimator="hgb", target_kind="map",
                                   features=features.text(), columns=features.names, seed=7),
                         tmp_path / f"{i}.npz") for i in range(2)]
    first, second = (read_model(path) for path in files)
    assert first.header() == second.header()
    for key, value in first.arrays.items():
        np.testing.assert_array_equal(value, second.arrays[key])


def test_the_file_holds_no_pickle(rows, tmp_path):
    features, matrix, height = rows
    path = write_model(fit_model(matrix, height, estimator="hgb", target_kind="map",
                                 features=features.text(), columns=features.names),
                        tmp_path / "m.npz")
    with np.load(path, allow_pickle=False) as stored:  # would raise on an object array
        header = json.loads(str(stored["header"]))
        assert all(stored[key].dtype != object for key in stored.files)
    assert header["format"] == "pcsal-learned/1" and header["columns"] == features.names


@pytest.fixture
def model_file(rows, tmp_path):
    features, matrix, height = rows
    fitted = fit_model(matrix, height, estimator="hgb", target_kind="map",
                       features=features.text(), columns=features.names)
    return fitted, write_model(fitted, tmp_path / "m.npz")


def test_the_method_predicts_with_the_file(spiky, model_file):
    fitted, path = model_file
    vertices, _, _ = spiky
    method = make_method("learned", model=str(path))
    features = parse_feature_set(fitted.features)
    np.testing.assert_allclose(method.compute(vertices),
                               fitted.predict(feature_matrix(ShapeGeometry(vertices), features)),
                               atol=1e-12)
    assert len(method.get_params()["model_sha256"]) == 64  # the cache tells two fits apart


def test_a_copied_fit_keeps_its_cache_identity_and_another_fit_does_not(
        model_file, rows, tmp_path):
    _, path = model_file
    copy = tmp_path / "elsewhere" / "copy.npz"
    copy.parent.mkdir()
    copy.write_bytes(path.read_bytes())
    learned = type(make_method("learned"))
    same = [learned.map_identity(make_method("learned", model=str(p)).get_params())
            for p in (path, copy)]
    assert same[0] == same[1] and "model" not in same[0]
    features, matrix, height = rows
    other = write_model(fit_model(matrix, height[::-1].copy(), estimator="hgb",
                                  target_kind="map", features=features.text(),
                                  columns=features.names), tmp_path / "other.npz")
    assert learned.map_identity(make_method("learned", model=str(other)).get_params()) != same[0]
    # without a known SHA-256 (no file yet) the path is all there is to tell fits apart
    assert learned.map_identity({"model": "later.npz", "model_sha256": None})["model"] == \
        "later.npz"


def test_errors_name_the_file_and_both_sides(spiky, model_file, tmp_path, monkeypatch):
    path = model_file[1]
    vertices, _, _ = spiky
    with pytest.raises(ValueError, match="no model file"):
        make_method("learned").compute(vertices)
    with pytest.raises(ValueError, match=r"fitted with features 'invariant\+pose', but "
                                         r"features 'invariant' was asked for"):
        make_method("learned", model=str(path), features="invariant").compute(vertices)
    with pytest.raises(ValueError, match="fitted with target 'map', but target 'positives'"):
        make_method("learned", model=str(path), target="positives").compute(vertices)
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(path.read_bytes()[:200])
    with pytest.raises(ValueError, match=rf"{corrupt}: not a readable model file"):
        read_model(corrupt)
    with pytest.raises(ValueError, match="not a readable model file"):
        make_method("learned", model=str(corrupt)).compute(vertices)
    other = tmp_path / "other.npz"
    with zipfile.ZipFile(other, "w") as archive:
        archive.writestr("header.npy", b"")
    with pytest.raises(ValueError, match=f"{other}: not a readable"):
        read_model(other)
    monkeypatch.setattr(model_module, "pcsal_version", lambda: "9.9.9")
    with pytest.raises(ValueError, match=r"written by pcsal \S+, but this is pcsal 9.9.9"):
        read_model(path)
    monkeypatch.undo()
    changed = make_method("learned", model=str(path), model_sha256="0" * 64)
    with pytest.raises(ValueError, match="the file changed"):
        changed.compute(vertices)
    with pytest.raises(FileNotFoundError, match="no such file"):
        read_model(tmp_path / "missing.npz")


def test_a_file_whose_columns_are_not_this_versions_is_refused(spiky, rows, tmp_path):
    features, matrix, height = rows
    fitted = fit_model(matrix[:, :-1], height, estimator="linear", target_kind="map",
                       features=features.text(), columns=features.names[:-1])
    path = write_model(fitted, tmp_path / "short.npz")
    with pytest.raises(ValueError, match="are not the columns of feature set 'invariant\\+pose'"):
        make_method("learned", model=str(path)).compute(spiky[0])


def test_a_stacked_map_missing_for_a_shape_is_a_clear_error(spiky):
    with pytest.raises(ValueError, match=r"stacked map of 'lee' is missing.*needs a triangle mesh"):
        feature_matrix(ShapeGeometry(spiky[0]), parse_feature_set("maps:lee"))
