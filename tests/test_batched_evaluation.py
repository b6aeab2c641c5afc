"""Batched evaluation against the one-at-a-time reference (issue "Batched evaluation",
item 5).

The oracle is :func:`benchmark.run.evaluation_oracle.evaluate_one_by_one` on a
:class:`PlantEnv`, one episode after another (a :class:`PlantEnv` is checked against
METHOD's equations in ``tests/test_env_oracle.py``). On a
:class:`PlantEnvBatch` with fewer slots than episodes (slots reused):

* an agent without a network (``lmi``, a plug-in using the default ``act_batch``) gives
  identical rows, trajectories and progress, under every kind of variation;
* a network agent (a ``phydrl`` trained briefly, fixed) gives states within
  :data:`STATE_TOLERANCE` of the reference and identical outcomes, except for an episode
  with a state within that tolerance of a boundary (the safety box or Ω's surface).
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np
import pytest

from agents.api import Agent, AgentContext
from agents.registry import make_agent
from benchmark.env.batched_env import PlantEnvBatch
from benchmark.env.plant_env import PlantEnv
from benchmark.errors import PlantFailure
from benchmark.plants.fmu import FMUPlant
from benchmark.report.metrics import safety_margins
from benchmark.run.episode import TrainingStats, train
from benchmark.run.evaluation import EvaluationPlan, episode_plans, evaluate, rollouts_batched
from benchmark.run.evaluation_oracle import evaluate_one_by_one, rollout
from benchmark.scenario_file import EnvelopeGrid
from tests.cartpole_agents import built_agent, opened_cartpole

STATE_TOLERANCE = 5e-5
"""How far a batched float32 actor's trajectory may drift from the one-at-a-time one: its
actions differ by the rounding of batched float32 products (a few 1e-7 N,
``tests/test_act_batch.py``). Measured: at most 4.7e-6 here (164 episodes up to 300
steps), 1.3e-5 over the 80×80 grid of a phydrl trained 3,000 steps (150 steps a start)."""

GRID = EnvelopeGrid(states=("x", "theta"), size=6, steps=60)
CONDITIONS = {
    "beta": {"beta_disturbance": {}},
    "beta_authors": {"beta_disturbance": {"law": "authors"}},
    "latency_and_noise": {
        "actuation_latency": {"steps": 2, "random": True},
        "observation_noise": {"std": 0.02},
        "actuator_noise": {"std": 0.5},
    },
    "parameters_and_saturation": {
        "parameters": {"mass_pole": [0.05, 0.3]},
        "actuator_saturation": {"limit": 8.0},
    },
    "push_and_beta_per_episode": {
        "beta_disturbance": {"per_episode": True},
        "push": {"magnitude": {"dist_theta_acc": 4.0}, "rate_hz": 2.0},
    },
}


cartpole = pytest.fixture(opened_cartpole, scope="module", name="cartpole")


def same_value(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def assert_same_rows(got, expected):
    assert len(got) == len(expected)
    for g, e in zip(got, expected, strict=True):
        assert g.keys() == e.keys()
        different = {k: (g[k], e[k]) for k in g if not same_value(g[k], e[k])}
        assert not different, (e["kind"], e["episode"], different)


def both_ways(variations, agents, design, slots, only_one=False):
    """The rows, kept trajectories and progress of one evaluation one at a time (by
    ``agents[0]``'s ``act``), then batched (``agents[1]``'s ``act_batch``), each on fresh
    environments and telling its agent where episodes start."""
    results = []
    for batched in (False,) if only_one else (False, True):
        agent = agents[batched]
        act = partial(agent.act_batch if batched else agent.act, explore=False)
        steps = []
        if batched:
            env = PlantEnvBatch("cartpole", variations, slots, episode_steps=120, one_run=True)
        else:
            env = PlantEnv("cartpole", variations, episode_steps=120)
        try:
            plan = EvaluationPlan((), ("omega", "reset"), 4, 120, GRID, trajectories=2)
            evaluation = evaluate if batched else evaluate_one_by_one
            rows, kept, _ = evaluation(env, act, design, plan, 2, 1, steps.append, agent)
        finally:
            env.close()
        results.append((rows, kept, steps))
    return results if not only_one else [results[0], None]


@pytest.mark.parametrize("condition", sorted(CONDITIONS))
@pytest.mark.parametrize("name", ["lmi", "tests.plugin_example.my_agent:ScaledGainAgent"])
def test_agents_without_a_network_give_identical_rows(cartpole, condition, name):
    _, design = cartpole
    agent = built_agent(cartpole, name)
    (rows, kept, steps), (b_rows, b_kept, b_steps) = both_ways(
        CONDITIONS[condition], (agent, agent), design, slots=5
    )  # fewer slots than the 44 episodes: each slot runs several
    assert [r["kind"] for r in rows].count("grid") == 36
    assert_same_rows(b_rows, rows)
    assert [(k["kind"], k["episode"]) for k in b_kept] == [("omega", 0), ("omega", 1)]
    for g, e in zip(b_kept, kept, strict=True):
        np.testing.assert_array_equal(g["errors"], e["errors"])
        np.testing.assert_array_equal(g["actions"], e["actions"])
    assert sorted(b_steps) == sorted(steps) and sum(steps) == sum(r["length"] for r in rows)
    outcomes = {r["outcome"] for r in rows}
    assert len(outcomes) >= 2  # the episodes do not all end alike


def test_the_rows_do_not_depend_on_the_number_of_slots(cartpole):
    _, design = cartpole
    lmi = built_agent(cartpole, "lmi")
    act = partial(lmi.act_batch, explore=False)
    rows = {}
    for slots in (1, 3, 64):
        batch = PlantEnvBatch("cartpole", CONDITIONS["beta"], slots, one_run=True)
        try:
            plan = EvaluationPlan((), ("omega", "reset"), 3, 80, GRID, trajectories=0)
            rows[slots], _, _ = evaluate(batch, act, design, plan, 0, 0)
        finally:
            batch.close()
    assert_same_rows(rows[3], rows[1])
    assert_same_rows(rows[64], rows[1])


def test_plant_failures_at_resets_are_the_same_zero_step_episodes(cartpole, monkeypatch):
    _, design = cartpole
    lmi = built_agent(cartpole, "lmi")
    original = FMUPlant.reset

    def failing_far_right(self, state=None):  # starts with x > 0.4 fail to initialise
        if state is not None and state[0] > 0.4:
            raise PlantFailure("FMU cartpole: exitInitializationMode returned FMI status 3")
        return original(self, state)

    monkeypatch.setattr(FMUPlant, "reset", failing_far_right)
    (rows, _, _), (b_rows, _, _) = both_ways(CONDITIONS["beta"], (lmi, lmi), design, slots=4)
    failed = [r for r in rows if r["length"] == 0]
    assert failed and all(r["start_x"] > 0.4 and r["plant_failure"] for r in failed)
    assert all(r["failure"].startswith("reset: FMU cartpole") for r in failed)
    assert_same_rows(b_rows, rows)


def near_a_boundary(errors: np.ndarray, design, task, tolerance: float) -> bool:
    """Whether a state of the trajectory lies within ``tolerance`` of the safety box's
    boundary or of Ω's surface (its ``sᵀPs = 1``, in the scale of s)."""
    margins = safety_margins(errors, task.safety_low, task.safety_high)
    level = np.sqrt(np.einsum("ki,ij,kj->k", errors, design.P, errors))
    return bool(np.any(np.abs(margins) <= tolerance) or np.any(np.abs(level - 1.0) <= tolerance))


