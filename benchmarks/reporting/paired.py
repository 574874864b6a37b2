"""Paired comparisons of two methods over the same models (Wilcoxon signed-rank).

Table 1's test (:mod:`benchmarks.reporting.tables`) is the rank-sum test of
two independent samples; two methods scored on the same models are paired,
and the signed-rank test of the per-model differences uses that.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from metrics import LOWER_IS_BETTER

PAIRED_COLUMNS = ["method", "reference", "metric", "models", "mean_difference", "wins",
                  "p_value"]


def paired_tests(scores: pd.DataFrame, method: str, reference: str,
                 metrics: Sequence[str]) -> pd.DataFrame:
    """``method`` against ``reference`` on every model both were scored on, per metric.

    Parameters
    ----------
    scores : DataFrame
        Tidy rows with ``model_id``, ``method``, ``metric``, ``value`` (successful rows).
    method, reference : str
        Method labels.
    metrics : sequence of str

    Returns
    -------
    DataFrame with :data:`PAIRED_COLUMNS`: the mean of ``method - reference``,
    how many models ``method`` is better on (lower for :data:`metrics.LOWER_IS_BETTER`),
    and the two-sided Wilcoxon signed-rank p-value (``scipy.stats.wilcoxon``;
    NaN when every difference is 0 or fewer than two models are shared).
    """
    from scipy.stats import wilcoxon

    rows = []
    for metric in metrics:
        table = scores[scores["metric"] == metric].pivot_table(
            index="model_id", columns="method", values="value", aggfunc="mean")
        if method not in table or reference not in table:
            continue
        pair = table[[method, reference]].dropna()
        difference = (pair[method] - pair[reference]).to_numpy()
        better = -difference if metric in LOWER_IS_BETTER else difference
        p_value = (float(wilcoxon(difference).pvalue)
                   if len(difference) > 1 and np.any(difference != 0) else float("nan"))
        rows.append({"method": method, "reference": reference, "metric": metric,
                     "models": len(difference), "mean_difference": float(difference.mean()),
                     "wins": int((better > 0).sum()), "p_value": p_value})
    return pd.DataFrame(rows, columns=PAIRED_COLUMNS)
