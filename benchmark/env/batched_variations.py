"""The variations of a batch of episodes, applied to all its episodes at once.

A batch of episodes (:class:`~benchmark.env.batched_env.PlantEnvBatch`) gives each
episode its own copy of every variation (:mod:`benchmark.env.variations`), and applies
each variation to the active episodes at once through a :class:`VariationBatch`
(:func:`batch_variations`): by default a loop over the copies' own hooks, so that each
episode makes the same draws from its own generator as it would alone; the variations
whose hooks are table lookups or draw nothing (the Beta disturbance, pushes, actuator
saturation) are applied as one array operation. A draw made once per run (the Beta
disturbance's ``a, b``) is each copy's own, or, for episodes of one run, the first
episode's (:class:`BetaDisturbanceBatch`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from benchmark.env.beta_table_cache import BetaTableCache
from benchmark.env.variations import (
    ActuatorSaturation,
    BetaDisturbance,
    Push,
    TableDisturbance,
    Variation,
)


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
    was promised fewer steps: :meth:`BetaDisturbance.prepare_reset
    <benchmark.env.variations.BetaDisturbance.prepare_reset>`), so a grid of short
    episodes over many slots holds only the rows it reads; a longer table grows the
    array. A slot's rows past its table are NaN (an episode stepped past its promise
    fails as non-finite, never reads another episode's draws). Each copy keeps its table
    in its row (:meth:`~benchmark.env.variations.TableDisturbance.move_table`: one array
    for a table, not two).

    Attributes:
        period: ``T``, the steps of a whole table (a step ``k`` reads row ``k mod T``).
    """

    def __init__(self, copies: Sequence[TableDisturbance], one_run: bool = False) -> None:
        super().__init__(copies, one_run)
        self.tables: np.ndarray | None = None
        self.period = copies[0].shape[0]

    def started(self, index: int) -> None:
        copy = self.copies[index]
        rows, width = copy.table.shape
        if self.tables is None or rows > self.tables.shape[1]:
            self._grow(rows, width)
        self.tables[index, rows:] = np.nan
        copy.move_table(self.tables[index, :rows])

    def _grow(self, rows: int, width: int) -> None:
        """Make room for tables of ``rows`` rows, keeping the tables held so far."""
        grown = np.full((len(self.copies), rows, width), np.nan)
        if self.tables is not None:
            held = self.tables.shape[1]
            grown[:, :held] = self.tables
            for i, copy in enumerate(self.copies):
                table = getattr(copy, "table", None)
                if table is not None and np.shares_memory(table, self.tables):
                    copy.move_table(grown[i, : len(table)])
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

    def starting(self, index: int, steps: int | None = None) -> None:
        run_ab = self.run_ab if self.one_run else None
        self.copies[index].prepare_reset(steps, self.cache, run_ab)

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
