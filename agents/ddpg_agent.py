"""The Agent API over the DDPG core: the body that ``drl``, ``phydrl`` and ``mbdrl`` share.

A :class:`DDPGAgentBase` turns observations into network features (the plant's
:func:`knowledge <benchmark.plants.bundle.plant_knowledge>`), stores transitions in the
DDPG replay buffer with its own training reward, saves and loads its networks, and
counts their parameters. What an agent *is* comes from its subclass:

* :meth:`~DDPGAgentBase.plant_action`: the map from the DRL action ``a ∈ [-1, 1]`` to
  the plant action (``drl``: ``clip(scale · a)``; ``phydrl``: ``clip(scale · a + F s)``),
  and :meth:`~DDPGAgentBase.drl_action`, its inverse;
* :attr:`~DDPGAgentBase.reward`: the training reward's name in
  :data:`benchmark.safety.rewards.REWARDS` (``"safety"``: ``sᵀĀᵀPĀs − s'ᵀPs'``, or
  ``"clf"``: ``sᵀPs − s'ᵀPs'``), which this body scales by the option ``reward_scale``;
* :meth:`~DDPGAgentBase.networks`: the actor and the critics (PhyN or MLP,
  :mod:`agents.phyn`).

``observe`` stores the DRL action that :meth:`~DDPGAgentBase.act` drew for the plant
action it is given. When that action is not what ``act`` returned last (a wrapper
changed it), or when an action bound clipped it (then several DRL actions give it),
the stored DRL action is :meth:`~DDPGAgentBase.drl_action`'s inversion instead.

The options shared by the learning agents are built here: the DDPG hyperparameters
(one per :class:`agents.ddpg.DDPGConfig` field, help and bounds from the field's
metadata) and ``reward_scale`` (:func:`ddpg_options`), ``scale`` (:func:`scale_option`)
and the widths and activations of the networks (:func:`network_options`). Per-plant
defaults come from the plant's bundle (:class:`benchmark.plants.bundle.AgentDefaults`).
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import fields, replace
from pathlib import Path
from typing import Any, get_type_hints

import numpy as np
import torch

from agents.api import Agent, AgentContext, Exploration, Option
from agents.ddpg import DDPG, DDPGConfig
from agents.initialisation import INITIALISATIONS, glorot_uniform_
from agents.phyn import ACTIVATIONS, PhyNetwork, mlp_network
from benchmark.errors import UserInputError
from benchmark.plants.bundle import agent_defaults, plant_knowledge
from benchmark.safety.rewards import quadratic_reward, reward_forms

MLP_HIDDEN = [128, 128, 128]
"""The authors' MLP: 128-128-128 ReLU (METHOD §4)."""

Networks = tuple[PhyNetwork, Callable[[], PhyNetwork]]
"""An actor ``(B, d) -> (B, m)`` in [-1, 1] and a factory of fresh critics
``(B, d + m) -> (B, 1)`` of ``[features, a]``."""


def ddpg_options(context: AgentContext) -> dict[str, Option]:
    """One option per :class:`~agents.ddpg.DDPGConfig` field (its default, type, and the
    help and bounds in its metadata; ``gamma``'s default from the plant's bundle when it
    sets one), and ``reward_scale``, the factor on the training reward."""
    plant = agent_defaults(context.spec)
    defaults = {} if plant.gamma is None else {"gamma": plant.gamma}
    types = get_type_hints(DDPGConfig)
    options = {
        f.name: Option(defaults.get(f.name, f.default), (types[f.name],), **f.metadata)
        for f in fields(DDPGConfig)
    }
    options["reward_scale"] = Option(
        plant.reward_scale, (float,), "factor on the training reward", low=0
    )
    return options


def ddpg_config(options: Mapping[str, Any]) -> DDPGConfig:
    """The DDPG hyperparameters of checked options (those of :func:`ddpg_options`)."""
    return DDPGConfig(**{f.name: options[f.name] for f in fields(DDPGConfig)})


def scale_option(context: AgentContext, fraction: float) -> dict[str, Option]:
    """``scale``: plant action per unit DRL action; default ``fraction`` of the actuator
    half-range (cart-pole: 15 N for pure DRL with 1, 5 N for Phy-DRL with 1/3)."""
    space = context.action_space
    default = (fraction * (space.high - space.low) / 2).tolist()
    return {
        "scale": Option(
            default, (float, list), "plant action per unit DRL action", low=0, item=float
        )
    }


