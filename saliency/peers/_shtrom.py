"""LS: point-set saliency by distinctness at two scales (Shtrom, Leifman & Tal, ICCV 2013).

After Goferman et al.'s context-aware image saliency, carried to FPFH:

* **Distinctness** of a point at one scale: with FPFH ``h`` scaled to total
  mass 1 (so that ``chi2`` is in [0, 2], as Goferman et al.'s colour
  distances are in [0, 1]) and
  ``d(p_i, p_j) = chi2(h_i, h_j) / (1 + alpha |p_i - p_j| / R)``,
  ``D(p_i) = 1 - exp(-mean of the L smallest d(p_i, p_j))`` over the
  reference points ``p_j != p_i`` (``L = similar_fraction`` of them).
  A point is distinct when even the points most similar to it differ from
  it, near ones counting more.
* **Two scales**: ``D_low`` from FPFH at ``r_low = 0.01 R`` on all points;
  ``D_high`` from FPFH at ``r_high = 0.1 R`` computed on a seeded random
  subsample (the paper also works on a reduced set at the coarse level) and
  carried back to every point by inverse-distance weighting of its 4
  nearest sample points.
* **Association**: the foci are the ``foci_fraction`` (20 %) most distinct
  points at the low scale; ``A(p_i) = D_low(f) exp(-|p_i - f|^2 / (2
  sigma^2))``, ``f`` the nearest focus, so that points near distinct regions
  are salient too.
* ``S = (D_low + D_high) / 2 + A / 2`` (docs/PROTOCOL.md §5), min-max normalised.

**[choice]** The reference set of each distinctness is a seeded random
sample of ``n_reference`` points, which keeps the cost linear in N (the
paper's own speed-ups are not specified precisely enough to copy);
``alpha = 3`` (Goferman et al.'s constant), ``sigma = 0.1 R``.

Rotation: min Pearson r 0.9991 between the map of a turned mesh and the
original's (20 SHREC dev meshes x 5 random rotations; mesh 324 is the least;
the bearing, mesh 342, 1.000000). It was 0.983 on the bearing: FPFH counted the
pairs across its thin walls, on a normal's line, which are exactly parallel on
the axis-aligned model (PCL rejects them) but not once turned; see
:data:`saliency.geometry._fpfh.PARALLEL_TOLERANCE` (and
:data:`~saliency.geometry._fpfh.HALF_TURN_TOLERANCE` for ``f1``, 0.9974 -> 0.9991
on mesh 324). The rest on the bearing came from nearest neighbours tied in exact
arithmetic (its regular rings), which round-off ordered; the k-nearest lists now
break such ties by index (:func:`saliency.geometry.tie_ordered_nearest`). The
association (foci: the 20 % most distinct points, 72 % of the bearing's low-scale
distinctness being exactly 0) amplifies whatever is left.
"""

from __future__ import annotations

from numbers import Integral, Real
from typing import ClassVar

import numpy as np
from scipy.spatial import cKDTree

from saliency.base import SaliencyMethod, minmax
from saliency.geometry import ShapeGeometry, interpolate_from_sample, kernel_threads
from saliency.params import Boolean, Interval, ParameterConstraints
from saliency.peers._distinctness import distinctness

HISTOGRAM_MASS = 300.0
"""Total of an FPFH (three sub-histograms of 100); descriptors are divided by it."""


class ShtromSaliency(SaliencyMethod):
    """Two-scale FPFH distinctness with association (LS).

    Parameters
    ----------
    radius_low, radius_high : float
        FPFH radii as fractions of ``R``: 0.01 and 0.1 (docs/PROTOCOL.md §5).
    n_reference : int
        Size of the seeded random reference set (and of the subsample the
        high scale is computed on), 1024.
    similar_fraction : float
        ``L`` as a fraction of the reference set, 0.1.
    alpha : float
        Spatial weight of the dissimilarity, 3.
    foci_fraction : float
        Share of most distinct points taken as foci, 0.2 (docs/PROTOCOL.md §5).
    sigma : float
        Width of the association fall-off, fraction of ``R``, 0.1.
    absolute_features : bool
        Absolute pair features in the FPFH (False: PCL's FPFH).
    seed : int
        Seed of the reference sample.
    """

    name = "ls"
    min_points = 32
    _parameter_constraints: ClassVar[ParameterConstraints] = {
        "radius_low": [Interval(Real, 0, None, closed="neither")],
        "radius_high": [Interval(Real, 0, None, closed="neither")],
        "n_reference": [Interval(Integral, 16, None, closed="left")],
        "similar_fraction": [Interval(Real, 0, 1, closed="right")],
        "alpha": [Interval(Real, 0, None, closed="left")],
        "foci_fraction": [Interval(Real, 0, 1, closed="right")],
        "sigma": [Interval(Real, 0, None, closed="neither")],
        "absolute_features": [Boolean()],
        "seed": [Interval(Integral, 0, None, closed="left")],
    }

    def __init__(
        self,
        radius_low: float = 0.01,
        radius_high: float = 0.1,
        n_reference: int = 1024,
        similar_fraction: float = 0.1,
        alpha: float = 3.0,
        foci_fraction: float = 0.2,
        sigma: float = 0.1,
        absolute_features: bool = False,
        seed: int = 0,
    ):
        self.radius_low = radius_low
        self.radius_high = radius_high
        self.n_reference = n_reference
        self.similar_fraction = similar_fraction
        self.alpha = alpha
        self.foci_fraction = foci_fraction
        self.sigma = sigma
        self.absolute_features = absolute_features
        self.seed = seed

    def _compute(self, shape: ShapeGeometry) -> np.ndarray:
        unit = shape.normalised()  # at R = 1, shared with PS
        x = unit.points
        n = len(x)
        rng = np.random.default_rng(self.seed)
        n_ref = min(int(self.n_reference), n)
        reference = np.sort(rng.choice(n, size=n_ref, replace=False))
        n_similar = max(1, round(self.similar_fraction * (n_ref - 1)))
        absolute = bool(self.absolute_features)

        # histograms of total mass 1, so that chi2 is in [0, 2] and 1 - exp(-d) does not saturate
        low = unit.point_set_fpfh(self.radius_low, absolute).descriptors / HISTOGRAM_MASS
        d_low = distinctness(x, low, reference, n_similar, self.alpha)

        sample = unit.subset(reference)
        high = sample.point_set_fpfh(self.radius_high, absolute).descriptors / HISTOGRAM_MASS
        d_sample = distinctness(sample.points, high, np.arange(n_ref), n_similar, self.alpha)
        d_high = interpolate_from_sample(sample, d_sample, x)

        association = self._association(x, d_low)
        return minmax(0.5 * (d_low + d_high) + 0.5 * association)

    def _association(self, x: np.ndarray, d_low: np.ndarray) -> np.ndarray:
        n_foci = max(1, round(self.foci_fraction * len(x)))
        cutoff = np.partition(d_low, len(x) - n_foci)[len(x) - n_foci]
        # ties at the cutoff all count (rounding must not pick among equals)
        foci = np.flatnonzero(d_low >= cutoff - 1e-9)
        gap, nearest = cKDTree(x[foci]).query(x, workers=kernel_threads())
        return d_low[foci][nearest] * np.exp(-(gap**2) / (2.0 * self.sigma**2))
