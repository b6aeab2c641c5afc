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


REWARDS = ("safety", "clf")
"""The training rewards by name: safety-embedded and control-Lyapunov."""


def reward_forms(design: SafetyDesign, reward: str) -> tuple[np.ndarray, np.ndarray]:
    """``(Z, P)`` with ``reward(s, s') = sᵀ Z s − s'ᵀ P s'``, each ``(n, n)``:
    ``Z = ĀᵀPĀ`` for ``"safety"``, ``Z = P`` for ``"clf"``."""
    if reward not in REWARDS:
        raise ValueError(f"reward {reward!r} is not one of {REWARDS}")
    a_bar = design.A_bar
    z = a_bar.T @ design.P @ a_bar if reward == "safety" else design.P
    return z, design.P


def safety_embedded_reward(design: SafetyDesign, s: np.ndarray, s_next: np.ndarray) -> np.ndarray:
    """Phy-DRL's reward ``sᵀ ĀᵀPĀ s − s'ᵀ P s'`` (METHOD §1.2).

    Zero when the plant moves exactly as the closed-loop model ``s' = Ā s`` predicts;
    positive when the next state is lower in the envelope's energy than predicted.
    """
    z, p = reward_forms(design, "safety")
    return _quadratic(np.asarray(s, np.float64), z) - _quadratic(np.asarray(s_next, np.float64), p)


def clf_reward(design: SafetyDesign, s: np.ndarray, s_next: np.ndarray) -> np.ndarray:
    """Control-Lyapunov reward ``sᵀ P s − s'ᵀ P s'`` (pure DRL, METHOD §4).

    Positive when the envelope's energy ``sᵀ P s`` decreases.
    """
    z, p = reward_forms(design, "clf")
    return _quadratic(np.asarray(s, np.float64), z) - _quadratic(np.asarray(s_next, np.float64), p)


def theorem53_holds(design: SafetyDesign, s: np.ndarray, s_next: np.ndarray) -> np.ndarray:
    """Theorem 5.3's test ``safety_embedded_reward ≥ alpha − 1``, bool of shape ``(...)``.

    For ``s`` in the envelope it guarantees ``s'`` in the envelope: ``s'ᵀPs' =
    sᵀĀᵀPĀs − r ≤ alpha·sᵀPs − r ≤ alpha − (alpha − 1) = 1``.
    """
    return safety_embedded_reward(design, s, s_next) >= design.alpha - 1.0
