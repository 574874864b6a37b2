"""Method specs: the strings that name what a run evaluates.

Syntax (one spec)::

    NAME                      a registered method with its defaults       scs
    NAME:KEY=VALUE[,KEY=VALUE] the same with parameters                   scs:lam=0.5,fusion=sum
    file:LABEL=DIR            precomputed vertex maps DIR/<model id>.val  file:CS=maps/cs
    hs                        the human baseline (1 vs all participants)  hs
    gold                      the gold standard (all others predict 1)    gold
    published:NAME            a map the dataset ships for an algorithm    published:Lee_0
                              (3dva: <Algo>_<level>, the release's own)

A list of specs (``--methods``) is comma-separated; a ``KEY=VALUE`` item
without a ``:`` continues the parameter list of the spec before it, so
``scs,scs:lam=0.5,fusion=sum,rs`` is three specs. Values are read by the
method's own parameter constraints (:func:`saliency.params.parse_params`, the
one parser of ``--param``, ``--methods`` and ``sweep`` grids):
``lee:suppression=false`` is ``False``, ``scs:atom_norm=none`` the string
``"none"``, ``ss:n_eigen=none`` ``None``, ``lee:scales=[2,3]`` a list (commas
inside brackets do not split specs); text no constraint reads is an error.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from saliency import METHODS, available_methods, make_method
from saliency.params import format_value, split_items

HUMAN = "hs"
GOLD = "gold"
HUMAN_BASELINES = (HUMAN, GOLD)
"""The specs of kind ``human``: HS (one participant predicts the others) and the gold
standard (the others predict the one left out, the upper bound;
:func:`metrics.human_one_vs_all`'s ``predictor``)."""
FILE_PREFIX = "file:"
PUBLISHED_PREFIX = "published:"


@dataclass(frozen=True)
class MethodSpec:
    """One thing a run evaluates.

    Attributes
    ----------
    kind : {"method", "file", "human", "published"}
        A registered saliency method, a folder of precomputed maps, HS, or a
        map the dataset ships (``dataset.published_map(id, name)``).
    name : str
        Registry name (``"scs"``), the file label (``"CS"``) or ``"hs"``.
    params : dict
        Parameters given in the spec (method kind only); defaults are not
        listed here, see :meth:`resolved_params`.
    directory : Path or None
        Folder of ``<id>.val`` files (file kind only).
    shown_as : str or None
        The label to show instead of the spec's own: a cross-validation fold's
        fit of a learned recipe is shown as the recipe
        (:mod:`benchmarks.runs.cross_validation`), its ``params`` say which fit.
    """

    kind: str
    name: str
    params: dict[str, Any] = field(default_factory=dict)
    directory: Path | None = None
    shown_as: str | None = None

    @property
    def label(self) -> str:
        """Canonical spec string, the ``method`` column of result tables."""
        if self.shown_as is not None:
            return self.shown_as
        if self.kind == "file":
            return self.name
        if self.kind == "published":
            return f"{PUBLISHED_PREFIX}{self.name}"
        if not self.params:
            return self.name
        items = ",".join(f"{k}={format_value(v)}" for k, v in sorted(self.params.items()))
        return f"{self.name}:{items}"

    def resolved_params(self, seed: int | None = None) -> dict[str, Any]:
        """All parameters, defaults included (what the cache key and tables record).

        Parameters
        ----------
        seed : int, optional
            The run's seed; given to a method's ``seed`` parameter when the
            spec does not set it.
        """
        if self.kind == "file":
            return {"dir": str(self.directory)}
        if self.kind == "human":
            return {} if seed is None else {"seed": seed}
        if self.kind == "published":
            return {"published": self.name}
        method = make_method(self.name, **self.params)
        params = method.get_params()
        if seed is not None and "seed" in params and "seed" not in self.params:
            params["seed"] = seed
        return params

    def params_json(self, seed: int | None = None) -> str:
        return json.dumps(self.resolved_params(seed), sort_keys=True, default=str)


def _parse_params(spec: str, items: list[str]) -> dict[str, str]:
    """``["lam=0.5", "fusion=sum"]`` -> ``{"lam": "0.5", "fusion": "sum"}`` (texts)."""
    params: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key or not value.strip():
            raise ValueError(f"method spec {spec!r}: expected KEY=VALUE, got {item!r}")
        if key in params:
            raise ValueError(f"method spec {spec!r}: parameter {key!r} given twice")
        params[key] = value.strip()
    return params


def parse_spec(spec: str) -> MethodSpec:
    """Parse one spec string (see the module docstring for the syntax).

    Raises
    ------
    ValueError
        Unknown method or parameter, malformed ``KEY=VALUE``, ``file:`` spec
        without a label or folder, or a folder that does not exist.
    """
    spec = spec.strip()
    if not spec:
        raise ValueError("method spec: empty string")
    if spec.startswith(FILE_PREFIX):
        label, sep, directory = spec[len(FILE_PREFIX) :].partition("=")
        if not sep or not label.strip() or not directory.strip():
            raise ValueError(f"method spec {spec!r}: expected file:LABEL=DIR")
        path = Path(directory.strip()).expanduser()
        if not path.is_dir():
            raise FileNotFoundError(f"method spec {spec!r}: {path} is not a folder")
        return MethodSpec("file", label.strip(), directory=path)
    if spec.startswith(PUBLISHED_PREFIX):
        published = spec[len(PUBLISHED_PREFIX):].strip()
        if not published:
            raise ValueError(f"method spec {spec!r}: expected published:NAME")
        return MethodSpec("published", published)
    name, _, rest = spec.partition(":")
    name = name.strip()
    params = _parse_params(spec, split_items(rest)) if rest else {}
    if name in HUMAN_BASELINES and name not in METHODS:
        if params:
            raise ValueError(f"method spec {spec!r}: {name} takes no parameters")
        return MethodSpec("human", name)
    if name not in METHODS:
        raise ValueError(
            f"method spec {spec!r}: unknown method {name!r}; available: "
            f"{', '.join([*available_methods(), *HUMAN_BASELINES])}, or file:LABEL=DIR"
        )
    try:
        params = METHODS[name].parse_params(params)
    except ValueError as exc:
        raise ValueError(f"method spec {spec!r}: {exc}") from None
    return MethodSpec("method", name, params)


def split_spec_list(text: str) -> list[str]:
    """Split a comma-separated spec list, keeping ``KEY=VALUE`` items with their spec."""
    specs: list[str] = []
    for item in (part.strip() for part in split_items(text)):
        if not item:
            continue
        continues_previous = "=" in item and ":" not in item.split("=", 1)[0]
        if continues_previous and specs and not specs[-1].startswith(FILE_PREFIX):
            separator = "," if ":" in specs[-1] else ":"
            specs[-1] = f"{specs[-1]}{separator}{item}"
        else:
            specs.append(item)
    return specs


def parse_spec_list(texts: str | list[str]) -> list[MethodSpec]:
    """Parse ``--methods`` values (one string or several) into unique specs.

    Raises
    ------
    ValueError
        An invalid spec, none at all, or two specs with the same label.
    """
    if isinstance(texts, str):
        texts = [texts]
    specs = [parse_spec(item) for text in texts for item in split_spec_list(text)]
    if not specs:
        raise ValueError("--methods: no method given")
    labels = [spec.label for spec in specs]
    duplicates = sorted({label for label in labels if labels.count(label) > 1})
    if duplicates:
        raise ValueError(f"--methods: {', '.join(duplicates)} given more than once")
    return specs


# ----------------------------------------------------------------------------- grids


def grid_values(text: str, what: str) -> list[str]:
    """``"0.1,0.5"`` -> ``["0.1", "0.5"]``; an empty list is an error naming ``what``."""
    items = [item.strip() for item in split_items(text) if item.strip()]
    if not items:
        raise ValueError(f"{what}: no value given")
    return items


def parse_grid(assignments: list[str]) -> dict[str, list[str]]:
    """``["lam=0.1,0.9", "atom_norm=none,l2"]`` -> ``{"lam": [...], "atom_norm": [...]}``.

    Raises
    ------
    ValueError
        An item without ``=``, no value, or the same name twice.
    """
    grid: dict[str, list[str]] = {}
    for assignment in assignments:
        name, equals, values = assignment.partition("=")
        name = name.strip()
        if not equals or not name:
            raise ValueError(f"--param: expected NAME=V1,V2,..., got {assignment!r}")
        if name in grid:
            raise ValueError(f"--param: {name!r} is given twice")
        grid[name] = grid_values(values, f"--param {name}")
    return grid


def grid_specs(method: str, grid: dict[str, list[str]], extra: str = "") -> list[MethodSpec]:
    """One spec per point of the cartesian product of ``grid``, e.g. ``scs:lam=0.5,fusion=sum``.

    Names and values are read and checked by :func:`parse_spec` (the
    method's parameter constraints: a typo is a ``ValueError`` naming it),
    ``extra`` (``k=v,...``) is fixed for every point.
    """
    specs = []
    for point in itertools.product(*grid.values()):
        params = ",".join(f"{name}={value}" for name, value in zip(grid, point, strict=True))
        specs.append(parse_spec(f"{method}:{params}" + (f",{extra}" if extra else "")))
    return specs


def lam_fusion_specs(method: str, lams: str, fusions: str, extra: str = "") -> list[MethodSpec]:
    """One spec per (λ, fusion) of the grid, e.g. ``scs:fusion=sum,lam=0.5``."""
    return grid_specs(method, {"lam": grid_values(lams, "--lam"),
                               "fusion": grid_values(fusions, "--fusion")}, extra)
