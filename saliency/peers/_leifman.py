"""Leifman, Shtrom & Tal 2012, *Surface regions of interest for viewpoint selection* (CVPR).

Extended in TPAMI 38(12), 2016. No public code exists, and the paper's text
was not found with the search tool (pages, docs and code corpora), so this
follows docs/PROTOCOL.md §5's reconstruction notes and the structure of LS
(:mod:`saliency.peers._shtrom`, Shtrom et al. 2013, the paper's point-set
descendant); every detail they do not fix is a **[choice]**, with its reason.

1. **Vertex distinctness.** At each support radius ``r`` (several scales):
   a spin image per vertex (:func:`saliency.geometry.spin_images`, mesh
   vertex normals), scaled to unit length, PCA-reduced; the dissimilarity of
   two vertices ``d(v_i, v_j) = ‖s_i - s_j‖ / (1 + c ‖v_i - v_j‖ / R)``, and
   ``D_r(v_i) = 1 - exp(-mean of the K smallest d(v_i, v_j))`` — a vertex is
   distinct when even the vertices most like it differ from it, near ones
   counting more. ``D`` is the mean of ``D_r`` over the scales.
2. **Shape extremities.** Geodesic distances on the mesh's edge graph
   (:func:`saliency.geometry.surface_graph`, its parts joined) from
   ``n_landmarks`` farthest-point landmarks
   (:func:`saliency.geometry.geodesic_landmarks`); a 3-D landmark MDS
   embedding of them (:func:`saliency.geometry.landmark_mds`, de Silva &
   Tenenbaum 2004), in which a bent limb is straightened,
   so the embedding does not depend on the pose; the extremities are the
   vertices on the convex hull of the embedding that lie farthest from its
   centre within ``extremity_radius`` (tips, not the whole rim).
3. **Association.** The foci are the ``foci_fraction`` most distinct
   vertices and the extremities. Every vertex is raised by its nearest focus
   of each kind, along the surface: ``A_f(v) = w(f) exp(-g(v, f)² / (2 σ²))``,
   ``g`` the graph geodesic distance, ``w`` the focus' distinctness or
   extremity prominence; ``A = max(A_distinct, A_extremity)``.
4. ``S = (D + A) / 2``, min-max normalised (LS's ``½ D + ½ A``).

**[choice]** in each step, with the reason:

* scales ``r ∈ {0.05, 0.1, 0.2} R`` (``R`` the bounding radius): a spin
  image needs tens of support points, which 0.01 R (LS's low FPFH scale)
  does not give on SHREC meshes; 8 x 8 bins (``α ∈ [0, r]``,
  ``β ∈ [-r, r]``), the ball as the support, no support angle;
* unit-length images, so that ``‖s_i - s_j‖ ∈ [0, 2]`` plays the role of
  LS's chi-square in ``[0, 2]`` and ``1 - exp(-d)`` does not saturate, and
  so that the sampling density does not enter;
* PCA per scale over all vertices, keeping the leading components that
  explain ``pca_variance`` (90 %) of the variance;
* as in LS, the ``K`` most similar vertices are sought among
  ``n_reference`` (1024) reference vertices, ``K = similar_fraction``
  (10 %) of them, ``c = 3`` (Goferman et al.'s constant): this keeps the
  cost linear in N. The reference vertices are a Euclidean farthest-point
  sample (not LS's seeded random one), which covers the surface evenly and
  depends on the geometry only, so the map needs no seed and is invariant
  to rotation and to the order of the input;
* the distinctness is computed at a farthest-point sample of ``n_query``
  (4096) vertices, every vertex in the spin images' support, and carried to
  the others by inverse-distance weighting of the 4 nearest samples (LS does
  so at its coarse scale): on SHREC meshes of 10^4 vertices this keeps the
  method within 2x CS's time, and 4096 samples are 0.02-0.04 R apart there
  (meshes 2, 82, 302, 336), below the smallest support radius;
* geodesics are shortest paths on the mesh's edge graph (Euclidean edge
  lengths, scipy's Dijkstra), with disconnected parts joined by their
  shortest Euclidean bridge so that every distance is finite; 32 landmarks,
  the first the vertex farthest from the centroid;
* extremities: a hull vertex counts when its distance from the embedding's
  centroid is the largest among the hull vertices within
  ``extremity_radius = 0.2 R`` (in the embedding, i.e. about geodesically);
  its weight is its prominence ``(ρ - median ρ) / (max ρ - median ρ)``
  clipped to [0, 1], ``ρ`` the distance from the centroid, so that a
  smooth convex body (all of whose points lie on the hull) gives no strong
  extremity; a flat embedding falls back to the 2-D hull of its leading
  two coordinates;
* ``foci_fraction = 0.2`` as LS; ``σ = 0.05 R``, the association cut off
  beyond ``4 σ``, chosen among 0.03, 0.05 and 0.1 R (LS's) on the dev data
  (histogram-matched AUC): landmark dev meshes 4, 24, ..., 384 (18 models)
  0.662, 0.623, 0.595 and 2, 22, ..., 382 (19) 0.649, 0.647, 0.622; the
  synthetic set (24) 0.689, 0.702, 0.734. A narrow
  association suits the SHREC meshes (10^4 vertices; the landmarks' own
  spread is 0.01 sqrt(area), about 0.02 R) and local bumps, a wide one the
  coarse synthetic limbs (2,562 vertices, edges about 0.05 R, below which
  a graph geodesic Gaussian reaches no neighbour); 0.05 R is the middle
  ground, within 0.04 of the best on each.

**Point-cloud variant.** Without faces the graph is the symmetrised
8-nearest-neighbour graph and the normals are PCA normals over 16 neighbours,
oriented consistently (:meth:`ShapeGeometry.normals`); the rest is the same.

The method works on the points in :func:`saliency.geometry.canonical_order`,
so the map of a permuted input is the permuted map.
"""

