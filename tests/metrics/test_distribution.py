"""CC, SIM, KLD, IG, AUC-Judd and EMD: the 2-D reference on a grid mesh, hand cases, weighting.

A 2-D image is a flat grid mesh whose vertices are the pixels; scored with
uniform weighting (``areas=None``) every metric must equal the MIT
benchmark's formula (written out below as its ``.m`` files compute it) and
pysaliency's functions where pysaliency has them, to 1e-9.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linprog

from metrics import (
    EPSILON,
    auc_exact,
    auc_judd,
    cc,
    distribution_scores,
    emd,
    emd_support,
    ig,
    kld,
    nss,
    parse_metrics,
    score_metrics,
    sim,
    vertex_weights,
)

HEIGHT, WIDTH = 12, 15


def grid_mesh(height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixels as vertices (row-major, unit spacing) and two triangles per grid square."""
    rows, columns = np.divmod(np.arange(height * width), width)
    vertices = np.column_stack([columns, rows, np.zeros(height * width)]).astype(float)
    corner = (np.arange(height - 1)[:, None] * width + np.arange(width - 1)[None, :]).ravel()
    faces = np.concatenate([
        np.column_stack([corner, corner + 1, corner + width]),
        np.column_stack([corner + 1, corner + width + 1, corner + width]),
    ])
    return vertices, faces


@pytest.fixture(scope="module")
def image_case():
    """A saliency image, a blurred fixation map (with exact zeros) and fixated pixels."""
    rng = np.random.default_rng(7)
    rows, columns = np.mgrid[0:HEIGHT, 0:WIDTH]
    saliency = rng.random((HEIGHT, WIDTH)) + np.exp(-((rows - 4) ** 2 + (columns - 9) ** 2) / 8)
    fixated = rng.choice(HEIGHT * WIDTH, 20, replace=False)
    truth = np.zeros(HEIGHT * WIDTH)
    for pixel in fixated:
        r, c = divmod(pixel, WIDTH)
        truth += np.exp(-((rows - r) ** 2 + (columns - c) ** 2).ravel() / 3)
    truth[truth < 0.3] = 0.0  # empty regions, as in a real fixation map
    return saliency.ravel(), truth, fixated


# ------------------------------------------------------------------ the MIT .m files, literally


def mit_cc(saliency, truth):  # CC.m
    a = (saliency - saliency.mean()) / saliency.std(ddof=1)
    b = (truth - truth.mean()) / truth.std(ddof=1)
    return float(np.sum((a - a.mean()) * (b - b.mean()))
                 / np.sqrt(np.sum((a - a.mean()) ** 2) * np.sum((b - b.mean()) ** 2)))


def mit_similarity(saliency, truth):  # similarity.m
    a = (saliency - saliency.min()) / (saliency.max() - saliency.min())
    b = (truth - truth.min()) / (truth.max() - truth.min())
    return float(np.sum(np.minimum(a / a.sum(), b / b.sum())))


def mit_kldiv(saliency, truth):  # KLdiv.m (eps = 2.2204e-16)
    p, q = saliency / saliency.sum(), truth / truth.sum()
    return float(np.sum(q * np.log(2.2204e-16 + q / (p + 2.2204e-16))))


def mit_info_gain(saliency, fixation_map, baseline):  # InfoGain.m
    p = (saliency - saliency.min()) / (saliency.max() - saliency.min())
    b = (baseline - baseline.min()) / (baseline.max() - baseline.min())
    p, b = p / p.sum(), b / b.sum()
    locs = fixation_map.astype(bool)
    return float(np.mean(np.log2(2.2204e-16 + p[locs]) - np.log2(2.2204e-16 + b[locs])))


def mit_auc_judd(saliency, fixation_map):  # AUC_Judd.m with jitter = 0
    s = (saliency - saliency.min()) / (saliency.max() - saliency.min())
    thresholds = np.sort(s[fixation_map > 0])[::-1]
    n_fix, n_pix = len(thresholds), len(s)
    tp, fp = np.zeros(n_fix + 2), np.zeros(n_fix + 2)
    tp[-1] = fp[-1] = 1
    for i, thresh in enumerate(thresholds, start=1):
        above = np.sum(s >= thresh)
        tp[i] = i / n_fix
        fp[i] = (above - i) / (n_pix - n_fix)
    return float(np.trapezoid(tp, fp))


# ------------------------------------------------------------------ pysaliency without torch


