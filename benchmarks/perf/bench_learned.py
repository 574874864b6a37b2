"""Cost of the learned method: fitting on 190 models' cached feature rows, and predicting.

* ``test_fit_190_models``: one fit of the fixed HistGradientBoosting on the rows a
  190-model fit sees (2,000 rows a model, the 17 invariant columns plus 5 stacked
  maps; the features are cached, so a fit is this), with its peak Python
  memory (``tracemalloc``) printed; the issue's budget is 5 minutes on 2 cores.
* ``test_predict_against_scs``: ``learned`` (invariant features) and ``scs`` on
  the same 20,000-point cloud; the budget is the features' cost plus 2x SCS.
  Each of the three is timed :data:`ROUNDS` times, interleaved, on a fresh
  shape each time, and the fastest of each is compared, in wall time and in
  the process's CPU time (all threads): on a shared machine other jobs
  stretch the wall time of one round of the features alone by more than the
  trees cost, and the CPU time is the work itself. ``learned`` is its
  features plus its prediction (the model file read and checked, the rows
  rounded, the leaves found: nothing is computed twice), so the prediction
  alone, on the features already computed, is also timed against 2x SCS:
  the same bound without the features' round-to-round spread.

Run: ``pytest benchmarks/perf/bench_learned.py --benchmark-only -s``.
"""

from __future__ import annotations

import time
import tracemalloc

import numpy as np

from datasets.synthetic import bumpy_sphere_cloud
from saliency import make_method
from saliency.geometry import ShapeGeometry
from saliency.learned import feature_matrix, fit_model, parse_feature_set, write_model

FEATURES = "invariant+maps:lee+leifman+wu+cs+liu"
ROUNDS = 5


def test_fit_190_models(benchmark):
    features = parse_feature_set(FEATURES)
    rng = np.random.default_rng(0)
    matrix = rng.normal(size=(190 * 2000, len(features.names)))
    target = 1 / (1 + np.exp(-matrix[:, 0] - 0.5 * matrix[:, -1])) + 0.1 * rng.random(len(matrix))

    def fit():
        return fit_model(matrix, np.clip(target, 0, 1), estimator="hgb", target_kind="map",
                         features=features.text(), columns=features.names,
                         weights=np.full(len(matrix), 1 / 2000))

    tracemalloc.start()
    benchmark.pedantic(fit, rounds=1, iterations=1)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    print(f"\nfit on {len(matrix)} rows x {matrix.shape[1]} columns: peak Python memory "
          f"{peak / 2**20:.0f} MiB")


def test_predict_against_scs(benchmark, tmp_path):
    points = bumpy_sphere_cloud(20_000, seed=0)
    features = parse_feature_set("invariant")
    matrix = feature_matrix(ShapeGeometry(points), features)
    target = np.clip(matrix[:, 0] / matrix[:, 0].max(), 0, 1)
    path = write_model(fit_model(matrix, target, estimator="hgb", target_kind="map",
                                 features=features.text(), columns=features.names),
                       tmp_path / "m.npz")
    learned = make_method("learned", model=str(path))
    learned.compute(points)  # compile the kernels first
    make_method("scs").compute(points)

    def seconds(work) -> tuple[float, float]:
        wall, cpu = time.perf_counter(), time.process_time()
        work()
        return time.perf_counter() - wall, time.process_time() - cpu

    runs = {"scs": lambda: make_method("scs").compute(points),
            "features": lambda: feature_matrix(ShapeGeometry(points), features),
            "learned": lambda: learned.compute(points),
            "prediction": lambda: learned.fitted_model().predict(matrix)}
    times = {name: [] for name in runs}
    for _ in range(ROUNDS):
        for name, work in runs.items():
            times[name].append(seconds(work))
    benchmark.pedantic(learned.compute, args=(points,), rounds=1, iterations=1)
    for clock, column in (("wall", 0), ("cpu", 1)):
        best = {name: min(pair[column] for pair in pairs) for name, pairs in times.items()}
        budget = best["features"] + 2 * best["scs"]
        extra = best["learned"] - best["features"]  # the model file, the rounding, the trees
        print(f"\n{clock}, fastest of {ROUNDS}: scs {best['scs']:.2f} s, features "
              f"{best['features']:.2f} s, learned {best['learned']:.2f} s (budget: features + "
              f"2 x scs = {budget:.2f} s; learned / budget {best['learned'] / budget:.2f}; "
              f"learned - features {extra:.2f} s = {extra / best['scs']:.2f} x scs; prediction "
              f"{best['prediction']:.3f} s = {best['prediction'] / best['scs']:.2f} x scs)")
