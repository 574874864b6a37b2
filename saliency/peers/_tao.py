"""Tao et al. 2015: mesh saliency by ranking unsalient patches in a descriptor space.

Tao, Cao, Li, Liu & Liu, *Mesh saliency via ranking unsalient patches in a
descriptor space*, Computers & Graphics 46 (SMI 2014), 264–274. No public
code. The text reachable here is the paper's abstract and front matter; it
fixes the pipeline (steps 1–6 below, "from the text"), not the parameters
or the segmentation, and every such detail is a [choice] (see also
``docs/SEED_METHODS.md``):

1. **Over-segmentation** into patches (text). [choice] ``n_patches``
   geodesic Voronoi cells of farthest-point seeds on the surface graph
   (:func:`saliency.geometry.over_segment`), not the paper's segmentation:
   the steps below need a partition into connected patches of similar
   size, which this gives deterministically.
2. **Patch descriptors** "based on Zernike coefficients" (text). [choice]
   Each vertex's Zernike height-map descriptor (Maximo et al. 2011, the
   descriptor Wu et al. 2013 use; :func:`saliency.geometry.zernike_descriptors`)
   over a ball of ``radius`` · R (R the bounding radius), order 6 (16
   magnitudes) on a 16 x 16 raster; a patch's descriptor is the mean over
   its vertices.
3. **Local distinctness** of each patch "by a centre–surround operator"
   (text). [choice] The Gaussian-weighted mean descriptor distance to the
   other patches, ``D_p = Σ_q w_pq ‖d_p − d_q‖ / Σ_q w_pq`` with
   ``w_pq = exp(−‖c_p − c_q‖² / 2σ²)`` over patch centroids ``c``,
   ``σ = surround · sqrt(A / (π P))`` (``A`` the surface area, ``P`` the
   patch count: ``surround`` typical patch radii; scale-free).
4. **Background queries**: "the most unsalient background patches, i.e.
   background patches with the smallest local distinctness" (text).
   [choice] The fraction ``background`` of patches of smallest ``D``, plus
   the least distinct patch of any graph component (step 5) without one.
   The patch descriptors are rounded to a relative ``1e-9``
   (:func:`saliency.peers._zernike_patches.patch_descriptors`), so that the
   copies of a symmetric part tie exactly and the choices among them do
   not turn with the shape.
5. **Manifold ranking** (Zhou et al. 2004) "in the descriptor space of the
   patches" (text): ``f = (Dg − αW)⁻¹ y``, ``y`` the indicator of the
   queries, and saliency ``1 − f`` with ``f`` min–max normalised
   (relevance to the background is unsalient). [choice] The diagonal of
   ``(Dg − αW)⁻¹`` is set to 0, as Yang et al. 2013 do (no self-votes);
   ``W`` the Gaussian affinities of the
   ``neighbours``-nearest graph of the patch descriptors
   (:func:`saliency.geometry.feature_affinity_graph`), ``Dg`` its degrees,
   ``α = 0.99`` (Yang et al. 2013's value for the same ranking).
6. **Laplacian smoothing** spreads the patch saliency to the vertices
   (text). [choice] Explicit uniform-weight smoothing on the surface graph
   over about two patch radii (:func:`saliency.geometry.spread_patch_values`),
   then min–max to [0, 1].

No step is random. On a bare point cloud the surface graph is each
point's 8 nearest others (symmetrised) in place of the mesh edges
[choice: the point-cloud variant, so the robustness suite's resampled
clouds and range scans can be scored]; everything else is unchanged.
"""

from __future__ import annotations

from numbers import Real
from typing import ClassVar

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import splu
from scipy.spatial.distance import cdist

from saliency.base import minmax
from saliency.geometry import ShapeGeometry, patch_means
from saliency.params import Interval, ParameterConstraints
from saliency.peers._zernike_patches import PATCH_CONSTRAINTS, PatchGraphMethod, first_patches


