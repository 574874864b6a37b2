"""Optional dependencies: which extra a run's options need, checked before any work starts.

A run that asks for something an extra provides (the ``emd`` metric, the
Dask backend, SCS's SPAMS solver) fails at argument time with the install
hint, not after every map is computed. ``parquet`` is asked by no option:
``results.parquet`` is written beside ``results.csv`` when pyarrow is
installed and skipped when not. (``fast-geodesic`` and ``fast-scans`` are
not reachable from a run's options: the runner uses exact geodesics, and
scans fall back to trimesh's own ray engine.)
"""

from __future__ import annotations

import importlib.util
from collections.abc import Iterable

from benchmarks.runs.specs import MethodSpec

EXTRAS: dict[str, tuple[str, ...]] = {
    "emd": ("ot",),
    "dask": ("dask", "distributed"),
    "parquet": ("pyarrow",),
    "spams": ("spams",),
}
"""pcsal extra -> the modules it installs (``pyproject.toml``'s optional dependencies)."""
METRIC_EXTRAS = {"emd": "emd"}
"""Metric name -> the extra it needs."""
PARAMETER_EXTRAS = {("solver", "spams"): "spams"}
"""A method parameter's (name, value) -> the extra it needs."""


class MissingDependencyError(ImportError):
    """An option needs an optional dependency that is not installed (the message says how)."""


def installed(module: str) -> bool:
    """Whether ``module`` (a top-level name) can be imported; it is not imported."""
    return importlib.util.find_spec(module) is not None


def require(extra: str, feature: str) -> None:
    """Raise :class:`MissingDependencyError` unless the modules of ``extra`` are installed.

    Parameters
    ----------
    extra : str
        A key of :data:`EXTRAS`.
    feature : str
        What needs it, the start of the message (``"metric emd"``).
    """
    missing = [module for module in EXTRAS[extra] if not installed(module)]
    if missing:
        raise MissingDependencyError(
            f"{feature} needs {', '.join(missing)}, which is not installed: "
            f"pip install 'pcsal[{extra}]'"
        )


def require_for_metrics(names: Iterable[str]) -> None:
    """Every extra the metrics ``names`` need."""
    for name in names:
        if name in METRIC_EXTRAS:
            require(METRIC_EXTRAS[name], f"metric {name}")


def require_for_backend(backend: str) -> None:
    """The extra of the execution backend (``"dask"``; joblib is a dependency)."""
    if backend == "dask":
        require("dask", "backend dask")


def require_for_params(params: dict[str, object], what: str) -> None:
    """Every extra that a method's parameters ask for (``solver="spams"``); ``what`` names it."""
    for (name, value), extra in PARAMETER_EXTRAS.items():
        if params.get(name) == value:
            require(extra, f"{what}: {name}={value}")


def require_for_specs(specs: Iterable[MethodSpec]) -> None:
    """Every extra that the method specs' parameters ask for."""
    for spec in specs:
        if spec.kind == "method":
            require_for_params(spec.resolved_params(), f"method {spec.label}")
