"""Scoring protocols: each paper's way of turning a map and a ground truth into its numbers.

pcsal's own scoring (``mit``) weighs every vertex by its area, so that a
score does not change when a shape is remeshed. No published 3-D
eye-tracking number was computed that way: each paper scored on its own
domain (faces, visible vertices, rows of a file), with its own
normalisation, regulariser and number type. A :class:`Protocol` is one such
definition, written down field by field (domain, weights, normalisation,
ε, number type, averaging, source) with the function that applies it, so
that a new model's numbers can stand beside a paper's table.

========== =========================================== ========= =============================
name       reproduces                                  domain    metrics
========== =========================================== ========= =============================
mit        pcsal's default (area-weighted; Tasse et    vertices  auc nss lcc cc sim kld ig
           al. 2016's AUC/NSS/LCC; MIT metrics)                  auc_judd emd
meshmamba  Mesh Mamba (Zhang et al., CVPR 2025)        faces     cc sim kld
3dva       3DVA (Lavoué et al., EG 2018) as the        visible   lcc auc
           MIMO-GAN evaluation re-implements it        vertices
pysaliency pysaliency's CC, SIM, MIT_KLDiv on values   vertices  cc sim kld
========== =========================================== ========= =============================

Definitions (the papers' public evaluation code, re-implemented from these):

* **meshmamba** (per face, unweighted, in the OBJ's face order, float32):
  ``CC`` Pearson over all faces without ε; ``SIM`` min–max each map, divide
  by its sum, ``Σ min``; ``KLD`` ``p /= Σp; g /= Σg; Σ g log(ε + g / (p + ε))``
  with ``ε = 2.2204e-16``; NSS is not computed (printed as 0 by the source).
  A constant map gives NaN, as the source's divisions do.
* **3dva** (per object and view, on the vertices visible in that view):
  each score is the best of four smoothings of the prediction, 0, 10, 40
  and 120 iterations of ``f <- D^-1 (A + I) f`` over the whole mesh's vertex
  adjacency ``A`` (``D`` the row sums of ``A + I``), then restricted to the
  visible vertices; both maps are min–max scaled on that set; ``LCC`` is
  Pearson; ``AUC``: the positives are the visible vertices whose ground truth
  is at least the ``k``-th largest visible value (``k = round(0.2 n)``, ties
  included), thresholds ``t_j = j / 100`` for ``j = 0..100``, a vertex is
  predicted positive iff its value is ``> t``, and the area is the trapezoid
  rule over the 101 (FPR, TPR) points, without the (1, 1) point.
* **pysaliency** (every value the same weight): ``CC`` pysaliency's (0 when
  the prediction is constant and the truth is not); ``SIM`` and ``KLD``
  take densities ``s / Σ s`` after subtracting the minimum **only when it
  is negative** (``convert_saliency_map_to_density``), so on positive maps
  SIM differs from the MIT code's (which min–max scales first); ``KLD`` with
  ``MIT_KLDiv``'s hyperparameters (minimum 0, log and quotient regularisers
  ``2.2204e-16``).
* **mit**: :func:`metrics.score_metrics` (area weights by default).

Every protocol takes a mask of the vertices to score (``scored``: the
visible vertices of a 3DVA view, the matched vertices of SAL3D's covered
transfer); only ``meshmamba``, which scores faces, refuses one.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from metrics.distribution import EPSILON
from metrics.domains import Per, domain_maps
from metrics.score import DISTRIBUTION_METRICS, METRIC_NAMES, parse_metrics, score_metrics
from metrics.surface import Weighting, as_surface, vertex_weights
from metrics.validation import as_map, check_same_length
from saliency.geometry import vertex_adjacency

Domain = Literal["vertices", "faces"]
DEFAULT_PROTOCOL = "mit"
SMOOTHING_ITERATIONS: tuple[int, ...] = (0, 10, 40, 120)
"""3DVA: the smoothings of the prediction the best score is taken over."""
POSITIVE_SHARE = 0.2
"""3DVA: the share of visible vertices (highest ground truth) that are AUC's positives."""
AUC_THRESHOLDS = np.arange(101) / 100
"""3DVA: the thresholds ``0:0.01:1``, as ``j / 100``."""
FIXATION_METRICS = frozenset({"auc", "nss", "ig", "auc_judd"})
"""``mit`` metrics that need the fixated vertices (the others take the continuous truth)."""


