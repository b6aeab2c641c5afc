"""Oracle tests of the safety design's derived quantities (benchmark/safety/design.py),
with values computed by hand (oracle of tests/test_safety_design.py's ``half_widths``
checks, which compare the method with its own formula), and of the rewards on a design
whose numbers are written out."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize

from benchmark.plants.linear_model import LinearModel
from benchmark.safety.design import SafetyDesign
from benchmark.safety.rewards import (
    quadratic_reward,
    reward_forms,
    safety_embedded_reward,
    theorem53_holds,
)


def design_with(p: np.ndarray, f: np.ndarray | None = None, a=None, b=None, alpha=0.5):
    n = len(p)
    model = LinearModel(
        A=np.eye(n) if a is None else a,
        B=np.ones((n, 1)) if b is None else b,
        dt=0.1,
        state_names=tuple(f"s{i}" for i in range(n)),
        action_names=("u",),
    )
    return SafetyDesign(
        model=model,
        F=np.zeros((1, n)) if f is None else f,
        P=p,
        alpha=alpha,
        beta=None,
        box={},
        solver="CLARABEL",
        status="optimal",
        solve_time_s=0.0,
    )


def test_half_widths_of_a_diagonal_envelope():
    # sᵀ diag(4, 1/9) s ≤ 1 is the ellipse with semi-axes 1/2 and 3
    widths = design_with(np.diag([4.0, 1.0 / 9.0])).half_widths()
    assert widths == {"s0": pytest.approx(0.5, rel=1e-15), "s1": pytest.approx(3.0, rel=1e-15)}


def test_half_widths_of_a_coupled_envelope():
    # P = [[2, 1], [1, 1]], P⁻¹ = [[1, −1], [−1, 2]]: the largest s0 on 2 s0² + 2 s0 s1 +
    # s1² = 1 is 1 (at s1 = −1), the largest s1 is √2 (at s0 = −1/√2)
    design = design_with(np.array([[2.0, 1.0], [1.0, 1.0]]))
    widths = design.half_widths()
    assert widths["s0"] == pytest.approx(1.0, rel=1e-14)
    assert widths["s1"] == pytest.approx(math.sqrt(2.0), rel=1e-14)
    on_boundary = np.array([[1.0, -1.0], [-(0.5**0.5), 2**0.5]]) * (1 - 1e-12)
    assert design.contains(on_boundary).all()
    assert not design.contains(np.array([1.0 + 1e-9, -1.0]))


def test_half_widths_of_a_free_state_are_infinite():
    p = np.array([[4.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert design_with(p).half_widths() == {"s0": 0.5, "s1": math.inf, "s2": 1.0}


def test_half_widths_match_a_numerical_maximisation():
    rng = np.random.default_rng(4)
    m = rng.normal(size=(4, 4))
    p = m @ m.T + 0.5 * np.eye(4)
    widths = design_with(p).half_widths()
    for i in range(4):
        # maximise s_i subject to sᵀPs ≤ 1, by a general-purpose optimiser (SLSQP)
        result = minimize(
            lambda s, i=i: -s[i],
            np.zeros(4),
            constraints=[{"type": "ineq", "fun": lambda s: 1.0 - s @ p @ s}],
            method="SLSQP",
            options={"ftol": 1e-12, "maxiter": 500},
        )
        assert -result.fun == pytest.approx(widths[f"s{i}"], rel=1e-6)


def test_rewards_on_a_written_out_design():
    # A = [[1, 1], [0, 1]], B = [0, 1]ᵀ, F = [−0.5, −1] → Ā = [[1, 1], [−0.5, 0]];
    # P = diag(1, 2); s = [1, −1]: Ā s = [0, −0.5], (Ā s)ᵀ P (Ā s) = 0.5
    design = design_with(
        np.diag([1.0, 2.0]),
        f=np.array([[-0.5, -1.0]]),
        a=np.array([[1.0, 1.0], [0.0, 1.0]]),
        b=np.array([[0.0], [1.0]]),
        alpha=0.6,
    )
    s, s_next = np.array([1.0, -1.0]), np.array([0.5, 0.25])
    # s'ᵀ P s' = 0.25 + 0.125 = 0.375; sᵀ P s = 3
    assert safety_embedded_reward(design, s, s_next) == pytest.approx(0.5 - 0.375, abs=1e-15)
    clf = quadratic_reward(reward_forms(design, "clf"), s, s_next)
    assert clf == pytest.approx(3.0 - 0.375, abs=1e-15)
    # Theorem 5.3's test: r ≥ α − 1 = −0.4
    assert theorem53_holds(design, s, s_next)
    worse = np.array([0.5, -0.5])  # s'ᵀPs' = 0.75: r = −0.25 ≥ −0.4
    assert theorem53_holds(design, s, worse)
    worst = np.array([0.0, 0.65])  # s'ᵀPs' = 0.845: r = −0.345 ≥ −0.4
    assert theorem53_holds(design, s, worst)
    beyond = np.array([0.0, 0.7])  # s'ᵀPs' = 0.98: r = −0.48 < −0.4
    assert not theorem53_holds(design, s, beyond)
    exactly = np.array([0.0, math.sqrt(0.45)])  # s'ᵀPs' = 0.9: r = −0.4 = α − 1: holds
    assert theorem53_holds(design, s, exactly * (1 - 1e-12))


def test_theorem53_test_holds_at_equality():
    # α = 0.5, P = diag(1, 2), Ā s = [0, −0.5] (as above): (Ā s)ᵀ P (Ā s) = 0.5; with
    # s' = [1, 0], s'ᵀ P s' = 1 and r = −0.5 = α − 1 exactly: the condition holds (≥)
    design = design_with(
        np.diag([1.0, 2.0]),
        f=np.array([[-0.5, -1.0]]),
        a=np.array([[1.0, 1.0], [0.0, 1.0]]),
        b=np.array([[0.0], [1.0]]),
        alpha=0.5,
    )
    s, s_next = np.array([1.0, -1.0]), np.array([1.0, 0.0])
    assert safety_embedded_reward(design, s, s_next) == -0.5
    assert theorem53_holds(design, s, s_next)
    assert not theorem53_holds(design, s, np.array([1.0, 0.01]))


def test_an_unknown_reward_is_named_in_the_error():
    with pytest.raises(ValueError, match=r"reward 'cost' is not one of \('safety', 'clf'\)"):
        reward_forms(design_with(np.eye(2)), "cost")
