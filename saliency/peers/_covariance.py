"""PW: Guo et al. 2018, point-wise saliency from covariance descriptors.

Guo, Wang & Xue, *Point-wise saliency detection on 3D point clouds via
covariance descriptors*, The Visual Computer, 2018. No topology is used.
The paper's text was not available here; this follows the description in
docs/PROTOCOL.md §5 and marks every guess [choice]:

1. **Neighbourhoods**: the ``k = 16`` nearest neighbours of each point (plus
   the point itself).
2. **Per-point features** ``f = (n_1, n_2, n_3, κ)``: the PCA normal of the
   neighbourhood, oriented consistently (outward on closed surfaces,
   :func:`saliency.geometry.orient_normals`), and the surface variation
   ``κ = λ₀ / (λ₀ + λ₁ + λ₂)`` (Pauly et al.) as the curvature [choice:
   dimensionless, so the descriptor does not depend on the model's scale].
   **[choice]** The normal's components are taken along the shape's own
   principal axes (:func:`saliency.geometry.principal_frame`, signs settled
   by the third moment), not the coordinate axes: the Cholesky factor of
   step 4 is not equivariant (that of ``Q C Qᵀ`` is not ``Q L``), so with the
   file's axes the map of a rotated real mesh correlated with the
   original's at r 0.60 (min over 6 SHREC meshes x 3 rotations). In the
   principal frame, over 20 dev meshes x 5 random rotations: min r 1.000000
   (6 digits), median 1.000000. That needs the k-nearest lists' ties broken
   by index (:func:`saliency.geometry.tie_ordered_nearest`, **[choice]** of
   the shared geometry): with the k-d tree's order of tied neighbours the
   four-legs mesh 398 (1,480 vertices, 21 exact ties at the 16th neighbour)
   was at r 0.903 (0.997+ on the 19 others): round-off picked another 16th
   neighbour at 7-16 points, their PCA normals changed, and through the
   spanning forest of :func:`saliency.geometry.orient_normals` up to 34
   normals flipped (the neighbourhoods alone, signs kept: r 0.999). The
   principal frame's signs did not move, though on 398 the third axis's sum
   of cubes is only 2e-7 of the sum of their absolute values: a mesh more
   nearly mirror-symmetric could leave that sign to round-off. (The
   symmetric square root ``C^{1/2}``, equivariant in any frame, was
   measured too: 0.81 on 398, and dev AUC / NSS / LCC 0.568 / 0.619 /
   0.080 against 0.583 / 0.908 / 0.108 with the Cholesky factor, before
   the ties were broken by index; Hong et al.'s Cholesky is kept. With
   them broken by index: 0.583 / 0.909 / 0.108 over the 190 landmark dev
   meshes, 104 of which moved.)
3. **Covariance descriptor** of point ``i``: the covariance ``C_i`` (4 x 4) of
   the features of its neighbourhood.
4. **Sigma set** (Hong et al. 2009), which maps the SPD matrix to a
   Euclidean vector: with ``C_i + δI = L Lᵀ`` (Cholesky, ``δ`` a tiny ridge),
   ``s_i = (μ_i, α√d L_1, …, α√d L_d, -α√d L_1, …, -α√d L_d)``, ``μ_i`` the
   mean feature, ``d = 4``, ``α = 1``: 36 numbers.
5. **Distinctness** (Margolin et al. 2013's PCA-based pattern
   distinctness): the L1 norm of ``s_i - mean(s)`` in the coordinates of
   the principal axes of all the sigma sets [choice: all components].
   Min–max normalised.
"""

from __future__ import annotations

from numbers import Integral, Real
from typing import ClassVar

import numpy as np

from saliency.base import SaliencyMethod, minmax
from saliency.geometry import (
    ShapeGeometry,
    neighbourhood_covariances,
    one_blas_thread,
    principal_frame,
)
from saliency.params import Interval, ParameterConstraints


def sigma_set(means: np.ndarray, covariances: np.ndarray, alpha: float = 1.0) -> np.ndarray:
    """Hong et al.'s sigma-set vectors of covariance matrices.

    Parameters
    ----------
    means : (M, D) float array
    covariances : (M, D, D) float array, symmetric positive semi-definite
    alpha : float
        Spread of the sigma points.

    Returns
    -------
    (M, D + 2 D²) float64 array: ``μ``, then the columns of ``α√D L``, then
    their negatives, with ``L`` the Cholesky factor of ``C + δI``
    (``δ = 1e-9 · (1 + trace(C))``).
    """
    d = means.shape[1]
    ridge = 1e-9 * (1.0 + np.trace(covariances, axis1=1, axis2=2))
    factor = np.linalg.cholesky(covariances + ridge[:, None, None] * np.eye(d))
    columns = alpha * np.sqrt(d) * np.swapaxes(factor, 1, 2).reshape(len(means), d * d)
    return np.concatenate([means, columns, -columns], axis=1)


PROJECTION_ROWS = 65536
"""Rows projected together in :func:`pca_distinctness` (bounds its temporaries)."""


def pca_distinctness(vectors: np.ndarray) -> np.ndarray:
    """L1 norm of each row in the principal-axis coordinates of all rows (Margolin et al. 2013).

    Parameters
    ----------
    vectors : (M, K) float array

    Returns
    -------
    (M,) float64 array, in the units of ``vectors``.
    """
    centred = vectors - vectors.mean(axis=0)
    out = np.empty(len(vectors))
    # products of K = 36 columns are too small for BLAS threads to pay (on a busy machine
    # OpenBLAS's threads made them 100x slower)
    with one_blas_thread():
        # the principal axes from the (K, K) scatter matrix: no (M, K) SVD workspace
        axes = np.linalg.eigh(centred.T @ centred)[1].T
        # rows in blocks: the coordinates of all rows at once would be another (M, K) array
        for start in range(0, len(vectors), PROJECTION_ROWS):
            coordinates = centred[start:start + PROJECTION_ROWS] @ axes.T
            out[start:start + PROJECTION_ROWS] = np.abs(coordinates, out=coordinates).sum(axis=1)
    return out


class CovarianceSaliency(SaliencyMethod):
    """Guo et al. 2018 point-wise covariance-descriptor saliency (PW); see the module docstring.

    Parameters
    ----------
    k : int
        Nearest neighbours per point (16).
    alpha : float
        Sigma-set spread (1).
    """

    name = "pw"
    min_points = 17
    _parameter_constraints: ClassVar[ParameterConstraints] = {
        "k": [Interval(Integral, 3, None, closed="left")],
        "alpha": [Interval(Real, 0, None, closed="neither")],
    }

    def __init__(self, k: int = 16, alpha: float = 1.0):
        self.k = k
        self.alpha = alpha

    def _compute(self, shape: ShapeGeometry) -> np.ndarray:
        if self.k >= shape.n_points:
            raise ValueError(
                f"k: {self.k} neighbours need more than {self.k} points, got {shape.n_points}"
            )
        k = int(self.k)
        eigenvalues = shape.pca(k)[1]
        total = eigenvalues.sum(axis=1)
        variation = np.divide(
            eigenvalues[:, 0], total, out=np.zeros(shape.n_points), where=total > 0
        )
        normals = shape.normals(k) @ principal_frame(shape.points)[1].T  # components along the axes
        features = np.column_stack([normals, np.clip(variation, 0.0, None)])
        # one pass over the neighbourhoods, O(N D²) memory (1e6 points: ~0.2 GB)
        means, covariances = neighbourhood_covariances(features, shape.knn(k))
        return minmax(pca_distinctness(sigma_set(means, covariances, self.alpha)))
