"""Distribution metrics of the eye-tracking era on a surface: CC, SIM, KLD and IG.

The MIT/Tübingen saliency benchmark scores a map against a continuous
fixation map (Bylinskii et al., "What do different evaluation metrics tell
us about saliency models?", TPAMI 2019; code: the MIT saliency benchmark's
``CC.m``, ``similarity.m``, ``KLdiv.m``, ``InfoGain.m``; Kümmerer et al.,
"Information-theoretic model comparison unifies saliency metrics", PNAS
2015, for information gain). On an image every pixel has the same area; on
a mesh vertices do not, so here every statistic is weighted by the vertex
areas ``a_i`` (:func:`metrics.surface.vertex_weights`): a map ``s`` becomes
the distribution over the surface whose mass at vertex ``i`` is

    P_i = a_i s_i / sum_j a_j s_j

(the integral of the piecewise-constant density ``s / sum_j a_j s_j`` over
vertex ``i``'s area), and means and variances are area-weighted. The result
depends on the surface, not on how finely it is sampled: a shape meshed
finer in one region keeps its scores (to the discretisation error), where
per-vertex formulas give the fine region more say. Passing ``areas=None``
sets every ``a_i = 1``: then each function is *exactly* the MIT formula on
the vertex values, and a grid mesh is an image.

Which map is which: ``saliency`` is the prediction (P), ``ground_truth`` the
empirical (human) map (Q). Fixations are vertex indices (0-based).

Not defined here, and why
-------------------------
Two of the 2-D benchmark's baselines need a frame shared by *all* stimuli
(the centre bias is defined, as a fitted model, where the dataset has one:
``learned:features=pose``, :mod:`saliency.learned`; shuffled AUC is not):
*shuffled AUC* takes its negatives from the fixations on other images at
the same pixel positions, and the *centre-bias* baseline is the average of
all images' fixation maps in pixel coordinates. Both rely on every image
sharing one coordinate grid (pixel ``(x, y)`` means the same place on the
screen for every stimulus). Different shapes have different vertices and no
correspondence between them, so "the same position on another shape" does
not exist; a canonical frame (e.g. the viewing direction, or a pose
normalisation) would have to be chosen first, and would then be part of the
metric. The information-gain baseline is therefore uniform over the
surface by default (any (V,) baseline density on the same shape can be
given).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from metrics.validation import as_map, as_positives, check_same_length

EPSILON = 2.2204e-16
"""The regulariser of KLD and IG: MATLAB's ``eps`` as written in the MIT benchmark code."""


def as_areas(areas: np.ndarray | None, n_vertices: int, name: str = "areas") -> np.ndarray:
    """Vertex weights as a (V,) float64 array: the areas, or ones for ``None`` (uniform).

    Raises
    ------
    ValueError
        Not (V,), NaN/inf or negative values, or all zero.
    """
    if areas is None:
        return np.ones(n_vertices)
    weights = np.asarray(areas, dtype=np.float64)
    if weights.shape != (n_vertices,):
        raise ValueError(
            f"{name}: expected one area per vertex, shape ({n_vertices},), got {weights.shape}"
        )
    if not np.isfinite(weights).all() or (weights < 0).any():
        bad = int(np.flatnonzero(~np.isfinite(weights) | (weights < 0))[0])
        raise ValueError(f"{name}: areas must be finite and >= 0 (first bad at vertex {bad})")
    if not weights.sum() > 0:
        raise ValueError(f"{name}: every vertex area is 0")
    return weights


def surface_distribution(
    values: np.ndarray, weights: np.ndarray, *, rescale: bool
) -> np.ndarray:
    """Masses ``P_i = a_i x_i / sum_j a_j x_j`` of a checked map over a surface.

    ``x = (s - min s) / (max s - min s)`` when ``rescale`` (the MIT code's
    ``SIM`` and ``InfoGain`` do this), else ``x = s`` shifted by ``-min s``
    only when ``min s < 0`` (``KLdiv`` takes the map as it is; the shift of
    negative maps follows pysaliency's ``convert_saliency_map_to_density``).
    A constant (or all-zero) map becomes the uniform distribution
    ``a_i / sum_j a_j`` (**[choice]**: the MIT code returns NaN there;
    pysaliency makes it uniform), so a constant prediction has IG 0.

    Parameters
    ----------
    values : (V,) float array
    weights : (V,) float array
        Vertex areas (:func:`as_areas`; ones for the per-vertex formula).
    rescale : bool

    Returns
    -------
    (V,) float64 array summing to 1.
    """
    low = values.min()
    if rescale:
        span = values.max() - low
        shifted = (values - low) / span if span > 0 else np.zeros_like(values)
    else:
        shifted = values - low if low < 0 else values
    mass = weights * shifted
    total = mass.sum()
    if not total > 0:
        return weights / weights.sum()
    return mass / total


