"""The methods' maps did not move with their speed-up (issue 22): ``tests/support/saved_maps.py``.

A map is compared with its saved float32 copy, on any machine, to

* the float32 copy's own rounding (:data:`FLOAT32_ROUNDING` of each value), plus
* the round-off another CPU, BLAS or numba target leaves on it
  (:data:`CROSS_MACHINE`, a fraction of the map's largest |value|), or, for the
  methods of :data:`NEAR_TIES`, their measured local moves and correlation.

Bit identity (the sha256 of the float64 bytes) is an opt-in check for a refactor
that must not move a bit, on the machine that saved the maps:
``PCSAL_BIT_IDENTICAL=1 pytest tests/saliency/test_saved_maps.py`` (not for the
methods of :data:`ROUND_OFF_ONLY`, whose maps moved by round-off on purpose).
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from datasets import get_dataset
from tests.support.saved_maps import SAVED, fixture_path, key, map_digest, real_meshes, runner_maps

pytestmark = pytest.mark.cpu_sensitive

BIT_IDENTICAL = os.environ.get("PCSAL_BIT_IDENTICAL", "") not in ("", "0")
"""``PCSAL_BIT_IDENTICAL=1``: also require the saved sha256 of the float64 map."""

FLOAT32_ROUNDING = 2.0**-24
"""|float32(x) - x| <= 2^-24 |x|: how far the saved copy itself is from the map it copies."""

CROSS_MACHINE = 1e-9
"""Largest |map - saved copy| beyond :data:`FLOAT32_ROUNDING`, per max |map|.

Measured over every saved map (24 synthetic and 20 real meshes per method) between
this machine's defaults (AVX-512, numba for the host CPU) and the second numerical
configuration of ``tests/test_numerical_configurations.py`` (numpy's baseline SIMD,
numba for a generic CPU, one BLAS thread): at most 3.7e-17 for every method outside
:data:`NEAR_TIES` (1 - r <= 4.6e-15); none of those maps was bit-identical. 1e-9 keeps
a margin of 10^7 and still catches a change of one value by a millionth."""

NEAR_TIES: dict[str, tuple[float, float, str]] = {
    "tao": (5e-3, 2e-5, "on the rounded boxes (flat sides, exact symmetries) a few vertices "
                        "move by up to 1.8e-3 of the map's scale under another SIMD dispatch "
                        "of numpy (1 - r <= 1.1e-7); a discrete choice on near-ties"),
    "liu": (5e-3, 2e-5, "as Tao: up to 5.5e-4 on the rounded boxes (1 - r <= 4.6e-8)"),
    "lee": (5e-3, 2e-5, "up to 1.8e-3 of the scale at a few vertices (rounded_box_1, mesh 42), "
                        "1 - r <= 3.6e-6, on this machine too: the maps were saved with "
                        "another summation order (ROUND_OFF_ONLY)"),
}
"""Method -> (largest local move per max |map|, largest 1 - r, why): maps whose round-off is
amplified at a few vertices; still a real change (noise, a moved feature) fails."""

ROUND_OFF_ONLY: dict[str, str] = {
    "ss": "a different but exact eigensolver or another summation order moves the map by "
          "rounding only (the tolerance SS's maps were saved with)",
    "lee": "another summation order moves the map by rounding only (the tolerance Lee's maps "
           "were saved with)",
}
"""Method -> why its maps are not bit-identical to the saved ones even on the saving machine."""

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
    if BIT_IDENTICAL and method not in ROUND_OFF_ONLY:
        assert map_digest(values) == str(saved[key(part, model_id) + "/sha256"]), (
            f"{name} moved: not bit-identical (PCSAL_BIT_IDENTICAL)")
    kept = values[::int(saved[f"{part}/stride"])]
    reference = saved[key(part, model_id) + "/values"].astype(np.float64)
    assert kept.shape == reference.shape, f"{name}: {kept.shape} points, saved {reference.shape}"
    scale = max(float(np.abs(kept).max(initial=0.0)), float(np.abs(reference).max(initial=0.0)))
    beyond_float32 = np.abs(kept - reference) - FLOAT32_ROUNDING * np.abs(kept)
    local, correlation = NEAR_TIES.get(method, (CROSS_MACHINE, 0.0, ""))[:2]
    worst = float(beyond_float32.max(initial=0.0))
    assert worst <= local * scale, (
        f"{name} moved: {worst / max(scale, 1e-300):.3g} of the map's scale beyond float32 "
        f"rounding at vertex {int(np.argmax(beyond_float32)) * int(saved[f'{part}/stride'])} "
        f"(allowed {local:g})")
    if correlation and np.ptp(reference) > 0:
        r = np.corrcoef(kept, reference)[0, 1]
        assert 1 - r <= correlation, f"{name} moved: 1 - r = {1 - r:.3g} (allowed {correlation:g})"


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


@pytest.mark.parametrize("method", ["cs", "ls", "tao"])
def test_a_moved_map_is_caught(saved, method):
    """The check fails on a map changed in one value by a millionth (a near-ties method: by
    1 % of its scale), and on noise of 1 % of its spread."""
    synthetic = get_dataset("synthetic")
    model_id, _, values = next(runner_maps(synthetic, synthetic.ids[:1], [method]))
    check_map(saved[method], method, "synthetic", model_id, values)
    assert np.abs(values).max() <= 10  # so that a millionth is far beyond CROSS_MACHINE
    moved = values.copy()
    moved[0] += 1e-2 * np.abs(values).max() if method in NEAR_TIES else 1e-6
    with pytest.raises(AssertionError, match="moved"):
        check_map(saved[method], method, "synthetic", model_id, moved)
    noisy = values + np.random.default_rng(0).normal(scale=0.01 * np.std(values),
                                                     size=len(values))
    with pytest.raises(AssertionError, match="moved"):
        check_map(saved[method], method, "synthetic", model_id, noisy)


def test_bit_identity_is_opt_in(saved, monkeypatch):
    """A map moved by one ulp passes the default check and fails under PCSAL_BIT_IDENTICAL."""
    synthetic = get_dataset("synthetic")
    model_id, _, values = next(runner_maps(synthetic, synthetic.ids[:1], ["cs"]))
    ulp = values.copy()
    ulp[np.argmax(np.abs(ulp))] = np.nextafter(ulp[np.argmax(np.abs(ulp))], np.inf)
    monkeypatch.setattr(f"{__name__}.BIT_IDENTICAL", False)
    check_map(saved["cs"], "cs", "synthetic", model_id, ulp)
    monkeypatch.setattr(f"{__name__}.BIT_IDENTICAL", True)
    if map_digest(values) == str(saved["cs"][key("synthetic", model_id) + "/sha256"]):
        check_map(saved["cs"], "cs", "synthetic", model_id, values)  # the saving machine's bits
    with pytest.raises(AssertionError, match="not bit-identical"):
        check_map(saved["cs"], "cs", "synthetic", model_id, ulp)
