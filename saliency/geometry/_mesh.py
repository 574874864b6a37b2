"""Geometry on triangle meshes shared by the mesh methods (SS, Lee).

Edges and 1-ring adjacency, the cotangent Laplacian with its lumped mass
matrix, per-vertex mean curvature from the Laplacian of the coordinates,
Gaussian-weighted averaging of a per-vertex field over Euclidean balls, and
a vertex-clustering simplification that keeps a map from the original
vertices to the simplified ones.

The Gaussian-weighted averages (Lee, SS) take every scale from one grid
scan in blocks of rows, each pair of points visited once and added to both
points' sums (:func:`gaussian_weighted_averages`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numba
import numpy as np
from scipy import sparse

from saliency.geometry._areas import vertex_areas
from saliency.geometry._neighbour_search import _cell_bounds, _first_point
from saliency.geometry._neighbourhoods import _search_grid
from saliency.geometry._row_blocks import over_row_blocks, read_only

#: the Gaussian sums are made in at most this many chunks of at least
#: ``MIN_ROWS_PER_CHUNK`` points (each chunk's sums span its rows and the later rows
#: its points reach: at most ``MAX_CHUNKS`` times the memory of one full set of sums)
MAX_CHUNKS = 8
MIN_ROWS_PER_CHUNK = 1024


def _unique_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(rows, axis=0, return_index=True, return_inverse=True)`` for rows of
    non-negative integers, without the unique values.

    Each row is coded as one int64 (mixed radix, the columns' ``max + 1``),
    which keeps the lexicographic order: the same first occurrences and
    inverse as numpy's row-wise unique, several times faster. Rows too wide to
    code in 63 bits take numpy's path.

    Parameters
    ----------
    rows : (R, C) int64 array, entries >= 0

    Returns
    -------
    first : (U,) int64 array
        Index of the first occurrence of each distinct row, in sorted row order.
    inverse : (R,) int64 array
        Distinct row of each row.
    """
    if len(rows) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    radix = rows.max(axis=0).astype(np.int64) + 1
    if np.prod(radix.astype(np.float64)) >= 2.0**62:
        _, first, inverse = np.unique(rows, axis=0, return_index=True, return_inverse=True)
        return first, inverse.ravel()
    codes = rows[:, 0].astype(np.int64)
    for column in range(1, rows.shape[1]):
        codes = codes * radix[column] + rows[:, column]
    _, first, inverse = np.unique(codes, return_index=True, return_inverse=True)
    return first, inverse


def mesh_edges(faces: np.ndarray) -> np.ndarray:
    """Unique undirected edges of a triangle mesh.

    Parameters
    ----------
    faces : (F, 3) int array

    Returns
    -------
    (E, 2) int64 array, each row ``(i, j)`` with ``i < j``, sorted.
    """
    faces = np.asarray(faces, dtype=np.int64)
    first = faces.T.ravel()
    second = faces[:, [1, 2, 0]].T.ravel()
    pairs = np.column_stack([np.minimum(first, second), np.maximum(first, second)])
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    return pairs[_unique_rows(pairs)[0]]


def vertex_adjacency(faces: np.ndarray, n_vertices: int) -> sparse.csr_matrix:
    """(V, V) symmetric 0/1 matrix of the mesh's 1-ring neighbours (no diagonal)."""
    edges = mesh_edges(faces)
    rows = np.concatenate([edges[:, 0], edges[:, 1]])
    cols = np.concatenate([edges[:, 1], edges[:, 0]])
    data = np.ones(len(rows), dtype=np.float64)
    return sparse.csr_matrix((data, (rows, cols)), shape=(n_vertices, n_vertices))


