"""The evaluation protocol: deterministic rollouts of an agent under a test condition.

Two kinds of episodes, each turned into one row of metrics (:mod:`benchmark.report.metrics`):

* ``random``: ``episodes`` starts drawn from the task's reset range. The starts depend
  only on the run seed, the condition and the episode index, so every agent and every
  checkpoint faces the same starts.
* ``grid``: the authors' envelope test (METHOD §6): a ``size × size`` grid over two
  states spanning the safety box, the other states at the set point, ``steps``-long
  rollouts; each start's outcome is "stayed in envelope", "left envelope, stayed safe"
  or "violated".

Agents act with ``explore=False``.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from benchmark.env.plant_env import PlantEnv
from benchmark.report.metrics import episode_metrics
from benchmark.run.episode import Policy, run_episode
from benchmark.safety.design import SafetyDesign


def rollout(
    env: PlantEnv,
    act: Policy,
    seed: int,
    steps: int,
    start_error: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, str | None]:
    """One deterministic episode of at most ``steps`` steps.

    Returns:
        errors ``(T+1, n)`` (true errors, start included), actions ``(T, m)`` and the
        failure (None, ``"fall"`` or the plant's reason). A plant failure at the reset
        is an episode of no step (``T = 0``, the requested start) with that failure.
    """
    options = None if start_error is None else {"error": start_error}
    obs, info = env.reset(seed=seed, options=options)
    n, m = env.plant_spec.n_state, env.plant_spec.n_action
    if info["failure"] is not None:
        return env.error.copy()[None, :], np.empty((0, m)), info["failure"]
    errors = np.empty((steps + 1, n))
    actions = np.empty((steps, m))
    errors[0] = env.error

    def record(t: int, action: np.ndarray) -> None:
        errors[t + 1] = env.error
        actions[t] = action

    part = run_episode(env, act, obs, steps, on_step=record)
    return errors[: part.steps + 1], actions[: part.steps], part.failure


def episode_seed(run_seed: int, condition: int, episode: int) -> int:
    """The reset seed of one evaluation episode, independent of agent and checkpoint."""
    return int(np.random.SeedSequence([run_seed, condition, episode]).generate_state(1)[0])


def grid_starts(env: PlantEnv, states: tuple[str, str], size: int) -> np.ndarray:
    """Grid starts over two states spanning the safety box, shape ``(size², n)``."""
    spec, task = env.plant_spec, env.task
    axes = []
    for name in states:
        i = spec.state_index(name)
        axes.append(np.linspace(task.safety_low[i], task.safety_high[i], size))
    a, b = np.meshgrid(*axes, indexing="ij")
    starts = np.zeros((size * size, spec.n_state))
    starts[:, spec.state_index(states[0])] = a.ravel()
    starts[:, spec.state_index(states[1])] = b.ravel()
    return starts


def evaluate(
    env: PlantEnv,
    act: Policy,
    design: SafetyDesign,
    run_seed: int,
    condition: int,
    episodes: int,
    episode_steps: int,
    grid: tuple[tuple[str, str], int, int] | None = None,
    keep_trajectories: int = 0,
    progress: Callable[[int], None] | None = None,
) -> tuple[list[dict], list[dict], float]:
    """Evaluate under one condition.

    Args:
        grid: ``(states, size, steps)`` of the envelope test, or None.
        keep_trajectories: how many random episodes' trajectories to return.
        progress: called with the number of environment steps done, after each episode.

    Returns:
        One metrics row per episode, the kept trajectories
        (``{"episode", "errors", "actions"}``) and the seconds spent in rollouts.
    """
    spec, task = env.plant_spec, env.task
    tracked = spec.state_index(task.tracked_state) if task.tracked_state else None
    rows, kept = [], []
    clock = {"rollout_s": 0.0}

    def timed_rollout(seed: int, steps: int, start: np.ndarray | None = None):
        t0 = time.perf_counter()
        result = rollout(env, act, seed, steps, start_error=start)
        clock["rollout_s"] += time.perf_counter() - t0
        return result

    def record(kind: str, index: int, result) -> dict:
        errors, actions, failure = result
        row = {"kind": kind, "episode": index}
        row.update(
            {f"start_{name}": float(errors[0, i]) for i, name in enumerate(spec.state_names)}
        )
        row.update(episode_metrics(errors, task, failure, design, spec.control_period, tracked))
        rows.append(row)
        if progress is not None:
            progress(len(actions))
        return row

    for k in range(episodes):
        result = timed_rollout(episode_seed(run_seed, condition, k), episode_steps)
        record("random", k, result)
        if k < keep_trajectories:
            kept.append({"episode": k, "errors": result[0], "actions": result[1]})
    if grid is not None:
        states, size, steps = grid
        for k, start in enumerate(grid_starts(env, states, size)):
            seed = episode_seed(run_seed, condition, episodes + k)
            record("grid", k, timed_rollout(seed, steps, start))
    return rows, kept, clock["rollout_s"]
