"""A1 robots stepped in lockstep with one vectorised controller tick.

:class:`A1PlantBatch` is the :class:`~benchmark.plants.batched.PlantBatch` that
:func:`~benchmark.plants.batched.open_plant_batch` opens for the A1. A step of at least
:data:`TICK_BATCH_BREAK_EVEN` robots of the stance MPC runs each controller tick of all
of them at once (:class:`~benchmark.plants.a1.tick_batch.TickBatch`; more than
:data:`TICK_BATCH_LARGEST` in near-equal chunks), their physics and
MPC re-plans robot by robot; a step of fewer robots (or of the single-step QP
controller) steps each robot by itself (:meth:`A1Plant.step
<benchmark.plants.a1.adapter.A1Plant.step>`). Both give every robot the same
trajectory, bit for bit (``tests/test_a1_tick_batch.py``), the same failures with the
same reasons, and leave the controllers in the same state.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import mujoco
import numpy as np

from benchmark.errors import PlantFailure
from benchmark.plants.a1.adapter import FAILURE_HEIGHT, FAILURE_TILT, A1Plant
from benchmark.plants.a1.tick_batch import TickBatch
from benchmark.plants.batched import PlantBatch, Rows

TICK_BATCH_BREAK_EVEN = 13
"""The fewest robots whose step runs the vectorised tick: measured (``make perf``,
:func:`~benchmark.perf.a1.a1_tick_break_even`), the batched step of this many robots
takes as long as their steps one by one; fewer step one by one."""

TICK_BATCH_LARGEST = 64
"""The most robots one vectorised tick takes: a step of more runs them in near-equal
chunks, each chunk's whole step before the next's. Measured (``make perf``,
:func:`~benchmark.perf.a1.a1_tick_break_even`), a robot's batched step costs least
near this size; at 108 and 180 robots in one tick it costs more, each robot's MuJoCo
data falling out of the cache between its physics steps."""


class A1PlantBatch(PlantBatch):
    """``N`` :class:`~benchmark.plants.a1.adapter.A1Plant` robots of one spec (module
    docstring).

    Args:
        plants: the robots.
        break_even: the fewest robots a vectorised step takes.
        largest: the most robots one vectorised tick takes (at least ``break_even``).
    """

    def __init__(
        self,
        plants: Sequence[A1Plant],
        break_even: int = TICK_BATCH_BREAK_EVEN,
        largest: int = TICK_BATCH_LARGEST,
    ) -> None:
        super().__init__(plants)
        self.break_even = break_even
        self.largest = max(largest, break_even)
        self._vectorised = self.plants[0].controller.settings.stance == "mpc"

    def step(
        self, rows: Rows, actions: np.ndarray, disturbances: np.ndarray | None = None
    ) -> dict[int, str]:
        """:meth:`PlantBatch.step <benchmark.plants.batched.PlantBatch.step>`, with the
        vectorised tick where ``rows`` are at least :attr:`break_even` robots, in
        near-equal chunks of at most :attr:`largest` robots, each chunk's whole step
        before the next's."""
        indices = list(range(self.size)) if rows is None else rows.tolist()
        if not self._vectorised or len(indices) < self.break_even:
            return super().step(rows, actions, disturbances)
        failures: dict[int, str] = {}
        chunks = -(-len(indices) // self.largest)
        bounds = [len(indices) * k // chunks for k in range(chunks + 1)]
        for start, stop in itertools.pairwise(bounds):
            live: list[int] = []
            residuals = []
            for j in range(start, stop):
                i = indices[j]
                disturbance = None if disturbances is None else disturbances[j]
                try:
                    residuals.append(self.plants[i].begin_step(actions[j], disturbance))
                except PlantFailure as failure:
                    failures[i] = failure.reason
                    continue
                live.append(i)
            if live:
                self._ticks(live, residuals, failures)
        return failures

    def _ticks(self, live: list[int], residuals: list, failures: dict[int, str]) -> None:
        """The ticks and the end of the step of the robots ``live`` (plant indices)."""
        plants = [self.plants[i] for i in live]
        batch = TickBatch([plant.controller for plant in plants], residuals)

        def fail(row: int, reason: str) -> None:
            plants[row].fail()
            failures[live[row]] = reason
            del plants[row], live[row]
            batch.drop(row)

        for _ in range(plants[0].ticks_per_step):
            for plant, rotation in zip(plants, batch.rotations, strict=True):
                mujoco.mj_step1(plant.model, plant.data)
                mujoco.mju_quat2Mat(rotation.reshape(9), plant.data.qpos[3:7])
            batch.gather()
            states = batch.com_states()
            for row in reversed(np.flatnonzero(~walking(states)).tolist()):
                batch.store(row)
                try:
                    plants[row].check_failure(states[row].tolist())
                except PlantFailure as failure:
                    fail(row, failure.reason)
            if not plants:
                return
            for row, reason in sorted(batch.tick().items(), reverse=True):
                fail(row, reason)
            for plant in plants:
                plant.finish_tick()
        for row in range(len(plants)):
            batch.store(row)
        for plant, i in zip(plants, live, strict=True):
            try:
                self.states[i] = plant.end_step()
            except PlantFailure as failure:
                failures[i] = failure.reason


def walking(states: np.ndarray) -> np.ndarray:
    """Which of the CoM ``states`` ``(k, 12)`` pass :meth:`A1Plant.check_failure
    <benchmark.plants.a1.adapter.A1Plant.check_failure>`, ``(k,)`` bool (its sum of the
    state's entries taken in the same order)."""
    total = states[:, 0].copy()
    for column in range(1, states.shape[1]):
        total += states[:, column]
    return (
        (states[:, 2] >= FAILURE_HEIGHT)
        & (np.abs(states[:, 3]) <= FAILURE_TILT)
        & (np.abs(states[:, 4]) <= FAILURE_TILT)
        & np.isfinite(total)
    )