from __future__ import annotations

from collections.abc import Sequence
from numbers import Integral, Real
from typing import ClassVar

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph
from scipy.spatial import ConvexHull, QhullError, cKDTree

from saliency.base import SaliencyMethod, minmax
from saliency.geometry import (
    ShapeGeometry,
    SideJobs,
    ball_spin_images,
    canonical_order,
    farthest_point_sampling,
    geodesic_landmarks,
    interpolate_from_sample,
    kernel_threads,
    landmark_mds,
    one_blas_thread,
    surface_graph,
    vertex_normals,
)
from saliency.params import Interval, ListOf, ParameterConstraints
from saliency.peers._distinctness import distinctness

GRAPH_NEIGHBOURS = 8
"""Neighbours per point of the graph of a bare cloud."""
NORMAL_NEIGHBOURS = 16
"""Neighbours of the PCA normals of a bare cloud."""

# ------------------------------------------------------------- extremities
def hull_vertices(embedding: np.ndarray) -> np.ndarray:
    """Indices of the points on the convex hull of ``embedding`` (N, 3), sorted.

    A flat embedding (qhull finds no volume) falls back to the 2-D hull of
    its first two coordinates.
    """
    try:
        return np.sort(ConvexHull(embedding).vertices)
    except QhullError:
        return np.sort(ConvexHull(embedding[:, :2]).vertices)


