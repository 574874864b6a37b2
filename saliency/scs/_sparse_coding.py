"""Lasso sparse codes of many small problems, each with its own dictionary (eq. 9).

Every neighbourhood ``i`` gives one problem

    α̂_i = argmin_α |x_i - D_i α|²₂ + λ |α|₁ ,

with ``x_i`` the 5-D descriptor and ``D_i`` (5 x M_i, M_i <= 12 atoms) the
descriptors of its surrounding neighbourhoods. ``λ`` is exactly eq. 9's λ.
Libraries write the objective differently, so their parameter is:

* SPAMS (``spams.lasso``, mode 2): ``½|x - Dα|² + lambda1 |α|₁`` →
  ``lambda1 = λ / 2`` (:func:`spams_lambda1`);
* scikit-learn (``lars_path`` and ``Lasso``): ``(1 / (2 n))|x - Dα|² + alpha |α|₁``
  with ``n`` = number of rows = 5 → ``alpha = λ / (2 n) = λ / 10``
  (:func:`sklearn_alpha`).

Backends (``solver``):

* ``"batched"`` (default): the homotopy / LARS-lasso path of every problem,
  followed exactly from ``λ_max = max|Dᵀx|`` down to ``λ`` (each step adds or
  drops one atom, with the active-set system solved by a small Cholesky
  factorisation), compiled with numba and run over all problems in one call.
  It is the same algorithm as the references, so it returns the same
  support and coefficients (to rounding).
* ``"lars"``: scikit-learn's ``lars_path(method="lasso")``, one call per
  problem (reference).
* ``"spams"``: SPAMS' ``lasso`` (LARS), one call per problem, as in the
  paper (optional extra ``pcsal[spams]``).

Problems are given padded: ``dictionaries`` is (P, K, m) with atoms as rows
and ``n_atoms[p]`` valid atoms first; padding rows are ignored and their
codes are 0.
"""

from __future__ import annotations

import numba
import numpy as np

from saliency.geometry import cholesky_solve, over_row_blocks, stacked_over_row_blocks

SOLVERS = ("batched", "lars", "spams")

# |α_k| above this times max_j |α_j| counts as a non-zero (S_M = |α|₀), docs/PROTOCOL.md §1 step 5
NONZERO_TOLERANCE = 1e-6
# norms of the residual S_l (eq. 10): the paper's L1, or L2 (rotation invariant)
RESIDUALS = ("l1", "l2")


def spams_lambda1(lam: float) -> float:
    """SPAMS' ``lambda1`` for eq. 9's ``λ``: SPAMS minimises ``½|x - Dα|² + lambda1|α|₁``."""
    return lam / 2.0


def sklearn_alpha(lam: float, n_features: int = 5) -> float:
    """scikit-learn's ``alpha`` for eq. 9's ``λ`` with ``n_features`` rows in ``x``.

    scikit-learn minimises ``(1 / (2 n))|x - Dα|² + alpha|α|₁`` with ``n`` the
    number of samples (rows of ``D``): dividing eq. 9 by ``2n`` gives
    ``alpha = λ / (2 n)``.
    """
    return lam / (2.0 * n_features)


