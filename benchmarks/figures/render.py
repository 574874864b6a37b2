"""Saliency maps drawn on the shapes: a headless, deterministic software renderer.

A shape (a triangle mesh, or a bare point cloud) is seen through a fixed
orthographic camera, rasterised with a numpy z-buffer (triangles with
barycentric interpolation; points as depth-tested round splats), coloured
per pixel by the interpolated per-vertex saliency through a perceptually
uniform colour map (``viridis`` by default, ``cividis`` for colour-vision
deficiency), and shaded with a two-sided Lambert light so the shape stays
readable. Several panels (maps x views, or models x methods) are laid out
on a matplotlib figure (Agg, no display) with titles and one shared colour
bar.

Why a software renderer: OpenGL renderers (pyrender, pyvista/VTK, open3d)
need a display, EGL or OSMesa on a headless machine and their output
depends on the driver; ``mplot3d`` sorts whole polygons (wrong occlusion)
and takes tens of seconds for 30 K faces. A numpy z-buffer only needs
numpy and matplotlib, gives the same pixels on every machine, and
rasterises a 30 K-vertex mesh in well under a second per panel.

Geometry depends only on the shape and the view, not on the map, so a
:class:`Raster` is computed once per (shape, view) and coloured for every
map drawn on it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import matplotlib
import numpy as np
from scipy.spatial import cKDTree

from benchmarks.figures.files import PIXEL_DPI
from saliency.geometry import vertex_normals

if TYPE_CHECKING:  # matplotlib's Figure and Agg canvas are imported when a grid is drawn
    from matplotlib.figure import Figure

#: Named viewpoints: (azimuth, elevation) in degrees. Azimuth turns about the
#: up axis (positive: the camera moves to the shape's right), elevation lifts
#: the camera above the shape.
VIEWS: dict[str, tuple[float, float]] = {
    "front": (0.0, 0.0),
    "back": (180.0, 0.0),
    "left": (-90.0, 0.0),
    "right": (90.0, 0.0),
    "top": (0.0, 90.0),
    "bottom": (0.0, -90.0),
    "iso": (-35.0, 25.0),
}

#: Which world axis points up on screen; maps world (x, y, z) to the camera's
#: (right, up, towards the viewer) at azimuth = elevation = 0.
UP_FRAMES: dict[str, np.ndarray] = {
    "y": np.eye(3),
    "z": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),
}

#: Direction towards the light in camera coordinates (upper left, in front).
LIGHT = np.array([-0.35, 0.45, 1.0]) / np.linalg.norm([-0.35, 0.45, 1.0])
AMBIENT = 0.35
DIFFUSE = 0.65
#: A faint white highlight shows the shape where the colour map is dark.
SPECULAR = 0.12
SHININESS = 24.0
#: Fraction of the panel left empty on either side of the shape (along its tighter axis).
MARGIN = 0.04
#: Candidate pixels processed at once by the rasteriser (bounds memory).
CHUNK_PIXELS = 2_000_000
#: Neighbours used for the normals of a bare point cloud.
POINT_NORMAL_NEIGHBOURS = 12
#: A splat's radius is :data:`SPLAT_SCALE` x the distance to this neighbour,
#: so sparse parts of a cloud are still drawn as a closed surface.
SPLAT_NEIGHBOUR = 4
SPLAT_SCALE = 0.75

View = str | tuple[float, float]

#: The view name that :func:`best_view` resolves per shape and map.
BEST = "best"
#: Candidate viewpoints of :func:`best_view`: 8 azimuths x 2 elevations.
BEST_CANDIDATES: tuple[tuple[float, float], ...] = tuple(
    (azimuth, elevation) for elevation in (20.0, -20.0) for azimuth in range(0, 360, 45)
)


def parse_view(view: View) -> tuple[float, float]:
    """A viewpoint as (azimuth, elevation) in degrees.

    Parameters
    ----------
    view : str or (float, float)
        A name from :data:`VIEWS`, a string ``"AZ,EL"`` (degrees), or a pair.

    Raises
    ------
    ValueError
        Unknown name, or not two finite numbers.
    """
    if isinstance(view, str):
        if view in VIEWS:
            return VIEWS[view]
        parts = view.split(",")
        try:
            pair = tuple(float(p) for p in parts)
        except ValueError:
            pair = ()
        if len(pair) != 2:
            raise ValueError(
                f"view {view!r}: expected one of {', '.join(VIEWS)} or 'AZIMUTH,ELEVATION' "
                "in degrees"
            )
        view = pair
    azimuth, elevation = (float(v) for v in view)
    if not (math.isfinite(azimuth) and math.isfinite(elevation)):
        raise ValueError(f"view {view!r}: azimuth and elevation must be finite")
    return azimuth, elevation


def view_label(view: View) -> str:
    """A short caption for a view: its name, or ``az 30°, el 10°``."""
    if isinstance(view, str) and view in VIEWS:
        return view
    azimuth, elevation = parse_view(view)
    return f"az {azimuth:g}°, el {elevation:g}°"


def camera_rotation(view: View, up: str = "y") -> np.ndarray:
    """World-to-camera rotation for a view.

    Returns
    -------
    (3, 3) float64 array
        Rows are the camera's right, up and towards-the-viewer axes in world
        coordinates; ``points @ R.T`` gives camera coordinates (x right,
        y up, z towards the viewer).
    """
    if up not in UP_FRAMES:
        raise ValueError(f"up {up!r}: expected one of {', '.join(UP_FRAMES)}")
    azimuth, elevation = np.radians(parse_view(view))
    towards = np.array([
        np.sin(azimuth) * np.cos(elevation),
        np.sin(elevation),
        np.cos(azimuth) * np.cos(elevation),
    ])
    right = np.array([np.cos(azimuth), 0.0, -np.sin(azimuth)])
    upward = np.cross(towards, right)
    return np.vstack([right, upward, towards]) @ UP_FRAMES[up]


@dataclass(frozen=True)
class Raster:
    """A shape rasterised from one view: which vertices each covered pixel blends.

    Pixels are on the supersampled grid (``height * supersample`` rows by
    ``width * supersample`` columns); :meth:`image` colours and downsamples.

    Attributes
    ----------
    width, height : int
        Output image size in pixels.
    supersample : int
        Samples per pixel along each axis (anti-aliasing).
    n_vertices : int
        Vertex count of the shape (a map must have this length).
    pixels : (P,) int64 array
        Flat indices of the covered supersampled pixels.
    corners : (P, 3) int64 array
        Vertices blended at each pixel (a triangle's corners; a point
        repeated three times for a splat).
    weights : (P, 3) float64 array
        Barycentric weights of ``corners`` (rows sum to 1).
    shade : (P,) float64 array
        Diffuse light intensity in [0, 1] at each pixel (multiplies the colour).
    highlight : (P,) float64 array
        Specular highlight at each pixel (added to every channel).
    """

    width: int
    height: int
    supersample: int
    n_vertices: int
    pixels: np.ndarray
    corners: np.ndarray
    weights: np.ndarray
    shade: np.ndarray
    highlight: np.ndarray

    def image(
        self,
        values: np.ndarray,
        *,
        cmap: str = "viridis",
        value_range: tuple[float, float] = (0.0, 1.0),
        background: tuple[float, float, float] = (1.0, 1.0, 1.0),
    ) -> np.ndarray:
        """Colour the raster by a per-vertex map.

        Parameters
        ----------
        values : (V,) float array
            One value per vertex; colours are clipped to ``value_range``.
        cmap : str
            A matplotlib colour map name.
        value_range : (float, float)
            Values mapped to the two ends of the colour map.
        background : RGB triple in [0, 1]

        Returns
        -------
        (height, width, 3) float64 array
            RGB in [0, 1].
        """
        values = check_map(values, self.n_vertices)
        low, high = value_range
        if not (math.isfinite(low) and math.isfinite(high) and high > low):
            raise ValueError(
                f"value_range {value_range!r}: expected two finite numbers, low < high"
            )
        colormap = _colormap(cmap)
        at_pixel = np.einsum("pk,pk->p", self.weights, values[self.corners])
        rgb = colormap(np.clip((at_pixel - low) / (high - low), 0.0, 1.0))[:, :3]
        s = self.supersample
        canvas = np.empty((self.height * s * self.width * s, 3))
        canvas[:] = background
        canvas[self.pixels] = np.minimum(rgb * self.shade[:, None] + self.highlight[:, None], 1.0)
        canvas = canvas.reshape(self.height, s, self.width, s, 3)
        return canvas.mean(axis=(1, 3))


def _colormap(name: str) -> matplotlib.colors.Colormap:
    try:
        return matplotlib.colormaps[name]
    except KeyError:
        raise ValueError(f"cmap {name!r}: not a matplotlib colour map name") from None


def check_map(values: np.ndarray, n_vertices: int, name: str = "values") -> np.ndarray:
    """Check that a per-vertex map is a finite (V,) array; return it as float64."""
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D map, got shape {values.shape}")
    if len(values) != n_vertices:
        raise ValueError(
            f"{name}: map has {len(values)} values but the shape has {n_vertices} vertices"
        )
    if not np.isfinite(values).all():
        raise ValueError(f"{name}: the map holds NaN or infinite values")
    return values


def _check_shape(
    vertices: np.ndarray, faces: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray | None]:
    vertices = np.asarray(vertices, dtype=np.float64)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) == 0:
        raise ValueError(f"vertices: expected a non-empty N x 3 array, got shape {vertices.shape}")
    if not np.isfinite(vertices).all():
        raise ValueError("vertices: NaN or infinite coordinates")
    if faces is None or len(faces) == 0:
        return vertices, None
    faces = np.asarray(faces)
    if faces.ndim != 2 or faces.shape[1] != 3 or not np.issubdtype(faces.dtype, np.integer):
        raise ValueError(f"faces: expected an F x 3 integer array, got shape {faces.shape}")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise ValueError(f"faces: indices outside 0..{len(vertices) - 1}")
    return vertices, faces.astype(np.int64)


def _chunks(counts: np.ndarray, limit: int) -> list[tuple[int, int]]:
    """Split items into consecutive runs whose ``counts`` sum to about ``limit``."""
    ends = np.cumsum(counts)
    runs, start = [], 0
    while start < len(counts):
        base = ends[start - 1] if start else 0
        stop = max(int(np.searchsorted(ends, base + limit, side="right")), start + 1)
        runs.append((start, stop))
        start = stop
    return runs


def _pixel_span(low: np.ndarray, high: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """First pixel and pixel count whose centres (i + 0.5) lie in [low, high], clipped to 0..n-1."""
    first = np.clip(np.ceil(low - 0.5), 0, n).astype(np.int64)
    last = np.clip(np.floor(high - 0.5), -1, n - 1).astype(np.int64)
    return first, np.maximum(last - first + 1, 0)


def _boxes(x0, nx, y0, ny, width, chunk):
    """Pixel centres of each item's bounding box, for the items ``chunk`` selects.

    Returns the item of each candidate (index into ``chunk``), its column,
    row and flat pixel index.
    """
    counts = nx[chunk] * ny[chunk]
    item = np.repeat(np.arange(len(chunk)), counts)
    offset = np.arange(len(item)) - np.repeat(np.cumsum(counts) - counts, counts)
    col = x0[chunk][item] + offset % nx[chunk][item]
    row = y0[chunk][item] + offset // nx[chunk][item]
    return item, col, row, row * width + col


class _DepthBuffer:
    """Per pixel, the depth and index of the nearest primitive (triangle or splat) so far."""

    def __init__(self, n_pixels: int) -> None:
        self.depth = np.full(n_pixels, np.inf)
        self.item = np.full(n_pixels, -1, dtype=np.int64)

    def add(self, pixel: np.ndarray, depth: np.ndarray, item: np.ndarray) -> None:
        """Offer candidates (pixel, depth, primitive); the nearest one at each pixel stays."""
        np.minimum.at(self.depth, pixel, depth)
        nearest = depth <= self.depth[pixel]
        self.item[pixel[nearest]] = item[nearest]

    def covered(self) -> tuple[np.ndarray, np.ndarray]:
        """Flat indices of the covered pixels and the primitive seen at each."""
        pixels = np.flatnonzero(self.item >= 0)
        return pixels, self.item[pixels]


def _shading_geometry(
    vertices: np.ndarray, faces: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray | None]:
    """What the shading needs, computed once per shape (not once per view).

    Returns
    -------
    normals : (V, 3) float64 array
        Area-weighted unit vertex normals of a mesh
        (:func:`saliency.geometry.vertex_normals`), or the PCA normals of a
        bare cloud (:func:`_point_geometry`).
    spacing : (V,) float64 array or None
        A cloud's local point spacing (sizes its splats); None for a mesh.
    """
    if faces is not None:
        return vertex_normals(vertices, faces), None
    return _point_geometry(vertices)


def _point_geometry(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Normals and local spacing of a bare cloud, from each point's nearest neighbours.

    Returns
    -------
    normals : (N, 3) float64 array
        Unoriented unit normals (smallest PCA axis of the neighbours); zero
        when the cloud has fewer than 3 points.
    spacing : (N,) float64 array
        Distance to the :data:`SPLAT_NEIGHBOUR`-th nearest other point (zero
        for a single point), in the cloud's units.
    """
    k = min(POINT_NORMAL_NEIGHBOURS, len(points))
    if k < 3:
        return np.zeros_like(points), np.zeros(len(points))
    distances, neighbours = cKDTree(points).query(points, k=k)
    local = points[neighbours] - points[neighbours].mean(axis=1, keepdims=True)
    _, vectors = np.linalg.eigh(np.einsum("nki,nkj->nij", local, local))
    return vectors[:, :, 0], distances[:, min(SPLAT_NEIGHBOUR, k - 1)]