@dataclass(frozen=True)
class Protocol:
    """One paper's scoring, field by field (see the module docstring for each definition).

    Attributes
    ----------
    name : str
        Registry name (``--protocol``).
    paper : str
        Whose numbers it reproduces.
    source : str
        The code the definitions were taken from.
    domain : {"vertices", "faces"}
        What one value of a map stands for.
    weights : str
        How the elements are weighed.
    normalisation : str
        What is done to each map before a metric.
    eps : float or None
        The regulariser (None: no ε).
    dtype : {"float64", "float32"}
        The number type the metrics compute in.
    averaging : str
        How per-model scores become a table's number.
    metrics : tuple of str
        The metrics it defines, in the order it prints them.
    default_metrics : tuple of str
        What it scores when no metric is named.
    fixation_metrics : frozenset of str
        Those of ``metrics`` that need fixated vertices (``positives``).
    """

    name: str
    paper: str
    source: str
    domain: Domain
    weights: str
    normalisation: str
    eps: float | None
    dtype: str
    averaging: str
    metrics: tuple[str, ...]
    default_metrics: tuple[str, ...]
    fixation_metrics: frozenset[str] = frozenset()
    scorer: Callable[..., dict[str, float]] | None = field(default=None, repr=False,
                                                           compare=False)

    @property
    def label(self) -> str:
        """``protocol <name>``: what every table header of a report names."""
        return f"protocol {self.name}"

    def describe(self) -> str:
        """One paragraph of the fields, for help texts, manifests and reports."""
        eps = "no ε" if self.eps is None else f"ε = {self.eps:g}"
        return (f"{self.name}: {self.paper}; {self.domain}, {self.weights}; {self.normalisation};"
                f" {eps}, {self.dtype}; {self.averaging} (source: {self.source})")

    def parse_metrics(self, names: str | Iterable[str] | None) -> tuple[str, ...]:
        """``names`` checked against :attr:`metrics` (None: :attr:`default_metrics`).

        Raises
        ------
        ValueError
            A name the protocol does not define (the message lists those it does).
        """
        if names is None:
            return self.default_metrics
        chosen = parse_metrics(names) if self.name == DEFAULT_PROTOCOL else _names(names)
        foreign = [name for name in chosen if name not in self.metrics]
        if foreign:
            raise ValueError(f"protocol {self.name}: does not define {', '.join(foreign)} "
                             f"(it defines {', '.join(self.metrics)})")
        return chosen

    def needs_fixations(self, names: Iterable[str]) -> bool:
        """Whether any of ``names`` needs fixated vertices."""
        return any(name in self.fixation_metrics for name in names)

    def score_model(self, model: Any, prediction: np.ndarray, names: Iterable[str], *,
                    per: Per | None = None, **options: Any) -> dict[str, float]:
        """:meth:`score` of a prediction on a :class:`~datasets.model.Model`.

        The prediction and the model's ground truth are put on :attr:`domain`
        (:func:`metrics.domains.domain_maps`: a per-face protocol scores the
        model's ``face_truth`` as shipped); the model gives the mesh, the
        positives, its ``scored_vertices`` and its participants.

        Parameters
        ----------
        model : Model
        prediction : (V,) or (F,) float array
        names : iterable of str
        per : {"vertices", "faces"}, optional
            What ``prediction`` is over (None: told by its length).
        **options
            As :meth:`score`.
        """
        values, truth = domain_maps(self.domain, model, prediction, per)
        scored = model.scored_vertices if self.domain == "vertices" else None
        return self.score(values, truth, names, mesh=model, positives=model.positives,
                          scored=scored, participants=model.participants, **options)

    def subject_scores(self, model: Any, names: Iterable[str], *,
                       predictor: Literal["one", "others"] = "others") -> dict[str, float]:
        """The human baselines from each participant's own map, averaged over participants.

        For each participant ``u`` of ``model.subject_maps`` (at least two),
        ``predictor="others"`` (the gold standard) scores the mean of the other
        participants' maps against ``u``'s; ``"one"`` (HS) scores ``u``'s map
        against the mean of the others'. Each score is :meth:`score` on the
        model's ``scored_vertices``.

        Raises
        ------
        ValueError
            Fewer than two subject maps, or a per-face protocol.
        """
        maps = getattr(model, "subject_maps", None)
        if not maps or len(maps) < 2:
            raise ValueError(f"model {getattr(model, 'id', '')}: the human baselines need two "
                             "or more participants' own maps")
        if self.domain != "vertices":
            raise ValueError(f"protocol {self.name}: subject maps are per vertex")
        stack = np.stack(maps)
        others = (stack.sum(axis=0)[None, :] - stack) / (len(maps) - 1)
        per_subject = []
        for own, rest in zip(stack, others, strict=True):
            prediction, truth = (rest, own) if predictor == "others" else (own, rest)
            per_subject.append(self.score(prediction, truth, names, mesh=model,
                                          scored=model.scored_vertices))
        return {key: float(np.mean([s[key] for s in per_subject])) for key in per_subject[0]}

    def score(self, prediction: np.ndarray, truth: np.ndarray, names: Iterable[str], *,
              mesh: Any = None, positives: np.ndarray | Sequence[int] | None = None,
              scored: np.ndarray | None = None, **options: Any) -> dict[str, float]:
        """The named metrics of one map on one model, as this protocol defines them.

        Parameters
        ----------
        prediction, truth : (n,) float arrays
            On the protocol's :attr:`domain` (:func:`metrics.domains.domain_maps`).
        names : iterable of str
            From :meth:`parse_metrics`.
        mesh : (vertices, faces) tuple or object with ``.vertices``/``.faces``
            Needed by ``3dva`` (the adjacency) and ``mit``'s area weights and EMD.
        positives : (K,) int array, optional
            Fixated vertices (needed by :attr:`fixation_metrics`).
        scored : (n,) bool array, optional
            The vertices to score (None: all).
        **options
            ``mit`` only: :func:`metrics.score_metrics`'s keywords (``weighting``,
            ``reference``, ``participants``, ``seed``, ``matching``, ``emd``, ``areas``).

        Returns
        -------
        dict metric name -> float (``mit``: every key of :func:`metrics.score` for its
        AUC/NSS/LCC, as :func:`metrics.score_metrics`).

        Raises
        ------
        ValueError
            Maps of different lengths or not finite, a mask of another length or
            selecting fewer than two elements, a missing mesh or positives.
        """
        wanted = self.parse_metrics(list(names))
        values = as_map(prediction, "saliency")
        target = as_map(truth, "ground_truth")
        check_same_length(values, target, ("saliency", "ground_truth"))
        mask = None if scored is None else _as_mask(scored, len(values))
        if self.needs_fixations(wanted) and positives is None:
            needing = ", ".join(n for n in wanted if n in self.fixation_metrics)
            raise ValueError(f"protocol {self.name}: {needing} need fixated vertices (positives)")
        return self.scorer(values, target, wanted, mesh=mesh, positives=positives, scored=mask,
                           **options)


