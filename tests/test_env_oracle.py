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
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from benchmark.env.plant_env import PlantEnv
from benchmark.env.variations import Variation
from benchmark.errors import PlantFailure

M_CART, M_POLE, LENGTH, G = 0.94, 0.23, 0.64, 9.8
FRICTION_CART, FRICTION_POLE = 5.0, 0.0011
PERIOD = 1.0 / 30.0


def method_dynamics(u: float, disturbance=(0.0, 0.0)):
    l_half, total = LENGTH / 2, M_CART + M_POLE

    def f(_t, s):
        _, x_dot, theta, theta_dot = s
        sin, cos = math.sin(theta), math.cos(theta)
        temp = (u + M_POLE * l_half * theta_dot**2 * sin - FRICTION_CART * x_dot) / total
        theta_ddot = (G * sin - cos * temp - FRICTION_POLE * theta_dot / (M_POLE * l_half)) / (
            l_half * (4.0 / 3.0 - M_POLE * cos**2 / total)
        )
        x_ddot = temp - M_POLE * l_half * theta_ddot * cos / total
        # the disturbance inputs add to ẍ and θ̈ (METHOD §3), held over the period
        return [x_dot, x_ddot + disturbance[0], theta_dot, theta_ddot + disturbance[1]]

    return f


def method_step(s0: np.ndarray, u: float, disturbance=(0.0, 0.0)) -> np.ndarray:
    f = method_dynamics(u, disturbance)
    sol = solve_ivp(f, (0.0, PERIOD), s0, method="DOP853", rtol=1e-12, atol=1e-12)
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


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_boxes_are_closed(env, sign):
    """On a box's boundary is inside it (the step's test and the metrics' test agree)."""
    task = env.task
    boundary = {
        "safety": ([0.9, 0.0, 0.8, 0.0], 0),
        "failure": ([2.4, 0.0, 1.5708, 0.0], 1),
        "bounds": ([5.0, 20.0, 3.2, 40.0], 2),
    }
    for name, (point, index) in boundary.items():
        point = sign * np.array(point)
        flags = task.classify(point)
        vector = task.classify(point[None])
        assert not flags[index], name
        assert not np.asarray(vector[index])[0], name
        for i in np.flatnonzero(point):
            beyond = point.copy()
            beyond[i] += sign * 1e-9
            assert task.classify(beyond)[index], (name, i)
            assert np.asarray(task.classify(beyond[None])[index])[0], (name, i)


def test_a1_observation_bounds_contain_every_set_point_the_variations_allow():
    """The A1's set point vx follows velocity_command (plant.yaml), drawn here from
    [0.5, 1.0]: the observation bounds are the declared ones (z ∈ [0.12, 1], vx ∈ [−10,
    10]) shifted by every set point, z − 0.24 ∈ [−0.12, 0.76], vx − v ∈ [−11, 9.5]."""
    env = PlantEnv("a1", {"parameters": {"velocity_command": [0.5, 1.0]}})
    low, high = env.observation_space.low, env.observation_space.high
    names = env.plant_spec.state_names
    z, vx = names.index("z"), names.index("vx")
    assert (low[z], high[z]) == pytest.approx((-0.12, 0.76), abs=1e-12)
    assert (low[vx], high[vx]) == pytest.approx((-11.0, 9.5), abs=1e-12)
    assert (low[names.index("yaw")], high[names.index("yaw")]) == pytest.approx((-3.1416, 3.1416))
    assert env.observation_space.dtype == np.float64 and env.action_space.dtype == np.float64
    seen = []
    for seed in range(3):
        obs, info = env.reset(seed=seed, options={"error": np.zeros(len(names))})
        v = env.plant.parameters()["velocity_command"]
        seen.append(v)
        # the set point follows the drawn command; the error is state − set point
        assert 0.5 <= v <= 1.0 and env.set_point[vx] == v and env.set_point[z] == 0.24
        np.testing.assert_allclose(obs, 0.0, atol=1e-9)
        assert info["violation"] is False
        obs, *_ = env.step(np.zeros(env.action_space.shape))
        assert abs(obs[vx]) < 0.3 and abs(obs[z]) < 0.05  # not 2 v or 0.48 away
    assert len(set(seen)) == 3
    env.close()


def test_the_beta_disturbance_enters_the_accelerations():
    env = PlantEnv("cartpole", {"beta_disturbance": {"scale": 2.0}})
    (beta,) = env.variations
    start = np.array([0.1, 0.2, -0.1, 0.3])
    env.reset(seed=3, options={"error": start})
    for k in range(3):
        d = beta.table[k].copy()  # this episode's draws, made at reset
        assert np.abs(d).max() > 1e-3
        before = env.error.copy()
        env.step(np.array([2.0]))
        np.testing.assert_allclose(env.error, method_step(before, 2.0, d), atol=1e-7)
    env.close()


def test_default_plant_and_episode_length():
    env = PlantEnv(episode_steps=4)
    assert env.plant_spec.name == "cartpole" and env.episode_steps == 4
    for _ in range(2):  # the count restarts at every reset
        env.reset(seed=0, options={"error": np.zeros(4)})
        flags = [env.step(np.zeros(1))[3] for _ in range(4)]
        assert flags == [False, False, False, True]
    env.close()
    assert PlantEnv().episode_steps == 1000  # plant.yaml task.episode_steps


