"""3dva:PATH on a fixture in the release layout: object x view models, masks, subject maps."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.cli import main
from benchmarks.runs.cache import MapCache
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import parse_spec_list
from datasets import get_dataset
from datasets.check import check_dataset
from datasets.io import InputError
from tests.metrics.test_protocols import reference_3dva
from tests.support.protocol_layouts import (
    STEMS,
    VIEWS,
    make_3dva,
    published,
    shape_3dva,
    subject_map,
    view_truth,
    visibility,
)


@pytest.mark.parametrize("lower_case", [False, True])
def test_models_are_object_by_view_with_their_mask_and_subject_maps(tmp_path, lower_case):
    dataset = get_dataset(f"3dva:{make_3dva(tmp_path, lower_case=lower_case)}")
    assert dataset.ids == [f"{stem}_{view}" for stem in sorted(STEMS) for view in VIEWS]
    assert list(dataset.classes) == sorted(STEMS)
    model = dataset.load("Cup_413")
    vertices, _ = shape_3dva("Cup")
    n = len(vertices)
    np.testing.assert_allclose(model.ground_truth, view_truth("Cup", "413", n), atol=1e-9)
    np.testing.assert_array_equal(model.scored_vertices, visibility(model.vertices, "413"))
    assert len(model.subject_maps) == 3
    np.testing.assert_allclose(model.subject_maps[1], subject_map("Cup", "413", 2, n), atol=1e-9)
    assert set(dataset.published_methods) == {f"{a}_{lv}" for a in ("Lee", "Leifman", "Song",
                                                                     "Tasse") for lv in "012"}
    np.testing.assert_allclose(dataset.published_map("Cup_300", "Song_1"),
                               published("Cup", "Song", 1, n), atol=1e-9)
    text = check_dataset(dataset, compare_maps=False).text()
    assert "3dva at" in text and "visibility masks: 6 of 6" in text and "check: OK" in text
    assert ("found as 3dmodels-simplif-up" if lower_case else "found as 3DModels") in text


def test_a_map_one_line_short_is_a_clear_error(tmp_path):
    dataset = get_dataset(f"3dva:{make_3dva(tmp_path, short_file=True)}")
    with pytest.raises(InputError, match=r"bunny_413norm.txt: 161 lines, but the mesh has 162 "
                                         r"vertices"):
        dataset.load("bunny_413")
    report = check_dataset(dataset, compare_maps=False)
    assert not report.ok and "bunny_413" in report.errors[0]


def test_3dva_protocol_run_scores_visible_vertices_published_maps_and_the_gold_standard(
        tmp_path):
    dataset = get_dataset(f"3dva:{make_3dva(tmp_path)}")
    specs = parse_spec_list(["published:Lee_0,gold"])
    summary = run_benchmark(dataset, specs, tmp_path / "run", cache=MapCache(tmp_path / "c"),
                            progress=False, protocol="3dva", model_ids=["bunny_300"])
    rows = summary.results.set_index(["method", "metric"])["value"]
    model = dataset.load("bunny_300")
    mesh = (model.vertices, model.faces)
    lee = published("bunny", "Lee", 0, model.n_vertices)
    expected = reference_3dva(lee, model.ground_truth, mesh, model.scored_vertices)
    assert rows["published:Lee_0", "lcc"] == pytest.approx(expected["lcc"], abs=1e-9)
    assert rows["published:Lee_0", "auc"] == pytest.approx(expected["auc"], abs=1e-9)
    maps = np.stack(model.subject_maps)
    gold = [reference_3dva((maps.sum(0) - own) / 2, own, mesh, model.scored_vertices)["lcc"]
            for own in maps]
    assert rows["gold", "lcc"] == pytest.approx(np.mean(gold), abs=1e-9)
    with pytest.raises(ValueError, match="ships no such map"):
        run_benchmark(dataset, parse_spec_list(["published:Lee_9"]), tmp_path / "r2",
                      progress=False, protocol="3dva")


def test_run_command_takes_the_protocol(tmp_path, capsys):
    root = make_3dva(tmp_path)
    assert main(["run", "--dataset", f"3dva:{root}", "--methods", "published:Tasse_2",
                 "--protocol", "3dva", "--models", "Cup_599", "--runs-dir", str(tmp_path / "r"),
                 "--name", "x", "--no-history", "--quiet", "--cache-dir",
                 str(tmp_path / "c"), "--report"]) == 0
    index = (tmp_path / "r" / "x" / "report" / "index.md").read_text()
    assert "## Scores per method (protocol 3dva)" in index
    assert "Table 1: AUC per class (protocol 3dva)" in index
    assert main(["run", "--dataset", f"3dva:{root}", "--protocol", "3dva", "--weighting",
                 "area", "--runs-dir", str(tmp_path / "r")]) == 2
    assert "only mit takes --weighting" in capsys.readouterr().err
