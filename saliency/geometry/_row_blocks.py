"""Row-wise kernels run over blocks of rows in threads.

The numba kernels of this package compute each row (a neighbourhood, a
query, a coding problem) on its own and release the GIL (``nogil=True``),
so consecutive blocks of rows run on several cores from plain Python
threads. Each row is computed by the same code on the same inputs as in one
call over all rows, so the results are bit-identical for any number of
threads. Plain threads need no numba threading layer (OpenMP is not
fork-safe, the workqueue layer not thread-safe).

The number of threads is numba's setting, ``numba.config.NUMBA_NUM_THREADS``:
the usable CPUs unless the ``NUMBA_NUM_THREADS`` environment variable says
otherwise (joblib's worker processes set it to avoid oversubscription).

:func:`over_row_blocks` and :func:`stacked_over_row_blocks` run a kernel
over the blocks of :func:`row_blocks`; :func:`stable_argsort` is a threaded
stable sort; :func:`read_only` passes kernel inputs as read-only views, so
numba compiles each kernel once for :class:`ShapeGeometry`'s cached
(read-only) arrays and a caller's own (checked in a fresh interpreter by
``tests/saliency/geometry/test_row_blocks.py``). Kernels work over CSR
lists without per-entry temporaries.

Two more thread helpers live here: :func:`one_blas_thread`, for the small
dense products and eigenproblems that BLAS threads slow down, and
:class:`SideJobs`, independent jobs on a few threads beside the caller's.
"""

from __future__ import annotations

import functools
import itertools
import os
import threading
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import AbstractContextManager
from typing import TypeVar

import numba
import numpy as np
from threadpoolctl import ThreadpoolController

# fewer rows than this per block cost more in thread hand-off (~0.05 ms) than they save
MIN_ROWS_PER_BLOCK = 2048

Result = TypeVar("Result")

# set in the pool's threads while they run a block
_in_block = threading.local()
_executor: ThreadPoolExecutor | None = None
_executor_key: tuple[int, int] | None = None


def kernel_threads() -> int:
    """Threads the row-wise kernels use (numba's ``NUMBA_NUM_THREADS``)."""
    return max(1, int(numba.config.NUMBA_NUM_THREADS))


@functools.cache
def _blas_controller() -> ThreadpoolController:
    return ThreadpoolController()


def one_blas_thread() -> AbstractContextManager[object]:
    """A context in which BLAS and LAPACK run on one thread.

    ``threadpool_limits(1, user_api="blas")`` without its search of the
    loaded libraries at every call (4-15 ms a call: the controller that found
    them is kept). For products and eigenproblems too small for BLAS threads
    to pay: on a shared or busy machine they spend most of their time waiting
    (10-100x slower measured on the peers' small problems).
    """
    return _blas_controller().limit(limits=1, user_api="blas")


class SideJobs:
    """Jobs run on ``threads`` pool threads, or at once in the caller when ``threads`` is 1.

    Pass :func:`kernel_threads` (1 in a worker process that must not
    oversubscribe its cores). A context manager: leaving it waits for the jobs.
    """

    def __init__(self, threads: int):
        self._pool = ThreadPoolExecutor(max_workers=threads) if threads > 1 else None

    def submit(self, work: Callable[..., Result], *args: object) -> Future[Result]:
        """``work(*args)``, on a pool thread or (one thread) at once."""
        if self._pool is not None:
            return self._pool.submit(work, *args)
        done: Future[Result] = Future()
        done.set_result(work(*args))
        return done

    def __enter__(self) -> SideJobs:
        return self

    def __exit__(self, *exc: object) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)


