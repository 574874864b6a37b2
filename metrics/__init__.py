"""Metrics: Tasse et al. 2016's (AUC, NSS, LCC, histogram matching, ground-truth maps)
and the MIT/Tübingen benchmark's on a surface (CC, SIM, KLD, IG, AUC-Judd, EMD).

Plain functions over numpy arrays; a metric never knows which method made
a map. :func:`score` (the protocol, docs/PROTOCOL.md §3) and :func:`score_metrics`
(any named set) are what the runner calls per model, through a scoring
:class:`Protocol` (:mod:`metrics.protocols`: pcsal's ``mit`` by default, or
a paper's own: ``meshmamba``, ``3dva``, ``pysaliency``); the others are the
building blocks. The distribution metrics weigh vertices by area by
default (:func:`vertex_weights`); shuffled AUC and a centre-bias baseline
need a frame shared by all stimuli and are not defined on shapes (see
:mod:`metrics.distribution`).
"""

from metrics.auc import auc_borji, auc_exact, auc_judd
from metrics.distribution import EPSILON, cc, ig, kld, sim
from metrics.emd import EmdSupport, emd, emd_support
from metrics.geodesic import truncated_geodesic_distances
from metrics.ground_truth import default_sigma, geodesic_gaussians, saliency_from_points
from metrics.histogram import match_histogram, reference_histogram
from metrics.human import human_one_vs_all
from metrics.lcc import lcc
from metrics.nss import nss, nss_per_participant
from metrics.protocols import DEFAULT_PROTOCOL, PROTOCOL_NAMES, PROTOCOLS, Protocol, get_protocol
from metrics.score import (
    DISTRIBUTION_METRICS,
    LOWER_IS_BETTER,
    METRIC_NAMES,
    PROTOCOL_METRICS,
    SCORE_KEYS,
    distribution_scores,
    parse_metrics,
    score,
    score_metrics,
)
from metrics.stability import STABILITY_KEYS, map_stability, values_at_points, values_at_vertices
from metrics.surface import WEIGHTINGS, surface_area, vertex_weights

__all__ = [
    "DEFAULT_PROTOCOL",
    "DISTRIBUTION_METRICS",
    "EPSILON",
    "LOWER_IS_BETTER",
    "METRIC_NAMES",
    "PROTOCOLS",
    "PROTOCOL_METRICS",
    "PROTOCOL_NAMES",
    "SCORE_KEYS",
    "STABILITY_KEYS",
    "WEIGHTINGS",
    "EmdSupport",
    "Protocol",
    "auc_borji",
    "auc_exact",
    "auc_judd",
    "cc",
    "default_sigma",
    "distribution_scores",
    "emd",
    "emd_support",
    "geodesic_gaussians",
    "get_protocol",
    "human_one_vs_all",
    "ig",
    "kld",
    "lcc",
    "map_stability",
    "match_histogram",
    "nss",
    "nss_per_participant",
    "parse_metrics",
    "reference_histogram",
    "saliency_from_points",
    "score",
    "score_metrics",
    "sim",
    "surface_area",
    "truncated_geodesic_distances",
    "values_at_points",
    "values_at_vertices",
    "vertex_weights",
]
