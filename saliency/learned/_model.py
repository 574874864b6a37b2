"""A fitted per-point model and its file: plain arrays and JSON, never a pickle.

**Why not a pickle (or skops).** Loading a pickle runs whatever code the
file names, so a model file shared with a run would be a way to run code.
scikit-learn's two estimators used here reduce to a few arrays, so the file
holds only those, and loading it (``numpy.load(allow_pickle=False)`` and
``json.loads``) cannot run anything; scikit-learn is not even needed to
predict, and a file outlives scikit-learn's private layouts.

* ``hgb``: :class:`~sklearn.ensemble.HistGradientBoostingClassifier`
  (target ``positives``) or ``...Regressor`` (target ``map``), fixed
  settings (:data:`HGB_SETTINGS`, no search). Each tree is stored as its
  node arrays (feature, threshold, missing-go-left, children, leaf flag,
  value). A row reaches the leaf scikit-learn's predictor reaches (numeric
  splits ``x <= threshold`` go left, NaN follows ``missing_go_to_left``),
  found without walking the trees: QuickScorer (Lucchese et al., SIGIR
  2015). The leaves of a tree are numbered left to right; a split that a
  row fails (goes right) rules out the leaves of its left subtree, a bit
  mask; the leaf reached is the lowest leaf no failed split rules out. Per
  feature the splits of all trees are sorted by threshold, so a row visits
  only the splits it fails (and stops at the first it passes), with no
  unpredictable branch. The leaf values are summed in tree order, as a walk
  sums them: the same sums bit for bit (at most 64 leaves a tree).
* ``linear``: standardised features and :class:`~sklearn.linear_model.LogisticRegression`
  (``positives``) or :class:`~sklearn.linear_model.Ridge` (``map``):
  mean, scale, coefficients, intercept.

The output is a probability (``positives``: the logistic of the raw
score) or the regressed map clipped to [0, 1] (``map``).

A file is an ``.npz`` whose ``header`` entry is JSON: the format, the pcsal
version, the estimator, the target, the feature set and its column names,
and what it was trained on (dataset, checksum, model ids and the content
hashes of their shapes: what the runner checks for leakage). Errors
(corrupt file, other format, other pcsal version, other feature set) are
``ValueError`` naming the file and both sides.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import zipfile
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numba
import numpy as np

from saliency.geometry import over_row_blocks

FORMAT = "pcsal-learned/1"
ESTIMATORS = ("hgb", "linear")
TARGETS = ("map", "positives")
HGB_SETTINGS = {"max_iter": 200, "learning_rate": 0.1, "max_leaf_nodes": 31,
                "min_samples_leaf": 200, "l2_regularization": 1.0, "early_stopping": False}
"""Fixed HistGradientBoosting settings (chosen before any score was seen; no search)."""
LINEAR_C = 1.0
"""Inverse regularisation of the logistic regression (Ridge: ``alpha = 1 / LINEAR_C``)."""
SIGNIFICANT_DIGITS = 9
"""Features are rounded to this many significant digits before a fit and a prediction, so
that round-off (a permuted or rescaled input: 1e-14) does not flip a split whose threshold
is a training value."""


def pcsal_version() -> str:
    """The installed pcsal version (``"unknown"`` outside an install)."""
    try:
        return version("pcsal")
    except PackageNotFoundError:
        return "unknown"


def file_sha256(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def rounded(matrix: np.ndarray) -> np.ndarray:
    """``matrix`` rounded to :data:`SIGNIFICANT_DIGITS` significant digits (0 stays 0)."""
    matrix = np.asarray(matrix, dtype=np.float64)
    with np.errstate(divide="ignore"):
        exponent = np.floor(np.log10(np.abs(matrix)))
    exponent[~np.isfinite(exponent)] = 0.0
    scale = 10.0 ** (SIGNIFICANT_DIGITS - 1 - exponent)
    return np.round(matrix * scale) / scale


def _expit(values: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * values))


@dataclass
class LearnedModel:
    """A fitted model: its arrays and its header.

    Attributes
    ----------
    estimator : {"hgb", "linear"}
    target : {"map", "positives"}
    features : str
        Canonical feature-set text (:func:`saliency.learned.feature_set_text`).
    columns : list of str
        Feature column names, in matrix order.
    arrays : dict of str -> ndarray
        The estimator's arrays (see the module docstring).
    info : dict
        Training record (dataset, checksum, model ids, shape hashes, seed,
        sizes), copied into the header.
    """

    estimator: str
    target: str
    features: str
    columns: list[str]
    arrays: dict[str, np.ndarray]
    info: dict[str, Any] = field(default_factory=dict)
    pcsal: str = field(default_factory=pcsal_version)

    # ------------------------------------------------------------------ predict
    def predict(self, matrix: np.ndarray) -> np.ndarray:
        """(N,) float64 in [0, 1] from an (N, F) feature matrix with ``columns``.

        Raises
        ------
        ValueError
            A matrix with another number of columns.
        """
        matrix = np.asarray(matrix, dtype=np.float64)
        if matrix.ndim != 2 or matrix.shape[1] != len(self.columns):
            raise ValueError(f"features: expected (N, {len(self.columns)}) columns "
                             f"{self.columns}, got shape {matrix.shape}")
        matrix = rounded(matrix)
        raw = self._raw_hgb(matrix) if self.estimator == "hgb" else self._raw_linear(matrix)
        return _expit(raw) if self.target == "positives" else np.clip(raw, 0.0, 1.0)

    def _raw_linear(self, matrix: np.ndarray) -> np.ndarray:
        a = self.arrays
        return ((matrix - a["mean"]) / a["scale"]) @ a["coef"] + float(a["intercept"])

    def _raw_hgb(self, matrix: np.ndarray) -> np.ndarray:
        matrix = np.ascontiguousarray(matrix)
        splits = split_tables(self.arrays, matrix.shape[1])
        # each row finds its leaves on its own: blocks of rows in threads, the same sums
        sums = over_row_blocks(len(matrix), lambda start, stop: _leaf_sums(
            matrix[start:stop], *splits))
        return np.concatenate(sums) + float(self.arrays["baseline"])

    # ------------------------------------------------------------ importances
    def importances(self) -> dict[str, float]:
        """Column -> share of the total split gain (hgb) or of ``|coef|`` (linear), sums to 1."""
        a = self.arrays
        if self.estimator == "hgb":
            split = ~a["leaf"]
            totals = np.bincount(a["feature"][split], weights=a["gain"][split],
                                 minlength=len(self.columns))
        else:
            totals = np.abs(a["coef"])
        totals = totals / totals.sum() if totals.sum() > 0 else totals
        return {name: float(value) for name, value in zip(self.columns, totals, strict=True)}

    # -------------------------------------------------------------- the file
    def header(self) -> dict[str, Any]:
        return {"format": FORMAT, "pcsal": self.pcsal, "estimator": self.estimator,
                "target": self.target, "features": self.features, "columns": self.columns,
                "training": self.info}

    def to_bytes(self) -> bytes:
        buffer = io.BytesIO()
        header = np.array(json.dumps(self.header(), sort_keys=True))
        np.savez_compressed(buffer, header=header, **self.arrays)
        return buffer.getvalue()


def read_model(path: str | os.PathLike) -> LearnedModel:
    """Read a model file written by :func:`saliency.learned.write_model`.

    Raises
    ------
    ValueError
        Not a readable model file (corrupt, truncated, another format), or
        one written by another pcsal version (naming both versions).
    FileNotFoundError
        No such file.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"learned model {path}: no such file (fit one with pcsal fit)")
    try:
        with np.load(path, allow_pickle=False) as stored:
            header = json.loads(str(stored["header"]))
            arrays = {key: stored[key] for key in stored.files if key != "header"}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile,
            json.JSONDecodeError) as exc:
        raise ValueError(f"learned model {path}: not a readable model file "
                         f"({type(exc).__name__}: {exc})") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        found = header.get("format") if isinstance(header, dict) else type(header).__name__
        raise ValueError(f"learned model {path}: format {found!r}, expected {FORMAT!r}")
    installed = pcsal_version()
    if header.get("pcsal") != installed:
        raise ValueError(f"learned model {path}: written by pcsal {header.get('pcsal')}, but "
                         f"this is pcsal {installed}; fit it again with this version")
    needed = {"hgb": ("tree_offsets", "feature", "threshold", "missing_left", "left", "right",
                      "leaf", "value", "gain", "baseline"),
              "linear": ("mean", "scale", "coef", "intercept")}.get(header.get("estimator"))
    if needed is None or header.get("target") not in TARGETS or any(
            key not in arrays for key in needed):
        raise ValueError(f"learned model {path}: incomplete (estimator "
                         f"{header.get('estimator')!r}, target {header.get('target')!r}, "
                         f"arrays {sorted(arrays)})")
    return LearnedModel(header["estimator"], header["target"], header["features"],
                        list(header["columns"]), arrays, header.get("training", {}),
                        header["pcsal"])