def pysaliency_module(name: str):
    """A pysaliency submodule loaded from its file (``import pysaliency`` itself needs torch)."""
    spec = importlib.util.find_spec("pysaliency")
    if spec is None or spec.submodule_search_locations is None:
        pytest.skip("pysaliency is not installed (it is in the test extra)")
    folder = Path(next(iter(spec.submodule_search_locations)))
    if name == "roc_cython":
        path = next(folder.glob("roc_cython*.so"), None)
        if path is None:
            pytest.skip("pysaliency's compiled roc_cython is missing")
        loader = importlib.machinery.ExtensionFileLoader("roc_cython", str(path))
        module_spec = importlib.util.spec_from_file_location("roc_cython", path, loader=loader)
    else:
        module_spec = importlib.util.spec_from_file_location(f"_pysaliency_{name}",
                                                             folder / f"{name}.py")
    module = importlib.util.module_from_spec(module_spec)
    module_spec.loader.exec_module(module)
    return module


# ------------------------------------------------------------------ the 2-D reference


def test_uniform_weighting_on_a_grid_equals_the_mit_code(image_case):
    saliency, truth, fixated = image_case
    fixation_map = np.zeros(len(saliency))
    fixation_map[fixated] = 1
    areas = vertex_weights(grid_mesh(HEIGHT, WIDTH), "uniform")
    assert areas is None
    assert cc(saliency, truth, areas) == pytest.approx(mit_cc(saliency, truth), abs=1e-9)
    assert sim(saliency, truth, areas) == pytest.approx(mit_similarity(saliency, truth), abs=1e-9)
    assert kld(saliency, truth, areas) == pytest.approx(mit_kldiv(saliency, truth), abs=1e-9)
    centre_bias = np.exp(-np.sum((grid_mesh(HEIGHT, WIDTH)[0] - [7, 5.5, 0]) ** 2, axis=1) / 30)
    assert ig(saliency, fixated, areas, baseline=centre_bias) == pytest.approx(
        mit_info_gain(saliency, fixation_map, centre_bias), abs=1e-9)
    assert auc_judd(saliency, fixated, areas) == pytest.approx(
        mit_auc_judd(saliency, fixation_map), abs=1e-9)


def test_uniform_weighting_on_a_grid_equals_pysaliency(image_case, monkeypatch):
    saliency, truth, fixated = image_case
    # pysaliency 0.2.22's compiled ROC calls np.trapz, which NumPy 2.4 removed
    monkeypatch.setattr(np, "trapz", np.trapezoid, raising=False)
    image_metrics = pysaliency_module("metrics")
    roc = pysaliency_module("roc_cython")
    image, truth_image = saliency.reshape(HEIGHT, WIDTH), truth.reshape(HEIGHT, WIDTH)
    assert cc(saliency, truth, None) == pytest.approx(image_metrics.CC(image, truth_image),
                                                      abs=1e-9)
    with np.errstate(divide="ignore"):  # pysaliency takes log(0) where the truth is empty
        expected_kld = image_metrics.MIT_KLDiv(image, truth_image)
    assert kld(saliency, truth, None) == pytest.approx(expected_kld, abs=1e-9)
    # pysaliency's SIM does not subtract the minimum (MIT's does): equal on maps with min 0
    shifted = saliency - saliency.min()
    assert truth.min() == 0
    assert sim(shifted, truth, None) == pytest.approx(
        image_metrics.SIM(shifted.reshape(HEIGHT, WIDTH), truth_image), abs=1e-9)
    # the protocol's NSS (per vertex) is pysaliency's NSS averaged over the fixations
    rows, columns = np.divmod(fixated, WIDTH)
    assert nss(saliency, fixated) == pytest.approx(
        float(np.mean(image_metrics.NSS(image, columns, rows))), abs=1e-9)
    # AUC_Judd without jitter: fixation values as thresholds, unfixated pixels as negatives
    unfixated = np.setdiff1d(np.arange(len(saliency)), fixated)
    expected, _, _ = roc.general_roc(saliency[fixated], saliency[unfixated], judd=1)
    assert auc_judd(saliency, fixated, None) == pytest.approx(expected, abs=1e-9)


def test_emd_on_a_grid_equals_the_linear_programme_with_pixel_distances():
    height, width = 4, 5
    mesh = grid_mesh(height, width)
    rng = np.random.default_rng(3)
    saliency, truth = rng.random(height * width), rng.random(height * width) ** 3
    # exact geodesics on a flat grid are the Euclidean pixel distances; every pixel is a sample
    support = emd_support(mesh, n_samples=height * width, method="exact")
    assert sorted(support.samples) == list(range(height * width))
    score = emd(saliency, truth, support, None)
    pixels = mesh[0]
    distances = np.linalg.norm(pixels[:, None] - pixels[None], axis=2) / np.sqrt(
        (height - 1) * (width - 1))
    p, q = saliency / saliency.sum(), truth / truth.sum()
    n = len(p)
    equalities = np.vstack([np.kron(np.eye(n), np.ones(n)), np.kron(np.ones(n), np.eye(n))])
    solution = linprog(distances.ravel(), A_eq=equalities, b_eq=np.concatenate([p, q]),
                       bounds=(0, None), method="highs")
    assert solution.status == 0
    assert score == pytest.approx(solution.fun, abs=1e-9)


