"""The synthetic benchmark (``synthetic``): the embedded default dataset.

Generated in code, deterministic by ``seed``, small enough that every method,
every metric and the human baseline run on all of it in well under a minute.
Six classes of four models each; every mesh is closed, has a few thousand
vertices at most, is centred on its centroid, scaled to unit surface area
(as the SchellingData meshes are) and randomly rotated.

What "salient" means here
-------------------------
Each model is built around a list of **salient vertices**, the features a
person would point at, placed by construction:

``spiky_sphere``
    A sphere with 3, 4, 5 or 6 Gaussian spikes (radial bumps of height
    0.5–0.7 radii, angular width 0.2 rad) in well-separated directions.
    Salient: each spike's tip vertex.
``rounded_box``
    A super-ellipsoid ``|x/a|^8 + |y/b|^8 + |z/c|^8 = 1`` with side ratios
    drawn in [0.6, 1.4]: a box with rounded edges. Salient: the 8 corner
    vertices (the vertex of each octant farthest along that octant's diagonal).
``creature``
    An ellipsoid body (semi-axes 1.5, 0.8, 0.7) with four legs, a head and,
    for two of the four models, a tail: narrow radial limbs (angular width
    0.15 rad, length 0.7–1.1 body radii). Salient: each limb's tip vertex.
``bumpy_torus``
    A torus (radii 1 and 0.35) with 3 to 6 Gaussian bumps (height 0.3,
    width 0.12) on its outer half. Salient: each bump's peak vertex.
``spindle``
    A surface of revolution whose radius is ``1 - z²`` (a conical tip) at
    the pointed ends and ``sqrt(1 - z²)`` (round) otherwise; length 1.5–2.5
    times the width. Two models have two pointed ends, two have one.
    Salient: the vertex at each pointed end.
``blob``
    A sphere with three broad, shallow radial swellings (angular width
    1 rad, height ±0.15): smooth everywhere. **No** salient vertices: a
    negative control on which no method should beat chance.

Simulated participants
----------------------
``n_participants`` (default 24) per model. Each one selects every salient
vertex with probability 0.75 (at least one); a selection lands near the
feature, not on it: a vertex drawn with probability proportional to its
area times ``exp(-d² / 2σ_p²)``, d the edge-graph (surface) distance from
the feature's vertex, σ_p = 0.02 (2 % of sqrt(surface area)), d <= 3σ_p.
With probability 0.15 a participant also selects one vertex uniformly at
random (the occasional stray pick); on a ``blob`` every participant selects
3 vertices uniformly at random.

The ground-truth map is built from the participants' selections with
:func:`metrics.saliency_from_points` (the same map-from-points the human
baseline uses), so HS works on this dataset as on the real one.

The default (seed 0, 24 participants) is not generated on the user's machine:
it is read from the file shipped in the package (:mod:`datasets.synthetic_release`),
so that its bytes, its checksum and every score on it are the same on every
CPU and library version. Other seeds are generated here, equal to round-off.

The salient vertices are available for *tests* through
:meth:`SyntheticDataset.salient_vertices`; they are not part of a
:class:`~datasets.model.Model`, so a method never sees them.
"""

from __future__ import annotations

import functools
import hashlib
import json
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph
from scipy.spatial.transform import Rotation

from datasets.io import atomic_write
from datasets.io.storage import data_home
from datasets.model import Dataset, Model
from datasets.synthetic_release import (
    RELEASE_PARTICIPANTS,
    RELEASE_SEED,
    RELEASE_VERSION,
    read_release,
)
from metrics.ground_truth import saliency_from_points
from saliency.geometry import triangle_areas, vertex_areas

ICOSPHERE_SUBDIVISIONS = 4  # 2562 vertices
TORUS_GRID = (72, 28)  # 2016 vertices
PARTICIPANT_SIGMA = 0.02
SELECT_PROBABILITY = 0.75
STRAY_PROBABILITY = 0.15
BLOB_PICKS = 3


@dataclass(frozen=True)
class SyntheticShape:
    """One generated mesh and its salient vertices (indices into ``vertices``)."""

    vertices: np.ndarray
    faces: np.ndarray
    salient: np.ndarray


@functools.cache
def _unit_icosphere() -> tuple[np.ndarray, np.ndarray]:
    import trimesh  # only to generate: a model read back from its file does not need it

    sphere = trimesh.creation.icosphere(subdivisions=ICOSPHERE_SUBDIVISIONS)
    directions = np.asarray(sphere.vertices, dtype=np.float64)
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    return directions, np.asarray(sphere.faces, dtype=np.int64)


