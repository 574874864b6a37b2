"""Normalised scanpath saliency (NSS): mean z-score of a map at the selected vertices."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from metrics.validation import as_map, as_participants, as_positives


def _z_scores(values: np.ndarray) -> np.ndarray | None:
    """Map minus its mean over its population standard deviation; None if constant."""
    if np.ptp(values) == 0:
        return None
    return (values - values.mean()) / values.std()


def nss(saliency: np.ndarray, positives: np.ndarray | Sequence[int]) -> float:
    """NSS over the deduplicated union of selected vertices (what Tasse et al.'s code does).

    ``z = (s - mean(s)) / std(s)`` with the population standard deviation
    over all V vertices, averaged over the distinct selected vertices.

    Parameters
    ----------
    saliency : (V,) float array
    positives : (K,) int array
        Selected vertices (0-based); duplicates are removed first.

    Returns
    -------
    float
        In units of standard deviations; positive when selected vertices are
        more salient than average. 0 for a constant map (Tasse's code would
        return the constant itself there; docs/PROTOCOL.md §3 fixes 0).
    """
    values = as_map(saliency)
    return checked_nss(values, as_positives(positives, len(values)))


def checked_nss(values: np.ndarray, chosen: np.ndarray) -> float:
    """:func:`nss` of a map and positives already checked."""
    z = _z_scores(values)
    return 0.0 if z is None else float(z[chosen].mean())


def nss_per_participant(
    saliency: np.ndarray, participants: Sequence[np.ndarray | Sequence[int]]
) -> float:
    """NSS as the paper's text defines it: averaged per participant first, then over participants.

    Each participant's selection is deduplicated, their z-scores averaged,
    and the per-participant means averaged with equal weight, so a
    participant who picked many points weighs no more than one who picked few.

    Parameters
    ----------
    saliency : (V,) float array
    participants : sequence of (K_u,) int arrays
        Each participant's selected vertices (0-based).

    Returns
    -------
    float
        0 for a constant map.
    """
    values = as_map(saliency)
    return checked_nss_per_participant(values, as_participants(participants, len(values)))


def checked_nss_per_participant(values: np.ndarray, selections: list[np.ndarray]) -> float:
    """:func:`nss_per_participant` of a map and selections already checked."""
    z = _z_scores(values)
    if z is None:
        return 0.0
    return float(np.mean([z[np.unique(chosen)].mean() for chosen in selections]))
