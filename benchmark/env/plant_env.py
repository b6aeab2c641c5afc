"""The Gymnasium environment over a plant: the control loop
(:class:`~benchmark.env.batched_env.PlantEnvBatch`) with one episode slot.

Observation: the state error ``e = s − s*`` (shape ``(n,)``, float64), after the
observation variations (latency, noise), clipped to the declared state bounds shifted by
the episode's set point. The observation space is fixed at construction: the declared
bounds shifted by every set point the variations allow (see
:meth:`EpisodeSlot._set_point_range
<benchmark.env.episode_slot.EpisodeSlot._set_point_range>`). Action: the plant's
actuator command (shape ``(m,)``, in the plant's units, e.g. force in N), bounded by the
actuator range.

The reward is the *safe-step* reward: 1 for a step that ends inside the safety box, 0
otherwise. Learning agents compute their own training rewards (METHOD §1.2, §4) from
(s, a, s'); the runner's metrics use the true errors that the environment keeps in
:attr:`PlantEnv.error`.

An episode terminates on a fall (the error leaves the task's failure box), a plant
failure (FMI error, NaN, a state outside its declared bounds), or, if asked, on the
first safety violation; it is truncated after ``episode_steps``. ``info`` carries
``violation`` (bool) and ``failure`` (None, ``"fall"`` or the plant's reason). An action
with a NaN or an inf is the agent's numerical failure, not passed to the plant: the step
is not taken (the state and the step count stay; the observation is the current error),
and the episode ends with ``failure`` = :data:`~benchmark.errors.NONFINITE_ACTION`
(reward 0, no violation). A plant
failure at the start of an episode (the plant's reset) ends it at once: :meth:`PlantEnv.reset`
says so in its ``info`` (``failure`` = ``"reset: <reason>"``), and the episode counts as
ended by a plant failure. The failure box is assumed to contain the safety box. The
safety box need not bound every state (the cart-pole's leaves ẋ free): a step to a state
beyond the declared bounds ends the episode as a plant failure, a violation only where it
also leaves the safety box, and its observation (the error itself where no observation
variation clips it) is the one that may lie outside the observation space.

Registered ids: ``phydrl_bench/CartPole-v0``, with keyword arguments passed to
:class:`PlantEnv`: ``gymnasium.make("benchmark.env:phydrl_bench/CartPole-v0")``, or
``gymnasium.make("phydrl_bench/CartPole-v0")`` after ``import benchmark.env``; and
``gymnasium.make_vec`` of the same id builds the batched
:class:`~benchmark.env.vector_env.PlantVectorEnv` (its ``vector_entry_point``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from benchmark.env.batched_env import PlantEnvBatch
from benchmark.env.episode_slot import EpisodeSlot
from benchmark.env.variation_config import VariationConfig
from benchmark.env.variations import Variation
from benchmark.plants.interface import Plant, PlantSpec
from benchmark.plants.plant_file import PlantDefinition, load_plant_definition
from benchmark.plants.task import TaskSpec


class PlantEnv(gym.Env):
    """A plant, its task and its variations as a Gymnasium environment: the control loop
    of :class:`~benchmark.env.batched_env.PlantEnvBatch` with one slot, on a batched plant
    of one instance of its own (:func:`~benchmark.plants.batched.open_plant_batch`), which
    :meth:`close` closes.

    Args:
        definition: a plant definition, or the name or path of a plant file.
        variations: the variations of the loop (objects, or their schema's mapping).
        terminate_on_violation: end an episode at its first safety violation.
        episode_steps: steps before truncation (default: the task's).
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        definition: PlantDefinition | str = "cartpole",
        variations: Sequence[Variation] | VariationConfig | Mapping[str, Any] = (),
        *,
        terminate_on_violation: bool = False,
        episode_steps: int | None = None,
    ) -> None:
        if isinstance(definition, str):
            definition = load_plant_definition(definition)
        self._batch = PlantEnvBatch(
            definition,
            variations,
            terminate_on_violation=terminate_on_violation,
            episode_steps=episode_steps,
        )
        self._slot: EpisodeSlot = self._batch.slots[0]
        self.definition: PlantDefinition = definition
        self.plant_spec: PlantSpec = definition.spec
        self.episode_steps: int = self._batch.episode_steps
        self.terminate_on_violation = terminate_on_violation
        self.observation_space = self._batch.observation_space
        self.action_space = self._batch.action_space

    @property
    def plant(self) -> Plant:
        """The plant the environment runs on."""
        return self._slot.plant

    @property
    def variations(self) -> list[Variation]:
        """The variation objects of the loop."""
        return self._slot.variations

    @property
    def task(self) -> TaskSpec:
        """The task of the last reset (its set point follows the plant's parameters)."""
        return self._slot.task

    @property
    def set_point(self) -> np.ndarray:
        """The set point of the last reset, ``(n,)``."""
        return self._slot.set_point

    @property
    def error(self) -> np.ndarray:
        """The current true error ``(n,)``, a copy."""
        return self._batch.errors[0].copy()

    @property
    def steps(self) -> int:
        """Steps taken in the current episode."""
        return int(self._batch.steps[0])

    @property
    def _np_random(self) -> np.random.Generator | None:
        """Gymnasium's generator of the environment: its slot's, which draws the episodes."""
        return self._slot._np_random

    @_np_random.setter
    def _np_random(self, value: np.random.Generator | None) -> None:
        self._slot._np_random = value

    @property
    def _np_random_seed(self) -> int | None:
        return self._slot._np_random_seed

    @_np_random_seed.setter
    def _np_random_seed(self, value: int | None) -> None:
        self._slot._np_random_seed = value

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode. ``options={"error": e0}`` starts from a given error (n,).

        ``info`` carries ``violation`` and ``failure``: None, or the reason of a plant
        failure at the plant's reset (module docstring), which ends the episode before
        its first step; the observation is then the requested start error ``e0``,
        :attr:`error` too, and the next call is a reset, not a step.
        """
        return self._batch.reset(0, seed=seed, options=options)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One control period with ``action`` ``(m,)``: the batch's step of its one slot
        (:meth:`PlantEnvBatch.step_alone <benchmark.env.batched_env.PlantEnvBatch.step_alone>`)."""
        return self._batch.step_alone(action)

    def close(self) -> None:
        """Close the plant."""
        self._batch.close()


def register_envs() -> None:
    """Register the bundled plants with Gymnasium (idempotent)."""
    if "phydrl_bench/CartPole-v0" not in gym.registry:
        gym.register(
            id="phydrl_bench/CartPole-v0",
            entry_point="benchmark.env.plant_env:PlantEnv",
            vector_entry_point="benchmark.env.vector_env:PlantVectorEnv",
            kwargs={"definition": "cartpole"},
        )