def _names(names: str | Iterable[str]) -> tuple[str, ...]:
    items = names.split(",") if isinstance(names, str) else list(names)
    chosen = tuple(dict.fromkeys(item.strip() for item in items if item.strip()))
    if not chosen:
        raise ValueError("metrics: no metric named")
    return chosen


def _as_mask(scored: np.ndarray, n: int) -> np.ndarray:
    mask = np.asarray(scored)
    if mask.shape != (n,) or mask.dtype != bool:
        raise ValueError(f"scored: expected a ({n},) bool mask, got {mask.dtype} {mask.shape}")
    if mask.sum() < 2:
        raise ValueError(f"scored: {int(mask.sum())} element(s) selected, at least two are needed")
    return mask


def _restricted_indices(indices: np.ndarray | Sequence[int] | None, mask: np.ndarray
                        ) -> np.ndarray | None:
    """``indices`` that ``mask`` keeps, renumbered among the kept elements."""
    if indices is None:
        return None
    chosen = np.asarray(indices, dtype=np.int64)
    new_index = np.cumsum(mask) - 1
    return new_index[chosen[mask[chosen]]]


# ----------------------------------------------------------------------------- mit


def _mit_scores(values: np.ndarray, truth: np.ndarray, names: tuple[str, ...], *, mesh: Any,
                positives: Any, scored: np.ndarray | None, weighting: Weighting = "area",
                areas: np.ndarray | None = None, participants: Any = None, **options: Any,
                ) -> dict[str, float]:
    """pcsal's scoring (:func:`metrics.score_metrics`), on the ``scored`` vertices only when
    a mask is given (their areas taken on the whole mesh)."""
    if positives is None:  # no fixation metric is asked (Protocol.score checks): none is read
        positives = np.array([0])
    if scored is None or scored.all():
        return score_metrics(values, truth, positives, mesh, names, weighting=weighting,
                             areas=areas, participants=participants, **options)
    if "emd" in names:
        raise ValueError("protocol mit: emd is not defined on a subset of the vertices")
    if weighting == "area" and any(name in DISTRIBUTION_METRICS for name in names):
        areas = (vertex_weights(mesh, weighting) if areas is None else np.asarray(areas))[scored]
    kept = _restricted_indices(positives, scored)
    if not len(kept):
        raise ValueError("protocol mit: no fixated vertex among the scored ones")
    selections = None if participants is None else [
        _restricted_indices(p, scored) for p in participants]
    return score_metrics(values[scored], truth[scored], kept, None, names,
                         weighting=weighting, areas=areas, participants=selections, **options)