def write_model(model: LearnedModel, path: str | os.PathLike) -> Path:
    """Write ``model`` atomically; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.{os.getpid()}.partial")
    try:
        partial.write_bytes(model.to_bytes())
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)
    return path


# ---------------------------------------------------------------------- fitting


def fit_model(matrix: np.ndarray, target: np.ndarray, *, estimator: str, target_kind: str,
              features: str, columns: list[str], weights: np.ndarray | None = None,
              seed: int = 0, info: dict[str, Any] | None = None) -> LearnedModel:
    """Fit one estimator on rows of features and their targets.

    Parameters
    ----------
    matrix : (M, F) float array
        Feature rows (of every training shape, stacked).
    target : (M,) float array
        The ground-truth map value (``target_kind="map"``, in [0, 1]) or 0/1
        (``"positives"``).
    estimator : {"hgb", "linear"}
    weights : (M,) float array, optional
        Row weights (the benchmark layer gives every shape the same total).
    seed : int
        The estimator's ``random_state``: fitting is deterministic under it.

    Raises
    ------
    ValueError
        An unknown estimator or target, mismatched shapes, or a ``positives``
        target with one class only.
    """
    if estimator not in ESTIMATORS:
        raise ValueError(f"estimator: expected one of {', '.join(ESTIMATORS)}, got {estimator!r}")
    if target_kind not in TARGETS:
        raise ValueError(f"target: expected one of {', '.join(TARGETS)}, got {target_kind!r}")
    matrix = rounded(matrix)
    target = np.asarray(target, dtype=np.float64)
    if matrix.ndim != 2 or matrix.shape != (len(target), len(columns)):
        raise ValueError(f"fit: {matrix.shape} features for {len(target)} targets and "
                         f"{len(columns)} columns")
    classify = target_kind == "positives"
    if classify and len(np.unique(target)) < 2:
        raise ValueError("target positives: the training rows hold one class only")
    fit = _fit_hgb if estimator == "hgb" else _fit_linear
    arrays = fit(matrix, target, weights, classify, seed)
    return LearnedModel(estimator, target_kind, features, list(columns), arrays,
                        {**(info or {}), "rows": len(target), "seed": seed})


def _fit_hgb(matrix, target, weights, classify, seed) -> dict[str, np.ndarray]:
    from sklearn.ensemble import HistGradientBoostingClassifier, HistGradientBoostingRegressor

    cls = HistGradientBoostingClassifier if classify else HistGradientBoostingRegressor
    fitted = cls(**HGB_SETTINGS, random_state=seed).fit(matrix, target, sample_weight=weights)
    trees = [predictor.nodes for iteration in fitted._predictors for predictor in iteration]
    if any(nodes["is_categorical"].any() for nodes in trees):
        raise ValueError("hgb: categorical splits cannot be stored")
    sizes = np.array([len(nodes) for nodes in trees], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    nodes = np.concatenate(trees)
    shift = np.repeat(offsets[:-1], sizes)
    return {
        "tree_offsets": offsets,
        "feature": nodes["feature_idx"].astype(np.int64),
        "threshold": nodes["num_threshold"].astype(np.float64),
        "missing_left": nodes["missing_go_to_left"].astype(bool),
        "left": nodes["left"].astype(np.int64) + shift,
        "right": nodes["right"].astype(np.int64) + shift,
        "leaf": nodes["is_leaf"].astype(bool),
        "value": nodes["value"].astype(np.float64),
        "gain": np.nan_to_num(nodes["gain"].astype(np.float64)),
        "baseline": np.asarray(float(np.ravel(fitted._baseline_prediction)[0])),
    }


def _fit_linear(matrix, target, weights, classify, seed) -> dict[str, np.ndarray]:
    from sklearn.linear_model import LogisticRegression, Ridge

    mean = matrix.mean(axis=0)
    scale = matrix.std(axis=0)
    scale[scale == 0] = 1.0
    scaled = (matrix - mean) / scale
    if classify:
        fitted = LogisticRegression(C=LINEAR_C, max_iter=1000, random_state=seed)
    else:
        fitted = Ridge(alpha=1.0 / LINEAR_C, random_state=seed)
    fitted.fit(scaled, target, sample_weight=weights)
    return {"mean": mean, "scale": scale, "coef": np.ravel(fitted.coef_).astype(np.float64),
            "intercept": np.asarray(float(np.ravel(fitted.intercept_)[0]))}


# ------------------------------------------------------------------ prediction

MAX_LEAVES = 64
"""Leaves a tree may have: its leaf masks are 64-bit words (:data:`HGB_SETTINGS` gives 31)."""
_DE_BRUIJN = 0x03F79D71B4CB0A89
"""A de Bruijn sequence: ``(w & -w) * _DE_BRUIJN >> 58`` is distinct for every one-bit ``w``."""
_LOWEST_BIT = np.zeros(64, dtype=np.int64)
_LOWEST_BIT[[((1 << bit) * _DE_BRUIJN % 2**64) >> 58 for bit in range(64)]] = np.arange(64)
"""Index of the lowest set bit of ``w``, looked up at ``(w & -w) * _DE_BRUIJN >> 58``."""


def split_tables(arrays: dict[str, np.ndarray], n_features: int) -> tuple:
    """The stored trees as QuickScorer's tables (see the module docstring).

    Returns
    -------
    tuple
        ``(starts, thresholds, trees, masks, nan_right, leaf_values, leaf_starts,
        lowest_bit)``: the splits sorted by feature then threshold (feature
        ``f``'s are ``starts[f]:starts[f + 1]``), each with its threshold,
        tree, mask of the leaves left when it fails, and whether NaN fails
        it; every tree's leaf values left to right, tree ``t``'s from
        ``leaf_starts[t]``; :data:`_LOWEST_BIT`.

    Raises
    ------
    ValueError
        A tree with more than :data:`MAX_LEAVES` leaves, or a split on a
        column the matrix does not have.
    """
    leaf = arrays["leaf"].astype(np.bool_)
    left, right = arrays["left"].astype(np.int64), arrays["right"].astype(np.int64)
    roots = arrays["tree_offsets"][:-1].astype(np.int64)
    tree, rank, masks = _leaf_ranks_and_masks(roots, leaf, left, right)
    if rank.max(initial=0) >= MAX_LEAVES:
        raise ValueError(f"hgb: a tree has {rank.max() + 1} leaves, more than the "
                         f"{MAX_LEAVES} prediction handles")
    split = np.flatnonzero(~leaf)
    feature, threshold = arrays["feature"][split], arrays["threshold"][split]
    if feature.max(initial=0) >= n_features:
        raise ValueError(f"hgb: a split on column {feature.max()} of {n_features}")
    split = split[np.lexsort((threshold, feature))]
    starts = np.searchsorted(arrays["feature"][split], np.arange(n_features + 1))
    leaves = np.flatnonzero(leaf)
    leaves = leaves[np.lexsort((rank[leaves], tree[leaves]))]
    leaf_starts = np.searchsorted(tree[leaves], np.arange(len(roots)))
    return (starts.astype(np.int64), arrays["threshold"][split].astype(np.float64), tree[split],
            masks[split], ~arrays["missing_left"][split].astype(np.bool_),
            arrays["value"][leaves].astype(np.float64), leaf_starts.astype(np.int64),
            _LOWEST_BIT)


@numba.njit(cache=True)
def _leaf_ranks_and_masks(roots, leaf, left, right):  # pragma: no cover - compiled
    """Per node: its tree; per leaf its rank left to right in its tree; per split the mask
    of its tree's leaves that are not in its left subtree. Loops over nodes (thousands)."""
    n = leaf.shape[0]
    tree = np.zeros(n, np.int64)
    rank = np.full(n, -1, np.int64)
    first = np.zeros(n, np.int64)  # lowest and highest leaf rank below each node
    last = np.zeros(n, np.int64)
    masks = np.zeros(n, np.uint64)
    stack = np.empty(n + 1, np.int64)
    visited = np.empty(n, np.int64)  # pre-order, left before right: leaves in rank order
    for t in range(roots.shape[0]):
        top, count, leaves = 0, 0, 0
        stack[0] = roots[t]
        while top >= 0:
            node = stack[top]
            top -= 1
            tree[node] = t
            visited[count] = node
            count += 1
            if leaf[node]:
                rank[node] = leaves
                leaves += 1
            else:
                stack[top + 1] = right[node]
                stack[top + 2] = left[node]
                top += 2
        for k in range(count - 1, -1, -1):  # children before their parent
            node = visited[k]
            if leaf[node]:
                first[node] = rank[node]
                last[node] = rank[node]
            else:
                first[node] = first[left[node]]
                last[node] = last[right[node]]
        for k in range(count):
            node = visited[k]
            if not leaf[node]:
                ruled_out = np.uint64(0)
                for bit in range(first[left[node]], min(last[left[node]] + 1, 64)):
                    ruled_out |= np.uint64(1) << np.uint64(bit)
                masks[node] = ~ruled_out
    return tree, rank, masks


@numba.njit(cache=True, nogil=True)
def _leaf_sums(matrix, starts, thresholds, trees, masks, nan_right, leaf_values, leaf_starts,
               lowest_bit):  # pragma: no cover - compiled
    """Each row's sum of its leaves' values, in tree order (QuickScorer, the module docstring):
    a split fails when ``x > threshold``, or when ``x`` is NaN and NaN goes right."""
    n_trees = leaf_starts.shape[0]
    out = np.zeros(matrix.shape[0])
    alive = np.empty(n_trees, np.uint64)
    everything = ~np.uint64(0)
    de_bruijn = np.uint64(_DE_BRUIJN)
    for i in range(matrix.shape[0]):
        alive[:] = everything
        for f in range(matrix.shape[1]):
            x = matrix[i, f]
            if np.isnan(x):
                for k in range(starts[f], starts[f + 1]):
                    if nan_right[k]:
                        alive[trees[k]] &= masks[k]
            else:
                for k in range(starts[f], starts[f + 1]):
                    if x <= thresholds[k]:
                        break  # sorted: every later split of this feature is passed too
                    alive[trees[k]] &= masks[k]
        total = 0.0
        for t in range(n_trees):
            word = alive[t]
            lowest = word & (~word + np.uint64(1))
            total += leaf_values[leaf_starts[t] + lowest_bit[(lowest * de_bruijn) >> np.uint64(58)]]
        out[i] = total
    return out
