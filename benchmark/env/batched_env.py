"""The control loop: ``N`` episode slots of one plant, task and condition, stepped in
lockstep on one batched plant (:mod:`benchmark.plants.batched`). Written once:
:class:`~benchmark.env.plant_env.PlantEnv` is this loop with one slot, behind
Gymnasium's API, and :class:`~benchmark.env.vector_env.PlantVectorEnv` with ``N``.

Each slot ``i`` is an :class:`~benchmark.env.episode_slot.EpisodeSlot` over instance
``i`` of the batch, with its own copy of the variations: :meth:`PlantEnvBatch.reset` is
that slot's reset (its seeded generator, its variation draws, its parameters and set
point, its start), so an episode starts exactly as it would alone.
:meth:`PlantEnvBatch.step` steps the slots ``rows`` at once: a non-finite action
refused, the action and disturbance variations
(:class:`~benchmark.env.batched_variations.VariationBatch`), one batched plant step, then
one compiled call for the rows' step counts, errors, classification, rewards, violations
and endings (:class:`~benchmark.plants.task_kernel.Settle`, the kernel that
:meth:`TaskSpec.classify <benchmark.plants.task.TaskSpec.classify>` calls), the failures'
reasons, then the observation variations (:meth:`PlantEnvBatch.step_alone`: the same
step of a batch of one slot, as Gymnasium's ``Env.step`` returns it). Its outcomes are
those of the module docstring of :mod:`benchmark.env.plant_env`, for each row; the draws
are each slot's own, in the order one slot alone would make them, so a slot gives the
same episode, bit for bit, as the same slot stepped alone (``tests/test_batched_env.py``).
Slots not in ``rows`` (ended episodes, or slots waiting for a start) do not step.

The slots are independent environments (the vector environment), or, with ``one_run``,
the episodes of one environment's run (evaluation): a draw made once per run, which one
environment makes at its first reset, is then the batch's first episode's in every slot,
so that the episodes are those of one :class:`PlantEnv` running them one after another.

The current errors and step counts are the batch's arrays (:attr:`PlantEnvBatch.errors`,
:attr:`PlantEnvBatch.steps`); a slot keeps what its last reset set.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from benchmark.env.batched_variations import batch_variations
from benchmark.env.episode_slot import EpisodeSlot
from benchmark.env.variation_config import VariationConfig, build_variations
from benchmark.env.variations import Variation, overrides
from benchmark.errors import NONFINITE_ACTION
from benchmark.plants.batched import PlantBatch, open_plant_batch
from benchmark.plants.interface import PlantSpec
from benchmark.plants.plant_file import PlantDefinition, load_plant_definition
from benchmark.plants.task import TaskSpec
from benchmark.plants.task_kernel import ENDED_FAILED, ENDED_UNBOUNDED, Settle


class BatchStep(NamedTuple):
    """What one :meth:`PlantEnvBatch.step` gives for its ``k`` rows.

    Attributes:
        observations: ``(k, n)``, as :meth:`PlantEnv.step <benchmark.env.plant_env.PlantEnv.step>`
            returns them.
        rewards: ``(k,)``: 1 for a step that ends inside the safety box, else 0.
        terminated, truncated: ``(k,)`` bool.
        violations: ``(k,)`` bool, ``info["violation"]``.
        failures: ``(k,)`` ``info["failure"]``: None, ``"fall"``, the plant's reason, or
            :data:`~benchmark.errors.NONFINITE_ACTION`.
        refused: ``(k,)`` bool: the row's action was not finite, so its step was not
            taken: its episode ended by the agent's failure.
    """

    observations: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    violations: np.ndarray
    failures: list[str | None]
    refused: np.ndarray


class PlantEnvBatch:
    """``size`` episode slots of one plant, task and condition (module docstring).

    Args:
        definition: a plant definition, or the name or path of a plant file.
        variations: the condition's variations: their schema's mapping (checked against
            the plant, :func:`~benchmark.env.variations.build_variations`, once), or
            objects; every slot gets a deep copy of them.
        size: the number of slots ``N``.
        terminate_on_violation: end an episode at its first safety violation.
        episode_steps: steps before truncation (default: the task's).
        one_run: the slots run the episodes of one run, as one environment runs them one
            after another (evaluation): a draw made once per run (the Beta
            disturbance's ``a, b``) is the batch's first episode's, in every slot.
            False: each slot is an environment of its own (the vector environment).
        open_plants: opens the batched plant of ``size`` instances of a spec, which the
            batch closes; None: :func:`~benchmark.plants.batched.open_plant_batch`.
        slot_variations: each slot's own variations instead of copies of
            ``variations`` (``size`` lists of the same kinds in the same order, their
            values free: e.g. the cells of a test grid), or None. With ``one_run`` a
            draw made once per run is still the batch's first episode's, in every slot.

    Attributes:
        slots: the episode slots, ``(N,)``.
        plants: the batched plant.
        errors: each slot's current true error, ``(N, n)``.
        steps: each slot's steps in its episode, ``(N,)``.
    """

    def __init__(
        self,
        definition: PlantDefinition | str,
        variations: Sequence[Variation] | VariationConfig | Mapping[str, Any] = (),
        size: int = 1,
        *,
        terminate_on_violation: bool = False,
        episode_steps: int | None = None,
        one_run: bool = False,
        open_plants: Callable[[PlantSpec, int], PlantBatch] | None = None,
        slot_variations: Sequence[Sequence[Variation]] | None = None,
    ) -> None:
        if isinstance(definition, str):
            definition = load_plant_definition(definition)
        spec = definition.spec
        steps = definition.task.episode_steps if episode_steps is None else episode_steps
        if isinstance(variations, Mapping):
            variations = VariationConfig.model_validate(dict(variations))
        if isinstance(variations, VariationConfig):  # checked here, once: the public boundary
            variations = build_variations(variations, spec, steps)
        per_slot = [list(variations)] * size if slot_variations is None else slot_variations
        if len(per_slot) != size:
            raise ValueError(f"{len(per_slot)} slots' variations for {size} slots")
        self.definition, self.plant_spec, self.episode_steps = definition, spec, steps
        self.plants: PlantBatch = (open_plants or open_plant_batch)(spec, size)
        try:
            self.slots = [
                EpisodeSlot(definition, copy.deepcopy(list(own)), plant)
                for own, plant in zip(per_slot, self.plants.plants, strict=True)
            ]
        except BaseException:
            self.plants.close()  # a batch that fails to open leaves no plant open
            raise
        first = self.slots[0]
        self.terminate_on_violation = terminate_on_violation
        self.observation_space, self.action_space = first.observation_space, first.action_space
        copies = [slot.variations for slot in self.slots]
        self._variations = [batch_variations(list(c), one_run) for c in zip(*copies, strict=True)]

        def hooked(hook: str) -> list:
            return [v for v in self._variations if overrides(v.copies[0], hook)]

        self._action_hooks = hooked("action")
        self._obs_hooks = hooked("observation")
        self._dist_hooks = hooked("disturbance")
        n = spec.n_state
        self.errors = np.zeros((len(self.slots), n))
        self.steps = np.zeros(len(self.slots), dtype=np.int64)
        self._set_points = np.zeros((len(self.slots), n))
        # each slot's task's boxes, box-major (TaskSpec.classify): (3, N, n) each
        self._low_boxes, self._high_boxes = np.zeros((2, 3, len(self.slots), n))
        self._n_disturbances = len(spec.disturbance_names)
        self._every = np.arange(len(self.slots))
        self._settle = Settle(
            self.plants.states,
            self._set_points,
            self.errors,
            (self._low_boxes, self._high_boxes),
            self.steps,
            first.task.wrap_mask,
            steps,
            terminate_on_violation,
        )

    @property
    def size(self) -> int:
        """``N``, the number of slots."""
        return len(self.slots)

    @property
    def task(self) -> TaskSpec:
        """The task (of slot 0's last reset; slots differ at most in the set point)."""
        return self.slots[0].task

    def reset(
        self,
        index: int,
        *,
        seed: int | None = None,
        options: dict[str, Any] | None = None,
        steps: int | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode in slot ``index``: :meth:`EpisodeSlot.reset
        <benchmark.env.episode_slot.EpisodeSlot.reset>` (``options={"error": e0}`` for a
        given start), whose observation ``(n,)`` and info it returns. After a plant
        failure at the reset (``info["failure"]`` set) the slot's episode has ended:
        reset it again before it steps.

        ``steps``: the most steps the episode will take (an evaluation's plan), or None.
        Given, the Beta disturbance's table is drawn only as far as the episode goes
        (:class:`BetaDisturbance <benchmark.env.variations.BetaDisturbance>`: the same
        rows as the whole table's, from the table's own generator), and the slot must end
        the episode within ``steps``. Such a table is also kept, and an episode reset
        again with the same seed and ``steps`` (the next checkpoint's) takes it instead
        of drawing it (:class:`~benchmark.env.beta_table_cache.BetaTableCache`)."""
        slot = self.slots[index]
        for variation in self._variations:
            variation.starting(index, steps)
        observation, info = slot.reset(seed=seed, options=options)
        self.errors[index] = slot.error
        self.steps[index] = 0
        self._set_points[index] = slot.set_point
        self._low_boxes[:, index], self._high_boxes[:, index] = slot.task.boxes
        for variation in self._variations:
            variation.started(index)
        return observation, info

    def step(self, rows: np.ndarray | None, actions: np.ndarray) -> BatchStep:
        """One control period of the slots ``rows`` (``(k,)`` distinct indices of running
        episodes; None: every slot, in order) with actions ``(k, m)`` (module docstring;
        a row with a non-finite action is refused, :meth:`_refusing`). Actions of another
        shape raise ValueError (none is broadcast)."""
        every = rows is None
        rows = self._every if every else np.ascontiguousarray(rows, dtype=np.int64)
        applied = np.asarray(actions, dtype=np.float64)
        k = len(rows)
        if applied.shape != (k, self.plant_spec.n_action):
            raise ValueError(
                f"actions of shape {(k, self.plant_spec.n_action)}, not {applied.shape}"
            )
        if np.count_nonzero(np.isfinite(applied)) < applied.size:
            return self._refusing(rows, applied, ~np.isfinite(applied).all(axis=1))
        observations, failures = self._advance(rows, every, applied)
        settled = self._settle
        return BatchStep(
            observations,
            settled.rewards[:k].copy(),
            settled.terminated[:k].copy(),
            settled.truncated[:k].copy(),
            settled.violations[:k].copy(),
            failures,
            np.zeros(k, dtype=bool),
        )

    def step_alone(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """:meth:`step` of a batch of one slot with ``action`` ``(m,)``, as Gymnasium's
        ``Env.step`` returns it (:meth:`PlantEnv.step <benchmark.env.plant_env.PlantEnv.step>`):
        the observation ``(n,)``, the reward, terminated, truncated and the info's
        ``violation`` and ``failure``. An action of other than ``m`` entries raises
        ValueError (none is broadcast)."""
        applied = np.asarray(action, dtype=np.float64)
        if applied.size != self.plant_spec.n_action:
            raise ValueError(
                f"an action of {self.plant_spec.n_action} entries, not {applied.shape}"
            )
        applied = applied.reshape(1, -1)
        if not all(map(math.isfinite, applied.tolist()[0])):
            part = self.step(None, applied)
            info = {"violation": part.violations.item(), "failure": part.failures[0]}
            flags = part.rewards.item(), part.terminated.item(), part.truncated.item()
            return part.observations[0], *flags, info
        observations, failures = self._advance(self._every, True, applied)
        settled = self._settle
        info = {"violation": settled.violations.item(0), "failure": failures[0]}
        ended = settled.terminated.item(0), settled.truncated.item(0)
        return observations[0], settled.rewards.item(0), *ended, info

    def _advance(
        self, rows: np.ndarray, every: bool, applied: np.ndarray
    ) -> tuple[np.ndarray, list[str | None]]:
        """The step of the rows ``rows`` (``every``: all slots, in order) with finite
        actions: the action and disturbance variations, the plant step, the settling of
        the rows in one compiled call (:class:`~benchmark.plants.task_kernel.Settle`: the
        step counted, the errors, their classification, rewards, violations and endings,
        into its arrays, entry ``j`` for row ``j``), then the failures' reasons and the
        observations ``(k, n)``, a fresh array, after the observation variations."""
        for variation in self._action_hooks:
            applied = variation.action(rows, applied)
        disturbances = None
        if self._dist_hooks:
            disturbances = np.zeros((len(rows), self._n_disturbances))
            for variation in self._dist_hooks:
                variation.disturbance(rows, self.steps[rows], disturbances)
        if every:  # the plant batch's own buffer: passed without a conversion
            self.plants.actions[...] = applied
            applied = self.plants.actions
        plant_failures = self.plants.step(None if every else rows, applied, disturbances)
        failed = None
        if plant_failures:
            failed = np.isin(rows, list(plant_failures))
        k = len(rows)
        at = None if every else rows.ctypes.data
        ended = self._settle(k, at, None if failed is None else failed.ctypes.data)
        failures: list[str | None] = [None] * k
        if ended:
            for j in np.flatnonzero(self._settle.ended[:k]).tolist():
                i, how = int(rows[j]), int(self._settle.ended[j])
                if how == ENDED_FAILED:
                    failures[j] = plant_failures[i]
                elif how == ENDED_UNBOUNDED:
                    state = self.plants.states[i].tolist()
                    failures[j] = (
                        f"{self.plant_spec.name}: state {state} outside its declared bounds"
                    )
                else:
                    failures[j] = "fall"
        observations = self.errors.copy() if every else self.errors[rows]
        if self._obs_hooks:
            low, high = self._low_boxes[2, rows], self._high_boxes[2, rows]  # the declared bounds
            stepped = rows if failed is None else rows[~failed]
            seen = observations if failed is None else observations[~failed]
            for variation in self._obs_hooks:
                seen = variation.observation(stepped, seen)
            if failed is None:
                observations = np.clip(seen, low, high)
            else:
                observations[~failed] = np.clip(seen, low[~failed], high[~failed])
        return observations, failures

    def _refusing(self, rows: np.ndarray, actions: np.ndarray, refused: np.ndarray) -> BatchStep:
        """:meth:`step` of the rows whose action is finite; each refused row (``(k,)``
        mask) ends unstepped (module docstring of :mod:`benchmark.env.plant_env`): its
        current error observed, reward 0, terminated, no violation,
        :data:`~benchmark.errors.NONFINITE_ACTION`."""
        k = len(rows)
        observations = self.errors[rows].copy()
        rewards = np.zeros(k)
        terminated, truncated = refused.copy(), np.zeros(k, dtype=bool)
        violations = np.zeros(k, dtype=bool)
        failures: list[str | None] = [NONFINITE_ACTION] * k
        taken = np.flatnonzero(~refused)
        if len(taken):
            part = self.step(rows[taken], actions[taken])
            observations[taken], rewards[taken] = part.observations, part.rewards
            terminated[taken], truncated[taken] = part.terminated, part.truncated
            violations[taken] = part.violations
            for j, failure in zip(taken.tolist(), part.failures, strict=True):
                failures[j] = failure
        return BatchStep(
            observations, rewards, terminated, truncated, violations, failures, refused
        )

    def close(self) -> None:
        """Close the batched plant (every slot's instance)."""
        self.plants.close()
