"""Rewards built from a safety design (METHOD §1.2 and §4).

Both training rewards, safety-embedded and control-Lyapunov (CLF), are quadratic forms
``sᵀ Z s − s'ᵀ P s'`` (:func:`reward_forms`), evaluated by :func:`quadratic_reward`; the
agents keep the forms and evaluate them per batch. :func:`safety_embedded_reward` (the
reward the metrics report) and :func:`theorem53_holds` take error states ``s`` and
``s_next`` of shape ``(..., n)`` (state minus set point, in ``design.model.state_names``
order) and return arrays of shape ``(...)``, one value per transition; leading axes are
batch axes.
"""

from __future__ import annotations

import numpy as np

from benchmark.safety.design import SafetyDesign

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


def quadratic_reward(
    forms: tuple[np.ndarray, np.ndarray], s: np.ndarray, s_next: np.ndarray
) -> np.ndarray:
    """``sᵀ Z s − s'ᵀ P s'`` for ``forms = (Z, P)`` (:func:`reward_forms`)."""
    z, p = forms
    return np.sum((s @ z) * s, axis=-1) - np.sum((s_next @ p) * s_next, axis=-1)


def safety_embedded_reward(design: SafetyDesign, s: np.ndarray, s_next: np.ndarray) -> np.ndarray:
    """Phy-DRL's reward ``sᵀ ĀᵀPĀ s − s'ᵀ P s'`` (METHOD §1.2).

    Zero when the plant moves exactly as the closed-loop model ``s' = Ā s`` predicts;
    positive when the next state is lower in the envelope's energy than predicted.
    """
    forms = reward_forms(design, "safety")
    return quadratic_reward(forms, np.asarray(s, np.float64), np.asarray(s_next, np.float64))


def theorem53_holds(design: SafetyDesign, s: np.ndarray, s_next: np.ndarray) -> np.ndarray:
    """Theorem 5.3's test ``safety_embedded_reward ≥ alpha − 1``, bool of shape ``(...)``.

    For ``s`` in the envelope it guarantees ``s'`` in the envelope: ``s'ᵀPs' =
    sᵀĀᵀPĀs − r ≤ alpha·sᵀPs − r ≤ alpha − (alpha − 1) = 1``.
    """
    return theorem53_holds_for(design, safety_embedded_reward(design, s, s_next))


def theorem53_holds_for(design: SafetyDesign, rewards: np.ndarray) -> np.ndarray:
    """:func:`theorem53_holds` of the transitions whose :func:`safety_embedded_reward`
    are ``rewards`` (any shape), without computing them again."""
    return rewards >= design.alpha - 1.0
