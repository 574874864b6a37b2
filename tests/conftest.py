"""Shared fixtures: where the optional real data lives."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.support.shared_data import shared_data_dir


@pytest.fixture(scope="session")
def shared_data() -> Path:
    folder = shared_data_dir()
    if folder is None:
        pytest.skip(
            "real data absent: run ../shared/data/unpack.sh (or set PCSAL_SHARED_DATA); "
            "a user's machine has no ../shared"
        )
    return folder


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Every test that takes ``shared_data`` is a ``realdata`` test, wherever it lives, so
    that ``-m realdata`` (or ``-m "not realdata"``) selects all of them."""
    for item in items:
        if "shared_data" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.realdata)