def cotangent_laplacian(
    vertices: np.ndarray, faces: np.ndarray
) -> tuple[sparse.csr_matrix, np.ndarray]:
    """Cotangent stiffness matrix and lumped (barycentric) mass.

    ``L[i, j] = -(cot α_ij + cot β_ij) / 2`` for an edge ``(i, j)`` with
    opposite angles ``α_ij, β_ij``, and ``L[i, i] = -Σ_j L[i, j]``, so that
    ``L`` is symmetric with zero row sums (positive semi-definite when no
    cotangent weight is negative). ``mass[i]`` is one third of the area of
    the triangles around ``i``. The generalised eigenproblem
    ``L φ = λ M φ`` approximates the Laplace–Beltrami spectrum.

    Parameters
    ----------
    vertices : (V, 3) float array
    faces : (F, 3) int array

    Returns
    -------
    stiffness : (V, V) scipy.sparse.csr_matrix, dimensionless
    mass : (V,) float64 array, in units²
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    n = len(vertices)
    corners = vertices[faces]  # (F, 3, 3)
    # edge opposite corner k runs between corners k+1 and k+2
    u = corners[:, [2, 0, 1]] - corners  # from corner k to corner k+2
    w = corners[:, [1, 2, 0]] - corners  # from corner k to corner k+1
    cross = np.linalg.norm(np.cross(u, w), axis=2)  # (F, 3), = 2 * area at each corner
    dot = np.einsum("fkd,fkd->fk", u, w)
    with np.errstate(divide="ignore", invalid="ignore"):
        cot = np.where(cross > 0, dot / cross, 0.0)
    i = faces[:, [1, 2, 0]].ravel()
    j = faces[:, [2, 0, 1]].ravel()
    weights = 0.5 * cot.ravel()
    off = sparse.coo_matrix((-weights, (i, j)), shape=(n, n))
    off = (off + off.T).tocsr()
    diagonal = -np.asarray(off.sum(axis=1)).ravel()
    stiffness = (off + sparse.diags(diagonal)).tocsr()
    mass = vertex_areas(faces, 0.5 * cross[:, 0], n)  # 0.5 |cross| is the triangle's area
    return stiffness, mass


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(V, 3) area-weighted unit vertex normals (outward for consistently oriented faces)."""
    corners = vertices[faces]
    face_normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    # summed over corner 0 of every face, then corners 1 and 2, as three np.add.at would
    corner_vertices = faces.T.ravel()
    normals = np.column_stack([
        np.bincount(corner_vertices, np.tile(face_normals[:, axis], 3), minlength=len(vertices))
        for axis in range(3)])
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)