def network_options(
    actor_hidden: Sequence[int], critic_hidden: Sequence[int], actor_activation: str
) -> dict[str, Option]:
    """The networks' hidden widths and activations, with these defaults (the critic's
    activation defaults to ReLU)."""
    return {
        "actor_hidden": Option(list(actor_hidden), (list,), "actor hidden widths", low=1, item=int),
        "critic_hidden": Option(
            list(critic_hidden), (list,), "critic hidden widths", low=1, item=int
        ),
        "actor_activation": Option(
            actor_activation, (str,), "actor hidden activation", ACTIVATIONS
        ),
        "critic_activation": Option("relu", (str,), "critic hidden activation", ACTIVATIONS),
        "initialisation": Option(
            INITIALISATIONS[0],
            (str,),
            "initial weights: fan_in_uniform (U(±1/√fan_in) weights and biases, torch's) or "
            "glorot_uniform (U(±√(6/(fan_in + fan_out))) weights, zero biases, Keras's)",
            INITIALISATIONS,
        ),
        "input_scaling": Option(
            True,
            (bool,),
            "network features divide each non-angle state by the plant knowledge's scale "
            "(false: the states as they are; angles stay sin and cos)",
        ),
    }


def initialised(
    network: PhyNetwork, options: Mapping[str, Any], generator: torch.Generator
) -> PhyNetwork:
    """``network`` with the initial weights of the option ``initialisation``: as drawn
    (``fan_in_uniform``) or redrawn by :func:`~agents.initialisation.glorot_uniform_`."""
    if options["initialisation"] == "glorot_uniform":
        return glorot_uniform_(network, generator)
    return network


def mlp_networks(
    n_features: int, n_action: int, options: dict[str, Any], generator: torch.Generator
) -> Networks:
    """MLP actor (tanh output) and critics (linear output) with the widths and
    activations of :func:`network_options`."""
    actor = mlp_network(
        n_features,
        n_action,
        options["actor_hidden"],
        options["actor_activation"],
        "tanh",
        generator=generator,
    )

    def make_critic() -> PhyNetwork:
        critic = mlp_network(
            n_features + n_action,
            1,
            options["critic_hidden"],
            options["critic_activation"],
            "identity",
            generator,
        )
        return initialised(critic, options, generator)

    return initialised(actor, options, generator), make_critic


def _equal(a: np.ndarray, b: np.ndarray) -> bool:
    """``np.array_equal(a, b)`` (same shape, equal elements) for arrays, in less time."""
    a = np.asarray(a)
    return a.shape == b.shape and bool((a == b).all())


