"""Simulated range scans of a mesh, and a dataset of them (after Tasse et al. 2016).

A scan is what a range scanner would record of the model from one side: a
**virtual orthographic camera** (parallel rays, a distant scanner) looks at
the model's bounding sphere from a viewpoint; its square image plane covers
the sphere's silhouette with ``resolution x resolution`` pixels, and one ray
per pixel centre is cast with trimesh's ray queries. The scan's points are
the first hits. Optional depth noise moves each point along its ray.

Viewpoints are spread evenly on the sphere by the Fibonacci lattice
(:func:`viewpoints`); Tasse et al. scanned every SHREC 2007 model from 12
viewpoints, the default here (their camera model is not published).

Ground truth on a scan follows Tasse et al.'s transfer script
(``transfer_gt_saliency_to_scans.py``): each point takes the model's value at
its *hit vertex*, and each participant keeps the selected vertices some point
hit, each as the first point that hit it; selections not visible are
dropped. The hit vertex here is the corner of the hit triangle nearest to
the hit point (their script takes the nearest vertex of the whole mesh, which
on a thin part can lie on the far, unseen side).

Ray engines: Embree through ``embreex`` when it is installed (about 20x
faster), else trimesh's pure-numpy intersector (needs ``rtree``). Both give
the same hits up to float32 round-off at triangle edges.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from datasets.derived import DerivedDataset
from datasets.model import Dataset, Model

ENGINES = ("auto", "embree", "triangle")
SCAN_SUFFIX = ".scan"


def viewpoints(n_views: int) -> np.ndarray:
    """(n_views, 3) unit vectors spread evenly on the sphere (Fibonacci lattice).

    Deterministic: view ``j`` of a K-view set is always the same direction.

    Raises
    ------
    ValueError
        ``n_views`` < 1.
    """
    if int(n_views) != n_views or n_views < 1:
        raise ValueError(
            f"scans: the number of viewpoints must be an integer >= 1, got {n_views!r}"
        )
    i = np.arange(int(n_views)) + 0.5
    polar = np.arccos(1 - 2 * i / n_views)
    azimuth = np.pi * (1 + 5**0.5) * i
    return np.column_stack([np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar),
                            np.cos(polar)])


@dataclass(frozen=True)
class RangeScan:
    """One simulated range scan of a mesh.

    Attributes
    ----------
    points : (N, 3) float64 array
        What the scanner recorded: the hits, moved along the ray by the depth
        noise (mesh units).
    hits : (N, 3) float64 array
        The exact first hits (noise-free), in pixel order.
    hit_faces : (N,) int64 array
        Triangle each ray hit.
    hit_vertices : (N,) int64 array
        Corner of that triangle nearest to the hit: where the model's
        per-vertex values (ground truth, a clean map) are read.
    pixels : (N,) int64 array
        Row-major index of the pixel of each point in the image.
    direction : (3,) float64 array
        Unit vector from the model's centre towards the camera.
    pixel_size : float
        Spacing of the rays (mesh units).
    """

    points: np.ndarray
    hits: np.ndarray
    hit_faces: np.ndarray
    hit_vertices: np.ndarray
    pixels: np.ndarray
    direction: np.ndarray
    pixel_size: float


def _image_basis(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors spanning the image plane perpendicular to ``direction``."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(direction[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    right = np.cross(helper, direction)
    right /= np.linalg.norm(right)
    return right, np.cross(direction, right)


def _intersector(vertices: np.ndarray, faces: np.ndarray, engine: str):
    import trimesh  # only to scan: importing the module (the CLI does) does not load it

    mesh = trimesh.Trimesh(vertices, faces, process=False)
    if engine == "embree":
        from trimesh.ray.ray_pyembree import RayMeshIntersector
    else:
        from trimesh.ray.ray_triangle import RayMeshIntersector
    return RayMeshIntersector(mesh)


def _resolve_engine(engine: str) -> str:
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if engine == "triangle":
        return engine
    try:
        import embreex  # noqa: F401
    except ImportError:
        if engine == "embree":
            raise ValueError(
                "engine embree: the embreex package is not installed "
                "(pip install 'pcsal[fast-scans]')"
            ) from None
        return "triangle"
    return "embree"


def scan_mesh(
    vertices: np.ndarray,
    faces: np.ndarray,
    direction: np.ndarray,
    *,
    resolution: int = 128,
    depth_noise: float = 0.0,
    seed: int | np.random.SeedSequence = 0,
    engine: str = "auto",
) -> RangeScan:
    """Scan a triangle mesh with an orthographic camera looking along ``-direction``.

    Parameters
    ----------
    vertices : (V, 3) float array
    faces : (F, 3) int array
    direction : (3,) float array
        From the model towards the camera (normalised here).
    resolution : int
        Pixels along each side of the image, which covers the bounding
        sphere's diameter (centre: the bounding-box centre; radius: the
        largest vertex distance from it). At least 2.
    depth_noise : float
        σ of the Gaussian noise along each ray, as a fraction of the pixel
        size; 0 for none.
    seed : int or SeedSequence
        Seed of the depth noise.
    engine : {"auto", "embree", "triangle"}
        Ray engine; ``auto`` takes Embree when ``embreex`` is installed.

    Returns
    -------
    RangeScan
        Possibly with no points (a degenerate mesh seen edge-on).

    Raises
    ------
    ValueError
        No faces, a zero direction, a resolution below 2, negative or
        non-finite depth noise, or an unknown or missing engine.
    """
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    if faces is None or len(faces) == 0:
        raise ValueError("faces: a range scan needs a triangle mesh, got no faces")
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    direction = np.asarray(direction, dtype=np.float64).reshape(3)
    length = np.linalg.norm(direction)
    if not np.isfinite(length) or length == 0:
        raise ValueError(f"direction must be a non-zero 3-vector, got {direction.tolist()}")
    if int(resolution) != resolution or resolution < 2:
        raise ValueError(f"resolution must be an integer >= 2 pixels, got {resolution!r}")
    if not (np.isfinite(depth_noise) and depth_noise >= 0):
        raise ValueError(f"depth_noise must be a finite fraction >= 0, got {depth_noise!r}")
    direction = direction / length
    resolution = int(resolution)
    centre = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
    radius = float(np.linalg.norm(vertices - centre, axis=1).max())
    pixel_size = 2 * radius / resolution
    # cast in the camera frame (x right, y up, z towards the camera): rays along -z keep the
    # pure-numpy engine's per-ray bounding boxes thin
    frame = np.vstack([*_image_basis(direction), direction])
    offsets = (np.arange(resolution) + 0.5) * pixel_size - radius
    rows, cols = np.meshgrid(offsets, offsets, indexing="ij")
    origins = np.column_stack([cols.ravel(), rows.ravel(), np.full(cols.size, 2 * radius)])
    rays = np.broadcast_to(np.array([0.0, 0.0, -1.0]), origins.shape)
    intersector = _intersector((vertices - centre) @ frame.T, faces, _resolve_engine(engine))
    hits, pixels, hit_faces = intersector.intersects_location(origins, rays, multiple_hits=False)
    order = np.argsort(pixels, kind="stable")
    hits = np.asarray(hits, dtype=np.float64)[order].reshape(-1, 3) @ frame + centre
    pixels = np.asarray(pixels, dtype=np.int64)[order]
    hit_faces = np.asarray(hit_faces, dtype=np.int64)[order]
    corners = faces[hit_faces]
    gaps = np.linalg.norm(vertices[corners] - hits[:, None, :], axis=2)
    hit_vertices = corners[np.arange(len(corners)), np.argmin(gaps, axis=1)] if len(corners) \
        else np.zeros(0, dtype=np.int64)
    points = hits
    if depth_noise:
        shifts = np.random.default_rng(seed).normal(0.0, depth_noise * pixel_size, len(hits))
        points = hits + shifts[:, None] * direction
    return RangeScan(points, hits, hit_faces, hit_vertices.astype(np.int64), pixels, direction,
                     pixel_size)


def scan_selections(selected: Sequence[np.ndarray], hit_vertices: np.ndarray
                    ) -> list[np.ndarray]:
    """Selections of mesh vertices carried onto a scan (Tasse et al.'s transfer).

    Parameters
    ----------
    selected : sequence of (K_u,) int arrays
        Each participant's selected vertex indices on the mesh.
    hit_vertices : (N,) int array
        :attr:`RangeScan.hit_vertices`.

    Returns
    -------
    list of (K'_u,) int64 arrays
        For each participant, the scan points (indices into the scan) that
        are the first to hit one of its selected vertices; a selected vertex
        no point hit is dropped, so a list may be empty.
    """
    hit_vertices = np.asarray(hit_vertices, dtype=np.int64)
    seen, first_point = np.unique(hit_vertices, return_index=True)
    carried = []
    for vertices in selected:
        vertices = np.unique(np.asarray(vertices, dtype=np.int64))
        where = np.searchsorted(seen, vertices)
        visible = (where < len(seen)) & (seen[np.minimum(where, len(seen) - 1)] == vertices)
        carried.append(np.sort(first_point[where[visible]]).astype(np.int64))
    return carried


def scan_model(model: Model, scan: RangeScan, scan_id: str) -> Model:
    """The model a method sees in ``scan``: a bare cloud with the ground truth carried onto it.

    Its vertices are the exact hits (where values belong), its points the
    recorded (noisy) ones; ground truth is the model's at the hit vertices;
    participants (or ``positive_vertices``) keep what the scan saw, and a
    participant who saw nothing is dropped (with none left, the scan has no
    positives and scoring it fails with a clear error).
    """
    truth = None if model.ground_truth is None else model.ground_truth[scan.hit_vertices]
    participants = None
    positives = None
    if model.participants is not None:  # a participant who sees nothing is dropped
        participants = [p for p in scan_selections(model.participants, scan.hit_vertices)
                        if len(p)]
    elif getattr(model, "positive_vertices", None) is not None:
        positives = scan_selections([model.positive_vertices], scan.hit_vertices)[0]
    extra = {} if positives is None else {"positive_vertices": positives}
    return Model(scan_id, model.class_name, scan.hits, None, points=scan.points,
                 ground_truth=truth, participants=participants, **extra)


class RangeScanDataset(DerivedDataset):
    """``n_views`` simulated range scans of every model of a mesh dataset.

    Model ids are ``<base id>.scan<j>`` (j = 1 .. n_views, two digits), in
    base order, each base model's scans together; :meth:`scan_of` splits an
    id back. Every scan is recomputed on load (deterministic).

    When the base has ground truth, a scan that sees none of the selected
    vertices cannot be scored (no positives, and a ground truth that is
    constant): it is left out of ``ids`` and listed in ``unseen_ids``. Finding
    them scans every model once, on first use of ``ids``; that pass keeps each
    scan's ground truth and hit vertices (in this process only, not pickled),
    so that the reference histogram and stability need no rescan.

    Parameters
    ----------
    base : Dataset
        Its models must be meshes whose points are their vertices.
    n_views : int
        Viewpoints per model (:func:`viewpoints`), >= 1.
    resolution, depth_noise, engine
        As :func:`scan_mesh`.
    seed : int
        Seed of the depth noise (per scan from ``(seed, id)``).
    """

    def __init__(self, base: Dataset, n_views: int = 12, *, resolution: int = 128,
                 depth_noise: float = 0.0, seed: int = 0, engine: str = "auto") -> None:
        super().__init__(base)
        self.directions = viewpoints(n_views)
        self.n_views = int(n_views)
        if int(resolution) != resolution or resolution < 2:
            raise ValueError(f"resolution must be an integer >= 2 pixels, got {resolution!r}")
        if not (np.isfinite(depth_noise) and depth_noise >= 0):
            raise ValueError(f"depth_noise must be a finite fraction >= 0, got {depth_noise!r}")
        _resolve_engine(engine)
        self.resolution = int(resolution)
        self.depth_noise = float(depth_noise)
        self.seed = int(seed)
        self.engine = engine
        self._ids: list[str] | None = None
        self._unseen: list[str] = []
        self._carried: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    def __getstate__(self) -> dict:
        # workers recompute what they load: do not ship every scan's arrays with each task
        return {**self.__dict__, "_carried": {}}

    @property
    def ids(self) -> list[str]:  # type: ignore[override]
        if self._ids is None:
            self._ids, self._unseen = [], []
            for base_id in self.base.ids:
                model = self.base.load(base_id) if self.base.has_ground_truth else None
                for view in range(1, self.n_views + 1):
                    name = scan_id(base_id, view)
                    if model is None:
                        self._ids.append(name)
                        continue
                    scan = self._scan(model, name, view)
                    scanned = scan_model(model, scan, name)
                    if _has_positives(scanned):
                        self._ids.append(name)
                        self._carried[name] = (scanned.ground_truth, scan.hit_vertices)
                    else:
                        self._unseen.append(name)
        return self._ids

    @property
    def unseen_ids(self) -> list[str]:
        """Scans left out because they see no selected vertex."""
        self.ids  # noqa: B018 - finds them
        return list(self._unseen)

    def describe(self) -> str:
        text = super().describe()
        if self.unseen_ids:
            text += (f"; {len(self.unseen_ids)} of {len(self.ids) + len(self.unseen_ids)} scans "
                     "see no selected vertex and are left out")
        return text

    def derivation(self) -> str:
        # the engine is left out: both give the same scan
        return (f"range scans: {self.n_views} orthographic views, {self.resolution} px, "
                f"depth noise {self.depth_noise:g} px, seed {self.seed}")

    def scan_of(self, model_id: str) -> tuple[str, int]:
        """``"<id>.scan07"`` -> ``("<id>", 7)``.

        Raises
        ------
        ValueError
            Not a scan id of this dataset.
        """
        base_id, suffix, view = model_id.rpartition(SCAN_SUFFIX)
        if not suffix or not view.isdigit() or not 1 <= int(view) <= self.n_views:
            raise ValueError(f"{model_id!r} is not a scan id (<id>{SCAN_SUFFIX}1 .. "
                             f"<id>{SCAN_SUFFIX}{self.n_views:02d})")
        return base_id, int(view)

    def _scan(self, model: Model, model_id: str, view: int) -> RangeScan:
        if model.faces is None:
            raise ValueError(
                f"model {model.id}: a range scan needs a mesh, but it is a point cloud"
            )
        noise_seed = np.random.SeedSequence([self.seed, zlib.crc32(model_id.encode())])
        return scan_mesh(model.vertices, model.faces, self.directions[view - 1],
                         resolution=self.resolution, depth_noise=self.depth_noise,
                         seed=noise_seed, engine=self.engine)

    def scan(self, model_id: str) -> tuple[Model, RangeScan]:
        """The base model and the :class:`RangeScan` behind a scan id."""
        base_id, view = self.scan_of(model_id)
        model = self.base.load(base_id)
        return model, self._scan(model, model_id, view)

    def load(self, model_id: str) -> Model:
        model, scan = self.scan(model_id)
        return scan_model(model, scan, model_id)

    def ground_truth(self, model_id: str) -> np.ndarray | None:
        """The scan's ground truth; kept from the pass that found ``ids`` (no rescan)."""
        self.ids  # noqa: B018 - fills the kept arrays
        if model_id in self._carried:
            return self._carried[model_id][0]
        return self.load(model_id).ground_truth

    def hit_vertices(self, model_id: str) -> np.ndarray:
        """:attr:`RangeScan.hit_vertices` of a scan id (kept from the ``ids`` pass when there)."""
        self.ids  # noqa: B018 - fills the kept arrays
        if model_id in self._carried:
            return self._carried[model_id][1]
        return self.scan(model_id)[1].hit_vertices

    def class_of(self, model_id: str) -> str:
        return self.base.class_of(self.scan_of(model_id)[0])


def _has_positives(model: Model) -> bool:
    return model.positives is not None and len(model.positives) > 0


def scan_id(model_id: str, view: int) -> str:
    """Id of view ``view`` (1-based) of ``model_id``: ``"<id>.scan07"``."""
    return f"{model_id}{SCAN_SUFFIX}{view:02d}"
