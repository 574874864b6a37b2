"""Our CS against the published CS maps of Tasse et al. 2016, plus sanity checks for PS, LS, RS.

For every SHREC 2007 mesh that has both a mesh (``shrec07-psb/Meshes``) and a
published CS map (``tasse2016/CS/Saliency``), compute the maps of the
configurations below on the mesh vertices and their Pearson correlation with
the published map (one number per model and configuration):

* ``cs`` — our CS with the docs/PROTOCOL.md §5 parameters (K = 100, r = 0.02 R);
* ``cs_k500`` — our CS with K = 500, the default of the authors' program;
* ``cs_principal`` — our CS with its grids along the shape's principal axes
  (``frame="principal"``, the rotation-invariant reading);
* ``ps``, ``ls``, ``rs`` — the other baselines, which should correlate with
  the published CS more than random does;
* ``ss``, ``lee``, ``pw`` — the mesh/curvature peers, the same sanity check
  (``--configs ss,lee,pw,rs --out reports/mesh_peers_vs_published``).

Outputs (in ``--out``): ``per_model.csv`` (model, class, vertices, config,
correlation, seconds; reused on a rerun so that only missing rows are
computed), ``summary.csv`` (median and quartiles per class and overall),
``sanity.csv`` (how often each baseline beats RS) and ``summary.md``.

Run: ``python -m benchmarks.studies.cs_vs_published [--out reports/cs_vs_published]
[--ids 1..20,336] [--configs cs,ps] [--data FOLDER]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.reporting.html_report import write_markdown_html
from benchmarks.reporting.tables import markdown_table
from datasets.io import atomic_write, read_points, read_val
from datasets.io.storage import shared_data_home
from datasets.shrec07 import SHREC07_CLASSES, class_of_id
from saliency import make_method

CONFIGS: dict[str, tuple[str, dict]] = {
    "cs": ("cs", {}),
    "cs_k500": ("cs", {"n_clusters": 500}),
    "cs_principal": ("cs", {"frame": "principal"}),
    "ps": ("ps", {}),
    "ls": ("ls", {}),
    "rs": ("rs", {}),
    "ss": ("ss", {}),
    "lee": ("lee", {}),
    "pw": ("pw", {}),
}
COLUMNS = ["model_id", "class", "n_vertices", "config", "pearson", "seconds"]


def parse_ids(text: str) -> list[int]:
    """``"1..3,7"`` -> ``[1, 2, 3, 7]``.

    Raises
    ------
    ValueError
        A part that is neither an integer nor ``a..b``.
    """
    ids: list[int] = []
    for part in filter(None, (p.strip() for p in text.split(","))):
        try:
            if ".." in part:
                low, high = (int(x) for x in part.split(".."))
                ids.extend(range(low, high + 1))
            else:
                ids.append(int(part))
        except ValueError:
            raise ValueError(f"--ids: {part!r} is not an id or a range a..b") from None
    return ids


def shared_ids(data: Path) -> list[int]:
    """Ids with both a mesh and a published CS map."""
    meshes = {int(p.stem) for p in (data / "shrec07-psb" / "Meshes").glob("*.off")
              if p.stem.isdigit()}
    maps = {int(p.stem) for p in (data / "tasse2016" / "CS" / "Saliency").glob("*.val")
            if p.stem.isdigit()}
    return sorted(meshes & maps)


def pearson(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson correlation; 0 when either map is constant."""
    a, b = a - a.mean(), b - b.mean()
    scale = np.sqrt((a * a).sum() * (b * b).sum())
    return float((a * b).sum() / scale) if scale > 0 else 0.0


def measure(data: Path, ids: list[int], configs: list[str], per_model_path: Path) -> pd.DataFrame:
    """All correlation rows: those in ``per_model_path`` plus every missing (id, config).

    The file is rewritten after each model, so an interrupted run resumes.
    """
    done = pd.read_csv(per_model_path) if per_model_path.exists() else pd.DataFrame(columns=COLUMNS)
    rows = done.to_dict("records")
    have = {(int(r["model_id"]), r["config"]) for r in rows}
    for number, model_id in enumerate(ids, 1):
        todo = [c for c in configs if (model_id, c) not in have]
        if not todo:
            continue
        vertices, faces = read_points(data / "shrec07-psb" / "Meshes" / f"{model_id}.off")
        published_path = data / "tasse2016" / "CS" / "Saliency" / f"{model_id}.val"
        published = read_val(published_path, len(vertices))
        latest = {}
        for config in todo:
            name, params = CONFIGS[config]
            start = time.perf_counter()
            ours = make_method(name, **params).compute(vertices, faces)
            seconds = time.perf_counter() - start
            rows.append({
                "model_id": model_id, "class": class_of_id(model_id), "n_vertices": len(vertices),
                "config": config, "pearson": pearson(ours, published), "seconds": seconds,
            })
            latest[config] = round(rows[-1]["pearson"], 3)
        table = pd.DataFrame(rows, columns=COLUMNS).sort_values(["model_id", "config"])
        with atomic_write(per_model_path) as handle:
            table.to_csv(handle, index=False, float_format="%.6g")
        print(f"[{number}/{len(ids)}] {model_id}: {latest}", flush=True)
    return pd.DataFrame(rows, columns=COLUMNS).sort_values(["model_id", "config"])


