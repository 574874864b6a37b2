"""The methods' maps did not move with their speed-up (issue 22): ``tests/support/saved_maps.py``.

Every map must be bit-identical to the saved one (sha256 of its float64
bytes), except for the methods in :data:`ROUND_OFF_ONLY`, whose maps may
differ by round-off only (the reason is given there): one of those must be
bit-identical or correlate with the saved float32 copy at r >= 0.9999.
"""

from __future__ import annotations

import numpy as np
import pytest

from datasets import get_dataset
from tests.support.saved_maps import SAVED, fixture_path, key, map_digest, real_meshes, runner_maps

MIN_CORRELATION = 0.9999

ROUND_OFF_ONLY: dict[str, str] = {
    "ps": "the principal axis from eigh of the 33 x 33 scatter matrix instead of the SVD of the "
          "(N, 33) data: an exact but different solver (1 - r <= 7e-15 on the saved maps)",
    "ls": "the mean of each point's smallest dissimilarities summed in increasing order inside "
          "the kernel instead of in np.partition's order by np.mean: summation order "
          "(1 - r <= 1.5e-15 on the saved maps)",
    "ss": "a different but exact eigensolver or another summation order moves the map by "
          "rounding only (the tolerance SS's maps were saved with)",
    "lee": "another summation order moves the map by rounding only (the tolerance Lee's maps "
           "were saved with)",
}
"""Method -> why its maps are equal to the saved ones only up to round-off."""

CHANGED_ON_PURPOSE: dict[tuple[str, str], str] = {
    ("ps", "blob"): "a fix, not a speed-up (commit 039c046): the blobs' FPFH are constant up to "
                    "round-off, and PS saved the eigenvector of the round-off (r = 0.13 with "
                    "itself after a 1e-12 jitter); it now returns the constant map 0",
}
"""(method, synthetic class) -> why those saved maps are wrong; the map must now be constant."""

METHODS = tuple(SAVED)
FULL_SYNTHETIC_BY_DEFAULT = ("ss", "lee")
"""Methods whose every synthetic map is checked in a default run (the others: one per class)."""


def saved_maps(method: str) -> dict[str, np.ndarray]:
    with np.load(fixture_path(method)) as data:
        return dict(data)


@pytest.fixture(scope="module")
def saved() -> dict[str, dict[str, np.ndarray]]:
    return {method: saved_maps(method) for method in METHODS}


def check_map(saved: dict[str, np.ndarray], method: str, part: str, model_id: str,
              values: np.ndarray) -> None:
    """Assert that ``method``'s map of ``model_id`` has not moved from the saved one."""
    name = f"{method}:{key(part, model_id)}"
    if part == "synthetic" and (method, model_id.rsplit("_", 1)[0]) in CHANGED_ON_PURPOSE:
        assert np.ptp(values) == 0, f"{name} moved: it must be constant now"
        return
    same_bits = map_digest(values) == str(saved[key(part, model_id) + "/sha256"])
    if method not in ROUND_OFF_ONLY:
        assert same_bits, f"{name} moved"
    kept = values[::int(saved[f"{part}/stride"])]
    reference = saved[key(part, model_id) + "/values"].astype(np.float64)
    assert kept.shape == reference.shape, f"{name}: {kept.shape} points, saved {reference.shape}"
    if same_bits:
        return
    if np.ptp(reference) == 0:  # a constant map (CS on the blobs) has no correlation
        assert np.allclose(kept, reference, atol=1e-6), f"{name} moved: the saved map is constant"
        return
    # float32 copies: the correlation of an unchanged map with its copy is 1 - O(1e-14)
    r = np.corrcoef(kept, reference)[0, 1]
    assert r >= MIN_CORRELATION, f"{name} moved: r = {r:.6f} against the saved map"


def check_part(saved: dict[str, np.ndarray], method: str, part: str, dataset,
               ids) -> None:
    for model_id, _, values in runner_maps(dataset, list(ids), [method]):
        check_map(saved, method, part, model_id, values)


@pytest.mark.parametrize("method", METHODS)
def test_file_holds_every_map(saved, method):
    maps = saved[method]
    synthetic_ids = get_dataset("synthetic").ids
    assert len(synthetic_ids) == 24
    expected = {key("synthetic", i) for i in synthetic_ids}
    expected |= {key("real", i) for i in SAVED[method].real_ids}
    assert len(SAVED[method].real_ids) == 20
    assert all(int(i) % 2 == 0 for i in SAVED[method].real_ids)  # dev meshes only
    stored = {name.rsplit("/", 1)[0] for name in maps if name.count("/") == 2}
    assert stored == expected
    for name in expected:
        assert maps[name + "/values"].dtype == np.float32
        assert len(str(maps[name + "/sha256"])) == 64
    assert set(maps) - {f"{n}/{w}" for n in expected for w in ("values", "sha256")} == {
        "synthetic/stride", "real/stride", "source"}
    assert str(maps["source"]) == SAVED[method].source
    assert fixture_path(method).stat().st_size <= 2 * 2**20


@pytest.mark.parametrize("method", METHODS)
def test_synthetic_maps_did_not_move_one_per_class(saved, method):
    synthetic = get_dataset("synthetic")
    firsts = [model_id for model_id in synthetic.ids if model_id.endswith("_1")]
    assert len(firsts) == len(synthetic.classes)
    check_part(saved[method], method, "synthetic", synthetic, firsts)


@pytest.mark.parametrize("method", [
    method if method in FULL_SYNTHETIC_BY_DEFAULT else pytest.param(method, marks=pytest.mark.slow)
    for method in METHODS])
def test_synthetic_maps_did_not_move(saved, method):
    synthetic = get_dataset("synthetic")
    check_part(saved[method], method, "synthetic", synthetic, synthetic.ids)


@pytest.mark.realdata
@pytest.mark.slow
@pytest.mark.parametrize("method", METHODS)
def test_real_maps_did_not_move(saved, shared_data, method):
    check_part(saved[method], method, "real", real_meshes(shared_data), SAVED[method].real_ids)


@pytest.mark.parametrize("method", ["cs", "ls"])
def test_a_moved_map_is_caught(saved, method):
    """The check fails on a map changed in one point by a millionth, or by noise."""
    synthetic = get_dataset("synthetic")
    model_id, _, values = next(runner_maps(synthetic, synthetic.ids[:1], [method]))
    check_map(saved[method], method, "synthetic", model_id, values)
    moved = values.copy()
    if method in ROUND_OFF_ONLY:  # r must fall below 0.9999, so the noise is large
        moved += np.random.default_rng(0).normal(scale=0.05 * np.std(values), size=len(values))
    else:
        moved[0] += 1e-6
    with pytest.raises(AssertionError, match="moved"):
        check_map(saved[method], method, "synthetic", model_id, moved)
