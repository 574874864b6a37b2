"""Imports run one way: a metric never knows the methods, benchmark rooms never import upward."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.paths import REPO

METHOD_MODULES = ("saliency.registry", "saliency.base", "saliency.scs", "saliency.peers")
ROOMS = ("runs", "figures", "reporting", "studies", "cli")
"""``benchmarks/`` rooms, lowest first: a room imports only rooms before it."""


def _modules_after_import(package: str) -> list[str]:
    code = f"import sys, {package}; print('\\n'.join(sorted(sys.modules)))"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True, cwd=REPO)
    return result.stdout.split()


@pytest.mark.parametrize("package", ["metrics", "datasets", "saliency.geometry"])
def test_package_imports_no_saliency_method(package):
    loaded = _modules_after_import(package)
    methods = [name for name in loaded if name.startswith(METHOD_MODULES)]
    assert methods == [], f"import {package} loads {methods}"


def _imported_benchmark_modules(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
    return {name for name in names if name.startswith("benchmarks.")}


@pytest.mark.parametrize("room", ROOMS)
def test_rooms_import_no_room_above_and_no_private_name_across(room):
    allowed = set(ROOMS[: ROOMS.index(room) + 1])
    for path in sorted((REPO / "benchmarks" / room).rglob("*.py")):
        for name in _imported_benchmark_modules(path):
            parts = name.split(".")
            if parts[1] in ROOMS:
                assert parts[1] in allowed, f"{path.relative_to(REPO)} imports {name}"
                if parts[1] != room:
                    assert not any(part.startswith("_") for part in parts[2:]), (
                        f"{path.relative_to(REPO)} imports the private {name}")
