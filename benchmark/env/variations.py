"""Out-of-distribution variations: seeded, composable changes to a plant and its loop,
each one episode's (per run, one environment's).

A scenario's ``variations`` mapping is built into these objects, checked against the
plant, by :func:`~benchmark.env.variation_config.build_variations`; a scenario keeps
them as a :class:`VariationSet`, of which every environment takes its own copies. Each
variation may act at five points of the control loop, and the environment calls only the
hooks a variation overrides, so an unused variation costs nothing per step:

* ``reset(rng)``: at every episode start, with the environment's seeded generator;
* ``parameters(rng)``: plant parameters for the coming episode;
* ``action(a)``: the commanded action becomes the applied one (latency, noise, saturation);
* ``observation(e)``: the true state error becomes the observed one (latency, noise);
* ``disturbance(k, out)``: adds disturbance accelerations for step ``k`` into ``out``.

Every random draw comes from the generator handed to ``reset``. A batch of episodes
applies each variation to all its episodes at once through its batched form
(:mod:`benchmark.env.batched_variations`).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from benchmark.env.beta_table_cache import BetaTableCache


class Variation:
    """Base class: override the hooks the variation needs."""

    def reset(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def parameters(self, rng: np.random.Generator) -> dict[str, float]:
        return {}

    def action(self, action: np.ndarray) -> np.ndarray:
        return action

    def observation(self, error: np.ndarray) -> np.ndarray:
        return error

    def disturbance(self, k: int, out: np.ndarray) -> None:
        return None


def overrides(variation: Variation, hook: str) -> bool:
    """Whether ``variation`` replaces the base class's ``hook``."""
    return getattr(type(variation), hook) is not getattr(Variation, hook)


class PlantParameters(Variation):
    """Plant parameters per episode: a fixed value, or ``[low, high]`` drawn uniformly."""

    def __init__(self, values: Mapping[str, float | tuple[float, float]]) -> None:
        self.values = dict(values)

    def parameters(self, rng: np.random.Generator) -> dict[str, float]:
        out = {}
        for name, value in self.values.items():
            out[name] = float(rng.uniform(*value)) if isinstance(value, tuple) else float(value)
        return out


