"""The per-point feature bank of the learned methods, each feature with its invariance declared.

Every feature but the ``view`` group's ``frame_*`` coordinates is computed
on the shape centred on its centroid and divided by its bounding radius
``R`` (:meth:`ShapeGeometry.normalised`), so that all of them are invariant
to translation and uniform scale; lengths below are in units of ``R``. Four
groups, each a named **feature set**:

``invariant`` (the default; every column rotation invariant)
    * ``curvedness_r{r}``, ``gaussian_r{r}``: quadric fits over balls of
      radius ``r`` in :data:`CURVATURE_RADII` (curvedness ``sqrt(2H^2 - K)``
      times ``r``, Gaussian curvature ``K`` times ``r^2``: dimensionless; the
      sign of ``H`` follows unoriented normals, so only these two are used);
    * ``variation_k{k}``, ``linearity_k{k}``: PCA of the ``k`` nearest points,
      ``k`` in :data:`PCA_NEIGHBOURS` (surface variation ``l0 / (l0+l1+l2)``
      and linearity ``(l2 - l1) / l2``, eigenvalues ascending);
      ``normal_turn``: ``1 - |n_small . n_large|`` between the normals of the
      smallest and largest ``k``;
    * ``fpfh_rarity``, ``fpfh_entropy``: the chi-square distance of each
      point's FPFH (Tasse et al.'s, radius :data:`FPFH_RADIUS`) to the
      shape's mean FPFH, and the histogram's Shannon entropy;
    * ``log_spacing``: log of the mean distance to the
      :data:`SPACING_NEIGHBOURS` nearest points (point density);
    * ``geodesic_centrality``: mean surface-graph distance to
      :data:`CENTRALITY_SOURCES` farthest-point samples, over its mean on the
      shape (Dijkstra on :meth:`ShapeGeometry.surface_graph`).

``pose`` (opt-in, for datasets whose frame means something; VR gaze is shown upright)
    ``pose_x``, ``pose_y``, ``pose_z``: the coordinates in the file's axes
    (not rotation invariant: height and depth), and ``centre_distance``,
    the distance to the centroid (rotation invariant).

``view`` (opt-in: what a viewer of the shape in its file's frame sees)
    * ``normal_x``, ``normal_y``, ``normal_z``: the unit surface normal in
      the file's axes, which way the surface faces (visibility: a surface
      facing away from the viewer is not seen). PCA normals over the
      :data:`NORMAL_NEIGHBOURS` nearest points, oriented as the geometry
      layer orients them (:meth:`ShapeGeometry.normals`: consistent along
      the surface, outward on closed surfaces). Not rotation invariant:
      they turn with the shape (translation and scale invariant);
    * ``frame_x``, ``frame_y``, ``frame_z``: the coordinates as the file
      gives them, in its units and about its origin (not centred, not
      scaled): the position in the frame the shape is shown in, where the
      ``pose`` columns are relative to the shape's own centroid and radius
      (height relative to eye level, depth toward the viewer). Neither
      rotation nor translation nor scale invariant.

    **[choice]** What the frame is, for the VR gaze data (Fandos 2022; its
    README): every mesh was scaled and centred into a 2 m cube at the
    origin and oriented one way in Blender before it was shown; the files
    are in that frame (the farthest point 1 from the origin on 46 of the 48
    training models; the points' centroid within 0.02 of the origin on 38,
    up to 0.35 off on the others), with **+y up**
    (the upright shapes' flat bases, house, bunny, michael3, lie at their
    lowest ``y``). Which side the viewer stood on is not documented, so no
    column assumes it: the trees learn the signs from the normal and the
    coordinates. On datasets whose frame means nothing (SHREC) the group
    has no meaning either, like ``pose``.

``maps:NAME+NAME...`` (stacking, the learned fusion)
    ``map:NAME``: the map of registered method ``NAME`` with its defaults.
    Rotation invariant when the method is (:data:`NOT_ROTATION_INVARIANT`
    lists those that are not, from the contract test's rotation table).

A feature set is written ``invariant``, ``invariant+pose``,
``invariant+pose+view``, ``invariant+maps:lee+cs`` (``+`` or ``,`` between items; every item after
``maps:`` that is a method name is stacked). :func:`parse_feature_set`
reads it and :func:`feature_set_text` writes its canonical form.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import dijkstra

from saliency.geometry import (
    FARTHEST_TIE,
    ShapeGeometry,
    chi_square_rows,
    farthest_point_sampling,
)

CURVATURE_RADII = (0.02, 0.05, 0.1)
"""Ball radii of the quadric curvatures, in units of ``R``."""
PCA_NEIGHBOURS = (10, 30, 90)
"""Neighbourhood sizes of the PCA features (capped at ``N - 1``)."""
FPFH_RADIUS = 0.02
"""Radius of the FPFH, in units of ``R`` (PS uses 0.01; twice that is less noisy on meshes)."""
SPACING_NEIGHBOURS = 8
NORMAL_NEIGHBOURS = 30
"""Neighbours of the ``view`` group's normals: the middle PCA scale (:data:`PCA_NEIGHBOURS`),
whose neighbourhoods the invariant columns have already found."""
CENTRALITY_SOURCES = 16
NOT_ROTATION_INVARIANT = frozenset({"scs"})
"""Methods whose maps change under rotation (tests/saliency/test_method_contract.py:
``ROTATION_CORRELATION`` None)."""
GROUPS = ("invariant", "pose", "view")
MAPS_PREFIX = "maps:"


@dataclass(frozen=True)
class FeatureColumn:
    """One column of the feature matrix: its name, whether it is rotation invariant, its set."""

    name: str
    invariant: bool
    group: str


def _geometric_columns() -> list[FeatureColumn]:
    names = [f"{kind}_r{r:g}" for r in CURVATURE_RADII for kind in ("curvedness", "gaussian")]
    names += [f"{kind}_k{k}" for k in PCA_NEIGHBOURS for kind in ("variation", "linearity")]
    names += ["normal_turn", "fpfh_rarity", "fpfh_entropy", "log_spacing", "geodesic_centrality"]
    return [FeatureColumn(name, True, "invariant") for name in names]


POSE_COLUMNS = [FeatureColumn("pose_x", False, "pose"), FeatureColumn("pose_y", False, "pose"),
                FeatureColumn("pose_z", False, "pose"),
                FeatureColumn("centre_distance", True, "pose")]
VIEW_COLUMNS = [FeatureColumn(f"{kind}_{axis}", False, "view")
                for kind in ("normal", "frame") for axis in "xyz"]
GEOMETRIC_COLUMNS = _geometric_columns()


@dataclass(frozen=True)
class FeatureSet:
    """Which feature groups a learned method uses, and which methods' maps it stacks."""

    groups: tuple[str, ...] = ("invariant",)
    maps: tuple[str, ...] = ()

    @property
    def columns(self) -> list[FeatureColumn]:
        """Every column, in matrix order: geometric, pose, view, then the stacked maps."""
        columns = [*(GEOMETRIC_COLUMNS if "invariant" in self.groups else []),
                   *(POSE_COLUMNS if "pose" in self.groups else []),
                   *(VIEW_COLUMNS if "view" in self.groups else [])]
        return columns + [FeatureColumn(f"map:{name}", name not in NOT_ROTATION_INVARIANT,
                                        f"{MAPS_PREFIX}{name}") for name in self.maps]

    @property
    def names(self) -> list[str]:
        return [column.name for column in self.columns]

    @property
    def rotation_invariant(self) -> bool:
        return all(column.invariant for column in self.columns)

    def text(self) -> str:
        """The canonical text (:func:`parse_feature_set` reads it back to this set)."""
        items = list(self.groups)
        if self.maps:
            items.append(MAPS_PREFIX + "+".join(self.maps))
        return "+".join(items)