# ------------------------------------------------------------------ hand-computed cases


def test_hand_computed_values():
    areas = None
    assert sim([1.0, 0.0], [0.0, 1.0], areas) == 0.0
    assert sim([1.0, 3.0, 0.0], [1.0, 3.0, 0.0], areas) == pytest.approx(1.0)
    # P = (1/4, 3/4), Q = (1/2, 1/2): KL = 1/2 ln 2 + 1/2 ln(2/3)
    assert kld([1.0, 3.0], [1.0, 1.0], areas) == pytest.approx(
        0.5 * np.log(2) + 0.5 * np.log(2 / 3), abs=1e-12)
    # rescaled map (0, 1/3, 1) -> P = (0, 1/4, 3/4); fixation on the last vertex; B = 1/3
    assert ig([2.0, 3.0, 5.0], [2], areas) == pytest.approx(np.log2(0.75 * 3), abs=1e-12)
    assert cc([1.0, 2.0, 3.0], [2.0, 4.0, 6.5], areas) == pytest.approx(
        np.corrcoef([1, 2, 3], [2, 4, 6.5])[0, 1], abs=1e-12)
    # values (3, 1, 2, 0), fixated {0, 2}: thresholds 3, 2 give (FPR, TPR) = (0, 1/2), (0, 1)
    assert auc_judd([3.0, 1.0, 2.0, 0.0], [0, 2], areas) == pytest.approx(1.0)
    # values (0, 1, 2, 3), fixated {0, 2}: thresholds 2, 0 give (1/2, 1/2), (1, 1): 0.5, where
    # the threshold-free (Mann-Whitney) AUC is 1/4: only fixated values are thresholds
    assert auc_judd([0.0, 1.0, 2.0, 3.0], [0, 2], areas) == pytest.approx(0.5)
    assert auc_exact([0.0, 1.0, 2.0, 3.0], [0, 2]) == pytest.approx(0.25)


def test_kld_regulariser_is_the_mit_eps():
    assert EPSILON == 2.2204e-16
    # a map with zero mass where the truth has some: ln(eps + q / eps) per unit of q
    value = kld([1.0, 0.0], [0.5, 0.5], None)
    # P = (1, 0), Q = (1/2, 1/2)
    expected = 0.5 * np.log(EPSILON + 0.5 / (1 + EPSILON)) + 0.5 * np.log(EPSILON + 0.5 / EPSILON)
    assert value == pytest.approx(expected, rel=1e-12)


def test_constant_map_is_chance_and_no_information():
    rng = np.random.default_rng(0)
    areas = rng.random(50) + 0.1
    fixated = rng.choice(50, 8, replace=False)
    assert auc_judd(np.full(50, 0.3), fixated, areas) == 0.5
    assert ig(np.full(50, 0.3), fixated, areas) == 0.0
    assert cc(np.full(50, 0.3), rng.random(50), areas) == 0.0


def test_area_weighting_counts_area_not_vertices():
    # two vertices of area 3 and 1: the area-weighted mass follows the area
    values, truth = np.array([1.0, 1.0]), np.array([1.0, 0.0])
    assert sim(values, truth, np.array([3.0, 1.0])) == pytest.approx(0.75)
    assert sim(values, truth, None) == pytest.approx(0.5)
    # IG: the map rescaled to (1, 1/2, 0) on areas (3, 1, 0) has masses P = (6/7, 1/7, 0);
    # the uniform baseline B = (3/4, 1/4, 0): log2(P_0 / B_0) at a fixation on vertex 0
    assert ig([2.0, 1.0, 0.0], [0], np.array([3.0, 1.0, 0.0])) == pytest.approx(
        np.log2((6 / 7) / (3 / 4)), abs=1e-9)
    # weighted Pearson: duplicating a vertex (weight 2) is the same as doubling its area
    a, b = np.array([1.0, 2.0, 4.0]), np.array([0.0, 3.0, 1.0])
    assert cc(a, b, np.array([2.0, 1.0, 1.0])) == pytest.approx(
        cc(np.append(a, a[0]), np.append(b, b[0]), None), abs=1e-12)


