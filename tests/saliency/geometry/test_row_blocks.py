"""Row-wise kernels over blocks of rows in threads: same results for any thread count."""

from __future__ import annotations

import itertools
import multiprocessing
import os
import subprocess
import sys
import threading

import numpy as np
import pytest

import saliency.geometry._row_blocks as row_blocks_module
from benchmarks.studies.scs_readings import FIRST_BUILD
from datasets.synthetic import bumpy_sphere_cloud
from saliency.geometry import (
    SideJobs,
    ball_counts,
    ball_members,
    build_grid,
    one_blas_thread,
    over_row_blocks,
    read_only,
    row_blocks,
    stable_argsort,
    stacked_over_row_blocks,
)
from saliency.geometry._row_blocks import MIN_ROWS_PER_BLOCK
from saliency.scs import SparseCodingSaliency
from tests.support.paths import REPO


@pytest.fixture
def threads(monkeypatch):
    """Set the kernels' thread count (``NUMBA_NUM_THREADS`` is read once, at import)."""

    def set_threads(count: int) -> None:
        monkeypatch.setattr(row_blocks_module, "kernel_threads", lambda: count)

    return set_threads


@pytest.mark.parametrize("rows", [0, 1, MIN_ROWS_PER_BLOCK * 2 - 1, MIN_ROWS_PER_BLOCK * 7 + 3])
@pytest.mark.parametrize("count", [1, 2, 3, 8])
def test_row_blocks_cover_the_rows_in_order(rows, count):
    blocks = row_blocks(rows, count)
    assert blocks[0][0] == 0 and blocks[-1][1] == rows
    assert all(stop == start for (_, stop), (start, _) in itertools.pairwise(blocks))
    assert len(blocks) == max(1, min(count, rows // MIN_ROWS_PER_BLOCK))
    sizes = [stop - start for start, stop in blocks]
    assert len(blocks) == 1 or min(sizes) >= MIN_ROWS_PER_BLOCK


def test_over_row_blocks_runs_every_block_once_in_threads_and_keeps_order(threads):
    threads(4)
    rows = MIN_ROWS_PER_BLOCK * 4
    seen = np.zeros(rows, dtype=np.int64)
    together = threading.Barrier(4, timeout=20)  # broken unless the 4 blocks run at once

    def work(start, stop):
        seen[start:stop] += 1
        together.wait()
        return start, stop

    assert over_row_blocks(rows, work) == row_blocks(rows, 4)
    assert np.all(seen == 1)


def test_stacked_over_row_blocks_joins_arrays_and_tuples(threads):
    threads(3)
    rows = MIN_ROWS_PER_BLOCK * 3 + 5
    values = np.arange(rows * 2.0).reshape(rows, 2)
    assert np.array_equal(stacked_over_row_blocks(rows, lambda a, b: values[a:b] * 2), values * 2)
    first, second = stacked_over_row_blocks(rows, lambda a, b: (values[a:b, 0], values[a:b]))
    assert np.array_equal(first, values[:, 0]) and np.array_equal(second, values)


def test_blocks_split_inside_a_block_run_in_its_thread(threads):
    """Nested splits must not wait on a pool whose threads are all busy with the outer blocks."""
    threads(2)
    rows = MIN_ROWS_PER_BLOCK * 2

    def outer(start, stop):
        inner = over_row_blocks(rows, lambda a, b: threading.current_thread().name)
        return start, set(inner) == {threading.current_thread().name}

    assert over_row_blocks(rows, outer) == [(0, True), (MIN_ROWS_PER_BLOCK, True)]


def test_a_failing_block_raises_its_error(threads):
    threads(2)

    def work(start, stop):
        if start > 0:
            raise ValueError("second block")
        return start

    with pytest.raises(ValueError, match="second block"):
        over_row_blocks(MIN_ROWS_PER_BLOCK * 2, work)


@pytest.mark.parametrize("count", [1, 2, 3, 4])
def test_stable_argsort_is_numpys_stable_argsort(threads, count):
    threads(count)
    rng = np.random.default_rng(count)
    n = MIN_ROWS_PER_BLOCK * 5 + 17
    for values in (rng.integers(0, 4, n).astype(float), rng.random(n), np.zeros(n),
                   np.arange(n, 0, -1.0), rng.random(7)):
        assert np.array_equal(stable_argsort(values), np.argsort(values, kind="stable"))


def _blocks_in_child(queue):
    queue.put(over_row_blocks(MIN_ROWS_PER_BLOCK * 2, lambda start, stop: stop - start))


@pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(), reason="no fork")
def test_a_forked_process_gets_its_own_threads(threads):
    """A child forked while the pool has idle threads must not queue work for them."""
    threads(2)
    together = threading.Barrier(2, timeout=20)  # both of the parent's threads get started

    def size_once_both_run(start, stop):
        together.wait()
        return stop - start

    assert over_row_blocks(MIN_ROWS_PER_BLOCK * 2, size_once_both_run) == [MIN_ROWS_PER_BLOCK] * 2
    context = multiprocessing.get_context("fork")
    queue = context.Queue()
    child = context.Process(target=_blocks_in_child, args=(queue,))
    child.start()
    child.join(timeout=20)
    if child.exitcode is None:
        child.kill()
    assert child.exitcode == 0
    assert queue.get(timeout=5) == [MIN_ROWS_PER_BLOCK] * 2


@pytest.mark.parametrize("params", [{}, FIRST_BUILD, {"radius_rule": "adaptive"}],
                         ids=["defaults", "first_build", "adaptive"])
def test_scs_map_does_not_depend_on_the_thread_count(threads, params):
    points = bumpy_sphere_cloud(MIN_ROWS_PER_BLOCK * 3)
    threads(1)
    alone = SparseCodingSaliency(**params).compute(points)
    for count in (2, 3):
        threads(count)
        assert np.array_equal(SparseCodingSaliency(**params).compute(points), alone)


def test_ball_counts_and_members_do_not_depend_on_the_thread_count(threads):
    points = bumpy_sphere_cloud(MIN_ROWS_PER_BLOCK * 3)
    radii = np.random.default_rng(3).uniform(0.05, 0.2, len(points))
    grid = build_grid(points, 0.1)
    threads(1)
    counts = ball_counts(grid, points, radii)
    indptr, indices = ball_members(grid, points, radii)
    assert np.array_equal(np.diff(indptr), counts)
    assert counts.min() >= 1  # every point is in its own ball
    for count in (2, 3):
        threads(count)
        assert np.array_equal(ball_counts(grid, points, radii), counts)
        for sizes in (None, counts):
            again = ball_members(grid, points, radii, sizes)
            assert np.array_equal(again[0], indptr)
            assert np.array_equal(again[1], indices)


_ONE_TYPE_CHECK = """
import sys
import numba
from saliency import make_method
from saliency.geometry import ShapeGeometry
from tests.support.shapes import spiky_mesh, spiky_sphere
points = spiky_sphere(800)[0]
for name in ("cs", "ps", "ls", "leifman", "wu"):
    make_method(name).compute(points)
    make_method(name).compute(points, geometry=ShapeGeometry(points))
vertices, faces = spiky_mesh(3)[:2]
for name in ("lee", "tao"):
    make_method(name).compute(vertices, faces)
    make_method(name).compute(vertices, faces, geometry=ShapeGeometry(vertices, faces))
for module in list(sys.modules.values()):
    if not getattr(module, "__name__", "").startswith("saliency"):
        continue
    for name, kernel in vars(module).items():
        if isinstance(kernel, numba.core.registry.CPUDispatcher):
            writable = [tuple(t.copy(readonly=False) if isinstance(t, numba.types.Array) else t
                              for t in signature) for signature in kernel.signatures]
            if len(set(writable)) < len(writable):
                print(module.__name__, name)
"""


def test_kernels_take_one_type_for_cached_and_fresh_inputs(tmp_path):
    # ShapeGeometry's cached arrays are read-only, a caller's own are writable: the kernels get
    # both as read-only views (read_only), so that numba compiles each kernel once, not twice.
    # In a fresh interpreter (unit tests here call kernels with their own arrays on purpose)
    # and an empty kernel cache: a kernel loaded from the cache does not list the types its
    # inlined helpers were compiled for, so a warm cache would hide a second compile.
    root = REPO
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path), "PYTHONPATH": os.pathsep.join(
        [str(root), *filter(None, [os.environ.get("PYTHONPATH")])])}
    done = subprocess.run([sys.executable, "-c", _ONE_TYPE_CHECK], cwd=root, env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert done.stdout == "", f"kernels compiled for read-only and writable inputs:\n{done.stdout}"
    assert read_only(np.zeros(3)).flags.writeable is False


def _blas_threads() -> list[int]:
    from threadpoolctl import threadpool_info
    return [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"]


def test_one_blas_thread_limits_blas_inside_and_restores_it():
    before = _blas_threads()
    assert before, "numpy loads a BLAS"
    for _ in range(2):  # the second call reuses the cached controller
        with one_blas_thread():
            assert _blas_threads() == [1] * len(before)
            np.linalg.eigh(np.eye(8))
    assert _blas_threads() == before


@pytest.mark.parametrize("threads", [1, 2])
def test_side_jobs_give_each_result_and_run_in_the_caller_on_one_thread(threads):
    caller = threading.get_ident()
    with SideJobs(threads) as side:
        jobs = [side.submit(lambda a, b: (a * b, threading.get_ident()), a, 3) for a in range(4)]
        results = [job.result() for job in jobs]
    assert [value for value, _ in results] == [0, 3, 6, 9]
    on_caller = {ident == caller for _, ident in results}
    assert on_caller == ({True} if threads == 1 else {False})
