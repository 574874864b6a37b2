"""The published CS maps run as a ``file:`` method on real SHREC meshes (maps-only mode)."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.cli import main
from benchmarks.runs.run_folder import load_run
from datasets.io import read_val


@pytest.mark.realdata
def test_published_cs_maps_as_a_file_method(shared_data, tmp_path, capsys):
    maps = shared_data / "tasse2016" / "CS" / "Saliency"
    argv = ["run", "--dataset", f"shrec07:{shared_data / 'shrec07-psb'}", "--models", "1,321",
            "--methods", f"file:CS={maps},rs", "--name", "cs", "--runs-dir", str(tmp_path),
            "--no-history", "--quiet", "--no-cache"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "nothing scored" in out  # the shared data has no ground truth
    assert "agreement between maps" in out  # what a meshes-only run can still compare
    run = load_run(tmp_path / "cs")
    assert list(run.results["class"]) == ["human", "human", "mechanic", "mechanic"]
    for model_id in ("1", "321"):
        np.testing.assert_allclose(run.vertex_map(model_id, "CS"),
                                   read_val(maps / f"{model_id}.val"), atol=1e-6)


@pytest.mark.realdata
def test_schelling_layout_run_and_table1_beside_the_published_columns(shared_data, tmp_path):
    """Real meshes in a SchellingData layout; stand-in ground truth (the ids' CS maps)."""
    from benchmarks.reporting.tables import table1
    from datasets.io import write_pid, write_val

    cs_maps = shared_data / "tasse2016" / "CS" / "Saliency"
    data = tmp_path / "SchellingData"
    (data / "Meshes").mkdir(parents=True)
    for model_id in ("1", "21"):  # human, cup
        (data / "Meshes" / f"{model_id}.off").symlink_to(
            shared_data / "shrec07-psb" / "Meshes" / f"{model_id}.off")
        truth = read_val(cs_maps / f"{model_id}.val")
        write_val(data / "Distributions" / f"{model_id}.val", truth)
        top = np.argsort(truth)[::-1][:30]
        for k in range(3):
            write_pid(data / "Points" / f"{model_id}_{k}.pid", top[k::3])
    argv = ["run", "--dataset", f"shrec07:{data}", "--methods", f"rs,file:CS={cs_maps}",
            "--name", "shrec", "--runs-dir", str(tmp_path / "runs"), "--no-history", "--quiet",
            "--no-cache"]
    assert main(argv) == 0
    run = load_run(tmp_path / "runs" / "shrec")
    table = table1(run)
    assert list(table.stats.index) == ["human", "cup", "Average"]
    assert table.published.loc["cup", "Ours (seed Table 1)"] == pytest.approx(0.62)
    auc = table.stats.xs("mean", axis=1, level=1)
    assert (auc["CS"] > auc["rs"] + 0.2).all()  # the ground truth is CS itself
