"""PlantEnv's spaces are fixed at construction (Gymnasium's contract), also when the set
point follows a plant parameter (the A1's vx follows velocity_command)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from benchmark.env.plant_env import PlantEnv
from benchmark.plants.plant_file import load_plant_definition

A1 = load_plant_definition("a1")
VX = A1.spec.state_index("vx")


@pytest.fixture
def a1_range():
    env = PlantEnv(A1, {"parameters": {"velocity_command": [0.3, 1.0]}}, episode_steps=20)
    yield env
    env.close()


def test_the_spaces_stay_the_same_objects_when_the_velocity_command_changes(a1_range):
    spaces = (a1_range.observation_space, a1_range.action_space)
    commands = set()
    for seed in range(3):
        obs, _ = a1_range.reset(seed=seed)
        commands.add(a1_range.set_point[VX])
        assert (a1_range.observation_space, a1_range.action_space) == spaces
        assert a1_range.observation_space is spaces[0] and a1_range.action_space is spaces[1]
        assert a1_range.observation_space.contains(obs)
    assert len(commands) == 3 and all(0.3 <= c <= 1.0 for c in commands)


def test_the_bounds_contain_every_set_point_the_variation_allows(a1_range):
    space = a1_range.observation_space
    # vx in [-10, 10] m/s (plant file), set point 0.3 .. 1.0 m/s
    assert space.low[VX] == -10.0 - 1.0 and space.high[VX] == 10.0 - 0.3
    # z's set point is a number (0.24 m): its bounds are shifted by it alone
    z = A1.spec.state_index("z")
    assert space.low[z] == pytest.approx(0.12 - 0.24) and space.high[z] == pytest.approx(0.76)


def test_a_fixed_command_gives_the_declared_bounds_shifted_by_its_set_point():
    env = PlantEnv(A1, {"parameters": {"velocity_command": -1.4}})
    set_point = A1.task_for({**env.plant.parameters(), "velocity_command": -1.4}).set_point
    np.testing.assert_array_equal(env.observation_space.low, A1.spec.state_low - set_point)
    np.testing.assert_array_equal(env.observation_space.high, A1.spec.state_high - set_point)
    env.reset(seed=0)
    np.testing.assert_array_equal(env.set_point, set_point)
    env.close()


def test_gymnasium_check_env_passes_on_the_a1_with_a_varying_command(a1_range):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # Physical action units are deliberate (a residual policy adds F s)
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space.*")
        # The A1's first episode after construction differs from later ones with the
        # same seed by ~1e-12 (state the adapter keeps across episodes); not a space matter
        warnings.filterwarnings("ignore", message=".*not equal although similar.*")
        check_env(a1_range, skip_render_check=True)
