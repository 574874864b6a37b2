"""CI regression check: rerun part of the synthetic benchmark and compare with the baseline.

The committed baseline (reports/baselines/synthetic.json) is the full
``pcsal reproduce --no-sweep`` run; this test reruns a few models with
every baseline method, without any cache, and requires that no score
dropped.
"""

from __future__ import annotations

import pytest

from benchmarks.cli import main
from benchmarks.reporting.compare import compare_run, read_baseline
from benchmarks.runs.run_folder import load_run
from datasets import get_dataset
from tests.support.paths import REPO

BASELINE = REPO / "reports" / "baselines" / "synthetic.json"
MODELS = "spiky_sphere_1,creature_3,blob_2"

pytestmark = pytest.mark.cpu_sensitive


def test_synthetic_scores_did_not_drop(tmp_path, capsys):
    baseline = read_baseline(BASELINE)
    methods = list(baseline["methods"])
    assert "scs" in methods, "the baseline must hold the paper's method"
    runs = ["--runs-dir", str(tmp_path)]
    argv = ["run", "--models", MODELS, "--methods", ",".join(methods), "--name", "check",
            "--no-cache", "--no-history", "--quiet", *runs]
    assert main(argv) == 0
    status = main(["compare", "check", "--baseline", str(BASELINE), "--subset",
                   "--tolerance", "0.005", *runs])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    assert "WORSE" not in captured.out
    # the committed scores reproduce, on this machine or another, to the cross-machine tolerance
    comparison = compare_run(load_run(tmp_path / "check"), baseline, subset=True)
    compared = comparison.table[comparison.table["status"] != "new"]
    assert set(compared["status"]) == {"same"}, compared[compared["status"] != "same"]


def test_the_baseline_is_of_the_default_synthetic_dataset():
    dataset = get_dataset("synthetic")
    recorded = read_baseline(BASELINE)["dataset"]
    assert (recorded["name"], recorded["checksum"]) == (dataset.name, dataset.checksum())
