"""The authors' ``_best`` weights: weights selected during training by a moving average
of a selection episode's score (HP-CAO/phy_rl, ``CartpoleDDPG.train``).

Every ``every_episodes`` ended training episodes, the last weights run one selection
episode without exploration, from a random reset of an environment of their own (the
training condition, its own seeded generator: the training's draws do not change).
Its score is the mean over the episode's ``episode_steps`` steps of the step score
:func:`pole_tip_scores` of the error before each step; an episode that ends early (a
fall) scores 0 on the steps it did not take (theirs simulate on past the fall, where the
tip is far from upright and a step scores near 0: ``exp(-5 d)`` is 0.0067 at ``d`` = 1 m).
The moving average ``m ← smoothing · m + (1 − smoothing) · score``, from 0, selects the
weights (the agent's ``save``) whenever it exceeds its best so far, from 0
(:class:`MovingAverageRule`).

The selected weights are evaluated on a new agent of the cell after its ``load``; first
:func:`round_trip_checked` holds that agent, after ``load`` of what the last weights'
``save`` wrote, to the last weights' actions, so that an agent whose ``save`` and
``load`` do not carry its learned state (a learner that keeps :class:`~agents.api.Agent`'s
default) fails its cell rather than giving ``_best`` rows of other weights.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from agents.api import Agent
from benchmark.env.plant_env import PlantEnv
from benchmark.run.episode import BatchPolicy, TrainingStats, run_episode, start_episode
from benchmark.scenario_file import BestWeights, PoleTipScore

SELECTION_STREAM = 11
"""Second word of the selection episodes' reset seed ``SeedSequence([seed, 11])``."""

PROBE_ROWS = 16
"""Observations (at most) on which :func:`round_trip_checked` compares two agents."""


def pole_tip_scores(errors: np.ndarray, names: tuple[str, ...], score: PoleTipScore) -> np.ndarray:
    """Per step, ``exp(-decay · d)`` of errors ``(T, n)`` (``names`` their states): ``d``
    (m) from the tip at ``(p + l sin θ, l cos θ)`` to the upright tip ``(0, l)``; ``(T,)``."""
    p = errors[:, names.index(score.position)]
    theta = errors[:, names.index(score.angle)]
    length = score.length
    distance = np.hypot(p + length * np.sin(theta), length * np.cos(theta) - length)
    return np.exp(-score.decay * distance)


@dataclass
class MovingAverageRule:
    """``m ← smoothing · m + (1 − smoothing) · score`` from ``m = 0``; a score selects
    when ``m`` then exceeds the best ``m`` so far (from 0)."""

    smoothing: float
    average: float = 0.0
    best: float = 0.0

    def selects(self, score: float) -> bool:
        """Update the average with ``score``; whether it selects the weights."""
        self.average = self.smoothing * self.average + (1.0 - self.smoothing) * score
        if self.average > self.best:
            self.best = self.average
            return True
        return False


