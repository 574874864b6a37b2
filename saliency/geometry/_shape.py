"""One shape's geometry, computed lazily and once per parameter set.

:class:`ShapeGeometry` gives frames (:meth:`~ShapeGeometry.normalised`,
:meth:`~ShapeGeometry.transformed`, :meth:`~ShapeGeometry.subset`, each a
cached ``ShapeGeometry`` of its own), the k-d :meth:`~ShapeGeometry.tree`,
``knn``, ``nearest``, ``effective_radii``, ``radius_neighbourhoods``,
``pca``, oriented ``normals``, ``quadric_curvatures``, mesh
``mean_curvature``, ``density`` and ``point_set_fpfh`` (Tasse et al.'s
FPFH), ``triangle_areas``, ``vertex_areas``, ``surface_area`` (mesh, or the
point-cloud estimate), ``vertex_adjacency``, ``surface_adjacency`` /
``surface_graph`` (mesh edges, or the symmetrised k-nearest graph of a
cloud), ``patches`` and ``zernike_descriptors``. What two methods share is
computed once (PS and LS: the FPFH neighbourhoods and normals at 0.01 R).

Memory at 10^6 points: no list of more than :data:`KEPT_LIST_ENTRIES`
entries is kept. Longer k-nearest lists (CS's normals and FPFH there) are
made by chunks for the PCA and the orientation, and with 32-bit indices for
the FPFH, then dropped; kept lists that ``point_set_fpfh`` needs at several
``k`` come from one query of the largest (a prefix: ties are broken by
index, :func:`~saliency.geometry.tie_ordered_nearest`). Balls over that size are
made and reduced in blocks of centres
(:meth:`~ShapeGeometry.over_radius_neighbourhoods`), with the same values
either way. ``benchmarks/perf/bench_memory.py`` measures every bare-cloud
method in a fresh process against 2 GB.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any, TypeVar

import numpy as np
from scipy import sparse
from scipy.spatial import cKDTree

from saliency.geometry._areas import estimated_surface_area, triangle_areas, vertex_areas
from saliency.geometry._curvature import quadric_curvatures
from saliency.geometry._fpfh import MIN_DENSITY, PointSetDescriptors, density_neighbours, fpfh
from saliency.geometry._mesh import mean_curvature, vertex_adjacency
from saliency.geometry._neighbour_search import ball_counts
from saliency.geometry._neighbourhoods import (
    KNN_QUERY_ENTRIES,
    RADIUS_SLACK,
    Neighbourhoods,
    ball_neighbourhoods,
    effective_radii,
    entry_blocks,
    knn_neighbourhoods,
    neighbourhood_grid,
    tie_ordered_nearest,
)
from saliency.geometry._normals import edge_index_type, orient_normals, pca_frames
from saliency.geometry._patches import over_segment
from saliency.geometry._points import bounding_radius, validate_faces, validate_points
from saliency.geometry._surface_graph import knn_adjacency, surface_graph
from saliency.geometry._zernike import zernike_descriptors

T = TypeVar("T")

SURFACE_NEIGHBOURS = 8
"""Nearest others joined to each point in the surface graph of a bare point cloud."""
KEPT_LIST_ENTRIES = 1 << 24
"""Largest k-nearest list (points x neighbours) the normals and FPFH keep (134 MB of indices)."""


def _read_only(value: Any) -> Any:
    """Make the arrays of a cached value read-only, so that no caller can change what others get."""
    if isinstance(value, np.ndarray):
        value.setflags(write=False)
    elif isinstance(value, tuple):
        for item in value:
            _read_only(item)
    elif isinstance(value, Neighbourhoods | PointSetDescriptors):
        _read_only(tuple(vars(value).values()))
    return value


class ShapeGeometry:
    """The geometry of one shape (a point set, optionally with triangles over it).

    Every quantity is computed on first request and kept, keyed on its
    parameters, so that several methods run on one shape share it: the
    benchmark runner builds one ``ShapeGeometry`` per model and hands it to
    every method. Cached arrays are read-only.

    Parameters
    ----------
    points : (N, 3) float array
        Coordinates, any units (validated with
        :func:`saliency.geometry.validate_points`).
    faces : (F, 3) int array, optional
        Triangles over ``points``.
    min_points : int
        Fewest points accepted.

    Attributes
    ----------
    points : (N, 3) float64 array, read-only
    faces : (F, 3) int64 array, read-only, or None
    """

    def __init__(self, points: np.ndarray, faces: np.ndarray | None = None, *,
                 min_points: int = 1):
        # a copy: the shape makes its arrays read-only, the caller's stay writable
        points = np.array(validate_points(points, min_points=min_points))
        self._set(points, validate_faces(faces, len(points)))

    def _set(self, points: np.ndarray, faces: np.ndarray | None) -> None:
        self.points = _read_only(points)
        self.faces = None if faces is None else _read_only(faces)
        self._cache: dict[tuple, Any] = {}

    @classmethod
    def _derived(cls, points: np.ndarray, faces: np.ndarray | None) -> ShapeGeometry:
        """A shape made from an already validated one (a rescaled copy, a subsample: new arrays)."""
        shape = cls.__new__(cls)
        shape._set(np.ascontiguousarray(points, dtype=np.float64), faces)
        return shape

    def __repr__(self) -> str:
        faces = "no faces" if self.faces is None else f"{len(self.faces)} faces"
        return f"ShapeGeometry({self.n_points} points, {faces}, {len(self._cache)} cached)"

    def _once(self, key: tuple, compute: Callable[[], T]) -> T:
        if key not in self._cache:
            self._cache[key] = _read_only(compute())
        return self._cache[key]

    @property
    def n_points(self) -> int:
        return len(self.points)

    def matches(self, points: np.ndarray, faces: np.ndarray | None) -> bool:
        """True when ``points`` and ``faces`` are this shape's (same values)."""
        points = np.asarray(points)
        same_faces = (faces is None) == (self.faces is None) and (
            faces is None or np.array_equal(np.asarray(faces), self.faces)
        )
        return points.shape == self.points.shape and np.array_equal(points, self.points) and (
            same_faces
        )

    # ------------------------------------------------------------------ frames
    def transformed(self, origin: np.ndarray, unit: float) -> ShapeGeometry:
        """The shape in another frame, ``(points - origin) / unit``, same faces.

        The result caches its own quantities and is itself cached here, so
        methods that work in the same frame share them.

        Parameters
        ----------
        origin : (3,) float array, point units
        unit : float
            Length of the new unit, in point units (> 0).
        """
        origin = np.asarray(origin, dtype=np.float64)
        if origin.shape != (3,) or not (np.isfinite(unit) and unit > 0):
            raise ValueError(f"transformed: expected a 3-vector origin and a unit > 0, got "
                             f"{origin!r} and {unit!r}")
        key = ("transformed", origin.tobytes(), float(unit))
        return self._once(key, lambda: self._derived((self.points - origin) / unit, self.faces))

    def normalised(self) -> ShapeGeometry:
        """The shape centred on its centroid and divided by its bounding radius ``R``.

        Exactly :func:`saliency.geometry.normalise_scale`; ``R`` is
        :meth:`bounding_radius`.
        """
        return self.transformed(self.points.mean(axis=0), self.bounding_radius())

    def bounding_radius(self) -> float:
        """Largest distance from the centroid, ``R`` (see :func:`bounding_radius`)."""
        return self._once(("bounding_radius",), lambda: bounding_radius(self.points))

    def subset(self, indices: np.ndarray) -> ShapeGeometry:
        """The points ``points[indices]`` as a shape of their own (no faces), cached by indices."""
        indices = np.asarray(indices, dtype=np.int64)
        key = ("subset", indices.tobytes())
        return self._once(key, lambda: self._derived(self.points[indices], None))

    # ---------------------------------------------------------- neighbourhoods
    def tree(self) -> cKDTree:
        """k-d tree over the points."""
        return self._once(("tree",), lambda: cKDTree(self.points))

    def knn(self, k: int) -> Neighbourhoods:
        """Each point with its ``k`` nearest others (see :func:`knn_neighbourhoods`)."""
        k = int(k)
        return self._once(("knn", k), lambda: knn_neighbourhoods(self.points, k, tree=self.tree()))

    def effective_radii(self, radius: float, k_min: int = 8) -> np.ndarray:
        """(N,) ``max(radius, distance to the k_min-th nearest other point)``, point units."""
        key = ("effective_radii", float(radius), int(k_min))
        return self._once(key, lambda: effective_radii(self.points, float(radius), int(k_min)))

    def radius_neighbourhoods(self, radius: float, k_min: int = 8) -> Neighbourhoods:
        """Every point's ball of radius :meth:`effective_radii` (docs/PROTOCOL.md §1 step 1)."""
        key = ("radius_neighbourhoods", float(radius), int(k_min))
        return self._once(key, lambda: ball_neighbourhoods(
            self.points, self.effective_radii(radius, k_min)))

    def over_radius_neighbourhoods(self, radius: float, reduce: Callable[[Neighbourhoods], T],
                                   k_min: int = 8) -> T:
        """``reduce(self.radius_neighbourhoods(radius, k_min))``, in blocks when the balls are many.

        When all the balls together hold more than :data:`KEPT_LIST_ENTRIES`
        entries, they are made and reduced in blocks of consecutive centres of
        about that many entries, and not kept; else they are kept as
        :meth:`radius_neighbourhoods`. The values are the same either way: a
        block's balls are found on the grid of the whole set, so their members
        come in the same order. **[choice]** at 10^6 points a ball of 0.05 R
        holds ~900 points (the Zernike descriptors' 7 GB of indices).

        Parameters
        ----------
        radius : float
            Base radius, point units (see :meth:`effective_radii`).
        reduce : callable
            Neighbourhoods of ``M`` consecutive centres -> an ``(M, ...)``
            array whose row ``i`` depends on ball ``i`` only (a per-row kernel).
        k_min : int
            Fewest neighbours besides the centre.
        """
        key = ("radius_neighbourhoods", float(radius), int(k_min))
        if key in self._cache:
            return reduce(self._cache[key])
        radii = self.effective_radii(radius, k_min)
        grid = neighbourhood_grid(self.points, radii)  # what ball_neighbourhoods would build
        sizes = ball_counts(grid, self.points, radii * RADIUS_SLACK)
        if int(sizes.sum()) <= KEPT_LIST_ENTRIES:
            return reduce(self._once(key, lambda: ball_neighbourhoods(
                self.points, radii, grid=grid, sizes=sizes)))
        parts = []
        for start, stop in entry_blocks(sizes, KEPT_LIST_ENTRIES):
            centres = np.arange(start, stop, dtype=np.int64)
            parts.append(reduce(ball_neighbourhoods(self.points, radii[start:stop],
                                                    centres=centres, grid=grid,
                                                    sizes=sizes[start:stop])))
        return np.concatenate(parts)

    def nearest(self, k: int) -> np.ndarray:
        """(N, k) int64: the ``k`` nearest other points of every point, nearest first."""
        k = int(k)
        return self.knn(k).indices.reshape(self.n_points, k + 1)[:, 1:]

    # ------------------------------------------------------ frames and normals
    def pca(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """PCA of every point's ``k``-nearest neighbourhood (:func:`saliency.geometry.pca_frames`).

        Returns
        -------
        means : (N, 3), eigenvalues : (N, 3) ascending, eigenvectors : (N, 3, 3)
            Column 0 of the eigenvectors is the unoriented normal.
        """
        k = int(k)

        def compute() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            if self._keeps_knn(k):
                return pca_frames(self.points, self.knn(k))
            # too many neighbours to keep: each chunk's are found, used and dropped
            parts = [pca_frames(self.points, hoods) for hoods in self._knn_chunks(k)]
            return tuple(np.concatenate(column) for column in zip(*parts, strict=True))

        return self._kept_if_small(("pca", k), k, compute)

    def normals(self, k: int, orientation_k: int = 10) -> np.ndarray:
        """(N, 3) unit PCA normals over ``k`` nearest neighbours, oriented consistently.

        Orientation (:func:`saliency.geometry.orient_normals`) runs over the
        graph of each point's ``orientation_k`` nearest others. The
        neighbourhoods and the PCA are kept for other requests unless their
        lists exceed :data:`KEPT_LIST_ENTRIES` (see :meth:`_kept_if_small`).
        """
        k, orientation_k = int(k), min(int(orientation_k), self.n_points - 1)

        def compute() -> np.ndarray:
            frames = self.pca(k)[2]
            unoriented = np.ascontiguousarray(frames[:, :, 0])
            del frames  # the (N, 3, 3) eigenvectors, when not kept
            # the orientation graph in 32 bits, so that a list not kept is freed before the sort
            neighbours = self._knn_kept_if_small(orientation_k).indices.reshape(
                self.n_points, orientation_k + 1)[:, 1:].astype(edge_index_type(self.n_points))
            return orient_normals(self.points, unoriented, neighbours=neighbours)

        return self._once(("normals", k, orientation_k), compute)

    def _kept_if_small(self, key: tuple, k: int, compute: Callable[[], T]) -> T:
        """``self._once(key, compute)`` for a quantity of ``k + 1`` entries a point, but not
        kept when that exceeds :data:`KEPT_LIST_ENTRIES` (unless already kept).

        **[choice]** on SHREC meshes the lists are shared by PS, LS and CS;
        at 10^6 points a k-nearest list at 0.01 R (37 entries a point) takes
        0.3 GB, its PCA 0.1 GB: there they are made for each use and dropped,
        which keeps a method under 2 GB (same values, recomputed on a second use).
        """
        if key in self._cache or self.n_points * (k + 1) <= KEPT_LIST_ENTRIES:
            return self._once(key, compute)
        return _read_only(compute())

    def _keeps_knn(self, k: int) -> bool:
        """Whether the ``k``-nearest lists of every point are kept (small enough, or kept)."""
        return ("knn", int(k)) in self._cache or self.n_points * (k + 1) <= KEPT_LIST_ENTRIES

    def _knn_kept_if_small(self, k: int) -> Neighbourhoods:
        """:meth:`knn`; beyond :data:`KEPT_LIST_ENTRIES` entries made by chunks, with 32-bit
        indices, and not kept (at 10^6 points CS's FPFH lists hold ~120 entries a point:
        1 GB in int64)."""
        k = int(k)
        return self.knn(k) if self._keeps_knn(k) else _read_only(self._transient_knn(k))

    def _nested_knn(self, ks: list[int]) -> None:
        """Keep :meth:`knn` for every ``k`` of ``ks`` (those small enough to keep), from one
        query of the largest.

        The lists of :func:`tie_ordered_nearest` are prefixes of one order,
        so the ``k + 1`` nearest of a point are the first ``k + 1`` of its
        larger list: the same indices as a query for ``k``, and the same
        radii (each pair's distance is computed the same way).
        """
        ks = sorted({int(k) for k in ks if 1 <= k < self.n_points
                     and ("knn", int(k)) not in self._cache and self._keeps_knn(int(k))})
        if len(ks) < 2:
            return
        largest = ks[-1]
        indices = np.empty((self.n_points, largest + 1), dtype=np.int64)
        radii = {k: np.empty(self.n_points) for k in ks}
        for hoods, distances in self._knn_chunks(largest, with_distances=True):
            rows = hoods.centres
            indices[rows] = hoods.indices.reshape(len(rows), largest + 1)
            for k in ks:
                radii[k][rows] = distances[:, :k + 1].max(axis=1)
        for k in ks:
            kept = indices if k == largest else indices[:, :k + 1].copy()
            self._once(("knn", k), lambda kept=kept, k=k: Neighbourhoods(
                indptr=np.arange(0, self.n_points * (k + 1) + 1, k + 1, dtype=np.int64),
                indices=kept.ravel(), radii=radii[k], centres=np.arange(self.n_points,
                                                                        dtype=np.int64)))

    def _knn_chunks(self, k: int, dtype: type = np.int64, *, with_distances: bool = False
                    ) -> Iterator[Any]:
        """:meth:`knn` in consecutive chunks of centres (each chunk's lists, the same as
        :meth:`knn`'s: each query is answered on its own); with their ``(M, k + 1)``
        distances as well when ``with_distances``."""
        step = max(1, KNN_QUERY_ENTRIES // (k + 1))
        for start in range(0, self.n_points, step):
            stop = min(start + step, self.n_points)
            distances, neighbours = tie_ordered_nearest(
                self.tree(), self.points[start:stop], k + 1, own=np.arange(start, stop))
            hoods = Neighbourhoods(
                indptr=np.arange(0, (stop - start) * (k + 1) + 1, k + 1, dtype=np.int64),
                indices=neighbours.astype(dtype).ravel(), radii=distances.max(axis=1),
                centres=np.arange(start, stop, dtype=np.int64))
            yield (hoods, distances) if with_distances else hoods

    def _transient_knn(self, k: int) -> Neighbourhoods:
        """:meth:`knn` with 32-bit indices (while they fit), made by chunks."""
        dtype = np.int32 if self.n_points < 2**31 else np.int64
        indices = np.empty(self.n_points * (k + 1), dtype=dtype)
        radii = np.empty(self.n_points)
        for hoods in self._knn_chunks(k, dtype):
            rows = hoods.centres
            indices[rows[0] * (k + 1):(rows[-1] + 1) * (k + 1)] = hoods.indices
            radii[rows] = hoods.radii
        return Neighbourhoods(
            indptr=np.arange(0, self.n_points * (k + 1) + 1, k + 1, dtype=np.int64),
            indices=indices, radii=radii, centres=np.arange(self.n_points, dtype=np.int64))

    # --------------------------------------------------------------- curvature
    def quadric_curvatures(self, radius: float, k_min: int = 8) -> tuple[np.ndarray, np.ndarray]:
        """Gaussian and mean curvature of quadric fits over :meth:`radius_neighbourhoods`.

        See :func:`saliency.geometry.quadric_curvatures`; the frames are the
        PCA frames of the same neighbourhoods (the sign of the mean
        curvature follows their unoriented normals).

        Returns
        -------
        gaussian : (N,) float64, 1 / units²
        mean : (N,) float64, 1 / units
        """
        def compute() -> tuple[np.ndarray, np.ndarray]:
            hoods = self.radius_neighbourhoods(radius, k_min)
            return quadric_curvatures(self.points, hoods, pca_frames(self.points, hoods)[2])

        return self._once(("quadric_curvatures", float(radius), int(k_min)), compute)

    # -------------------------------------------------------------------- FPFH
    def density(self, radius: float) -> tuple[int, float]:
        """Tasse et al.'s neighbourhood size at ``radius`` (see :func:`density_neighbours`).

        Returns
        -------
        n : int
            Mean number of other points within the (grown) radius.
        radius : float
            The radius that gave it, point units.
        """
        radius = float(radius)
        return self._once(("density", radius),
                          lambda: density_neighbours(self.tree(), self.points, radius))

    def point_set_fpfh(self, radius: float, absolute: bool = True) -> PointSetDescriptors:
        """Normals and FPFH from the points alone, as Tasse et al.'s ``generate_pcl_saliency``.

        ``n`` = :meth:`density` at ``radius``; normals by PCA over the ``n``
        nearest points (the point included), oriented over ``min(n, 30)``
        neighbours; FPFH (:func:`saliency.geometry.fpfh`) over the
        ``int(1.2 n)`` nearest points (at most all). Normals and
        neighbourhoods are shared by every ``absolute`` at one radius.

        Parameters
        ----------
        radius : float
            In point units.
        absolute : bool
            Absolute pair features (Tasse et al.'s ``computeCustomFPFHs``).

        Raises
        ------
        ValueError
            Too few points for the neighbourhoods, or a radius that is not positive.
        """
        if self.n_points <= MIN_DENSITY:
            raise ValueError(
                f"points: {self.n_points} points are too few for FPFH neighbourhoods "
                f"(at least {MIN_DENSITY + 1} needed)"
            )
        if not (np.isfinite(radius) and radius > 0):
            raise ValueError(f"radius: expected a positive length, got {radius!r}")

        def compute() -> PointSetDescriptors:
            n, grown = self.density(radius)
            k_fpfh = min(int(1.2 * n), self.n_points)
            # the three k-nearest lists (PCA, orientation, FPFH) from one query where they nest
            self._nested_knn([n - 1, min(n, 30, self.n_points - 1), k_fpfh - 1])
            normals = self.normals(n - 1, orientation_k=min(n, 30))
            descriptors = fpfh(self.points, normals, self._knn_kept_if_small(k_fpfh - 1),
                               absolute=absolute)
            return PointSetDescriptors(descriptors=descriptors, normals=normals,
                                       n_neighbours=n, radius=grown)

        return self._once(("point_set_fpfh", float(radius), bool(absolute)), compute)

    # ------------------------------------------------------------------- areas
    def triangle_areas(self) -> np.ndarray:
        """(F,) area of every triangle, squared point units."""
        return self._once(("triangle_areas",),
                          lambda: triangle_areas(self.points, self._require_faces()))

    def vertex_areas(self) -> np.ndarray:
        """(N,) barycentric area of every point (a third of its triangles')."""
        return self._once(("vertex_areas",), lambda: vertex_areas(
            self._require_faces(), self.triangle_areas(), self.n_points))

    def surface_area(self) -> float:
        """Total area: the sum of the triangles, or the point-cloud estimate without faces."""
        if self.faces is not None:
            return self._once(("surface_area",), lambda: float(self.triangle_areas().sum()))
        return self._once(("surface_area",),
                          lambda: estimated_surface_area(self.points, tree=self.tree()))

    # -------------------------------------------------------------------- mesh
    def _require_faces(self) -> np.ndarray:
        if self.faces is None:
            raise ValueError("faces: this quantity needs a triangle mesh, but the shape has none")
        return self.faces

    def vertex_adjacency(self) -> sparse.csr_matrix:
        """(N, N) 0/1 matrix of mesh edges (1-ring neighbours, no diagonal)."""
        return self._once(("vertex_adjacency",),
                          lambda: vertex_adjacency(self._require_faces(), self.n_points))

    def mean_curvature(self) -> np.ndarray:
        """(N,) signed mesh mean curvature (:func:`saliency.geometry.mean_curvature`), 1 / units."""
        return self._once(("mean_curvature",),
                          lambda: mean_curvature(self.points, self._require_faces()))

    # ----------------------------------------------------- patches, descriptors
    def surface_adjacency(self, k: int = SURFACE_NEIGHBOURS) -> sparse.csr_matrix:
        """(N, N) 0/1 surface graph: the mesh edges, or on a bare cloud the symmetrised ``k``-NN.

        ``k`` is used only without faces (:func:`saliency.geometry.knn_adjacency`).
        """
        if self.faces is not None and len(self.faces):
            return self.vertex_adjacency()
        k = min(int(k), self.n_points - 1)
        return self._once(("knn_adjacency", k), lambda: knn_adjacency(self.nearest(k)))

    def surface_graph(self, k: int = SURFACE_NEIGHBOURS) -> sparse.csr_matrix:
        """:meth:`surface_adjacency` with each edge weighted by its length (point units).

        Not joined: a mesh or cloud in several parts gives a graph in several
        parts (:func:`saliency.geometry.surface_graph`).
        """
        key = ("surface_graph", None if self.faces is not None and len(self.faces) else int(k))
        return self._once(key, lambda: surface_graph(self.points, self.surface_adjacency(k)))

    def patches(self, count: int, k: int = SURFACE_NEIGHBOURS) -> np.ndarray:
        """(N,) int64 labels of about ``count`` connected patches (:func:`over_segment`).

        Grown on :meth:`surface_graph`; ``count`` is capped at the number of points.
        """
        count = max(1, min(int(count), self.n_points))
        key = ("patches", count, None if self.faces is not None and len(self.faces) else int(k))
        return self._once(key, lambda: over_segment(self.points, self.surface_graph(k), count))

    def zernike_descriptors(self, radius: float, order: int = 6, grid: int = 16,
                            k_min: int = 8) -> np.ndarray:
        """(N, M) Zernike height-map descriptors over :meth:`radius_neighbourhoods`.

        See :func:`saliency.geometry.zernike_descriptors`; ``radius`` in point units.
        """
        key = ("zernike_descriptors", float(radius), int(order), int(grid), int(k_min))
        return self._once(key, lambda: self.over_radius_neighbourhoods(
            radius, lambda hoods: zernike_descriptors(self.points, hoods, int(order), int(grid)),
            k_min))
