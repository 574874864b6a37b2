"""The synthetic benchmark: shapes, determinism, participants, ground truth at the features."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from datasets import get_dataset
from datasets import synthetic as synthetic_module
from datasets.build_synthetic_release import regenerate, release_differences
from datasets.synthetic import PARTICIPANT_SIGMA, SYNTHETIC_CLASSES, SyntheticDataset
from datasets.synthetic_release import (
    RELEASE_CHECKSUM,
    RELEASE_PATH,
    ReleasedModel,
    read_release,
    write_release,
)


@pytest.fixture(scope="module")
def dataset() -> SyntheticDataset:
    return SyntheticDataset()


@pytest.fixture(scope="module")
def models(dataset):
    return {model.id: model for model in dataset}


def test_classes_and_ids(dataset):
    assert len(SYNTHETIC_CLASSES) >= 5
    assert len(dataset) == 4 * len(SYNTHETIC_CLASSES)
    for class_name in SYNTHETIC_CLASSES:
        assert [i for i in dataset.ids if dataset.class_of(i) == class_name] == [
            f"{class_name}_{k}" for k in range(1, 5)
        ]
    assert dataset.has_ground_truth
    assert "24 generated models" in dataset.describe()


def test_meshes_are_small_closed_unit_area_and_centred(models):
    for model in models.values():
        mesh = trimesh.Trimesh(model.vertices, model.faces, process=False)
        assert model.n_vertices <= 3000, model.id
        assert mesh.is_watertight, model.id
        assert mesh.area == pytest.approx(1.0, rel=1e-9), model.id
        np.testing.assert_allclose(model.vertices.mean(axis=0), 0, atol=1e-9)
        assert mesh.volume > 0, model.id  # consistently oriented, outward


def test_generation_is_deterministic_and_seeded(models):
    synthetic_module._generate.cache_clear()
    synthetic_module._shape.cache_clear()
    again = get_dataset("synthetic").load("creature_2")
    reference = models["creature_2"]
    np.testing.assert_array_equal(again.vertices, reference.vertices)
    np.testing.assert_array_equal(again.ground_truth, reference.ground_truth)
    for a, b in zip(again.participants, reference.participants, strict=True):
        np.testing.assert_array_equal(a, b)
    other = get_dataset("synthetic:seed=1").load("creature_2")
    assert not np.allclose(other.vertices, reference.vertices)


def test_loaded_models_do_not_share_the_cache(dataset):
    model = dataset.load("spiky_sphere_1")
    model.vertices[:] = 0
    model.ground_truth[:] = 0
    fresh = dataset.load("spiky_sphere_1")
    assert np.abs(fresh.vertices).max() > 0 and fresh.ground_truth.max() == 1


def test_participants(dataset, models):
    for model_id, model in models.items():
        assert len(model.participants) == 24
        assert all(len(p) >= 1 for p in model.participants)
        salient = dataset.salient_vertices(model_id)
        if len(salient) == 0:
            continue
        # most picks land within 3.5 σ_p (Euclidean) of a salient vertex; a few stray
        distance = cKDTree(model.vertices[salient]).query(
            model.vertices[np.concatenate(model.participants)]
        )[0]
        assert np.mean(distance <= 3.5 * PARTICIPANT_SIGMA) >= 0.8, model_id
    assert len(SyntheticDataset(n_participants=5).load("blob_1").participants) == 5


def test_ground_truth_peaks_at_the_salient_vertices(dataset, models):
    for model_id, model in models.items():
        salient = dataset.salient_vertices(model_id)
        truth = model.ground_truth
        assert truth.min() == 0 and truth.max() == 1
        if len(salient) == 0:
            continue
        tree = cKDTree(model.vertices)
        near_each = [truth[tree.query_ball_point(model.vertices[v], 0.05)].max() for v in salient]
        assert min(near_each) >= 0.15, model_id
        distance = np.linalg.norm(model.vertices - model.vertices[np.argmax(truth)], axis=1)
        assert distance[salient].min() <= 3 * PARTICIPANT_SIGMA, model_id
        far = cKDTree(model.vertices[salient]).query(model.vertices)[0] > 0.15
        assert np.mean(truth[far] > 0) < 0.06, model_id


def test_blobs_have_no_salient_vertices(dataset, models):
    for k in range(1, 5):
        assert len(dataset.salient_vertices(f"blob_{k}")) == 0
        assert all(len(p) == 3 for p in models[f"blob_{k}"].participants)


def test_errors():
    with pytest.raises(ValueError, match="no model with id 'cube_1'"):
        SyntheticDataset().load("cube_1")
    with pytest.raises(ValueError, match="no model with id 'blob_5'"):
        SyntheticDataset().class_of("blob_5")
    with pytest.raises(ValueError, match="n_participants must be >= 2"):
        SyntheticDataset(n_participants=1)
    with pytest.raises(ValueError, match="synthetic: bad argument 'size=3'"):
        get_dataset("synthetic:size=3")
    with pytest.raises(ValueError, match="seed must be an integer"):
        get_dataset("synthetic:seed=x")


def test_generated_models_are_kept_on_disk_exactly(tmp_path, monkeypatch):
    """A seed other than the shipped default's is generated once and kept on disk."""
    monkeypatch.setenv("PCSAL_DATA_DIR", str(tmp_path))
    generated = synthetic_module.generate_model(1, "creature", 1, 24)  # creature_2, no disk
    synthetic_module._generate.cache_clear()
    get_dataset("synthetic:seed=1").load("creature_2")  # generates and keeps it
    path = synthetic_module.generated_path(1, "creature", 1, 24)
    assert path.is_file() and path.parent == tmp_path / "synthetic"
    assert synthetic_module.generated_path(1, "creature", 1, 12) != path  # other arguments
    made = []
    original = synthetic_module.simulate_participants
    monkeypatch.setattr(synthetic_module, "simulate_participants",
                        lambda *args: made.append(1) or original(*args))

    def reloaded():
        synthetic_module._generate.cache_clear()
        return get_dataset("synthetic:seed=1").load("creature_2")

    model = reloaded()
    assert made == []  # read back, not generated
    np.testing.assert_array_equal(model.vertices, generated.shape.vertices)
    np.testing.assert_array_equal(model.faces, generated.shape.faces)
    np.testing.assert_array_equal(model.ground_truth, generated.ground_truth)
    assert model.vertices.dtype == np.float64 and model.faces.dtype == generated.shape.faces.dtype
    assert len(model.participants) == len(generated.participants) == 24
    for ours, theirs in zip(model.participants, generated.participants, strict=True):
        np.testing.assert_array_equal(ours, theirs)
        assert ours.dtype == theirs.dtype
    path.write_bytes(b"not an npz")  # a damaged file is generated again and replaced
    again = reloaded()
    assert made == [1]
    np.testing.assert_array_equal(again.ground_truth, generated.ground_truth)
    assert reloaded() is not None and made == [1]
    synthetic_module._generate.cache_clear()  # later tests generate under their own settings


