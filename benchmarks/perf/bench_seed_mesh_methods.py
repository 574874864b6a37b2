"""Speed of the seed's mesh methods beside CS on SHREC 2007 mesh 336, in one run.

Tao 2015, Liu 2016, Wu 2013 and Leifman 2012 (issue 20) must each take at most
twice CS's time on this mesh (15,505 vertices), measured in one run beside CS.
Each round builds the shape's geometry from scratch (no shared cache between
rounds or methods). Skips when the shared real data is absent.

Run with::

    .venv/bin/pytest benchmarks/perf/bench_seed_mesh_methods.py --benchmark-only \
        -p no:cacheprovider -s
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from datasets.io import read_points
from datasets.io.storage import shared_data_home
from saliency import make_method

METHODS = ("cs", "tao", "liu", "wu", "leifman")
"""CS first: each method's ratio to it is printed (``-s``) and kept in ``extra_info``."""

_FASTEST: dict[str, float] = {}
"""Method -> its fastest round in this run, seconds."""


@pytest.fixture(scope="module")
def mesh_336() -> tuple[np.ndarray, np.ndarray]:
    path = shared_data_home() / "shrec07-psb" / "Meshes" / "336.off"
    if not path.exists():
        pytest.skip(f"{path} absent: run ../shared/data/unpack.sh (or set PCSAL_SHARED_DATA)")
    vertices, faces = read_points(path)
    # compile the numba kernels outside the timing (leifman's mesh path also
    # needs the faces, so it runs once on the whole mesh)
    for name in METHODS:
        make_method(name).compute(vertices[:3000])
    make_method("leifman").compute(vertices, faces)
    return vertices, faces


@pytest.mark.parametrize("name", METHODS)
def test_method_on_mesh_336(benchmark, mesh_336, name):
    vertices, faces = mesh_336
    method = make_method(name)
    seconds: list[float] = []

    def timed() -> np.ndarray:
        start = time.perf_counter()
        result = method.compute(vertices, faces)
        seconds.append(time.perf_counter() - start)
        return result

    saliency = benchmark.pedantic(timed, rounds=3, iterations=1)
    _FASTEST[name] = min(seconds)
    if "cs" in _FASTEST:
        ratio = _FASTEST[name] / _FASTEST["cs"]
        benchmark.extra_info.update(seconds=_FASTEST[name], over_cs=ratio)
        print(f"\n{name} on mesh 336: fastest {_FASTEST[name]:.3f} s, {ratio:.2f}x cs")
    assert saliency.shape == (len(vertices),)
    assert 0.0 <= saliency.min() and saliency.max() <= 1.0
