"""The landmarks dataset (Kim et al. 2011 ``Corrs/<id>.vts``) on fixtures, and on the dev half."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from benchmarks.reporting.tables import table1
from benchmarks.runs.cache import MapCache
from benchmarks.runs.run_folder import load_run
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import parse_spec_list
from datasets import get_dataset
from datasets.io import InputError
from datasets.landmarks import LandmarksDataset
from metrics import saliency_from_points
from metrics.geodesic import truncated_geodesic_distances
from metrics.ground_truth import default_sigma
from tests.support.dataset_layouts import LANDMARK_MESH as MESH
from tests.support.dataset_layouts import LANDMARKS, make_landmarks, write_off, write_vts


@pytest.fixture(autouse=True)
def data_cache(tmp_path, monkeypatch) -> Path:
    """get_dataset keeps built maps under $PCSAL_DATA_DIR: a fresh folder per test."""
    monkeypatch.setenv("PCSAL_DATA_DIR", str(tmp_path / "data-cache"))
    return tmp_path / "data-cache" / "ground_truth"


def test_models_ground_truth_and_positives(tmp_path):
    dataset = get_dataset(f"landmarks:{make_landmarks(tmp_path)}")
    assert dataset.ids == ["2", "22", "24"]
    assert dataset.unlabelled_ids == ["4"]
    assert dataset.has_ground_truth
    model = dataset.load("22")
    assert model.class_name == "cup"
    assert model.participants is None
    np.testing.assert_array_equal(model.positives, [5, 600])
    np.testing.assert_array_equal(model.faces, MESH.faces)
    # the protocol's map over the landmark vertices: 1 on them, 0 beyond 3 sigma of both
    np.testing.assert_allclose(
        model.ground_truth, saliency_from_points(MESH, [[5, 600]]), atol=1e-12
    )
    assert model.ground_truth[[5, 600]].tolist() == pytest.approx([1.0, 1.0], abs=1e-6)
    reach = truncated_geodesic_distances(MESH, [5, 600], 3 * default_sigma(MESH))
    outside = np.setdiff1d(np.arange(len(MESH.vertices)), reach.indices)
    assert len(outside) > 500 and not model.ground_truth[outside].any()
    np.testing.assert_array_equal(dataset.ground_truth("22"), model.ground_truth)
    (tmp_path / "Meshes" / "24.off").unlink()
    fewer = LandmarksDataset(tmp_path)
    assert fewer.ids == ["2", "22"] and fewer.meshless_ids == ["24"]
    assert "1 landmark file(s) without a mesh, not used: 24" in fewer.describe()
    text = dataset.describe()
    assert "3 models" in text and "even ids 2..24 only" in text
    assert "human baseline (HS): not available" in text
    assert "1 mesh(es) without landmarks, not used: 4" in text
    assert "ignored 1 other file(s) (e.g. 2.sym.info)" in text


def test_built_maps_are_kept_in_the_cache_folder(tmp_path, data_cache, monkeypatch):
    folder = make_landmarks(tmp_path / "data")
    first = get_dataset(f"landmarks:{folder}")
    truths = {i: first.ground_truth(i) for i in first.ids}
    assert len(list(data_cache.glob("*.npy"))) == 3

    def no_build(*args, **kwargs):
        raise AssertionError("the map was rebuilt")

    monkeypatch.setattr("datasets.landmarks.saliency_from_points", no_build)
    second = get_dataset(f"landmarks:{folder}")
    np.testing.assert_array_equal(second.load("22").ground_truth, truths["22"])
    np.testing.assert_array_equal(second.ground_truth("2"), truths["2"])
    assert not second.ground_truth("2").flags.writeable
    write_vts(folder / "Corrs" / "24.vts", [42], MESH.vertices)  # new content: a new key
    with pytest.raises(AssertionError, match="rebuilt"):
        get_dataset(f"landmarks:{folder}").ground_truth("24")
    uncached = LandmarksDataset(folder)  # no cache folder: nothing read from it
    with pytest.raises(AssertionError, match="rebuilt"):
        uncached.ground_truth("2")


def test_corrs_alone_with_the_meshes_elsewhere(tmp_path):
    make_landmarks(tmp_path / "bim", meshes=tmp_path / "SchellingData" / "SchellingData")
    with pytest.raises(InputError, match="no Meshes/ folder next to Corrs/"):
        get_dataset(f"landmarks:{tmp_path / 'bim'}")
    dataset = get_dataset(f"landmarks:{tmp_path / 'bim'}", meshes=tmp_path / "SchellingData")
    assert dataset.mesh_folder == tmp_path / "SchellingData" / "SchellingData" / "Meshes"
    assert dataset.load("2").positives.tolist() == [0, 17, 300]
    with pytest.raises(ValueError, match="meshes applies to the landmarks dataset only"):
        get_dataset("synthetic", meshes=tmp_path)


def test_checksum_follows_the_files(tmp_path):
    first = LandmarksDataset(make_landmarks(tmp_path / "a")).checksum()
    assert LandmarksDataset(make_landmarks(tmp_path / "b")).checksum() == first
    write_vts(tmp_path / "b" / "Corrs" / "24.vts", [42], MESH.vertices)
    assert LandmarksDataset(tmp_path / "b").checksum() != first


def _rewrite_line(path: Path, number: int, text: str) -> None:
    lines = path.read_text().splitlines()
    lines[number - 1] = text
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("17 0.1 0.2", r"2\.vts:2: expected 4 columns \(vertex_id x y z\), got 3"),
        ("17 0.1 0.2 0.3 9", r"2\.vts:2: expected 4 columns"),
        ("17 0.1 zero 0.3", r"2\.vts:2: a field is not a number"),
        ("17 0.1 nan 0.3", r"2\.vts:2: NaN or infinite"),
        ("1.5 0 0 0", r"2\.vts:2: vertex_id 1\.5 is not a 0-based vertex index"),
        ("642 0 0 0", r"2\.vts:2: vertex_id 642 out of range for a mesh with 642 vertices"),
        ("17 0.5 0.5 0.5", r"2\.vts:2: landmark at \(0\.5, 0\.5, 0\.5\) but vertex 17 is at"),
    ],
)
def test_bad_landmark_lines_name_the_file_and_line(tmp_path, line, message):
    make_landmarks(tmp_path)
    _rewrite_line(tmp_path / "Corrs" / "2.vts", 2, line)
    dataset = LandmarksDataset(tmp_path)
    dataset.load("22")  # the others are fine
    with pytest.raises(InputError, match=message):
        dataset.load("2")
    with pytest.raises(InputError, match=message):
        dataset.ground_truth("2")


def test_rescaled_meshes_get_a_hint(tmp_path):
    make_landmarks(tmp_path)
    write_off(tmp_path / "Meshes" / "2.off", MESH.vertices / 3.5, MESH.faces)
    hint = r"2\.vts:1: .*all landmarks match the mesh scaled by 3\.5"
    with pytest.raises(InputError, match=hint):
        LandmarksDataset(tmp_path).load("2")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda r: [p.unlink() for p in (r / "Meshes").glob("*.off")], r"no <id>\.off meshes"),
        (lambda r: [(r / "Meshes" / f"{i}.off").unlink() for i in LANDMARKS],
         "no landmark file has a mesh"),
        (lambda r: (r / "Corrs" / "horse.vts").write_text("0 0 0 0\n"), "not a landmark"),
        (lambda r: (r / "Corrs" / "401.vts").write_text("0 0 0 0\n"), "outside the SHREC 2007"),
        (lambda r: (r / "Corrs" / "02.vts").write_text("0 0 0 0\n"), "several files for id 2"),
        (lambda r: [p.unlink() for p in (r / "Corrs").glob("*.vts")], "no <id>.vts"),
    ],
)
def test_construction_errors(tmp_path, change, message):
    make_landmarks(tmp_path)
    change(tmp_path)
    with pytest.raises(InputError, match=message):
        LandmarksDataset(tmp_path)


def test_empty_landmark_file(tmp_path):
    make_landmarks(tmp_path)
    (tmp_path / "Corrs" / "24.vts").write_text("\n")
    with pytest.raises(InputError, match=r"24\.vts: the file is empty"):
        LandmarksDataset(tmp_path).load("24")


def test_run_refuses_hs_and_table1_says_published_columns_do_not_apply(tmp_path):
    dataset = LandmarksDataset(make_landmarks(tmp_path / "data"))
    cache = MapCache(tmp_path / "cache")
    with pytest.raises(ValueError, match="method hs: landmarks: one annotation per model"):
        run_benchmark(dataset, parse_spec_list("rs,hs"), tmp_path / "runs" / "x", cache=cache,
                      progress=False)
    run_benchmark(dataset, parse_spec_list("rs"), tmp_path / "runs" / "r", cache=cache,
                  progress=False)
    run = load_run(tmp_path / "runs" / "r")
    assert set(run.results["status"]) == {"ok"}
    assert "nss_per_participant" not in set(run.results["metric"])  # no participants
    table = table1(run)
    assert list(table.stats.index) == ["human", "cup", "Average"]
    assert table.published is None
    assert any("not applicable" in note and "landmarks" in note for note in table.notes())


@pytest.fixture(scope="module")
def landmarks_dev(shared_data):
    folder = shared_data / "shrec07-landmarks-dev"
    if not (folder / "Corrs").is_dir():
        pytest.skip("shrec07-landmarks-dev absent: run ../shared/data/unpack.sh")
    return folder


@pytest.mark.realdata
def test_dev_half_loads(landmarks_dev, shared_data):
    dataset = get_dataset(f"landmarks:{landmarks_dev}")
    assert len(dataset.ids) == 190 and all(int(i) % 2 == 0 for i in dataset.ids)
    assert not set(dataset.ids) & {str(i) for i in range(361, 381)}  # no vase has landmarks
    assert "261" not in dataset.ids and "262" in dataset.ids  # springs are here
    human = dataset.load("2")
    assert human.class_name == "human" and len(human.positives) == 36
    spring = dataset.load("262")
    assert spring.class_name == "spring" and len(spring.positives) == 2
    assert spring.ground_truth.max() == 1.0 and (spring.ground_truth > 0).sum() < 50
    # Corrs/ alone, with the PSB copies of the same meshes
    other = get_dataset(f"landmarks:{landmarks_dev}", meshes=shared_data / "shrec07-psb")
    assert other.meshless_ids == [str(i) for i in range(262, 281, 2)]  # PSB has no springs
    # same vertices; the dev archive's triangulation differs from PSB's in places (edge
    # flips), so the geodesic maps agree closely but not exactly
    psb = other.load("2")
    np.testing.assert_array_equal(psb.vertices, human.vertices)
    np.testing.assert_array_equal(psb.positives, human.positives)
    assert np.corrcoef(psb.ground_truth, human.ground_truth)[0, 1] > 0.99
