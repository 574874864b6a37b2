"""Name -> method class, for the command line and the benchmark runner."""

from __future__ import annotations

from typing import Any

from saliency.base import SaliencyMethod
from saliency.learned import LearnedSaliency
from saliency.peers import (
    ClusterSaliency,
    CovarianceSaliency,
    LeeSaliency,
    LeifmanSaliency,
    LiuSaliency,
    PcaSaliency,
    RandomSaliency,
    ShtromSaliency,
    SpectralSaliency,
    TaoSaliency,
    UniformSaliency,
    WuSaliency,
)
from saliency.scs import SparseCodingSaliency

METHODS: dict[str, type[SaliencyMethod]] = {
    cls.name: cls
    for cls in (
        SparseCodingSaliency,
        RandomSaliency,
        ClusterSaliency,
        PcaSaliency,
        ShtromSaliency,
        SpectralSaliency,
        LeeSaliency,
        CovarianceSaliency,
        UniformSaliency,
        TaoSaliency,
        LiuSaliency,
        WuSaliency,
        LeifmanSaliency,
        LearnedSaliency,
    )
}


def available_methods() -> list[str]:
    """Registered method names, sorted."""
    return sorted(METHODS)


def make_method(name: str, **params: Any) -> SaliencyMethod:
    """Instantiate a registered method.

    Raises
    ------
    ValueError
        Unknown method name or parameter (the message lists the valid ones),
        or a parameter value outside the method's ``_parameter_constraints``.
    """
    try:
        cls = METHODS[name]
    except KeyError:
        raise ValueError(
            f"unknown method {name!r}; available: {', '.join(available_methods())}"
        ) from None
    cls.check_params(params)
    return cls(**params)
