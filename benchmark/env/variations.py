"""Out-of-distribution variations: seeded, composable changes to a plant and its loop.

A scenario's ``variations`` mapping (schema :class:`VariationConfig`) is turned into a
list of :class:`Variation` objects by :func:`build_variations`. Each variation may act
at five points of the control loop, and the environment calls only the hooks a
variation overrides, so an unused variation costs nothing per step:

* ``reset(rng)``: at every episode start, with the environment's seeded generator;
* ``parameters(rng)``: plant parameters for the coming episode;
* ``action(a)``: the commanded action becomes the applied one (latency, noise, saturation);
* ``observation(e)``: the true state error becomes the observed one (latency, noise);
* ``disturbance(k, out)``: adds disturbance accelerations for step ``k`` into ``out``.

Every random draw comes from the generator handed to ``reset``.

A batch of episodes (:class:`~benchmark.env.batched_env.PlantEnvBatch`) gives each
episode its own copy of every variation, and applies each variation to the active
episodes at once through a :class:`VariationBatch` (:func:`batch_variations`): by
default a loop over the copies' own hooks, so that each episode makes the same draws from
its own generator as it would alone; the variations whose hooks are table lookups or
draw nothing (the Beta disturbance, pushes, actuator saturation) are applied as one
array operation. A draw made once per run (the Beta disturbance's ``a, b``) is each
copy's own, or, for episodes of one run, the first episode's
(:class:`BetaDisturbanceBatch`).
"""

from __future__ import annotations

import math
import pickle
from collections.abc import Callable, Mapping, Sequence

import numpy as np
from pydantic import Field, field_validator

from benchmark.config_file import Pair, Strict, vector_by_name
from benchmark.errors import UserInputError
from benchmark.plants.interface import PlantSpec


