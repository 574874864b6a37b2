"""Wu et al. 2013: mesh saliency from local contrast and global rarity of Zernike descriptors.

Wu et al., *Mesh saliency with global rarity*, Graphical Models 75(5),
2013. No public code, and no text of the paper was found here
(the search tool's stored pages hold none of it): this is built from the
outline docs/PROTOCOL.md §5 recalls (marked "outline"), and every other detail is a
[choice] (see also ``docs/SEED_METHODS.md``):

1. **Per-vertex descriptors** of Zernike coefficients of local height maps
   (outline): :func:`saliency.geometry.zernike_descriptors` over a ball of
   ``radius`` · R (R the bounding radius), order 6 (16 magnitudes), the
   descriptor Tao et al. 2015 and Liu et al. 2016 also use.
2. **Local contrast** (outline: multi-scale, distance-weighted descriptor
   differences to the surrounding vertices): at each scale ``σ``,
   ``C_σ(v) = Σ_u w_uv ‖d_u − d_v‖ / Σ_u w_uv`` over the other vertices
   ``u`` within ``2σ``, ``w_uv = exp(−‖x_u − x_v‖² / 2σ²)``; [choice]
   ``σ ∈ scales`` · R (0.02, 0.04, 0.06), each ``C_σ`` min–max normalised,
   the contrast their mean.
3. **Global rarity** (outline: how unlike a descriptor is to the rest of
   the mesh, over clusters of descriptors, a cluster's distance to all
   others weighted by their size): [choice] ``clusters`` k-means clusters
   of the descriptors (Lloyd's iterations from farthest-point seeds, so no
   randomness), cluster rarity ``G_c = Σ_c' (n_c' / N) ‖μ_c − μ_c'‖``,
   each vertex its cluster's, min–max normalised.
4. **Combination and smoothing** (outline): [choice] ``½(C + G)``, then
   ``smoothing`` steps of Laplacian smoothing on the surface graph
   (:func:`saliency.geometry.smooth_on_graph`), min–max to [0, 1].

On a bare point cloud the surface graph is each point's 8 nearest others
[choice: the point-cloud variant; steps 1–3 use no mesh edges at all].
"""

from __future__ import annotations

from collections.abc import Sequence
from numbers import Integral, Real
from typing import ClassVar

import numba
import numpy as np
from scipy.spatial.distance import cdist

from saliency.base import SaliencyMethod, minmax
from saliency.geometry import (
    FARTHEST_TIE,
    RADIUS_SLACK,
    ShapeGeometry,
    farthest_point_sampling,
    neighbourhood_grid,
    one_blas_thread,
    read_only,
    runs_in_reach,
    smooth_on_graph,
    squared_distance,
    stacked_over_row_blocks,
)
from saliency.params import Interval, ListOf, ParameterConstraints

KMEANS_ITERATIONS = 10
"""Lloyd iterations of the descriptor clustering (step 3)."""


