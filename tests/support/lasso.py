"""The lasso objective of eq. 9, the reference the solver tests compare codes with."""

from __future__ import annotations

import numpy as np


def lasso_objective(
    signals: np.ndarray, dictionaries: np.ndarray, codes: np.ndarray, lam: float
) -> np.ndarray:
    """Eq. 9's objective ``|x - Dα|²₂ + λ|α|₁`` of every problem (atoms as rows)."""
    residual = signals - np.einsum("pkm,pk->pm", dictionaries, codes)
    return (residual**2).sum(axis=1) + lam * np.abs(codes).sum(axis=1)
