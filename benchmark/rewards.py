"""Rewards built from a safety design (METHOD §1.2 and §4).

All functions take error states ``s`` and ``s_next`` of shape ``(..., n)`` (state minus
set point, in ``design.model.state_names`` order) and return arrays of shape ``(...)``,
one value per transition; leading axes are batch axes.
"""

from __future__ import annotations

import numpy as np

from benchmark.safety_design import SafetyDesign


def _quadratic(s: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """``sᵀ M s`` over the last axis of ``s`` (shape ``(..., n)`` -> ``(...)``)."""
    return np.einsum("...i,ij,...j->...", s, matrix, s)


def safety_embedded_reward(design: SafetyDesign, s: np.ndarray, s_next: np.ndarray) -> np.ndarray:
    """Phy-DRL's reward ``sᵀ ĀᵀPĀ s − s'ᵀ P s'`` (METHOD §1.2).

    Zero when the plant moves exactly as the closed-loop model ``s' = Ā s`` predicts;
    positive when the next state is lower in the envelope's energy than predicted.
    """
    s = np.asarray(s, dtype=np.float64)
    s_next = np.asarray(s_next, dtype=np.float64)
    a_bar = design.A_bar
    return _quadratic(s, a_bar.T @ design.P @ a_bar) - _quadratic(s_next, design.P)


def clf_reward(design: SafetyDesign, s: np.ndarray, s_next: np.ndarray) -> np.ndarray:
    """Control-Lyapunov reward ``sᵀ P s − s'ᵀ P s'`` (pure DRL, METHOD §4).

    Positive when the envelope's energy ``sᵀ P s`` decreases.
    """
    s = np.asarray(s, dtype=np.float64)
    s_next = np.asarray(s_next, dtype=np.float64)
    return _quadratic(s, design.P) - _quadratic(s_next, design.P)


def theorem53_holds(design: SafetyDesign, s: np.ndarray, s_next: np.ndarray) -> np.ndarray:
    """Theorem 5.3's test ``safety_embedded_reward ≥ alpha − 1``, bool of shape ``(...)``.

    For ``s`` in the envelope it guarantees ``s'`` in the envelope: ``s'ᵀPs' =
    sᵀĀᵀPĀs − r ≤ alpha·sᵀPs − r ≤ alpha − (alpha − 1) = 1``.
    """
    return safety_embedded_reward(design, s, s_next) >= design.alpha - 1.0
