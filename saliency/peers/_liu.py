"""Liu et al. 2016: mesh saliency by a double absorbing Markov chain in feature space.

Liu et al., *Mesh saliency detection via double absorbing Markov chain in
feature space*, The Visual Computer (2016). No public code, and no text of the paper was
found here (the search tool's stored pages hold none of it): this is built
from the abstract's outline as docs/PROTOCOL.md §5 and the seed's review recall it,
on Tao et al. 2015's patches and descriptors, and every step is a
[choice] unless marked (outline; see also ``docs/SEED_METHODS.md``):

1. **Patches with Zernike descriptors** (outline): Tao's over-segmentation
   and patch descriptors (:func:`saliency.peers._zernike_patches.patch_descriptors`).
   The seed says the mesh is first "partitioned into segments using Neuts
   algorithms and then oversegmented into patches using Zernike
   coefficients"; [choice] the segment level is left out (the patches are
   Tao's geodesic Voronoi cells): nothing in the outline says how segments
   enter the chains.
2. **Background patches by feature variance** (outline). [choice] The
   ``background`` fraction of patches whose vertices' descriptors vary
   least about the patch mean (the trace of their covariance): smooth,
   uniform regions; plus the least varying patch of any graph component
   without one, so that every chain is absorbed. [choice] Variances (and the
   first chain's times in step 4) equal to a relative ``1e-9`` rank by patch
   order (:func:`saliency.peers._zernike_patches.tie_rounded`), so that the
   copies of a symmetric part are not told apart by round-off.
3. **Absorbed time** (outline): the expected number of steps before a
   random walk from each transient patch is absorbed, ``t = (I − Q)⁻¹ 1``
   (``Q`` the transient-to-transient transitions). [choice] The walk is on
   Tao's descriptor graph (:func:`saliency.geometry.feature_affinity_graph`,
   ``neighbours`` nearest, "in feature space"), transitions ``D⁻¹W``;
   ``s₁ = t`` min–max normalised, 0 on the background.
4. **Refinement by a second chain** (outline) whose absorbing patches are
   the most salient of the first: [choice] the ``foreground`` fraction of
   highest ``s₁``; a patch absorbed quickly by them is salient,
   ``s₂ = 1 − t₂`` min–max normalised, 1 on the absorbing patches; the
   patch saliency is ``½(s₁ + s₂)``.
5. **Spread to the vertices** as Tao et al. do (Laplacian smoothing,
   :func:`saliency.geometry.spread_patch_values`), min–max to [0, 1].

No step is random. On a bare point cloud the surface graph is the 8-NN
graph, as for Tao (:mod:`saliency.peers._tao`).
"""

from __future__ import annotations

from numbers import Real
from typing import ClassVar

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import spsolve

from saliency.base import minmax
from saliency.geometry import ShapeGeometry
from saliency.params import Interval, ParameterConstraints
from saliency.peers._zernike_patches import (
    PATCH_CONSTRAINTS,
    PatchGraphMethod,
    first_patches,
    tie_rounded,
)


def absorbed_time(affinity: sparse.spmatrix, absorbing: np.ndarray) -> np.ndarray:
    """Expected steps to absorption of a random walk on ``affinity`` from every node.

    Parameters
    ----------
    affinity : (P, P) sparse symmetric non-negative matrix, transitions ``D⁻¹W``
    absorbing : (P,) bool array; every graph component must hold one

    Returns
    -------
    (P,) float64 array: 0 on the absorbing nodes, ``(I − Q)⁻¹ 1`` on the others.
    """
    affinity = sparse.csr_matrix(affinity, dtype=np.float64)
    absorbing = np.asarray(absorbing, dtype=bool)
    if not absorbing.any():
        raise ValueError("absorbing: at least one absorbing node is needed")
    degree = np.asarray(affinity.sum(axis=1)).ravel()
    transitions = sparse.diags(1.0 / np.maximum(degree, 1e-300)) @ affinity
    transient = np.flatnonzero(~absorbing)
    times = np.zeros(len(absorbing))
    if len(transient):
        q = transitions[transient][:, transient]
        system = (sparse.identity(len(transient)) - q).tocsc()
        times[transient] = np.atleast_1d(spsolve(system, np.ones(len(transient))))
    return times


class LiuSaliency(PatchGraphMethod):
    """Liu et al. 2016 double absorbing Markov chain saliency; see the module docstring.

    Parameters
    ----------
    n_patches : int
        Patches of the over-segmentation (at most one per 10 points).
    radius : float
        Zernike neighbourhood radius, as a fraction of the bounding radius R.
    background : float
        Fraction of the patches absorbing the first chain, in (0, 1).
    foreground : float
        Fraction of the patches absorbing the second chain, in (0, 1).
    neighbours : int
        Nearest patches joined in the descriptor graph.
    """

    name = "liu"
    _parameter_constraints: ClassVar[ParameterConstraints] = {
        "n_patches": PATCH_CONSTRAINTS["n_patches"],
        "radius": PATCH_CONSTRAINTS["radius"],
        "background": PATCH_CONSTRAINTS["background"],
        "foreground": [Interval(Real, 0, 1, closed="neither")],
        "neighbours": PATCH_CONSTRAINTS["neighbours"],
    }

    def __init__(self, n_patches: int = 300, radius: float = 0.05, background: float = 0.2,
                 foreground: float = 0.1, neighbours: int = 10):
        self.n_patches = n_patches
        self.radius = radius
        self.background = background
        self.foreground = foreground
        self.neighbours = neighbours

    def _patch_saliency(self, shape: ShapeGeometry, labels: np.ndarray,
                        vertex_descriptors: np.ndarray, descriptors: np.ndarray,
                        affinity: sparse.csr_matrix) -> np.ndarray:
        n_patches = len(descriptors)
        spread = np.sum((vertex_descriptors - descriptors[labels]) ** 2, axis=1)
        variance = np.bincount(labels, weights=spread, minlength=n_patches) / np.bincount(
            labels, minlength=n_patches)
        # copies of a patch (symmetric parts) rank by patch order, not by round-off
        background = first_patches(affinity, np.argsort(tie_rounded(variance), kind="stable"),
                                   self.background)
        first = minmax(absorbed_time(affinity, background))
        salient = first_patches(affinity, np.argsort(-tie_rounded(first), kind="stable"),
                                self.foreground)
        second = 1.0 - minmax(absorbed_time(affinity, salient))
        second[salient] = 1.0
        return 0.5 * (first + second)