@pytest.mark.cpu_sensitive
def test_the_default_is_the_shipped_release_on_every_machine(monkeypatch):
    """``synthetic`` is read from the package, never generated: one checksum everywhere."""
    assert RELEASE_CHECKSUM == "85ebfa300374605c"  # the committed baseline's dataset
    assert RELEASE_PATH.is_file() and RELEASE_PATH.stat().st_size <= 3 * 2**20
    monkeypatch.setattr(synthetic_module, "generate_model", lambda *a: pytest.fail("generated"))
    synthetic_module._generate.cache_clear()
    try:
        dataset = get_dataset("synthetic")
        assert dataset.checksum() == RELEASE_CHECKSUM
        shipped = read_release()
        for model_id in dataset.ids:
            model = dataset.load(model_id)
            # the same file's bytes read twice, not a computation: exact on any CPU
            np.testing.assert_array_equal(model.vertices, shipped[model_id].vertices)
            np.testing.assert_array_equal(dataset.salient_vertices(model_id),
                                          shipped[model_id].salient)
            assert model.faces.dtype == np.int64
    finally:
        synthetic_module._generate.cache_clear()


@pytest.mark.cpu_sensitive
def test_the_generator_still_makes_the_shipped_release():
    """The script that made the file makes it again here, to round-off (1e-12; 6.7e-16 measured
    between AVX-512 and AVX2), with identical faces, salient vertices and selections."""
    assert release_differences(read_release(), regenerate()) == []


def test_release_differences_name_what_moved():
    shipped = read_release()
    model_id = "spindle_2"
    base = shipped[model_id]
    moved_vertices = base.vertices.copy()
    moved_vertices[7, 1] += 1e-9
    changed = dict(shipped)
    changed[model_id] = ReleasedModel(moved_vertices, base.faces, base.salient,
                                      base.ground_truth, (base.participants[0] + 1,
                                                          *base.participants[1:]))
    assert release_differences(shipped, changed) == [
        "spindle_2: participants' selections differ",
        "spindle_2: vertices differ by up to 1e-09"]


def test_release_round_trip_and_bad_files(tmp_path):
    shipped = read_release()
    path = tmp_path / "release.npz"
    write_release(path, {"blob_1": shipped["blob_1"]})
    again = read_release(path)
    assert list(again) == ["blob_1"] and release_differences({"blob_1": shipped["blob_1"]},
                                                             again) == []
    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"not an npz")
    with pytest.raises(ValueError, match=r"broken\.npz: cannot read the shipped synthetic"):
        read_release(broken)
    other = tmp_path / "other.npz"
    np.savez(other, version=np.array(99), ids=np.array(["blob_1"]))
    with pytest.raises(ValueError, match=r"other\.npz: synthetic release version 99"):
        read_release(other)
    partial = tmp_path / "partial.npz"
    np.savez(partial, version=np.array(1), ids=np.array(["blob_1"]))
    with pytest.raises(ValueError, match=r"partial\.npz: model 'blob_1' lacks vertices"):
        read_release(partial)
