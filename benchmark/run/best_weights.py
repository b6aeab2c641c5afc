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
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from benchmark.env.plant_env import PlantEnv
from benchmark.run.episode import BatchPolicy, TrainingStats, run_episode, start_episode
from benchmark.scenario_file import BestWeights, PoleTipScore

if TYPE_CHECKING:
    from agents.api import Agent

SELECTION_STREAM = 11
"""Second word of the selection episodes' reset seed ``SeedSequence([seed, 11])``."""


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
    """

    env: PlantEnv
    option: BestWeights
    seed: int
    episode_steps: int
    rule: MovingAverageRule = field(init=False)
    state: bytes | None = None
    selected_step: int | None = None
    scores: list[tuple[int, float]] = field(default_factory=list)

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

        def act(obs: np.ndarray) -> np.ndarray:
            errors.append(np.array(self.env.error, dtype=np.float64))
            return act_batch(obs[None])[0]

        run_episode(self.env, act, observation, self.episode_steps)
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
