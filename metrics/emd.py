"""Earth mover's distance between a map and the ground truth, with geodesic ground distance.

The MIT benchmark's ``EMD.m`` (Bylinskii et al. 2019, §3.2; Pele & Werman
2009's FastEMD) moves the mass of the saliency map onto that of the
fixation map on a coarse pixel grid, with the Euclidean distance between
pixels as ground distance. On a surface the ground distance is the geodesic
one, and the coarse grid is a set of farthest-point samples:

1. ``n_samples`` vertices are drawn by farthest-point sampling (Euclidean,
   :func:`saliency.geometry.farthest_point_sampling`, starting at a vertex
   chosen by ``seed``);
2. each vertex joins the cell of its geodesically nearest sample (one
   multi-source Dijkstra on the mesh's edge graph), and the ground distance
   between two samples is the shortest path over adjacent cells
   (:func:`emd_support`, ``method="cells"``; per-sample geodesic fields from
   :mod:`metrics.geodesic` are the slower alternatives);
3. each map's masses (:func:`metrics.distribution.surface_distribution`,
   ``a_i s_i / sum_j a_j s_j``, values as they are like ``EMD.m``) are
   summed per cell;
4. EMD is the optimal-transport cost between the two cell distributions
   under the sample-to-sample geodesic distances, solved exactly by POT's
   network simplex (``ot.emd2``; optional extra ``pcsal[emd]``).

**[choice]** distances are divided by ``sqrt(A)``, the square root of the
surface area, so EMD is comparable across shapes of different sizes and
invariant to scale (``EMD.m`` reports pixels of its downsampled image).
Pairs that no path joins (separate components of a mesh, or of a point
cloud's neighbour graph) are given their Euclidean distance.

Cost: the support (:func:`emd_support`) is computed once per shape and
reused by every map: with 256 samples, 0.7 s on SHREC mesh 2 (10 K
vertices) and 3 s on its 40 K-vertex subdivision on this (shared, busy)
machine, mostly the farthest-point sampling and the graph search
(``benchmarks/perf/bench_metrics.py`` times it on 27.8 K vertices); each
EMD after it is a 256 x 256 transport problem (a few milliseconds), plus
POT's first import (several seconds: it loads scikit-learn).
On SHREC mesh 2 the same shape subdivided once (4x the vertices) changes
the area-weighted EMD by 6e-4 (of 0.30).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph
from scipy.spatial import cKDTree

from metrics.distribution import checked_pair, surface_distribution
from metrics.geodesic import GRAPH_NEIGHBOURS, GeodesicMethod, truncated_geodesic_distances
from metrics.surface import as_surface, surface_area
from saliency.geometry import ShapeGeometry, farthest_point_sampling, surface_graph

EmdGeodesics = Literal["cells", "exact", "heat", "graph"]
EMD_METHODS: tuple[EmdGeodesics, ...] = ("cells", "exact", "heat", "graph")
EMD_SAMPLES = 256
"""Default number of farthest-point samples (cells) of the transport problem."""
EMD_GEODESICS: EmdGeodesics = "cells"
"""Default ground distance: shortest paths over adjacent farthest-point cells (one graph
search; per-sample geodesic fields cost one search or solve per sample)."""
_UNBOUNDED = 1e300  # "no truncation" for truncated_geodesic_distances


@dataclass(frozen=True)
class EmdSupport:
    """The cells and ground distances EMD transports over, for one shape.

    Attributes
    ----------
    samples : (n,) int64 array
        The farthest-point sample vertices (cell centres).
    cells : (V,) int64 array
        Index into ``samples`` of each vertex's cell.
    distances : (n, n) float64 array
        Geodesic distances between samples, in units of ``sqrt(surface area)``.
    """

    samples: np.ndarray
    cells: np.ndarray
    distances: np.ndarray

    @property
    def n_vertices(self) -> int:
        return len(self.cells)


def emd_support(
    mesh: Any,
    n_samples: int = EMD_SAMPLES,
    *,
    seed: int = 0,
    method: EmdGeodesics = EMD_GEODESICS,
) -> EmdSupport:
    """Farthest-point cells of a shape and their geodesic distances (see the module docstring).

    Parameters
    ----------
    mesh : (vertices, faces) tuple or object with ``.vertices``/``.faces``
    n_samples : int
        Cells of the transport problem (capped at the vertex count).
    seed : int
        First farthest-point sample.
    method : {"cells", "exact", "heat", "graph"}
        ``"cells"`` (default): one multi-source Dijkstra on the mesh's edge
        graph (a point cloud's 8-nearest-neighbour graph) gives each vertex's
        nearest sample and its distance; two adjacent cells are joined by the
        shortest path sample -> boundary edge -> sample, and the distances
        between samples are shortest paths over those joins. Paths follow
        mesh edges and pass through intermediate samples, so distances are
        overestimated: measured on an icosphere of 2,562 vertices (256
        samples, two blobs a quarter great circle apart), EMD is 16 % above
        its value with exact geodesics ("graph" 4 % above, "heat" 1 % below).
        The bias is the same for every map of a shape, so rankings of methods
        are unaffected; the cost is one graph search instead of one per
        sample. The other names compute one geodesic field per sample with
        :func:`metrics.geodesic.truncated_geodesic_distances` (exact
        polyhedral, heat method, or neighbour graph), about 10 times slower
        ("graph") or more.

    Returns
    -------
    EmdSupport

    Raises
    ------
    ValueError
        Bad mesh, ``n_samples`` < 2, unknown method, or a surface without area.
    """
    if n_samples < 2:
        raise ValueError(f"n_samples: EMD needs at least 2 samples, got {n_samples}")
    if method not in EMD_METHODS:
        raise ValueError(
            f"method: unknown EMD geodesics {method!r} (expected {', '.join(EMD_METHODS)})"
        )
    vertices, faces = as_surface(mesh)
    area = surface_area(vertices, faces)
    if not area > 0:
        raise ValueError(f"mesh: {len(vertices)} vertices whose surface has no area")
    # the first sample drawn by the seed; coincident vertices are sampled last
    samples = farthest_point_sampling(
        vertices, min(int(n_samples), len(vertices)),
        start=int(np.random.default_rng(seed).integers(len(vertices))), stop_at_coincident=False)
    if method == "cells":
        cells, between = _cell_geodesics(vertices, faces, samples)
    else:
        cells, between = _field_geodesics(vertices, faces, samples, method)
    unreachable = ~np.isfinite(between)
    if unreachable.any():  # separate components: the Euclidean distance bridges them
        rows, columns = np.nonzero(unreachable)
        between[rows, columns] = np.linalg.norm(
            vertices[samples[rows]] - vertices[samples[columns]], axis=1)
    between = np.minimum(between, between.T)  # graph and heat distances need not be symmetric
    np.fill_diagonal(between, 0.0)
    return EmdSupport(samples, cells, between / np.sqrt(area))


def _nearest_sample_by_euclid(vertices: np.ndarray, samples: np.ndarray,
                              which: np.ndarray) -> np.ndarray:
    _, nearest = cKDTree(vertices[samples]).query(vertices[which])
    return nearest


def _cell_geodesics(vertices: np.ndarray, faces: np.ndarray | None, samples: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Cells from one multi-source Dijkstra, and sample distances over adjacent cells."""
    # the mesh's edges, or a cloud's symmetrised k-nearest pairs, with Euclidean lengths
    adjacency = ShapeGeometry(vertices, faces).surface_adjacency(GRAPH_NEIGHBOURS)
    graph = surface_graph(vertices, adjacency)
    reach, _, nearest = csgraph.dijkstra(graph, directed=False, indices=samples,
                                         min_only=True, return_predecessors=True)
    cell_of_sample = np.full(len(vertices), -1, dtype=np.int64)
    cell_of_sample[samples] = np.arange(len(samples))
    cells = np.full(len(vertices), -1, dtype=np.int64)
    reached = nearest >= 0
    cells[reached] = cell_of_sample[nearest[reached]]
    if not reached.all():  # a component holding no sample
        lost = np.flatnonzero(~reached)
        cells[lost] = _nearest_sample_by_euclid(vertices, samples, lost)
    edges = sparse.triu(graph, k=1).tocoo()
    first_cell, second_cell = cells[edges.row], cells[edges.col]
    crossing = (first_cell != second_cell) & np.isfinite(reach[edges.row]) \
        & np.isfinite(reach[edges.col])
    low = np.minimum(first_cell, second_cell)[crossing]
    high = np.maximum(first_cell, second_cell)[crossing]
    through = (reach[edges.row] + edges.data + reach[edges.col])[crossing]
    # the shortest join of each pair of cells (a sparse matrix would add duplicates up)
    order = np.lexsort((through, high, low))
    low, high, through = low[order], high[order], through[order]
    shortest = np.ones(len(order), dtype=bool)
    shortest[1:] = (low[1:] != low[:-1]) | (high[1:] != high[:-1])
    joins = sparse.csr_matrix((through[shortest], (low[shortest], high[shortest])),
                              shape=(len(samples), len(samples)))
    between = csgraph.dijkstra(joins, directed=False)
    return cells, between


def _field_geodesics(vertices: np.ndarray, faces: np.ndarray | None, samples: np.ndarray,
                     method: GeodesicMethod) -> tuple[np.ndarray, np.ndarray]:
    """Cells and sample distances from one geodesic field per sample."""
    rows = truncated_geodesic_distances((vertices, faces), samples, _UNBOUNDED, method=method)
    geodesic = np.full(rows.shape, np.inf)
    geodesic[np.repeat(np.arange(rows.shape[0]), np.diff(rows.indptr)), rows.indices] = rows.data
    cells = np.argmin(geodesic, axis=0).astype(np.int64)
    lost = np.flatnonzero(~np.isfinite(geodesic).any(axis=0))
    if len(lost):  # a component holding no sample
        cells[lost] = _nearest_sample_by_euclid(vertices, samples, lost)
    cells[samples] = np.arange(len(samples))  # a sample is in its own cell, even on ties
    return cells, geodesic[:, samples].copy()


def emd(
    saliency: np.ndarray,
    ground_truth: np.ndarray,
    support: EmdSupport | Any,
    areas: np.ndarray | None,
) -> float:
    """EMD: the least work, in ``sqrt(area)`` units, to move the map's mass onto the ground truth's.

    ::

        EMD = min_{f >= 0} sum_{k,l} f_kl d_kl
              subject to sum_l f_kl = P_k, sum_k f_kl = Q_l

    with ``P_k = sum_{i in cell k} a_i s_i / sum_j a_j s_j`` (and ``Q`` the
    same of the ground truth) and ``d_kl`` the geodesic distance between
    the cells' samples over ``sqrt(A)``. 0 for identical maps, lower is
    better. With ``areas=None`` the masses are per vertex count (MIT's
    ``EMD.m`` on the cells, with geodesic instead of pixel distances).

    Parameters
    ----------
    saliency, ground_truth : (V,) float arrays (shifted to a minimum of 0 if negative)
    support : EmdSupport or mesh
        :func:`emd_support` of the shape (compute it once per shape); a
        mesh argument builds the default one.
    areas : (V,) float array or None
        Vertex areas (:func:`metrics.surface.vertex_weights`).

    Returns
    -------
    float >= 0

    Raises
    ------
    ValueError
        Maps of different lengths or not matching the support; bad areas.
    ImportError
        POT is not installed (``pip install 'pcsal[emd]'``).
    """
    values, truth, weights = checked_pair(saliency, ground_truth, areas)
    if not isinstance(support, EmdSupport):
        support = emd_support(support)
    if support.n_vertices != len(values):
        raise ValueError(
            f"support: built for {support.n_vertices} vertices, but the maps have {len(values)}"
        )
    return checked_emd(values, truth, weights, support)


def checked_emd(
    values: np.ndarray, truth: np.ndarray, weights: np.ndarray, support: EmdSupport
) -> float:
    """:func:`emd` of checked arrays and a matching support."""
    try:
        import ot
    except ImportError as exc:  # pragma: no cover - depends on the installed extras
        raise ImportError("the emd metric needs POT: pip install 'pcsal[emd]'") from exc
    n_cells = len(support.samples)
    p = np.bincount(support.cells, weights=surface_distribution(values, weights, rescale=False),
                    minlength=n_cells)
    q = np.bincount(support.cells, weights=surface_distribution(truth, weights, rescale=False),
                    minlength=n_cells)
    # renormalise away rounding so that POT sees two equal total masses
    return float(ot.emd2(p / p.sum(), q / q.sum(), support.distances))