def _nearest_direction(directions: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """Index of the sphere vertex closest to each wanted unit direction."""
    return np.argmax(wanted @ directions.T, axis=1)


def _spread_directions(count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` unit directions far apart: a regular configuration, randomly rotated."""
    configurations = {
        3: [[1, 0, 0], [-0.5, 0.866, 0], [-0.5, -0.866, 0]],
        4: [[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]],
        5: [[0, 0, 1], [0, 0, -1], [1, 0, 0], [-0.5, 0.866, 0], [-0.5, -0.866, 0]],
        6: [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
    }
    base = np.asarray(configurations[count], dtype=np.float64)
    base /= np.linalg.norm(base, axis=1, keepdims=True)
    return Rotation.random(random_state=rng).apply(base)


def _radial_bumps(
    directions: np.ndarray, centres: np.ndarray, heights: np.ndarray, width: float
) -> np.ndarray:
    """Sum of Gaussian bumps over the sphere: ``Σ h_i exp(-(1 - u·c_i) / width²)``."""
    return np.exp(-(1.0 - directions @ centres.T) / width**2) @ heights


def _spiky_sphere(index: int, rng: np.random.Generator) -> SyntheticShape:
    directions, faces = _unit_icosphere()
    tips = _nearest_direction(directions, _spread_directions(3 + index, rng))
    heights = rng.uniform(0.5, 0.7, size=len(tips))
    radius = 1.0 + _radial_bumps(directions, directions[tips], heights, 0.2)
    return SyntheticShape(directions * radius[:, None], faces, tips)


def _rounded_box(index: int, rng: np.random.Generator) -> SyntheticShape:
    del index  # the side ratios vary by the random draw alone
    directions, faces = _unit_icosphere()
    sides = rng.uniform(0.6, 1.4, size=3)
    exponent = 8.0
    points = directions / (np.abs(directions) ** exponent).sum(axis=1, keepdims=True) ** (
        1 / exponent
    )
    points *= sides
    signs = np.array([[sx, sy, sz] for sx in (1, -1) for sy in (1, -1) for sz in (1, -1)])
    corners = np.argmax((points / sides) @ signs.T, axis=0)
    return SyntheticShape(points, faces, corners)


def _creature(index: int, rng: np.random.Generator) -> SyntheticShape:
    directions, faces = _unit_icosphere()
    body = np.array([1.5, 0.8, 0.7])
    body_radius = 1.0 / np.sqrt(((directions / body) ** 2).sum(axis=1))
    limbs = [[0.6, 0.5, -1], [0.6, -0.5, -1], [-0.6, 0.5, -1], [-0.6, -0.5, -1], [1, 0, 0.35]]
    if index % 2 == 1:
        limbs.append([-1, 0, 0.25])  # a tail
    wanted = np.asarray(limbs, dtype=np.float64) + rng.normal(0, 0.08, size=(len(limbs), 3))
    wanted /= np.linalg.norm(wanted, axis=1, keepdims=True)
    tips = _nearest_direction(directions, wanted)
    lengths = rng.uniform(0.7, 1.1, size=len(tips))
    radius = body_radius + _radial_bumps(directions, directions[tips], lengths, 0.15)
    return SyntheticShape(directions * radius[:, None], faces, tips)


def _torus_grid(n_major: int, n_minor: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Angles (u, v) of the grid vertices and its triangles (wrapping around)."""
    u, v = np.meshgrid(
        np.arange(n_major) * 2 * np.pi / n_major,
        np.arange(n_minor) * 2 * np.pi / n_minor,
        indexing="ij",
    )
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    a = i * n_minor + j
    b = ((i + 1) % n_major) * n_minor + j
    c = ((i + 1) % n_major) * n_minor + (j + 1) % n_minor
    d = i * n_minor + (j + 1) % n_minor
    faces = np.concatenate([np.stack([a, b, c], -1), np.stack([a, c, d], -1)]).reshape(-1, 3)
    return u.ravel(), v.ravel(), faces


def _bumpy_torus(index: int, rng: np.random.Generator) -> SyntheticShape:
    n_major, n_minor = TORUS_GRID
    u, v, faces = _torus_grid(n_major, n_minor)
    major, minor = 1.0, 0.35
    normals = np.column_stack([np.cos(v) * np.cos(u), np.cos(v) * np.sin(u), np.sin(v)])
    ring = np.column_stack([np.cos(u), np.sin(u), np.zeros_like(u)]) * major
    plain = ring + minor * normals
    count = 3 + index
    around = (np.arange(count) + rng.uniform(-0.2, 0.2, size=count)) * n_major / count
    across = rng.uniform(-0.25, 0.25, size=count) * n_minor  # outer half: |v| < π/2
    peaks = (np.round(around).astype(int) % n_major) * n_minor + (
        np.round(across).astype(int) % n_minor
    )
    distances = np.linalg.norm(plain[:, None, :] - plain[peaks][None, :, :], axis=2)
    height = (0.3 * np.exp(-(distances**2) / (2 * 0.12**2))).sum(axis=1)
    return SyntheticShape(plain + height[:, None] * normals, faces, peaks)


def _spindle(index: int, rng: np.random.Generator) -> SyntheticShape:
    directions, faces = _unit_icosphere()
    axis_vertex = 0
    axis = directions[axis_vertex]
    opposite = int(np.argmin(directions @ axis))
    frame = np.linalg.svd(axis[None, :])[2]  # rows: axis, then two perpendicular unit vectors
    z = directions @ axis
    across = directions @ frame[1:].T
    across /= np.maximum(np.linalg.norm(across, axis=1, keepdims=True), 1e-12)
    pointed_both = index < 2
    round_profile = np.sqrt(np.clip(1 - z**2, 0, None))
    pointed_profile = 1 - z**2
    profile = np.where((z > 0) | pointed_both, pointed_profile, round_profile)
    length = rng.uniform(1.5, 2.5)
    points = length * z[:, None] * axis + profile[:, None] * (across @ frame[1:])
    tips = [axis_vertex, opposite] if pointed_both else [axis_vertex]
    return SyntheticShape(points, faces, np.asarray(tips))


def _blob(index: int, rng: np.random.Generator) -> SyntheticShape:
    del index
    directions, faces = _unit_icosphere()
    centres = Rotation.random(random_state=rng).apply(np.eye(3))
    heights = rng.choice([-0.15, 0.15], size=3)
    radius = 1.0 + _radial_bumps(directions, centres, heights, 1.0)
    return SyntheticShape(directions * radius[:, None], faces, np.empty(0, dtype=np.int64))


GENERATORS: dict[str, Callable[[int, np.random.Generator], SyntheticShape]] = {
    "spiky_sphere": _spiky_sphere,
    "rounded_box": _rounded_box,
    "creature": _creature,
    "bumpy_torus": _bumpy_torus,
    "spindle": _spindle,
    "blob": _blob,
}
SYNTHETIC_CLASSES: tuple[str, ...] = tuple(GENERATORS)
MODELS_PER_CLASS = 4


def _place(shape: SyntheticShape, rng: np.random.Generator) -> SyntheticShape:
    """Centre, scale to unit surface area, rotate randomly."""
    vertices = shape.vertices - shape.vertices.mean(axis=0)
    vertices /= np.sqrt(triangle_areas(vertices, shape.faces).sum())
    vertices = Rotation.random(random_state=rng).apply(vertices)
    return SyntheticShape(vertices, shape.faces, np.asarray(shape.salient, dtype=np.int64))


def _edge_graph(vertices: np.ndarray, faces: np.ndarray) -> sparse.csr_matrix:
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges = np.unique(np.sort(edges, axis=1), axis=0)
    lengths = np.linalg.norm(vertices[edges[:, 0]] - vertices[edges[:, 1]], axis=1)
    n = len(vertices)
    graph = sparse.coo_matrix((lengths, (edges[:, 0], edges[:, 1])), shape=(n, n))
    return (graph + graph.T).tocsr()


def simulate_participants(
    shape: SyntheticShape, n_participants: int, rng: np.random.Generator
) -> list[np.ndarray]:
    """Selections of simulated participants (see the module docstring).

    Returns
    -------
    list of ``n_participants`` (K_u,) int64 arrays of vertex indices.
    """
    vertices, faces = shape.vertices, shape.faces
    n_vertices = len(vertices)
    if len(shape.salient) == 0:
        return [
            rng.choice(n_vertices, size=BLOB_PICKS, replace=False) for _ in range(n_participants)
        ]
    vertex_area = vertex_areas(faces, triangle_areas(vertices, faces), n_vertices)
    distances = csgraph.dijkstra(
        _edge_graph(vertices, faces), indices=shape.salient, limit=3 * PARTICIPANT_SIGMA
    )
    near = np.exp(-(distances**2) / (2 * PARTICIPANT_SIGMA**2)) * vertex_area  # 0 beyond 3σ_p
    near /= near.sum(axis=1, keepdims=True)
    participants = []
    for _ in range(n_participants):
        chosen = np.flatnonzero(rng.random(len(shape.salient)) < SELECT_PROBABILITY)
        if len(chosen) == 0:
            chosen = rng.integers(len(shape.salient), size=1)
        picks = [rng.choice(n_vertices, p=near[feature]) for feature in chosen]
        if rng.random() < STRAY_PROBABILITY:
            picks.append(rng.integers(n_vertices))
        participants.append(np.asarray(picks, dtype=np.int64))
    return participants


@dataclass(frozen=True)
class _GeneratedModel:
    shape: SyntheticShape
    participants: tuple[np.ndarray, ...]
    ground_truth: np.ndarray


def _streams(seed: int, class_name: str, index: int) -> list[np.random.SeedSequence]:
    """Independent seeds for a model's shape and its participants."""
    return np.random.SeedSequence([seed, SYNTHETIC_CLASSES.index(class_name), index]).spawn(2)


@functools.lru_cache(maxsize=256)
def _shape(seed: int, class_name: str, index: int) -> SyntheticShape:
    rng = np.random.default_rng(_streams(seed, class_name, index)[0])
    return _place(GENERATORS[class_name](index, rng), rng)


def generate_model(seed: int, class_name: str, index: int, n_participants: int
                   ) -> _GeneratedModel:
    """Generate one model on this machine (no file read or written)."""
    shape = _shape(seed, class_name, index)
    rng = np.random.default_rng(_streams(seed, class_name, index)[1])
    participants = simulate_participants(shape, n_participants, rng)
    ground_truth = saliency_from_points((shape.vertices, shape.faces), participants)
    return _GeneratedModel(shape, tuple(participants), np.asarray(ground_truth, dtype=np.float64))


@functools.cache
def _generator_code() -> str:
    """Hash of what a generated model depends on besides its arguments: the sources of
    ``datasets``, ``metrics`` (the ground-truth map) and ``saliency`` (areas), and the
    versions of numpy (the random streams), scipy and trimesh (the base meshes)."""
    import scipy

    from saliency._kernel_cache import sources_hash

    root = Path(__file__).resolve().parents[1]
    parts = [sources_hash(root / name) for name in ("datasets", "metrics", "saliency")]
    return "-".join([*parts, np.__version__, scipy.__version__, metadata.version("trimesh")])


def generated_path(seed: int, class_name: str, index: int, n_participants: int) -> Path:
    """Where a generated model is kept: ``data_home()/synthetic/<sha256 of its arguments and
    of the generating code>.npz``."""
    key = json.dumps([seed, class_name, index, n_participants, _generator_code()])
    return data_home() / "synthetic" / f"{hashlib.sha256(key.encode()).hexdigest()}.npz"


def _save_generated(path: Path, model: _GeneratedModel) -> None:
    participants = model.participants
    with atomic_write(path, "wb") as handle:
        np.savez(handle, vertices=model.shape.vertices, faces=model.shape.faces,
                 salient=model.shape.salient, ground_truth=model.ground_truth,
                 selected=np.concatenate(participants) if participants else np.empty(0, np.int64),
                 counts=np.array([len(p) for p in participants], dtype=np.int64))


def _load_generated(path: Path) -> _GeneratedModel:
    with np.load(path) as stored:
        shape = SyntheticShape(stored["vertices"], stored["faces"], stored["salient"])
        ends = np.cumsum(stored["counts"])
        selected = stored["selected"]
        participants = tuple(selected[end - count:end]
                             for end, count in zip(ends, stored["counts"], strict=True))
        return _GeneratedModel(shape, participants, stored["ground_truth"])


@functools.lru_cache(maxsize=256)
def _generate(seed: int, class_name: str, index: int, n_participants: int) -> _GeneratedModel:
    """One model: the default's from the shipped file (:mod:`datasets.synthetic_release`, the
    same bytes on every machine), any other generated once per machine and code.

    A generated one is kept in :func:`generated_path` **[choice]**: the participants' geodesic
    ground truth costs more than reading it back, in every process that loads
    the model (a run's parent and each of its workers, every rerun); a file
    that cannot be read is generated again and replaced. Kept per process too.
    """
    if (seed, n_participants) == (RELEASE_SEED, RELEASE_PARTICIPANTS):
        shipped = read_release()[f"{class_name}_{index + 1}"]
        return _GeneratedModel(SyntheticShape(shipped.vertices, shipped.faces, shipped.salient),
                               shipped.participants, shipped.ground_truth)
    path = generated_path(seed, class_name, index, n_participants)
    if path.is_file():
        try:
            return _load_generated(path)
        except (OSError, ValueError, KeyError, zipfile.BadZipFile):
            pass
    model = generate_model(seed, class_name, index, n_participants)
    try:
        _save_generated(path, model)
    except OSError:  # a read-only cache: generate every time
        pass
    return model


class SyntheticDataset(Dataset):
    """The synthetic benchmark: 6 classes x 4 models, generated lazily and kept on disk.

    Parameters
    ----------
    seed : int
        Every shape, rotation and participant derives from it (and from the
        model's class and index, not from the loading order).
    n_participants : int
        Simulated participants per model (>= 2, so that the human baseline
        has someone to compare with).

    Notes
    -----
    Ids are ``"<class>_<k>"`` with k = 1..4, e.g. ``"spiky_sphere_1"``.
    """

    name = "synthetic"
    classes = SYNTHETIC_CLASSES

    def __init__(self, seed: int = 0, n_participants: int = 24) -> None:
        if int(n_participants) < 2:
            raise ValueError(f"n_participants must be >= 2, got {n_participants!r}")
        self.seed = int(seed)
        self.n_participants = int(n_participants)
        self.ids = [f"{c}_{k}" for c in SYNTHETIC_CLASSES for k in range(1, MODELS_PER_CLASS + 1)]

    def _parse(self, model_id: str) -> tuple[str, int]:
        class_name, _, number = str(model_id).rpartition("_")
        if class_name not in GENERATORS or not number.isdigit() or not (
            1 <= int(number) <= MODELS_PER_CLASS
        ):
            raise ValueError(
                f"synthetic: no model with id {model_id!r} (ids are <class>_<1..{MODELS_PER_CLASS}>"
                f" with class one of {', '.join(SYNTHETIC_CLASSES)})"
            )
        return class_name, int(number) - 1

    def class_of(self, model_id: str) -> str:
        return self._parse(model_id)[0]

    @property
    def has_ground_truth(self) -> bool:
        return True

    def _generated(self, model_id: str) -> _GeneratedModel:
        class_name, index = self._parse(model_id)
        return _generate(self.seed, class_name, index, self.n_participants)

    def load(self, model_id: str) -> Model:
        generated = self._generated(model_id)
        return Model(
            id=str(model_id),
            class_name=self.class_of(model_id),
            vertices=generated.shape.vertices.copy(),
            faces=generated.shape.faces.copy(),
            ground_truth=generated.ground_truth.copy(),
            participants=[p.copy() for p in generated.participants],
        )

    def salient_vertices(self, model_id: str) -> np.ndarray:
        """The vertices the model was built to have salient (for tests; empty for a blob).

        Returns
        -------
        (S,) int64 array of vertex indices.
        """
        return self._generated(model_id).shape.salient.copy()

    def describe(self) -> str:
        return (
            f"synthetic (seed {self.seed}): {len(self.ids)} generated models, "
            f"{len(self.classes)} classes x {MODELS_PER_CLASS} ({', '.join(self.classes)}), "
            f"{self.n_participants} simulated participants each, ground truth from their points"
            + (f"; shipped release v{RELEASE_VERSION}"
               if (self.seed, self.n_participants) == (RELEASE_SEED, RELEASE_PARTICIPANTS)
               else "; generated on this machine")
        )


__all__ = ["SYNTHETIC_CLASSES", "SyntheticDataset", "SyntheticShape", "simulate_participants"]


def bumpy_sphere_cloud(n: int, seed: int = 0) -> np.ndarray:
    """(n, 3) random points on a bumpy sphere (a closed surface with features).

    Any size, cheap to make: the dense cloud of the readings study's cost gate,
    of ``benchmarks/perf/bench_scs.py`` and of tests that need many points (a
    radius in units of ``R`` holds ~100x more points at 10^6 points than on a
    SHREC mesh).
    """
    rng = np.random.default_rng(seed)
    directions = rng.normal(size=(n, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    height = 0.1 * np.sin(5 * directions[:, 0]) * np.cos(4 * directions[:, 1])
    height += 0.2 * np.exp(-20 * ((directions[:, 2] - 0.9) ** 2))
    return directions * (1 + height)[:, None]
