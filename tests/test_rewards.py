"""Rewards from a safety design: hand-computed values, batching, Theorem 5.3's test and
the CLF reward's sign."""

from __future__ import annotations

import numpy as np
import pytest

from benchmark.plants.cartpole.linear_model import cartpole_linear_model
from benchmark.plants.linear_model import LinearModel
from benchmark.safety.design import SafetyDesign
from benchmark.safety.lmi_design import design_safety
from benchmark.safety.rewards import (
    quadratic_reward,
    reward_forms,
    safety_embedded_reward,
    theorem53_holds,
    theorem53_holds_for,
)


def _hand_design() -> SafetyDesign:
    """A = [[1, .1], [0, 1]], B = [0, .1]ᵀ, F = [-1, -2] → Ā = [[1, .1], [-.1, .8]];
    P = diag(2, 1), alpha = 0.8."""
    model = LinearModel(
        A=np.array([[1.0, 0.1], [0.0, 1.0]]),
        B=np.array([[0.0], [0.1]]),
        dt=0.1,
        state_names=("p", "v"),
        action_names=("u",),
    )
    return SafetyDesign(
        model=model,
        F=np.array([[-1.0, -2.0]]),
        P=np.diag([2.0, 1.0]),
        alpha=0.8,
        beta=None,
        box={"p": 1.0},
        solver="CLARABEL",
        status="optimal",
        solve_time_s=0.0,
    )


@pytest.fixture(scope="module")
def cartpole_design() -> SafetyDesign:
    model = cartpole_linear_model(
        {"mass_cart": 0.94, "mass_pole": 0.23, "length_pole": 0.64, "gravity": 9.8}, 1 / 30
    )
    box = {"x": 0.9, "x_dot": 100.0, "theta": 0.8, "theta_dot": 100.0}
    return design_safety(model, box, alpha=0.849, beta=0.002)


def test_values_match_a_hand_computation():
    design = _hand_design()
    s, s_next = np.array([1.0, 2.0]), np.array([1.0, 1.0])
    # Ā s = [1.2, 1.5]: 2·1.44 + 2.25 = 5.13; s'ᵀPs' = 3; sᵀPs = 2 + 4 = 6.
    assert safety_embedded_reward(design, s, s_next) == pytest.approx(2.13, abs=1e-12)
    assert quadratic_reward(reward_forms(design, "clf"), s, s_next) == pytest.approx(3.0, abs=1e-12)
    assert theorem53_holds(design, s, s_next)
    # s' = [2, 2]: 5.13 - 12 = -6.87 < alpha - 1 = -0.2.
    assert not theorem53_holds(design, s, np.array([2.0, 2.0]))


def test_rewards_batch_over_leading_axes(cartpole_design):
    rng = np.random.default_rng(0)
    s, s_next = rng.normal(size=(3, 7, 4)), rng.normal(size=(3, 7, 4))

    def clf_reward(design, s, s_next):
        return quadratic_reward(reward_forms(design, "clf"), s, s_next)

    for reward in (safety_embedded_reward, clf_reward, theorem53_holds):
        batched = reward(cartpole_design, s, s_next)
        assert batched.shape == (3, 7)
        one_by_one = [
            [reward(cartpole_design, s[i, j], s_next[i, j]) for j in range(7)] for i in range(3)
        ]
        np.testing.assert_allclose(batched, np.array(one_by_one), rtol=1e-12)


def test_theorem53_test_is_its_definition_and_keeps_the_envelope(cartpole_design):
    rng = np.random.default_rng(1)
    z = rng.normal(size=(5_000, 4))
    energy = np.einsum("ki,ij,kj->k", z, cartpole_design.P, z)
    s = z / np.sqrt(energy)[:, None] * rng.uniform(0, 1, size=(5_000, 1))  # inside Ω
    s_next = s @ cartpole_design.A_bar.T + rng.normal(scale=0.05, size=s.shape)
    holds = theorem53_holds(cartpole_design, s, s_next)
    reward = safety_embedded_reward(cartpole_design, s, s_next)
    np.testing.assert_array_equal(holds, reward >= cartpole_design.alpha - 1.0)
    np.testing.assert_array_equal(theorem53_holds_for(cartpole_design, reward), holds)
    # Both outcomes occur, and wherever the test holds the next state stays in Ω.
    assert 0 < holds.sum() < len(holds)
    assert np.all(cartpole_design.contains(s_next[holds]))


def test_clf_reward_is_positive_when_the_energy_decreases(cartpole_design):
    rng = np.random.default_rng(2)
    s = rng.normal(size=(100, 4))
    forms = reward_forms(cartpole_design, "clf")
    assert np.all(quadratic_reward(forms, s, 0.5 * s) > 0)
    assert np.all(quadratic_reward(forms, s, 2.0 * s) < 0)
    np.testing.assert_allclose(quadratic_reward(forms, s, s), 0.0, atol=1e-12)
