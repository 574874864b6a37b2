"""Saliency methods for point sets and meshes: the paper's SCS and the peer baselines.

The method names (``METHODS``, ``make_method``, ...) load on first use
(PEP 562), so that importing the geometry layer alone (``saliency.geometry``,
as :mod:`metrics` does for surface areas) imports no saliency method. The
numba kernels' cache folder is set first (:mod:`saliency._kernel_cache`).
"""

from __future__ import annotations

import importlib
from typing import Any

from saliency import _kernel_cache

_kernel_cache.configure()  # before any kernel is defined: numba picks its cache folder then

_EXPORTS = {
    "METHODS": "saliency.registry",
    "available_methods": "saliency.registry",
    "make_method": "saliency.registry",
    "SaliencyMethod": "saliency.base",
    "SparseCodingSaliency": "saliency.scs",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'saliency' has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
