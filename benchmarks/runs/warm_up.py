"""Compile (or load) the methods' numba kernels before any model is timed.

The numba kernels of the methods (``cache=True``) are compiled on their first
call and written to numba's cache (``__pycache__`` beside the sources, or
``NUMBA_CACHE_DIR``); later processes load them from there. Without a
warm-up, the first model of every worker pays for it in its ``seconds``
(about 38 s for SCS on a fresh clone), and parallel workers each compile the
same kernels at once. :func:`warm_up` runs every method once on a small mesh:
the runner calls it in the parent before fanning out (so that the kernels are
compiled once and cached, and the time is recorded apart, as the manifest's
``compile_seconds``), and again in each worker before its first model, where
it only loads them from the cache. With several joblib workers,
:func:`warm_up_in_workers` compiles in the workers themselves, each taking
the next method as it frees (so two cores compile different kernels at once,
and a kernel one worker has cached is loaded, not compiled, by the other).
The cache's folder is :mod:`saliency._kernel_cache`'s.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence

import numpy as np

from benchmarks.runs.specs import MethodSpec
from saliency import make_method

#: subdivisions of the warm-up icosphere (642 vertices): big enough for every method's
#: neighbourhoods, small enough to cost well under a second once compiled
WARM_UP_SUBDIVISIONS = 3

#: only the package's own methods are warmed up **[choice]**: they hold the numba kernels,
#: and a method registered from elsewhere (a user's, a test's) is not run an extra time
OWN_PACKAGE = "saliency."

#: methods warmed up in one worker each, one after the other, before any other method is
#: handed out **[choice]**, from a measurement of the kernels compiled from an empty cache:
#: scs (36 s of CPU alone) and leifman (30 s) share 8 % of their compile time, so two workers
#: start apart; cs and lee mostly reuse scs's geometry kernels, ls reuses leifman's
#: distinctness kernel (handed to the other worker while leifman still compiled it, ls
#: compiled it again: 21 s instead of 2 s), and liu balances the two (about 40 s each)
WORKER_CHAINS = (("scs", "cs", "lee"), ("leifman", "ls", "liu"))

# methods already run in this process: once per method **[choice]**, with the parameters of
# its first spec (numba compiles per argument type, which parameter values do not change;
# a sweep's 30 variants of one method are not each run)
_warmed: set[str] = set()


@functools.cache
def warm_up_mesh() -> tuple[np.ndarray, np.ndarray]:
    """A bumpy icosphere, (642, 3) float64 vertices and (1280, 3) int64 faces.

    The bumps (a smooth function of the direction) keep curvature and saliency
    from being constant, so that no method takes a degenerate shortcut.
    """
    import trimesh  # a resumed run, which warms nothing up, does not import it

    sphere = trimesh.creation.icosphere(subdivisions=WARM_UP_SUBDIVISIONS)
    vertices = np.asarray(sphere.vertices, dtype=np.float64)
    x, y, z = vertices.T
    radius = 1.0 + 0.15 * np.sin(3 * x) * np.cos(2 * y) + 0.1 * z**3
    return vertices * radius[:, None], np.asarray(sphere.faces, dtype=np.int64)


def warm_up(specs: Sequence[MethodSpec]) -> float:
    """Run each method spec of ``specs`` once on :func:`warm_up_mesh`; return the seconds.

    Methods already run in this process (under any parameters), specs that
    are not methods (``hs``, map folders) and methods from outside
    :data:`OWN_PACKAGE` are skipped, so the call is free after the first.
    Best effort: a method that fails on the warm-up mesh is left for the
    models to report.

    Returns
    -------
    float
        Wall-clock seconds spent (compiling, or loading compiled kernels).
    """
    start = time.perf_counter()
    vertices, faces = warm_up_mesh()
    for spec in specs:
        if spec.kind != "method" or spec.name in _warmed:
            continue
        _warmed.add(spec.name)
        method = make_method(spec.name, **spec.params)
        if not type(method).__module__.startswith(OWN_PACKAGE):
            continue
        try:
            method.compute(vertices, faces)
        except Exception:  # the models themselves will report it
            continue
    return time.perf_counter() - start


def warm_up_in_workers(specs: Sequence[MethodSpec], jobs: int) -> float:
    """:func:`warm_up` spread over ``jobs`` joblib workers, one method at a time; the seconds.

    Each chain of :data:`WORKER_CHAINS` (its methods among ``specs``) goes to
    one worker, then every other method, one by one, to the next free worker;
    every worker warms what it is given and caches it, and
    the models that follow, on the same reusable workers, load the rest. The
    parent compiles nothing. ``jobs`` 1 is :func:`warm_up` here.

    Returns
    -------
    float
        Wall-clock seconds until every worker is done.
    """
    if jobs == 1:
        return warm_up(specs)
    from joblib import Parallel, delayed

    start = time.perf_counter()
    methods = {spec.name: spec for spec in specs if spec.kind == "method"}
    chains = [[methods[name] for name in chain if name in methods] for chain in WORKER_CHAINS]
    chained = {spec.name for chain in chains for spec in chain}
    batches = [chain for chain in chains if chain]
    batches += [[spec] for name, spec in methods.items() if name not in chained]
    Parallel(n_jobs=jobs, batch_size=1, pre_dispatch="n_jobs")(
        delayed(warm_up)(batch) for batch in batches)
    return time.perf_counter() - start
