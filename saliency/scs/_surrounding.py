"""Surrounding neighbourhoods from tangent-plane rays (docs/PROTOCOL.md §1 step 3; paper §3.4.2).

For a neighbourhood ``N(p_i)`` with PCA frame (normal, two tangents) and
radius ``r_i``: project its points onto the tangent plane through ``p_i``,
trace rays from ``p_i`` every ``θ`` degrees, mark the point at distance
``ring · r_i`` on each ray, and take for each mark the nearest projected
member of ``N(p_i)`` (the centre excluded). The 3-D points found are the
centres ``q`` of the surrounding neighbourhoods whose descriptors form the
dictionary of ``p_i``. Duplicates (two marks hitting the same ``q``) are
kept once.

**Where the rays start** **[choice]**: the paper does not say. Its
construction suggests the principal tangent axis (largest PCA eigenvalue),
which is the start used wherever the tangent covariance is anisotropic,
``λ_max - λ_mid > DEGENERACY_TOLERANCE · (λ_max + λ_mid)``. The ray set
``{kθ}`` with ``360/θ`` an even integer is symmetric under reflections, so the
arbitrary signs of the PCA axes do not change the marks.

On an isotropic neighbourhood (``λ_max = λ_mid``: the regular square and
hexagonal lattices of CAD-like meshes) that axis is undefined and round-off
picks it, turning the rays. There the start comes from the angular harmonics
of the projected members: with ``z_j = u_j + i v_j`` the tangent offset of
member ``j`` from ``p_i``, ``ψ_m = arg(Σ_j z_j^m) / m`` is defined modulo
``360°/m``. (The principal axis itself is the ``m = 2`` harmonic of the
centred offsets, defined modulo 180°, a multiple of θ; that is why its sign
does not matter.) For every ``m`` dividing the ray count ``R = 360/θ``,
``360°/m`` is a multiple of θ, so the ray set ``{ψ_m + kθ}`` is well
defined, turns with the neighbourhood and ignores the axes' signs and
handedness. The first harmonic of :func:`ray_harmonics` (``m = 12, 6, 4, 3,
1`` for ``θ = 30°``) whose sum is not negligible,
``|Σ z^m| > DEGENERACY_TOLERANCE · Σ |z|^m``, starts the rays. If none is
(a neighbourhood symmetric under rotations of an order that does not divide
``R``), the principal-axis start is kept: no direction is defined by the
points, and nothing better exists. ``m = 2`` is not tried: on an isotropic
neighbourhood of ``n`` members ``Σ z²`` is only ``(Σ z)² / n``.

*Highest harmonic first*, not lowest: the rays are invariant under a turn by
θ, so what has to be fixed is an angle modulo θ, which the ``m = R``
harmonic measures directly; its error from a relative perturbation ``ε`` of
the offsets is about ``ε / (m ρ_m)`` with ``ρ_m = |Σ z^m| / Σ |z|^m``. The low
harmonics of a symmetric set are zero up to noise: on the isotropic
neighbourhoods of the SHREC meshes 104-120 and 143-160 (SCS's default
neighbourhoods, 11 122 of them), lowest-first would start 108 of them from
``m = 1`` at ``ρ < 10⁻²`` (33 at ``ρ < 10⁻³``), a direction set by the
rounding of the files' coordinates; ``m = 12`` has ``ρ ≥ 0.43`` on all of
them (``m = 4`` first: ``ρ ≥ 0.17``).

**Ties.** The lowest point index wins an exact tie for a mark. On the
harmonic start, a member within ``DEGENERACY_TOLERANCE · (ring · r_i)²`` of
the best squared distance ties with it (a lattice puts marks exactly
half-way between neighbours; round-off must not decide that). The
principal-axis start keeps exact ties only, so the paper's rays stay bit for
bit where the axis is defined: there a tolerance would hand near-ties of
irregular clouds to the index order, which in SCS is a cell order that turns
with the cloud (measured: it broke the exact rotation invariance of the
codes on a random cloud, and moved mesh 353's map to r = 0.984 under a
``10⁻⁹ R`` jitter).

``DEGENERACY_TOLERANCE = 1e-4`` is relative: a jitter of ``10⁻⁹ R`` moves
the members by about ``10⁻⁷`` of the vertex spacing and the relative
eigenvalue gap or harmonic sums by as much (measured: ≤ 10⁻⁷ on meshes 104
and 143); real neighbourhoods of irregular meshes are anisotropic far above
it (measured: ≥ 10⁻⁴ on meshes 1 and 336, ≥ 10⁻³ on all but 3 of their
20 211 neighbourhoods). Neighbourhoods of regular meshes whose rounded
coordinates leave a gap between the two (10⁻⁶ … 10⁻⁴ on mesh 104) are
treated as isotropic, which they are up to that rounding.

**Atom order** **[choice]**: :func:`unique_atoms` keeps the first of
near-duplicate atoms (values equal to ``atom_tolerance`` of each channel's
range), so which one survives depends on the order of the rays. On an
isotropic neighbourhood that order is undefined even though the marks are
not: the first ray is ``ψ_m`` modulo θ and the rays turn in the sense of the
tangent axes, both picked by round-off. There the centres are taken
nearest-value-first (:func:`nearest_value_first`: by the distance of their
coding-space value to the neighbourhood's own, equal distances in
lexicographic order of the values), so the dictionary is a function of the
values alone and keeps, of near-duplicates, the one nearest the signal.
Measured on the flat regular strip of mesh 114, whose dictionaries hold
chains of atoms 10⁻⁸ … 10⁻⁵ from the signal (the rounding of the file's
coordinates): a ``10⁻⁹ R`` jitter turned the ray order of 243 isotropic
neighbourhoods, changed which near-duplicates were kept, and changed
``S_M`` on 7 of them (map r = 0.99981); nearest-value-first leaves it at
r = 0.99998. Anisotropic neighbourhoods keep the paper's ray order from the
principal axis: the sense of their rays also follows the signs of the PCA
axes (the jitter mirrored it on 23 of the 5 495 of mesh 114, changing no
``S_M``), but nearest-value-first there too moved the clean maps of meshes
152 and 353 (r = 0.9994 and 0.9991 to the paper's order) for no gain on
mesh 114, while this way the maps of meshes without isotropic
neighbourhoods stay bit for bit.
"""