def summarise(per_model: pd.DataFrame) -> pd.DataFrame:
    """Median and quartiles of the correlation per config, per class and overall."""
    def stats(group: pd.DataFrame) -> pd.Series:
        values = group["pearson"].to_numpy()
        return pd.Series({
            "n_models": len(values),
            "q1": np.quantile(values, 0.25),
            "median": np.median(values),
            "q3": np.quantile(values, 0.75),
            "mean": values.mean(),
            "seconds_mean": group["seconds"].mean(),
        })

    grouped = per_model.groupby(["config", "class"])
    per_class = grouped.apply(stats, include_groups=False).reset_index()
    overall = per_model.groupby("config").apply(stats, include_groups=False).reset_index()
    overall["class"] = "all"
    order = {name: i for i, name in enumerate([*SHREC07_CLASSES, "all"])}
    table = pd.concat([per_class, overall], ignore_index=True)
    table = table.sort_values(
        ["config", "class"], key=lambda s: s.map(order) if s.name == "class" else s
    )
    table["n_models"] = table["n_models"].astype(int)
    return table[["config", "class", "n_models", "q1", "median", "q3", "mean", "seconds_mean"]]


def sanity(per_model: pd.DataFrame) -> pd.DataFrame:
    """For each baseline, how often its correlation with the published CS beats RS's."""
    wide = per_model.pivot(index="model_id", columns="config", values="pearson")
    rows = []
    if "rs" in wide:
        for config in (c for c in wide.columns if c != "rs"):
            both = wide[[config, "rs"]].dropna()
            rows.append({
                "config": config, "n_models": len(both),
                "median_pearson": both[config].median(), "median_pearson_rs": both["rs"].median(),
                "share_above_rs": float((both[config] > both["rs"]).mean()),
            })
    return pd.DataFrame(rows)


def write_markdown(path: Path, summary: pd.DataFrame, checks: pd.DataFrame) -> None:
    overall = summary[summary["class"] == "all"]
    lines = [
        "# Our maps against the published CS maps (Tasse et al. 2016)",
        "",
        "Pearson correlation per model between each configuration's map and the published",
        "CS map, over the meshes that have both",
        "(generated by `python -m benchmarks.studies.cs_vs_published`).",
        "",
        "## Overall",
        "",
        markdown_table(overall.drop(columns="class").set_index("config")),
        "",
        "## Sanity: correlation with the published CS, against random (RS)",
        "",
        markdown_table(checks.set_index("config")) if len(checks) else "(RS not run)",
        "",
        "## Per class (median [q1, q3])",
        "",
    ]
    wide = summary[summary["class"] != "all"].assign(
        cell=lambda t: t.apply(
            lambda r: f"{r['median']:.3f} [{r['q1']:.3f}, {r['q3']:.3f}]", axis=1
        )
    ).pivot(index="class", columns="config", values="cell")
    wide = wide.reindex([c for c in SHREC07_CLASSES if c in wide.index])
    lines += [markdown_table(wide), ""]
    with atomic_write(path) as handle:
        handle.write("\n".join(lines))
    write_markdown_html(path, "Our maps against the published CS maps")  # summary.html


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.studies.cs_vs_published", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--out", default="reports/cs_vs_published", help="output folder")
    parser.add_argument("--ids", default=None,
                        help="model ids, e.g. 1..20,336 (default: all shared)")
    parser.add_argument("--configs", default=",".join(CONFIGS),
                        help=f"subset of {', '.join(CONFIGS)}")
    parser.add_argument("--data", default=None,
                        help="unpacked shared data (default: the cache folder)")
    args = parser.parse_args(argv)

    data = Path(args.data) if args.data else shared_data_home()
    available = shared_ids(data) if data.is_dir() else []
    if not available:
        print(f"cs_vs_published: error: no meshes with published CS maps under {data} "
              "(run ../shared/data/unpack.sh or pass --data)", file=sys.stderr)
        return 2
    configs = [c.strip() for c in args.configs.split(",") if c.strip()]
    unknown = sorted(set(configs) - set(CONFIGS))
    if unknown:
        print(f"cs_vs_published: error: --configs: unknown {unknown}; known: {list(CONFIGS)}",
              file=sys.stderr)
        return 2
    try:
        ids = parse_ids(args.ids) if args.ids else available
    except ValueError as exc:
        print(f"cs_vs_published: error: {exc}", file=sys.stderr)
        return 2
    missing = sorted(set(ids) - set(available))
    if missing:
        print(f"cs_vs_published: skipping ids without a mesh or a published map: {missing}",
              file=sys.stderr)
    ids = [i for i in ids if i in set(available)]

    out = Path(args.out)
    per_model_path = out / "per_model.csv"
    per_model = measure(data, ids, configs, per_model_path)
    if per_model.empty:
        print("cs_vs_published: error: nothing measured", file=sys.stderr)
        return 2
    summary = summarise(per_model)
    checks = sanity(per_model)
    with atomic_write(out / "summary.csv") as handle:
        summary.to_csv(handle, index=False, float_format="%.4f")
    with atomic_write(out / "sanity.csv") as handle:
        checks.to_csv(handle, index=False, float_format="%.4f")
    write_markdown(out / "summary.md", summary, checks)
    print(summary[summary["class"] == "all"].to_string(index=False))
    print(checks.to_string(index=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
