"""Qualitative grid figures from runs: rows = models, columns = ground truth + methods."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import trimesh
from matplotlib.image import imread

from benchmarks.figures.qualitative import (
    GROUND_TRUTH,
    choose_models,
    grid_columns,
    method_titles,
    qualitative_figures,
    qualitative_grid,
    sweep_slices,
)
from benchmarks.figures.render import COLORBAR_BAND, EDGE, figure_size
from datasets.model import Model

#: Small panels keep the tests fast.
PANEL = (120, 120)


@dataclass
class StubRun:
    """The part of benchmarks.runs.run_folder.LoadedRun that the figures use, held in memory."""

    path: Path
    methods: list[str]
    maps: dict[str, dict[str, np.ndarray]]
    models: dict[str, Model]
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def manifest(self) -> dict[str, Any]:
        return {"dataset": {"spec": "stub", "options": self.options}}

    @property
    def model_ids(self) -> list[str]:
        return list(self.models)

    @property
    def results(self) -> pd.DataFrame:
        return pd.DataFrame({
            "model_id": list(self.models),
            "class": [m.class_name for m in self.models.values()],
        })

    def vertex_maps(self, model_id: str) -> dict[str, np.ndarray]:
        return dict(self.maps.get(model_id, {}))

    def load_model(self, model_id: str) -> Model:
        return self.models[model_id]


def _model(model_id: str, class_name: str, mesh: trimesh.Trimesh) -> Model:
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    truth = (vertices[:, 0] > 0).astype(np.float64)
    return Model(model_id, class_name, vertices, np.asarray(mesh.faces), ground_truth=truth)


def make_run(path: Path, **options) -> StubRun:
    models = {
        "ball_1": _model("ball_1", "ball", trimesh.creation.icosphere(subdivisions=2)),
        "ball_2": _model("ball_2", "ball", trimesh.creation.icosphere(subdivisions=1)),
        "box_1": _model("box_1", "box", trimesh.creation.box().subdivide().subdivide()),
    }
    rng = np.random.default_rng(0)
    maps = {
        model_id: {
            "rs": rng.random(model.n_vertices),
            "height": (model.vertices[:, 1] > 0).astype(np.float64),
        }
        for model_id, model in models.items()
    }
    # "hs" (the human baseline) never has a map
    return StubRun(path, ["rs", "hs", "height"], maps, models, options)


def panel_at(image: np.ndarray, row: int, column: int, n_rows: int, n_columns: int) -> np.ndarray:
    """The pixels of one panel of a grid figure (panels sit left of the colour bar band)."""
    height, width = image.shape[:2]
    panel_w, panel_h = PANEL
    left = width - COLORBAR_BAND - n_columns * panel_w + column * panel_w
    top = height - EDGE - n_rows * panel_h + row * panel_h
    return image[top : top + panel_h, left : left + panel_w]


def test_method_titles_show_what_a_sweep_varies():
    assert method_titles(["scs:lam=0.1", "scs:lam=0.9"]) == ["lam=0.1", "lam=0.9"]
    assert method_titles(["scs:fusion=max,lam=0.9", "scs:fusion=sum,lam=0.9"]) == [
        "fusion=max",
        "fusion=sum",
    ]
    assert method_titles(["scs", "scs:fusion=sum"]) == ["scs (defaults)", "fusion=sum"]
    assert method_titles(["scs", "rs", "cs:k=50"]) == ["scs", "rs", "cs:k=50"]
    assert method_titles(["scs:lam=0.1"]) == ["scs:lam=0.1"]


def grid_labels(method: str, lams, fusions) -> list[str]:
    return [f"{method}:fusion={f},lam={lam}" for lam in lams for f in fusions]


def test_sweep_slices_hold_the_other_parameter_at_its_default():
    labels = grid_labels("scs", ["0.1", "0.5", "0.9"], ["max", "product", "sum"])
    # scs defaults: lam = 0.9, fusion = product
    assert sweep_slices(labels) == [
        ("fusion", ["scs:fusion=max,lam=0.9", "scs:fusion=product,lam=0.9",
                    "scs:fusion=sum,lam=0.9"]),
        ("lam", ["scs:fusion=product,lam=0.1", "scs:fusion=product,lam=0.5",
                 "scs:fusion=product,lam=0.9"]),
    ]
    # an unregistered method (no defaults): held at the first value
    labels = grid_labels("other", ["0.1", "0.5"], ["max", "sum"])
    assert sweep_slices(labels) == [
        ("fusion", ["other:fusion=max,lam=0.1", "other:fusion=sum,lam=0.1"]),
        ("lam", ["other:fusion=max,lam=0.1", "other:fusion=max,lam=0.5"]),
    ]
    one = ["scs:lam=0.1", "scs:lam=0.9"]
    assert sweep_slices(one) == [("", one)]
    assert sweep_slices(["scs", "rs"]) == [("", ["scs", "rs"])]


def test_a_two_parameter_sweep_gives_one_figure_per_parameter(tmp_path):
    run = make_run(tmp_path / "sweep")
    labels = grid_labels("scs", ["0.1", "0.9"], ["product", "sum", "max"])
    run.methods = labels
    for model_id, model in run.models.items():
        run.maps[model_id] = {label: np.linspace(0, 1, model.n_vertices) for label in labels}
    paths = qualitative_figures([run], tmp_path / "out", panel=PANEL, model_ids=["ball_1"])
    assert paths == [tmp_path / "out" / "qualitative-fusion.png",
                     tmp_path / "out" / "qualitative-lam.png"]
    widths = [imread(p).shape[1] for p in paths]
    assert widths == [figure_size(1, n, PANEL, row_labels=True)[0] for n in (4, 3)]


def test_choose_models_takes_one_per_class_first(tmp_path):
    run = make_run(tmp_path / "run")
    assert choose_models(run, 2) == ["ball_1", "box_1"]
    assert choose_models(run, 3) == ["ball_1", "box_1", "ball_2"]
    with pytest.raises(ValueError, match="max_models"):
        choose_models(run, 0)


def test_columns_skip_methods_without_maps(tmp_path):
    run = make_run(tmp_path / "run")
    columns = grid_columns([run], ["ball_1"])
    assert [c.title for c in columns] == [GROUND_TRUTH, "rs", "height"]
    assert [c.method for c in grid_columns([run], ["ball_1"], methods=["height"],
                                           ground_truth=False)] == ["height"]
    with pytest.raises(ValueError, match="methods: nope not in run run"):
        grid_columns([run], ["ball_1"], methods=["nope"])
    with pytest.raises(ValueError, match="no vertex maps"):
        grid_columns([run], ["ball_1"], methods=["hs"])


def test_columns_of_several_runs_are_titled_by_their_dataset_options(tmp_path):
    clean = make_run(tmp_path / "clean", noise=0.0)
    noisy = make_run(tmp_path / "noisy", noise=0.3)
    titles = [c.title for c in grid_columns([clean, noisy], ["ball_1"], methods=["rs"])]
    assert titles == [GROUND_TRUTH, "noise=0.0: rs", "noise=0.3: rs"]
    same = make_run(tmp_path / "again", noise=0.0)
    titles = [c.title for c in grid_columns([clean, same], ["ball_1"], methods=["rs"])]
    assert titles == [GROUND_TRUTH, "clean: rs", "again: rs"]


def test_grid_png_has_a_column_per_map_and_shows_the_truth(tmp_path):
    run = make_run(tmp_path / "run")
    paths = qualitative_figures([run], tmp_path / "figs", panel=PANEL,
                                model_ids=["ball_1", "box_1"], views=["front"])
    assert paths == [tmp_path / "figs" / "qualitative.png"]
    image = imread(paths[0])[..., :3]
    width, height = figure_size(2, 3, PANEL, row_labels=True)
    assert image.shape[:2] == (height, width)
    # the ground-truth panel of ball_1: +x half high (yellow), -x half low (purple)
    middle = panel_at(image, 0, 0, 2, 3)[PANEL[1] // 2]
    quarter = PANEL[0] // 4
    assert middle[3 * quarter, 0] > 2 * middle[3 * quarter, 2]  # yellow: red >> blue
    assert middle[quarter, 2] > middle[quarter, 1] + 0.08  # purple: blue > green


def test_missing_maps_leave_empty_cells(tmp_path):
    run = make_run(tmp_path / "run")
    del run.maps["box_1"]["rs"]  # rs failed on box_1
    paths = qualitative_figures([run], tmp_path / "f.png", panel=PANEL,
                                model_ids=["ball_1", "box_1"], ground_truth=False, methods=["rs"])
    image = imread(paths[0])[..., :3]
    width, height = figure_size(2, 1, PANEL, row_labels=True)
    assert image.shape[:2] == (height, width)
    drawn, empty = panel_at(image, 0, 0, 2, 1), panel_at(image, 1, 0, 2, 1)
    coloured = lambda cell: (cell.max(axis=-1) - cell.min(axis=-1) > 0.1).mean()  # noqa: E731
    assert coloured(drawn) > 0.1
    assert coloured(empty) == 0.0  # only the grey "no map" text


def test_pages_split_rows_and_views_add_rows(tmp_path):
    run = make_run(tmp_path / "run")
    paths = qualitative_figures([run], tmp_path / "q.png", panel=PANEL,
                                model_ids=["ball_1", "ball_2", "box_1"], rows_per_figure=2,
                                methods=["height"])
    assert paths == [tmp_path / "q-1.png", tmp_path / "q-2.png"]
    assert imread(paths[0]).shape[0] == figure_size(2, 2, PANEL, row_labels=True)[1]
    assert imread(paths[1]).shape[0] == figure_size(1, 2, PANEL, row_labels=True)[1]
    paths = qualitative_figures([run], tmp_path / "v.png", panel=PANEL,
                                model_ids=["ball_1"], views=["front", "top", "30,10"],
                                methods=["height"])
    assert imread(paths[0]).shape[0] == figure_size(3, 2, PANEL, row_labels=True)[1]


def test_bad_requests(tmp_path):
    run = make_run(tmp_path / "run")
    with pytest.raises(ValueError, match="models nope are not in run run"):
        qualitative_figures([run], tmp_path / "x.png", panel=PANEL, model_ids=["nope"])
    with pytest.raises(ValueError, match="rows_per_figure"):
        qualitative_figures([run], tmp_path / "x.png", panel=PANEL, rows_per_figure=0)
    with pytest.raises(ValueError, match="runs"):
        qualitative_figures([], tmp_path / "x.png")
    with pytest.raises(FileNotFoundError, match="not a run folder"):
        qualitative_grid(tmp_path)
    with pytest.raises(FileNotFoundError, match="no such run folder"):
        qualitative_grid(tmp_path / "absent")


def test_grid_from_a_real_run_folder(tmp_path):
    from benchmarks.runs.cache import MapCache
    from benchmarks.runs.runner import run_benchmark
    from benchmarks.runs.specs import parse_spec_list
    from datasets import get_dataset

    run_dir = tmp_path / "runs" / "demo"
    run_benchmark(get_dataset("synthetic"), parse_spec_list("rs,hs"), run_dir,
                  dataset_spec="synthetic", model_ids=["spiky_sphere_1", "blob_1"],
                  progress=False, cache=MapCache(tmp_path / "cache"))
    paths = qualitative_grid(run_dir, panel=PANEL)
    assert paths == [run_dir / "figures" / "qualitative.png"]
    # ground truth + rs (hs has no map); both models, one per class
    assert imread(paths[0]).shape[:2] == figure_size(2, 2, PANEL, row_labels=True)[::-1]
    # a folder holding runs: columns span them
    paths = qualitative_grid(tmp_path / "runs", model_ids=["blob_1"], out_path=tmp_path / "x.png",
                             panel=PANEL)
    assert imread(paths[0]).shape[1] == figure_size(1, 2, PANEL, row_labels=True)[0]