# ----------------------------------------------------------------------------- meshmamba

MESHMAMBA_EPS = np.float32(2.2204e-16)


def _meshmamba_scores(values: np.ndarray, truth: np.ndarray, names: tuple[str, ...], *,
                      scored: np.ndarray | None, **_: Any) -> dict[str, float]:
    """Mesh Mamba's CC, SIM and KLD per face, in float32 (see the module docstring)."""
    if scored is not None:
        raise ValueError("protocol meshmamba: scores every face; a vertex mask does not apply")
    p, g = values.astype(np.float32), truth.astype(np.float32)
    with np.errstate(divide="ignore", invalid="ignore"):
        compute = {"cc": lambda: _pearson(p, g), "sim": lambda: _minmax_sim(p, g),
                   "kld": lambda: _meshmamba_kld(p, g)}
        return {name: float(compute[name]()) for name in names}


def _pearson(x: np.ndarray, y: np.ndarray) -> np.floating:
    """Pearson's r without ε, in the arrays' number type (NaN for a constant map)."""
    dx, dy = x - x.mean(), y - y.mean()
    return (dx * dy).sum() / np.sqrt((dx * dx).sum() * (dy * dy).sum())


def _minmax_sim(p: np.ndarray, g: np.ndarray) -> np.floating:
    p = (p - p.min()) / (p.max() - p.min())
    g = (g - g.min()) / (g.max() - g.min())
    return np.minimum(p / p.sum(), g / g.sum()).sum()


def _meshmamba_kld(p: np.ndarray, g: np.ndarray) -> np.floating:
    p, g = p / p.sum(), g / g.sum()
    return (g * np.log(MESHMAMBA_EPS + g / (p + MESHMAMBA_EPS))).sum()


# ----------------------------------------------------------------------------- 3dva


