"""Continuous ground truth on a mesh: per-face values onto vertices, positives derived from mass.

Eye-tracking datasets (Mesh Mamba, a user's ``maps:PATH``) ship a saliency
*density* over the surface, one value per vertex or per face, and often no
fixated points. Two things turn such a map into what the harness scores:

* :func:`face_values_to_vertices`: per-face values onto the vertices by
  area-weighted averaging, ``s_i = Σ_{t ∋ i} A_t q_t / Σ_{t ∋ i} A_t`` over
  the triangles ``t`` incident to vertex ``i`` (a polygon's value goes to
  each of its triangles). **[choice]** This is the transpose of the
  barycentric vertex area the metrics weigh by (``a_i = Σ_{t ∋ i} A_t / 3``,
  :func:`saliency.geometry.vertex_areas`): the vertex masses
  ``a_i s_i`` then sum to the face masses ``Σ_t A_t q_t`` exactly, so an
  area-weighted distribution metric sees the surface density the file
  describes, whatever the triangulation; a constant face map stays constant.
  A plain mean over incident faces would let a few slivers around a vertex
  outweigh the large face next to it, and change the total mass with the
  remeshing.
* :func:`top_mass_vertices`: when no fixated vertices are given, AUC and NSS
  need positives; **[choice]** they are the vertices holding the top
  ``positive_mass`` (default :data:`POSITIVE_MASS` = 5 %) of the map's mass
  ``a_i s_i``: the most salient vertices, taken in decreasing value until
  their mass reaches that fraction, and every vertex tied with the last one
  (so the set does not depend on vertex order). On a fine mesh this is the
  region a fixation map concentrates 5 % of its density in, whatever the
  vertex count; a count of vertices (top 5 % of vertices) would not be.
  Datasets using them say so in :attr:`datasets.model.Dataset.derived_positives`
  (see :func:`derived_positives_text`), which the run manifest and the report carry.
"""

from __future__ import annotations

import numpy as np

from metrics.domains import face_values_to_vertices  # the one copy; exported here too
from saliency.geometry import triangle_areas, vertex_areas

POSITIVE_MASS = 0.05
"""Default fraction of the ground-truth mass the derived positives hold."""


def vertex_masses(vertices: np.ndarray, triangles: np.ndarray | None,
                  values: np.ndarray) -> np.ndarray:
    """``a_i s_i``: barycentric vertex area times value; the value alone for a point cloud.

    Parameters
    ----------
    vertices : (V, 3) float array
    triangles : (T, 3) int array or None
        None: every point stands for an equal share of the surface.
    values : (V,) float array, >= 0
    """
    values = np.asarray(values, dtype=np.float64)
    if triangles is None:
        return values.copy()
    areas = vertex_areas(triangles, triangle_areas(vertices, triangles), len(vertices))
    return areas * values


def top_mass_vertices(
    vertices: np.ndarray, triangles: np.ndarray | None, values: np.ndarray,
    positive_mass: float = POSITIVE_MASS,
) -> np.ndarray:
    """The vertices holding the top ``positive_mass`` of a map's mass (see the module docstring).

    Parameters
    ----------
    vertices : (V, 3) float array
    triangles : (T, 3) int array or None
    values : (V,) float array, >= 0, not constant
    positive_mass : float in (0, 1]

    Returns
    -------
    (K,) int64 array, sorted, K >= 1
        The vertices of value ``>= v*``, with ``v*`` the value at which the
        cumulative mass (vertices by decreasing value) first reaches
        ``positive_mass`` of the total.

    Raises
    ------
    ValueError
        ``positive_mass`` outside (0, 1], a negative value, a constant map
        (no vertex more salient than another) or one without mass.
    """
    if not 0 < positive_mass <= 1:
        raise ValueError(f"positive_mass must be in (0, 1], got {positive_mass!r}")
    values = np.asarray(values, dtype=np.float64)
    if (values < 0).any():
        raise ValueError("the map has negative values; a saliency density is >= 0")
    if np.ptp(values) == 0:
        raise ValueError(
            "the map is constant: no vertex is more salient than another, so no positives can "
            "be derived from it (give the fixated vertices)"
        )
    masses = vertex_masses(vertices, triangles, values)
    total = masses.sum()
    if total <= 0:
        raise ValueError("the map holds no mass (every vertex with a value has zero area)")
    order = np.argsort(-values, kind="stable")
    reached = int(np.searchsorted(np.cumsum(masses[order]), positive_mass * total))
    threshold = values[order[min(reached, len(order) - 1)]]
    return np.flatnonzero(values >= threshold)


def derived_positives_text(positive_mass: float) -> str:
    """What :attr:`datasets.model.Dataset.derived_positives` says for positives derived by mass."""
    return (
        f"no fixated vertices in the data: AUC and NSS positives are the vertices holding the "
        f"top {100 * positive_mass:g} % of the ground truth's mass (vertex area x value)"
    )


__all__ = [
    "POSITIVE_MASS",
    "derived_positives_text",
    "face_values_to_vertices",
    "top_mass_vertices",
    "vertex_masses",
]
