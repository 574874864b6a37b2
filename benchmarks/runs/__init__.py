"""Running benchmarks: method specs and grids, the runner, the map cache, manifests, robustness.

Modules: :mod:`~benchmarks.runs.specs` (``NAME:k=v`` specs, ``file:``, ``hs``),
:mod:`~benchmarks.runs.runner` (``run_benchmark``: check arguments, resume,
plan, compute, collect), :mod:`~benchmarks.runs.evaluation` (one model's maps
and scores, in a worker), :mod:`~benchmarks.runs.run_folder` (the run folder's
files, rows and resume state; ``load_run``), :mod:`~benchmarks.runs.requirements`
(the optional extras an option needs, checked first), :mod:`~benchmarks.runs.cache`
(content-addressed maps), :mod:`~benchmarks.runs.manifest` (``manifest.json``),
:mod:`~benchmarks.runs.robustness` (one run per perturbation level).
"""
