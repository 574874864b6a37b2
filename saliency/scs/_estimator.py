"""SCS: point-cloud saliency by local sparse coding (Leal et al., DYNA 2019; docs/PROTOCOL.md §1).

Each point's neighbourhood descriptor is sparse-coded over the descriptors of
its surrounding neighbourhoods; the neighbourhood is salient when that code
is long (many atoms, ``S_M``) and poor (large residual, ``S_l``). The two
codelengths are min–max normalised, fused, and accumulated onto the points.

Everything is vectorised over neighbourhoods (numba kernels over CSR lists);
neighbourhoods are processed in chunks of ``chunk_size`` centres so that the
memory stays bounded on 10^6 points, with one search grid for the whole
cloud. Points are renumbered in grid-cell order internally (for memory
locality) and every output is returned in the input order.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from functools import cached_property
from numbers import Integral, Real
from typing import Any, ClassVar

import numpy as np

from saliency.base import SaliencyMethod, minmax
from saliency.geometry import (
    RADIUS_SLACK,
    Neighbourhoods,
    PointGrid,
    ShapeGeometry,
    ball_counts,
    ball_neighbourhoods,
    bounding_radius,
    canonical_order,
    floored_balls,
    floored_grid,
    in_cell_order,
    normalise_scale,
    orient_normals,
    pca_frames,
    quadric_curvatures,
)
from saliency.params import Interval, Options, ParameterConstraints
from saliency.scs._adaptive_radius import adaptive_radii
from saliency.scs._features import FEATURE_SCALINGS, global_rarity, scale_channels
from saliency.scs._sparse_coding import RESIDUALS, SOLVERS, codelengths, sparse_codes
from saliency.scs._surrounding import (
    nearest_value_first,
    ray_count,
    ray_starts_and_centres,
    unique_atoms,
)

SCALES = ("bounding_radius", "none")
FUSIONS = ("product", "sum", "max", "min", "sparsity")
ACCUMULATIONS = ("sum", "mean")
RADIUS_RULES = ("knn_floor", "adaptive")
ATOM_NORMS = ("none", "l2")
# parameters that only change the codes or what is done with them: a sweep over
# them reuses features, descriptors and dictionaries
CODE_PARAMS = frozenset({"lam", "solver", "fusion", "accumulate", "code_tolerance",
                         "residual"})
# neighbours per point in the normal-orientation graph (the k_min floor may give fewer)
ORIENTATION_NEIGHBOURS = 10


def fuse_codelengths(
    model_codelength: np.ndarray, data_codelength: np.ndarray, fusion: str = "product"
) -> np.ndarray:
    """Neighbourhood saliency ``S_T = 𝒩(S_M) ∘ 𝒩(S_l)`` (eq. 10).

    Parameters
    ----------
    model_codelength : (M,) array, ``S_M``
    data_codelength : (M,) array, ``S_l``
    fusion : {"product", "sum", "max", "min", "sparsity"}
        ``∘``; ``"product"`` is the paper's default; ``"sparsity"`` is
        ``𝒩(S_M)`` alone (Li et al., the paper's Fig. 4 ablation).
        ``𝒩`` is min–max normalisation over all neighbourhoods (a constant
        array becomes 0).

    Returns
    -------
    (M,) float64 array
    """
    model = minmax(model_codelength)
    if fusion == "sparsity":
        return model
    data = minmax(data_codelength)
    if fusion == "product":
        return model * data
    if fusion == "sum":
        return model + data
    if fusion == "max":
        return np.maximum(model, data)
    if fusion == "min":
        return np.minimum(model, data)
    raise ValueError(f"fusion: unknown operator {fusion!r}; expected one of {', '.join(FUSIONS)}")


class NeighbourhoodChunks:
    """The neighbourhoods of every point, built chunk by chunk from one search grid.

    With a single chunk the lists are built once and kept; with several they
    are rebuilt on every pass, so that only one chunk's lists are in memory.

    Parameters
    ----------
    points : (N, 3) float array
    radii : (N,) float array
        Effective radius of every point's neighbourhood, point units.
    grid : PointGrid
        Search grid over ``points``.
    chunk_size : int
        Centres per chunk.
    """

    def __init__(self, points: np.ndarray, radii: np.ndarray, grid: PointGrid, chunk_size: int):
        self.points = points
        self.radii = radii
        self.grid = grid
        n = len(points)
        self.bounds = [(s, min(s + chunk_size, n)) for s in range(0, n, chunk_size)]
        self._kept: Neighbourhoods | None = None
        # sizes are counted on the first pass and reused by the later ones
        self._sizes = np.full(n, -1, dtype=np.int64)

    @classmethod
    def floored(
        cls, points: np.ndarray, radius: float, k_min: int, grid: PointGrid, chunk_size: int,
        nearest: int = 0,
    ) -> tuple[NeighbourhoodChunks, np.ndarray]:
        """Balls of radius ``r_i = max(radius, k_min-th neighbour distance)`` (the knn floor).

        The radii, the ball sizes, the nearest members and (with a single
        chunk) the members come from one scan
        (:func:`saliency.geometry.floored_balls`).

        Parameters
        ----------
        points : (N, 3) float array, the points of ``grid`` in its cell order
        radius : float
            Base radius, point units.
        k_min : int
            Fewest neighbours besides the centre.
        grid : PointGrid
        chunk_size : int
        nearest : int
            How many nearest members of each ball to list (centre excluded).

        Returns
        -------
        hoods : NeighbourhoodChunks
        nearest : (N, nearest) int64 array, as :meth:`Neighbourhoods.nearest`.
        """
        single = chunk_size >= len(points)
        centres = np.arange(len(points), dtype=np.int64)
        # the centre is a grid point at distance 0: the (k_min + 1)-th is its k_min-th neighbour
        kth, indptr, indices, closest = floored_balls(
            grid, points, k_min + 1, radius, RADIUS_SLACK, members=single, nearest=nearest,
            own=centres)
        hoods = cls(points, np.maximum(radius, kth), grid, chunk_size)
        hoods._sizes = np.diff(indptr)
        if single:
            hoods._kept = Neighbourhoods(indptr=indptr, indices=indices, radii=hoods.radii,
                                         centres=centres)
        return hoods, closest

    def __iter__(self) -> Iterator[tuple[int, int, Neighbourhoods]]:
        for start, stop in self.bounds:
            if self._kept is not None:
                yield start, stop, self._kept
                continue
            radii = self.radii[start:stop]
            sizes = self._sizes[start:stop]
            unknown = np.flatnonzero(sizes < 0)
            if len(unknown):
                sizes[unknown] = ball_counts(
                    self.grid, self.points[start + unknown], radii[unknown] * RADIUS_SLACK
                )
            hoods = ball_neighbourhoods(self.points, radii, centres=np.arange(start, stop),
                                        grid=self.grid, sizes=sizes)
            if len(self.bounds) == 1:
                self._kept = hoods
            yield start, stop, hoods

    def accumulate(self, values: np.ndarray, mode: str = "sum") -> np.ndarray:
        """Point saliency from neighbourhood saliency (docs/PROTOCOL.md §1 step 6).

        Parameters
        ----------
        values : (N, C) float array
            ``C`` neighbourhood maps (one value per neighbourhood, i.e. per centre).
        mode : {"sum", "mean"}
            Sum over the neighbourhoods containing each point (the paper's
            "accumulation", default), or their mean.

        Returns
        -------
        (N, C) float64 array, not normalised.
        """
        if mode not in ACCUMULATIONS:
            raise ValueError(
                f"accumulate: unknown mode {mode!r}; expected one of {', '.join(ACCUMULATIONS)}"
            )
        n = len(self.points)
        total = np.zeros((n, values.shape[1]))
        memberships = np.zeros(n)
        for start, stop, hoods in self:
            for column in range(values.shape[1]):
                total[:, column] += hoods.scatter_sum(values[start:stop, column], n)
            if mode == "mean":
                memberships += hoods.scatter_sum(np.ones(stop - start), n)
        if mode == "mean":
            total /= memberships[:, None]
        return total


@dataclass
class _Dictionaries:
    """Everything before the sparse codes, in cell order (see the module docstring)."""

    order: np.ndarray
    scale: float
    radii: np.ndarray
    normals: np.ndarray
    gaussian: np.ndarray
    features: np.ndarray
    descriptors: np.ndarray
    coding: np.ndarray
    atoms: np.ndarray
    n_atoms: np.ndarray
    hoods: NeighbourhoodChunks

    @cached_property
    def input_rows(self) -> np.ndarray:
        """(N,) the row (in cell order) of every input point: the inverse of ``order``."""
        rows = np.empty_like(self.order)
        rows[self.order] = np.arange(len(self.order))
        return rows

    def in_input_order(self, values: np.ndarray) -> np.ndarray:
        """``values`` (one row per point, in cell order) in input order."""
        return np.take(values, self.input_rows, axis=0)

    def dictionaries(self, start: int, stop: int) -> np.ndarray:
        """(stop - start, R, 5) atoms (surrounding descriptors in coding space), 0-padded."""
        # index -1 (padding) picks the appended zero row
        padded = np.vstack([self.coding, np.zeros((1, self.coding.shape[1]))])
        # np.take: the same rows as fancy indexing, 2x faster here
        return np.take(padded, self.atoms[start:stop], axis=0)


def unit_rows(values: np.ndarray) -> np.ndarray:
    """Every row divided by its Euclidean norm (a zero row stays zero).

    Parameters
    ----------
    values : (N, C) float array

    Returns
    -------
    (N, C) float64 array
    """
    norms = np.linalg.norm(values, axis=1, keepdims=True)
    return np.divide(values, norms, out=np.zeros_like(values, dtype=np.float64),
                     where=norms > 0)


class SparseCodingSaliency(SaliencyMethod):
    """SCS, the paper's method, on any point cloud (docs/PROTOCOL.md §1).

    Parameters (**[choice]** = the paper is silent)
    ----------
    The defaults of the paper's open readings (``radius_rule``, ``radius``,
    ``k_min``, ``feature_scaling``, ``atom_norm``) are set by the study in
    ``reports/scs_readings/`` (``python -m benchmarks.studies.scs_readings``): unit-L2
    coding of min–max scaled features (the normal's components scaled
    jointly) with the L2 residual, over neighbourhoods of at least 30 points;
    of the readings within 1.5x the first build's cost, stable under the
    paper's Fig. 9 noise and rotation invariant, the best in AUC. The first
    build, docs/PROTOCOL.md §1 read literally, is ``radius_rule="knn_floor",
    radius=0.02, k_min=8, feature_scaling="raw", atom_norm="none",
    residual="l1"``
    (:data:`benchmarks.studies.scs_readings.FIRST_BUILD`). ``lam`` and ``fusion``
    are the paper's.

    scale : {"bounding_radius", "none"}
        **[choice]** Centre the cloud and divide by its bounding radius ``R``
        first (default), or keep input units (curvature and ``d`` then carry
        them). Neighbourhood radii are a fraction of ``R`` either way.
    radius_rule : {"knn_floor", "adaptive"}
        **[choice]** How each neighbourhood's radius ``r_i`` is set.
        ``"knn_floor"`` (docs/PROTOCOL.md §1 step 1, the first build):
        ``r_i = max(radius, distance to the k_min-th nearest)``.
        ``"adaptive"``: from noise, density and curvature after Mitra,
        Nguyen & Guibas 2004 (:mod:`saliency.scs._adaptive_radius`), between the
        ``k_min``-th and the ``max_neighbours``-th nearest, at most
        ``max_radius``; ``radius`` is then unused.
    radius : float
        **[choice]** Base neighbourhood radius ``r`` as a fraction of ``R``
        (``"knn_floor"``).
    k_min : int
        **[choice]** Every neighbourhood holds at least ``k_min`` points
        besides its centre (30; the first build had 8, and a 5-term quadric
        fitted to 9 points measures the noise more than the curvature).
    max_neighbours : int
        Largest neighbourhood of the ``"adaptive"`` rule, in points besides
        the centre (keeps the cost linear on dense clouds).
    max_radius : float
        Largest radius of the ``"adaptive"`` rule, fraction of ``R``.
    theta : float
        **[choice]** Angle between tangent-plane rays, degrees (30 → 12 atoms).
    ring : float
        Marks at ``ring · r_i`` along the rays (the paper's 1-ring).
    lam : float
        ``λ`` of eq. 9, ``|x - Dα|²₂ + λ|α|₁`` (0.9, the paper's §4.1).
    fusion : {"product", "sum", "max", "min", "sparsity"}
        Operator ``∘`` of eq. 10 (see :func:`fuse_codelengths`).
    accumulate : {"sum", "mean"}
        **[choice]** Point saliency = sum (default) or mean of ``S_T`` over
        the neighbourhoods that contain the point.
    feature_scaling : {"raw", "minmax", "rank", "standard", "minmax_joint", "standard_joint"}
        **[choice]** Per-channel scaling of the point features (see
        :func:`saliency.scs._features.scale_channels`); ``d`` is computed from the
        scaled first four channels and then scaled the same way. The
        ``"_joint"`` modes (default ``"minmax_joint"``) scale the normal's
        three components by one map that turns with them
        (:func:`saliency.scs._features.scale_vectors`): the per-axis modes
        scale each component by its own range or spread, which a rotation
        changes, so that the codes and the map depend on the pose (the
        paper calls its features rotation invariant).
    atom_norm : {"none", "l2"}
        **[choice]** ``"none"`` codes the descriptors as they are (the first
        build). ``"l2"`` scales the signal and every atom to unit L2 norm
        before coding, as SPAMS' lasso is normally used (its dictionaries
        have unit columns); this is what makes the paper's "λ in (0, 1)"
        (Fig. 5) a meaningful range. The residual ``S_l`` is then measured
        in that unit space.
    atom_tolerance : float
        Atoms of one dictionary whose coding-space values agree to
        ``atom_tolerance`` times each channel's range over the cloud are one
        atom (kept once). Near-duplicates make the lasso ill-posed: which of
        two equal atoms it uses, and whether it uses both, is decided by
        round-off. 1e-6 merges what round-off separates (1e-12 relative)
        and nothing a real feature does.
    residual : {"l2", "l1"}
        **[choice]** Norm of the data codelength ``S_l = |F̄_i - Dα̂|``. The
        paper writes L1 ("more robust") and calls its method rotation
        invariant; the two cannot both hold, since a rotation of the normal
        channels changes an L1 norm. ``"l2"`` (default) keeps the
        invariance the paper claims and is the norm of the lasso's own
        data term (eq. 9); ``"l1"`` is the paper's text (the first build).
    code_tolerance : float
        ``S_M = |α|₀`` counts the coefficients with ``|α_k| > code_tolerance
        · max_j |α_j|``: a threshold relative to the code's own scale, so
        that an atom that enters the lasso path within round-off of ``λ``
        does not count.
    solver : {"batched", "lars", "spams"}
        Lasso backend (see :mod:`saliency.scs._sparse_coding`); all give the
        same codes, ``"batched"`` is orders of magnitude faster.
    chunk_size : int
        Neighbourhoods processed together (bounds the memory).

    Attributes (after :meth:`compute`, all in the input order)
    ----------
    scale_ : float
        ``R`` of the input (input units).
    radii_ : (N,) effective neighbourhood radius ``r_i`` (units after scaling).
    normals_ : (N, 3) oriented unit normals.
    gaussian_curvature_ : (N,) quadric Gaussian curvature.
    features_ : (N, 5) point features ``(nx, ny, nz, K, d)`` after scaling.
    descriptors_ : (N, 5) neighbourhood descriptors ``F̄_i`` (eq. 5).
    atoms_ : (N, R) indices of the surrounding-neighbourhood centres (distinct,
        then -1 padding); ``n_atoms_`` (N,) how many.
    codes_ : (N, R) sparse codes ``α̂`` (eq. 9), aligned with ``atoms_``.
    model_codelength_ : (N,) ``S_M = |α̂|₀``.
    data_codelength_ : (N,) ``S_l = |F̄_i - Dα̂|`` (norm: ``residual``).
    neighbourhood_saliency_ : (N,) ``S_T`` (eq. 10).

    Notes
    -----
    Rotation: the paper calls its features rotation invariant. With the
    defaults the map is, up to round-off. Rotating the cloud rotates the
    normals with it and the joint scaling keeps that, so the descriptors and
    atoms are transformed by one orthogonal map ``Q = diag(rotation, 1,
    1)`` (unit-L2 coding commutes with it); the L2 objective of eq. 9 is
    invariant, so the codes ``α̂`` and ``S_M`` are unchanged, and so is the
    L2 residual. Measured over 20 landmark dev meshes x 5 seeded random
    rotations (``reports/scs_readings/``): least Pearson r to the map of
    the unturned mesh 1 - 4e-12. The L1 residual is not invariant
    (``|Q r|₁ != |r|₁``), and the per-axis scalings (``"minmax"``, ``"rank"``,
    ``"standard"``) break even the code invariance: the previous default
    (``"minmax"``, ``"l1"``) gave r down to -0.61. The map is invariant to
    translation, to uniform scaling (with ``scale="bounding_radius"``) and
    to permutations of the input (it permutes with the points). It is not
    invariant to the sampling density: neighbourhoods of ``k_min`` points
    grow as the points thin out (a 1/4 subsample's map: median r 0.25 over
    the same 20 meshes, ``reports/scs_readings/``).
    """

    name = "scs"
    min_points = 4
    _parameter_constraints: ClassVar[ParameterConstraints] = {
        "scale": [Options(SCALES)],
        "radius_rule": [Options(RADIUS_RULES)],
        "radius": [Interval(Real, 0, None, closed="neither")],
        "k_min": [Interval(Integral, 1, None, closed="left")],
        "max_neighbours": [Interval(Integral, 1, None, closed="left")],
        "max_radius": [Interval(Real, 0, None, closed="neither")],
        "theta": [Interval(Real, 0, 180, closed="right")],
        "ring": [Interval(Real, 0, None, closed="neither")],
        "lam": [Interval(Real, 0, None, closed="left")],
        "fusion": [Options(FUSIONS)],
        "accumulate": [Options(ACCUMULATIONS)],
        "feature_scaling": [Options(FEATURE_SCALINGS)],
        "atom_norm": [Options(ATOM_NORMS)],
        "atom_tolerance": [Interval(Real, 0, 1, closed="left")],
        "code_tolerance": [Interval(Real, 0, 1, closed="left")],
        "residual": [Options(RESIDUALS)],
        "solver": [Options(SOLVERS)],
        "chunk_size": [Interval(Integral, 1, None, closed="left")],
    }

    def __init__(
        self,
        scale: str = "bounding_radius",
        radius_rule: str = "knn_floor",
        radius: float = 0.02,
        k_min: int = 30,
        max_neighbours: int = 64,
        max_radius: float = 0.1,
        theta: float = 30.0,
        ring: float = 1.0,
        lam: float = 0.9,
        fusion: str = "product",
        accumulate: str = "sum",
        feature_scaling: str = "minmax_joint",
        atom_norm: str = "l2",
        atom_tolerance: float = 1e-6,
        code_tolerance: float = 1e-6,
        residual: str = "l2",
        solver: str = "batched",
        chunk_size: int = 200_000,
    ):
        self.scale = scale
        self.radius_rule = radius_rule
        self.radius = radius
        self.k_min = k_min
        self.max_neighbours = max_neighbours
        self.max_radius = max_radius
        self.theta = theta
        self.ring = ring
        self.lam = lam
        self.fusion = fusion
        self.accumulate = accumulate
        self.feature_scaling = feature_scaling
        self.atom_norm = atom_norm
        self.atom_tolerance = atom_tolerance
        self.code_tolerance = code_tolerance
        self.residual = residual
        self.solver = solver
        self.chunk_size = chunk_size

    # ------------------------------------------------------------------ checks
    @staticmethod
    def _check_param_relations(params: dict[str, Any]) -> None:
        """What ``_parameter_constraints`` (one parameter at a time) cannot say."""
        if params["max_neighbours"] < params["k_min"]:
            raise ValueError(
                f"max_neighbours: {params['max_neighbours']} is below k_min = {params['k_min']}"
            )

    # ---------------------------------------------------------------- pipeline
    def _dictionaries(self, points: np.ndarray, params: dict[str, Any]) -> _Dictionaries:
        """Steps 0–3 of docs/PROTOCOL.md §1: everything the codes need."""
        k_min = int(params["k_min"])
        if len(points) < k_min + 1:
            raise ValueError(
                f"points: {len(points)} points, fewer than k_min + 1 = {k_min + 1} "
                "(a neighbourhood needs k_min neighbours besides its centre)"
            )
        canonical = canonical_order(points)
        points = points[canonical]
        if params["scale"] == "bounding_radius":
            points, scale = normalise_scale(points)
            unit = 1.0
        else:
            scale = bounding_radius(points)
            unit = scale
        base_radius = float(params["radius"]) * unit

        # one grid, its points renumbered in cell order: every ball lists its members in
        # increasing (cell-order) index, whatever the chunks
        cell_grid = floored_grid(points, base_radius, k_min + 1)
        order = canonical[cell_grid.order]
        grid = in_cell_order(cell_grid)
        local = grid.points
        chunk_size = int(params["chunk_size"])
        floored = params["radius_rule"] == "knn_floor"
        if floored:
            hoods, nearest = NeighbourhoodChunks.floored(
                local, base_radius, k_min, grid, chunk_size, ORIENTATION_NEIGHBOURS)
        else:
            radii = adaptive_radii(local, grid, k_min, int(params["max_neighbours"]),
                                   float(params["max_radius"]) * unit)
            hoods = NeighbourhoodChunks(local, radii, grid, chunk_size)
            nearest = np.empty((len(local), ORIENTATION_NEIGHBOURS), dtype=np.int64)
        radii = hoods.radii

        n = len(local)
        normals = np.empty((n, 3))
        gaussian = np.empty(n)
        surrounding = np.empty((n, ray_count(params["theta"])), dtype=np.int64)
        starts = np.empty(n, dtype=np.int64)
        for start, stop, chunk in hoods:
            _, _, frames = pca_frames(local, chunk)
            normals[start:stop] = frames[:, :, 0]
            gaussian[start:stop] = quadric_curvatures(local, chunk, frames)[0]
            starts[start:stop], surrounding[start:stop] = ray_starts_and_centres(
                local, chunk, frames, params["theta"], params["ring"]
            )
            if not floored:
                nearest[start:stop] = chunk.nearest(local, ORIENTATION_NEIGHBOURS)
        normals = orient_normals(local, normals, neighbours=nearest)

        scaling = params["feature_scaling"]
        # the normal's three components share one map under the "_joint" scalings
        first_four = scale_channels(np.column_stack([normals, gaussian]), scaling,
                                    vector_columns=3)
        local_means = np.empty((n, 4))
        for start, stop, chunk in hoods:
            local_means[start:stop] = chunk.mean(first_four)
        rarity = scale_channels(global_rarity(local_means, first_four.mean(axis=0)), scaling)
        mean_rarity = np.empty(n)
        for start, stop, chunk in hoods:
            mean_rarity[start:stop] = chunk.mean(rarity)
        descriptors = np.column_stack([local_means, mean_rarity])
        coding = descriptors if params["atom_norm"] == "none" else unit_rows(descriptors)
        # the ray order of an isotropic neighbourhood (start != 0) is undefined
        surrounding = nearest_value_first(surrounding, coding, coding, starts != 0)
        atoms, n_atoms = unique_atoms(surrounding, coding, float(params["atom_tolerance"]))
        return _Dictionaries(
            order=order, scale=scale, radii=radii, normals=normals, gaussian=gaussian,
            features=np.column_stack([first_four, rarity]),
            descriptors=descriptors, coding=coding, atoms=atoms, n_atoms=n_atoms, hoods=hoods,
        )

    @staticmethod
    def _codes(
        stage: _Dictionaries, lam: float, solver: str, code_tolerance: float, residual: str,
        chunk_size: int,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Steps 4–5: codes, ``S_M`` and ``S_l`` of every neighbourhood (cell order)."""
        n = len(stage.descriptors)
        codes = np.empty(stage.atoms.shape)
        model = np.empty(n, dtype=np.int64)
        data = np.empty(n)
        for start in range(0, n, chunk_size):
            stop = min(start + chunk_size, n)
            signals = stage.coding[start:stop]
            dictionaries = stage.dictionaries(start, stop)
            codes[start:stop] = sparse_codes(
                signals, dictionaries, lam, stage.n_atoms[start:stop], solver
            )
            model[start:stop], data[start:stop] = codelengths(
                signals, dictionaries, codes[start:stop], code_tolerance, residual
            )
        return codes, model, data

    def _maps(self, points: np.ndarray, settings: list[dict[str, Any]], keep: bool) -> list:
        """Maps for settings that share every parameter outside :data:`CODE_PARAMS`."""
        stage = self._dictionaries(points, settings[0])
        kept_key = (float(self.lam), self.solver, float(self.code_tolerance), self.residual)
        # per (λ, solver, tolerance, residual): codes (only those of this instance's own
        # setting are kept, for the attributes), S_M and S_l
        codes_cache: dict[tuple[float, str, float, str],
                          tuple[Any, np.ndarray, np.ndarray]] = {}
        neighbourhood_maps = []
        for params in settings:
            key = (float(params["lam"]), params["solver"], float(params["code_tolerance"]),
                   params["residual"])
            if key not in codes_cache:
                codes, model, data = self._codes(stage, *key, int(params["chunk_size"]))
                codes_cache[key] = (codes if keep and key == kept_key else None, model, data)
            _, model, data = codes_cache[key]
            neighbourhood_maps.append(fuse_codelengths(model, data, params["fusion"]))
        by_mode: dict[str, list[int]] = {}
        for index, params in enumerate(settings):
            by_mode.setdefault(params["accumulate"], []).append(index)
        point_maps: list[np.ndarray] = [np.empty(0)] * len(settings)
        for mode, indices in by_mode.items():
            totals = stage.hoods.accumulate(
                np.column_stack([neighbourhood_maps[i] for i in indices]), mode
            )
            for column, index in enumerate(indices):
                point_maps[index] = stage.in_input_order(minmax(totals[:, column]))
        if keep:
            codes, model, data = codes_cache[kept_key]
            self._keep(stage, codes, model, data, neighbourhood_maps[0])
        return point_maps

    def _keep(self, stage: _Dictionaries, codes, model, data, neighbourhood_saliency) -> None:
        back = stage.in_input_order
        self.scale_ = stage.scale
        self.radii_ = back(stage.radii)
        self.normals_ = back(stage.normals)
        self.gaussian_curvature_ = back(stage.gaussian)
        self.features_ = back(stage.features)
        self.descriptors_ = back(stage.descriptors)
        atoms = np.where(stage.atoms >= 0, stage.order[np.maximum(stage.atoms, 0)], -1)
        self.atoms_ = back(atoms)
        self.n_atoms_ = back(stage.n_atoms)
        self.codes_ = back(codes)
        self.model_codelength_ = back(model)
        self.data_codelength_ = back(data)
        self.neighbourhood_saliency_ = back(neighbourhood_saliency)

    def _compute(self, shape: ShapeGeometry) -> np.ndarray:
        params = self.get_params()
        self._check_param_relations(params)
        return self._maps(shape.points, [params], keep=True)[0]

    def compute_grid(
        self, points: np.ndarray, faces: np.ndarray | None, grid: list[dict[str, Any]], *,
        geometry: ShapeGeometry | None = None,
    ) -> list[np.ndarray]:
        """Maps for several settings, reusing features, descriptors and dictionaries.

        Settings that differ only in ``lam``, ``solver``, ``fusion`` or
        ``accumulate`` share steps 0–3; codes are solved once per
        ``(lam, solver)`` and neighbourhoods walked once per accumulation
        mode. Other parameters start a new group. Intermediate attributes
        (``codes_``, ...) are not set.

        Parameters
        ----------
        points : (N, 3) float array
        faces : ignored (SCS uses no topology)
        grid : list of dict
            Each dict overrides some parameters.
        geometry : ShapeGeometry, optional
            As for :meth:`compute`.

        Returns
        -------
        list of (N,) float64 arrays in [0, 1], one per grid entry.
        """
        points = self.shape_of(points, faces, geometry).points
        base = self.get_params()
        settings = []
        for overrides in grid:
            settings.append({**base, **overrides})
            self.check_params(settings[-1], "grid: ")
            self._check_param_relations(settings[-1])
        groups: dict[tuple, list[int]] = {}
        for index, params in enumerate(settings):
            key = tuple(sorted((k, repr(v)) for k, v in params.items() if k not in CODE_PARAMS))
            groups.setdefault(key, []).append(index)
        maps: list[np.ndarray] = [np.empty(0)] * len(settings)
        for indices in groups.values():
            for index, point_map in zip(
                indices, self._maps(points, [settings[i] for i in indices], keep=False),
                strict=True,
            ):
                maps[index] = point_map
        return maps