class DDPGAgentBase(Agent):
    """The Agent API over :class:`agents.ddpg.DDPG` (see the module docstring).

    Subclasses implement :meth:`plant_action`, :meth:`drl_action`, :attr:`reward` and
    :meth:`networks`; their option schema includes :func:`ddpg_options` and ``scale``.

    Attributes:
        knowledge: the plant's knowledge (features of observations).
        low, high: the action bounds, ``(m,)``.
        scale: plant action per unit DRL action, ``(m,)``.
        reward_scale: factor on the training reward.
        ddpg: the DDPG core (networks, replay buffer, update).
    """

    uses_knowledge = True

    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)
        torch.set_num_threads(context.torch_threads)
        o, m = self.options, context.spec.n_action
        self.knowledge = plant_knowledge(context.spec, context.task, context.observation_space)
        if not o["input_scaling"]:
            self.knowledge = replace(self.knowledge, scale=np.ones_like(self.knowledge.scale))
        self.low = np.asarray(context.action_space.low, dtype=np.float64)
        self.high = np.asarray(context.action_space.high, dtype=np.float64)
        self.scale = np.broadcast_to(np.asarray(o["scale"], dtype=np.float64), (m,)).copy()
        self.reward_scale = float(o["reward_scale"])
        z, p = reward_forms(context.design, self.reward)
        self._reward_forms = (self.reward_scale * z, self.reward_scale * p)
        config = ddpg_config(o)
        generator = torch.Generator().manual_seed(int(context.rng.integers(2**62)))
        actor, make_critic = self.networks(generator)
        self.ddpg = DDPG(actor, make_critic, self.knowledge.n_features, m, config, context.rng)
        self._last_act: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._last_features: tuple[tuple[tuple[int, ...], bytes], np.ndarray] | None = None

    @property
    @abstractmethod
    def reward(self) -> str:
        """The training reward: a name in :data:`benchmark.safety.rewards.REWARDS`."""

    @abstractmethod
    def networks(self, generator: torch.Generator) -> Networks:
        """The actor and the critic factory, initial weights drawn from ``generator``."""

    @abstractmethod
    def plant_action(self, obs: np.ndarray, drl_action: np.ndarray) -> np.ndarray:
        """The plant action of DRL actions, inside the bounds; obs ``(..., n)``, actions
        ``(..., m)``."""

    @abstractmethod
    def drl_action(self, obs: np.ndarray, plant_action: np.ndarray) -> np.ndarray:
        """A DRL action in [-1, 1] whose :meth:`plant_action` is ``plant_action`` (the
        nearest one for a plant action that none yields)."""

    @classmethod
    def exploration(cls, options: Mapping[str, Any]) -> Exploration:
        """Gaussian noise on the DRL action, of the DDPG core's exploration std."""
        return ddpg_config(options).exploration()

    @classmethod
    def checked_options(cls, context: AgentContext) -> dict[str, Any]:
        """The options, checked one by one, and ``scale`` against the plant's actions."""
        options = super().checked_options(context)
        n_action = context.spec.n_action
        if len(np.atleast_1d(options["scale"])) not in (1, n_action):
            raise UserInputError(
                cls.source(),
                field="options.scale",
                found=options["scale"],
                expected=f"a number or {n_action} numbers",
            )
        return options

    def clip(self, plant_action: np.ndarray) -> np.ndarray:
        """``plant_action`` clipped to the action bounds."""
        return np.minimum(np.maximum(plant_action, self.low), self.high)

    def training_reward(self, obs: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        """The agent's reward ``reward_scale · (sᵀ Z s − s'ᵀ P s')`` of transitions
        ``(..., n) -> (...)`` (:func:`benchmark.safety.rewards.reward_forms`)."""
        return quadratic_reward(self._reward_forms, obs, next_obs)

    def features(self, observation: np.ndarray) -> np.ndarray:
        """The network features ``(..., d)`` (float32) of observations ``(..., n)``.

        A training step needs those of the same observation three times (``act``, then
        ``observe`` of it and of the next one, which the next ``act`` sees): the last ones
        are kept and given again for observations of the same shape and float64 bits.
        The array given is shared: not to be written to.
        """
        obs = np.asarray(observation, dtype=np.float64)
        key = (obs.shape, obs.tobytes())
        if self._last_features is not None and self._last_features[0] == key:
            return self._last_features[1]
        features = self.knowledge.features(obs)
        self._last_features = (key, features)
        return features

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        drl_action = self.ddpg.act(self.features(observation), explore)
        action = self.plant_action(observation, drl_action)
        self._last_act = (np.array(observation, dtype=np.float64), action.copy(), drl_action)
        return action

    def act_batch(
        self, observations: np.ndarray, explore: bool, slots: np.ndarray | None = None
    ) -> np.ndarray:
        """Plant actions ``(N, m)`` of observations ``(N, n)`` (any ``slots``: the action
        depends on the observation alone): one forward pass of the
        actor (torch, in the agent's threads) on the batch's features, then the plant
        action map. Exploration noise, if any, is drawn for the rows in order, the draws
        of ``N`` calls of :meth:`act`. The actor runs in float32: a row's action may
        differ from :meth:`act`'s for it in the last float32 digits (rounding of a
        batched product), a few 1e-8 of the DRL action."""
        obs = np.asarray(observations, dtype=np.float64)
        with torch.no_grad():
            actor_input = torch.from_numpy(self.knowledge.features(obs))
            drl_action = self.ddpg.actor(actor_input).numpy().astype(np.float64)
        return self.plant_action(obs, self.ddpg.explored(drl_action, explore))

    def _stored_drl_action(self, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        """The DRL action :meth:`act` drew for ``action`` at ``obs`` if it was the last
        one and no bound clipped it, else :meth:`drl_action`'s (module docstring)."""
        if self._last_act is not None:
            last_obs, last_action, drl_action = self._last_act
            if (
                _equal(action, last_action)
                and _equal(obs, last_obs)
                and np.all((self.low < last_action) & (last_action < self.high))
            ):
                return drl_action
        return self.drl_action(obs, action)

    def observe(
        self,
        observation: np.ndarray,
        action: np.ndarray,
        next_observation: np.ndarray,
        terminated: bool,
    ) -> None:
        obs = np.asarray(observation, dtype=np.float64)
        next_obs = np.asarray(next_observation, dtype=np.float64)
        self.ddpg.buffer.add_one(
            self.features(obs),
            self._stored_drl_action(obs, action),
            self.training_reward(obs, next_obs),
            self.features(next_obs),
            terminated,
        )

    def update(self) -> dict[str, float]:
        return self.ddpg.update()

    def save(self, path: Path) -> None:
        """Options, networks, targets and optimiser states (not the replay buffer)."""
        torch.save(
            {"agent": self.source(), "settings": self.options, **self.ddpg.state_dict()}, path
        )

    def load(self, path: Path) -> None:
        """Read a checkpoint that :meth:`save` wrote for this agent with these options.

        Its ``settings`` may hold more than the options: checkpoints of ``drl`` (and of
        ``mbdrl`` over it) written before ``drl`` had its own class also recorded
        ``residual``, ``reward`` and ``network``, which ``drl`` fixes.

        Raises:
            UserInputError: the checkpoint is of another agent or other options.
        """
        state = torch.load(path, weights_only=False)
        saved = state.get("settings") or {}
        if state.get("agent") != self.source() or any(
            name not in saved or saved[name] != value for name, value in self.options.items()
        ):
            raise UserInputError(
                str(path),
                field="settings",
                found=saved,
                expected=f"a checkpoint of {self.source()} with options {self.options}",
            )
        self.ddpg.load_state_dict(state)

    def parameter_count(self) -> int:
        """Trained parameters of the actor and the critic(s), cut links excluded."""
        return self.ddpg.actor.trained_parameter_count() + sum(
            critic.net.trained_parameter_count() for critic in self.ddpg.critics
        )