def parse_feature_set(text: str) -> FeatureSet:
    """Read ``invariant``, ``invariant+pose``, ``pose``, ``invariant,maps:lee,cs``...

    Raises
    ------
    ValueError
        An empty set, an unknown item, an unknown method after ``maps:``, or
        an item given twice.
    """
    from saliency.registry import METHODS  # the registry imports this module's method

    items = [item.strip() for item in str(text).replace(",", "+").split("+")]
    groups: list[str] = []
    maps: list[str] = []
    in_maps = False
    for item in items:
        if item.startswith(MAPS_PREFIX):
            in_maps, item = True, item[len(MAPS_PREFIX):].strip()
        if not item:
            continue
        if item in GROUPS:
            target, in_maps = groups, False
        elif in_maps and item in METHODS and item != "learned":
            target = maps
        else:
            stackable = ", ".join(sorted(set(METHODS) - {"learned"}))
            raise ValueError(f"features {text!r}: unknown item {item!r}; expected "
                             f"{', '.join(GROUPS)} or maps:NAME+NAME of ({stackable})")
        if item in target:
            raise ValueError(f"features {text!r}: {item!r} given twice")
        target.append(item)
    if not groups and not maps:
        raise ValueError(f"features {text!r}: no feature set given")
    return FeatureSet(tuple(g for g in GROUPS if g in groups), tuple(maps))


def feature_set_text(text: str) -> str:
    """The canonical form of a feature-set text (``invariant,pose`` -> ``invariant+pose``)."""
    return parse_feature_set(text).text()


def _curvature_columns(unit: ShapeGeometry) -> list[np.ndarray]:
    columns = []
    for radius in CURVATURE_RADII:
        gaussian, mean = unit.quadric_curvatures(radius)
        curvedness = np.sqrt(np.maximum(2 * mean**2 - gaussian, 0.0))
        columns += [curvedness * radius, gaussian * radius**2]
    return columns