def _unit(vectors: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return np.divide(vectors, length, out=np.zeros_like(vectors), where=length > 0)


def _lighting(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two-sided Lambert intensity and Blinn highlight of camera-frame normals.

    Normals are flipped to face the viewer (meshes need no consistent
    winding, clouds no orientation); zero normals face the viewer.

    Returns
    -------
    shade : (P,) float64 array in [AMBIENT, 1]
        Multiplies the colour.
    highlight : (P,) float64 array in [0, SPECULAR]
        Added (white) on top.
    """
    normals = _unit(normals)
    normals[np.linalg.norm(normals, axis=1) == 0] = (0.0, 0.0, 1.0)
    normals *= np.where(normals[:, 2:3] < 0, -1.0, 1.0)
    shade = AMBIENT + DIFFUSE * np.clip(normals @ LIGHT, 0.0, 1.0)
    halfway = _unit(LIGHT + np.array([0.0, 0.0, 1.0]))
    highlight = SPECULAR * np.clip(normals @ halfway, 0.0, 1.0) ** SHININESS
    return shade, highlight


def _plane_coefficients(screen: np.ndarray, depth: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Per triangle, the affine functions of the pixel position (x, y) that give its
    barycentric weights of corners 1 and 2 and its depth.

    Returns
    -------
    (F, 3, 3) float64 array
        ``coefficients[f] @ (x, y, 1)`` = (w_1, w_2, depth); degenerate
        (zero-area) triangles get non-finite values.
    """
    a, b, c = screen[faces[:, 0]], screen[faces[:, 1]], screen[faces[:, 2]]
    ex_b, ey_b = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    ex_c, ey_c = c[:, 0] - a[:, 0], c[:, 1] - a[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):  # degenerate triangles -> inf/NaN
        inverse = 1.0 / (ex_b * ey_c - ey_b * ex_c)
        w_b = np.column_stack([ey_c, -ex_c, ex_c * a[:, 1] - ey_c * a[:, 0]]) * inverse[:, None]
        w_c = np.column_stack([-ey_b, ex_b, ey_b * a[:, 0] - ex_b * a[:, 1]]) * inverse[:, None]
        z = depth[faces]
        z_plane = (z[:, 1] - z[:, 0])[:, None] * w_b + (z[:, 2] - z[:, 0])[:, None] * w_c
    z_plane[:, 2] += z[:, 0]
    return np.stack([w_b, w_c, z_plane], axis=1)


def _evaluate(coefficients: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(P, 3) = coefficients (P, 3, 3) applied to (x, y, 1)."""
    return (
        coefficients[:, :, 0] * x[:, None]
        + coefficients[:, :, 1] * y[:, None]
        + coefficients[:, :, 2]
    )


def _rasterise_triangles(screen, depth, faces, width, height):
    """Z-buffered triangles: covered pixels, their triangle's corners and barycentric weights."""
    corners = screen[faces]  # (F, 3, 2)
    x0, nx = _pixel_span(corners[:, :, 0].min(1), corners[:, :, 0].max(1), width)
    y0, ny = _pixel_span(corners[:, :, 1].min(1), corners[:, :, 1].max(1), height)
    planes = _plane_coefficients(screen, depth, faces)
    visible = np.flatnonzero(np.isfinite(planes).all(axis=(1, 2)) & (nx > 0) & (ny > 0))
    buffer = _DepthBuffer(width * height)
    for start, stop in _chunks(nx[visible] * ny[visible], CHUNK_PIXELS):
        chunk = visible[start:stop]
        item, col, row, pixel = _boxes(x0, nx, y0, ny, width, chunk)
        face = chunk[item]
        w_b, w_c, at_depth = _evaluate(planes[face], col + 0.5, row + 0.5).T
        inside = (w_b >= -1e-9) & (w_c >= -1e-9) & (w_b + w_c <= 1.0 + 1e-9)
        buffer.add(pixel[inside], at_depth[inside], face[inside])
    pixels, face = buffer.covered()
    row, col = np.divmod(pixels, width)
    w_b, w_c, _ = _evaluate(planes[face], col + 0.5, row + 0.5).T
    weights = np.clip(np.column_stack([1.0 - w_b - w_c, w_b, w_c]), 0.0, None)
    return pixels, faces[face], weights / weights.sum(axis=1, keepdims=True)


def _rasterise_points(screen, depth, radius, width, height):
    """Z-buffered round splats of per-point ``radius`` (pixels): covered pixels, their point."""
    x0, nx = _pixel_span(screen[:, 0] - radius, screen[:, 0] + radius, width)
    y0, ny = _pixel_span(screen[:, 1] - radius, screen[:, 1] + radius, height)
    visible = np.flatnonzero((nx > 0) & (ny > 0))
    buffer = _DepthBuffer(width * height)
    for start, stop in _chunks(nx[visible] * ny[visible], CHUNK_PIXELS):
        chunk = visible[start:stop]
        item, col, row, pixel = _boxes(x0, nx, y0, ny, width, chunk)
        point = chunk[item]
        dx, dy = col + 0.5 - screen[point, 0], row + 0.5 - screen[point, 1]
        inside = dx**2 + dy**2 <= radius[point] ** 2
        buffer.add(pixel[inside], depth[point[inside]], point[inside])
    return buffer.covered()


def rasterise(
    vertices: np.ndarray,
    faces: np.ndarray | None = None,
    *,
    view: View = "front",
    size: tuple[int, int] = (400, 400),
    up: str = "y",
    supersample: int = 2,
    point_radius: float | None = None,
) -> Raster:
    """Rasterise a mesh or a point cloud from one viewpoint.

    The shape is centred and scaled so that its projection fills the image
    (minus a small margin); the projection is orthographic.

    Parameters
    ----------
    vertices : (V, 3) float array
        Mesh vertices or cloud points (any length unit).
    faces : (F, 3) int array or None
        Triangles; ``None`` draws the points as round splats.
    view : str or (float, float)
        See :func:`parse_view`.
    size : (int, int)
        Image width and height in pixels.
    up : {"y", "z"}
        World axis drawn pointing up.
    supersample : int
        Samples per pixel along each axis (1 disables anti-aliasing).
    point_radius : float, optional
        Splat radius in output pixels for a point cloud. Default: per point,
        0.75 x its distance to its 4th nearest neighbour, at least 1 pixel.

    Returns
    -------
    Raster
    """
    vertices, faces = _check_shape(vertices, faces)
    return _rasterise_shape(vertices, faces, _shading_geometry(vertices, faces), view=view,
                            size=size, up=up, supersample=supersample, point_radius=point_radius)


def _rasterise_shape(
    vertices: np.ndarray,
    faces: np.ndarray | None,
    shading: tuple[np.ndarray, np.ndarray | None],
    *,
    view: View,
    size: tuple[int, int],
    up: str,
    supersample: int,
    point_radius: float | None = None,
) -> Raster:
    """:func:`rasterise` of a checked shape whose :func:`_shading_geometry` is known."""
    normals, spacing = shading
    width, height = (int(v) for v in size)
    if width < 4 or height < 4:
        raise ValueError(f"size {size!r}: panels must be at least 4 x 4 pixels")
    if int(supersample) != supersample or supersample < 1:
        raise ValueError(f"supersample {supersample!r}: expected a positive integer")
    s = int(supersample)
    rotation = camera_rotation(view, up)
    camera = vertices @ rotation.T
    low, high = camera[:, :2].min(axis=0), camera[:, :2].max(axis=0)
    extent = np.maximum(high - low, 1e-12 * max(1.0, float(np.abs(camera).max())))
    ws, hs = width * s, height * s
    scale = (1.0 - 2.0 * MARGIN) * min(ws / extent[0], hs / extent[1])
    centre = (low + high) / 2.0
    screen = np.column_stack([
        ws / 2.0 + (camera[:, 0] - centre[0]) * scale,
        hs / 2.0 - (camera[:, 1] - centre[1]) * scale,
    ])
    depth = -camera[:, 2]
    if faces is not None:
        pixels, corners, weights = _rasterise_triangles(screen, depth, faces, ws, hs)
        normals = normals @ rotation.T
        shade, highlight = _lighting(np.einsum("pk,pkj->pj", weights, normals[corners]))
    else:
        if point_radius is None:
            radius = np.maximum(SPLAT_SCALE * spacing * scale, float(s))
        elif not (math.isfinite(point_radius) and point_radius > 0):
            raise ValueError(f"point_radius {point_radius!r}: expected a positive number of pixels")
        else:
            radius = np.full(len(vertices), float(point_radius) * s)
        pixels, point = _rasterise_points(screen, depth, radius, ws, hs)
        corners = np.repeat(point[:, None], 3, axis=1)
        weights = np.tile([1.0, 0.0, 0.0], (len(point), 1))
        shade, highlight = _lighting(normals[point] @ rotation.T)
    return Raster(
        width=width,
        height=height,
        supersample=s,
        n_vertices=len(vertices),
        pixels=pixels,
        corners=corners,
        weights=weights,
        shade=shade,
        highlight=highlight,
    )


def best_view(
    vertices: np.ndarray,
    faces: np.ndarray | None,
    values: np.ndarray,
    *,
    up: str = "y",
    candidates: Sequence[View] = BEST_CANDIDATES,
    size: int = 64,
) -> tuple[float, float]:
    """The candidate viewpoint that shows the most of a map (e.g. the ground truth).

    Each candidate is rasterised at ``size`` x ``size`` pixels; its score is
    the sum over covered pixels of the map's value there (how much salient
    surface is on screen). Ties go to the earlier candidate.

    Parameters
    ----------
    vertices, faces
        The shape (see :func:`rasterise`).
    values : (V,) float array
        The map to show; its minimum is subtracted first.
    up : {"y", "z"}
    candidates : sequence of views
        Default :data:`BEST_CANDIDATES` (8 azimuths x elevations ±20°).
    size : int
        Side of the scoring rasters in pixels.

    Returns
    -------
    (float, float)
        Azimuth and elevation in degrees.
    """
    vertices, faces = _check_shape(vertices, faces)
    values = check_map(values, len(vertices))
    values = values - values.min()
    if not candidates:
        raise ValueError("candidates: expected at least one view")
    shading = _shading_geometry(vertices, faces)  # once for every candidate
    scores = []
    for view in candidates:
        raster = _rasterise_shape(vertices, faces, shading, view=view, size=(size, size), up=up,
                                  supersample=1)
        scores.append(float(np.einsum("pk,pk->", raster.weights, values[raster.corners])))
    return parse_view(candidates[int(np.argmax(scores))])


@dataclass(frozen=True)
class Panel:
    """One cell of a figure: a per-vertex map drawn on a shape from one view.

    Panels that share the same ``vertices`` and ``faces`` objects and view
    are rasterised once.
    """

    vertices: np.ndarray
    faces: np.ndarray | None
    values: np.ndarray
    view: View = "front"


DPI = PIXEL_DPI
#: Layout bands in pixels (at :data:`DPI`).
TITLE_BAND = 30
COLUMN_TITLE_BAND = 22
ROW_LABEL_BAND = 24
COLORBAR_BAND = 78
EDGE = 6
DEFAULT_PANEL = (320, 320)
MIN_PANEL = 16


def _bands(title: bool, column_titles: bool, row_labels: bool) -> tuple[int, int]:
    """Pixels above the panels (title, column titles) and left of them (row labels)."""
    top = EDGE + (TITLE_BAND if title else 0) + (COLUMN_TITLE_BAND if column_titles else 0)
    return top, EDGE + (ROW_LABEL_BAND if row_labels else 0)


@dataclass(frozen=True)
class _Layout:
    """Pixel geometry of a grid figure: bands for titles, labels and the colour bar."""

    width: int
    height: int
    top: int
    left: int
    panel_width: int
    panel_height: int

    @classmethod
    def of(cls, size, n_rows, n_columns, *, title, column_titles, row_labels) -> _Layout:
        width, height = size
        top, left = _bands(title, column_titles, row_labels)
        panel_width = (width - left - COLORBAR_BAND) // n_columns
        panel_height = (height - top - EDGE) // n_rows
        if panel_width < MIN_PANEL or panel_height < MIN_PANEL:
            need_w = left + n_columns * MIN_PANEL + COLORBAR_BAND
            need_h = top + n_rows * MIN_PANEL + EDGE
            raise ValueError(
                f"size {width}x{height}: too small for {n_rows} row(s) x {n_columns} column(s) "
                f"of panels; need at least {need_w}x{need_h} pixels"
            )
        return cls(width, height, top, left, panel_width, panel_height)

    def box(self, row: int, column: int) -> list[float]:
        """Matplotlib axes rectangle (figure fractions) of a panel."""
        x = self.left + column * self.panel_width
        y = self.height - self.top - (row + 1) * self.panel_height
        return [x / self.width, y / self.height, self.panel_width / self.width,
                self.panel_height / self.height]


def figure_size(
    n_rows: int,
    n_columns: int,
    panel: tuple[int, int] = DEFAULT_PANEL,
    *,
    title: bool = True,
    column_titles: bool = True,
    row_labels: bool = False,
) -> tuple[int, int]:
    """Figure (width, height) in pixels that gives each panel ``panel`` pixels."""
    top, left = _bands(title, column_titles, row_labels)
    return (left + n_columns * panel[0] + COLORBAR_BAND, top + n_rows * panel[1] + EDGE)


def _shared_range(maps: Sequence[np.ndarray]) -> tuple[float, float]:
    low = min(float(m.min()) for m in maps)
    high = max(float(m.max()) for m in maps)
    return (low, high) if high > low else (low - 0.5, high + 0.5)


def render_grid(
    panels: Sequence[Sequence[Panel | None]],
    *,
    column_titles: Sequence[str] | None = None,
    row_labels: Sequence[str] | None = None,
    title: str | None = None,
    size: tuple[int, int] | None = None,
    cmap: str = "viridis",
    value_range: tuple[float, float] | None = None,
    colorbar_label: str = "saliency",
    up: str = "y",
    supersample: int = 2,
) -> Figure:
    """Draw a grid of panels with column titles, row labels and one shared colour bar.

    Parameters
    ----------
    panels : rows of :class:`Panel` (``None`` leaves a cell marked "no map")
        Every row has the same number of cells.
    column_titles, row_labels : sequences of str, optional
        One per column / row.
    title : str, optional
        Figure title.
    size : (int, int), optional
        Figure width and height in pixels; default: 320 x 320 pixel panels.
    cmap : str
        Colour map (perceptually uniform: ``viridis``, ``cividis``, ...).
    value_range : (float, float), optional
        Values at the two ends of the colour bar; default: the smallest and
        largest value of all maps drawn.
    colorbar_label : str
    up : {"y", "z"}
        World axis drawn pointing up.
    supersample : int
        Anti-aliasing samples per pixel along each axis.

    Returns
    -------
    matplotlib.figure.Figure
        Backed by an Agg canvas (no display needed); save it with
        :func:`benchmarks.figures.files.save_figure`.
    """
    rows = [list(row) for row in panels]
    if not rows or not rows[0]:
        raise ValueError("panels: expected at least one row with at least one panel")
    n_columns = len(rows[0])
    if any(len(row) != n_columns for row in rows):
        raise ValueError(f"panels: every row must have {n_columns} cells")
    if column_titles is not None and len(column_titles) != n_columns:
        raise ValueError(f"column_titles: {len(column_titles)} given for {n_columns} columns")
    if row_labels is not None and len(row_labels) != len(rows):
        raise ValueError(f"row_labels: {len(row_labels)} given for {len(rows)} rows")
    drawn = [p for row in rows for p in row if p is not None]
    if not drawn:
        raise ValueError("panels: every cell is empty; nothing to draw")
    maps = [check_map(p.values, len(p.vertices), "panel values") for p in drawn]
    low, high = value_range if value_range is not None else _shared_range(maps)
    _colormap(cmap)
    size = size or figure_size(
        len(rows), n_columns, title=bool(title), column_titles=column_titles is not None,
        row_labels=row_labels is not None,
    )
    layout = _Layout.of(
        (int(size[0]), int(size[1])), len(rows), n_columns, title=bool(title),
        column_titles=column_titles is not None, row_labels=row_labels is not None,
    )
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(layout.width / DPI, layout.height / DPI), dpi=DPI, facecolor="white")
    FigureCanvasAgg(figure)
    rasters: dict[tuple, Raster] = {}
    for r, row in enumerate(rows):
        for c, panel in enumerate(row):
            axes = figure.add_axes(layout.box(r, c))
            axes.set_axis_off()
            if panel is None:
                axes.text(0.5, 0.5, "no map", ha="center", va="center", color="0.6",
                          transform=axes.transAxes)
                continue
            key = (id(panel.vertices), id(panel.faces), parse_view(panel.view))
            if key not in rasters:
                rasters[key] = rasterise(
                    panel.vertices, panel.faces, view=panel.view,
                    size=(layout.panel_width, layout.panel_height), up=up, supersample=supersample,
                )
            image = rasters[key].image(panel.values, cmap=cmap, value_range=(low, high))
            axes.imshow(image, interpolation="none", aspect="auto")
    _annotate(figure, layout, len(rows), n_columns, column_titles, row_labels, title)
    bar_bottom = layout.height - layout.top - len(rows) * layout.panel_height
    bar_height = len(rows) * layout.panel_height
    colorbar_axes = figure.add_axes([
        (layout.left + n_columns * layout.panel_width + 12) / layout.width,
        (bar_bottom + 0.1 * bar_height) / layout.height,
        14 / layout.width,
        0.8 * bar_height / layout.height,
    ])
    mappable = matplotlib.cm.ScalarMappable(matplotlib.colors.Normalize(low, high), cmap)
    figure.colorbar(mappable, cax=colorbar_axes, label=colorbar_label)
    return figure


def _annotate(figure, layout, n_rows, n_columns, column_titles, row_labels, title) -> None:
    """Figure title, column titles and (rotated) row labels, placed in pixel bands."""
    w, h = layout.width, layout.height
    grid_centre = layout.left + n_columns * layout.panel_width / 2
    if title:
        figure.text(grid_centre / w, 1 - (EDGE + TITLE_BAND / 2) / h, title,
                    ha="center", va="center", fontsize=13, weight="bold")
    if column_titles is not None:
        y = 1 - (layout.top - COLUMN_TITLE_BAND / 2) / h
        for c, text in enumerate(column_titles):
            x = (layout.left + (c + 0.5) * layout.panel_width) / w
            figure.text(x, y, text, ha="center", va="center", fontsize=11)
    if row_labels is not None:
        for r, text in enumerate(row_labels):
            y = 1 - (layout.top + (r + 0.5) * layout.panel_height) / h
            figure.text((EDGE + ROW_LABEL_BAND / 2) / w, y, text, ha="center", va="center",
                        rotation=90, fontsize=11)


def render_maps(
    vertices: np.ndarray,
    faces: np.ndarray | None,
    maps: Sequence[np.ndarray],
    *,
    titles: Sequence[str] | None = None,
    views: Sequence[View] = ("front",),
    title: str | None = None,
    size: tuple[int, int] | None = None,
    **options,
) -> Figure:
    """Several maps on one shape, side by side (columns), from one or more views (rows).

    Parameters
    ----------
    vertices : (V, 3) float array
    faces : (F, 3) int array or None
        ``None`` draws a point cloud.
    maps : sequence of (V,) float arrays
    titles : sequence of str, optional
        One per map.
    views : sequence of views
        See :func:`parse_view`; ``"best"`` picks the viewpoint that shows the
        most of the first map (:func:`best_view`). With more than one view,
        rows are labelled.
    title : str, optional
    size : (int, int), optional
        Figure size in pixels.
    **options
        Passed to :func:`render_grid` (``cmap``, ``value_range``, ``up``, ...).
    """
    if not maps:
        raise ValueError("maps: expected at least one map to draw")
    if not views:
        raise ValueError("views: expected at least one view")
    vertices, faces = _check_shape(vertices, faces)
    for k, values in enumerate(maps):
        check_map(values, len(vertices), f"map {k + 1} ({titles[k]})" if titles else f"map {k + 1}")
    up = options.get("up", "y")
    views = [best_view(vertices, faces, maps[0], up=up) if v == BEST else v for v in views]
    panels = [[Panel(vertices, faces, values, view) for values in maps] for view in views]
    row_labels = [view_label(v) for v in views] if len(views) > 1 else None
    return render_grid(panels, column_titles=titles, row_labels=row_labels, title=title,
                       size=size, **options)
