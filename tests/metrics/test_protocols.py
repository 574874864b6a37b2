"""Scoring protocols: each against an independent, plain re-implementation of its definition."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import trimesh

from metrics import score_metrics, vertex_weights
from metrics.protocols import (
    PROTOCOL_NAMES,
    PROTOCOLS,
    get_protocol,
    pysaliency_density,
    smoothed_maps,
)

EPS = 2.2204e-16


@pytest.fixture(scope="module")
def sphere():
    mesh = trimesh.creation.icosphere(subdivisions=2)
    rng = np.random.default_rng(3)
    truth = rng.random(len(mesh.vertices)) ** 4
    prediction = truth + 0.5 * rng.random(len(mesh.vertices))
    visible = mesh.vertices[:, 2] > -0.3
    return (np.asarray(mesh.vertices), np.asarray(mesh.faces)), prediction, truth, visible


# ------------------------------------------------------------------ independent definitions


def reference_meshmamba(p: np.ndarray, g: np.ndarray) -> dict[str, float]:
    """Mesh Mamba's three metrics, written out step by step from the issue, in float32."""
    p, g = p.astype(np.float32), g.astype(np.float32)
    eps = np.float32(EPS)
    pc, gc = p - np.mean(p), g - np.mean(g)
    cc = np.sum(pc * gc) / np.sqrt(np.sum(pc * pc) * np.sum(gc * gc))
    ps = (p - np.min(p)) / (np.max(p) - np.min(p))
    gs = (g - np.min(g)) / (np.max(g) - np.min(g))
    ps, gs = ps / np.sum(ps), gs / np.sum(gs)
    sim = np.sum(np.minimum(ps, gs))
    pk, gk = p / np.sum(p), g / np.sum(g)
    kld = np.sum(gk * np.log(eps + gk / (pk + eps)))
    assert cc.dtype == sim.dtype == kld.dtype == np.float32
    return {"cc": float(cc), "sim": float(sim), "kld": float(kld)}


def reference_3dva(prediction, truth, mesh, visible) -> dict[str, float]:
    """3DVA as the issue defines it, with Python loops: neighbour sets, thresholds one by one."""
    vertices, faces = mesh
    neighbours = [set() for _ in range(len(vertices))]
    for a, b, c in faces:
        for i, j in ((a, b), (b, c), (c, a)):
            neighbours[i].add(j)
            neighbours[j].add(i)
    smoothings, current = {}, list(map(float, prediction))
    for iteration in range(121):
        if iteration in (0, 10, 40, 120):
            smoothings[iteration] = np.array(current)
        current = [(current[i] + sum(current[j] for j in neighbours[i])) / (len(neighbours[i]) + 1)
                   for i in range(len(current))]
    index = [i for i in range(len(vertices)) if visible[i]]
    g = np.array([truth[i] for i in index])
    g = (g - g.min()) / (g.max() - g.min())
    k = round(0.2 * len(index))  # 0.2 n is never x.5 for an integer n
    kth = sorted(g, reverse=True)[k - 1]
    positive = [value >= kth for value in g]
    lcc, auc = [], []
    for smoothed in smoothings.values():
        s = np.array([smoothed[i] for i in index])
        s = (s - s.min()) / (s.max() - s.min())
        lcc.append(np.corrcoef(s, g)[0, 1])
        points = []
        for j in range(101):
            t = j / 100
            tp = sum(1 for v, pos in zip(s, positive, strict=True) if pos and v > t)
            fp = sum(1 for v, pos in zip(s, positive, strict=True) if not pos and v > t)
            points.append((fp / positive.count(False), tp / positive.count(True)))
        points.sort()
        auc.append(sum((x1 - x0) * (y0 + y1) / 2
                       for (x0, y0), (x1, y1) in itertools.pairwise(points)))
    return {"lcc": max(lcc), "auc": max(auc)}


def reference_pysaliency(prediction, truth) -> dict[str, float]:
    """pysaliency's CC, SIM and MIT_KLDiv, as its functions read."""
    def density(values):
        values = values - values.min() if values.min() < 0 else values.copy()
        return values / values.sum()

    def normalise(values):
        values = values - values.mean()
        return values / values.std()

    p, q = density(prediction), density(truth)
    return {"cc": float(np.corrcoef(normalise(prediction), normalise(truth))[0, 1]),
            "sim": float(np.min([p, q], axis=0).sum()),
            "kld": float((q * np.log(EPS + q / (p + EPS))).sum())}


# ------------------------------------------------------------------ the protocols themselves


def scored_as_defined(name: str, prediction, truth, reference) -> dict[str, float]:
    """The protocol's CC, SIM and KLD, each checked against ``reference``'s to 1e-9."""
    got = get_protocol(name).score(prediction, truth, ("cc", "sim", "kld"))
    expected = reference(prediction, truth)
    for metric in expected:
        assert got[metric] == pytest.approx(expected[metric], abs=1e-9), metric
    return got


def test_registry_names_every_protocol_and_documents_its_fields():
    assert PROTOCOL_NAMES == ("mit", "meshmamba", "3dva", "pysaliency")
    for protocol in PROTOCOLS.values():
        text = protocol.describe()
        assert protocol.name in text and protocol.source in text and protocol.domain in text
        assert set(protocol.default_metrics) <= set(protocol.metrics)
    assert get_protocol(None).name == "mit"
    with pytest.raises(ValueError, match=r"unknown .tasse.*mit, meshmamba"):
        get_protocol("tasse")


