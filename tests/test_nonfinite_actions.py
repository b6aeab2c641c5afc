"""A non-finite action is the agent's numerical failure, never the plant's (issue "No
silent wrong result, round 2", item 5).

The environment refuses it before the plant sees it (one environment and the batch);
the episode ends with the steps taken before it, no more: the expected trajectory is the
same agent's without the failure, cut where it failed. Metrics over no transition are
NaN, never 100 % or a return of 0; training counts the episodes apart from plant
failures and ends its budget.
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np
import pytest

from agents.api import Agent, AgentContext
from benchmark.env.batched_env import PlantEnvBatch
from benchmark.env.plant_env import PlantEnv
from benchmark.errors import NONFINITE_ACTION
from benchmark.run.episode import TrainingStats, start_episode, train
from benchmark.run.evaluation import EvaluationPlan, evaluate
from benchmark.run.evaluation_oracle import evaluate_one_by_one
from benchmark.scenario_file import EnvelopeGrid
from tests.cartpole_agents import opened_cartpole

cartpole = pytest.fixture(opened_cartpole, scope="module", name="cartpole")


class FailingGain(Agent):
    """``u = clip(F s)``, but every ``fail_at + 1``-th action of a slot is NaN (``value``):
    an episode's first ``fail_at`` actions are finite. Learning, it counts the
    transitions it is shown."""

    def __init__(self, context: AgentContext, fail_at: int, value: float = math.nan) -> None:
        super().__init__(context)
        self.fail_at, self.value = fail_at, value
        self.gain = np.asarray(context.design.F)
        self.low, self.high = context.action_space.low, context.action_space.high
        self.acted: dict[int, int] = {}
        self.observed = 0

    def start_episode(self, slot: int = 0) -> None:
        self.acted[slot] = 0

    def _one(self, observation: np.ndarray, slot: int) -> np.ndarray:
        self.acted[slot] = self.acted.get(slot, 0) + 1
        if self.acted[slot] % (self.fail_at + 1) == 0:
            return np.full(len(self.low), self.value)
        return np.clip(self.gain @ observation, self.low, self.high)

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        return self._one(observation, 0)

    def act_batch(self, observations, explore, slots=None) -> np.ndarray:
        return np.stack([self._one(o, int(s)) for o, s in zip(observations, slots, strict=True)])

    def observe(self, observation, action, next_observation, terminated) -> None:
        assert np.isfinite(action).all()
        self.observed += 1


def failing(cartpole, fail_at: int, value: float = math.nan) -> FailingGain:
    env, design = cartpole
    return FailingGain(AgentContext.for_env(env, design, np.random.default_rng(0)), fail_at, value)


def test_the_environment_refuses_a_nonfinite_action_before_the_plant(cartpole):
    _, design = cartpole
    env = PlantEnv("cartpole")
    try:
        env.reset(seed=3, options={"error": np.array([0.1, 0.0, 0.05, 0.0])})
        env.step(np.array([1.0]))
        before, steps = env.error.copy(), env.steps

        def no_step(*args):
            raise AssertionError("the plant was stepped with a non-finite action")

        env._batch.plants.step = no_step
        for bad in (np.nan, np.inf, -np.inf):
            obs, reward, terminated, truncated, info = env.step(np.array([bad]))
            assert info == {"violation": False, "failure": NONFINITE_ACTION}
            assert terminated and not truncated and reward == 0.0
            np.testing.assert_array_equal(obs, before)
            np.testing.assert_array_equal(env.error, before)
            assert env.steps == steps
    finally:
        del env._batch.plants.step
        env.close()


def test_the_batch_refuses_a_nonfinite_row_and_steps_the_others_as_alone():
    starts = np.array([[0.1, 0.0, 0.05, 0.0], [0.0, 0.2, -0.05, 0.1], [-0.1, 0.0, 0.0, 0.0]])
    batches = [PlantEnvBatch("cartpole", {"beta_disturbance": {}}, 3) for _ in range(2)]
    try:
        for batch in batches:
            for i, start in enumerate(starts):
                batch.reset(i, seed=10 + i, options={"error": start})
        mixed, clean = batches
        state_1 = mixed.plants.states[1].copy()
        got = mixed.step(np.arange(3), np.array([[2.0], [np.nan], [-3.0]]))
        alone = clean.step(np.array([0, 2]), np.array([[2.0], [-3.0]]))
        assert got.refused.tolist() == [False, True, False]
        assert got.failures[1] == NONFINITE_ACTION and got.terminated[1]
        assert not got.violations[1] and got.rewards[1] == 0.0
        np.testing.assert_array_equal(got.observations[1], starts[1])
        np.testing.assert_array_equal(mixed.errors[1], starts[1])
        np.testing.assert_array_equal(mixed.plants.states[1], state_1)
        assert mixed.steps.tolist() == [1, 0, 1]
        np.testing.assert_array_equal(got.observations[[0, 2]], alone.observations)
        assert [got.failures[0], got.failures[2]] == alone.failures
        assert not alone.refused.any()
    finally:
        for batch in batches:
            batch.close()


def evaluated(agent: Agent, design, batched: bool) -> tuple[list[dict], list[dict]]:
    """Rows and kept trajectories of an evaluation (4 episodes of each random kind, a
    3 × 3 grid), one episode at a time or on a batch of 5 slots."""
    if batched:
        env = PlantEnvBatch("cartpole", {"beta_disturbance": {}}, 5, episode_steps=60, one_run=True)
        act = partial(agent.act_batch, explore=False)
    else:
        env = PlantEnv("cartpole", {"beta_disturbance": {}}, episode_steps=60)
        act = partial(agent.act, explore=False)
    try:
        grid = EnvelopeGrid(states=("x", "theta"), size=3, steps=40)
        plan = EvaluationPlan((), ("omega", "reset"), 4, 60, grid, trajectories=4)
        evaluation = evaluate if batched else evaluate_one_by_one
        rows, kept, _ = evaluation(env, act, design, plan, 0, 0, agent=agent)
    finally:
        env.close()
    return rows, kept


@pytest.mark.parametrize("batched", [False, True], ids=["one_at_a_time", "batched"])
@pytest.mark.parametrize("fail_at", [0, 3])
def test_an_episode_ends_where_the_agent_failed_with_no_step_added(cartpole, batched, fail_at):
    _, design = cartpole
    rows, kept = evaluated(failing(cartpole, fail_at), design, batched)
    clean_rows, clean_kept = evaluated(failing(cartpole, 10**6), design, batched)
    assert min(r["length"] for r in clean_rows) > fail_at  # the cut lies inside every episode
    for row in rows:
        assert row["length"] == fail_at and row["failure"] == NONFINITE_ACTION
        assert row["numerical_failure"] and not row["plant_failure"] and not row["fell"]
        assert row["violated"] and not row["stayed_in_envelope"]
    for got, clean in zip(kept, clean_kept, strict=True):
        np.testing.assert_array_equal(got["errors"], clean["errors"][: fail_at + 1])
        np.testing.assert_array_equal(got["actions"], clean["actions"][:fail_at])
    if fail_at == 0:  # no transition: nothing to measure, never 100 % or a return of 0
        for row in rows:
            for name in ("theorem53_share", "return", "worst_margin", "tracking_rms"):
                assert math.isnan(row[name]), (name, row[name])


def test_training_counts_the_agents_failures_apart_and_spends_its_budget(cartpole):
    env = PlantEnv("cartpole", episode_steps=50)
    try:
        agent, stats = failing(cartpole, 4, np.inf), TrainingStats()
        train(env, agent, start_episode(env, stats, seed=0), 100, stats)
        # every episode: 4 transitions, then the refused action (one step of the budget)
        assert stats.episodes == stats.nonfinite_actions == stats.violation_episodes == 20
        assert stats.plant_failures == stats.falls == 0
        assert agent.observed == 80
    finally:
        env.close()


def test_the_failure_rate_counts_the_agents_numerical_failures():
    # three Ω episodes of one checkpoint: a fall, a non-finite action, a clean one; and
    # an older row without the column. failure_rate: 2/3 and 0 by hand
    import pandas as pd

    from benchmark.report.aggregation import checkpoint_table

    base = {"kind": "omega", "agent": "a", "condition": "c", "step": 0, "violated": True,
            "violating_steps": 1, "worst_margin": 0.0, "theorem53_share": 1.0, "return": 0.0,
            "tracking_rms": 0.0, "time_to_violation_s": 0.0, "plant_failure": False,
            "in_envelope_start": True, "stayed_in_envelope": False}  # fmt: skip
    rows = pd.DataFrame(
        [
            {**base, "seed": 0, "episode": 0, "fell": True, "numerical_failure": False},
            {**base, "seed": 0, "episode": 1, "fell": False, "numerical_failure": True},
            {**base, "seed": 0, "episode": 2, "fell": False, "numerical_failure": False},
            {**base, "seed": 1, "episode": 0, "fell": False},
        ]
    )
    table = checkpoint_table(rows).set_index("seed")
    assert table.loc[0, "failure_rate_omega"] == pytest.approx(2 / 3)
    assert table.loc[1, "failure_rate_omega"] == 0.0
