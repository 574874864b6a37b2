"""What every report's ``index.md`` says of its run before the results: header, failures.

:func:`header_lines` (dataset, methods, versions, times, and what the
dataset cannot give) and :func:`failure_lines` (how many rows failed and
the first errors) are used by :mod:`benchmarks.reporting.report` and
:mod:`benchmarks.reporting.robustness_report` alike.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import pandas as pd

from benchmarks.runs.run_folder import FAILED
from datasets.io.storage import portable_path_text


def header_lines(title: str, manifest: dict[str, Any], extra: Sequence[str] = ()) -> list[str]:
    """The title and the bullet list of what ran, from a run's manifest, then a blank line.

    ``extra``: more bullet texts, after the others (a robustness run's scan settings).

    Data paths are written with the variables that name them
    (:func:`datasets.io.storage.portable_path_text`), so a report reads the
    same on every machine.
    """
    dataset = manifest["dataset"]
    spec = portable_path_text(dataset["spec"])
    description = portable_path_text(" ".join(dataset["description"].split()))
    methods = [entry["label"] for entry in manifest["methods"]]
    lines = [
        f"# {title}",
        "",
        f"* dataset: `{spec}` — {description} (checksum "
        f"`{dataset['checksum']}`), {len(manifest['model_ids'])} models",
        f"* methods: {', '.join(f'`{m}`' for m in methods)}",
        f"* pcsal {manifest.get('pcsal_version')}, commit `{manifest.get('git_commit')}`, "
        f"seed {manifest.get('seed')}",
        f"* started {manifest.get('started')}, finished {manifest.get('finished')}",
    ]
    if dataset.get("no_human_baseline"):
        lines.append(f"* human baseline (HS): not available ({dataset['no_human_baseline']})")
    if dataset.get("derived_positives"):
        lines.append(f"* positives derived, not observed: {dataset['derived_positives']}")
    if dataset.get("split_leakage"):
        lines.append(f"* **leakage warning**: {dataset['split_leakage']}")
    return [*lines, *(f"* {text}" for text in extra), ""]


def failure_lines(results: pd.DataFrame, *, limit: int = 30, distinct_errors: bool = False,
                  note: str = "") -> list[str]:
    """The count of failed rows and the first ``limit`` of them (no failure: no lines).

    Parameters
    ----------
    results : DataFrame
        Tidy rows (:data:`benchmarks.runs.run_folder.RESULT_COLUMNS`); rows
        of a robustness run (with ``axis`` and ``level``) name their level.
    limit : int
        Most errors listed.
    distinct_errors : bool
        List each error text once (a robustness run repeats one error per level).
    note : str
        Said after the count (``", left out of the means"``).
    """
    failures = results[results["status"] == FAILED]
    if failures.empty:
        return []
    listed = failures.drop_duplicates("error") if distinct_errors else failures
    levels = {"axis", "level"} <= set(failures.columns)
    lines = [f"**{len(failures)} failure(s)**{note}:", ""]
    lines += [f"* {f'{r.axis} {r.level:g}, ' if levels else ''}model {r.model_id} / "
              f"`{r.method}`: {r.error}" for r in listed.head(limit).itertuples()]
    return [*lines, ""]
