"""Where the rays of SCS's surrounding neighbourhoods start (docs/PROTOCOL.md §1 step 3)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from datasets.synthetic import bumpy_sphere_cloud
from saliency.geometry import Neighbourhoods, pca_frames, radius_neighbourhoods
from saliency.scs._surrounding import (
    nearest_value_first,
    ray_harmonics,
    ray_starts_and_centres,
    unique_atoms,
)


def one_hood(offsets: np.ndarray, radius: float) -> tuple[np.ndarray, Neighbourhoods]:
    """The 3-D points ``0, offsets`` and the one neighbourhood of point 0 holding them all."""
    points = np.vstack([np.zeros(offsets.shape[1]), offsets])
    if points.shape[1] == 2:
        points = np.column_stack([points, np.zeros(len(points))])
    n = len(points)
    return points, Neighbourhoods(indptr=np.array([0, n]), indices=np.arange(n),
                                  radii=np.array([radius]), centres=np.array([0]))


def lattice(kind: str) -> np.ndarray:
    """Tangent offsets of a lattice patch within 2 spacings of its centre (the centre excluded)."""
    i, j = np.meshgrid(np.arange(-3, 4), np.arange(-3, 4))
    if kind == "square":
        offsets = np.column_stack([i.ravel(), j.ravel()]).astype(float)
    else:  # triangular lattice: every vertex has a hexagon of neighbours
        offsets = np.column_stack([i.ravel() + j.ravel() / 2, j.ravel() * np.sqrt(3) / 2])
    length = np.linalg.norm(offsets, axis=1)
    return offsets[(length > 0) & (length < 2 + 1e-9)]


def centres_of(points: np.ndarray, hoods: Neighbourhoods, ring: float):
    starts, centres = ray_starts_and_centres(points, hoods, pca_frames(points, hoods)[2],
                                             30.0, ring)
    return starts, centres


def turned(points: np.ndarray, in_plane: float, seed: int) -> np.ndarray:
    """``points`` turned by ``in_plane`` radians about z, then by a random 3-D rotation."""
    c, s = np.cos(in_plane), np.sin(in_plane)
    spin = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return points @ spin.T @ Rotation.random(random_state=seed).as_matrix().T + [0.3, -2.0, 5.0]


def test_ray_harmonics_divide_the_ray_count_highest_first():
    assert ray_harmonics(30).tolist() == [12, 6, 4, 3, 1]
    assert ray_harmonics(45).tolist() == [8, 4, 1]
    assert ray_harmonics(180).tolist() == [1]
    assert ray_harmonics(7).tolist() == []  # 360/7 rays do not close: no harmonic is defined


@pytest.mark.parametrize("kind", ["square", "hexagonal"])
@pytest.mark.parametrize("ring", [1.0, 0.5])
def test_a_turned_or_jittered_lattice_keeps_its_surrounding_centres(kind, ring):
    # ring 0.5 puts marks exactly half-way between lattice neighbours (exact ties)
    points, hoods = one_hood(lattice(kind), 2.0)
    starts, centres = centres_of(points, hoods, ring)
    assert starts.tolist() == [12]
    # the 12-fold harmonic of both lattices points along a lattice axis: rays at k·30°
    offsets = points[1:, :2]
    angles = np.deg2rad(30.0 * np.arange(12))
    marks = ring * 2.0 * np.column_stack([np.cos(angles), np.sin(angles)])
    gaps = ((offsets[None, :, :] - marks[:, None, :]) ** 2).sum(axis=2)
    nearest = [1 + np.flatnonzero(row <= row.min() + 1e-9).min() for row in gaps]  # exact ties
    assert sorted(centres[0]) == sorted(nearest)
    rng = np.random.default_rng(3)
    for seed, angle in enumerate(rng.uniform(0, 2 * np.pi, 6)):
        moved = turned(points, angle, seed)
        moved += rng.normal(0.0, 1e-9, moved.shape) * (seed % 2)  # every other one jittered
        moved_starts, moved_centres = centres_of(moved, hoods, ring)
        assert moved_starts.tolist() == [12]
        assert sorted(moved_centres[0]) == sorted(centres[0])


def test_a_symmetry_no_harmonic_sees_keeps_the_principal_axis_start():
    # two regular pentagons: isotropic, and Σ z^m = 0 for every m that 5 does not divide
    angles = 2 * np.pi * np.arange(5) / 5
    pentagons = np.concatenate([np.exp(1j * angles), 1.5 * np.exp(1j * (angles + 0.3))])
    points, hoods = one_hood(np.column_stack([pentagons.real, pentagons.imag]), 1.5)
    starts, centres = centres_of(points, hoods, 1.0)
    assert starts.tolist() == [-1]
    frame = pca_frames(points, hoods)[2][0]
    assert centres[0].tolist() == nearest_from_principal_axis(points, hoods, frame, 0, 1.0)


def nearest_from_principal_axis(points, hoods, frame, i, ring):
    """The paper's rule, straightforwardly: rays from the principal axis, the nearest member
    to each mark, exact ties to the lowest index."""
    members = hoods.indices[hoods.indptr[i] : hoods.indptr[i + 1]]
    members = members[members != hoods.centres[i]]
    offsets = points[members] - points[hoods.centres[i]]
    u, v = offsets @ frame[:, 2], offsets @ frame[:, 1]
    angles = np.deg2rad(30.0 * np.arange(12))
    distance = ring * hoods.radii[i]
    found = []
    for cos, sin in zip(np.cos(angles), np.sin(angles), strict=True):
        gaps = (u - distance * cos) ** 2 + (v - distance * sin) ** 2
        found.append(int(members[gaps == gaps.min()].min()))
    return found


@pytest.mark.parametrize("cloud", ["bumpy_sphere", "rectangular_lattice"])
def test_anisotropic_neighbourhoods_keep_the_papers_rays_exactly(cloud):
    if cloud == "bumpy_sphere":
        points = bumpy_sphere_cloud(800, seed=4)
        radius = 0.2
    else:  # spacing 1 by 1.5: exact distance ties everywhere, anisotropic covariance
        i, j = np.meshgrid(np.arange(12), np.arange(10))
        points = np.column_stack([i.ravel(), 1.5 * j.ravel(), np.zeros(i.size)])
        radius = 3.2
    hoods = radius_neighbourhoods(points, radius, 8)
    frames = pca_frames(points, hoods)[2]
    starts, centres = ray_starts_and_centres(points, hoods, frames)
    anisotropic = np.flatnonzero(starts == 0)
    assert len(anisotropic) > 0.9 * len(points)
    for i in anisotropic:
        assert centres[i].tolist() == nearest_from_principal_axis(points, hoods, frames[i], i, 1.0)


@pytest.mark.parametrize("ring", [1.0, 0.5])
def test_the_order_of_the_members_does_not_matter(ring):
    points, hoods = one_hood(lattice("square"), 2.0)
    points = turned(points, 0.7, 0)
    clouds = [(points, hoods)]
    sphere = bumpy_sphere_cloud(600, seed=5)
    clouds.append((sphere, radius_neighbourhoods(sphere, 0.2, 8)))
    rng = np.random.default_rng(0)
    for cloud, hood in clouds:
        shuffled = hood.indices.copy()
        for start, stop in zip(hood.indptr[:-1], hood.indptr[1:], strict=True):
            shuffled[start:stop] = rng.permutation(shuffled[start:stop])
        other = Neighbourhoods(hood.indptr, shuffled, hood.radii, hood.centres)
        frames = pca_frames(cloud, hood)[2]  # one frame for both: only the member order varies
        expected = ray_starts_and_centres(cloud, hood, frames, ring=ring)
        found = ray_starts_and_centres(cloud, other, frames, ring=ring)
        assert np.array_equal(found[0], expected[0]) and np.array_equal(found[1], expected[1])


def test_nearest_value_first_sorts_the_chosen_rows_by_distance_to_their_signal():
    values = np.array([[0.0, 0.0], [3.0, 0.0], [1.0, 1.0], [1.0, -1.0], [0.5, 0.0]])
    signals = np.array([[1.0, 0.0], [0.0, 0.0], [9.0, 9.0]])
    surrounding = np.array([[1, -1, 2, 0, 3, 4], [1, 2, -1, 4, 0, 3], [4, 3, 2, 1, 0, -1]])
    found = nearest_value_first(surrounding, values, signals, np.array([True, True, False]))
    # squared distances to (1, 0): 0 → 1, 1 → 4, 2 → 1, 3 → 1, 4 → 0.25; ties by value
    assert found[0].tolist() == [4, 0, 3, 2, 1, -1]
    # to (0, 0): 0 → 0, 1 → 9, 2 → 2, 3 → 2, 4 → 0.25
    assert found[1].tolist() == [0, 4, 3, 2, 1, -1]
    assert found[2].tolist() == surrounding[2].tolist()  # not chosen: ray order kept


def test_the_dictionary_of_an_isotropic_neighbourhood_ignores_its_tangent_frame():
    # a square lattice patch is isotropic: any orthonormal tangent pair is a valid PCA frame,
    # so the first ray and the sense of the rays are round-off's choice
    points, hoods = one_hood(lattice("square"), 2.0)
    # atom values that chain round the ring: the marks hit 8 members 45° apart, neighbours
    # agree to the tolerance (0.2 of the range 5.5 rad: 1.1) and members 90° apart do not,
    # so which atoms survive the merge depends on the order they are met in
    angle = np.mod(np.arctan2(points[:, 1], points[:, 0]), 2 * np.pi)
    values = np.column_stack([angle, np.hypot(points[:, 0], points[:, 1])])
    values[0] = [0.0, 2 * np.pi]  # the centre: outside every chain
    kept, kept_in_ray_order = set(), set()
    for turn in np.linspace(0.0, 1.0, 5):
        for sense in (1.0, -1.0):
            c, s = np.cos(turn), np.sin(turn)
            frame = np.array([[0.0, -sense * s, c], [0.0, sense * c, s], [1.0, 0.0, 0.0]])
            starts, centres = ray_starts_and_centres(points, hoods, frame[None])
            assert starts.tolist() == [12]
            ordered = nearest_value_first(centres, values, values[:1], starts != 0)
            atoms, n_atoms = unique_atoms(ordered, values, 0.2)
            kept.add(tuple(sorted(atoms[0, : n_atoms[0]])))
            raw, n_raw = unique_atoms(centres, values, 0.2)
            kept_in_ray_order.add(tuple(sorted(raw[0, : n_raw[0]])))
    assert len(kept) == 1
    assert len(kept_in_ray_order) > 1  # merged in ray order, the frame decides the atoms