def test_a_trained_network_agent_agrees_within_the_measured_tolerance(cartpole):
    _, design = cartpole
    variations = CONDITIONS["beta"]
    learning = PlantEnv("cartpole", variations, terminate_on_violation=True)
    obs, _ = learning.reset(seed=0)
    context = AgentContext.for_env(learning, design, np.random.default_rng(0))
    agent = make_agent("phydrl", context)
    train(learning, agent, obs, 1500, TrainingStats())  # then fixed: evaluation does not learn
    learning.close()
    env = PlantEnv("cartpole", variations, episode_steps=300)
    batch = PlantEnvBatch("cartpole", variations, 32, episode_steps=300, one_run=True)
    grid = EnvelopeGrid(states=("x", "theta"), size=12, steps=150)
    plan = EvaluationPlan((), ("omega", "reset"), 10, 300, grid, trajectories=0)
    plans = episode_plans(env.plant_spec, env.task, design, plan, 0, 0)
    alone, together = {}, {}
    try:
        act = partial(agent.act, explore=False)
        for p, episode in enumerate(plans):
            alone[p] = rollout(env, act, episode.seed, episode.steps, episode.start)
        rollouts_batched(
            batch, partial(agent.act_batch, explore=False), plans, together.__setitem__
        )
    finally:
        env.close()
        batch.close()
    assert sorted(together) == sorted(alone) == list(range(len(plans)))
    task, drift, exempt = env.task, 0.0, 0
    for p in alone:
        (e_a, _, f_a, _), (e_b, _, f_b, _) = alone[p], together[p]
        np.testing.assert_array_equal(e_b[0], e_a[0])  # the same start
        if len(e_a) != len(e_b) or f_a != f_b:
            assert near_a_boundary(e_a, design, task, STATE_TOLERANCE)
            exempt += 1
            continue
        drift = max(drift, float(np.abs(e_b - e_a).max()))
        outcome = [
            (bool(design.contains(e).all()), bool(task.classify(e[1:]).unsafe.any()))
            for e in (e_a, e_b)
        ]
        if outcome[0] != outcome[1]:
            assert near_a_boundary(e_a, design, task, STATE_TOLERANCE)
            exempt += 1
    assert drift <= STATE_TOLERANCE
    assert drift > 0.0  # the float32 actor's batched rounding shows: the test can fail
    assert exempt <= len(plans) // 20