def _check_problems(
    signals: np.ndarray, dictionaries: np.ndarray, n_atoms: np.ndarray | None, lam: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    signals = np.ascontiguousarray(signals, dtype=np.float64)
    dictionaries = np.ascontiguousarray(dictionaries, dtype=np.float64)
    if signals.ndim != 2:
        raise ValueError(f"signals: expected a (P, m) array, got shape {signals.shape}")
    if dictionaries.ndim != 3 or dictionaries.shape[::2] != signals.shape:
        raise ValueError(
            f"dictionaries: expected shape (P, K, m) = ({signals.shape[0]}, K, "
            f"{signals.shape[1]}), got {dictionaries.shape}"
        )
    if n_atoms is None:
        n_atoms = np.full(len(signals), dictionaries.shape[1], dtype=np.int64)
    n_atoms = np.ascontiguousarray(n_atoms, dtype=np.int64)
    if n_atoms.shape != (len(signals),) or (
        len(n_atoms) and (n_atoms.min() < 0 or n_atoms.max() > dictionaries.shape[1])
    ):
        raise ValueError(
            f"n_atoms: expected {len(signals)} counts in 0..{dictionaries.shape[1]}, "
            f"got shape {n_atoms.shape}"
        )
    if not (np.isfinite(lam) and lam >= 0):
        raise ValueError(f"lam: expected a finite λ >= 0, got {lam}")
    return signals, dictionaries, n_atoms


def sparse_codes(
    signals: np.ndarray,
    dictionaries: np.ndarray,
    lam: float,
    n_atoms: np.ndarray | None = None,
    solver: str = "batched",
) -> np.ndarray:
    """Solve ``argmin_α |x_p - D_p α|²₂ + λ|α|₁`` for every problem ``p``.

    Parameters
    ----------
    signals : (P, m) float array
        The vectors to code (``x``).
    dictionaries : (P, K, m) float array
        Each problem's atoms, as rows.
    lam : float
        Eq. 9's ``λ`` (>= 0).
    n_atoms : (P,) int array, optional
        Valid atoms per problem (the first ``n_atoms[p]`` rows); default all K.
    solver : {"batched", "lars", "spams"}
        Backend (see the module docstring).

    Returns
    -------
    (P, K) float64 array
        Codes; entries of padding atoms are 0.
    """
    signals, dictionaries, n_atoms = _check_problems(signals, dictionaries, n_atoms, lam)
    if solver == "batched":
        codes = np.zeros(dictionaries.shape[:2])
        over_row_blocks(len(signals), lambda start, stop: _homotopy_lasso(
            signals[start:stop], dictionaries[start:stop], n_atoms[start:stop], lam / 2.0,
            codes[start:stop]))
        return codes
    if solver == "lars":
        return _reference_codes(signals, dictionaries, n_atoms, lam, _lars_code)
    if solver == "spams":
        return _reference_codes(signals, dictionaries, n_atoms, lam, _spams_code)
    raise ValueError(f"solver: unknown backend {solver!r}; expected one of {', '.join(SOLVERS)}")


def _reference_codes(signals, dictionaries, n_atoms, lam, solve_one) -> np.ndarray:
    codes = np.zeros(dictionaries.shape[:2])
    for p in range(len(signals)):
        k = n_atoms[p]
        if k:
            codes[p, :k] = solve_one(signals[p], dictionaries[p, :k], lam)
    return codes


def _lars_code(signal: np.ndarray, atoms: np.ndarray, lam: float) -> np.ndarray:
    from sklearn.linear_model import lars_path

    _, _, path = lars_path(
        np.asfortranarray(atoms.T), signal, alpha_min=sklearn_alpha(lam, len(signal)),
        method="lasso",
    )
    return path[:, -1]


def _spams_code(signal: np.ndarray, atoms: np.ndarray, lam: float) -> np.ndarray:
    try:
        import spams
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ValueError(
            "solver='spams' needs the optional SPAMS package: pip install 'pcsal[spams]'"
        ) from exc
    code = spams.lasso(
        np.asfortranarray(signal[:, None]), D=np.asfortranarray(atoms.T),
        lambda1=spams_lambda1(lam), lambda2=0.0, mode=2, numThreads=1,
    )
    return np.asarray(code.todense()).ravel()


@numba.njit(cache=True, nogil=True)
def _homotopy_lasso(signals, dictionaries, n_atoms, mu, codes):  # pragma: no cover - compiled
    """Lasso path of ``½|x - Dα|² + μ|α|₁`` from ``μ_max`` down to ``mu``, per problem."""
    n_problems, k_max, m = dictionaries.shape
    gram = np.empty((k_max, k_max))
    corr0 = np.empty(k_max)
    corr = np.empty(k_max)
    beta = np.empty(k_max)
    sign = np.empty(k_max)
    is_active = np.empty(k_max, np.bool_)
    excluded = np.empty(k_max, np.bool_)
    active = np.empty(k_max, np.int64)
    rhs = np.empty(k_max)
    direction = np.empty(k_max)
    chol = np.empty((k_max, k_max))
    active_gram = np.empty((k_max, k_max))
    for p in range(n_problems):
        k = n_atoms[p]
        if k == 0:
            continue
        atoms = dictionaries[p]
        x = signals[p]
        for i in range(k):
            s = 0.0
            for d in range(m):
                s += atoms[i, d] * x[d]
            corr0[i] = s
            for j in range(i + 1):
                s = 0.0
                for d in range(m):
                    s += atoms[i, d] * atoms[j, d]
                gram[i, j] = s
                gram[j, i] = s
            beta[i] = 0.0
            is_active[i] = False
            excluded[i] = False
            corr[i] = corr0[i]
        first = 0
        for i in range(1, k):
            if abs(corr0[i]) > abs(corr0[first]):
                first = i
        level = abs(corr0[first])
        if level <= mu or level == 0.0:
            continue
        n_active = 1
        active[0] = first
        is_active[first] = True
        sign[first] = 1.0 if corr0[first] > 0 else -1.0
        just_dropped = -1
        for _ in range(8 * k + 8):
            # direction of the active coefficients as the level decreases
            for a in range(n_active):
                rhs[a] = sign[active[a]]
                for b in range(n_active):
                    active_gram[a, b] = gram[active[a], active[b]]
            if not cholesky_solve(active_gram, rhs, n_active, chol, direction):
                # the newest atom is linearly dependent on the others: leave it out
                n_active -= 1
                is_active[active[n_active]] = False
                excluded[active[n_active]] = True
                continue
            step = level - mu
            event = -1
            adding = False
            # an atom dropped at this level may come back later, not at once
            min_step = 1e-9 * level
            for j in range(k):
                if is_active[j] or excluded[j]:
                    continue
                a_j = 0.0
                for a in range(n_active):
                    a_j += gram[j, active[a]] * direction[a]
                gap_plus = max(level - corr[j], 0.0)
                gap_minus = max(level + corr[j], 0.0)
                if 1.0 - a_j > 1e-12:
                    g = gap_plus / (1.0 - a_j)
                    if g < step and not (j == just_dropped and g < min_step):
                        step, event, adding = g, j, True
                        sign[j] = 1.0
                if 1.0 + a_j > 1e-12:
                    g = gap_minus / (1.0 + a_j)
                    if g < step and not (j == just_dropped and g < min_step):
                        step, event, adding = g, j, True
                        sign[j] = -1.0
            for a in range(n_active):
                i = active[a]
                if beta[i] * direction[a] < 0.0:
                    g = -beta[i] / direction[a]
                    if g < step:
                        step, event, adding = g, a, False
            for a in range(n_active):
                beta[active[a]] += step * direction[a]
            level -= step
            for j in range(k):
                s = corr0[j]
                for a in range(n_active):
                    s -= gram[j, active[a]] * beta[active[a]]
                corr[j] = s
            just_dropped = -1
            if event < 0:
                break
            if adding:
                active[n_active] = event
                n_active += 1
                is_active[event] = True
            else:
                dropped = active[event]
                beta[dropped] = 0.0
                is_active[dropped] = False
                for a in range(event, n_active - 1):
                    active[a] = active[a + 1]
                n_active -= 1
                just_dropped = dropped
                # a freed slot may admit an atom left out as dependent
                for j in range(k):
                    excluded[j] = False
        for i in range(k):
            codes[p, i] = beta[i]


def codelengths(
    signals: np.ndarray, dictionaries: np.ndarray, codes: np.ndarray,
    tolerance: float = NONZERO_TOLERANCE, residual: str = "l1",
) -> tuple[np.ndarray, np.ndarray]:
    """The two codelengths of eq. 10.

    Parameters
    ----------
    signals : (P, m) float array
    dictionaries : (P, K, m) float array, atoms as rows
    codes : (P, K) float array
    tolerance : float
        Relative threshold of a non-zero (see ``model``).
    residual : {"l1", "l2"}
        Norm of the residual in ``data``.

    Returns
    -------
    model : (P,) int64 array
        ``S_M = |α|₀``, the number of coefficients with
        ``|α_k| > tolerance · max_j |α_j|`` (relative to the code's own
        scale, so that round-off-sized coefficients do not count; a zero
        code has ``S_M = 0``).
    data : (P,) float64 array
        ``S_l = |x - Dα|₁`` (``residual="l1"``) or ``|x - Dα|₂`` (``"l2"``),
        units of the features.

    Raises
    ------
    ValueError
        Unknown ``residual``.
    """
    if residual not in RESIDUALS:
        raise ValueError(f"residual: unknown norm {residual!r}; expected one of "
                         f"{', '.join(RESIDUALS)}")
    squared = residual == "l2"

    def rows(start: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
        magnitude = np.abs(codes[start:stop])
        largest = magnitude.max(axis=1, initial=0.0, keepdims=True)
        model = ((magnitude > tolerance * largest) & (magnitude > 0)).sum(axis=1)
        misfit = signals[start:stop] - np.einsum(
            "pkm,pk->pm", dictionaries[start:stop], codes[start:stop])
        if squared:
            return model, np.sqrt(np.einsum("pm,pm->p", misfit, misfit))
        return model, np.abs(misfit).sum(axis=1)

    # numpy releases the GIL in these loops
    return stacked_over_row_blocks(len(codes), rows)
