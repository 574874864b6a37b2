"""The lasso backends of eq. 9 and the mapping of λ to each library's parameter."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.linear_model import Lasso, lars_path

from saliency.scs._sparse_coding import (
    NONZERO_TOLERANCE,
    codelengths,
    sklearn_alpha,
    spams_lambda1,
    sparse_codes,
)
from tests.support.lasso import lasso_objective


def _problems(n: int, seed: int, n_atoms: int = 12):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, 5)), rng.normal(size=(n, n_atoms, 5))


def _lars_reference(signals, dictionaries, lam):
    """sklearn's lars_path, called directly (independent of the package's wrapper)."""
    out = np.zeros(dictionaries.shape[:2])
    for p in range(len(signals)):
        _, _, path = lars_path(dictionaries[p].T, signals[p], alpha_min=lam / 10, method="lasso")
        out[p] = path[:, -1]
    return out


@pytest.mark.parametrize("lam", [0.1, 0.9, 3.0])
def test_batched_matches_lars_on_1000_problems(lam):
    signals, dictionaries = _problems(1000, seed=int(lam * 10))
    codes = sparse_codes(signals, dictionaries, lam)
    reference = _lars_reference(signals, dictionaries, lam)
    support = np.abs(codes) > NONZERO_TOLERANCE
    assert np.array_equal(support, np.abs(reference) > NONZERO_TOLERANCE)
    assert np.abs(codes - reference).max() < 1e-6
    objective = lasso_objective(signals, dictionaries, codes, lam)
    expected = lasso_objective(signals, dictionaries, reference, lam)
    assert np.max(np.abs(objective - expected) / expected) < 1e-9
    # the paths are not trivial: several atoms are active on average
    assert support.sum(axis=1).mean() > (2 if lam < 1 else 1)


def test_batched_satisfies_the_optimality_conditions():
    lam = 0.5
    signals, dictionaries = _problems(500, seed=7)
    codes = sparse_codes(signals, dictionaries, lam)
    residual = signals - np.einsum("pkm,pk->pm", dictionaries, codes)
    correlation = np.einsum("pkm,pm->pk", dictionaries, residual)  # Dᵀr
    active = np.abs(codes) > NONZERO_TOLERANCE
    # subgradient of |x - Dα|² + λ|α|₁: Dᵀr = (λ/2) sign(α) on the support, |Dᵀr| <= λ/2 off it
    assert np.allclose(correlation[active], lam / 2 * np.sign(codes[active]), atol=1e-9)
    assert np.abs(correlation[~active]).max() <= lam / 2 + 1e-9


def test_padded_dictionaries_ignore_padding():
    rng = np.random.default_rng(4)
    signals, dictionaries = _problems(300, seed=4)
    n_atoms = rng.integers(0, 13, size=300)
    padded = dictionaries.copy()
    for p, k in enumerate(n_atoms):
        padded[p, k:] = rng.normal(size=(12 - k, 5)) * 100  # garbage that must not matter
    codes = sparse_codes(signals, padded, 0.9, n_atoms=n_atoms)
    for p in range(0, 300, 7):
        k = n_atoms[p]
        assert not codes[p, k:].any()
        if k:
            expected = _lars_reference(signals[p : p + 1], dictionaries[p : p + 1, :k], 0.9)
            assert np.allclose(codes[p, :k], expected[0], atol=1e-9)


def test_lambda_mappings():
    assert spams_lambda1(0.9) == pytest.approx(0.45)
    assert sklearn_alpha(0.9) == pytest.approx(0.09)
    assert sklearn_alpha(0.9, n_features=3) == pytest.approx(0.15)
    # scikit-learn's coordinate-descent Lasso with alpha = λ/10 solves the same problem
    signals, dictionaries = _problems(20, seed=5)
    codes = sparse_codes(signals, dictionaries, 0.9)
    for p in range(20):
        model = Lasso(alpha=sklearn_alpha(0.9), fit_intercept=False, tol=1e-12, max_iter=100_000)
        model.fit(dictionaries[p].T, signals[p])
        assert np.allclose(model.coef_, codes[p], atol=1e-6)


def test_reference_backends_agree():
    signals, dictionaries = _problems(100, seed=6)
    codes = sparse_codes(signals, dictionaries, 0.9)
    assert np.allclose(sparse_codes(signals, dictionaries, 0.9, solver="lars"), codes, atol=1e-9)
    pytest.importorskip("spams")
    assert np.allclose(sparse_codes(signals, dictionaries, 0.9, solver="spams"), codes, atol=1e-6)


def test_extreme_lambdas():
    signals, dictionaries = _problems(50, seed=8)
    lam_max = 2 * np.abs(np.einsum("pkm,pm->pk", dictionaries, signals)).max(axis=1)
    codes = sparse_codes(signals, dictionaries, float(lam_max.max()) * (1 + 1e-9))
    assert not codes.any()
    # λ -> 0 with 5 independent atoms: the least-squares fit, zero residual
    exact = sparse_codes(signals, dictionaries[:, :5], 1e-12)
    assert np.allclose(np.einsum("pkm,pk->pm", dictionaries[:, :5], exact), signals, atol=1e-8)


def test_duplicate_atoms_do_not_break_the_solver():
    signals, dictionaries = _problems(200, seed=9)
    dictionaries[:, 6] = dictionaries[:, 2]  # two identical atoms
    dictionaries[:, 7] = dictionaries[:, 3] * (1 + 1e-15)
    codes = sparse_codes(signals, dictionaries, 0.3)
    assert np.isfinite(codes).all()
    distinct = np.delete(np.arange(12), [6, 7])
    reference = sparse_codes(signals, dictionaries[:, distinct], 0.3)
    assert np.allclose(
        lasso_objective(signals, dictionaries, codes, 0.3),
        lasso_objective(signals, dictionaries[:, distinct], reference, 0.3), rtol=1e-9,
    )


def test_codelengths_by_hand():
    signals = np.array([[1.0, 2.0, 0.0, 0.0, 0.0]])
    dictionaries = np.zeros((1, 3, 5))
    dictionaries[0, 0, 0] = 1.0
    dictionaries[0, 1, 1] = 1.0
    codes = np.array([[0.5, 1e-12, 0.0]])
    model, data = codelengths(signals, dictionaries, codes)
    assert model.tolist() == [1]
    assert data[0] == pytest.approx(0.5 + (2.0 - 1e-12))
    # the L2 residual of the same code: the Euclidean norm of (0.5, 2 - 1e-12, 0, 0, 0)
    model, data = codelengths(signals, dictionaries, codes, residual="l2")
    assert model.tolist() == [1]
    assert data[0] == pytest.approx(np.hypot(0.5, 2.0 - 1e-12))
    with pytest.raises(ValueError, match="residual: unknown norm 'l3'"):
        codelengths(signals, dictionaries, codes, residual="l3")


def test_bad_arguments():
    signals, dictionaries = _problems(3, seed=0)
    with pytest.raises(ValueError, match="dictionaries"):
        sparse_codes(signals, dictionaries[:, :, :4], 0.9)
    with pytest.raises(ValueError, match="lam"):
        sparse_codes(signals, dictionaries, -1.0)
    with pytest.raises(ValueError, match="n_atoms"):
        sparse_codes(signals, dictionaries, 0.9, n_atoms=np.array([1, 2, 13]))
    with pytest.raises(ValueError, match="solver"):
        sparse_codes(signals, dictionaries, 0.9, solver="omp")