@dataclass
class WeightSelection:
    """One cell's selection: its environment, rule, the selected agent state (bytes of
    the agent's ``save``) and the record of every selection episode.

    Attributes:
        env: the selection episodes' environment (the caller closes it).
        option: the scenario's ``evaluation.best_weights``.
        seed: the cell's seed.
        episode_steps: steps of a selection episode (the training episode's).
        observations: the last selection episode's observations ``(T, n)``, or None
            before the first.
    """

    env: PlantEnv
    option: BestWeights
    seed: int
    episode_steps: int
    rule: MovingAverageRule = field(init=False)
    state: bytes | None = None
    selected_step: int | None = None
    scores: list[tuple[int, float]] = field(default_factory=list)
    observations: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.rule = MovingAverageRule(self.option.smoothing)
        self._reset_seed: int | None = int(
            np.random.SeedSequence([self.seed, SELECTION_STREAM]).generate_state(1)[0]
        )

    def episode_ended(self, agent: Agent, act_batch: BatchPolicy, step: int, episodes: int) -> None:
        """After training episode ``episodes`` ended at training step ``step``: a
        selection episode if one is due, and the weights kept if the rule selects them."""
        if episodes % self.option.every_episodes:
            return
        score = self.episode_score(act_batch)
        self.scores.append((step, score))
        if self.rule.selects(score):
            self.state = saved_state(agent)
            self.selected_step = step

    def episode_score(self, act_batch: BatchPolicy) -> float:
        """One selection episode's score (module docstring)."""
        observation = start_episode(self.env, TrainingStats(), seed=self._reset_seed)
        self._reset_seed = None  # the next reset continues the seeded generator
        errors: list[np.ndarray] = []
        observations: list[np.ndarray] = []

        def act(obs: np.ndarray) -> np.ndarray:
            errors.append(np.array(self.env.error, dtype=np.float64))
            observations.append(np.array(obs, dtype=np.float64))
            return act_batch(obs[None])[0]

        run_episode(self.env, act, observation, self.episode_steps)
        self.observations = np.stack(observations)
        names = self.env.plant_spec.state_names
        scores = pole_tip_scores(np.array(errors).reshape(-1, len(names)), names, self.option.score)
        return float(scores.sum() / self.episode_steps)

    def record(self) -> dict:
        """What the cell's summary records: the selected step (None: no selection
        episode was due, and the last weights stand for the best), the rule's best
        average and every selection episode's training step and score."""
        return {
            "selected_step": self.selected_step,
            "best_average": self.rule.best,
            "scores": [[step, score] for step, score in self.scores],
        }


def probe_observations(selection: WeightSelection, observation: np.ndarray) -> np.ndarray:
    """Up to :data:`PROBE_ROWS` observations ``(k, n)`` spread over the last selection
    episode, or ``observation`` ``(n,)`` alone where none ran."""
    if selection.observations is None:
        return observation[None]
    rows = selection.observations
    return rows[np.unique(np.linspace(0, len(rows) - 1, PROBE_ROWS).astype(int))]


def probe_actions(agent: Agent, act_batch: BatchPolicy, observations: np.ndarray) -> np.ndarray:
    """The actions ``(k, m)`` that ``act_batch`` (``agent``'s, without exploration) takes
    on ``observations`` ``(k, n)``, each row the first step of an episode of its own slot."""
    slots = np.arange(len(observations))
    for slot in slots:
        agent.start_episode(int(slot))
    return np.asarray(act_batch(observations, slots=slots))


def round_trip_checked(
    agent: Agent,
    fresh: Agent,
    act_batch: Callable[[Agent], BatchPolicy],
    observations: np.ndarray,
    who: str,
) -> Agent:
    """``fresh`` (a new agent of ``agent``'s cell) after ``load`` of what ``agent.save``
    writes, checked to act as ``agent`` does on ``observations`` ``(k, n)``
    (:func:`probe_actions` with ``act_batch(agent)``, to the bit); ``who`` names the
    agent in the error.

    Raises:
        RuntimeError: the actions differ: the agent's ``save`` and ``load`` do not carry
            what it acts on (its ``_best`` rows would be of other weights).
    """
    loaded(fresh, saved_state(agent))
    expected = probe_actions(agent, act_batch(agent), observations)
    found = probe_actions(fresh, act_batch(fresh), observations)
    if np.array_equal(expected, found, equal_nan=True):
        return fresh
    keeps_default = type(agent).save is Agent.save or type(agent).load is Agent.load
    raise RuntimeError(
        f"{who}: its save and load do not round-trip, so its best weights cannot be "
        f"evaluated: a new agent after load of what save wrote acts otherwise than the "
        f"saved one (act_batch without exploration, on {len(observations)} observations "
        f"of its training; largest difference {float(np.max(np.abs(expected - found))):g})"
        + (
            "; its class keeps Agent's default save and load, which keep only its name "
            "and options, not what it learned"
            if keeps_default
            else ""
        )
    )


def saved_state(agent: Agent) -> bytes:
    """The bytes ``agent.save`` writes."""
    with tempfile.TemporaryDirectory() as tmp:
        agent.save(Path(tmp) / "agent")
        return (Path(tmp) / "agent").read_bytes()


def loaded(agent: Agent, state: bytes) -> Agent:
    """``agent`` after ``agent.load`` of ``state`` (bytes of a ``save``)."""
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "agent").write_bytes(state)
        agent.load(Path(tmp) / "agent")
    return agent
