"""SS (called MS by Tasse et al.): Song et al. 2014, mesh saliency via spectral processing.

Song, Liu, Martin & Rosin, *Mesh saliency via spectral processing*, ACM TOG
33(1), 2014. The Laplacian spectrum of a mesh is smooth on a log scale;
frequencies that stand out of it (spectral irregularities) carry what is
salient. Steps, as implemented here:

1. **Simplification** [choice]. Song et al. simplify large meshes (with
   QSlim) before the eigen-decomposition. No quadric simplifier is a
   dependency here, so meshes with more than ``max_vertices`` vertices are
   simplified by uniform-grid vertex clustering
   (:func:`saliency.geometry.cluster_simplify`) to about that many.
   **[choice]** The clustering grid is laid along the mesh's own principal
   axes (:func:`saliency.geometry.principal_coordinates`, signs settled by
   the third moment), not the coordinate axes: QSlim does not depend on the
   pose, and a grid along the coordinate axes made the map of a rotated
   mesh correlate with the original's at r 0.54 on real SHREC meshes (min
   over 6 meshes x 3 rotations); along the principal axes the map turns
   with the mesh (min r over 20 dev meshes x 5 random rotations in
   :class:`SpectralSaliency`).
2. **Spectrum.** ``L φ = λ M φ`` with the cotangent Laplacian and its
   lumped mass (``laplacian="cotangent"``, docs/PROTOCOL.md §5) or, as in Song's
   eq. 1, the graph Laplacian with weights ``1 / |v_i - v_j|²``
   (``laplacian="inverse_distance"``, ``M = I``). The ``n_eigen = 200``
   lowest eigenpairs [choice] (``None``: all of them): a dense solver when
   more than a quarter of the spectrum is wanted, shift-invert Lanczos
   (``scipy.sparse.linalg.eigsh``, seeded start vector) otherwise. With the whole spectrum (in our
   trials on SHREC meshes) the largest irregularities sit at its top end,
   on modes localised on a few badly shaped triangles of the simplified
   mesh, and the map degenerates into a few spikes; the low end is what
   carries shape. The constant mode (λ = 0) has no log and is left out
   [choice].
3. **Spectral irregularity.** ``𝓛(f) = log|λ_f|``,
   ``R(f) = |𝓛(f) - (h_n * 𝓛)(f)|`` with ``h_n`` the centred ``n``-tap moving
   average (``n = 9``; the ends are padded by repetition).
4. **Back to the vertices.** ``S = B (exp(R) - 1) Bᵀ ∘ D⁻¹W`` with ``B``
   the eigenvectors made orthonormal (``M^{1/2} φ``) and ``D⁻¹W`` the
   row-normalised ``1 / |v_i - v_j|²`` edge weights; the saliency of vertex
   ``i`` is ``Σ_j |S_ij|`` over its 1-ring. Song et al. write
   ``B exp(R) Bᵀ ∘ W``; on the whole spectrum the ``-1`` changes nothing
   off the diagonal (``B Bᵀ = I``), and on a truncated one it keeps the
   low-pass part of ``B Bᵀ`` (which only reflects edge density) out of
   the map. The ``M^{1/2}`` scaling, row normalisation (the ``NW`` variant
   of Cao's public MATLAB reimplementation) and ``|·|`` (also his) keep
   small triangles, short edges and signs from dominating [choice]; in our
   trials, without the first two the tips of a spiky sphere came out *less*
   salient than its body.
5. **To the input mesh** [choice]. Every input vertex takes the value of
   its cluster, then the map is Gaussian-smoothed over the input vertices
   with ``σ = max(ε, ℓ / 2)``, ``ε = 0.004 R`` (docs/PROTOCOL.md §5) and ``ℓ`` the
   mean edge length of the simplified mesh (0 without simplification),
   which removes the blocks left by clustering. Min–max normalised.

Song et al.'s multi-scale step (saliency differences of the mesh smoothed
at ``t`` and ``k t``, ``t ∈ {1..5} ε²``) is **not** implemented: at
``ε = 0.004 R`` the smoothing is far below the resolution of a mesh
simplified to a few thousand vertices, so it would change nothing there,
and ten eigen-decompositions per model do not fit the time budget.
"""

from __future__ import annotations

from numbers import Integral, Real
from typing import ClassVar

import numpy as np
from scipy import linalg, sparse
from scipy.ndimage import uniform_filter1d
from scipy.sparse.linalg import LinearOperator, eigsh, splu

from saliency.base import SaliencyMethod, minmax
from saliency.geometry import (
    ShapeGeometry,
    cluster_simplify,
    cotangent_laplacian,
    gaussian_weighted_average,
    mesh_edges,
    one_blas_thread,
    principal_coordinates,
)
from saliency.params import Interval, Options, ParameterConstraints