from __future__ import annotations

from numbers import Real

import numba
import numpy as np

from saliency.geometry import Neighbourhoods, column_extremes, over_row_blocks

DEGENERACY_TOLERANCE = 1e-4
"""Relative gap under which two tangent eigenvalues, a harmonic sum and zero, or two squared
distances to a mark count as equal (see the module docstring)."""


def ray_count(theta: float) -> int:
    """Number of rays for an angular step of ``theta`` degrees (``θ = 30`` gives 12).

    Raises
    ------
    ValueError
        ``theta`` not in (0, 180].
    """
    if not (isinstance(theta, Real) and np.isfinite(theta) and 0 < theta <= 180):
        raise ValueError(f"theta: expected an angle in (0, 180] degrees, got {theta}")
    return int(np.ceil(360.0 / theta - 1e-9))


def ray_harmonics(theta: float) -> np.ndarray:
    """Angular harmonics ``m`` that may start the rays of an isotropic neighbourhood.

    The divisors ``m ≠ 2`` of the ray count ``R = 360/θ``, highest first
    (``θ = 30`` gives 12, 6, 4, 3, 1; see the module docstring): for those,
    ``360/m`` is a multiple of ``θ``, so the ray set ``{ψ + kθ}`` does not
    depend on which of the ``m`` values of ``arg(Σ z^m)/m`` is taken.
    ``m = 2`` is left out: on an
    isotropic neighbourhood its sum is only ``(Σ z)² / n``. Empty when
    ``360/θ`` is not an integer.
    """
    count = ray_count(theta)
    if abs(count * theta - 360.0) > 1e-9 * 360.0:
        return np.zeros(0, dtype=np.int64)
    return np.array([m for m in range(count, 0, -1) if count % m == 0 and m != 2],
                    dtype=np.int64)