def local_contrast(points: np.ndarray, descriptors: np.ndarray, radii: np.ndarray,
                   sigmas: np.ndarray) -> np.ndarray:
    """Gaussian-weighted mean descriptor distance of each point to its surround (step 2).

    Scale ``σ`` takes the members within ``2σ`` of the centre, so one ball
    of radius at least ``2 max σ`` serves every scale. The balls are those of
    :func:`saliency.geometry.ball_neighbourhoods` (the same grid, slack and
    member order), scanned and summed in one pass without keeping their
    member lists (at 10^6 points a ball of 0.12 R holds ~5,000 points).
    The centres are taken in the grid's cell order and the descriptors read
    in that order too, so that consecutive balls and the members of a cell
    share cached rows (2.9x faster at 2.5 x 10^5 points, where the
    descriptors no longer fit in the cache); each centre's sums are the
    same, so the values do not depend on it.

    Parameters
    ----------
    points : (N, 3) float array
    descriptors : (N, K) float array
    radii : (N,) float array, each point's ball radius, point units
    sigmas : (S,) float array, point units

    Returns
    -------
    (N, S) float64 array, descriptor units; 0 where no other point lies within ``2σ``.
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    descriptors = read_only(np.ascontiguousarray(descriptors, dtype=np.float64))
    sigmas = read_only(np.ascontiguousarray(sigmas, dtype=np.float64))
    radii = np.asarray(radii, dtype=np.float64)
    if radii.shape != (len(points),):
        raise ValueError(f"radii: expected shape ({len(points)},), got {radii.shape}")
    grid = neighbourhood_grid(points, radii)
    # everything in the grid's cell order: row k is point grid.order[k]
    arrays = [read_only(array) for array in (
        grid.points, grid.keys, grid.table, grid.origin, grid.dims,
        (radii * RADIUS_SLACK)[grid.order], descriptors[grid.order])]
    in_cell_order = stacked_over_row_blocks(len(points), lambda start, stop: _ball_contrast(
        *arrays, grid.cell, sigmas, start, stop))
    contrast = np.empty_like(in_cell_order)
    contrast[grid.order] = in_cell_order
    return contrast


@numba.njit(cache=True, nogil=True)
def _ball_contrast(grid_points, keys, table, origin, dims, reach, descriptors, cell, sigmas,
                   start, stop):  # pragma: no cover - compiled
    """Rows ``start:stop`` of :func:`local_contrast` in the grid's cell order (``reach`` and
    ``descriptors`` in that order too): the ball scan of ``ball_members`` (the same cells,
    in the same order), each member summed as it is found."""
    n_scales = sigmas.shape[0]
    out = np.zeros((stop - start, n_scales))
    weighted = np.empty(n_scales)
    total = np.empty(n_scales)
    # per scale: the squared support (2σ)² and the Gaussian's 2σ²
    support = np.empty(n_scales)
    spread = np.empty(n_scales)
    for s in range(n_scales):
        support[s] = 4.0 * sigmas[s] * sigmas[s]
        spread[s] = 2.0 * sigmas[s] * sigmas[s]
    widest = support.max()
    lo = np.empty(3, np.int64)
    hi = np.empty(3, np.int64)
    runs = np.empty((64, 2), np.int64)
    for centre in range(start, stop):
        query = grid_points[centre]
        r2 = reach[centre] * reach[centre]
        weighted[:] = 0.0
        total[:] = 0.0
        n_runs, runs = runs_in_reach(query, reach[centre], keys, table, origin, dims, cell, lo,
                                      hi, runs)
        for run in range(n_runs):
            for k in range(runs[run, 0], runs[run, 1]):
                squared = squared_distance(grid_points, k, query[0], query[1], query[2])
                # outside the ball, or beyond every scale's support: adds nothing
                if squared > r2 or squared > widest:
                    continue
                if k == centre:
                    continue
                difference = 0.0
                for a in range(descriptors.shape[1]):
                    delta = descriptors[k, a] - descriptors[centre, a]
                    difference += delta * delta
                difference = np.sqrt(difference)
                for s in range(n_scales):
                    if squared <= support[s]:
                        w = np.exp(-squared / spread[s])
                        weighted[s] += w * difference
                        total[s] += w
        for s in range(n_scales):
            if total[s] > 0:
                out[centre - start, s] = weighted[s] / total[s]
    return out


def descriptor_clusters(descriptors: np.ndarray, count: int,
                        iterations: int = KMEANS_ITERATIONS) -> tuple[np.ndarray, np.ndarray]:
    """k-means of the descriptors from farthest-point seeds (deterministic).

    Parameters
    ----------
    descriptors : (N, K) float array
    count : int, clusters (fewer when fewer distinct descriptors exist)

    Returns
    -------
    labels : (N,) int64, cluster of each descriptor
    centres : (C, K) float64, cluster means
    """
    descriptors = read_only(np.asarray(descriptors, dtype=np.float64))  # one kernel type
    centres = descriptors[farthest_point_sampling(descriptors, min(count, len(descriptors)),
                                                  tie=FARTHEST_TIE)]
    squared_norms = np.sum(descriptors**2, axis=1)
    doubled = 2.0 * descriptors
    labels = _nearest_centres(squared_norms, doubled @ centres.T, np.sum(centres**2, axis=1))
    for _ in range(iterations):
        sizes = np.bincount(labels, minlength=len(centres))
        sums = _cluster_sums(descriptors, labels, len(centres))
        kept = sizes > 0
        updated = np.where(kept[:, None], sums / np.maximum(sizes, 1)[:, None], centres)
        if np.array_equal(updated, centres):
            break
        centres = updated
        labels = _nearest_centres(squared_norms, doubled @ centres.T, np.sum(centres**2, axis=1))
    return labels, centres


@numba.njit(cache=True, nogil=True)
def _nearest_centres(squared_norms, products, centre_norms):  # pragma: no cover - compiled
    """(N,) int64 ``argmin_c (|d|² - 2 d·μ_c) + |μ_c|²`` (the first on ties, as ``np.argmin``).

    ``products`` (N, C) holds ``2 d·μ_c``; the same operations as the numpy
    expression, fused so that no (N, C) temporaries are made.
    """
    labels = np.zeros(products.shape[0], dtype=np.int64)
    for i in range(products.shape[0]):
        best = (squared_norms[i] - products[i, 0]) + centre_norms[0]
        for c in range(1, products.shape[1]):
            distance = (squared_norms[i] - products[i, c]) + centre_norms[c]
            if distance < best:
                best = distance
                labels[i] = c
    return labels


@numba.njit(cache=True, nogil=True)
def _cluster_sums(descriptors, labels, count):  # pragma: no cover - compiled
    """(count, K) sums of the descriptors of each label, added in row order.

    The order of ``np.bincount(labels, weights=column)`` for every column, so the same sums.
    """
    sums = np.zeros((count, descriptors.shape[1]))
    for i in range(descriptors.shape[0]):
        for a in range(descriptors.shape[1]):
            sums[labels[i], a] += descriptors[i, a]
    return sums


def global_rarity(descriptors: np.ndarray, count: int) -> np.ndarray:
    """Each descriptor's cluster rarity ``Σ_c' (n_c' / N) ‖μ_c − μ_c'‖`` (step 3), (N,) float64."""
    # one BLAS thread: the (N, K) x (K, C) products are too small to gain from more
    with one_blas_thread():
        labels, centres = descriptor_clusters(descriptors, count)
    share = np.bincount(labels, minlength=len(centres)) / len(labels)
    separation = cdist(centres, centres)
    return (separation @ share)[labels]


class WuSaliency(SaliencyMethod):
    """Wu et al. 2013 local contrast plus global rarity; see the module docstring.

    Parameters
    ----------
    radius : float
        Zernike neighbourhood radius, as a fraction of the bounding radius R.
    scales : sequence of float
        Local-contrast Gaussian widths ``σ``, as fractions of R.
    clusters : int
        Descriptor clusters of the global rarity.
    smoothing : int
        Laplacian smoothing steps of the combined map.
    """

    name = "wu"
    cloud_variant = True
    min_points = 20
    _parameter_constraints: ClassVar[ParameterConstraints] = {
        "radius": [Interval(Real, 0, None, closed="neither")],
        "scales": [ListOf(Interval(Real, 0, None, closed="neither"))],
        "clusters": [Interval(Integral, 2, None, closed="left")],
        "smoothing": [Interval(Integral, 0, None, closed="left")],
    }

    def __init__(self, radius: float = 0.05, scales: Sequence[float] = (0.02, 0.04, 0.06),
                 clusters: int = 32, smoothing: int = 3):
        self.radius = radius
        self.scales = scales
        self.clusters = clusters
        self.smoothing = smoothing

    def _compute(self, shape: ShapeGeometry) -> np.ndarray:
        scales = np.asarray(self.scales, dtype=np.float64)
        bounding = shape.bounding_radius()
        zernike_radius = self.radius * bounding
        descriptors = shape.zernike_descriptors(zernike_radius)
        sigmas = scales * bounding
        # one ball at the widest support serves every scale; its radius max(2σ, d_8) is
        # max(2σ, r_zernike, d_8) when 2σ >= r_zernike: the Zernike balls' k-nearest scan serves
        widest = 2.0 * sigmas.max()
        radii = (np.maximum(widest, shape.effective_radii(zernike_radius))
                 if widest >= zernike_radius else shape.effective_radii(widest))
        per_scale = local_contrast(shape.points, descriptors, radii, sigmas)
        contrast = np.mean([minmax(column) for column in per_scale.T], axis=0)
        rarity = minmax(global_rarity(descriptors, int(self.clusters)))
        combined = 0.5 * (contrast + rarity)
        return minmax(smooth_on_graph(combined, shape.surface_adjacency(), int(self.smoothing)))