def test_bad_input_is_refused_with_a_named_error():
    with pytest.raises(ValueError, match="areas: expected one area per vertex"):
        cc([1.0, 2.0], [1.0, 2.0], np.ones(3))
    with pytest.raises(ValueError, match="areas must be finite and >= 0"):
        sim([1.0, 2.0], [1.0, 2.0], np.array([1.0, -1.0]))
    with pytest.raises(ValueError, match="ground_truth has 3"):
        kld([1.0, 2.0], [1.0, 2.0, 3.0], None)
    with pytest.raises(ValueError, match="fixations: vertex index 5 is out of range"):
        ig([1.0, 2.0], [5], None)
    with pytest.raises(ValueError, match="no negatives"):
        auc_judd([1.0, 2.0], [0, 1], None)
    with pytest.raises(ValueError, match="weighting: expected one of area, uniform"):
        vertex_weights(grid_mesh(2, 2), "pixels")
    with pytest.raises(ValueError, match="unknown metric"):
        parse_metrics("cc,nss2")
    with pytest.raises(ValueError, match="support: built for"):
        emd(np.ones(5), np.ones(5), emd_support(grid_mesh(2, 2), 4), None)


def test_score_metrics_keys_and_protocol_untouched(image_case):
    saliency, truth, fixated = image_case
    mesh = grid_mesh(HEIGHT, WIDTH)
    names = ("cc", "sim", "kld", "ig", "auc_judd", "emd")
    uniform = distribution_scores(saliency, truth, fixated, mesh, names, weighting="uniform")
    assert tuple(uniform) == names
    assert uniform["cc"] == pytest.approx(mit_cc(saliency, truth), abs=1e-9)
    area = distribution_scores(saliency, truth, fixated, mesh, names)
    # boundary pixels have half (corners a sixth or a third) of an interior pixel's area
    assert area["sim"] != pytest.approx(uniform["sim"], abs=1e-6)
    both = score_metrics(saliency, truth, fixated, mesh, ("auc", "cc"))
    assert {"auc", "nss", "lcc", "auc_raw", "cc"} <= set(both)
    assert both["cc"] == area["cc"]


def test_emd_samples_are_spread_and_seeded():
    mesh = grid_mesh(10, 10)
    samples = emd_support(mesh, 4, seed=0).samples
    assert len(set(samples)) == 4
    # vertex indices, compared within one process: exact equality is the seeded determinism
    assert np.array_equal(samples, emd_support(mesh, 4, seed=0).samples)
    assert not np.array_equal(samples, emd_support(mesh, 4, seed=1).samples)
    corners = {0, 9, 90, 99}
    assert len(corners & set(samples[1:].tolist())) >= 2  # the far corners come first


def test_emd_is_zero_for_equal_maps_and_grows_with_displacement():
    mesh = grid_mesh(8, 8)
    support = emd_support(mesh, 64, method="exact")
    rows, columns = np.divmod(np.arange(64), 8)
    blob = np.exp(-((rows - 2) ** 2 + (columns - 2) ** 2) / 2.0)
    near = np.exp(-((rows - 2) ** 2 + (columns - 4) ** 2) / 2.0)
    far = np.exp(-((rows - 6) ** 2 + (columns - 6) ** 2) / 2.0)
    assert emd(blob, blob, support, None) == pytest.approx(0.0, abs=1e-12)
    assert 0 < emd(blob, near, support, None) < emd(blob, far, support, None)


def test_emd_ground_distances_of_every_method_agree_on_a_sphere():
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=3)  # 642 vertices, area 4 pi
    vertices = np.asarray(sphere.vertices)
    truth = np.exp(-8 * np.linalg.norm(vertices - [0, 0, 1], axis=1) ** 2)
    saliency = np.exp(-8 * np.linalg.norm(vertices - [1, 0, 0], axis=1) ** 2)
    values = {method: emd(saliency, truth, emd_support(sphere, 64, method=method), None)
              for method in ("cells", "exact", "graph")}
    # the two blobs are a quarter great circle apart: pi/2 over sqrt(4 pi)
    quarter = (np.pi / 2) / np.sqrt(4 * np.pi)
    for method, value in values.items():
        assert value == pytest.approx(quarter, rel=0.15), method
    support = emd_support(sphere, 64)
    assert support.distances.shape == (64, 64)
    assert np.allclose(support.distances, support.distances.T)
    assert np.all(np.diag(support.distances) == 0)
    assert np.array_equal(support.cells[support.samples], np.arange(64))


def test_emd_bridges_separate_components_with_the_euclidean_distance():
    import trimesh

    first = trimesh.creation.icosphere(subdivisions=2)
    second = first.copy()
    second.apply_translation([5.0, 0.0, 0.0])
    both = trimesh.util.concatenate([first, second])
    n = len(first.vertices)
    on_first = np.r_[np.ones(n), np.zeros(n)]
    support = emd_support(both, 32)
    assert np.isfinite(support.distances).all()
    # all the mass moves from one sphere to the other: about 5 units (centre to centre)
    value = emd(on_first, 1 - on_first, support, None) * np.sqrt(both.area)
    assert 3.0 < value < 7.0
