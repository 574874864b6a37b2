"""``pcsal fit``: fit a learned method on a dataset and write its model file and card."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from benchmarks.cli.options import (
    add_dataset_options,
    add_metric_options,
    dataset_options,
    make_dataset,
    metric_options,
    model_ids,
)


def _cv_line(entry: dict[str, Any]) -> str:
    """One line of the card's cross-validated scores: ``auc 0.712 ± 0.010, ...``."""
    scores = ", ".join(f"{metric} {value['mean']:.3f} ± {value['se']:.3f}"
                       for metric, value in entry["scores"].items())
    return (f"cross-validated ({entry['k']} folds grouped by {entry['group']}, seed "
            f"{entry['seed']}, {entry['models']} models): {scores}")


def cmd_fit(args: argparse.Namespace) -> int:
    from benchmarks.reporting.tables import summary_table
    from benchmarks.runs.cache import MapCache
    from benchmarks.runs.fit_validation import (
        check_cv_folds,
        cross_validate_recipe,
        cv_card_entry,
        recipe_spec,
    )
    from benchmarks.runs.fitting import NOT_CROSS_VALIDATED, Recipe, fit_recipe, write_fitted
    from benchmarks.runs.runner import check_execution, check_scoring
    from metrics.protocols import get_protocol
    from saliency.learned import feature_set_text

    if not str(args.output).endswith(".npz"):
        raise ValueError(f"-o {args.output}: a model file name ends in .npz")
    scoring = metric_options(args)
    check_scoring(scoring["metric_names"], scoring["weighting"],
                  get_protocol(scoring["protocol"]))
    check_execution(jobs=args.jobs, backend="joblib", scheduler=None)
    recipe = Recipe(feature_set_text(args.features), args.target, args.model)
    dataset = make_dataset(args.dataset, dataset_options(args))
    ids = model_ids(args) or list(dataset.ids)
    dataset.check_ids(ids, "--models")
    check_cv_folds(args.cv_folds, dataset, ids, args.group, args.seed)
    cache = MapCache(args.cache_dir, enabled=not args.no_cache)
    scores = None
    if args.cv_folds:
        folds, run = cross_validate_recipe(dataset, ids, recipe, cv_folds=args.cv_folds,
                                           group=args.group, seed=args.seed, cache=cache,
                                           dataset_spec=args.dataset, jobs=args.jobs,
                                           **scoring)
        summary = summary_table(run).loc[recipe_spec(recipe).label]
        scores = cv_card_entry(folds, summary, run.manifest["scoring"])
    fitted = fit_recipe(dataset, ids, recipe, cache=cache, seed=args.seed,
                        dataset_spec=args.dataset)
    model_file, card = write_fitted(fitted, args.output, cv_scores=scores)
    top = sorted(fitted.importances().items(), key=lambda item: -item[1])[:5]
    print(f"fitted {recipe.estimator} on {len(ids)} models of {dataset.name} "
          f"({fitted.info['rows']} rows), features {recipe.features}, target {recipe.target}")
    print("largest importances: " + ", ".join(f"{name} {value:.3f}" for name, value in top))
    print(_cv_line(scores) if scores is not None else f"{NOT_CROSS_VALIDATED} (--cv-folds 0)")
    print(f"wrote {model_file} and {card}; use it as --methods learned:model={model_file} "
          "(on other models: scoring a training shape is refused)")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    fit = subparsers.add_parser(
        "fit", help="fit a learned method (model file + card)",
        description="Fit a per-point model on a dataset's ground truth and write MODEL.npz "
                    "(plain arrays and JSON, no pickle) and MODEL.card.json beside it. The "
                    "file is then a method: learned:model=MODEL.npz. Before the final fit "
                    "on every model, the recipe is cross-validated on them (--cv-folds K, "
                    "as pcsal run --cv K scores it: each fold by a fit on the other folds) "
                    "and the card records the folds and the scores.")
    add_dataset_options(fit)
    add_metric_options(fit)
    fit.add_argument("--features", default="invariant",
                     help="feature set: invariant (default), pose, view, maps:NAME,NAME..., "
                          "joined with , or + (e.g. invariant,pose or invariant,maps:lee,cs)")
    fit.add_argument("--target", choices=("map", "positives"), default="map",
                     help="regress the ground-truth map (default) or classify the positives")
    fit.add_argument("--model", choices=("hgb", "linear"), default="hgb",
                     help="gradient-boosted trees (default) or a (logistic) linear model")
    fit.add_argument("-o", "--output", type=Path, required=True, metavar="MODEL.npz")
    fit.add_argument("--seed", type=int, default=0,
                     help="seed of the row draw, the fit, the folds and the metrics (default 0)")
    fit.add_argument("--cv-folds", type=int, default=5, metavar="K",
                     help="cross-validate on K folds for the card (default 5; 0: skip, the "
                          "card says not cross-validated)")
    fit.add_argument("--group", choices=("model", "class"), default="model",
                     help="what a fold keeps together (default model; class: no class is in "
                          "a fold's training and scored models at once)")
    fit.add_argument("--jobs", type=int, default=1,
                     help="joblib workers of the features and the fold scoring, -1 = all "
                          "cores (default 1)")
    fit.add_argument("--cache-dir", type=Path, help="map and feature cache")
    fit.add_argument("--no-cache", action="store_true", help="neither read nor write the cache")
    fit.set_defaults(func=cmd_fit)
