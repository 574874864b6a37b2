"""What Tao et al. 2015 and Liu et al. 2016 share: Zernike-described patches, their parameters,
the pipeline from patches to a per-vertex map."""

from __future__ import annotations

from numbers import Integral, Real

import numpy as np
from scipy import sparse

from saliency.base import SaliencyMethod, minmax
from saliency.geometry import (
    ShapeGeometry,
    components_with,
    feature_affinity_graph,
    patch_means,
    spread_patch_values,
)
from saliency.params import Interval, ParameterConstraints

PATCH_CONSTRAINTS: ParameterConstraints = {
    "n_patches": [Interval(Integral, 2, None, closed="left")],
    "radius": [Interval(Real, 0, None, closed="neither")],
    "background": [Interval(Real, 0, 1, closed="neither")],
    "neighbours": [Interval(Integral, 1, None, closed="left")],
}
"""The parameters Tao and Liu share: patch count, Zernike radius (fraction of R), background
fraction, descriptor-graph neighbours."""

TIE_RESOLUTION = 1e-9
"""Resolution of the patch descriptors, relative to their largest magnitude (see
:func:`patch_descriptors`)."""


def patch_descriptors(shape: ShapeGeometry, n_patches: int, radius: float
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The over-segmentation and each patch's mean Zernike descriptor (Tao's steps 1–2).

    Parameters
    ----------
    shape : ShapeGeometry
    n_patches : int, capped at one patch per 10 points
    radius : float, Zernike radius as a fraction of the bounding radius

    Returns
    -------
    labels : (N,) int64 patch labels
    vertex_descriptors : (N, 16) float64, every vertex's Zernike descriptor
    descriptors : (P, 16) float64 patch descriptors, the means of their vertices',
        rounded to multiples of :data:`TIE_RESOLUTION` times their largest magnitude

    Notes
    -----
    **[choice]** The rounding makes patches that are copies of each other (the
    repeated parts of a symmetric CAD model) tie exactly: their descriptors
    otherwise differ by round-off, which a rotation of the shape changes, and
    every discrete step after this one (the descriptor graph's nearest
    patches, the least distinct or least varying patches) then chose among
    the copies by round-off. Without it the maps of rotated SHREC meshes
    correlated with the original's at r 0.85 (Tao, 20 dev meshes x 5
    rotations; the symmetric bearing and mechanical part); with it, 1.000.
    It moves a descriptor by at most ``5e-10`` of the largest.
    """
    labels = shape.patches(min(int(n_patches), max(1, shape.n_points // 10)))
    vertex_descriptors = shape.zernike_descriptors(radius * shape.bounding_radius())
    return labels, vertex_descriptors, tie_rounded(patch_means(labels, vertex_descriptors))


def tie_rounded(values: np.ndarray) -> np.ndarray:
    """``values`` rounded to multiples of ``TIE_RESOLUTION · max |values|`` (unchanged if all 0).

    Parameters
    ----------
    values : float array, any shape

    Returns
    -------
    float64 array of the same shape; values equal to that resolution become equal.
    """
    values = np.asarray(values, dtype=np.float64)
    step = TIE_RESOLUTION * float(np.abs(values).max(initial=0.0))
    return np.round(values / step) * step if step > 0 else values.copy()


def first_patches(affinity: sparse.spmatrix, order: np.ndarray, fraction: float) -> np.ndarray:
    """The first ``max(1, round(fraction · P))`` patches of ``order``, plus one in every
    graph component that holds none (:func:`saliency.geometry.components_with`).

    Parameters
    ----------
    affinity : (P, P) sparse matrix, the descriptor graph
    order : (P,) int array, a permutation of the patches, most suitable first
    fraction : float in (0, 1)

    Returns
    -------
    (P,) bool array, the chosen patches (Tao's queries, Liu's absorbing nodes).
    """
    marked = np.zeros(len(order), dtype=bool)
    marked[order[:max(1, round(fraction * len(order)))]] = True
    return components_with(affinity, marked, order)


class PatchGraphMethod(SaliencyMethod):
    """Tao's and Liu's pipeline around their patch-level scores (not a registered method).

    :meth:`_compute` over-segments the shape, describes every patch by its mean
    Zernike descriptor (:func:`patch_descriptors`), joins each patch to its
    ``neighbours`` nearest in descriptor space, asks :meth:`_patch_saliency` for
    one score per patch and spreads those to the vertices by Laplacian smoothing
    on the surface graph (:func:`saliency.geometry.spread_patch_values`), min–max
    to [0, 1]. A shape with fewer than two patches gets zeros. Subclasses set
    ``n_patches``, ``radius`` and ``neighbours`` in ``__init__``.
    """

    cloud_variant = True
    min_points = 20
    n_patches: int
    radius: float
    neighbours: int

    def _compute(self, shape: ShapeGeometry) -> np.ndarray:
        labels, vertex_descriptors, descriptors = patch_descriptors(
            shape, self.n_patches, self.radius)
        if len(descriptors) < 2:
            return np.zeros(shape.n_points)
        affinity = feature_affinity_graph(descriptors, int(self.neighbours))
        patch_saliency = self._patch_saliency(
            shape, labels, vertex_descriptors, descriptors, affinity)
        return minmax(spread_patch_values(patch_saliency, labels, shape.surface_adjacency()))

    def _patch_saliency(self, shape: ShapeGeometry, labels: np.ndarray,
                        vertex_descriptors: np.ndarray, descriptors: np.ndarray,
                        affinity: sparse.csr_matrix) -> np.ndarray:
        """(P,) float64 saliency of every patch, from the inputs :meth:`_compute` built.

        Parameters
        ----------
        shape : ShapeGeometry
        labels : (N,) int64 patch labels
        vertex_descriptors : (N, 16) float64 Zernike descriptors of the vertices
        descriptors : (P, 16) float64 patch descriptors, P >= 2
        affinity : (P, P) sparse descriptor graph
        """
        raise NotImplementedError
