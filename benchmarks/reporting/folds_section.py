"""The run report's "Cross-validation" section: the folds, their fits, who scored each model.

A run with learned recipes (``pcsal run --cv K --group model|class`` or
``--train SPEC``) records its folds in the manifest's ``cross_validation``
(:meth:`benchmarks.runs.cross_validation.FoldSpecs.manifest`).
:func:`cross_validation_section` turns it into the report's section: K, the
group, the seed and the training dataset with its checksum; one row per fold
with the models it scores (with ``--group class`` its classes) and each
recipe's fit (its file under the run folder and SHA-256); then the per-model
results of the recipes, each row saying which fold's fit scored the model
(also written as ``cross_validation.md`` / ``.csv``). A run without folds
has no section.
"""

from __future__ import annotations

from pathlib import Path, PurePath
from typing import Any

import pandas as pd

from benchmarks.reporting.tables import HEADLINE_METRICS, markdown_table, write_table
from benchmarks.runs.run_folder import OK, LoadedRun
from datasets.io.storage import portable_path_text

HEADING = "Cross-validation"
SHA_SHOWN = 12
"""Hex digits of a fit's SHA-256 the fold table shows (the manifest keeps all 64)."""


def fit_file_text(path: str) -> str:
    """A fit's file as the report names it: from the run folder's ``fits/`` on
    (``fits/learned-<hash>/fold0.npz``), whatever folder the run was made in."""
    parts = PurePath(path).parts
    start = max((i for i, part in enumerate(parts) if part == "fits"), default=len(parts) - 1)
    return "/".join(parts[start:])


def _training_text(record: dict[str, Any]) -> str:
    training = record.get("training") or {}
    if not training:
        return "the training dataset is not recorded (a run made before it was)"
    spec = portable_path_text(training.get("spec") or training["dataset"])
    name = "" if spec == training["dataset"] else f"{training['dataset']}, "
    return (f"dataset `{spec}` ({name}checksum `{training['checksum']}`, "
            f"{training['models']} models)")


def _intro(record: dict[str, Any]) -> list[str]:
    if record["group"] == "train":
        return [f"Every learned recipe was fitted once, on {_training_text(record)}, and scored "
                f"on every model of this run (a shape of both would have been refused); seed "
                f"{record['seed']}.", ""]
    kept = ("each class is in one fold only: no class is both trained on and scored by a fit"
            if record["group"] == "class" else "each model is in one fold")
    return [f"{record['k']} folds grouped by {record['group']} ({kept}), seed "
            f"{record['seed']}. Each fold's models are scored by a fit on the other folds' "
            f"models only, trained on {_training_text(record)}.", ""]


def fold_table(record: dict[str, Any], classes: dict[str, str]) -> pd.DataFrame:
    """One row per fold: the models it scores (``--group class``: its classes and their
    model count), how many models its fits were trained on, and each recipe's fit.

    Parameters
    ----------
    record : dict
        The manifest's ``cross_validation``.
    classes : dict of model id -> class
    """
    rows = []
    for fold in record["folds"]:
        scored = [str(i) for i in fold["scored"]]
        if record["group"] == "class":
            shown = sorted({classes.get(i, "?") for i in scored})
            row = {"classes": ", ".join(shown), "models": len(scored)}
        else:
            row = {"models": ", ".join(scored)}
        row["trained on"] = (f"{fold['trained_on']} models" if record["group"] != "train"
                             else f"{record.get('training', {}).get('models', '?')} models")
        for label, fit in fold["fits"].items():
            row[f"fit of `{label}`"] = (f"`{fit_file_text(fit['model'])}` "
                                        f"(sha256 `{fit['sha256'][:SHA_SHOWN]}`)")
        rows.append(row)
    return pd.DataFrame(rows, index=pd.Index([f["fold"] for f in record["folds"]],
                                             name="fold"))


def per_model_table(run: LoadedRun, record: dict[str, Any]) -> pd.DataFrame:
    """One row per scored model: its class, its fold, whose fit scored it, and each learned
    recipe's headline scores on it (NaN where it failed)."""
    labels = list(dict.fromkeys(label for fold in record["folds"] for label in fold["fits"]))
    rows = run.results[(run.results["status"] == OK) & run.results["method"].isin(labels)
                       & run.results["metric"].isin(HEADLINE_METRICS)]
    scores = rows.pivot_table(index="model_id", columns=["method", "metric"], values="value")
    classes = dict(zip(run.results["model_id"].astype(str), run.results["class"],
                       strict=False))
    train = record["group"] == "train"
    table = []
    for fold in record["folds"]:
        for model_id in map(str, fold["scored"]):
            row: dict[str, Any] = {"model": model_id, "class": classes.get(model_id, ""),
                                   "fold": fold["fold"],
                                   "scored by": "the fit on the training dataset" if train
                                   else f"fold {fold['fold']}'s fit"}
            for label in labels:
                for metric in HEADLINE_METRICS:
                    key = (label, metric)
                    if key in scores.columns:
                        row[f"{label} {metric}"] = (scores.at[model_id, key]
                                                    if model_id in scores.index
                                                    else float("nan"))
            table.append(row)
    order = {model_id: i for i, model_id in enumerate(run.model_ids)}
    frame = pd.DataFrame(table).set_index("model")
    return frame.sort_index(key=lambda index: index.map(lambda i: order.get(i, len(order))))


def cross_validation_section(run: LoadedRun, out: Path) -> list[str]:
    """The section's lines, and ``cross_validation.md`` / ``.csv`` in ``out`` (no folds in
    the manifest: no lines, no file)."""
    record = run.manifest.get("cross_validation")
    if not record:
        return []
    classes = dict(zip(run.results["model_id"].astype(str), run.results["class"],
                       strict=False))
    models = per_model_table(run, record)
    write_table(models, out / "cross_validation",
                title=f"Per-model results of the learned recipes, with the fit that scored "
                      f"each: {run.name}")
    return [f"## {HEADING}", "", *_intro(record), markdown_table(fold_table(record, classes)),
            "### Per-model results of the learned recipes", "",
            "Each row names the fold whose fit scored the model (the fold table above names "
            "the fit's file).", "", markdown_table(models),
            "[cross_validation.md](cross_validation.md) · "
            "[cross_validation.csv](cross_validation.csv)", ""]
