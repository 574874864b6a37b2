"""Where numba caches the package's kernels, and that a changed kernel or helper is recompiled."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numba
import pytest

import saliency
from benchmarks.runs.cache import code_version
from saliency import _kernel_cache


@pytest.fixture
def numba_config(monkeypatch):
    """Restore numba's cache folder after a test that calls :func:`configure`."""
    monkeypatch.setattr(numba.config, "CACHE_DIR", numba.config.CACHE_DIR)
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    return monkeypatch


def test_the_package_caches_under_its_code_version():
    folder = Path(numba.config.CACHE_DIR)
    assert folder.name == code_version(saliency.SaliencyMethod)  # one folder per saliency code
    from saliency.geometry import _small_linalg

    cache_path = Path(_small_linalg.cholesky_solve._cache._cache_path)
    assert folder in cache_path.parents and os.access(folder, os.W_OK)


def test_folder_under_xdg_cache_home_or_numba_cache_dir(tmp_path, numba_config):
    package = tmp_path / "pkg"
    package.mkdir()
    (package / "a.py").write_text("x = 1\n")
    numba_config.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    folder = _kernel_cache.configure(package)
    assert folder == tmp_path / "xdg" / "pcsal" / "numba" / _kernel_cache.sources_hash(package)
    assert numba.config.CACHE_DIR == str(folder) and folder.is_dir()
    numba_config.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert _kernel_cache.configure(package).parent == tmp_path / "mine"


def test_any_source_edit_changes_the_folder(tmp_path):
    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    (package / "a.py").write_text("x = 1\n")
    (package / "sub" / "b.py").write_text("y = 2\n")
    first = _kernel_cache.sources_hash(package)
    assert _kernel_cache.sources_hash(package) == first
    (package / "sub" / "b.py").write_text("y = 3\n")
    assert _kernel_cache.sources_hash(package) != first
    (package / "sub" / "b.py").write_text("y = 2\n")
    assert _kernel_cache.sources_hash(package) == first
    (package / "sub" / "b.py").rename(package / "b.py")  # a move is a change too
    assert _kernel_cache.sources_hash(package) != first


def test_old_code_folders_are_pruned_to_the_most_recent(tmp_path, numba_config):
    package = tmp_path / "pkg"
    package.mkdir()
    (package / "a.py").write_text("x = 1\n")
    root = tmp_path / "numba"
    numba_config.setenv("NUMBA_CACHE_DIR", str(root))
    for age in range(20):
        old = root / f"old{age:02d}"
        old.mkdir(parents=True)
        os.utime(old, (1e9 - age, 1e9 - age))  # old00 the most recently used
    current = _kernel_cache.configure(package)
    kept = {p.name for p in root.iterdir()}
    assert kept == {current.name} | {f"old{age:02d}" for age in range(_kernel_cache.KEEP - 1)}


def test_unwritable_root_leaves_numba_as_it_was(tmp_path, numba_config):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    numba_config.setenv("NUMBA_CACHE_DIR", str(blocker / "under"))
    before = numba.config.CACHE_DIR
    assert _kernel_cache.configure(tmp_path) is None
    assert numba.config.CACHE_DIR == before


HELPER = """
import numba

@numba.njit(cache=True)
def helper():
    return {value}
"""

KERNEL = """
import numba

from {package}.helper import helper

@numba.njit(cache=True)
def kernel():
    return helper() + 100
"""

INIT = """
from pathlib import Path

from saliency import _kernel_cache

_kernel_cache.configure(Path(__file__).parent)
"""

PROBE = """
from {package}.kernel import kernel

print(kernel(), sum(kernel.stats.cache_hits.values()))
"""


def _probe(root: Path, package: str, cache: Path) -> tuple[int, int]:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache),
           "PYTHONPATH": os.pathsep.join([str(root), str(Path(saliency.__file__).parents[1])])}
    out = subprocess.run([sys.executable, "-c", PROBE.format(package=package)], env=env,
                         capture_output=True, text=True, check=True).stdout.split()
    return int(out[0]), int(out[1])


def test_a_changed_helper_in_another_file_recompiles_its_caller(tmp_path):
    """Numba alone would load ``kernel``'s stale machine code (it checks only kernel.py)."""
    package = tmp_path / "src" / "probe_kernels"
    package.mkdir(parents=True)
    (package / "__init__.py").write_text(INIT)
    (package / "kernel.py").write_text(KERNEL.format(package="probe_kernels"))
    (package / "helper.py").write_text(HELPER.format(value=1))
    cache = tmp_path / "cache"
    assert _probe(tmp_path / "src", "probe_kernels", cache) == (101, 0)  # compiled
    assert _probe(tmp_path / "src", "probe_kernels", cache) == (101, 1)  # loaded from the cache
    (package / "helper.py").write_text(HELPER.format(value=2))
    assert _probe(tmp_path / "src", "probe_kernels", cache) == (102, 0)  # recompiled