def extremities(embedding: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """The shape's extremities in a pose-invariant embedding, and their prominence.

    An extremity is a convex-hull vertex whose distance ``ρ`` from the
    embedding's centroid is the largest among the hull vertices within
    ``radius`` of it; its prominence is ``(ρ - median ρ) / (max ρ - median
    ρ)`` over all points, clipped to [0, 1].

    Parameters
    ----------
    embedding : (N, 3) float array
    radius : float
        Neighbourhood of the local-maximum test, embedding units.

    Returns
    -------
    indices : (E,) int64 array
    prominence : (E,) float64 array in [0, 1]
    """
    rho = np.linalg.norm(embedding - embedding.mean(axis=0), axis=1)
    hull = hull_vertices(embedding)
    pairs = cKDTree(embedding[hull]).query_pairs(radius, output_type="ndarray")
    neighbour_max = rho[hull].copy()
    for a, b in ((0, 1), (1, 0)):
        np.maximum.at(neighbour_max, pairs[:, a], rho[hull][pairs[:, b]])
    tips = hull[rho[hull] >= neighbour_max]
    median, top = np.median(rho), rho.max()
    prominence = np.clip((rho[tips] - median) / max(top - median, 1e-300), 0.0, 1.0)
    return tips, prominence


# -------------------------------------------------------------- association
def association(
    graph: sparse.csr_matrix, foci: np.ndarray, weights: np.ndarray, sigma: float
) -> np.ndarray:
    """``w(f) exp(-g(v, f)² / (2 σ²))`` with ``f`` the geodesically nearest focus of each vertex.

    Parameters
    ----------
    graph : (N, N) csr graph of edge lengths
    foci : (F,) int array, F >= 1
    weights : (F,) float array
    sigma : float
        Fall-off, graph length units; vertices beyond ``4 σ`` of every focus get 0.

    Returns
    -------
    (N,) float64 array
    """
    gap, _, source = csgraph.dijkstra(
        graph, directed=False, indices=foci, min_only=True, return_predecessors=True,
        limit=4.0 * sigma,
    )
    weight_of = np.zeros(graph.shape[0])
    weight_of[foci] = weights
    reached = np.isfinite(gap)
    out = np.zeros(graph.shape[0])
    out[reached] = weight_of[source[reached]] * np.exp(-(gap[reached] ** 2) / (2 * sigma**2))
    return out


# -------------------------------------------------------------- distinctness
def pca_reduce(descriptors: np.ndarray, variance: float) -> np.ndarray:
    """Coordinates of the rows on the leading principal axes explaining ``variance`` of the total.

    Parameters
    ----------
    descriptors : (N, B) float array
    variance : float in (0, 1]

    Returns
    -------
    (N, k) float64 array, the smallest ``k`` whose axes explain at least
    ``variance`` of the total variance (``k = 1`` for constant rows).
    """
    centred = descriptors - descriptors.mean(axis=0)
    scatter = centred.T @ centred
    # (B, B) with B = 64: see landmark_mds
    with one_blas_thread():
        values, axes = np.linalg.eigh(scatter)
    values, axes = values[::-1], axes[:, ::-1]
    total = values.sum()
    if not total > 0:
        return centred[:, :1] * 0.0
    k = int(np.searchsorted(np.cumsum(values) / total, variance - 1e-12) + 1)
    return centred @ axes[:, :k]


class LeifmanSaliency(SaliencyMethod):
    """Leifman et al. 2012 surface regions of interest; see the module docstring.

    Parameters
    ----------
    radii : sequence of float
        Spin-image support radii, fractions of ``R``: (0.05, 0.1, 0.2).
    n_bins : int
        Spin-image bins along each of ``α`` and ``β``, 8.
    pca_variance : float
        Share of the spin images' variance the PCA keeps, 0.9.
    n_query : int
        Vertices the distinctness is computed at (then interpolated), 4096.
    n_reference : int
        Reference vertices of the distinctness, 1024.
    similar_fraction : float
        ``K`` as a fraction of the reference vertices, 0.1.
    c : float
        Spatial weight of the dissimilarity, 3.
    n_landmarks : int
        Geodesic landmarks of the MDS embedding, 32.
    extremity_radius : float
        Neighbourhood of the extremities' local-maximum test, fraction of ``R``, 0.2.
    foci_fraction : float
        Share of most distinct vertices taken as foci, 0.2.
    sigma : float
        Geodesic fall-off of the association, fraction of ``R``, 0.05.
    """

    name = "leifman"
    cloud_variant = True
    min_points = 32
    _parameter_constraints: ClassVar[ParameterConstraints] = {
        "radii": [ListOf(Interval(Real, 0, None, closed="neither"))],
        "n_bins": [Interval(Integral, 1, None, closed="left")],
        "pca_variance": [Interval(Real, 0, 1, closed="right")],
        "n_query": [Interval(Integral, 16, None, closed="left")],
        "n_reference": [Interval(Integral, 16, None, closed="left")],
        "similar_fraction": [Interval(Real, 0, 1, closed="right")],
        "c": [Interval(Real, 0, None, closed="left")],
        "n_landmarks": [Interval(Integral, 4, None, closed="left")],
        "extremity_radius": [Interval(Real, 0, None, closed="neither")],
        "foci_fraction": [Interval(Real, 0, 1, closed="right")],
        "sigma": [Interval(Real, 0, None, closed="neither")],
    }

    def __init__(
        self,
        radii: Sequence[float] = (0.05, 0.1, 0.2),
        n_bins: int = 8,
        pca_variance: float = 0.9,
        n_query: int = 4096,
        n_reference: int = 1024,
        similar_fraction: float = 0.1,
        c: float = 3.0,
        n_landmarks: int = 32,
        extremity_radius: float = 0.2,
        foci_fraction: float = 0.2,
        sigma: float = 0.05,
    ):
        self.radii = radii
        self.n_bins = n_bins
        self.pca_variance = pca_variance
        self.n_query = n_query
        self.n_reference = n_reference
        self.similar_fraction = similar_fraction
        self.c = c
        self.n_landmarks = n_landmarks
        self.extremity_radius = extremity_radius
        self.foci_fraction = foci_fraction
        self.sigma = sigma

    def _compute(self, shape: ShapeGeometry) -> np.ndarray:
        radii = np.asarray(self.radii, dtype=np.float64)
        order = canonical_order(shape.points)
        rank = np.empty_like(order)
        rank[order] = np.arange(len(order))
        points = shape.points[order]
        faces = None if shape.faces is None or len(shape.faces) == 0 else rank[shape.faces]
        x = points - points.mean(axis=0)
        squared = np.einsum("ij,ij->i", x, x)
        start = int(np.argmax(squared))  # the vertex farthest from the centroid
        x /= np.sqrt(squared[start])  # R = 1, from the points in canonical order

        # the extremities do not depend on the distinctness: on a second thread
        # they overlap its kernels (nogil); all BLAS products here are small
        with one_blas_thread(), SideJobs(kernel_threads()) as side:
            extremity_job = side.submit(self._extremities, x, faces, start)
            distinct = self._distinctness(x, faces, radii, start, side)
            graph, tips, prominence = extremity_job.result()
        foci = self._foci(distinct)
        lifted = np.maximum(
            association(graph, foci, distinct[foci], self.sigma),
            association(graph, tips, prominence, self.sigma),
        )
        saliency = minmax(0.5 * (distinct + lifted))
        out = np.empty_like(saliency)
        out[order] = saliency
        return out

    def _extremities(
        self, x: np.ndarray, faces: np.ndarray | None, start: int
    ) -> tuple[sparse.csr_matrix, np.ndarray, np.ndarray]:
        """The surface graph, the extremities and their prominence (step 2 of the docstring)."""
        adjacency = ShapeGeometry(x, faces).surface_adjacency(GRAPH_NEIGHBOURS)
        graph = surface_graph(x, adjacency, join_components=True)
        landmarks, distances = geodesic_landmarks(graph, start, self.n_landmarks)
        tips, prominence = extremities(landmark_mds(distances, landmarks), self.extremity_radius)
        return graph, tips, prominence

    def _distinctness(
        self, x: np.ndarray, faces: np.ndarray | None, radii: np.ndarray, start: int,
        side: SideJobs,
    ) -> np.ndarray:
        """Mean over the scales of the spin-image distinctness ``D_r`` (N,).

        Computed at a farthest-point sample of ``n_query`` vertices (the
        first ``n_reference`` of which are the reference vertices), with
        every vertex in the spin images' support, and carried to all
        vertices by inverse-distance weighting of the 4 nearest samples.
        The spin images of the scales are computed on ``side`` (each on
        its own, nogil kernels), the rest here.
        """
        if faces is not None:
            normals = vertex_normals(x, faces)
        else:
            normals = ShapeGeometry(x).normals(NORMAL_NEIGHBOURS)
        n = len(x)
        n_query = min(max(int(self.n_query), int(self.n_reference)), n)
        # nested: its prefixes are FPS too
        sample = farthest_point_sampling(x, n_query, start=start, stop_at_coincident=False)
        n_ref = min(int(self.n_reference), n)
        reference = np.sort(np.searchsorted(np.sort(sample), sample[:n_ref]))
        query = np.sort(sample)
        n_similar = max(1, round(self.similar_fraction * (n_ref - 1)))

        jobs = [side.submit(ball_spin_images, x, normals, query, radius, self.n_bins, self.n_bins)
                for radius in radii]
        total = np.zeros(n_query)
        for job in jobs:  # a loop over the few scales, in order
            images = job.result()
            length = np.linalg.norm(images, axis=1, keepdims=True)
            images = images / np.maximum(length, 1e-300)
            reduced = pca_reduce(images, self.pca_variance)
            total += distinctness(x[query], reduced, reference, n_similar, self.c,
                                  metric="euclidean")
        if n_query == n:
            return total / len(radii)
        return interpolate_from_sample(ShapeGeometry(x[query]), total / len(radii), x)

    def _foci(self, distinct: np.ndarray) -> np.ndarray:
        """The ``foci_fraction`` most distinct vertices (ties at the cutoff all count)."""
        n = len(distinct)
        n_foci = max(1, round(self.foci_fraction * n))
        cutoff = np.partition(distinct, n - n_foci)[n - n_foci]
        return np.flatnonzero(distinct >= cutoff - 1e-9)
