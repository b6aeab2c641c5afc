"""The Gymnasium environment over a plant: one concept, the control loop of one episode.

Observation: the state error ``e = s − s*`` (shape ``(n,)``, float64), after the
observation variations (latency, noise); bounds are the plant's declared state bounds
shifted by the set point. Action: the plant's actuator command (shape ``(m,)``, in the
plant's units, e.g. force in N), bounded by the actuator range.

The reward is the *safe-step* reward: 1 for a step that ends inside the safety box, 0
otherwise. Learning agents compute their own training rewards (METHOD §1.2, §4) from
(s, a, s'); the runner's metrics use the true errors that the environment keeps in
:attr:`PlantEnv.error`.

An episode terminates on a fall (the error leaves the task's failure box), a plant
failure (FMI error, NaN, a state outside its declared bounds), or, if asked, on the
first safety violation; it is truncated after ``episode_steps``. ``info`` carries
``violation`` (bool) and ``failure`` (None, ``"fall"`` or the plant's reason). The
failure box and the declared bounds are assumed to contain the safety box.

Registered ids: ``phydrl_bench/CartPole-v0``, with keyword arguments passed to
:class:`PlantEnv`: ``gymnasium.make("benchmark.env:phydrl_bench/CartPole-v0")``, or
``gymnasium.make("phydrl_bench/CartPole-v0")`` after ``import benchmark.env``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from benchmark.env.variations import Variation, VariationConfig, build_variations, overrides
from benchmark.errors import PlantFailure
from benchmark.plants.interface import Plant
from benchmark.plants.plant_file import PlantDefinition, load_plant_definition, open_plant
from benchmark.plants.task import TaskSpec


class PlantEnv(gym.Env):
    """A plant, its task and its variations as a Gymnasium environment."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        definition: PlantDefinition | str = "cartpole",
        variations: Sequence[Variation] | VariationConfig | Mapping[str, Any] = (),
        *,
        parameters: Mapping[str, float] | None = None,
        terminate_on_violation: bool = False,
        episode_steps: int | None = None,
        plant: Plant | None = None,
    ) -> None:
        if isinstance(definition, str):
            definition = load_plant_definition(definition)
        self.definition = definition
        spec = definition.spec
        self.plant_spec = spec
        self.episode_steps = (
            definition.task.episode_steps if episode_steps is None else episode_steps
        )
        if isinstance(variations, Mapping):
            variations = VariationConfig.model_validate(dict(variations))
        if isinstance(variations, VariationConfig):
            variations = build_variations(variations, spec, self.episode_steps)
        self.variations = list(variations)
        self._reset_hooks = [v.reset for v in self.variations]
        self._param_hooks = [v.parameters for v in self.variations if overrides(v, "parameters")]
        self._action_hooks = [v.action for v in self.variations if overrides(v, "action")]
        self._obs_hooks = [v.observation for v in self.variations if overrides(v, "observation")]
        self._dist_hooks = [v.disturbance for v in self.variations if overrides(v, "disturbance")]
        self.terminate_on_violation = terminate_on_violation
        self.plant = plant if plant is not None else open_plant(spec)
        self._own_plant = plant is None
        self.base_parameters = dict(parameters or {})
        self._applied_parameters: dict[str, float] | None = None
        self._set_task(definition.task_for(self._current_parameters(self.base_parameters)))

        self.action_space = gym.spaces.Box(spec.action_low, spec.action_high, dtype=np.float64)
        self._disturbance = np.zeros(len(spec.disturbance_names))
        self.error = np.zeros(spec.n_state)
        self.steps = 0

    def _current_parameters(self, overrides_: Mapping[str, float]) -> dict[str, float]:
        params = self.plant.parameters()
        params.update(overrides_)
        return params

    def _set_task(self, task: TaskSpec) -> None:
        self.task = task
        spec, sp = self.plant_spec, task.set_point
        self.set_point = sp
        low, high = spec.state_low - sp, spec.state_high - sp
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float64)
        self._classify = task.classify_one
        self._obs_low, self._obs_high = low, high
        self._reset_width = task.reset_high - task.reset_low

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode. ``options={"error": e0}`` starts from a given error (n,)."""
        super().reset(seed=seed)
        rng = self.np_random
        for hook in self._reset_hooks:
            hook(rng)
        params = dict(self.base_parameters)
        for hook in self._param_hooks:
            params.update(hook(rng))
        if params != self._applied_parameters:
            self.plant.set_parameters(params)
            self._applied_parameters = params
            self._set_task(self.definition.task_for(self._current_parameters(params)))
        task = self.task
        if options and "error" in options:
            e0 = np.asarray(options["error"], dtype=np.float64)
        else:
            # low + width · U[0, 1): the same law as rng.uniform, at a tenth of its cost
            e0 = task.reset_low + self._reset_width * rng.random(len(task.reset_low))
        state = self.plant.reset(self.set_point + e0)
        self.error = state - self.set_point
        self.steps = 0
        return self._observe(), {"violation": self._classify(self.error)[0]}

    def _observe(self) -> np.ndarray:
        """The observation: the true error itself when no variation changes it (a fresh
        array every step, which the environment never writes to again)."""
        if not self._obs_hooks:
            return self.error
        obs = self.error.copy()
        for hook in self._obs_hooks:
            obs = hook(obs)
        return np.clip(obs, self._obs_low, self._obs_high)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        applied = action
        for hook in self._action_hooks:
            applied = hook(applied)
        dist = None
        if self._dist_hooks:
            dist = self._disturbance
            dist[:] = 0.0
            for hook in self._dist_hooks:
                hook(self.steps, dist)
        self.steps += 1
        truncated = self.steps >= self.episode_steps
        try:
            state = self.plant.step(applied, dist)
        except PlantFailure as failure:
            info = {"violation": True, "failure": failure.reason}
            return self.error.copy(), 0.0, True, truncated, info
        self.error = state - self.set_point
        violation, fall, unbounded = self._classify(self.error)
        failure = None
        if unbounded:
            failure = f"{self.plant_spec.name}: state {state.tolist()} outside its declared bounds"
        elif fall:
            failure = "fall"
        terminated = failure is not None or (violation and self.terminate_on_violation)
        info = {"violation": violation, "failure": failure}
        return self._observe(), 0.0 if violation else 1.0, terminated, truncated, info

    def close(self) -> None:
        if self._own_plant:
            self.plant.close()


def register_envs() -> None:
    """Register the bundled plants with Gymnasium (idempotent)."""
    if "phydrl_bench/CartPole-v0" not in gym.registry:
        gym.register(
            id="phydrl_bench/CartPole-v0",
            entry_point="benchmark.env.plant_env:PlantEnv",
            kwargs={"definition": "cartpole"},
        )