def checked_pair(
    saliency: np.ndarray, ground_truth: np.ndarray, areas: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A map, a ground truth and vertex weights, checked (same length, finite; :func:`as_areas`)."""
    values = as_map(saliency, "saliency")
    truth = as_map(ground_truth, "ground_truth")
    check_same_length(values, truth, ("saliency", "ground_truth"))
    return values, truth, as_areas(areas, len(values))


def cc(saliency: np.ndarray, ground_truth: np.ndarray, areas: np.ndarray | None) -> float:
    """CC: the (area-weighted) Pearson correlation of a map with the ground truth.

    With weights ``w_i = a_i / sum_j a_j``, means ``mu_s = sum_i w_i s_i``,
    ``mu_g = sum_i w_i g_i``::

        CC = sum_i w_i (s_i - mu_s)(g_i - mu_g)
             / sqrt(sum_i w_i (s_i - mu_s)^2 * sum_i w_i (g_i - mu_g)^2)

    the correlation of the two maps as functions on the surface. With
    ``areas=None`` it is MIT's ``CC.m`` (``corr2`` of the standardised maps)
    and pysaliency's ``CC``. Source: Bylinskii et al. 2019, §3.2 (CC).

    Parameters
    ----------
    saliency, ground_truth : (V,) float arrays, any range
    areas : (V,) float array or None
        Vertex areas (:func:`metrics.surface.vertex_weights`); None: every
        vertex weighs the same.

    Returns
    -------
    float in [-1, 1]; 0 when either map is constant (as pysaliency; MIT gives NaN).

    Raises
    ------
    ValueError
        Maps of different lengths, NaN/inf, bad areas.
    """
    return checked_cc(*checked_pair(saliency, ground_truth, areas))


def checked_cc(values: np.ndarray, truth: np.ndarray, weights: np.ndarray) -> float:
    """:func:`cc` of checked arrays (weights from :func:`as_areas`)."""
    if np.ptp(values) == 0 or np.ptp(truth) == 0:
        return 0.0
    w = weights / weights.sum()
    centred = values - np.sum(w * values)
    centred_truth = truth - np.sum(w * truth)
    norm = np.sqrt(np.sum(w * centred * centred) * np.sum(w * centred_truth * centred_truth))
    return float(np.clip(np.sum(w * centred * centred_truth) / norm, -1.0, 1.0))


def sim(saliency: np.ndarray, ground_truth: np.ndarray, areas: np.ndarray | None) -> float:
    """SIM (histogram intersection): ``sum_i min(P_i, Q_i)`` over the surface.

    ``P`` and ``Q`` are the masses of the map and the ground truth, each
    first rescaled to [0, 1] (:func:`surface_distribution` with
    ``rescale=True``, as MIT's ``similarity.m``). 1 for identical
    distributions, 0 for disjoint ones. With ``areas=None`` it is MIT's
    ``similarity.m``; pysaliency's ``SIM`` differs from it only in not
    subtracting the minimum (equal for maps whose minimum is 0). Source:
    Bylinskii et al. 2019, §3.2 (SIM); Judd et al. 2012.

    Parameters
    ----------
    saliency, ground_truth : (V,) float arrays, any range
    areas : (V,) float array or None

    Returns
    -------
    float in [0, 1]
    """
    values, truth, weights = checked_pair(saliency, ground_truth, areas)
    return checked_sim(values, truth, weights)


def checked_sim(values: np.ndarray, truth: np.ndarray, weights: np.ndarray) -> float:
    """:func:`sim` of checked arrays."""
    p = surface_distribution(values, weights, rescale=True)
    q = surface_distribution(truth, weights, rescale=True)
    return float(np.minimum(p, q).sum())


def kld(saliency: np.ndarray, ground_truth: np.ndarray, areas: np.ndarray | None) -> float:
    """KLD: ``sum_i Q_i log(eps + Q_i / (P_i + eps))``, nats, with ``eps = 2.2204e-16``.

    ``P`` (map) and ``Q`` (ground truth) are masses over the surface
    (:func:`surface_distribution`, ``rescale=False``: the values as they
    are, as MIT's ``KLdiv.m``; maps with negative values are shifted to a
    minimum of 0). Since ``P_i / Q_i`` is also the ratio of the two
    densities per unit area at vertex ``i``, this is the discretised
    ``integral q log(q / p) dA`` of the two densities on the surface. 0 for
    identical maps, lower is better. With ``areas=None`` it is exactly
    ``KLdiv.m`` (and pysaliency's ``image_based_kl_divergence`` with
    ``minimum_value=0, log_regularization=quotient_regularization=eps``).
    Source: Bylinskii et al. 2019, §3.2 (KL).

    Parameters
    ----------
    saliency, ground_truth : (V,) float arrays
    areas : (V,) float array or None

    Returns
    -------
    float >= 0 (up to the regulariser)
    """
    values, truth, weights = checked_pair(saliency, ground_truth, areas)
    return checked_kld(values, truth, weights)


def checked_kld(values: np.ndarray, truth: np.ndarray, weights: np.ndarray) -> float:
    """:func:`kld` of checked arrays."""
    p = surface_distribution(values, weights, rescale=False)
    q = surface_distribution(truth, weights, rescale=False)
    return float(np.sum(q * np.log(EPSILON + q / (p + EPSILON))))


def ig(
    saliency: np.ndarray,
    fixations: np.ndarray | Sequence[int],
    areas: np.ndarray | None,
    baseline: np.ndarray | None = None,
) -> float:
    """Information gain over a baseline, bits per fixation (Kümmerer et al. 2015).

    ::

        IG = 1/N sum_f [log2(eps + P_f) - log2(eps + B_f)]

    over the ``N`` distinct fixated vertices ``f``, with ``P`` the map's
    masses after rescaling to [0, 1] (:func:`surface_distribution`, as MIT's
    ``InfoGain.m``) and ``B`` the baseline's. ``P_f / B_f`` is the ratio of
    the two densities per unit area at ``f``: with the default uniform
    baseline ``B_f = a_f / A`` (``A`` the total area), it compares the
    model's density ``s_f / sum_j a_j s_j`` with ``1/A``. A constant map has
    IG 0 against the uniform baseline. With ``areas=None`` and a baseline
    map it is exactly ``InfoGain.m``; the uniform baseline is then
    ``B_f = 1/V``.

    Parameters
    ----------
    saliency : (V,) float array
    fixations : (K,) int array
        Fixated vertices (0-based); duplicates are removed (the MIT code
        reads a binary fixation map).
    areas : (V,) float array or None
    baseline : (V,) float array, optional
        A baseline map on the same vertices (rescaled to [0, 1] like the
        map). Default: uniform over the surface. There is no centre-bias
        baseline: see the module docstring.

    Returns
    -------
    float, bits per fixation; > 0 when the map beats the baseline.
    """
    values = as_map(saliency, "saliency")
    weights = as_areas(areas, len(values))
    chosen = as_positives(fixations, len(values), "fixations")
    reference = None
    if baseline is not None:
        reference = as_map(baseline, "baseline")
        check_same_length(values, reference, ("saliency", "baseline"))
    return checked_ig(values, chosen, weights, reference)


def checked_ig(
    values: np.ndarray, chosen: np.ndarray, weights: np.ndarray, baseline: np.ndarray | None
) -> float:
    """:func:`ig` of checked arrays (``chosen`` deduplicated)."""
    p = surface_distribution(values, weights, rescale=True)
    if baseline is None:
        b = weights / weights.sum()
    else:
        b = surface_distribution(baseline, weights, rescale=True)
    return float(np.mean(np.log2(EPSILON + p[chosen]) - np.log2(EPSILON + b[chosen])))