def _pca_columns(unit: ShapeGeometry) -> list[np.ndarray]:
    columns, normals = [], []
    for k in PCA_NEIGHBOURS:
        _, values, vectors = unit.pca(min(k, unit.n_points - 1))
        total = np.maximum(values.sum(axis=1), 1e-300)
        largest = np.maximum(values[:, 2], 1e-300)
        columns += [values[:, 0] / total, (values[:, 2] - values[:, 1]) / largest]
        normals.append(vectors[:, :, 0])
    columns.append(1.0 - np.abs(np.einsum("ij,ij->i", normals[0], normals[-1])))
    return columns


def _fpfh_columns(unit: ShapeGeometry) -> list[np.ndarray]:
    histograms = unit.point_set_fpfh(FPFH_RADIUS).descriptors
    mass = np.maximum(histograms.sum(axis=1, keepdims=True), 1e-300)
    shares = histograms / mass
    mean = np.broadcast_to(shares.mean(axis=0), shares.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        entropy = -np.where(shares > 0, shares * np.log(shares), 0.0).sum(axis=1)
    return [chi_square_rows(shares, mean), entropy]


def _spacing_column(unit: ShapeGeometry) -> np.ndarray:
    k = min(SPACING_NEIGHBOURS, unit.n_points - 1)
    distances = np.linalg.norm(unit.points[unit.nearest(k)] - unit.points[:, None, :], axis=2)
    return np.log(np.maximum(distances.mean(axis=1), 1e-12))


def _centrality_column(unit: ShapeGeometry) -> np.ndarray:
    # the package's one sampler, near-ties to the lowest index (a rotation's round-off
    # must not pick another of two equally far sources)
    sources = farthest_point_sampling(unit.points, min(CENTRALITY_SOURCES, unit.n_points),
                                      stop_at_coincident=False, tie=FARTHEST_TIE)
    distances = dijkstra(unit.surface_graph(), indices=sources)  # (S, N), inf across components
    finite = np.isfinite(distances)
    reached = finite.sum(axis=0)
    mean = np.where(finite, distances, 0.0).sum(axis=0) / np.maximum(reached, 1)
    mean[reached == 0] = mean.max()  # a component no source reaches: as far as the farthest
    scale = mean.mean()
    return mean / scale if scale > 0 else np.zeros_like(mean)


def _pose_columns(unit: ShapeGeometry) -> list[np.ndarray]:
    points = unit.points
    return [points[:, 0], points[:, 1], points[:, 2], np.linalg.norm(points, axis=1)]


def _view_columns(shape: ShapeGeometry, unit: ShapeGeometry) -> list[np.ndarray]:
    normals = unit.normals(min(NORMAL_NEIGHBOURS, unit.n_points - 1))  # as the shape's own
    return [*normals.T, *shape.points.T]


MapSource = Callable[[str], np.ndarray]
"""``name -> (N,) map`` of a registered method on the shape (stacked maps)."""


def feature_matrix(shape: ShapeGeometry, features: FeatureSet,
                   method_map: MapSource | None = None) -> np.ndarray:
    """The (N, F) float64 feature matrix of ``shape``, columns ``features.names``.

    Parameters
    ----------
    shape : ShapeGeometry
        The shape (any frame; every feature but ``frame_*`` is computed on its
        normalised copy).
    features : FeatureSet
    method_map : callable, optional
        ``name -> (N,) map`` for the stacked maps; default: computed here
        with the method's defaults on ``shape`` (the benchmark layer passes
        its map cache).

    Raises
    ------
    ValueError
        A stacked method that cannot run on the shape (a mesh method on a
        bare cloud), naming the method; non-finite features.
    """
    unit = shape.normalised()
    columns: list[np.ndarray] = []
    if "invariant" in features.groups:
        columns += _curvature_columns(unit) + _pca_columns(unit) + _fpfh_columns(unit)
        columns += [_spacing_column(unit), _centrality_column(unit)]
    if "pose" in features.groups:
        columns += _pose_columns(unit)
    if "view" in features.groups:
        columns += _view_columns(shape, unit)
    for name in features.maps:
        try:
            columns.append(np.asarray(method_map(name) if method_map else _own_map(shape, name),
                                      dtype=np.float64))
        except ValueError as exc:
            raise ValueError(f"features: the stacked map of {name!r} is missing for this "
                             f"shape: {exc}") from None
    matrix = np.column_stack(columns) if columns else np.empty((shape.n_points, 0))
    return np.nan_to_num(matrix, nan=0.0, posinf=0.0, neginf=0.0)


def _own_map(shape: ShapeGeometry, name: str) -> np.ndarray:
    from saliency.registry import make_method

    return make_method(name).compute(shape.points, shape.faces, geometry=shape)