def smoothed_maps(values: np.ndarray, mesh: Any,
                  iterations: Sequence[int] = SMOOTHING_ITERATIONS) -> list[np.ndarray]:
    """``values`` after each number of iterations of ``f <- D^-1 (A + I) f`` over the mesh.

    Parameters
    ----------
    values : (V,) float array
    mesh : (vertices, faces) tuple or object with ``.vertices``/``.faces``
        Its vertex adjacency ``A`` (1-ring, 0/1); ``D`` the row sums of ``A + I``.
    iterations : sequence of int, increasing

    Returns
    -------
    list of (V,) float64 arrays, one per entry of ``iterations``.

    Raises
    ------
    ValueError
        A mesh without faces, or another vertex count than ``values``.
    """
    vertices, faces = as_surface(mesh)
    if faces is None:
        raise ValueError("protocol 3dva: smoothing needs the mesh's faces (its vertex adjacency)")
    if len(vertices) != len(values):
        raise ValueError(f"protocol 3dva: mesh has {len(vertices)} vertices, the maps "
                         f"{len(values)} values")
    adjacency = vertex_adjacency(faces, len(vertices))
    degree = np.asarray(adjacency.sum(axis=1)).ravel() + 1.0
    current, done, out = np.asarray(values, dtype=np.float64), 0, []
    for target in iterations:
        for _ in range(target - done):
            current = (adjacency @ current + current) / degree
        done = target
        out.append(current)
    return out


def _minmax(values: np.ndarray) -> np.ndarray:
    span = values.max() - values.min()
    return (values - values.min()) / span if span > 0 else np.zeros_like(values)


def top_share_positives(truth: np.ndarray, share: float = POSITIVE_SHARE) -> np.ndarray:
    """3DVA's positives: ``truth >= `` its ``k``-th largest value, ``k = round(share n)``
    (half away from zero; ties included). (n,) bool."""
    k = max(1, int(np.floor(share * len(truth) + 0.5)))
    return truth >= np.sort(truth)[-k]


def threshold_auc(prediction: np.ndarray, positives: np.ndarray,
                  thresholds: np.ndarray = AUC_THRESHOLDS) -> float:
    """The trapezoid area under the (FPR, TPR) points of ``prediction > t`` over ``thresholds``,
    without the (1, 1) point (3DVA's AUC; ``prediction`` min–max scaled)."""
    above = prediction[None, :] > thresholds[:, None]
    tpr = (above & positives).sum(axis=1) / positives.sum()
    fpr = (above & ~positives).sum(axis=1) / max(1, (~positives).sum())
    fpr, tpr = fpr[::-1], tpr[::-1]  # rising thresholds lower both: read them backwards
    return float(np.sum(np.diff(fpr) * (tpr[1:] + tpr[:-1]) / 2))


def _3dva_scores(values: np.ndarray, truth: np.ndarray, names: tuple[str, ...], *, mesh: Any,
                 scored: np.ndarray | None, **_: Any) -> dict[str, float]:
    """The best over :data:`SMOOTHING_ITERATIONS` of LCC and AUC on the visible vertices."""
    if mesh is None:
        raise ValueError("protocol 3dva: needs the mesh (the smoothing's vertex adjacency)")
    visible = np.ones(len(values), dtype=bool) if scored is None else scored
    target = _minmax(truth[visible])
    positives = top_share_positives(target)
    per_smoothing: dict[str, list[float]] = {name: [] for name in names}
    for smoothed in smoothed_maps(values, mesh):
        prediction = _minmax(smoothed[visible])
        if "lcc" in names:
            constant = np.ptp(prediction) == 0 or np.ptp(target) == 0
            per_smoothing["lcc"].append(np.nan if constant else float(_pearson(prediction, target)))
        if "auc" in names:
            per_smoothing["auc"].append(threshold_auc(prediction, positives))
    return {name: float(np.nanmax(found)) if not np.isnan(found).all() else float("nan")
            for name, found in per_smoothing.items()}


# ----------------------------------------------------------------------------- pysaliency


def pysaliency_density(values: np.ndarray) -> np.ndarray:
    """``convert_saliency_map_to_density(values, minimum_value=0)``: minus the minimum only
    when it is negative, divided by the sum (uniform when the sum is 0)."""
    shifted = values - values.min() if values.min() < 0 else values
    total = shifted.sum()
    return shifted / total if total else np.full(len(values), 1.0 / len(values))