def row_blocks(rows: int, threads: int | None = None) -> list[tuple[int, int]]:
    """Consecutive ``(start, stop)`` ranges covering ``range(rows)``, one per thread.

    At most ``threads`` blocks (default :func:`kernel_threads`) of at least
    :data:`MIN_ROWS_PER_BLOCK` rows each; one block for few rows.
    """
    threads = kernel_threads() if threads is None else threads
    count = int(max(1, min(threads, rows // MIN_ROWS_PER_BLOCK)))
    bounds = np.linspace(0, rows, count + 1).round().astype(np.int64)
    return [(int(start), int(stop)) for start, stop in itertools.pairwise(bounds)]


def _pool(workers: int) -> ThreadPoolExecutor:
    # a process forked from one with a pool has the pool object but not its threads
    global _executor, _executor_key
    key = (os.getpid(), max(workers, kernel_threads() - 1))
    if _executor_key != key:
        _executor = ThreadPoolExecutor(max_workers=key[1], thread_name_prefix="pcsal-rows")
        _executor_key = key
    return _executor


def over_row_blocks(
    rows: int, work: Callable[[int, int], Result], threads: int | None = None
) -> list[Result]:
    """``[work(start, stop) for (start, stop) in row_blocks(rows)]``, the blocks in threads.

    ``work`` must touch only its own rows of any output (for instance write
    into ``out[start:stop]``, or return a new array of those rows). Called
    from inside a block, it runs its blocks in that block's thread (waiting
    on the pool from one of its own threads could wait forever).

    Parameters
    ----------
    rows : int
        Number of rows.
    work : callable ``(start, stop) -> result``
        Usually a numba ``nogil`` kernel called on the rows' slices.
    threads : int, optional
        Default :func:`kernel_threads`.

    Returns
    -------
    list
        The results in row order (one per block).
    """
    blocks = row_blocks(rows, threads)
    if len(blocks) == 1 or getattr(_in_block, "active", False):
        return [work(start, stop) for start, stop in blocks]
    # the calling thread takes the first block while the pool's threads take the others
    futures = [_pool(len(blocks) - 1).submit(_run_block, work, start, stop)
               for start, stop in blocks[1:]]
    first = _run_block(work, *blocks[0])
    return [first, *(future.result() for future in futures)]


def _run_block(work: Callable[[int, int], Result], start: int, stop: int) -> Result:
    _in_block.active = True
    try:
        return work(start, stop)
    finally:
        _in_block.active = False


def stacked_over_row_blocks(
    rows: int, work: Callable[[int, int], np.ndarray | tuple[np.ndarray, ...]],
    threads: int | None = None,
) -> np.ndarray | tuple[np.ndarray, ...]:
    """:func:`over_row_blocks` for ``work`` returning the rows' arrays: joined along axis 0.

    ``work`` returns one array, or a tuple of arrays, with ``stop - start``
    rows each; the result has ``rows`` rows (the same type as ``work``'s).
    """
    parts = over_row_blocks(rows, work, threads)
    if len(parts) == 1:
        return parts[0]
    if isinstance(parts[0], tuple):
        return tuple(np.concatenate(column) for column in zip(*parts, strict=True))
    return np.concatenate(parts)


def stable_argsort(values: np.ndarray) -> np.ndarray:
    """``np.argsort(values, kind="stable")`` of a 1-D array, its blocks sorted in threads.

    Each block of :func:`row_blocks` is sorted on its own (numpy releases the
    GIL while sorting), then neighbouring sorted runs are merged, the earlier
    run first on ties: the same permutation as one stable sort. The
    permutation is int32 while it fits (the merge holds two copies of it).
    """
    values = np.ascontiguousarray(values)
    index = np.int32 if len(values) < 2**31 else np.int64

    def sorted_block(start: int, stop: int) -> np.ndarray:
        order = np.argsort(values[start:stop], kind="stable")
        order += start
        return order.astype(index, copy=False)

    runs = over_row_blocks(len(values), sorted_block)
    while len(runs) > 1:
        merged = [_merged_runs(values, runs[i], runs[i + 1]) for i in range(0, len(runs) - 1, 2)]
        runs = merged + runs[len(runs) - len(runs) % 2:]
    return runs[0]


@numba.njit(cache=True, nogil=True)
def _merged_runs(values, first, second):  # pragma: no cover - compiled
    """Merge two index runs sorted by ``values``, ``first``'s entries first on ties."""
    out = np.empty(first.shape[0] + second.shape[0], first.dtype)
    i = j = 0
    for slot in range(out.shape[0]):
        if j == second.shape[0] or (i < first.shape[0]
                                    and values[first[i]] <= values[second[j]]):
            out[slot] = first[i]
            i += 1
        else:
            out[slot] = second[j]
            j += 1
    return out


def read_only(array: np.ndarray) -> np.ndarray:
    """A read-only view of ``array`` (no copy), for an input of a numba kernel.

    numba compiles a kernel once per argument type, and a read-only array is
    a different type from a writable one: a kernel handed the cached,
    read-only arrays of :class:`~saliency.geometry.ShapeGeometry` by one
    caller and fresh writable ones by another is compiled twice. Handing it
    every input as a read-only view makes one type of each.
    """
    view = array.view()
    view.flags.writeable = False
    return view