class Variation:
    """Base class: override the hooks the variation needs."""

    def reset(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def draws(self) -> bool:
        """Whether the variation takes draws from the episode's generator (at its reset,
        for the parameters or at a step); one that does not say is taken to."""
        return True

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

    def draws(self) -> bool:
        return any(isinstance(value, tuple) for value in self.values.values())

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

    def draws(self) -> bool:
        return self.line.random

    def action(self, action: np.ndarray) -> np.ndarray:
        return self.line(action)


class ObservationLatency(Variation):
    """The agent observes the state error of ``delay`` periods ago."""

    def __init__(self, steps: int, random: bool) -> None:
        self.line = DelayLine(steps, random)

    def reset(self, rng: np.random.Generator) -> None:
        self.line.reset(rng)

    def draws(self) -> bool:
        return self.line.random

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

    def draws(self) -> bool:
        return False

    def action(self, action: np.ndarray) -> np.ndarray:
        return np.clip(action, -self.limit, self.limit)


class BetaDisturbance(Variation):
    """METHOD §3: each step adds ``scale (Beta(a,b) − Beta(a,b))`` to each disturbance
    input, with ``a, b ~ U[ab_low, ab_high]`` drawn once per run (or per episode).
    Draws for a whole episode are made at reset, so a step only reads a row.

    Attributes:
        rows: None, or the steps the coming episode takes at most, when no draw from its
            generator follows this variation's (set by a batch,
            :meth:`BetaDisturbanceBatch.starting`): the table is the difference of two
            tables of Beta draws, the second drawn after the first, so its rows past the
            episode's end are then read by nothing and feed no later draw; they are
            neither drawn nor kept, and the table has ``rows`` rows (at most ``T``). The
            rows read are the same numbers.
        cache: None, or the batch's :class:`BetaTableCache`, from which a table of
            ``rows`` rows is taken where it was drawn before (set by
            :class:`BetaDisturbanceBatch`; an environment alone has none).
    """

    def __init__(
        self,
        scale: float,
        ab_range: tuple[float, float],
        per_episode: bool,
        n_inputs: int,
        episode_steps: int,
    ) -> None:
        self.scale, self.ab_range, self.per_episode = scale, ab_range, per_episode
        self.shape = (episode_steps, n_inputs)
        self.ab: tuple[float, float] | None = None
        self.rows: int | None = None
        self.cache: BetaTableCache | None = None

    def reset(self, rng: np.random.Generator) -> None:
        # Every reset draws (a, b), kept only where they are new: each episode then takes
        # the same draws from its generator, so an episode's start and disturbance depend
        # on its seed alone, not on whether it is the first episode this variation saw.
        low, high = self.ab_range
        ab = (float(rng.uniform(low, high)), float(rng.uniform(low, high)))
        if self.ab is None or self.per_episode:
            self.ab = ab
        a, b = max(self.ab[0], 1e-3), max(self.ab[1], 1e-3)
        if self.rows is None or self.cache is None:
            self.table = self._draw(rng, a, b)
        else:
            self.table = self.cache.table(rng, a, b, self.rows, self._draw)

    def _draw(self, rng: np.random.Generator, a: float, b: float) -> np.ndarray:
        """The episode's table ``(T, d)``, or its first :attr:`rows` rows, drawn from
        ``rng`` (class docstring)."""
        first = rng.beta(a, b, self.shape)
        rows = self.shape[0] if self.rows is None else min(self.rows, self.shape[0])
        if rows == self.shape[0]:
            return self.scale * (first - rng.beta(a, b, self.shape))
        return self.scale * (first[:rows] - rng.beta(a, b, (rows, self.shape[1])))

    def disturbance(self, k: int, out: np.ndarray) -> None:
        out += self.table[k % self.shape[0]]


class BetaTableCache:
    """The Beta disturbance tables a batch has drawn, by what they were drawn from, so that
    an episode started again from the same generator state takes its table instead of
    drawing it anew. In a cell the envelope grid's starts are reset at every checkpoint with
    seeds that depend on neither the agent nor the checkpoint, so from the second checkpoint
    on each start's table is found here.

    Valid because a table is a function of the generator's state before its draws, of
    ``(a, b)`` and of the rows drawn (the scale and shape are those of the batch's copies,
    one variation's): the key is all three. A hit also sets the generator to the state the
    draws would have left it in, so every later draw is the same as without the cache.

    Only short tables are kept (:attr:`BetaDisturbance.rows`: an episode from a given start,
    of a known length, whose generator nothing else draws from), read-only, as long as
    they take at most ``max_bytes``; later tables are drawn and not kept.

    Attributes:
        hits, misses: tables taken from the cache, and drawn by :meth:`table`.
        bytes: the memory the kept tables' numbers take (each adds about 1 kB more: its
            key, its generator state, the array object).
    """

    def __init__(self, max_bytes: int = 32 * 2**20) -> None:
        self.max_bytes = max_bytes
        self._tables: dict[tuple[bytes, float, float, int], tuple[np.ndarray, dict]] = {}
        self.hits = self.misses = self.bytes = 0

    def table(
        self,
        rng: np.random.Generator,
        a: float,
        b: float,
        rows: int,
        draw: Callable[[np.random.Generator, float, float], np.ndarray],
    ) -> np.ndarray:
        """The table of ``rows`` rows (at most ``T``) that ``draw(rng, a, b)`` gives: from
        the cache (read-only), or drawn (and kept if there is room)."""
        key = (pickle.dumps(rng.bit_generator.state), a, b, rows)
        found = self._tables.get(key)
        if found is not None:
            self.hits += 1
            table, after = found
            rng.bit_generator.state = after
            return table
        self.misses += 1
        table = draw(rng, a, b)
        if self.bytes + table.nbytes <= self.max_bytes:
            table.flags.writeable = False
            self._tables[key] = (table, rng.bit_generator.state)
            self.bytes += table.nbytes
        return table


class Push(Variation):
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

    def disturbance(self, k: int, out: np.ndarray) -> None:
        out += self.table[k % self.steps]


class VariationBatch:
    """One variation in ``N`` episodes: its hooks applied to the rows of the active
    episodes at once (module docstring).

    The defaults loop over each episode's own copy, so the draws are those of the copy's
    generator in the order one episode alone would make them. ``rows`` are episode
    indices ``(k,)``; the arrays have one row per entry of ``rows``.

    Attributes:
        copies: each episode's variation object, ``(N,)``.
    """

    def __init__(self, copies: Sequence[Variation], one_run: bool = False) -> None:
        self.copies = list(copies)
        self.one_run = one_run

    def starting(self, index: int, steps: int | None = None) -> None:
        """Episode ``index`` is about to be reset (its copy's ``reset`` runs next).

        ``steps``: the most steps the episode takes, given where no draw from its
        generator follows the copies' resets (:meth:`PlantEnvBatch.reset
        <benchmark.env.batched_env.PlantEnvBatch.reset>` decides); else None."""

    def started(self, index: int) -> None:
        """Episode ``index`` was reset (its copy's ``reset`` has run)."""

    def action(self, rows: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Applied actions ``(k, m)`` for commanded ones."""
        out = np.empty_like(actions, dtype=np.float64)
        for j, i in enumerate(rows.tolist()):
            out[j] = self.copies[i].action(actions[j])
        return out

    def observation(self, rows: np.ndarray, errors: np.ndarray) -> np.ndarray:
        """Observed errors ``(k, n)`` for true ones."""
        out = np.empty_like(errors, dtype=np.float64)
        for j, i in enumerate(rows.tolist()):
            out[j] = self.copies[i].observation(errors[j])
        return out

    def disturbance(self, rows: np.ndarray, steps: np.ndarray, out: np.ndarray) -> None:
        """Add each episode's disturbance at its step ``steps[j]`` into ``out`` ``(k, d)``."""
        for j, i in enumerate(rows.tolist()):
            self.copies[i].disturbance(int(steps[j]), out[j])


class DisturbanceTableBatch(VariationBatch):
    """:class:`BetaDisturbance` or :class:`Push` in ``N`` episodes: every episode's table
    (drawn by its copy at its reset) in one array ``(N, R, d)``, read for all rows at once.

    ``R`` is the most rows a table has had so far (``T``, or fewer where every episode
    was short: :attr:`BetaDisturbance.rows`), so a grid of short episodes over many slots
    holds only the rows it reads; a longer table grows the array. A slot's rows past its
    table are NaN (an episode stepped past its promise fails as non-finite, never reads
    another episode's draws). Each copy's ``table`` is a view of its row (one array for a
    table, not two).

    Attributes:
        period: ``T``, the steps of a whole table (a step ``k`` reads row ``k mod T``).
    """

    def __init__(self, copies: Sequence[BetaDisturbance | Push], one_run: bool = False) -> None:
        super().__init__(copies, one_run)
        self.tables: np.ndarray | None = None
        self.period = copies[0].shape[0]

    def started(self, index: int) -> None:
        copy = self.copies[index]
        rows, width = copy.table.shape
        if self.tables is None or rows > self.tables.shape[1]:
            self._grow(rows, width)
        self.tables[index, :rows] = copy.table
        self.tables[index, rows:] = np.nan
        copy.table = self.tables[index, :rows]

    def _grow(self, rows: int, width: int) -> None:
        """Make room for tables of ``rows`` rows, keeping the tables held so far."""
        grown = np.full((len(self.copies), rows, width), np.nan)
        if self.tables is not None:
            held = self.tables.shape[1]
            grown[:, :held] = self.tables
            for i, copy in enumerate(self.copies):
                table = getattr(copy, "table", None)
                if table is not None and np.shares_memory(table, self.tables):
                    copy.table = grown[i, : len(table)]
        self.tables = grown

    def disturbance(self, rows: np.ndarray, steps: np.ndarray, out: np.ndarray) -> None:
        out += self.tables[rows, steps % self.period]


class BetaDisturbanceBatch(DisturbanceTableBatch):
    """:class:`BetaDisturbance` in ``N`` episodes. With ``one_run`` the episodes are one
    run's, as one environment runs them one after another: ``(a, b)``, drawn once per
    run (unless ``per_episode``), are those of the batch's first episode, for every
    copy; without it each copy is a run of its own. The copies share one
    :class:`BetaTableCache` (:attr:`cache`), which lives as long as the batch: a table
    drawn for a short episode is taken from it when the same episode starts again."""

    def __init__(self, copies: Sequence[BetaDisturbance], one_run: bool = False) -> None:
        super().__init__(copies, one_run)
        self.run_ab: tuple[float, float] | None = None
        self.cache = BetaTableCache()
        for copy in self.copies:
            copy.cache = self.cache

    def starting(self, index: int, steps: int | None = None) -> None:
        copy = self.copies[index]
        copy.rows = steps
        if self.one_run and self.run_ab is not None:
            copy.ab = self.run_ab

    def started(self, index: int) -> None:
        super().started(index)
        if self.one_run and self.run_ab is None:
            self.run_ab = self.copies[index].ab


class SaturationBatch(VariationBatch):
    """:class:`ActuatorSaturation` in ``N`` episodes: one clip of all rows (it draws
    nothing and keeps no state; the copies, of one condition, have one limit)."""

    def __init__(self, copies: Sequence[ActuatorSaturation], one_run: bool = False) -> None:
        super().__init__(copies, one_run)
        if any(not np.array_equal(c.limit, copies[0].limit) for c in copies):
            raise ValueError("copies of one saturation, with one limit")

    def action(self, rows: np.ndarray, actions: np.ndarray) -> np.ndarray:
        limit = self.copies[0].limit
        return np.clip(actions, -limit, limit)


BATCHED: dict[type[Variation], type[VariationBatch]] = {
    BetaDisturbance: BetaDisturbanceBatch,
    Push: DisturbanceTableBatch,
    ActuatorSaturation: SaturationBatch,
}
"""The variations applied by one array operation; every other one loops over its copies."""


def batch_variations(copies: Sequence[Variation], one_run: bool = False) -> VariationBatch:
    """The :class:`VariationBatch` of ``N`` copies of one variation (each episode's own);
    ``one_run``: the episodes are one run's (:class:`BetaDisturbanceBatch`)."""
    kinds = {type(c) for c in copies}
    if len(kinds) != 1:
        raise ValueError(f"copies of one variation, not of {sorted(k.__name__ for k in kinds)}")
    return BATCHED.get(type(copies[0]), VariationBatch)(copies, one_run)


Range = Pair


def _non_negative(value: float | dict[str, float], finite: bool) -> float | dict[str, float]:
    """``value`` (one number, or numbers by name) if every number is ≥ 0 (and finite if
    ``finite``), else a ValueError naming the first that is not."""
    items = value.items() if isinstance(value, dict) else [("", value)]
    for name, number in items:
        if not (number >= 0 and (math.isfinite(number) or not finite)):
            where = f" for {name!r}" if name else ""
            kind = "a finite number >= 0" if finite else "a number >= 0"
            raise ValueError(f"{kind}{where} (found {number})")
    return value


class LatencyConfig(Strict):
    steps: int = Field(ge=0, description="control periods of delay (the maximum if random)")
    random: bool = Field(False, description="draw the delay from 0..steps at every step")


class NoiseConfig(Strict):
    std: float | dict[str, float] = Field(
        description="std (>= 0), one number or by variable name (0 for the names left out)"
    )

    @field_validator("std")
    @classmethod
    def _check(cls, std: float | dict[str, float]) -> float | dict[str, float]:
        return _non_negative(std, finite=True)


class SaturationConfig(Strict):
    limit: float | dict[str, float] = Field(
        description="|action| limit (>= 0), one number or by action name (the actions left "
        "out are not limited)"
    )

    @field_validator("limit")
    @classmethod
    def _check(cls, limit: float | dict[str, float]) -> float | dict[str, float]:
        return _non_negative(limit, finite=False)


class BetaConfig(Strict):
    scale: float = 2.0
    ab_range: Range = (0.0, 11.0)
    per_episode: bool = False


class PushConfig(Strict):
    magnitude: float | dict[str, float]
    duration_steps: int = Field(1, ge=1)
    rate_hz: float = Field(gt=0)


class VariationConfig(Strict):
    """The ``variations`` mapping of a scenario condition."""

    parameters: dict[str, float | Range] = Field(
        {},
        description="plant parameters: a value, or [low, high] drawn uniformly per episode; "
        "checked against the ranges of the plant file",
    )
    actuation_latency: LatencyConfig | None = None
    observation_latency: LatencyConfig | None = None
    observation_noise: NoiseConfig | None = None
    actuator_noise: NoiseConfig | None = None
    actuator_saturation: SaturationConfig | None = None
    beta_disturbance: BetaConfig | None = None
    push: PushConfig | None = None

    @field_validator("parameters")
    @classmethod
    def _check_parameters(cls, parameters: dict[str, float | Range]) -> dict[str, float | Range]:
        for name, value in parameters.items():
            bounds = value if isinstance(value, tuple) else (value,)
            if not all(math.isfinite(v) for v in bounds):
                raise ValueError(f"finite numbers for parameter {name!r} (found {value})")
            if isinstance(value, tuple) and not value[0] <= value[1]:
                raise ValueError(f"[low, high] with low <= high for parameter {name!r}")
        return parameters


def build_variations(
    config: VariationConfig, spec: PlantSpec, episode_steps: int, source: str = "scenario"
) -> list[Variation]:
    """The variations a condition asks for, checked against the plant's interface and
    against ``episode_steps`` (a latency of at most that many steps)."""
    out: list[Variation] = []
    params: dict[str, float | Range] = dict(config.parameters)
    spec.check_parameters(params, source, "variations.parameters")
    if params:
        out.append(PlantParameters(params))
    for name in ("actuation_latency", "observation_latency"):
        latency = getattr(config, name)
        if latency is not None and latency.steps > episode_steps:
            raise UserInputError(
                source,
                field=f"variations.{name}.steps",
                found=latency.steps,
                expected=f"at most the episode's {episode_steps} steps (a longer delay "
                "never shows the episode's later values; its line holds steps + 1 of them)",
            )
    if config.actuation_latency and config.actuation_latency.steps > 0:
        out.append(
            ActuationLatency(config.actuation_latency.steps, config.actuation_latency.random)
        )
    if config.observation_latency and config.observation_latency.steps > 0:
        lat = config.observation_latency
        out.append(ObservationLatency(lat.steps, lat.random))
    if config.actuator_saturation:
        limit = vector_by_name(
            config.actuator_saturation.limit,
            spec.action_names,
            math.inf,
            source,
            "variations.actuator_saturation.limit",
        )
        out.append(ActuatorSaturation(limit))
    if config.actuator_noise:
        std = vector_by_name(
            config.actuator_noise.std,
            spec.action_names,
            0.0,
            source,
            "variations.actuator_noise.std",
        )
        out.append(ActuatorNoise(std))
    if config.observation_noise:
        std = vector_by_name(
            config.observation_noise.std,
            spec.state_names,
            0.0,
            source,
            "variations.observation_noise.std",
        )
        out.append(ObservationNoise(std))
    needs_inputs = config.beta_disturbance or config.push
    if needs_inputs and not spec.disturbance_names:
        raise UserInputError(
            source,
            field="variations",
            found="a disturbance",
            expected=f"a plant with disturbance inputs ({spec.name} has none)",
        )
    if config.beta_disturbance:
        b = config.beta_disturbance
        out.append(
            BetaDisturbance(
                b.scale, b.ab_range, b.per_episode, len(spec.disturbance_names), episode_steps
            )
        )
    if config.push:
        mag = vector_by_name(
            config.push.magnitude, spec.disturbance_names, 0.0, source, "variations.push.magnitude"
        )
        out.append(
            Push(
                mag,
                config.push.duration_steps,
                config.push.rate_hz,
                spec.control_period,
                episode_steps,
            )
        )
    return out