def test_meshmamba_matches_the_float32_definition(sphere):
    _, prediction, truth, _ = sphere
    got = scored_as_defined("meshmamba", prediction, truth, reference_meshmamba)
    # float32 is part of the definition: the float64 KLD is measurably another number
    p, g = prediction / prediction.sum(), truth / truth.sum()
    assert abs(np.sum(g * np.log(EPS + g / (p + EPS))) - got["kld"]) > 1e-9


def test_meshmamba_refuses_nss_and_a_vertex_mask(sphere):
    _, prediction, truth, visible = sphere
    protocol = get_protocol("meshmamba")
    with pytest.raises(ValueError, match="does not define nss"):
        protocol.parse_metrics("cc,nss")
    with pytest.raises(ValueError, match="vertex mask does not apply"):
        protocol.score(prediction, truth, ("cc",), scored=visible)


def test_3dva_matches_the_loop_definition(sphere):
    mesh, prediction, truth, visible = sphere
    got = get_protocol("3dva").score(prediction, truth, ("lcc", "auc"), mesh=mesh,
                                     scored=visible)
    expected = reference_3dva(prediction, truth, mesh, visible)
    assert got["lcc"] == pytest.approx(expected["lcc"], abs=1e-9)
    assert got["auc"] == pytest.approx(expected["auc"], abs=1e-9)


def test_3dva_smoothing_is_over_the_whole_mesh_then_restricted(sphere):
    mesh, prediction, _, visible = sphere
    whole = smoothed_maps(prediction, mesh, (10,))[0]
    # smoothing a map that is 0 off the visible set gives other visible values
    masked = smoothed_maps(np.where(visible, prediction, 0.0), mesh, (10,))[0]
    assert not np.allclose(whole[visible], masked[visible])
    # D^-1 (A + I) keeps constants and the mean of nothing else
    assert np.allclose(smoothed_maps(np.full(len(prediction), 2.5), mesh, (40,))[0], 2.5)


def test_3dva_positives_include_ties_and_a_perfect_map_loses_only_the_closing_point():
    # a path of 10 vertices (triangles fan), truth with a tie at the 20 % cut
    vertices = np.c_[np.arange(12.0), np.zeros(12), np.zeros(12)]
    faces = np.array([[0, i, i + 1] for i in range(1, 11)])
    truth = np.array([0, 1, 2, 3, 4, 5, 6, 7, 9, 9, 9, 10.0])  # k = round(2.4) = 2: 3 ties
    protocol = get_protocol("3dva")
    got = protocol.score(truth, truth, ("auc",), mesh=(vertices, faces))
    expected = reference_3dva(truth, truth, (vertices, faces), np.ones(12, bool))
    assert got["auc"] == pytest.approx(expected["auc"], abs=1e-9)
    # positives: the 4 vertices with truth >= 9; at t = 0, FPR = 7/8 (the minimum is not > 0)
    assert got["auc"] == pytest.approx(1 * 7 / 8, abs=1e-9)


def test_pysaliency_matches_its_functions_and_differs_from_mit_on_positive_maps(sphere):
    mesh, prediction, truth, _ = sphere
    got = scored_as_defined("pysaliency", prediction, truth, reference_pysaliency)
    mit_sim = score_metrics(prediction, truth, [0], mesh, ("sim",), weighting="uniform")["sim"]
    assert abs(mit_sim - got["sim"]) > 1e-4  # min-max first vs only a negative minimum
    shifted = prediction - prediction.min()  # minimum 0: the two are the same number
    assert get_protocol("pysaliency").score(shifted, truth - truth.min(), ("sim",))["sim"] == \
        pytest.approx(score_metrics(shifted, truth, [0], mesh, ("sim",),
                                    weighting="uniform")["sim"], abs=1e-12)
    negative = pysaliency_density(np.array([-1.0, 0.0, 1.0]))
    assert np.allclose(negative, [0, 1 / 3, 2 / 3])


def test_mit_is_score_metrics_and_masks_keep_the_whole_meshs_areas(sphere):
    mesh, prediction, truth, visible = sphere
    positives = np.flatnonzero(truth > 0.6)
    protocol = get_protocol("mit")
    names = ("auc", "cc", "kld")
    assert protocol.score(prediction, truth, names, mesh=mesh, positives=positives) == \
        score_metrics(prediction, truth, positives, mesh, names)
    got = protocol.score(prediction, truth, names, mesh=mesh, positives=positives,
                         scored=visible)
    index = np.flatnonzero(visible)
    areas = vertex_weights(mesh)[index]
    w = areas / areas.sum()
    s, g = prediction[index], truth[index]
    cs, cg = s - np.sum(w * s), g - np.sum(w * g)
    cc = np.sum(w * cs * cg) / math.sqrt(np.sum(w * cs * cs) * np.sum(w * cg * cg))
    assert got["cc"] == pytest.approx(cc, abs=1e-9)
    p, q = areas * s / np.sum(areas * s), areas * g / np.sum(areas * g)
    assert got["kld"] == pytest.approx(np.sum(q * np.log(EPS + q / (p + EPS))), abs=1e-9)
    kept = np.searchsorted(index, np.intersect1d(positives, index))
    assert got["auc_exact"] == pytest.approx(
        score_metrics(s, g, kept, None, ("auc",))["auc_exact"], abs=1e-12)


def test_fixation_metrics_ask_for_positives(sphere):
    mesh, prediction, truth, _ = sphere
    with pytest.raises(ValueError, match="auc need fixated vertices"):
        get_protocol("mit").score(prediction, truth, ("auc", "cc"), mesh=mesh)
    # no fixation metric: no positives needed
    assert "cc" in get_protocol("mit").score(prediction, truth, ("cc",), mesh=mesh)