def test_reset_reports_a_violation_of_the_start_and_not_a_fall():
    env = PlantEnv("cartpole")
    _, info = env.reset(seed=0, options={"error": np.array([1.0, 0.0, 0.0, 0.0])})
    # outside the box (0.9), inside the failure box: a violation, no failure
    assert info["violation"] is True and info.get("failure") is None
    _, info = env.reset(seed=0, options={"error": np.array([0.0, 0.0, 0.8, 0.0])})
    assert info["violation"] is False and info.get("failure") is None  # on the box
    env.close()


def test_random_start_components_are_independent_draws():
    env = PlantEnv("cartpole")
    low, width = np.array([-0.85, -0.4, -0.6, -0.4]), np.array([1.7, 0.8, 1.2, 0.8])
    u = np.array([(env.reset(seed=s)[0] - low) / width for s in range(200)])
    assert np.all((u >= 0) & (u < 1))
    # one uniform per state: pairwise correlations near 0 (sd 1/√200 ≈ 0.07; 5 sd bound)
    corr = np.corrcoef(u.T)[np.triu_indices(4, 1)]
    assert np.all(np.abs(corr) < 0.35), corr
    env.close()


def test_observations_are_clipped_to_the_observation_space_on_both_sides():
    env = PlantEnv("cartpole", {"observation_noise": {"std": 1000.0}})
    low, high = env.observation_space.low, env.observation_space.high
    np.testing.assert_array_equal(low, [-5.0, -20.0, -3.2, -40.0])  # plant.yaml bounds
    np.testing.assert_array_equal(high, [5.0, 20.0, 3.2, 40.0])
    seen = np.array([env.reset(seed=s)[0] for s in range(20)])
    assert np.all(seen >= low) and np.all(seen <= high)
    assert np.any(seen == low) and np.any(seen == high)
    env.close()


def test_a_plant_failure_ends_the_step_as_a_violation_with_no_reward():
    env = PlantEnv("cartpole")
    env.reset(seed=0, options={"error": np.array([0.1, 0.0, 0.0, 0.0])})
    before = env.error.copy()

    def failing_step(rows, actions, disturbances=None):  # the plant batch's step of slot 0
        return {0: "FMU cartpole: doStep returned FMI status 3"}

    env._batch.plants.step = failing_step
    obs, reward, terminated, truncated, info = env.step(np.zeros(1))
    assert info == {"violation": True, "failure": "FMU cartpole: doStep returned FMI status 3"}
    assert reward == 0.0 and terminated and not truncated
    np.testing.assert_array_equal(obs, before)
    assert obs is not env.error
    env.close()


def test_register_envs_registers_the_cartpole_once():
    import gymnasium as gym

    from benchmark.env.plant_env import register_envs

    gym.registry.pop("phydrl_bench/CartPole-v0", None)
    register_envs()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # idempotent: no "overriding environment" warning
        register_envs()
    spec = gym.registry["phydrl_bench/CartPole-v0"]
    assert spec.entry_point == "benchmark.env.plant_env:PlantEnv"
    assert spec.kwargs == {"definition": "cartpole"}
    env = gym.make("phydrl_bench/CartPole-v0")
    assert env.unwrapped.plant_spec.name == "cartpole"
    env.close()


def test_a_plant_failure_at_the_reset_is_reported_with_the_requested_start():
    env = PlantEnv("cartpole")

    def failing_reset(state):
        raise PlantFailure("FMU cartpole: exitInitializationMode returned FMI status 3")

    env.plant.reset = failing_reset
    start = np.array([0.1, 0.0, 0.2, 0.0])
    obs, info = env.reset(seed=0, options={"error": start})
    assert info == {
        "violation": True,
        "failure": "reset: FMU cartpole: exitInitializationMode returned FMI status 3",
    }
    np.testing.assert_array_equal(obs, start)
    np.testing.assert_array_equal(env.error, start)
    assert obs is not env.error
    env.close()


class CommandFromElsewhere(Variation):
    """A variation that sets the A1's velocity command without saying which values."""

    def parameters(self, rng):
        return {"velocity_command": float(rng.uniform(-1.0, 1.0))}


def test_a1_observation_bounds_for_a_fixed_command_and_an_unknown_one():
    # fixed command 0.3: vx − 0.3 ∈ [−10.3, 9.7]
    fixed = PlantEnv("a1", {"parameters": {"velocity_command": 0.3}})
    vx = fixed.plant_spec.state_names.index("vx")
    assert (fixed.observation_space.low[vx], fixed.observation_space.high[vx]) == pytest.approx(
        (-10.3, 9.7), abs=1e-12
    )
    fixed.close()
    # a variation that does not say its values may move vx's set point anywhere in vx's
    # declared range [−10, 10]: the bounds are [−10 − 10, 10 + 10]
    free = PlantEnv("a1", [CommandFromElsewhere()])
    low, high = free.observation_space.low, free.observation_space.high
    assert (low[vx], high[vx]) == (-20.0, 20.0)
    z = free.plant_spec.state_names.index("z")
    assert (low[z], high[z]) == pytest.approx((-0.12, 0.76), abs=1e-12)
    free.reset(seed=0)
    assert -1.0 <= free.set_point[vx] <= 1.0
    free.close()
