"""Histograms against Tasse et al.'s published artefacts, and maps on a real SHREC mesh."""

from __future__ import annotations

import numpy as np
import pytest

from datasets.io import read_points, read_val
from metrics import match_histogram, reference_histogram, saliency_from_points

pytestmark = pytest.mark.realdata


def published_histograms(folder):
    path = folder / "tasse2016" / "results" / "avg_hists.csv"
    with open(path) as handle:
        header = handle.readline().lstrip("# ").strip().split(";")
    table = np.loadtxt(path, delimiter=";")
    return {name: table[:, k] for k, name in enumerate(header)}


@pytest.fixture(scope="module")
def cs_maps(shared_data):
    return [
        read_val(shared_data / "tasse2016" / "CS" / "Saliency" / f"{i}.val") for i in range(1, 401)
    ]


def test_reference_histogram_reproduces_published_average(shared_data, cs_maps):
    # avg_hists.csv holds the average 100-bin density of each method's maps: the
    # same construction as the reference (GS) column
    assert reference_histogram(cs_maps) == pytest.approx(
        published_histograms(shared_data)["CS"], abs=1e-9
    )


def test_matching_real_maps_to_the_published_reference(shared_data, cs_maps):
    reference = published_histograms(shared_data)["GS"]

    def total_variation(values):
        counts, _ = np.histogram(values, bins=100, range=(0.0, 1.0))
        return 0.5 * np.abs(counts / counts.sum() - reference / reference.sum()).sum()

    tasse = [total_variation(match_histogram(m, reference)) for m in cs_maps]
    quantile = [total_variation(match_histogram(m, reference, method="quantile")) for m in cs_maps]
    assert np.median(tasse) < 0.02
    assert np.percentile(quantile, 95) < 0.01


def test_ground_truth_map_on_a_real_mesh(shared_data):
    vertices, faces = read_points(shared_data / "shrec07-psb" / "Meshes" / "2.off")
    rng = np.random.default_rng(0)
    participants = [rng.choice(len(vertices), 10, replace=False) for _ in range(5)]
    exact = saliency_from_points((vertices, faces), participants)
    chosen = np.unique(np.concatenate(participants))
    assert exact.max() == 1.0 and np.all(exact[chosen] > 0)
    assert np.mean(exact == 0) > 0.8  # sigma = 0.01 sqrt(area): ~30 vertices per point
    pytest.importorskip("potpourri3d", reason="the heat method needs the fast-geodesic extra")
    heat = saliency_from_points((vertices, faces), participants, method="heat")
    assert np.corrcoef(exact, heat)[0, 1] > 0.98
