"""SCS, the paper's method (Leal et al., DYNA 2019; docs/PROTOCOL.md §1), one module per step.

* ``_features``: per-channel scaling and the global-rarity term ``d`` (step 2);
* ``_adaptive_radius``: the optional density-and-curvature radius rule (step 1);
* ``_surrounding``: tangent-plane rays and the surrounding neighbourhoods (step 3);
* ``_sparse_coding``: batched exact LARS-lasso and its reference backends (step 4);
* ``_estimator``: codelengths, fusion and accumulation, and the estimator (steps 5–6).
"""

from saliency.scs._estimator import (
    ACCUMULATIONS,
    ATOM_NORMS,
    FUSIONS,
    RADIUS_RULES,
    SCALES,
    SparseCodingSaliency,
    fuse_codelengths,
)
from saliency.scs._features import FEATURE_SCALINGS
from saliency.scs._sparse_coding import RESIDUALS, SOLVERS

__all__ = [
    "ACCUMULATIONS",
    "ATOM_NORMS",
    "FEATURE_SCALINGS",
    "FUSIONS",
    "RADIUS_RULES",
    "RESIDUALS",
    "SCALES",
    "SOLVERS",
    "SparseCodingSaliency",
    "fuse_codelengths",
]
