"""Where pcsal keeps its data: one answer per kind of folder, whatever the environment says."""

from __future__ import annotations

from pathlib import Path

import pytest

from datasets.io.storage import cache_home, data_home, shared_data_home

VARIABLES = ("PCSAL_DATA_DIR", "PCSAL_CACHE_DIR", "PCSAL_SHARED_DATA", "XDG_CACHE_HOME")


@pytest.fixture
def clean_environment(monkeypatch, tmp_path):
    for name in VARIABLES:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    return tmp_path


def test_defaults_follow_the_xdg_rule(clean_environment):
    home = clean_environment / "home"
    assert data_home() == home / ".cache" / "pcsal"
    assert cache_home() == home / ".cache" / "pcsal" / "maps"
    assert shared_data_home() == home / ".cache" / "pcsal-shared"


def test_an_empty_xdg_cache_home_counts_as_unset(clean_environment, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", "")
    home = clean_environment / "home"
    assert data_home() == home / ".cache" / "pcsal"
    assert cache_home() == home / ".cache" / "pcsal" / "maps"
    assert shared_data_home() == home / ".cache" / "pcsal-shared"
    assert Path() not in (data_home(), cache_home(), shared_data_home())


def test_xdg_cache_home_moves_every_folder(clean_environment, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(clean_environment / "xdg"))
    assert data_home() == clean_environment / "xdg" / "pcsal"
    assert cache_home() == clean_environment / "xdg" / "pcsal" / "maps"
    assert shared_data_home() == clean_environment / "xdg" / "pcsal-shared"


def test_own_variables_win(clean_environment, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(clean_environment / "xdg"))
    monkeypatch.setenv("PCSAL_DATA_DIR", str(clean_environment / "d"))
    monkeypatch.setenv("PCSAL_CACHE_DIR", str(clean_environment / "c"))
    monkeypatch.setenv("PCSAL_SHARED_DATA", str(clean_environment / "s"))
    assert (data_home(), cache_home(), shared_data_home()) == (
        clean_environment / "d", clean_environment / "c", clean_environment / "s")


def test_portable_path_text_names_roots_a_reader_can_set(clean_environment, monkeypatch):
    from datasets.io.storage import portable_path_text

    shared = clean_environment / "unpacked"
    monkeypatch.setenv("PCSAL_SHARED_DATA", str(shared))
    text = f"landmarks:{shared}/shrec07-landmarks-dev; landmarks at {shared}/shrec07-landmarks-dev"
    assert portable_path_text(text) == (
        "landmarks:$PCSAL_SHARED_DATA/shrec07-landmarks-dev; "
        "landmarks at $PCSAL_SHARED_DATA/shrec07-landmarks-dev")
    home = clean_environment / "home"
    assert portable_path_text(f"files:{home}/shapes") == "files:~/shapes"
    assert portable_path_text("synthetic") == "synthetic"