def surrounding_centres(
    points: np.ndarray, hoods: Neighbourhoods, frames: np.ndarray, theta: float = 30.0,
    ring: float = 1.0,
) -> np.ndarray:
    """Centre of the surrounding neighbourhood on every ray, for every neighbourhood.

    Parameters
    ----------
    points : (N, 3) float array
    hoods : Neighbourhoods
        ``M`` neighbourhoods with their radii ``r_i``.
    frames : (M, 3, 3) float array
        PCA eigenvectors per neighbourhood (column 0 the normal, columns 1–2
        the tangent plane), from :func:`saliency.geometry.pca_frames`.
    theta : float
        Angle between rays, degrees.
    ring : float
        Marks at ``ring · r_i`` from the centre (> 0).

    Returns
    -------
    (M, R) int64 array
        Point index of the nearest projected member for each of the
        ``R = ray_count(theta)`` marks, ray ``k`` at angle ``ψ_i + kθ`` from
        the start direction ``ψ_i`` of the module docstring; -1 when a
        neighbourhood holds only its centre.
    """
    return ray_starts_and_centres(points, hoods, frames, theta, ring)[1]


def ray_starts_and_centres(
    points: np.ndarray, hoods: Neighbourhoods, frames: np.ndarray, theta: float = 30.0,
    ring: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`surrounding_centres` with the start rule each neighbourhood took.

    Parameters are those of :func:`surrounding_centres`.

    Returns
    -------
    starts : (M,) int64 array
        0: the principal tangent axis (anisotropic neighbourhood, the
        paper's rule); ``m > 0``: the angular harmonic ``m`` (isotropic);
        -1: isotropic with no usable harmonic (principal axis as in 0).
    centres : (M, R) int64 array
        As returned by :func:`surrounding_centres`.
    """
    if not (isinstance(ring, Real) and np.isfinite(ring) and ring > 0):
        raise ValueError(f"ring: expected a positive multiple of the radius, got {ring}")
    angles = np.deg2rad(theta) * np.arange(ray_count(theta))
    out = np.empty((len(hoods.radii), len(angles)), dtype=np.int64)
    starts = np.empty(len(hoods.radii), dtype=np.int64)
    points = np.ascontiguousarray(points, dtype=np.float64)
    frames = np.ascontiguousarray(frames, dtype=np.float64)
    distances = ring * hoods.radii
    cosines, sines, harmonics = np.cos(angles), np.sin(angles), ray_harmonics(theta)
    over_row_blocks(len(hoods.radii), lambda start, stop: _nearest_to_marks(
        points, hoods.indptr[start:stop + 1], hoods.indices, hoods.centres[start:stop],
        frames[start:stop], distances[start:stop], cosines, sines, harmonics,
        DEGENERACY_TOLERANCE, out[start:stop], starts[start:stop]))
    return starts, out


@numba.njit(cache=True, nogil=True)
def _nearest_to_marks(points, indptr, indices, centres, frames, distances, cosines, sines,
                      harmonics, tolerance, out, starts):  # pragma: no cover - compiled
    n_rays = cosines.shape[0]
    best = np.empty(n_rays)
    largest = 0
    for i in range(indptr.shape[0] - 1):
        largest = max(largest, indptr[i + 1] - indptr[i])
    us = np.empty(largest)
    vs = np.empty(largest)
    mark_u = np.empty(n_rays)
    mark_v = np.empty(n_rays)
    for i in range(indptr.shape[0] - 1):
        centre = centres[i]
        c0, c1, c2 = points[centre, 0], points[centre, 1], points[centre, 2]
        # principal tangent axis (u) and the other tangent (v)
        fu0, fu1, fu2 = frames[i, 0, 2], frames[i, 1, 2], frames[i, 2, 2]
        fv0, fv1, fv2 = frames[i, 0, 1], frames[i, 1, 1], frames[i, 2, 1]
        first, n = indptr[i], indptr[i + 1] - indptr[i]
        # the principal-axis rays, the members' tangent coordinates and their covariance
        for a in range(n_rays):
            best[a] = np.inf
            out[i, a] = -1
            mark_u[a] = distances[i] * cosines[a]
            mark_v[a] = distances[i] * sines[a]
        su = sv = suu = svv = suv = 0.0
        for k in range(n):
            j = indices[first + k]
            o0 = points[j, 0] - c0
            o1 = points[j, 1] - c1
            o2 = points[j, 2] - c2
            u = o0 * fu0 + o1 * fu1 + o2 * fu2
            v = o0 * fv0 + o1 * fv1 + o2 * fv2
            us[k] = u
            vs[k] = v
            su += u
            sv += v
            suu += u * u
            svv += v * v
            suv += u * v
            if j == centre:
                continue
            for a in range(n_rays):
                du = u - mark_u[a]
                dv = v - mark_v[a]
                d2 = du * du + dv * dv
                if d2 < best[a] or (d2 == best[a] and j < out[i, a]):
                    best[a] = d2
                    out[i, a] = j
        cuu = suu / n - (su / n) ** 2
        cvv = svv / n - (sv / n) ** 2
        cuv = suv / n - (su / n) * (sv / n)
        starts[i] = 0
        if np.sqrt((cuu - cvv) ** 2 + 4.0 * cuv * cuv) > tolerance * (cuu + cvv):
            continue  # λ_max - λ_mid: anisotropic, the principal axis is defined
        starts[i], start = _harmonic_start(us[:n], vs[:n], harmonics, tolerance)
        if starts[i] > 0:
            _nearest_from(us[:n], vs[:n], indices[first : first + n], centre, distances[i],
                          cosines, sines, start, tolerance, best, out[i])


@numba.njit(cache=True, nogil=True)
def _harmonic_sum(us, vs, m):  # pragma: no cover - compiled
    """``Σ z^m`` and ``Σ |z|^m`` with ``z = u + iv``."""
    total = 0j
    scale = 0.0
    for k in range(us.shape[0]):
        power = 1.0 + 0j
        for _ in range(m):
            power *= complex(us[k], vs[k])
        total += power
        scale += abs(power)
    return total, scale


@numba.njit(cache=True, nogil=True)
def _harmonic_start(us, vs, harmonics, tolerance):  # pragma: no cover - compiled
    """The first harmonic ``m`` whose sum is not negligible and ``ψ = arg(Σ z^m) / m``
    (radians from the u axis); ``(-1, 0.0)`` if none."""
    for m in harmonics:
        total, scale = _harmonic_sum(us, vs, m)
        if abs(total) > tolerance * scale:
            return m, np.arctan2(total.imag, total.real) / m
    return -1, 0.0


@numba.njit(cache=True, nogil=True)
def _nearest_from(us, vs, members, centre, distance, cosines, sines, start, tolerance, best,
                  out):  # pragma: no cover - compiled
    """Nearest member to each mark at ``start + kθ``; ties to ``tolerance · distance²`` go to
    the lowest index."""
    n_rays = cosines.shape[0]
    mark_u = distance * (np.cos(start) * cosines - np.sin(start) * sines)
    mark_v = distance * (np.sin(start) * cosines + np.cos(start) * sines)
    for a in range(n_rays):
        best[a] = np.inf
        for k in range(members.shape[0]):
            if members[k] != centre:
                best[a] = min(best[a], (us[k] - mark_u[a]) ** 2 + (vs[k] - mark_v[a]) ** 2)
        out[a] = -1
        for k in range(members.shape[0]):
            j = members[k]
            gap = (us[k] - mark_u[a]) ** 2 + (vs[k] - mark_v[a]) ** 2
            if j != centre and gap <= best[a] + tolerance * distance * distance and (
                    out[a] < 0 or j < out[a]):
                out[a] = j


def nearest_value_first(
    surrounding: np.ndarray, values: np.ndarray, signals: np.ndarray, rows: np.ndarray
) -> np.ndarray:
    """The centres of the chosen rows in order of their value's distance to the row's signal.

    :func:`unique_atoms` keeps the first of near-duplicate atoms. On an
    isotropic neighbourhood the ray order is undefined (see *Atom order* in
    the module docstring); this order is defined by the values alone.

    Parameters
    ----------
    surrounding : (M, R) int array
        From :func:`surrounding_centres` (-1 = none).
    values : (N, C) float array
        The atom value of every point.
    signals : (M, C) float array
        The value every row is coded from (its own descriptor).
    rows : (M,) bool array
        The rows to reorder.

    Returns
    -------
    (M, R) int64 array
        ``surrounding`` with every chosen row's centres sorted by the squared
        Euclidean distance from ``values[q]`` to ``signals[i]`` (equal
        distances in lexicographic order of ``values[q]``), -1 entries last;
        the other rows unchanged.
    """
    surrounding = np.asarray(surrounding, dtype=np.int64)
    values = np.asarray(values, dtype=np.float64)
    out = surrounding.copy()
    chosen = np.flatnonzero(rows)
    if len(chosen) == 0:
        return out
    centres = surrounding[chosen]
    atoms = values[np.maximum(centres, 0)]
    gaps = np.where(centres >= 0, ((atoms - signals[chosen][:, None]) ** 2).sum(axis=2), np.inf)
    row = np.broadcast_to(np.arange(len(chosen))[:, None], centres.shape)
    # np.lexsort sorts by its last key first: row, then distance, then the values' channels
    keys = [atoms[..., c].ravel() for c in range(values.shape[1] - 1, -1, -1)]
    order = np.lexsort([*keys, gaps.ravel(), row.ravel()])
    out[chosen] = centres.ravel()[order].reshape(centres.shape)
    return out


def unique_atoms(
    surrounding: np.ndarray, values: np.ndarray | None = None, tolerance: float = 1e-9
) -> tuple[np.ndarray, np.ndarray]:
    """Keep each surrounding neighbourhood once per dictionary.

    An atom is a duplicate when its centre was already taken (two marks hit
    the same ``q``) or, given ``values``, when its value equals a kept atom's
    to ``tolerance`` times each channel's range (duplicate points, flat
    regions): LARS cannot tell such atoms apart and SPAMS fails on them.

    Parameters
    ----------
    surrounding : (M, R) int array
        From :func:`surrounding_centres` (-1 = none).
    values : (N, C) float array, optional
        The atom value of every point (its neighbourhood descriptor).
    tolerance : float
        Relative tolerance of the value comparison.

    Of several atoms equal to ``tolerance``, the first in each row is kept
    (see :func:`nearest_value_first` for rows whose order is undefined).

    Returns
    -------
    atoms : (M, R) int64 array
        Row ``i`` holds its ``n_atoms[i]`` distinct centres (in ray order),
        then -1 padding.
    n_atoms : (M,) int64 array
    """
    surrounding = np.ascontiguousarray(surrounding, dtype=np.int64)
    if values is None:
        values = np.zeros((int(surrounding.max(initial=-1)) + 1, 0))
        limits = np.zeros(0)
    else:
        values = np.ascontiguousarray(values, dtype=np.float64)
        lowest, highest = column_extremes(values)
        limits = tolerance * (highest - lowest)
    atoms = np.full(surrounding.shape, -1, dtype=np.int64)
    n_atoms = np.zeros(len(surrounding), dtype=np.int64)
    over_row_blocks(len(surrounding), lambda start, stop: _first_distinct(
        surrounding[start:stop], values, limits, atoms[start:stop], n_atoms[start:stop]))
    return atoms, n_atoms


@numba.njit(cache=True, nogil=True)
def _first_distinct(surrounding, values, limits, atoms, n_atoms):  # pragma: no cover
    for i in range(surrounding.shape[0]):
        count = 0
        for r in range(surrounding.shape[1]):
            q = surrounding[i, r]
            if q < 0:
                continue
            new = True
            for kept in range(count):
                other = atoms[i, kept]
                same = other == q
                if not same and values.shape[1] > 0:
                    same = True
                    for c in range(values.shape[1]):
                        if abs(values[q, c] - values[other, c]) > limits[c]:
                            same = False
                            break
                if same:
                    new = False
                    break
            if new:
                atoms[i, count] = q
                count += 1
        n_atoms[i] = count
