"""Oracle tests of the environment over the cart-pole FMU (benchmark/env/plant_env.py).

* One control period of the environment equals METHOD §3's equations (Barto/Florian with
  the 4/3 factor, cart friction 5, pole friction 0.0011, masses 0.94 and 0.23, pole
  length 0.64, g = 9.8, 30 Hz), written out below and integrated by SciPy's DOP853 at a
  tight tolerance: an independent model and integrator, so a wrong sign of a friction,
  of the force or of gravity fails here and not only in the FMU's own tests.
* How an episode ends: a state beyond the plant's declared bounds is a plant failure even
  where it is also a fall; beyond the failure box but inside the bounds, a fall.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from benchmark.env.plant_env import PlantEnv

M_CART, M_POLE, LENGTH, G = 0.94, 0.23, 0.64, 9.8
FRICTION_CART, FRICTION_POLE = 5.0, 0.0011
PERIOD = 1.0 / 30.0


def method_dynamics(u: float):
    l_half, total = LENGTH / 2, M_CART + M_POLE

    def f(_t, s):
        _, x_dot, theta, theta_dot = s
        sin, cos = math.sin(theta), math.cos(theta)
        temp = (u + M_POLE * l_half * theta_dot**2 * sin - FRICTION_CART * x_dot) / total
        theta_ddot = (G * sin - cos * temp - FRICTION_POLE * theta_dot / (M_POLE * l_half)) / (
            l_half * (4.0 / 3.0 - M_POLE * cos**2 / total)
        )
        x_ddot = temp - M_POLE * l_half * theta_ddot * cos / total
        return [x_dot, x_ddot, theta_dot, theta_ddot]

    return f


def method_step(s0: np.ndarray, u: float) -> np.ndarray:
    sol = solve_ivp(method_dynamics(u), (0.0, PERIOD), s0, method="DOP853", rtol=1e-12, atol=1e-12)
    return sol.y[:, -1]


@pytest.fixture
def env():
    e = PlantEnv("cartpole")
    yield e
    e.close()


CASES = [
    ([0.0, 1.0, 0.0, 0.0], 0.0),  # friction alone decelerates the cart
    ([0.0, 0.0, 0.0, 2.0], 0.0),  # pole friction and the coupling to the cart
    ([0.1, -0.5, 0.2, 0.0], 0.0),  # gravity
    ([0.0, 0.0, 0.0, 0.0], 10.0),  # the force
    ([-0.3, 0.8, -0.4, 1.5], -7.5),
]


@pytest.mark.parametrize(("start", "force"), CASES)
def test_one_control_period_follows_the_method_equations(env, start, force):
    start = np.array(start)
    env.reset(seed=0, options={"error": start})
    np.testing.assert_allclose(env.error, start, atol=1e-15)
    env.step(np.array([force]))
    expected = method_step(start, force)
    # the FMU's RK4 with 10 substeps is within ~1e-9 of the exact flow over one period
    np.testing.assert_allclose(env.error, expected, rtol=0, atol=1e-7)
    assert np.max(np.abs(expected - start)) > 1e-3  # the step does move the state


def test_cart_friction_decelerates_the_cart(env):
    env.reset(seed=0, options={"error": np.array([0.0, 1.0, 0.0, 0.0])})
    speeds = []
    for _ in range(5):
        env.step(np.array([0.0]))
        speeds.append(env.error[1])
    # the free cart slows by friction 5 over a mass 0.94 + 0.23 (+ the pole's reaction)
    assert all(b < a for a, b in zip([1.0, *speeds], speeds, strict=False))
    assert speeds[-1] < math.exp(-5 * 5 * PERIOD / (M_CART + M_POLE)) + 0.05


def test_beyond_the_declared_bounds_is_a_plant_failure_even_when_it_is_also_a_fall(env):
    # x = 5.5 m: beyond the failure box (2.4) and the declared bound (5)
    env.reset(seed=0, options={"error": np.array([5.5, 0.0, 0.0, 0.0])})
    _, _, terminated, _, info = env.step(np.array([0.0]))
    assert terminated and info["violation"]
    assert info["failure"] is not None and info["failure"] != "fall"
    assert "declared bounds" in info["failure"]


def test_beyond_the_failure_box_inside_the_bounds_is_a_fall(env):
    env.reset(seed=0, options={"error": np.array([3.0, 0.0, 0.0, 0.0])})
    _, _, terminated, _, info = env.step(np.array([0.0]))
    assert terminated and info["violation"] and info["failure"] == "fall"


def test_only_a_velocity_beyond_its_bound_is_a_plant_failure(env):
    # θ̇ = 45 rad/s > 40, every position inside the failure box after one step
    env.reset(seed=0, options={"error": np.array([0.0, 0.0, 0.0, 45.0])})
    _, _, terminated, _, info = env.step(np.array([0.0]))
    assert abs(env.error[2]) < 1.5708
    assert terminated and info["failure"] not in (None, "fall")


def test_inside_the_box_nothing_ends(env):
    env.reset(seed=0, options={"error": np.array([0.5, 0.0, 0.1, 0.0])})
    _, reward, terminated, truncated, info = env.step(np.array([0.0]))
    assert not terminated and not truncated
    assert info == {"violation": False, "failure": None} and reward == 1.0
