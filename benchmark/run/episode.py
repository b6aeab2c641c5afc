"""The episode loop: a policy acting on a :class:`~benchmark.env.plant_env.PlantEnv`.

Every place that steps one environment with an agent goes through
:func:`run_episode`: training (:func:`train`, which learns from every transition and
resets the environment when an episode ends), the one-at-a-time evaluation oracle
(:func:`benchmark.run.evaluation_oracle.rollout`, which records the true errors and
actions), the video (:mod:`benchmark.run.video`, which renders frames) and the
training-speed benchmark (:mod:`benchmark.perf.training`). Evaluation steps many
episodes in lockstep instead (:func:`benchmark.run.evaluation.rollouts_batched`, the
same step for each). One step is::

    action = act(observation)
    next_observation, _, terminated, truncated, info = env.step(action)
    learner.observe(observation, action, next_observation, terminated)   # if learning
    learner.update()
    on_step(t, action)                                                   # if given

A non-finite action (:data:`~benchmark.errors.NONFINITE_ACTION`, which the environment
refuses) ends the episode by the agent's numerical failure before its step: no
transition is observed or counted, and no ``on_step`` call is made.

The caller resets the environment (so that it can read the start, or build an agent
from the reset environment) and passes the first observation. A reset that fails with a
plant failure (``info["failure"]`` set) is an episode that ended by a plant failure
before its first step: the caller counts it and does not call :func:`run_episode`
(:func:`start_episode` for training, :func:`benchmark.run.evaluation_oracle.rollout`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import TYPE_CHECKING

import numpy as np

from agents.api import REAL_KINDS, real_actions
from benchmark.env.plant_env import PlantEnv
from benchmark.errors import NONFINITE_ACTION, ActionDtypeError, ActionShapeError
from benchmark.plants.interface import plant_warnings

if TYPE_CHECKING:
    from agents.api import Agent

Policy = Callable[[np.ndarray], np.ndarray]
"""Observation ``(n,)`` -> plant action ``(m,)``."""
StepHook = Callable[[int, np.ndarray], None]
"""Called after step ``t`` (0-based) of a segment with the action it applied."""

BatchPolicy = Callable[..., np.ndarray]
"""``act(observations, slots=...)``: observations ``(k, n)`` and the slot of each row
``(k,)`` -> plant actions ``(k, m)``, row by row (e.g. an agent's ``act_batch``)."""

PROGRESS_EVERY = 500
"""Training steps between progress reports."""
MAX_FAILED_RESETS = 100
"""Failed resets in a row after which training gives up (:func:`start_episode`)."""


def actions_checked(act: Callable, who: str, method: str, n_action: int) -> Callable:
    """``act`` with the shape and the dtype of every output checked: an agent's ``act``
    (``method`` ``"act"``, a :data:`Policy`: ``(m,)`` for ``m = n_action``) or its
    ``act_batch`` (``"act_batch"``, a :data:`BatchPolicy`: ``(k, m)`` for ``k``
    observations, returned as a new float64 array). Both must be real numbers
    (:func:`~agents.api.real_actions`). ``who`` names the agent in the error (e.g.
    ``agent 'noisy' (drl)``).

    Raises:
        ActionShapeError: at the first output of another shape, before any plant sees it.
        ActionDtypeError: at the first output that is not real numbers (complex, strings,
            objects, bools), before any plant sees it.
    """
    if method == "act":
        expected = (n_action,)

        def checked(observation: np.ndarray) -> np.ndarray:
            action = act(observation)
            found = np.asarray(action)
            if found.shape != expected:
                raise ActionShapeError(who, method, found.shape, expected)
            if found.dtype.kind not in REAL_KINDS:
                raise ActionDtypeError(who, method, str(found.dtype))
            return action

        return checked

    def checked_batch(observations: np.ndarray, **kwargs) -> np.ndarray:
        try:
            actions = act(observations, **kwargs)
        except ActionShapeError as exc:  # found by the default act_batch, row by row
            raise ActionShapeError(who, exc.method, exc.found, exc.expected) from None
        except ActionDtypeError as exc:
            raise ActionDtypeError(who, exc.method, exc.dtype) from None
        if np.shape(actions) != (len(observations), n_action):
            raise ActionShapeError(who, method, np.shape(actions), (len(observations), n_action))
        return real_actions(actions, who, method)

    return checked_batch


@dataclass(frozen=True)
class EpisodePart:
    """How a call of :func:`run_episode` ended.

    Attributes:
        observation: the last observation (after the last step).
        steps: steps taken (a refused non-finite action is none).
        ended: whether the episode ended (terminated or truncated) in this call.
        failure: at an end, ``None``, ``"fall"``, the plant's failure reason or
            :data:`~benchmark.errors.NONFINITE_ACTION`.
        violations: steps whose error left the safety box.
        losses: what the learner's last ``update()`` returned (empty without learning).
        terminated: whether the episode was terminated (a fall, a plant failure, a
            non-finite action, or a violation where the environment ends episodes on
            one), not only truncated.
    """

    observation: np.ndarray
    steps: int
    ended: bool
    failure: str | None
    violations: int
    losses: dict[str, float]
    terminated: bool = False


def run_episode(
    env: PlantEnv,
    act: Policy,
    observation: np.ndarray,
    max_steps: int,
    *,
    learner: Agent | None = None,
    on_step: StepHook | None = None,
) -> EpisodePart:
    """Step ``env`` from ``observation`` until the episode ends or ``max_steps`` steps.

    Args:
        env: the environment, reset (or mid-episode, continuing from ``observation``).
        act: the policy.
        observation: the current observation, shape ``(n,)``.
        max_steps: the most steps to take.
        learner: an agent that observes every transition and updates after it.
        on_step: called after every step with its index and action.
    """
    violations = 0
    losses: dict[str, float] = {}
    for t in range(max_steps):
        action = act(observation)
        next_observation, _, terminated, truncated, info = env.step(action)
        if info["failure"] == NONFINITE_ACTION:  # refused: no step was taken
            return EpisodePart(observation, t, True, NONFINITE_ACTION, violations, losses, True)
        if learner is not None:
            learner.observe(observation, action, next_observation, terminated)
            losses = learner.update()
        violations += info["violation"]
        if on_step is not None:
            on_step(t, action)
        observation = next_observation
        if terminated or truncated:
            return EpisodePart(
                observation, t + 1, True, info["failure"], violations, losses, terminated
            )
    return EpisodePart(observation, max_steps, False, None, violations, losses)


@dataclass
class TrainingStats:
    """Counts over a training run (all :func:`train` calls with this object).

    Attributes:
        episodes: episodes ended.
        violations: steps whose error left the safety box.
        plant_failures: episodes ended by a plant failure.
        falls: episodes ended by a fall.
        violation_episodes: episodes ended by a violation: terminated by a fall, a plant
            failure (at a reset too), the agent's non-finite action or, where training
            ends episodes on one, by leaving the safety box.
        nonfinite_actions: episodes ended by the agent's non-finite action (the
            agent's numerical failures, counted apart from the plant's).
        plant_warnings: the plant's warnings over the ended episodes and failed resets
            (calls whose result its simulator flagged but used,
            :func:`~benchmark.plants.interface.plant_warnings`); the episode under way
            adds :meth:`warnings_so_far`.
        losses: the last update's losses.
    """

    episodes: int = 0
    violations: int = 0
    plant_failures: int = 0
    falls: int = 0
    violation_episodes: int = 0
    nonfinite_actions: int = 0
    plant_warnings: int = 0
    losses: dict[str, float] = field(default_factory=dict)

    def warnings_so_far(self, env: PlantEnv) -> int:
        """:attr:`plant_warnings` with those of the episode under way on ``env``."""
        return self.plant_warnings + plant_warnings(env.plant)


def start_episode(env: PlantEnv, stats: TrainingStats, seed: int | None = None) -> np.ndarray:
    """Reset ``env`` (with ``seed``, if given) for a training episode; return its first
    observation ``(n,)``.

    A reset that fails with a plant failure is an episode that ended by a plant failure
    (counted in ``stats``), and the next one starts. After
    :data:`MAX_FAILED_RESETS` failed resets in a row no episode can start: a
    RuntimeError, which fails the cell.
    """
    for _ in range(MAX_FAILED_RESETS):
        observation, info = env.reset(seed=seed)
        if info["failure"] is None:
            return observation
        stats.episodes += 1
        stats.plant_failures += 1
        stats.violation_episodes += 1
        stats.plant_warnings += plant_warnings(env.plant)
        seed = None  # the next reset continues the seeded generator
    raise RuntimeError(
        f"{env.plant_spec.name}: {MAX_FAILED_RESETS} resets failed in a row, the last "
        f"with {info['failure']}"
    )


def train(
    env: PlantEnv,
    agent: Agent,
    observation: np.ndarray,
    steps: int,
    stats: TrainingStats,
    progress: Callable[[int], None] | None = None,
    who: str = "the agent",
    on_episode_end: Callable[[int], None] | None = None,
) -> np.ndarray:
    """Train ``agent`` for ``steps`` environment steps, exploring, from ``observation``;
    an ended episode is followed by :func:`start_episode`. Returns the observation to
    continue from (an episode may go on in the next call). A refused non-finite action
    counts against ``steps`` as the step it asked for, so that an agent that only
    returns non-finite actions ends its training.

    Args:
        stats: updated in place.
        progress: called with the steps done, at least every :data:`PROGRESS_EVERY`.
        who: the agent as an action of the wrong shape names it
            (:func:`actions_checked`, which checks every one).
        on_episode_end: called after each ended episode (``stats`` counted, before the
            next reset) with the steps this call has taken.
    """
    act = actions_checked(partial(agent.act, explore=True), who, "act", env.plant_spec.n_action)
    left = steps
    while left > 0:
        part = run_episode(env, act, observation, min(left, PROGRESS_EVERY), learner=agent)
        refused = part.failure == NONFINITE_ACTION
        left -= part.steps + refused
        stats.violations += part.violations
        if part.steps:
            stats.losses = part.losses
        observation = part.observation
        if part.ended:
            stats.episodes += 1
            stats.plant_failures += part.failure not in (None, "fall", NONFINITE_ACTION)
            stats.falls += part.failure == "fall"
            stats.nonfinite_actions += refused
            stats.violation_episodes += part.terminated
            stats.plant_warnings += plant_warnings(env.plant)
            if on_episode_end is not None:
                on_episode_end(steps - left)
            observation = start_episode(env, stats)
        if progress is not None:
            progress(part.steps + refused)
    return observation
