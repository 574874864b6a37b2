"""Area under the ROC curve of a saliency map against selected vertices.

Three variants:

* :func:`auc_borji` — the number Tasse et al. (2016) publish: Borji's
  shuffled-negatives AUC with 20 evenly spaced thresholds (docs/PROTOCOL.md §3).
* :func:`auc_exact` — the threshold-free ROC AUC (Mann–Whitney U), selected
  vertices against every other vertex, ties counted half.
* :func:`auc_judd` — the MIT benchmark's AUC-Judd: the fixated vertices'
  values are the thresholds, the false-positive rate is the (area) fraction
  of the other vertices above each; weighted by vertex area by default.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from metrics.distribution import as_areas
from metrics.validation import as_map, as_positives, min_max


def auc_borji(
    saliency: np.ndarray,
    positives: np.ndarray | Sequence[int],
    *,
    n_splits: int = 100,
    n_thresholds: int = 20,
    seed: int = 0,
) -> float:
    """Borji-style AUC as computed by Tasse et al.'s evaluation code.

    The map is first min–max scaled to [0, 1] (as Borji's ``AUC_Borji.m`` and
    Tasse's map reader do; a constant map becomes all zeros), which makes the
    score invariant to positive affine transforms of the map — but not to
    every increasing transform, since the thresholds are evenly spaced in
    value. For each of ``n_splits`` splits, ``K = |P|`` negative vertices are
    drawn uniformly *with replacement* from all ``V`` vertices (Tasse's code
    draws from vertices ``1..V-1``, an off-by-one from MATLAB; here every
    vertex can be drawn). Thresholds are
    ``linspace(0, max(s[P] ∪ s[neg]), n_thresholds)``; TPR and FPR count
    values ``>=`` each threshold; the curve is closed at (1, 1) and (0, 0) and
    integrated with the trapezoid rule. The result is the mean over splits.

    Parameters
    ----------
    saliency : (V,) float array
        Per-vertex map, any range.
    positives : (K,) int array
        Selected vertices (0-based); duplicates are removed first.
    n_splits, n_thresholds : int
        Random negative sets and thresholds per set (100 and 20 in Tasse et al.).
    seed : int
        Seed of the ``numpy.random.Generator`` drawing the negatives; the
        same seed gives the same number.

    Returns
    -------
    float in [0, 1]
        0.5 for a constant map (by the trapezoid closure).

    Raises
    ------
    ValueError
        Bad map or indices (see :mod:`metrics.validation`), or
        ``n_splits``/``n_thresholds`` < 1.
    """
    if n_splits < 1 or n_thresholds < 1:
        raise ValueError(
            f"n_splits and n_thresholds must be at least 1, got {n_splits} and {n_thresholds}"
        )
    values = as_map(saliency)
    return checked_auc_borji(values, as_positives(positives, len(values)), n_splits=n_splits,
                             n_thresholds=n_thresholds, seed=seed)


def checked_auc_borji(
    values: np.ndarray, chosen: np.ndarray, *, n_splits: int = 100, n_thresholds: int = 20,
    seed: int = 0,
) -> float:
    """:func:`auc_borji` of a map and positives already checked (:func:`metrics.validation.as_map`,
    :func:`~metrics.validation.as_positives`): :func:`metrics.score` checks them once."""
    values = min_max(values)
    rng = np.random.default_rng(seed)
    positive_values = np.sort(values[chosen])
    negative_values = values[rng.integers(0, len(values), size=(n_splits, len(chosen)))]
    top = np.maximum(positive_values[-1], negative_values.max(axis=1))
    thresholds = np.linspace(np.zeros_like(top), top, n_thresholds, axis=1)  # (S, T)
    n_selected = len(chosen)
    tpr = (n_selected - np.searchsorted(positive_values, thresholds, side="left")) / n_selected
    negative_values.sort(axis=1)
    below = np.stack(
        [
            np.searchsorted(row, cuts, side="left")
            for row, cuts in zip(negative_values, thresholds, strict=True)
        ]
    )  # a loop over splits, not points: searchsorted has no batched form
    fpr = (n_selected - below) / n_selected
    ones = np.ones((n_splits, 1))
    zeros = np.zeros((n_splits, 1))
    fpr = np.hstack([ones, fpr, zeros])
    tpr = np.hstack([ones, tpr, zeros])
    areas = 0.5 * np.sum((fpr[:, :-1] - fpr[:, 1:]) * (tpr[:, :-1] + tpr[:, 1:]), axis=1)
    return float(areas.mean())


def auc_exact(saliency: np.ndarray, positives: np.ndarray | Sequence[int]) -> float:
    """Threshold-free ROC AUC: selected vertices against all other vertices.

    Equals the probability that a selected vertex scores higher than a
    non-selected one, ties counted half (the Mann–Whitney U statistic over
    ``K (V - K)``). Invariant to every strictly increasing transform.

    Parameters
    ----------
    saliency : (V,) float array
    positives : (K,) int array
        Selected vertices (0-based); duplicates are removed first.

    Returns
    -------
    float in [0, 1]
        0.5 for a constant map.

    Raises
    ------
    ValueError
        Bad map or indices, or every vertex selected (no negatives).
    """
    values = as_map(saliency)
    return checked_auc_exact(values, as_positives(positives, len(values)))


def checked_auc_exact(values: np.ndarray, chosen: np.ndarray) -> float:
    """:func:`auc_exact` of a map and positives already checked."""
    n_positive = len(chosen)
    n_negative = len(values) - n_positive
    if n_negative == 0:
        raise ValueError(
            f"positives: all {len(values)} vertices are selected, so there are no "
            "negatives to rank them against"
        )
    # U = sum over positives p of #{v < p} + #{v == p} / 2 over *all* vertices, minus the
    # positive-positive pairs, which contribute exactly K^2 / 2
    ordered = np.sort(values)
    at_positives = values[chosen]
    below = np.searchsorted(ordered, at_positives, side="left")
    below_or_tied = np.searchsorted(ordered, at_positives, side="right")
    u_statistic = 0.5 * np.sum(below + below_or_tied) - 0.5 * n_positive**2
    return float(u_statistic / (n_positive * n_negative))


def auc_judd(
    saliency: np.ndarray, fixations: np.ndarray | Sequence[int], areas: np.ndarray | None
) -> float:
    """AUC-Judd: ROC area with the fixated vertices' values as thresholds.

    For each distinct value ``t`` taken by the map at a fixated vertex
    (``N`` distinct fixated vertices ``F``, the others ``O``)::

        TPR(t) = #{f in F : s_f >= t} / N
        FPR(t) = sum_{o in O, s_o >= t} a_o / sum_{o in O} a_o

    the curve is closed at (0, 0) and (1, 1) and integrated with the
    trapezoid rule. Fixations are events, each counts once; the negatives
    are surface, measured by area (``areas=None``: by vertex count, MIT's
    ``AUC_Judd.m``, where ``FPR = (#{s >= t} - i) / (V - N)`` at the
    ``i``-th highest fixated value). Source: Judd et al. 2009 / MIT
    saliency benchmark ``AUC_Judd.m``; Bylinskii et al. 2019, §3.1.
    **[choice]** no jitter: ``AUC_Judd.m`` adds ``rand / 1e7`` to the map
    to break ties (and without it counts tied vertices against the
    fixations one by one, which can give FPR > 1); here tied values form one
    threshold, so a tie block is a straight segment (ties count half) and
    the result is deterministic. On maps without ties it equals
    ``AUC_Judd.m`` without jitter. Invariant to strictly increasing transforms.

    Parameters
    ----------
    saliency : (V,) float array
    fixations : (K,) int array
        Fixated vertices (0-based); duplicates are removed.
    areas : (V,) float array or None
        Vertex areas (:func:`metrics.surface.vertex_weights`); None: every
        vertex weighs the same.

    Returns
    -------
    float in [0, 1]; 0.5 for a constant map.

    Raises
    ------
    ValueError
        Bad map, indices or areas; every vertex fixated (no negatives), or
        the non-fixated vertices have no area.
    """
    values = as_map(saliency)
    chosen = as_positives(fixations, len(values), "fixations")
    return checked_auc_judd(values, chosen, as_areas(areas, len(values)))


def checked_auc_judd(values: np.ndarray, chosen: np.ndarray, weights: np.ndarray) -> float:
    """:func:`auc_judd` of checked arrays (``chosen`` deduplicated)."""
    fixated = np.zeros(len(values), dtype=bool)
    fixated[chosen] = True
    negative_area = weights[~fixated].sum()
    if not negative_area > 0:
        raise ValueError(
            f"fixations: all {len(values)} vertices are fixated (or the others have no area), "
            "so there are no negatives to rank them against"
        )
    fixated_values = np.sort(values[chosen])
    thresholds = np.unique(fixated_values)[::-1]  # distinct, highest first
    order = np.argsort(values[~fixated], kind="stable")
    negative_values = values[~fixated][order]
    # area of the negatives at or above each threshold: total minus the area below it
    below = np.concatenate([[0.0], np.cumsum(weights[~fixated][order])])
    fpr = (negative_area - below[np.searchsorted(negative_values, thresholds, side="left")])
    fpr = fpr / negative_area
    tpr = (len(chosen) - np.searchsorted(fixated_values, thresholds, side="left")) / len(chosen)
    fpr = np.concatenate([[0.0], fpr, [1.0]])
    tpr = np.concatenate([[0.0], tpr, [1.0]])
    return float(np.sum(np.diff(fpr) * (tpr[1:] + tpr[:-1])) / 2)
