"""The learned baselines, cross-validated: the hand-made maps against what features predict.

Three runs (``pcsal run`` with ``--cv``; folders under ``--runs-dir``):

* ``learned_landmarks_model``: dev landmarks (even SHREC ids), ``--cv 5 --group model``;
* ``learned_landmarks_class``: the same, ``--cv 5 --group class`` (no class in a
  fold's training and scored models at once);
* ``learned_gaze_model``: the VR gaze training split (48 models; validation
  and test are held out and never read), ``--cv 6 --group model``.

Each scores the hand-made methods of :data:`HAND_MADE` and the learned
recipes of :data:`RECIPES` (the centre bias is ``learned:features=pose``,
fitted on the pose features only; on gaze, ``pose+view`` adds the normals and
the coordinates in the file's frame, :mod:`saliency.learned._features`). Every
recipe uses the fixed settings of
:data:`saliency.learned._model.HGB_SETTINGS` and target ``map``: **no
hyper-parameter search**, nothing chosen on any score. The report
(``reports/learned/summary.md``) gives per run the mean scores, paired
Wilcoxon signed-rank tests of each learned recipe against the best
hand-made method and against the centre bias (per model, two-sided;
:func:`benchmarks.reporting.paired.paired_tests`), the mean gain importance
of every feature over the folds' fits, and the folds.

Run: ``python -m benchmarks.studies.learned_baselines [--out reports/learned]
[--runs-dir reports/runs] [--jobs 2] [--only landmarks_model,...]`` with
``$PCSAL_SHARED_DATA`` holding ``shrec07-landmarks-dev`` and ``gaze-train``.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from benchmarks.reporting.html_report import write_markdown_html
from benchmarks.reporting.paired import paired_tests
from benchmarks.reporting.tables import markdown_table
from benchmarks.runs.cache import MapCache
from benchmarks.runs.cross_validation import prepare_learned
from benchmarks.runs.run_folder import load_run
from benchmarks.runs.runner import run_benchmark
from benchmarks.runs.specs import parse_spec_list
from datasets import get_dataset
from datasets.io import atomic_write
from datasets.io.storage import shared_data_home
from saliency.learned import read_model

LANDMARK_MAPS = "lee+leifman+wu+cs+liu"
GAZE_MAPS = "cs+ps+wu"
CENTRE_BIAS = "learned:features=pose"
METRICS = ("auc", "nss", "lcc", "cc")


@dataclass(frozen=True)
class Study:
    """One cross-validated run of the study."""

    name: str
    dataset: str
    cv: int
    group: str
    hand_made: str
    recipes: tuple[str, ...]


def studies(data: Path) -> list[Study]:
    landmarks = f"landmarks:{data / 'shrec07-landmarks-dev'}"
    landmark_recipes = (CENTRE_BIAS, "learned:features=invariant",
                        f"learned:features=maps:{LANDMARK_MAPS}",
                        f"learned:features=invariant+maps:{LANDMARK_MAPS}")
    gaze_recipes = (CENTRE_BIAS, "learned:features=invariant",
                    "learned:features=invariant+pose",
                    f"learned:features=invariant+pose+maps:{GAZE_MAPS}",
                    "learned:features=pose+view", "learned:features=invariant+pose+view")
    return [
        Study("landmarks_model", landmarks, 5, "model", LANDMARK_MAPS.replace("+", ","),
              landmark_recipes),
        Study("landmarks_class", landmarks, 5, "class", LANDMARK_MAPS.replace("+", ","),
              landmark_recipes),
        Study("gaze_model", f"gaze:{data / 'gaze-train'}", 6, "model",
              GAZE_MAPS.replace("+", ","), gaze_recipes),
    ]


def run_study(study: Study, runs_dir: Path, jobs: int, seed: int = 0) -> Path:
    """Fit the folds and run one study; the run folder."""
    dataset = get_dataset(study.dataset)
    specs = parse_spec_list([study.hand_made, ",".join(study.recipes)])
    run_dir = runs_dir / f"learned_{study.name}"
    cache = MapCache()
    folds = prepare_learned(dataset, list(dataset.ids), specs, run_dir, cv=study.cv,
                            group=study.group, seed=seed, cache=cache,
                            dataset_spec=study.dataset, jobs=jobs)
    run_benchmark(dataset, specs, run_dir, dataset_spec=study.dataset, seed=seed, jobs=jobs,
                  cache=cache, metric_names=METRICS, folds=folds, progress=False)
    return run_dir


def importances(run_dir: Path) -> pd.DataFrame:
    """Mean (over the folds' fits) gain share of every feature column, per recipe."""
    manifest = json.loads((run_dir / "manifest.json").read_text())
    rows = []
    for fold in manifest["cross_validation"]["folds"]:
        for label, fit in fold["fits"].items():
            for column, share in read_model(fit["model"]).importances().items():
                rows.append({"method": label, "feature": column, "share": share})
    table = pd.DataFrame(rows).groupby(["method", "feature"], sort=False)["share"].mean()
    return table.reset_index()


def study_report(study: Study, run_dir: Path) -> tuple[str, dict]:
    """Markdown section and the numbers (for ``summary.json``) of one study's run."""
    run = load_run(run_dir)
    scores = run.results[run.results["status"] == "ok"]
    means = scores.pivot_table(index="method", columns="metric", values="value",
                               aggfunc="mean")[list(METRICS)]
    means = means.loc[[m for m in run.methods if m in means.index]]
    hand_made = study.hand_made.split(",")
    best = max(hand_made, key=lambda m: means.loc[m, "auc"])
    learned = [m for m in run.methods if m.startswith("learned")]
    tests = pd.concat([
        paired_tests(scores, method, reference, METRICS)
        for reference in (best, CENTRE_BIAS) for method in learned if method != reference
    ], ignore_index=True)
    shares = importances(run_dir)
    folds = json.loads((run_dir / "manifest.json").read_text())["cross_validation"]
    lines = [f"## {study.name}: `{study.dataset.split(':')[0]}`, --cv {study.cv} "
             f"--group {study.group}", "",
             f"Run `{run_dir.name}`, {run.results['model_id'].nunique()} models; best "
             f"hand-made method by mean AUC: **{best}**.", "",
             "### Mean scores", "", markdown_table(means.reset_index()), "",
             "### Paired tests (per model, Wilcoxon signed-rank, two-sided)", "",
             markdown_table(tests), "",
             "### Feature importance (gain share, mean over the folds' fits)", ""]
    for method, group in shares.groupby("method", sort=False):
        top = group.sort_values("share", ascending=False).head(8)
        lines.append(f"* `{method}`: " + ", ".join(
            f"{r.feature} {r.share:.3f}" for r in top.itertuples()))
        stacked = group[group["feature"].str.startswith("map:")]["share"].sum()
        if 0 < stacked < 1:
            lines.append(f"  (stacked maps {stacked:.3f} of the gain, the shape's own "
                         f"features {1 - stacked:.3f})")
    lines += ["", "### Folds", ""]
    for fold in folds["folds"]:
        shown = ", ".join(fold["scored"][:12]) + (" ..." if len(fold["scored"]) > 12 else "")
        lines.append(f"* fold {fold['fold']}: scores {len(fold['scored'])} models ({shown}); "
                     f"fitted on the other {fold['trained_on']}")
    numbers = {"best_hand_made": best, "means": means.round(4).to_dict(orient="index"),
               "tests": tests.round(6).to_dict(orient="records")}
    return "\n".join(lines) + "\n", numbers


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("reports/learned"))
    parser.add_argument("--runs-dir", type=Path, default=Path("reports/runs"))
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--only", help="comma-separated study names, run in that order")
    parser.add_argument("--report-only", action="store_true", help="do not run, only report")
    args = parser.parse_args(argv)
    chosen = studies(shared_data_home())
    if args.only:
        by_name = {study.name: study for study in chosen}
        chosen = [by_name[name] for name in args.only.split(",")]  # in the order given
    sections, numbers = [], {}
    for study in chosen:
        run_dir = args.runs_dir / f"learned_{study.name}"
        if not args.report_only:
            run_study(study, args.runs_dir, args.jobs)
        section, numbers[study.name] = study_report(study, run_dir)
        sections.append(section)
        print(section)
    args.out.mkdir(parents=True, exist_ok=True)
    text = "# Learned baselines, cross-validated\n\n" + __doc__.split("\n\n", 1)[1] + "\n" + \
        "\n".join(sections)
    with atomic_write(args.out / "summary.md") as handle:
        handle.write(text)
    with atomic_write(args.out / "summary.json") as handle:
        json.dump(numbers, handle, indent=2, default=float)
    write_markdown_html(args.out / "summary.md", "Learned baselines, cross-validated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
