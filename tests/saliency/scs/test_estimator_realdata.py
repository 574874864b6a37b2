"""SCS on the real SHREC 2007 meshes: round-off must not decide the map."""

from __future__ import annotations

import numpy as np
import pytest

from datasets.io import read_points
from datasets.rotations import random_rotations
from saliency.geometry import bounding_radius
from saliency.scs import SparseCodingSaliency

JITTER = 1e-9  # σ of the jitter, fraction of the bounding radius R


@pytest.fixture(scope="module")
def meshes(shared_data):
    return sorted((shared_data / "shrec07-psb" / "Meshes").glob("*.off"),
                  key=lambda path: int(path.stem))


@pytest.mark.realdata
def test_permuting_a_real_mesh_permutes_the_map_exactly(meshes):
    points, _ = read_points(meshes[0])
    saliency = SparseCodingSaliency().compute(points)
    permutation = np.random.default_rng(0).permutation(len(points))
    assert np.array_equal(SparseCodingSaliency().compute(points[permutation]),
                          saliency[permutation])


@pytest.mark.realdata
def test_turning_a_real_mesh_leaves_the_default_map(shared_data):
    """The default map of a turned mesh is the map of the mesh, up to round-off.

    Measured over 20 landmark dev meshes x 5 seeded rotations (the study's gate rows,
    ``benchmarks.studies.scs_readings.gate_rows``): least r 1 - 4e-12. The previous
    default (per-axis min-max scaling, L1 residual) gave min r -0.56, median 0.74 on the
    same 100 pairs. 0.99 is the issue's bound; it leaves room for round-off on meshes
    not measured and is far above what a pose-dependent reading gives.
    """
    correlations = {}
    for model_id in (42, 102, 262):  # 4,164, 15,724 and 771 vertices
        points, _ = read_points(shared_data / "shrec07-landmarks-dev" / "Meshes"
                                / f"{model_id}.off")
        saliency = SparseCodingSaliency().compute(points)
        centre = points.mean(axis=0)
        for index, rotation in enumerate(random_rotations(3, seed=model_id)):
            turned = SparseCodingSaliency().compute((points - centre) @ rotation.T + centre)
            correlations[(model_id, index)] = float(np.corrcoef(saliency, turned)[0, 1])
    assert min(correlations.values()) >= 0.99, correlations


@pytest.mark.realdata
@pytest.mark.slow
def test_round_off_jitter_leaves_every_real_map(meshes):
    """A jitter of 1e-9 R (far below any sampling) keeps r >= 0.9999 on all 380 meshes.

    Measured with the defaults: all 380 do (lowest: mesh 152, r 0.99992). The rays of
    isotropic neighbourhoods (regular CAD-like meshes, 104-120 and 143-160) start from an
    angular harmonic of the members, not the undefined principal axis, and their
    near-duplicate atoms are merged nearest-value-first, not in the undefined ray order
    (``saliency.scs._surrounding``). Before the first, 16 meshes failed (min r 0.989, mesh
    104); before the second, mesh 114 (a thin regular strip, r 0.99981). What is left on
    mesh 114 (r 0.99998): exact distance ties to a mark on mirror-symmetric anisotropic
    neighbourhoods, which round-off decides (2 neighbourhoods change ``S_M``).
    """
    assert len(meshes) == 380
    correlations = {}
    for path in meshes:
        points, _ = read_points(path)
        jitter = np.random.default_rng(int(path.stem)).normal(
            0.0, JITTER * bounding_radius(points), points.shape)
        clean = SparseCodingSaliency().compute(points)
        moved = SparseCodingSaliency().compute(points + jitter)
        correlations[path.stem] = float(np.corrcoef(clean, moved)[0, 1])
    low = {name: round(r, 6) for name, r in correlations.items() if not r >= 0.9999}
    assert not low, f"maps that moved with a 1e-9 R jitter (Pearson r): {low}"
