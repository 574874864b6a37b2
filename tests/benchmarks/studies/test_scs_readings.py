"""The SCS readings study (benchmarks/studies/scs_readings.py): its rule, perturbations and rows."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from benchmarks.runs.specs import parse_spec
from benchmarks.studies.scs_readings import (
    FIRST_BUILD,
    GATE_PERTURBATIONS,
    GATES,
    READINGS,
    REFERENCES,
    choose_default,
    configurations,
    gate_model_ids,
    gate_rows,
    gate_table,
    measure_stability,
    missed_gates,
    perturbed,
    spec_text,
)
from datasets import get_dataset
from datasets.synthetic import bumpy_sphere_cloud
from saliency import make_method
from saliency.geometry import bounding_radius

COLUMNS = ["landmarks_auc", "synthetic_auc", "stability_fig9_noise", "rotation_min",
           "subsample_median", "cost_vs_first_build"]


def _summary(rows: dict[str, tuple[float, ...]]) -> pd.DataFrame:
    return pd.DataFrame(rows, index=COLUMNS).T


def test_the_default_is_the_best_mean_auc_among_the_readings_that_pass_every_gate():
    summary = _summary({
        "first_build": (0.70, 0.70, 0.30, 0.9999, 0.9, 1.0),  # best AUC but unstable
        "l2_minmax_k30": (0.75, 0.75, 0.91, 0.2, 0.9, 1.4),  # turns with the pose
        "l2_minmax_k30_inv": (0.62, 0.66, 0.91, 0.9995, 0.85, 1.4),
        "l2_standard_k30_inv": (0.66, 0.60, 0.95, 1.0, 0.81, 1.3),
        "l2_minmax_r0.08_inv": (0.70, 0.66, 0.95, 1.0, 0.9, 3.0),  # too slow on the mesh
        "cs": (0.90, 0.90, 0.99, 1.0, 0.9, 9.0),  # a reference is never chosen
    })
    assert choose_default(summary) == "l2_minmax_k30_inv"
    gates = gate_table(summary)
    assert list(gates.columns) == list(GATES) and "cs" not in gates.index
    assert gates.loc["l2_minmax_k30_inv"].all()
    assert missed_gates(gates)["l2_minmax_k30"] == "rotation"
    assert missed_gates(gates)["first_build"] == "stability"
    # too slow on 10^6 points: the next one
    assert choose_default(summary, {"l2_minmax_k30_inv": 4.0}) == "l2_standard_k30_inv"
    assert missed_gates(gate_table(summary, {"l2_minmax_k30_inv": 4.0}))[
        "l2_minmax_k30_inv"] == "cost"


def test_without_a_passing_reading_the_best_of_those_missing_fewest_gates_is_the_default():
    summary = _summary({
        "l2": (0.80, 0.80, 0.50, 0.5, 0.3, 1.0),  # misses three gates
        "l2_minmax_k30_inv": (0.60, 0.60, 0.91, 1.0, 0.4, 1.4),  # misses subsampling
        "l2_standard_k30_inv": (0.62, 0.62, 0.92, 1.0, 0.5, 1.4),  # misses subsampling
        "l2_minmax_r0.08_inv": (0.55, 0.55, 0.95, 1.0, 0.85, 2.2),  # misses the cost
        # rotation unmeasured: it fails that gate
        "l2_minmax_r0.05_inv": (0.70, 0.70, 0.95, np.nan, 0.4, 1.0),
    })
    assert choose_default(summary) == "l2_standard_k30_inv"
    assert missed_gates(gate_table(summary))["l2_minmax_r0.05_inv"] == "rotation, subsample"
    # the 10^6-point cost counts once measured: two gates missed, one fewer is better
    assert choose_default(summary, {"l2_standard_k30_inv": 4.0}) == "l2_minmax_k30_inv"
    with pytest.raises(ValueError, match="no SCS reading"):
        choose_default(_summary({"cs": (0.5, 0.5, 0.5, 1.0, 0.9, 3.0)}))


def test_gate_meshes_are_the_first_of_each_class():
    assert gate_model_ids([44, 2, 4, 22, 24, 382]) == [2, 22, 44, 382]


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
    # the same seeded computation twice in one process (determinism), not a committed value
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


@pytest.mark.realdata
def test_gate_rows_are_the_robustness_suites_subsample_and_seeded_rotations(shared_data):
    spec = f"landmarks:{shared_data / 'shrec07-landmarks-dev'}"
    configs = {"l2_minmax_k30_inv": ("scs", READINGS["l2_minmax_k30_inv"])}
    rows = pd.DataFrame(gate_rows(spec, 262, configs)).set_index("perturbation")
    assert list(rows.index) == list(GATE_PERTURBATIONS)
    # the invariant reading: the same map up to round-off under every rotation
    turned = rows.loc[[p for p in GATE_PERTURBATIONS if p.startswith("rotation")]]
    assert (turned["stability_pearson"] > 0.9999).all()
    # the subsample is the one a robustness run's subsample-0.25 level sees
    method = make_method("scs", **READINGS["l2_minmax_k30_inv"])
    clean = get_dataset(spec).load("262")
    small = get_dataset(spec, subsample=0.25, seed=0).load("262")
    expected = np.corrcoef(method.compute(clean.points),
                           small.to_vertices(method.compute(small.points)))[0, 1]
    assert rows.loc["subsample_0.25", "stability_pearson"] == pytest.approx(expected)


def test_scs_defaults_are_the_reading_the_committed_study_chose():
    summary = pd.read_csv(Path(__file__).parents[3] / "reports" / "scs_readings" / "summary.csv",
                          index_col="config")
    chosen = summary.index[summary["chosen"].eq("yes")]
    assert len(chosen) == 1
    defaults = make_method("scs").get_params()
    assert {key: defaults[key] for key in READINGS[chosen[0]]} == READINGS[chosen[0]]
