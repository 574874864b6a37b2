"""Lee, Varshney & Jacobs 2005, *Mesh saliency* (SIGGRAPH): centre–surround of mean curvature.

1. Mean curvature ``H`` per vertex, from the mesh (cotangent Laplacian of
   the coordinates, :func:`saliency.geometry.mean_curvature`; Lee et
   al. use Taubin's estimator [choice]).
2. Gaussian-weighted averages ``G(H, σ)`` over Euclidean balls of radius
   ``2σ`` (their eq. 1), and the centre–surround map
   ``S_σ = |G(H, σ) - G(H, 2σ)|`` for ``σ ∈ {2, 3, 4, 5, 6} ε``,
   ``ε = 0.3 %`` of the bounding-box diagonal. Lee et al.'s box is the
   axis-aligned one (``frame="axes"``, the default), so the scales, and the
   map, change a little when the shape is turned: over 20 SHREC dev meshes
   (the smallest of each class) x 5 random rotations the map of the turned
   mesh correlates with the original's at min r 0.956, median 0.998.
   ``frame="principal"`` takes the box along the shape's principal axes
   (:func:`saliency.geometry.principal_coordinates`), a rotation-invariant
   reading that is not Lee et al.'s.
3. Non-linear suppression (Itti et al. 1998): each ``S_σ`` is min–max
   normalised to [0, 1], then multiplied by ``(M - m̄)²`` with ``M = 1`` its
   global maximum and ``m̄`` the mean of its other local maxima (vertices
   not below any 1-ring neighbour). Maps with one strong peak are promoted,
   maps with many comparable peaks suppressed.
4. Sum over the scales, min–max normalised.

The scales are absolute (0.6 %–3.6 % of the diagonal): on a mesh so coarse
that a ball of radius ``4σ`` holds no other vertex, the averages equal the
curvature itself and the map is 0 everywhere — Lee et al.'s definition has
nothing to say at that resolution.
"""

from __future__ import annotations

from collections.abc import Sequence
from numbers import Real
from typing import ClassVar

import numpy as np
from scipy import sparse

from saliency.base import SaliencyMethod, minmax
from saliency.geometry import (
    FRAMES,
    ShapeGeometry,
    gaussian_weighted_averages,
    principal_coordinates,
)
from saliency.params import Boolean, Interval, ListOf, Options, ParameterConstraints


def local_maxima(values: np.ndarray, adjacency: sparse.csr_matrix) -> np.ndarray:
    """(N,) bool: vertices whose value is not below any of their neighbours'.

    Parameters
    ----------
    values : (N,) float array
    adjacency : (N, N) scipy.sparse.csr_matrix, 1-ring neighbours (no diagonal)
    """
    adjacency = adjacency.tocsr()
    neighbour_values = values[adjacency.indices]
    has_neighbours = np.diff(adjacency.indptr) > 0
    neighbour_max = np.full(len(values), -np.inf)
    starts = adjacency.indptr[:-1][has_neighbours]
    neighbour_max[has_neighbours] = np.maximum.reduceat(neighbour_values, starts)
    return values >= neighbour_max


def itti_suppression(values: np.ndarray, adjacency: sparse.csr_matrix) -> np.ndarray:
    """Itti et al.'s normalisation operator on a per-vertex map.

    Min–max normalise to [0, 1]; multiply by ``(1 - m̄)²`` where ``m̄`` is the
    mean of the local maxima other than the global one (``m̄ = 0`` when there
    is no other local maximum).

    Returns
    -------
    (N,) float64 array in [0, 1]
    """
    normalised = minmax(values)
    peaks = normalised[local_maxima(normalised, adjacency)]
    others = peaks[peaks < 1.0]
    mean_other = others.mean() if len(others) else 0.0
    return normalised * (1.0 - mean_other) ** 2


class LeeSaliency(SaliencyMethod):
    """Lee et al. 2005 mesh saliency; see the module docstring.

    Parameters
    ----------
    epsilon : float
        Base scale as a fraction of the bounding-box diagonal (0.003).
    scales : sequence of float
        The ``σ`` in multiples of ``epsilon`` (2, 3, 4, 5, 6).
    suppression : bool
        Apply Itti's non-linear suppression to each scale before summing
        (Lee et al. do); ``False`` sums the min–max normalised maps.
    frame : {"axes", "principal"}
        Axes of the bounding box whose diagonal sets ``ε``: the coordinate
        axes (Lee et al.; min r 0.956 under rotation, see the module
        docstring) or the shape's principal axes (rotation invariant).
    """

    name = "lee"
    needs_faces = True
    _parameter_constraints: ClassVar[ParameterConstraints] = {
        "epsilon": [Interval(Real, 0, None, closed="neither")],
        "scales": [ListOf(Interval(Real, 0, None, closed="neither"))],
        "suppression": [Boolean()],
        "frame": [Options(FRAMES)],
    }

    def __init__(
        self,
        epsilon: float = 0.003,
        scales: Sequence[float] = (2, 3, 4, 5, 6),
        suppression: bool = True,
        frame: str = "axes",
    ):
        self.epsilon = epsilon
        self.scales = scales
        self.suppression = suppression
        self.frame = frame

    def _compute(self, shape: ShapeGeometry) -> np.ndarray:
        scales = np.asarray(self.scales, dtype=np.float64)
        points = shape.points
        boxed = principal_coordinates(points) if self.frame == "principal" else points
        diagonal = float(np.linalg.norm(boxed.max(axis=0) - boxed.min(axis=0)))
        sigmas = scales * self.epsilon * diagonal
        curvature = shape.mean_curvature()
        adjacency = shape.vertex_adjacency()
        # G(H, σ) at every σ and 2σ at once (the default scales share 4ε and 6ε), from one
        # neighbour scan at the widest support
        wanted = np.unique(np.concatenate([sigmas, 2 * sigmas]))
        averages = gaussian_weighted_averages(points, curvature, wanted)
        column = {float(sigma): i for i, sigma in enumerate(wanted)}
        total = np.zeros(len(points))
        for sigma in sigmas:
            difference = np.abs(averages[:, column[float(sigma)]]
                                - averages[:, column[float(2 * sigma)]])
            if self.suppression:
                total += itti_suppression(difference, adjacency)
            else:
                total += minmax(difference)
        return minmax(total)