def _pysaliency_scores(values: np.ndarray, truth: np.ndarray, names: tuple[str, ...], *,
                       scored: np.ndarray | None, **_: Any) -> dict[str, float]:
    if scored is not None:
        values, truth = values[scored], truth[scored]

    def cc() -> float:
        if np.ptp(values) == 0:
            return 0.0 if np.ptp(truth) else float("nan")
        return float(np.corrcoef(values, truth)[0, 1])

    def sim() -> float:
        return float(np.minimum(pysaliency_density(values), pysaliency_density(truth)).sum())

    def kld() -> float:
        p, q = pysaliency_density(values), pysaliency_density(truth)
        return float((q * np.log(EPSILON + q / (p + EPSILON))).sum())

    compute = {"cc": cc, "sim": sim, "kld": kld}
    return {name: compute[name]() for name in names}


# ----------------------------------------------------------------------------- registry

PROTOCOLS: dict[str, Protocol] = {
    protocol.name: protocol for protocol in (
        Protocol(
            name="mit", paper="pcsal's default: Tasse et al. 2016's AUC/NSS/LCC and the "
            "MIT/Tübingen metrics on the surface",
            source="metrics.score_metrics (docs/PROTOCOL.md §3; Bylinskii et al. 2019)",
            domain="vertices", weights="area-weighted (or uniform with --weighting uniform)",
            normalisation="histogram matching for AUC/NSS/LCC; masses a_i s_i / Σ a_j s_j",
            eps=EPSILON, dtype="float64", averaging="mean over models",
            metrics=METRIC_NAMES, default_metrics=("auc", "nss", "lcc"),
            fixation_metrics=FIXATION_METRICS, scorer=_mit_scores),
        Protocol(
            name="meshmamba", paper="Mesh Mamba (Zhang et al., CVPR 2025)",
            source="Mesh Mamba's public evaluation code",
            domain="faces", weights="unweighted, in the OBJ's face order",
            normalisation="CC: none; SIM: min–max, then / sum; KLD: / sum",
            eps=float(MESHMAMBA_EPS), dtype="float32",
            averaging="plain mean over the test meshes (NSS printed as 0, never computed)",
            metrics=("cc", "sim", "kld"), default_metrics=("cc", "sim", "kld"),
            scorer=_meshmamba_scores),
        Protocol(
            name="3dva", paper="3DVA (Lavoué et al., Eurographics 2018), as the MIMO-GAN "
            "evaluation re-implements it",
            source="MIMO-GAN's public evaluation ('as the paper suggests')",
            domain="vertices", weights="unweighted, visible vertices of each view only",
            normalisation="min–max on the visible vertices; best of 0/10/40/120 smoothing "
            "iterations of the prediction",
            eps=None, dtype="float64", averaging="mean over object × view models",
            metrics=("lcc", "auc"), default_metrics=("lcc", "auc"), scorer=_3dva_scores),
        Protocol(
            name="pysaliency", paper="pysaliency (Kümmerer), on the vertex values",
            source="pysaliency.metrics: CC, SIM, MIT_KLDiv",
            domain="vertices", weights="unweighted",
            normalisation="density s / Σ s, minus the minimum only when it is negative",
            eps=EPSILON, dtype="float64", averaging="mean over models",
            metrics=("cc", "sim", "kld"), default_metrics=("cc", "sim", "kld"),
            scorer=_pysaliency_scores),
    )
}
PROTOCOL_NAMES: tuple[str, ...] = tuple(PROTOCOLS)


def get_protocol(name: str | Protocol | None) -> Protocol:
    """The protocol named ``name`` (None: :data:`DEFAULT_PROTOCOL`; a Protocol: itself).

    Raises
    ------
    ValueError
        An unknown name (the message lists the known ones).
    """
    if isinstance(name, Protocol):
        return name
    key = DEFAULT_PROTOCOL if name is None else str(name)
    if key not in PROTOCOLS:
        raise ValueError(f"protocol: unknown {key!r} (choose from {', '.join(PROTOCOL_NAMES)})")
    return PROTOCOLS[key]


__all__ = [
    "AUC_THRESHOLDS",
    "DEFAULT_PROTOCOL",
    "PROTOCOLS",
    "PROTOCOL_NAMES",
    "SMOOTHING_ITERATIONS",
    "Protocol",
    "get_protocol",
    "pysaliency_density",
    "smoothed_maps",
    "threshold_auc",
    "top_share_positives",
]