def mean_curvature(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Signed per-vertex mean curvature from the cotangent Laplacian (Meyer et al. 2003).

    The mean-curvature normal is ``H n = (M⁻¹ L x) / 2``; ``H`` takes the sign
    that makes a convex region (sphere, seen from outside with outward
    faces) positive. Vertices without incident area get 0.

    Parameters
    ----------
    vertices : (V, 3) float array
    faces : (F, 3) int array, consistently oriented for a meaningful sign

    Returns
    -------
    (V,) float64 array, in 1 / units (a sphere of radius r gives 1 / r).
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    stiffness, mass = cotangent_laplacian(vertices, faces)
    laplace = stiffness @ vertices  # (V, 3), points along +normal on convex parts
    with np.errstate(divide="ignore", invalid="ignore"):
        curvature_normal = np.where(mass[:, None] > 0, laplace / (2 * mass[:, None]), 0.0)
    magnitude = np.linalg.norm(curvature_normal, axis=1)
    sign = np.sign(np.einsum("ij,ij->i", curvature_normal, vertex_normals(vertices, faces)))
    return np.where(sign < 0, -magnitude, magnitude)


@numba.njit(cache=True, nogil=True)
def _gaussian_pair_sums(grid_points, grid_values, keys, table, origin, dims, cell, start, stop,
                        supports2, inverse_two_var):  # pragma: no cover - compiled
    """One chunk's share of every point's Gaussian sums, each pair of points visited once.

    For each point ``q`` of ``start..stop`` (grid order) and each grid point ``k > q``
    within ``sqrt(supports2[s])``: ``w = exp(-d² · inverse_two_var[s])`` is added to the
    weight sums of ``q`` and ``k``, ``w f_k`` to ``q``'s value sum and ``w f_q`` to
    ``k``'s; ``q`` itself adds ``1`` and ``f_q`` (supports ascending, ``grid_values`` in
    the grid's point order).

    Returns
    -------
    weight_sums, value_sums : (R, S) float64 arrays
        Rows ``start .. start + R`` of the grid order: the chunk's rows and the later
        rows its points reach.
    """
    lo = np.empty(3, np.int64)
    hi = np.empty(3, np.int64)
    n_scales = supports2.shape[0]
    widest = supports2[n_scales - 1]
    reach = np.sqrt(widest)
    end = stop
    for q in range(start, stop):
        _cell_bounds(grid_points[q], reach, origin, dims, cell, lo, hi)
        last_key = (hi[0] * dims[1] + hi[1]) * dims[2] + hi[2] + 1
        end = max(end, _first_point(keys, table, last_key))
    weight_sums = np.zeros((end - start, n_scales))
    value_sums = np.zeros((end - start, n_scales))
    for q in range(start, stop):
        own = grid_values[q]
        row = q - start
        qx, qy, qz = grid_points[q, 0], grid_points[q, 1], grid_points[q, 2]
        for s in range(n_scales):
            weight_sums[row, s] += 1.0
            value_sums[row, s] += own
        _cell_bounds(grid_points[q], reach, origin, dims, cell, lo, hi)
        for cx in range(lo[0], hi[0] + 1):
            for cy in range(lo[1], hi[1] + 1):
                base = (cx * dims[1] + cy) * dims[2]
                first = max(_first_point(keys, table, base + lo[2]), q + 1)
                last = _first_point(keys, table, base + hi[2] + 1)
                for k in range(first, last):
                    dx = grid_points[k, 0] - qx
                    dy = grid_points[k, 1] - qy
                    dz = grid_points[k, 2] - qz
                    d2 = dx * dx + dy * dy + dz * dz
                    if d2 > widest:
                        continue
                    other = grid_values[k]
                    column = k - start
                    for s in range(n_scales - 1, -1, -1):
                        if d2 > supports2[s]:
                            break
                        weight = np.exp(-d2 * inverse_two_var[s])
                        weight_sums[row, s] += weight
                        value_sums[row, s] += weight * other
                        weight_sums[column, s] += weight
                        value_sums[column, s] += weight * own
    return weight_sums, value_sums


def gaussian_weighted_averages(
    points: np.ndarray, values: np.ndarray, sigmas: np.ndarray, cutoff: float = 2.0
) -> np.ndarray:
    """Gaussian-weighted means of a field over Euclidean balls, at several scales.

    ``G_σ(v) = Σ_x f(x) exp(-|x - v|² / (2σ²)) / Σ_x exp(-|x - v|² / (2σ²))`` over
    the points ``x`` within ``cutoff · σ`` of ``v`` (``v`` included; Lee et
    al. 2005, eq. 1). One grid scan at the widest support serves every scale,
    in row blocks in threads (:func:`~saliency.geometry.over_row_blocks`); each
    pair of points is visited once, from the point earlier in the grid's
    order, and its weights are added to both points' sums (half the distances
    and exponentials of a scan from every point).

    Parameters
    ----------
    points : (N, 3) float array
    values : (N,) float array
    sigmas : (S,) float array
        Standard deviations, in the units of ``points``; all positive.
    cutoff : float
        Support radius in multiples of ``sigma``.

    Returns
    -------
    (N, S) float64 array, column ``s`` for ``sigmas[s]``.
    """
    sigmas = np.atleast_1d(np.asarray(sigmas, dtype=np.float64))
    if sigmas.ndim != 1 or len(sigmas) == 0 or not (sigmas > 0).all():
        raise ValueError(f"sigma: must be positive, got {sigmas}")
    if not cutoff > 0:
        raise ValueError(f"cutoff: must be positive, got {cutoff}")
    points = np.ascontiguousarray(points, dtype=np.float64)
    values = np.ascontiguousarray(values, dtype=np.float64)
    ascending = np.argsort(sigmas, kind="stable")
    supports = cutoff * sigmas[ascending]
    # cells of half the widest support: a query on a surface scans about twice its ball
    grid = _search_grid(points, supports[-1] / 2)
    grid_values = values[grid.order]
    supports2 = supports**2
    inverse_two_var = 1.0 / (2 * sigmas[ascending] ** 2)

    # chunks fixed by the number of points, not of threads: each chunk's sums, added in
    # chunk order, make the same map for any number of threads
    n = len(points)
    chunks = np.linspace(0, n, min(MAX_CHUNKS, max(1, n // MIN_ROWS_PER_CHUNK)) + 1)
    chunks = chunks.round().astype(np.int64)

    # read-only views: the grid helpers are then compiled once for every caller (read_only)
    arrays = tuple(read_only(a) for a in (grid.points, grid_values, grid.keys, grid.table,
                                          grid.origin, grid.dims))
    scales = tuple(read_only(a) for a in (supports2, inverse_two_var))

    def block(start: int, stop: int) -> list[tuple[int, np.ndarray, np.ndarray]]:
        return [(int(first), *_gaussian_pair_sums(*arrays, grid.cell, first, last, *scales))
                for first, last in itertools.pairwise(chunks) if start <= first < stop]

    weight_sums = np.zeros((n, len(sigmas)))
    value_sums = np.zeros((n, len(sigmas)))
    for part in over_row_blocks(n, block):
        for first, chunk_weights, chunk_values in part:
            weight_sums[first:first + len(chunk_weights)] += chunk_weights
            value_sums[first:first + len(chunk_values)] += chunk_values
    averages = np.empty_like(weight_sums)
    averages[grid.order[:, None], ascending[None, :]] = value_sums / weight_sums
    return averages


def gaussian_weighted_average(
    points: np.ndarray, values: np.ndarray, sigma: float, cutoff: float = 2.0
) -> np.ndarray:
    """(N,) :func:`gaussian_weighted_averages` at the one scale ``sigma`` (point units)."""
    if not sigma > 0:
        raise ValueError(f"sigma: must be positive, got {sigma}")
    return gaussian_weighted_averages(points, values, np.array([sigma]), cutoff)[:, 0]


@dataclass(frozen=True)
class SimplifiedMesh:
    """A mesh after vertex clustering.

    Attributes
    ----------
    vertices : (Vs, 3) float64 array
        Mean position of each cluster.
    faces : (Fs, 3) int64 array
        Faces of the original mesh whose three corners fell into three
        different clusters, deduplicated.
    cluster : (V,) int64 array
        Simplified vertex of each original vertex.
    """

    vertices: np.ndarray
    faces: np.ndarray
    cluster: np.ndarray


def cluster_simplify(
    vertices: np.ndarray, faces: np.ndarray, target_vertices: int
) -> SimplifiedMesh:
    """Simplify a mesh to about ``target_vertices`` by uniform-grid vertex clustering.

    Rossignac & Borrel's clustering: vertices in the same cubic cell merge
    into their mean; faces that collapse are dropped. The cell side is
    ``sqrt(area / target_vertices)`` (a surface of that area crosses about
    ``target_vertices`` cells). It keeps the overall shape but not the
    manifoldness of the input; the result is used only for spectra.

    Parameters
    ----------
    vertices : (V, 3) float array
    faces : (F, 3) int array
    target_vertices : int
        Wanted number of vertices; no simplification when ``V`` is not larger.

    Returns
    -------
    SimplifiedMesh
    """
    if target_vertices < 4:
        raise ValueError(f"target_vertices: must be at least 4, got {target_vertices}")
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    if len(vertices) <= target_vertices:
        return SimplifiedMesh(vertices, faces, np.arange(len(vertices)))
    corners = vertices[faces]
    area = 0.5 * np.linalg.norm(
        np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1
    ).sum()
    cell = np.sqrt(area / target_vertices)
    keys = np.floor((vertices - vertices.min(axis=0)) / cell).astype(np.int64)
    cluster = _unique_rows(keys)[1]
    n_clusters = int(cluster.max()) + 1
    counts = np.bincount(cluster, minlength=n_clusters)[:, None]
    # each column summed in vertex order, as np.add.at would
    centres = np.column_stack([np.bincount(cluster, vertices[:, axis], minlength=n_clusters)
                               for axis in range(3)])
    centres /= counts
    merged = cluster[faces]
    a, b, c = merged.T
    merged = merged[(a != b) & (b != c) & (a != c)]
    first = _unique_rows(np.sort(merged, axis=1))[0]
    return SimplifiedMesh(centres, merged[np.sort(first)], cluster)