class DelayLine:
    """A delay of ``steps`` control periods, fixed or drawn from 0..steps at every step.

    The line starts filled with the first value it sees in an episode."""

    def __init__(self, steps: int, random: bool) -> None:
        self.steps, self.random = steps, random

    def reset(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self._buf: np.ndarray | None = None
        self._k = 0

    def __call__(self, value: np.ndarray) -> np.ndarray:
        size = self.steps + 1
        if self._buf is None:
            self._buf = np.repeat(np.asarray(value, dtype=np.float64)[None, :], size, axis=0)
        slot = self._k % size
        self._buf[slot] = value
        delay = int(self.rng.integers(0, size)) if self.random else self.steps
        self._k += 1
        return self._buf[(slot - delay) % size].copy()


class ActuationLatency(Variation):
    """The plant applies the action commanded ``delay`` periods ago."""

    def __init__(self, steps: int, random: bool) -> None:
        self.line = DelayLine(steps, random)

    def reset(self, rng: np.random.Generator) -> None:
        self.line.reset(rng)

    def action(self, action: np.ndarray) -> np.ndarray:
        return self.line(action)


class ObservationLatency(Variation):
    """The agent observes the state error of ``delay`` periods ago."""

    def __init__(self, steps: int, random: bool) -> None:
        self.line = DelayLine(steps, random)

    def reset(self, rng: np.random.Generator) -> None:
        self.line.reset(rng)

    def observation(self, error: np.ndarray) -> np.ndarray:
        return self.line(error)


class ObservationNoise(Variation):
    """Gaussian noise on the observed error; ``std`` has shape ``(n,)``."""

    def __init__(self, std: np.ndarray) -> None:
        self.std = std

    def observation(self, error: np.ndarray) -> np.ndarray:
        return error + self.std * self.rng.standard_normal(self.std.shape)


class ActuatorNoise(Variation):
    """Gaussian noise on the applied action; ``std`` has shape ``(m,)``."""

    def __init__(self, std: np.ndarray) -> None:
        self.std = std

    def action(self, action: np.ndarray) -> np.ndarray:
        return action + self.std * self.rng.standard_normal(self.std.shape)


class ActuatorSaturation(Variation):
    """An actuator weaker than its nominal range: the action is clipped to ``±limit``."""

    def __init__(self, limit: np.ndarray) -> None:
        self.limit = limit

    def action(self, action: np.ndarray) -> np.ndarray:
        return np.clip(action, -self.limit, self.limit)


class TableDisturbance(Variation):
    """A disturbance read from a table that each reset draws: step ``k`` adds row
    ``k mod T`` of :attr:`table` to the disturbance inputs.

    Attributes:
        shape: ``(T, d)``: the episode's steps and the disturbance inputs.
        table: the episode's table ``(R, d)``, ``R ≤ T`` rows (after a reset).
    """

    shape: tuple[int, int]
    table: np.ndarray

    def disturbance(self, k: int, out: np.ndarray) -> None:
        out += self.table[k % self.shape[0]]

    def move_table(self, into: np.ndarray) -> None:
        """Keep the episode's table in ``into`` (an array of its shape, such as a batch's
        row of every episode's table) and read it from there."""
        into[...] = self.table
        self.table = into


BETA_LAWS = ("independent", "authors")
"""The laws of :class:`BetaDisturbance` (its class docstring)."""
AUTHORS_BETA_SEED = 1
"""The seed of the generator the authors' law makes afresh at every step."""


class BetaDisturbance(TableDisturbance):
    """A disturbance of Beta draws added to each disturbance input at every step, by one
    of two laws (:data:`BETA_LAWS`):

    * ``"independent"`` (METHOD §3): step ``k`` adds ``scale (B1 − B2)`` to each input,
      ``B1, B2 ~ Beta(a, b)`` independent at every step and input, with
      ``a, b ~ U[ab_low, ab_high]`` drawn once per run (or per episode);
    * ``"authors"`` (the authors' code, ``get_unk_unk_dis``): ``a, b ~ U[ab_low,
      ab_high]`` drawn anew at every step, and the Beta draws of that step are the first
      ``2d`` draws of Beta(a, b) from a generator made afresh with seed
      :data:`AUTHORS_BETA_SEED`: input ``j`` adds ``scale (B_{2j+1} − B_{2j})``. So a
      step's disturbance is a function of its ``(a, b)`` alone, and its inputs are
      correlated.

    The draws of an episode come from its own table generator (``default_rng`` of two
    64-bit integers that the episode's generator draws at reset, after ``(a, b)`` for the
    independent law), row after row (step ``k``'s numbers are the generator's ``k``-th
    ``2d``, or for the authors' law its ``k``-th ``(a, b)``). So the first rows of
    a table are the same numbers whatever its length, and no other draw depends on its
    length: at reset the table is drawn as far as the episode goes, its ``rows``
    (:meth:`prepare_reset`; without them the whole ``T``), and a step only reads a row.
    Such a table is taken from the batch's :class:`BetaTableCache` where it was drawn
    before.

    Attributes:
        ab: the ``(a, b)`` of the independent law in use (None before the first reset,
            and for the authors' law).
        rows, cache: the coming reset's rows and cache (:meth:`prepare_reset`; None:
            the whole table, drawn).
    """

    def __init__(
        self,
        scale: float,
        ab_range: tuple[float, float],
        per_episode: bool,
        n_inputs: int,
        episode_steps: int,
        law: str = "independent",
    ) -> None:
        if law not in BETA_LAWS:
            raise ValueError(f"a Beta law of {BETA_LAWS}, not {law!r}")
        self.scale, self.ab_range, self.per_episode = scale, ab_range, per_episode
        self.law = law
        self.shape = (episode_steps, n_inputs)
        self.ab: tuple[float, float] | None = None
        self.rows: int | None = None
        self.cache: BetaTableCache | None = None
        self._fixed = np.random.default_rng(AUTHORS_BETA_SEED)
        self._fixed_state = self._fixed.bit_generator.state

    def prepare_reset(
        self,
        rows: int | None,
        cache: BetaTableCache | None,
        run_ab: tuple[float, float] | None = None,
    ) -> None:
        """What a batch knows before the next :meth:`reset`: the most ``rows`` the coming
        episode reads (None: all ``T``), the ``cache`` its tables are kept in (None:
        none), and ``run_ab``, the run's ``(a, b)`` where the batch's episodes are one
        run's and its first episode has drawn them (None: this copy's own)."""
        self.rows, self.cache = rows, cache
        if run_ab is not None:
            self.ab = run_ab

    def reset(self, rng: np.random.Generator) -> None:
        rows = self.shape[0] if self.rows is None else min(self.rows, self.shape[0])
        if self.law == "independent":
            # Every reset draws (a, b), kept only where they are new: each episode then
            # takes the same draws from its generator, so an episode's start and
            # disturbance depend on its seed alone, not on whether it is the first
            # episode this variation saw.
            # low + width U is rng.uniform(low, high)'s number, at half its cost
            low, high = self.ab_range
            ab = (low + (high - low) * rng.random(), low + (high - low) * rng.random())
            if self.ab is None or self.per_episode:
                self.ab = ab
            a, b = max(self.ab[0], 1e-3), max(self.ab[1], 1e-3)
        else:
            a = b = 0.0
        # the two 64-bit integers of rng.integers(2**64, size=2, dtype=np.uint64), for a
        # tenth of its cost
        seed = tuple(rng.bit_generator.random_raw(2).tolist())

        def draw() -> np.ndarray:
            table_rng = np.random.default_rng(seed)
            if self.law == "independent":
                return self._independent(table_rng, a, b, rows)
            return self._authors(table_rng, rows)

        if self.cache is None or self.rows is None:
            self.table = draw()
        else:
            self.table = self.cache.table((self.law, seed, a, b, rows), draw)

    def _independent(self, rng: np.random.Generator, a: float, b: float, rows: int) -> np.ndarray:
        """``rows`` rows ``(rows, d)`` of the independent law: each row's ``2d`` draws,
        ``B1`` then ``B2`` of every input, in turn."""
        pairs = rng.beta(a, b, (rows, 2, self.shape[1]))
        return self.scale * (pairs[:, 0] - pairs[:, 1])

    def _authors(self, rng: np.random.Generator, rows: int) -> np.ndarray:
        """``rows`` rows ``(rows, d)`` of the authors' law: each row's ``(a, b)`` from
        ``rng``, then its Beta draws from the fixed generator, made afresh."""
        low, high = self.ab_range
        ab = low + (high - low) * rng.random((rows, 2))
        ab = np.maximum(ab, np.finfo(np.float64).tiny)  # Beta(0, b) is undefined
        fixed, state, size = self._fixed.bit_generator, self._fixed_state, 2 * self.shape[1]
        beta, steps = self._fixed.beta, []
        for a, b in ab.tolist():
            fixed.state = state
            steps.append(beta(a, b, size))
        draws = np.array(steps).reshape(rows, size)
        return self.scale * (draws[:, 1::2] - draws[:, ::2])


class Push(TableDisturbance):
    """Push impulses: at a rate of ``rate_hz`` (Poisson), a push of ``magnitude``
    (shape ``(d,)``, in the disturbance inputs' units, random sign) lasting
    ``duration_steps`` control periods."""

    def __init__(
        self,
        magnitude: np.ndarray,
        duration_steps: int,
        rate_hz: float,
        control_period: float,
        episode_steps: int,
    ) -> None:
        self.magnitude, self.duration = magnitude, duration_steps
        self.p = 1.0 - np.exp(-rate_hz * control_period)
        self.steps = episode_steps
        self.shape = (episode_steps, magnitude.size)

    def reset(self, rng: np.random.Generator) -> None:
        starts = rng.random(self.steps) < self.p
        signs = rng.choice([-1.0, 1.0], size=self.steps)
        self.table = np.zeros((self.steps, self.magnitude.size))
        for k in np.flatnonzero(starts):
            self.table[k : k + self.duration] += signs[k] * self.magnitude


@dataclass(frozen=True)
class VariationSet:
    """One condition's variations, built and checked against the plant once
    (:func:`~benchmark.env.variation_config.build_variations`): prototypes that no
    episode runs on. An environment runs on its own :meth:`copies`, since a variation
    keeps its run's state (its generator, the Beta disturbance's ``(a, b)``)."""

    prototypes: tuple[Variation, ...] = ()

    def copies(self) -> list[Variation]:
        """Fresh copies of the variations, as built."""
        return copy.deepcopy(list(self.prototypes))
