"""The evaluation one episode at a time: the oracle of the batched evaluation
(:func:`benchmark.run.evaluation.evaluate`) and ``make perf``'s baseline, not a path a
run takes.

The same episodes (:func:`~benchmark.run.evaluation.episode_plans`) run one after
another on one :class:`~benchmark.env.plant_env.PlantEnv` with a per-observation policy
(:func:`rollout`, through :func:`~benchmark.run.episode.run_episode`), and each row is
measured alone (:func:`~benchmark.report.metrics.episode_metrics`). For an agent
without a network (``lmi``, or any whose ``act_batch`` is exact per row) the rows are
identical to the batched ones; a network agent's batched actor rounds its float32
products differently (``agents.ddpg_agent.DDPGAgentBase.act_batch``), so its
trajectories agree within a tolerance that ``tests/test_batched_evaluation.py``
measures.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from benchmark.env.plant_env import PlantEnv
from benchmark.plants.interface import plant_warnings
from benchmark.report.metrics import episode_metrics
from benchmark.run.episode import Policy, run_episode
from benchmark.run.evaluation import (
    EpisodeRows,
    EvaluatedAgent,
    EvaluationPlan,
    Rollout,
    StepRecords,
    episode_plans,
)
from benchmark.safety.design import SafetyDesign


def rollout(
    env: PlantEnv,
    act: Policy,
    seed: int,
    steps: int,
    start_error: np.ndarray | None = None,
    records: StepRecords | None = None,
) -> Rollout:
    """One deterministic episode of at most ``steps`` steps, alone on ``env``; with
    ``records`` (one slot), the agent's step records too (in ``records.ended``)."""
    options = None if start_error is None else {"error": start_error}
    obs, info = env.reset(seed=seed, options=options)
    n, m = env.plant_spec.n_state, env.plant_spec.n_action
    if info["failure"] is not None:
        if records is not None:
            records.finish(0, 0)
        return env.error[None, :], np.empty((0, m)), info["failure"], plant_warnings(env.plant)
    errors = np.empty((steps + 1, n))
    actions = np.empty((steps, m))
    errors[0] = env.error
    slot = np.zeros(1, dtype=np.int64)

    def record(t: int, action: np.ndarray) -> None:
        errors[t + 1] = env.error
        actions[t] = action
        if records is not None:
            records.add(slot, np.array([t]))

    part = run_episode(env, act, obs, steps, on_step=record)
    if records is not None:
        records.finish(0, part.steps)
    warned = plant_warnings(env.plant)
    return errors[: part.steps + 1], actions[: part.steps], part.failure, warned


class OneByOneRows(EpisodeRows):
    """:class:`~benchmark.run.evaluation.EpisodeRows` with each row measured alone, as
    its episode ends (:func:`~benchmark.report.metrics.episode_metrics`)."""

    def measured(self, p: int, errors: np.ndarray, failure: str | None, figures: dict) -> None:
        metrics = episode_metrics(
            errors, self.task, failure, self.design, self.spec.control_period, self.tracked
        )
        self.rows[p] = {**self.head(p, errors), **metrics, **figures}


def evaluate_one_by_one(
    env: PlantEnv,
    act: Policy,
    design: SafetyDesign,
    plan: EvaluationPlan,
    run_seed: int,
    condition: int,
    progress: Callable[[int], None] | None = None,
    agent: EvaluatedAgent | None = None,
) -> tuple[list[dict], list[dict], float]:
    """:func:`~benchmark.run.evaluation.evaluate` one episode at a time on ``env``, with
    ``act`` mapping an observation ``(n,)`` to an action ``(m,)``; every episode starts
    in slot 0. The same returns."""
    episodes = episode_plans(env.plant_spec, env.task, design, plan, run_seed, condition)
    longest = max((episode.steps for episode in episodes), default=0)
    records = None if agent is None else StepRecords(agent, 1, longest)
    rows = OneByOneRows(env.plant_spec, env.task, design, episodes, plan, records, progress)
    t0 = time.perf_counter()
    for p, episode in enumerate(episodes):
        if agent is not None:
            agent.start_episode(0)
        rows.done(p, rollout(env, act, episode.seed, episode.steps, episode.start, records))
    rollout_s = time.perf_counter() - t0 - rows.seconds
    return (*rows.finish(), rollout_s)