LAPLACIANS = ("cotangent", "inverse_distance")
#: a dense solver when more than this fraction of the spectrum is wanted, shift-invert
#: Lanczos below (measured on SHREC meshes simplified to 2,000 vertices, 200 eigenpairs:
#: 1.2 s of CPU against 2.2 s for LAPACK's dense ``evx``, same eigenpairs to 1e-11)
DENSE_FRACTION = 0.25


def laplacian_spectrum(
    vertices: np.ndarray, faces: np.ndarray, laplacian: str = "cotangent",
    n_eigen: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Lowest eigenpairs of a mesh Laplacian, ascending.

    Parameters
    ----------
    vertices : (V, 3) float array
    faces : (F, 3) int array
    laplacian : {"cotangent", "inverse_distance"}
        Cotangent stiffness with lumped mass (generalised problem), or the
        graph Laplacian ``D - W`` with ``W_ij = 1 / |v_i - v_j|²``.
    n_eigen : int, optional
        How many of the lowest eigenpairs (``None``: all). Dense solver when
        more than ``DENSE_FRACTION`` of the spectrum is wanted, shift-invert
        Lanczos otherwise.

    Returns
    -------
    eigenvalues : (K,) float64 array, in 1 / units²
    eigenvectors : (V, K) float64 array
        ``M^{1/2} φ``: orthonormal columns, so that a vertex's entries do not
        grow as its area shrinks.
    """
    n = len(vertices)
    if laplacian == "cotangent":
        stiffness, mass = cotangent_laplacian(vertices, faces)
        # isolated vertices (all their faces collapsed) get a tiny mass, not 0
        mass = np.maximum(mass, 1e-9 * mass.max())
    elif laplacian == "inverse_distance":
        weights = inverse_squared_edge_weights(vertices, faces)
        stiffness = (sparse.diags(np.asarray(weights.sum(axis=1)).ravel()) - weights).tocsr()
        mass = np.ones(n)
    else:
        raise ValueError(f"laplacian: expected one of {LAPLACIANS}, got {laplacian!r}")
    if n_eigen is not None and n_eigen < 2:
        raise ValueError(f"n_eigen: need at least 2 eigenpairs, got {n_eigen}")
    # L φ = λ M φ with M diagonal is the standard problem of M^-½ L M^-½, whose
    # eigenvectors are M^½ φ
    inverse_root = sparse.diags(1.0 / np.sqrt(mass))
    symmetric = (inverse_root @ stiffness @ inverse_root).tocsc()
    # one BLAS thread: on a shared or busy machine a threaded LAPACK call of this size
    # spends most of its time waiting (measured 0.3 s vs 2-3 s for V = 1000)
    with one_blas_thread():
        if n_eigen is None or n_eigen > DENSE_FRACTION * n:
            last = n - 1 if n_eigen is None else min(n_eigen, n) - 1
            return linalg.eigh(symmetric.toarray(), subset_by_index=(0, last), driver="evx")
        return _lowest_eigenpairs(symmetric, n_eigen)


def _lowest_eigenpairs(symmetric: sparse.csc_matrix, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` lowest eigenpairs of a sparse symmetric positive semi-definite matrix.

    Shift-invert Lanczos (ARPACK through ``scipy.sparse.linalg.eigsh``) to full
    precision, about a shift slightly below 0 so that the singular Laplacian can
    be factorised; the factorisation is SuperLU's in symmetric mode (minimum
    degree on ``A + Aᵀ``, diagonal pivots: about half the fill of the default).
    The start vector is seeded, so the eigenvectors are reproducible.
    """
    n = symmetric.shape[0]
    shift = -1e-6 * float(symmetric.diagonal().mean())
    factor = splu((symmetric - shift * sparse.identity(n, format="csc")).tocsc(),
                  permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                  options={"SymmetricMode": True})
    inverse = LinearOperator((n, n), matvec=factor.solve, dtype=np.float64)
    start = np.random.default_rng(0).standard_normal(n)
    values, vectors = eigsh(symmetric, k=k, sigma=shift, which="LM", OPinv=inverse,
                            ncv=min(n, k + max(k // 2, 20)), v0=start)
    order = np.argsort(values)
    return values[order], vectors[:, order]


def inverse_squared_edge_weights(vertices: np.ndarray, faces: np.ndarray) -> sparse.csr_matrix:
    """(V, V) symmetric matrix with ``1 / |v_i - v_j|²`` on mesh edges (Song's ``W``)."""
    edges = mesh_edges(faces)
    length2 = ((vertices[edges[:, 0]] - vertices[edges[:, 1]]) ** 2).sum(axis=1)
    weight = 1.0 / np.maximum(length2, 1e-300)
    n = len(vertices)
    rows = np.concatenate([edges[:, 0], edges[:, 1]])
    cols = np.concatenate([edges[:, 1], edges[:, 0]])
    return sparse.csr_matrix((np.concatenate([weight, weight]), (rows, cols)), shape=(n, n))


def spectral_irregularity(eigenvalues: np.ndarray, n_taps: int = 9) -> np.ndarray:
    """``|log|λ| - moving_average(log|λ|)|`` over the spectrum (Song's ``R(f)``).

    Parameters
    ----------
    eigenvalues : (K,) float array, no zeros
    n_taps : int
        Length of the centred moving average (ends padded by repetition).

    Returns
    -------
    (K,) float64 array, dimensionless and invariant to a uniform scaling
    of the eigenvalues.
    """
    if n_taps < 1:
        raise ValueError(f"n: the moving-average length must be at least 1, got {n_taps}")
    log_spectrum = np.log(np.abs(eigenvalues))
    return np.abs(log_spectrum - uniform_filter1d(log_spectrum, size=n_taps, mode="nearest"))


def spectral_vertex_saliency(
    vertices: np.ndarray, faces: np.ndarray, laplacian: str, n_eigen: int | None, n_taps: int
) -> np.ndarray:
    """Single-scale spectral saliency of every vertex (steps 2–4 of the module docstring).

    Returns
    -------
    (V,) float64 array, non-negative, in arbitrary units.
    """
    eigenvalues, eigenvectors = laplacian_spectrum(vertices, faces, laplacian, n_eigen)
    scale = np.abs(eigenvalues).max()
    informative = np.abs(eigenvalues) > 1e-9 * scale  # drop the constant mode(s)
    eigenvalues, eigenvectors = eigenvalues[informative], eigenvectors[:, informative]
    gains = np.expm1(spectral_irregularity(eigenvalues, n_taps))
    weights = inverse_squared_edge_weights(vertices, faces).tocoo()
    rows, cols = weights.row, weights.col
    n = len(vertices)
    row_sums = np.bincount(rows, weights.data, minlength=n)
    normalised = weights.data / row_sums[rows]
    reconstructed = np.abs(np.einsum("pf,f,pf->p", eigenvectors[rows], gains, eigenvectors[cols]))
    return np.bincount(rows, normalised * reconstructed, minlength=n)


class SpectralSaliency(SaliencyMethod):
    """Song et al. 2014 spectral mesh saliency (SS / MS); see the module docstring.

    Parameters
    ----------
    epsilon : float
        Smallest smoothing scale of the map on the input mesh, as a fraction
        of the bounding radius ``R`` (docs/PROTOCOL.md §5: 0.004).
    n : int
        Taps of the moving average over the log-Laplacian spectrum (9).
    laplacian : {"cotangent", "inverse_distance"}
        Operator whose spectrum is analysed (docs/PROTOCOL.md §5: cotangent; Song's
        eq. 1 uses the inverse squared edge length weights).
    max_vertices : int
        Meshes with more vertices are simplified by vertex clustering to
        about this many before the eigen-decomposition [choice].
    n_eigen : int or None
        How many of the lowest eigenpairs are used (``None``: all) [choice].
    """

    name = "ss"
    needs_faces = True
    _parameter_constraints: ClassVar[ParameterConstraints] = {
        "epsilon": [Interval(Real, 0, None, closed="neither")],
        "n": [Interval(Integral, 1, None, closed="left")],
        "laplacian": [Options(LAPLACIANS)],
        "max_vertices": [Interval(Integral, 4, None, closed="left")],
        "n_eigen": [Interval(Integral, 2, None, closed="left"), None],
    }

    def __init__(
        self,
        epsilon: float = 0.004,
        n: int = 9,
        laplacian: str = "cotangent",
        max_vertices: int = 2000,
        n_eigen: int | None = 200,
    ):
        self.epsilon = epsilon
        self.n = n
        self.laplacian = laplacian
        self.max_vertices = max_vertices
        self.n_eigen = n_eigen

    def _compute(self, shape: ShapeGeometry) -> np.ndarray:
        points = shape.points
        # the grid along the principal axes; the spectrum and the cluster map do not
        # depend on the frame the simplified vertices are expressed in
        simplified = cluster_simplify(principal_coordinates(points), shape.faces,
                                      int(self.max_vertices))
        if len(simplified.faces) == 0:
            raise ValueError("faces: no triangle survives simplification (degenerate mesh)")
        coarse = spectral_vertex_saliency(
            simplified.vertices, simplified.faces, self.laplacian, self.n_eigen, self.n
        )
        fine = coarse[simplified.cluster]
        radius = shape.bounding_radius()
        cell = 0.0
        if len(simplified.vertices) < len(points):
            edges = mesh_edges(simplified.faces)
            verts = simplified.vertices
            cell = float(np.linalg.norm(verts[edges[:, 0]] - verts[edges[:, 1]], axis=1).mean())
        sigma = max(self.epsilon * radius, cell / 2)
        return minmax(gaussian_weighted_average(points, fine, sigma))
