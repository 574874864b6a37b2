"""Area-weighted distribution metrics do not depend on how finely a real shape is meshed.

SHREC 2007 mesh 2 (10,050 vertices) against itself subdivided once (every
triangle in four, 40,194 vertices) and subdivided only around one point
(an unevenly sampled copy). The map and the ground truth are smooth
functions on the coarse mesh, interpolated linearly onto the new vertices
(``trimesh.remesh.subdivide``), so the three meshes carry the same
functions on the same surface; the fixated vertices are original vertices,
whose indices subdivision keeps.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from datasets.io import read_points
from metrics import distribution_scores, emd_support, surface_area

pytestmark = pytest.mark.realdata

NAMES = ("cc", "sim", "kld", "ig", "auc_judd", "emd")


@pytest.fixture(scope="module")
def three_resolutions(shared_data):
    vertices, faces = read_points(shared_data / "shrec07-psb" / "Meshes" / "2.off")
    unit = np.sqrt(surface_area(vertices, faces))
    rng = np.random.default_rng(0)
    centre, other = vertices[rng.integers(len(vertices), size=2)]
    truth = np.exp(-np.sum((vertices - centre) ** 2, axis=1) / (2 * (0.15 * unit) ** 2))
    saliency = (0.5 + 0.3 * np.exp(-np.sum((vertices - other) ** 2, axis=1) / (2 * (0.2 * unit)
                                                                                 ** 2))
                + 0.2 * np.sin(vertices @ np.array([3.0, 1.0, 2.0]) * 4 / unit))
    fixated = rng.choice(len(vertices), 30, replace=False, p=truth / truth.sum())
    coarse = (vertices, faces, saliency, truth)
    fine_v, fine_f, fine_values = trimesh.remesh.subdivide(
        vertices, faces, vertex_attributes={"s": saliency, "t": truth})
    near = np.flatnonzero(np.sum((vertices[faces].mean(axis=1) - centre) ** 2, axis=1)
                          < (0.3 * unit) ** 2)
    uneven_v, uneven_f, uneven_values = trimesh.remesh.subdivide(
        vertices, faces, face_index=near, vertex_attributes={"s": saliency, "t": truth})
    assert len(fine_v) == 40_194 and len(vertices) < len(uneven_v) < len(fine_v)
    return fixated, {
        "coarse": coarse,
        "fine": (fine_v, fine_f, fine_values["s"], fine_values["t"]),
        "uneven": (uneven_v, uneven_f, uneven_values["s"], uneven_values["t"]),
    }


def scores(case, fixated, weighting):
    vertices, faces, saliency, truth = case
    return distribution_scores(saliency, truth, fixated, (vertices, faces), NAMES,
                               weighting=weighting, emd=emd_support((vertices, faces)))


def test_area_weighted_scores_are_resolution_independent(three_resolutions):
    fixated, cases = three_resolutions
    coarse = scores(cases["coarse"], fixated, "area")
    for name in ("fine", "uneven"):
        other = scores(cases[name], fixated, "area")
        for metric in NAMES:  # measured: every difference <= 6e-4
            assert other[metric] == pytest.approx(coarse[metric], abs=1e-2), (name, metric)


def test_uniform_scores_change_with_uneven_sampling(three_resolutions):
    fixated, cases = three_resolutions
    coarse = scores(cases["coarse"], fixated, "uniform")
    uneven = scores(cases["uneven"], fixated, "uniform")
    # the finely meshed region around the ground truth's peak gains weight: measured
    # SIM +0.19, KLD -0.43, IG -0.09, AUC-Judd -0.03, EMD -0.13
    for metric in ("sim", "kld", "ig", "auc_judd", "emd"):
        assert abs(uneven[metric] - coarse[metric]) > 0.02, metric
    # evenly refined, the per-vertex formula is (nearly) unaffected too
    fine = scores(cases["fine"], fixated, "uniform")
    assert fine["sim"] == pytest.approx(coarse["sim"], abs=1e-2)
