"""A plant failure at a reset ends that episode as a counted plant failure; the cell goes
on and finishes (benchmark/errors.py's promise for PlantFailure).

The plant here is a fake on the cart-pole's interface: ``s' = s / 2`` (it never falls,
never fails a step), and every third reset raises PlantFailure, so every plant failure
in a cell is a failed reset, counted by the plant itself.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import benchmark.env.batched_env as batched_env
from benchmark.env.plant_env import PlantEnv
from benchmark.errors import PlantFailure
from benchmark.plants.batched import PlantBatch
from benchmark.plants.interface import Plant, PlantSpec
from benchmark.plants.plant_file import load_plant_definition
from benchmark.run.episode import MAX_FAILED_RESETS, TrainingStats, start_episode, train
from benchmark.run.scenario import load_scenario, scenario_design
from benchmark.run.training import Cell, run_cell

TINY = "tests/data/tiny_cartpole.yaml"


class FlakyPlant:
    """``s' = s / 2``; reset number ``k`` (1-based) fails when ``k % every == 0``."""

    def __init__(self, spec: PlantSpec, every: int = 3) -> None:
        self.spec, self.every = spec, every
        self.resets = self.failed = 0
        self.closed = False
        self._state = np.zeros(spec.n_state)

    def parameters(self) -> dict[str, float]:
        return {}

    def set_parameters(self, values) -> None:
        assert not values

    def reset(self, state: np.ndarray | None = None) -> np.ndarray:
        self.resets += 1
        if self.resets % self.every == 0:
            self.failed += 1
            raise PlantFailure(f"flaky reset {self.resets}")
        self._state[:] = 0.0 if state is None else state
        return self._state

    def step(self, action: np.ndarray, disturbance: np.ndarray | None = None) -> np.ndarray:
        self._state *= 0.5
        return self._state

    def close(self) -> None:
        self.closed = True


class Recorder:
    """A learner that acts with zeros and keeps every transition it is shown."""

    def __init__(self) -> None:
        self.transitions: list[tuple] = []

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        return np.zeros(1)

    def observe(self, observation, action, next_observation, terminated) -> None:
        self.transitions.append((observation.copy(), next_observation.copy(), terminated))

    def update(self) -> dict[str, float]:
        return {}


@pytest.fixture
def flaky(monkeypatch) -> list[FlakyPlant]:
    """Every instance of a plant batch (a PlantEnv is a batch of one) opens a FlakyPlant;
    the list holds them in the order opened."""
    opened: list[FlakyPlant] = []

    def open_flaky(spec: PlantSpec, rng=None) -> Plant:
        opened.append(FlakyPlant(spec))
        return opened[-1]

    monkeypatch.setattr(
        batched_env,
        "open_plant_batch",
        lambda spec, n: PlantBatch([open_flaky(spec) for _ in range(n)]),
    )
    return opened


def test_the_fake_follows_the_plant_protocol():
    assert isinstance(FlakyPlant(load_plant_definition("cartpole").spec), Plant)


def test_a_failed_reset_says_so_and_the_next_reset_works(flaky):
    env = PlantEnv("cartpole", episode_steps=10)
    start = np.array([0.1, 0.0, -0.2, 0.0])
    for k in (1, 2):
        obs, info = env.reset(seed=k, options={"error": start})
        assert info["failure"] is None
        np.testing.assert_array_equal(obs, start)
    obs, info = env.reset(seed=3, options={"error": start})
    assert info["failure"] == "reset: flaky reset 3" and info["violation"]
    np.testing.assert_array_equal(obs, start)
    np.testing.assert_array_equal(env.error, start)
    obs, info = env.reset(seed=4, options={"error": 2 * start})
    assert info["failure"] is None
    np.testing.assert_array_equal(obs, 2 * start)


def test_training_counts_each_failed_reset_as_a_plant_failure_and_goes_on(flaky):
    env = PlantEnv("cartpole", episode_steps=10)
    agent, stats = Recorder(), TrainingStats()
    obs = start_episode(env, stats, seed=0)
    train(env, agent, obs, 200, stats)
    (plant,) = flaky
    assert plant.failed == plant.resets // 3 >= 6
    # 200 steps are 20 episodes of 10 steps (the plant never falls), plus the failed resets
    assert len(agent.transitions) == 200
    assert stats.plant_failures == plant.failed and stats.falls == 0
    assert stats.episodes == 20 + plant.failed


def test_a_plant_that_never_starts_fails_training_after_many_tries(flaky):
    env = PlantEnv("cartpole", episode_steps=10)
    flaky[0].every = 1
    stats = TrainingStats()
    with pytest.raises(RuntimeError, match=f"{MAX_FAILED_RESETS} resets failed in a row"):
        start_episode(env, stats, seed=0)
    assert stats.plant_failures == flaky[0].failed == MAX_FAILED_RESETS


def test_a_cell_with_failing_resets_finishes_and_counts_every_one(flaky):
    scenario = load_scenario(TINY)
    design = scenario_design(scenario)  # on the real FMU (open_plant of run.scenario)
    scenario = replace(scenario, train_episode_steps=40)
    drl = next(a for a in scenario.file.agents if a.agent == "drl")
    result = run_cell(scenario, design, Cell(1, drl, 0))
    train_plant, *test_plants = flaky
    conditions = len(scenario.file.test)
    slots = len(test_plants) // conditions  # each test condition's batch of instances
    assert conditions == 2 and slots * conditions == len(test_plants) and slots > 1
    assert all(p.closed for p in flaky)
    assert train_plant.failed >= 3
    assert result.meta["train_plant_failures"] == train_plant.failed
    for c, condition in enumerate(scenario.file.test):
        plants = test_plants[c * slots : (c + 1) * slots]
        rows = [r for r in result.rows if r["condition"] == condition.name]
        # checkpoints 0, 200, 400, each with 2 Ω and 2 reset starts and the 4 x 4 grid
        assert len(rows) == 3 * (2 * 2 + 16)
        failed = [r for r in rows if r["plant_failure"]]
        assert all(p.failed == p.resets // 3 for p in plants)
        assert sum(p.failed for p in plants) == len(failed) >= 3
        assert sum(p.resets for p in plants) == len(rows)  # one reset an episode
        assert all(r["failure"].startswith("reset: flaky") and r["length"] == 0 for r in failed)
        assert all(r["violated"] and not r["stayed_in_envelope"] for r in failed)
