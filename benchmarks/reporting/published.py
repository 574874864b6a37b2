"""Published reference numbers shipped in ``benchmarks/reporting/reference/`` (see its README).

Two sources, both on SHREC 2007 with the Schelling ground truth:

* the seed paper's Table 1 (AUC per class; columns SS, CS, PW, Ours, HS);
* Tasse et al. 2016's per-model AUC / NSS / LCC of RS, CS, LS, MS, PS, HS,
  averaged here per class;
* Tasse et al. 2016's scores on 12 simulated range scans per model (RS, CS,
  LS, MS, PS), averaged per model (:func:`tasse_scan_means`).

Every column returned by :func:`published_columns` carries a label that says
where it comes from, so a table never passes published numbers off as
computed ones.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import pandas as pd

REFERENCE_DIR = Path(__file__).resolve().parent / "reference"
SEED_COLUMNS = ("SS", "CS", "PW", "Ours", "HS")
TASSE_COLUMNS = ("RS", "CS", "LS", "MS", "PS", "HS")
TASSE_METRICS = ("auc", "nss", "lcc")
AVERAGE = "Average"
SEED_LABEL = "seed Table 1"
TASSE_LABEL = "Tasse 2016"
TASSE_SCAN_COLUMNS = ("RS", "CS", "LS", "MS", "PS")


@cache
def _seed_table() -> pd.DataFrame:
    return pd.read_csv(REFERENCE_DIR / "seed_table1.csv", index_col="class")


@cache
def _tasse_csv(filename: str) -> pd.DataFrame:
    return pd.read_csv(REFERENCE_DIR / filename, dtype={"model_id": str})


def _tasse_metric_rows(filename: str, metric: str) -> pd.DataFrame:
    """The rows of one metric of a Tasse 2016 per-model CSV, indexed by model id."""
    if metric not in TASSE_METRICS:
        raise ValueError(f"metric: Tasse 2016 published {', '.join(TASSE_METRICS)}, not {metric!r}")
    table = _tasse_csv(filename)
    return table[table["metric"] == metric].drop(columns="metric").set_index("model_id")


def tasse_scan_means(metric: str = "auc") -> pd.DataFrame:
    """Tasse et al. 2016's published range-scan scores, each model's mean over its 12 scans.

    Against the Schelling ground truth carried onto the scans of SHREC 2007.

    Parameters
    ----------
    metric : {"auc", "nss", "lcc"}

    Returns
    -------
    DataFrame indexed by model id (``"1"`` .. ``"400"``), columns ``class``
    and ``RS, CS, LS, MS, PS``.
    """
    return _tasse_metric_rows("tasse2016_scans_per_model.csv", metric)


def seed_table1() -> pd.DataFrame:
    """The seed paper's Table 1.

    Returns
    -------
    DataFrame indexed by class (the paper's 20 classes, then ``"Average"``),
    columns ``SS, CS, PW, Ours, HS``: AUC, two decimals as published.
    """
    return _seed_table().copy()


def shrec_class_order() -> list[str]:
    """The 20 SHREC 2007 classes in the order of the paper's Table 1."""
    return [name for name in _seed_table().index if name != AVERAGE]


def tasse_per_model(metric: str = "auc") -> pd.DataFrame:
    """Tasse et al. 2016's published per-model scores for one metric.

    Parameters
    ----------
    metric : {"auc", "nss", "lcc"}

    Returns
    -------
    DataFrame indexed by model id (``"1"`` .. ``"400"``), columns ``class``
    and ``RS, CS, LS, MS, PS, HS``.
    """
    return _tasse_metric_rows("tasse2016_per_model.csv", metric)


def tasse_class_means(metric: str = "auc") -> pd.DataFrame:
    """Per-class means of :func:`tasse_per_model`, in the paper's class order.

    Returns
    -------
    DataFrame indexed by class, then ``"Average"`` (the mean over all 400
    models), columns ``RS, CS, LS, MS, PS, HS``.
    """
    per_model = tasse_per_model(metric)
    means = per_model.groupby("class")[list(TASSE_COLUMNS)].mean()
    means = means.reindex(shrec_class_order())
    means.loc[AVERAGE] = per_model[list(TASSE_COLUMNS)].mean()
    return means


def published_columns(metric: str = "auc") -> pd.DataFrame:
    """Every published per-class column for ``metric``, labelled by source.

    Column names are ``"<method> (seed Table 1)"`` (AUC only: the seed
    published nothing else) and ``"<method> (Tasse 2016)"``.

    Returns
    -------
    DataFrame indexed by class (paper order, then ``"Average"``).
    """
    tasse = tasse_class_means(metric).rename(columns=lambda c: f"{c} ({TASSE_LABEL})")
    if metric != "auc":
        return tasse
    seed = seed_table1().rename(columns=lambda c: f"{c} ({SEED_LABEL})")
    return seed.join(tasse)
