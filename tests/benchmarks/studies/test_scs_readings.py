"""The SCS readings study (benchmarks/studies/scs_readings.py): its rule, perturbations and rows."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from benchmarks.runs.specs import parse_spec
from benchmarks.studies.scs_readings import (
    FIRST_BUILD,
    READINGS,
    REFERENCES,
    choose_default,
    configurations,
    measure_stability,
    passes_gates,
    perturbed,
    spec_text,
)
from datasets.synthetic import bumpy_sphere_cloud
from saliency import make_method
from saliency.geometry import bounding_radius


def _summary(rows: dict[str, tuple[float, float, float, float]]) -> pd.DataFrame:
    return pd.DataFrame(rows, index=["landmarks_auc", "synthetic_auc",
                                     "stability_fig9_noise", "cost_vs_first_build"]).T


def test_the_default_is_the_best_mean_auc_among_the_stable_affordable_readings():
    summary = _summary({
        "first_build": (0.70, 0.70, 0.30, 1.0),  # best AUC but unstable
        "l2_minmax_k30": (0.62, 0.66, 0.91, 1.4),
        "l2_standard_r0.08": (0.66, 0.60, 0.95, 1.3),
        "l2_minmax_r0.08": (0.70, 0.66, 0.95, 3.0),  # stable, too slow on the mesh
        "cs": (0.90, 0.90, 0.99, 9.0),  # a reference is never chosen
    })
    assert choose_default(summary) == "l2_minmax_k30"
    # too slow on 10^6 points: the next one
    assert choose_default(summary, {"l2_minmax_k30": 4.0}) == "l2_standard_r0.08"
    assert passes_gates(summary, "l2_standard_r0.08", {})
    assert not passes_gates(summary, "l2_minmax_k30", {"l2_minmax_k30": 4.0})


def test_without_a_passing_reading_the_cheapest_stable_one_is_the_default():
    summary = _summary({
        "l2": (0.80, 0.80, 0.50, 1.0),  # fast and accurate, but unstable: the target comes first
        "l2_minmax_k30": (0.60, 0.60, 0.91, 1.54),  # just over the cost bound
        "l2_minmax_r0.08": (0.70, 0.70, 0.95, 2.2),
    })
    assert choose_default(summary) == "l2_minmax_k30"
    assert not passes_gates(summary, "l2_minmax_k30", {})
    # the 10^6-point cost counts once measured
    assert choose_default(summary, {"l2_minmax_k30": 4.0}) == "l2_minmax_r0.08"


def test_without_a_stable_reading_the_most_stable_affordable_one_is_the_default():
    summary = _summary({"first_build": (0.7, 0.7, 0.3, 1.0), "l2": (0.5, 0.5, 0.4, 1.0),
                        "l2_minmax_r0.08": (0.5, 0.5, 0.85, 3.0)})
    assert choose_default(summary) == "l2"
    assert not passes_gates(summary, "l2", {})
    with pytest.raises(ValueError, match="no SCS reading is stable"):
        choose_default(_summary({"l2": (0.5, 0.5, 0.5, 3.0)}))


def test_every_reading_spells_out_the_study_parameters_and_parses():
    assert READINGS["first_build"] == FIRST_BUILD
    for name, (method, params) in configurations().items():
        assert (name in READINGS) == (method == "scs")
        if method == "scs":
            assert set(FIRST_BUILD) <= set(params)
        assert parse_spec(spec_text(method, params)).params == params


def test_perturbations_are_seeded_and_sized():
    points = bumpy_sphere_cloud(800)
    noisy = perturbed(points, "fig9_noise", seed=3)
    assert np.array_equal(noisy, perturbed(points, "fig9_noise", seed=3))
    jitter = perturbed(points, "jitter_1e-3R", seed=3) - points
    assert np.std(jitter) == pytest.approx(1e-3 * bounding_radius(points), rel=0.1)
    with pytest.raises(ValueError, match="perturbation"):
        perturbed(points, "shake", seed=0)


def test_stability_is_measured_once_per_model_and_config(tmp_path):
    points = bumpy_sphere_cloud(500)
    mesh = tmp_path / "1.off"
    mesh.write_text(f"OFF\n{len(points)} 0 0\n"
                    + "".join(f"{x} {y} {z}\n" for x, y, z in points))
    configs = {"first_build": ("scs", {**FIRST_BUILD, "radius": 0.1}), "rs": ("rs", {})}
    out = tmp_path / "stability.csv"
    table = measure_stability(tmp_path, [1, 2], configs, out)
    # mesh 2 does not exist: skipped; both perturbations for each config
    assert len(table) == 4 and set(table["perturbation"]) == {"fig9_noise", "jitter_1e-3R"}
    scs = table[(table["config"] == "first_build") & (table["perturbation"] == "fig9_noise")]
    method = make_method("scs", **configs["first_build"][1])
    clean = method.compute(points)
    expected = np.corrcoef(clean, method.compute(perturbed(points, "fig9_noise", seed=1)))[0, 1]
    assert scs["stability_pearson"].item() == pytest.approx(expected)
    rs = table[table["config"] == "rs"]
    # the random baseline's map does not depend on the points: identical maps
    assert np.allclose(rs["stability_pearson"], 1.0)
    # a rerun computes nothing new
    before = out.read_text()
    measure_stability(tmp_path, [1], configs, out)
    assert out.read_text() == before
    # rows of other code are computed again
    stale = pd.read_csv(out).assign(code="0ld", stability_pearson=-1.0)
    stale.to_csv(out, index=False)
    again = measure_stability(tmp_path, [1], configs, out)
    pd.testing.assert_frame_equal(again.reset_index(drop=True), table.reset_index(drop=True))
    # two processes give the same rows
    parallel = measure_stability(tmp_path, [1, 2], configs, tmp_path / "parallel.csv", jobs=2)
    pd.testing.assert_frame_equal(parallel.reset_index(drop=True), table.reset_index(drop=True))
    assert set(REFERENCES) == {"cs", "pw"}