class StepCountingGain(Agent):
    """``u = clip((1 + t / 50) · F s)``, ``t`` the step of its episode: an agent with
    per-episode state, kept per slot through ``start_episode`` and ``slots``."""

    name = "step_counting_gain"
    trains = False

    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)
        self.gain = context.design.F[0]
        self.steps: dict[int, int] = {}
        self.starts: list[int] = []

    def start_episode(self, slot: int = 0) -> None:
        self.steps[slot] = 0
        self.starts.append(slot)

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        return self.act_batch(observation[None], explore, np.zeros(1, dtype=np.int64))[0]

    def act_batch(self, observations, explore, slots=None) -> np.ndarray:
        out = []
        for obs, slot in zip(observations, slots.tolist(), strict=True):
            t, self.steps[slot] = self.steps[slot], self.steps[slot] + 1
            out.append([min(max((1 + t / 50) * float(self.gain @ obs), -15.0), 15.0)])
        return np.array(out)


def test_an_agent_with_per_episode_state_sees_each_episodes_start_and_slot(cartpole):
    env, design = cartpole
    rng = np.random.default_rng(0)
    alone, batched = (StepCountingGain(AgentContext.for_env(env, design, rng)) for _ in range(2))
    (rows, _, _), (b_rows, _, _) = both_ways(CONDITIONS["beta"], (alone, batched), design, 6)
    assert_same_rows(b_rows, rows)
    assert alone.starts == [0] * len(rows)  # one episode after another, in slot 0
    assert len(batched.starts) == len(rows) and set(batched.starts) == set(range(6))
    # the factor (1 + t / 50) matters: the same agent without it acts otherwise
    lmi = built_agent(cartpole, "tests.plugin_example.my_agent:ScaledGainAgent", {"gain": 1.0})
    (plain, _, _), _ = both_ways(CONDITIONS["beta"], (lmi, None), design, 1, only_one=True)
    assert [r["return"] for r in plain] != [r["return"] for r in rows]
