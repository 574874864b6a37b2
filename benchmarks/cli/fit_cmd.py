"""``pcsal fit``: fit a learned method on a dataset and write its model file and card."""

from __future__ import annotations

import argparse
from pathlib import Path

from benchmarks.cli.options import add_dataset_options, dataset_options, make_dataset, model_ids


def cmd_fit(args: argparse.Namespace) -> int:
    from benchmarks.runs.cache import MapCache
    from benchmarks.runs.fitting import Recipe, fit_recipe, write_fitted
    from saliency.learned import feature_set_text

    if not str(args.output).endswith(".npz"):
        raise ValueError(f"-o {args.output}: a model file name ends in .npz")
    dataset = make_dataset(args.dataset, dataset_options(args))
    recipe = Recipe(feature_set_text(args.features), args.target, args.model)
    ids = model_ids(args) or list(dataset.ids)
    cache = MapCache(args.cache_dir, enabled=not args.no_cache)
    fitted = fit_recipe(dataset, ids, recipe, cache=cache, seed=args.seed,
                        dataset_spec=args.dataset)
    model_file, card = write_fitted(fitted, args.output)
    top = sorted(fitted.importances().items(), key=lambda item: -item[1])[:5]
    print(f"fitted {recipe.estimator} on {len(ids)} models of {dataset.name} "
          f"({fitted.info['rows']} rows), features {recipe.features}, target {recipe.target}")
    print("largest importances: " + ", ".join(f"{name} {value:.3f}" for name, value in top))
    print(f"wrote {model_file} and {card}; use it as --methods learned:model={model_file} "
          "(on other models: scoring a training shape is refused)")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    fit = subparsers.add_parser(
        "fit", help="fit a learned method (model file + card)",
        description="Fit a per-point model on a dataset's ground truth and write MODEL.npz "
                    "(plain arrays and JSON, no pickle) and MODEL.card.json beside it. The "
                    "file is then a method: learned:model=MODEL.npz. To score a learned "
                    "method on the data it is fitted on, use pcsal run --cv K instead.")
    add_dataset_options(fit)
    fit.add_argument("--features", default="invariant",
                     help="feature set: invariant (default), pose, maps:NAME,NAME..., "
                          "joined with , or + (e.g. invariant,pose or invariant,maps:lee,cs)")
    fit.add_argument("--target", choices=("map", "positives"), default="map",
                     help="regress the ground-truth map (default) or classify the positives")
    fit.add_argument("--model", choices=("hgb", "linear"), default="hgb",
                     help="gradient-boosted trees (default) or a (logistic) linear model")
    fit.add_argument("-o", "--output", type=Path, required=True, metavar="MODEL.npz")
    fit.add_argument("--seed", type=int, default=0, help="seed of the row draw and the fit")
    fit.add_argument("--cache-dir", type=Path, help="map and feature cache")
    fit.add_argument("--no-cache", action="store_true", help="neither read nor write the cache")
    fit.set_defaults(func=cmd_fit)
