"""One episode slot of the control loop: what starts an episode on one plant instance.

A :class:`EpisodeSlot` holds one instance of a plant, its own copy of the variations,
its seeded generator and the task of its last reset (the set point may follow a plant
parameter). :meth:`EpisodeSlot.reset` starts an episode: Gymnasium's seeding, the
variations' draws, the parameters (applied to the plant where they changed), the start
error and the plant's reset. The steps that follow are the batch's
(:class:`~benchmark.env.batched_env.PlantEnvBatch`), which steps its slots in lockstep;
:class:`~benchmark.env.plant_env.PlantEnv` is that batch with one slot.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding

from benchmark.env.variations import PlantParameters, Variation, overrides
from benchmark.errors import PlantFailure
from benchmark.plants.interface import Plant
from benchmark.plants.plant_file import PlantDefinition
from benchmark.plants.task import TaskSpec


class EpisodeSlot:
    """One plant instance, its variations and its generator (module docstring).

    Args:
        definition: the plant definition.
        variations: this slot's own variation objects (no other slot shares them).
        plant: the plant instance; its owner (the batch) closes it.

    Attributes:
        task: the task of the last reset (its set point follows the parameters).
        set_point: ``task.set_point``, ``(n,)``.
        error: the true error at the last reset, ``(n,)``.
        observation_space, action_space: fixed at construction (module docstring of
            :mod:`benchmark.env.plant_env`).
    """

    def __init__(
        self, definition: PlantDefinition, variations: list[Variation], plant: Plant
    ) -> None:
        self.definition = definition
        spec = definition.spec
        self.plant_spec = spec
        self.variations = variations
        self._reset_hooks = [v.reset for v in variations]
        self._param_hooks = [v.parameters for v in variations if overrides(v, "parameters")]
        self._obs_hooks = [v.observation for v in variations if overrides(v, "observation")]
        self.plant = plant
        self._applied_parameters: dict[str, float] | None = None
        self._np_random: np.random.Generator | None = None
        self._np_random_seed: int | None = None
        self._set_task(definition.task_for(plant.parameters()))
        self._set_points = self._set_point_range()
        lowest, highest = self._set_points
        self.observation_space = gym.spaces.Box(
            spec.state_low - highest, spec.state_high - lowest, dtype=np.float64
        )
        self.action_space = gym.spaces.Box(spec.action_low, spec.action_high, dtype=np.float64)
        self.error = np.zeros(spec.n_state)

    def _set_point_range(self) -> tuple[np.ndarray, np.ndarray]:
        """The lowest and the highest set point (each ``(n,)``) of any episode.

        The spaces are fixed at construction (Gymnasium's contract), but a set point
        may follow a plant parameter (the A1's ``vx`` follows ``velocity_command``). The
        observation bounds are the declared state bounds shifted by every set point the
        variations can give: ``[state_low − highest, state_high − lowest]``. So they
        contain every observation, are the tightest bounds that do, and for a fixed
        parameter are exactly the declared bounds shifted by its set point (what the
        agents scale their inputs by). A parameter that no variation sets keeps the
        plant's value; a variation other than ``parameters`` that sets parameters does
        not say which values it gives, so it may move a set point anywhere in its
        state's declared range.
        """
        spec, definition = self.plant_spec, self.definition
        current = self.plant.parameters()
        low, high = dict(current), dict(current)
        for state, name in definition.set_point_parameters.items():
            i = spec.state_index(state)
            ranges = []
            for variation in self.variations:
                if isinstance(variation, PlantParameters):
                    if name in variation.values:
                        value = variation.values[name]
                        ranges.append(value if isinstance(value, tuple) else (value, value))
                elif overrides(variation, "parameters"):
                    ranges.append((spec.state_low[i], spec.state_high[i]))
            if ranges:
                low[name] = float(min(r[0] for r in ranges))
                high[name] = float(max(r[1] for r in ranges))
        return definition.task_for(low).set_point, definition.task_for(high).set_point

    def _set_task(self, task: TaskSpec) -> None:
        self.task = task
        self.set_point = task.set_point
        self._reset_width = task.reset_high - task.reset_low

    @property
    def np_random(self) -> np.random.Generator:
        """The slot's generator (Gymnasium's ``Env.np_random``: seeded at random at its
        first use if no reset seeded it)."""
        if self._np_random is None:
            self._np_random, self._np_random_seed = seeding.np_random()
        return self._np_random

    @property
    def np_random_seed(self) -> int:
        """The seed of the generator (Gymnasium's ``Env.np_random_seed``)."""
        if self._np_random_seed is None:
            self._np_random, self._np_random_seed = seeding.np_random()
        return self._np_random_seed

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode: :meth:`PlantEnv.reset <benchmark.env.plant_env.PlantEnv.reset>`
        (``options={"error": e0}`` starts from a given error ``(n,)``), whose observation
        and info it returns; :attr:`error` is the start's true error."""
        self._seed(seed)
        rng = self.np_random
        for hook in self._reset_hooks:
            hook(rng)
        params: dict[str, float] = {}
        for hook in self._param_hooks:
            params.update(hook(rng))
        if params != self._applied_parameters:
            self.plant.set_parameters(params)
            self._applied_parameters = params
            self._set_task(self.definition.task_for(self.plant.parameters()))
            lowest, highest = self._set_points
            if not np.all((lowest <= self.set_point) & (self.set_point <= highest)):
                raise ValueError(
                    f"set point {self.set_point.tolist()} outside the range "
                    f"[{lowest.tolist()}, {highest.tolist()}] the observation space was built for"
                )
        task = self.task
        if options and "error" in options:
            e0 = np.asarray(options["error"], dtype=np.float64)
        else:
            # low + width · U[0, 1): the same law as rng.uniform, at a tenth of its cost
            e0 = task.reset_low + self._reset_width * rng.random(len(task.reset_low))
        try:
            state = self.plant.reset(self.set_point + e0)
        except PlantFailure as failure:
            self.error = e0.copy()
            return e0.copy(), {"violation": True, "failure": f"reset: {failure.reason}"}
        self.error, unsafe = task.start_of(state)
        return self._observe(), {"violation": unsafe, "failure": None}

    def _seed(self, seed: int | None) -> None:
        """Gymnasium's seeding at a reset (``Env.reset(seed=seed)``): the generator
        ``seeding.np_random(seed)`` gives, or none without a seed. A seed seen before in
        this process sets that generator's state (:func:`seeded_state`) on the slot's
        generator instead of hashing the seed again: the same draws follow, for about a
        tenth of the cost (an evaluation resets its episodes with the same seeds at every
        checkpoint)."""
        if seed is None:
            return
        current = self._np_random
        fresh = current is None or not isinstance(current.bit_generator, np.random.PCG64)
        if fresh or not isinstance(seed, int):  # or a seed for Gymnasium to refuse
            self._np_random, self._np_random_seed = seeding.np_random(seed)
            return
        current.bit_generator.state = seeded_state(seed)
        self._np_random_seed = seed

    def _observe(self) -> np.ndarray:
        """The observation of :attr:`error` at a reset: the true error itself when no
        variation changes it (a fresh array, which the slot never writes to again)."""
        if not self._obs_hooks:
            return self.error
        obs = self.error.copy()
        for hook in self._obs_hooks:
            obs = hook(obs)
        return np.clip(obs, self.task.error_low, self.task.error_high)


@lru_cache(maxsize=16_384)
def seeded_state(seed: int) -> dict[str, Any]:
    """The bit generator's state of Gymnasium's ``seeding.np_random(seed)`` (a PCG64
    state), kept for the last 16,384 seeds (about 10 MB): read-only, set it on a
    generator (``bit_generator.state = ...`` copies it). A seed Gymnasium refuses (a
    negative one) raises its error, and is not kept."""
    return seeding.np_random(seed)[0].bit_generator.state