def manifold_ranking(affinity: sparse.spmatrix, queries: np.ndarray, alpha: float = 0.99
                     ) -> np.ndarray:
    """Zhou et al.'s ranking scores of every node with respect to the queries, without self-votes.

    ``f = A y`` with ``A = (D − αW)⁻¹`` and ``y`` the indicator of the
    queries, the diagonal of ``A`` set to 0 (as Yang et al. 2013 do for the
    same ranking: a query's own unit vote would otherwise swamp how
    relevant the other queries find it).

    Parameters
    ----------
    affinity : (P, P) sparse symmetric matrix ``W``, non-negative, no diagonal
    queries : (P,) bool array
    alpha : float in (0, 1)

    Returns
    -------
    (P,) float64 array, non-negative; 0 on a component without queries.
    """
    if not 0 < alpha < 1:
        raise ValueError(f"alpha: expected a number in (0, 1), got {alpha!r}")
    affinity = sparse.csr_matrix(affinity, dtype=np.float64)
    queries = np.flatnonzero(np.asarray(queries, dtype=bool))
    degree = np.asarray(affinity.sum(axis=1)).ravel()
    # an isolated node keeps degree 1 so the system stays regular
    system = sparse.diags(np.where(degree > 0, degree, 1.0)) - alpha * affinity
    n = affinity.shape[0]
    if len(queries) == 0:
        return np.zeros(n)
    columns = splu(system.tocsc()).solve(np.eye(n)[:, queries])  # A's query columns, (P, Q)
    scores = columns.sum(axis=1)
    scores[queries] -= columns[queries, np.arange(len(queries))]
    return scores


def patch_distinctness(descriptors: np.ndarray, centroids: np.ndarray, sigma: float
                       ) -> np.ndarray:
    """Centre–surround distinctness ``D_p`` of every patch (step 3 of the module docstring).

    Parameters
    ----------
    descriptors : (P, K) float array
    centroids : (P, 3) float array, point units
    sigma : float, the surround's Gaussian width, point units

    Returns
    -------
    (P,) float64 array, descriptor units.
    """
    distance = cdist(descriptors, descriptors)
    spatial = cdist(centroids, centroids, "sqeuclidean")
    weights = np.exp(-spatial / (2.0 * sigma**2))
    np.fill_diagonal(weights, 0.0)
    total = weights.sum(axis=1)
    return (weights * distance).sum(axis=1) / np.maximum(total, 1e-300)


class TaoSaliency(PatchGraphMethod):
    """Tao et al. 2015 patch ranking saliency; see the module docstring.

    Parameters
    ----------
    n_patches : int
        Patches of the over-segmentation (at most one per 10 points).
    radius : float
        Zernike neighbourhood radius, as a fraction of the bounding radius R.
    surround : float
        Width of the centre–surround Gaussian, in typical patch radii.
    background : float
        Fraction of the patches taken as background queries, in (0, 1).
    neighbours : int
        Nearest patches joined in the descriptor graph.
    alpha : float
        Manifold-ranking weight, in (0, 1).
    """

    name = "tao"
    _parameter_constraints: ClassVar[ParameterConstraints] = {
        "n_patches": PATCH_CONSTRAINTS["n_patches"],
        "radius": PATCH_CONSTRAINTS["radius"],
        "surround": [Interval(Real, 0, None, closed="neither")],
        "background": PATCH_CONSTRAINTS["background"],
        "neighbours": PATCH_CONSTRAINTS["neighbours"],
        "alpha": [Interval(Real, 0, 1, closed="neither")],
    }

    def __init__(self, n_patches: int = 300, radius: float = 0.05, surround: float = 2.0,
                 background: float = 0.2, neighbours: int = 10, alpha: float = 0.99):
        self.n_patches = n_patches
        self.radius = radius
        self.surround = surround
        self.background = background
        self.neighbours = neighbours
        self.alpha = alpha

    def _patch_saliency(self, shape: ShapeGeometry, labels: np.ndarray,
                        vertex_descriptors: np.ndarray, descriptors: np.ndarray,
                        affinity: sparse.csr_matrix) -> np.ndarray:
        n_patches = len(descriptors)
        centroids = patch_means(labels, shape.points)
        sigma = self.surround * np.sqrt(shape.surface_area() / (np.pi * n_patches))
        distinctness = patch_distinctness(descriptors, centroids, sigma)
        queries = first_patches(affinity, np.argsort(distinctness, kind="stable"),
                                self.background)
        relevance = manifold_ranking(affinity, queries, float(self.alpha))
        return 1.0 - minmax(relevance)
