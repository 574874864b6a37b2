"""``pcsal datasets check``: read every model of a dataset, validate it, summarise what is there.

:func:`check_dataset` loads each model (so every reader's and
:class:`~datasets.model.Model`'s checks run: map lengths against vertex
counts, selected indices in range, faces in range), collects the errors
instead of stopping at the first, and summarises:

* counts: models, classes, vertices, faces;
* ground-truth maps (range) and selections (participants or positives per
  model);
* the surface-area scale (SchellingData meshes have unit area; the PSB
  copies of the same meshes do not);
* with participants and a shipped map (Schelling): the Pearson correlation
  between the shipped map and the map :func:`metrics.saliency_from_points`
  builds from the participants, which tells at once whether σ and the
  geodesics match the shipped data.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from datasets.model import Dataset
from metrics import lcc, saliency_from_points, surface_area

UNIT_AREA_TOLERANCE = 1e-3
"""Relative distance to 1 under which a surface area counts as unit area."""


@dataclass
class DatasetCheck:
    """What :func:`check_dataset` found.

    Attributes
    ----------
    per_model : DataFrame
        One row per model read: ``id, class, vertices, faces, area,
        participants, positives, truth_min, truth_max, map_r`` (NaN where
        not applicable).
    summary : list of str
        Lines for a person to read.
    errors : list of str
        ``"model <id>: <message>"`` per model that failed (empty when all is well).
    warnings : list of str
        Inconsistencies that do not stop a run (from the dataset).
    """

    per_model: pd.DataFrame
    summary: list[str]
    errors: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.errors

    def text(self) -> str:
        lines = list(self.summary)
        lines += [f"warning: {message}" for message in self.warnings]
        lines += [f"error: {message}" for message in self.errors]
        verdict = "OK" if self.ok else f"{len(self.errors)} error(s)"
        return "\n".join([*lines, f"check: {verdict}"])


def _spread(values: pd.Series, fmt: str = "{:g}") -> str:
    values = values.dropna()
    if values.empty:
        return "n/a"
    low, median, high = values.min(), values.median(), values.max()
    return f"{fmt.format(low)}..{fmt.format(high)} (median {fmt.format(median)})"


def check_dataset(
    dataset: Dataset, model_ids: Sequence[str] | None = None, *, compare_maps: bool = True
) -> DatasetCheck:
    """Load and validate every model of ``dataset`` (or ``model_ids``) and summarise them.

    Parameters
    ----------
    dataset : Dataset
    model_ids : sequence of str, optional
        Default all.
    compare_maps : bool
        Rebuild each map from the participants and correlate it with the
        shipped map (needs participants, a ground truth and faces; about
        0.1 s a model).

    Returns
    -------
    DatasetCheck

    Raises
    ------
    ValueError
        An id not in the dataset.
    """
    ids = list(dataset.ids if model_ids is None else model_ids)
    dataset.check_ids(ids)
    rows, errors = [], []
    for model_id in ids:
        try:
            model = dataset.load(model_id)
            if dataset.has_ground_truth and model.ground_truth is None:
                raise ValueError("no ground-truth map")
            if dataset.has_ground_truth and (model.positives is None or not len(model.positives)):
                raise ValueError("no selected vertices (positives)")
            truth = model.ground_truth
            map_r = np.nan
            rebuildable = model.participants and truth is not None and model.faces is not None
            if compare_maps and rebuildable:
                map_r = lcc(saliency_from_points(model, model.participants), truth)
            rows.append({
                "id": model.id,
                "class": model.class_name,
                "vertices": model.n_vertices,
                "faces": np.nan if model.faces is None else len(model.faces),
                "area": surface_area(model.vertices, model.faces),
                "participants": len(model.participants) if model.participants else np.nan,
                "positives": np.nan if model.positives is None else len(model.positives),
                "truth_min": np.nan if truth is None else float(truth.min()),
                "truth_max": np.nan if truth is None else float(truth.max()),
                "map_r": map_r,
            })  # fmt: skip
        except (ValueError, OSError) as exc:
            errors.append(f"model {model_id}: {exc}")
    columns = ["id", "class", "vertices", "faces", "area", "participants", "positives",
               "truth_min", "truth_max", "map_r"]  # fmt: skip
    table = pd.DataFrame(rows, columns=columns)
    summary = [dataset.describe(), f"checked {len(ids)} model(s): {len(rows)} read and valid, "
               f"{len(errors)} failed (validated: map lengths against vertex counts, "
               "selected and face indices in range, finite values)"]  # fmt: skip
    if rows:
        summary += _summary_lines(dataset, table)
    notes = [f"model {model_id}: {note}" for model_id in ids
             if (note := getattr(dataset, "model_note", lambda _: None)(model_id))]
    if notes:
        summary += ["  rows and vertices matched:", *(f"    {note}" for note in notes)]
    found = list(getattr(dataset, "warnings", []))
    if dataset.split_leakage:
        found.append(f"leakage: {dataset.split_leakage}")
    return DatasetCheck(table, summary, errors, found)


def _summary_lines(dataset: Dataset, table: pd.DataFrame) -> list[str]:
    per_class = table.groupby("class", sort=False).size()
    lines = [
        f"  classes: {len(per_class)}; models per class {_spread(per_class)}",
        f"  vertices: {_spread(table['vertices'])}",
        "  faces: " + ("none (point clouds)" if table["faces"].isna().all()
                       else _spread(table["faces"])),
    ]  # fmt: skip
    areas = table["area"]
    unit = np.abs(areas - 1) <= UNIT_AREA_TOLERANCE
    scale = ("unit area for every model (SchellingData scale)" if unit.all()
             else f"{int(unit.sum())} of {len(areas)} with unit area")  # fmt: skip
    lines.append(f"  surface area: {_spread(areas, '{:.4g}')}; {scale}")
    if dataset.has_ground_truth:
        lines.append(
            f"  ground truth: {table['truth_min'].notna().sum()} maps, one value per vertex; "
            f"minimum {_spread(table['truth_min'], '{:.3g}')}, maximum "
            f"{_spread(table['truth_max'], '{:.3g}')}"
        )
    if table["participants"].notna().any():
        lines.append(f"  participants per model: {_spread(table['participants'])}")
    if table["positives"].notna().any():
        lines.append(f"  positives (distinct selected vertices) per model: "
                     f"{_spread(table['positives'])}")
    if dataset.derived_positives:
        lines.append(f"  positives derived, not observed: {dataset.derived_positives}")
    if table["map_r"].notna().any():
        lines.append(
            "  shipped map vs saliency_from_points(participants): Pearson r "
            f"{_spread(table['map_r'], '{:.3f}')} over {table['map_r'].notna().sum()} models "
            "(near 1: our sigma and geodesics match the shipped maps)"
        )
    return lines


__all__ = ["DatasetCheck", "check_dataset"]
