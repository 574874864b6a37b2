"""The content-addressed map cache."""

from __future__ import annotations

import numpy as np

from benchmarks.runs.cache import MapCache, cache_key, code_version
from datasets.io.storage import cache_home
from saliency.peers import RandomSaliency
from saliency.registry import METHODS


def test_keys_change_with_every_part():
    base = cache_key("scs", {"lam": 0.9}, "abc", "v1")
    assert base == cache_key("scs", {"lam": 0.9}, "abc", "v1")
    variants = [
        cache_key("rs", {"lam": 0.9}, "abc", "v1"),
        cache_key("scs", {"lam": 0.5}, "abc", "v1"),
        cache_key("scs", {"lam": 0.9}, "abd", "v1"),
        cache_key("scs", {"lam": 0.9}, "abc", "v2"),
    ]
    assert len({base, *variants}) == 5
    # parameter order does not matter
    assert cache_key("x", {"a": 1, "b": 2}, "m") == cache_key("x", {"b": 2, "a": 1}, "m")


def test_round_trip_corrupt_entries_and_disabled(tmp_path):
    cache = MapCache(tmp_path)
    key = cache_key("rs", {"seed": 0}, "abc")
    assert cache.get(key) is None
    values = np.random.default_rng(0).random(50)
    cache.put(key, values, 1.5)
    hit = cache.get(key)
    np.testing.assert_array_equal(hit.values, values)
    assert hit.seconds == 1.5
    assert cache.path(key).parent.name == key[:2]
    cache.path(key).write_bytes(b"not an npz")
    assert cache.get(key) is None and not cache.path(key).exists()
    off = MapCache(tmp_path / "off", enabled=False)
    off.put(key, values, 1.0)
    assert off.get(key) is None and not (tmp_path / "off").exists()


def test_code_version_covers_the_whole_method_package():
    assert code_version(RandomSaliency) == code_version(METHODS["rs"])
    assert len({code_version(cls) for cls in METHODS.values()}) == 1  # all of saliency/


def test_default_folder_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("PCSAL_CACHE_DIR", str(tmp_path / "x"))
    assert cache_home() == tmp_path / "x"
    monkeypatch.delenv("PCSAL_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_home() == tmp_path / "xdg" / "pcsal" / "maps"


def test_scores_round_trip(tmp_path):
    cache = MapCache(tmp_path)
    key = cache_key("hs", {"seed": 0}, "mesh")
    assert cache.get_scores(key) is None
    cache.put_scores(key, {"auc": 0.6, "nss": 1.25}, 2.0)
    hit = cache.get_scores(key)
    assert hit.values == {"auc": 0.6, "nss": 1.25} and hit.seconds == 2.0
