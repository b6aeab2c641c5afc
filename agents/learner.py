"""The learning agents' common body: the Agent API over the DDPG core.

A :class:`DDPGAgent` turns observations into network features (the plant's
:func:`knowledge <benchmark.plants.bundle.plant_knowledge>`), DRL actions ``a ∈ [-1, 1]`` into plant actions::

    u = clip(scale · a + F s, action bounds)     residual (Phy-DRL)
    u = clip(scale · a, action bounds)           pure DRL

and computes its own training reward from ``(s, s')`` (:mod:`benchmark.safety.rewards`):
the safety-embedded reward ``sᵀĀᵀPĀs − s'ᵀPs'`` or the CLF reward ``sᵀPs − s'ᵀPs'``,
times ``reward_scale``. Its networks are PhyN or MLP (:mod:`agents.phyn`).

``observe`` stores the DRL action that yields the plant action it is given,
``clip((u − F s) / scale, ±1)``: exact whenever ``u`` came from :meth:`act`, and a valid
action for any ``u`` inside the bounds.

The options are declared by each agent (``drl``, ``phydrl``, ``mbdrl``) from the
builders below; per-plant defaults come from the plant's bundle (:class:`benchmark.plants.bundle.AgentDefaults`). Settings an agent does
not expose as options are fixed in its ``fixed_settings``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch

from agents.api import Agent, AgentContext, Option
from agents.ddpg import DDPG, DDPGConfig
from agents.known_critic import monomial_coefficients, reward_quadratic
from agents.phyn import (
    ACTIVATIONS,
    ODD_ACTIVATIONS,
    PhyNetwork,
    mlp_network,
    monomials,
    phyn_network,
)
from benchmark.errors import UserInputError
from benchmark.plants.bundle import agent_defaults, plant_knowledge
from benchmark.safety.rewards import quadratic_reward, reward_forms

MLP_HIDDEN = [128, 128, 128]
"""The authors' MLP: 128-128-128 ReLU (METHOD §4)."""


def ddpg_options(context: AgentContext) -> dict[str, Option]:
    """The DDPG hyperparameters and the reward factor, with per-plant defaults."""
    d, plant = DDPGConfig(), agent_defaults(context.spec)
    gamma = d.gamma if plant.gamma is None else plant.gamma
    return {
        "gamma": Option(gamma, (float,), "discount factor", low=0, high=1),
        "tau": Option(d.tau, (float,), "soft target update rate", low=0, high=1),
        "actor_lr": Option(d.actor_lr, (float,), "actor Adam learning rate", low=0),
        "critic_lr": Option(d.critic_lr, (float,), "critic Adam learning rate", low=0),
        "batch_size": Option(d.batch_size, (int,), "transitions per update", low=1),
        "buffer_capacity": Option(
            d.buffer_capacity, (int,), "replay buffer size (transitions)", low=1
        ),
        "prefill": Option(d.prefill, (int,), "transitions before the first update", low=1),
        "target_noise": Option(d.target_noise, (float,), "target smoothing noise std", low=0),
        "target_noise_clip": Option(
            d.target_noise_clip, (float,), "target smoothing noise clip", low=0
        ),
        "exploration_noise": Option(
            d.exploration_noise, (float,), "std of Gaussian noise on the DRL action", low=0
        ),
        "twin_critics": Option(d.twin_critics, (bool,), "TD3 twin critics"),
        "policy_delay": Option(d.policy_delay, (int,), "critic updates per actor update", low=1),
        "reward_scale": Option(
            plant.reward_scale, (float,), "factor on the training reward", low=0
        ),
    }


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


def network_options(context: AgentContext, network: str) -> dict[str, Option]:
    """Widths and activations, with defaults for ``network`` (``"mlp"`` or ``"phyn"``)."""
    if network == "mlp":
        actor_hidden, critic_hidden, actor_act = MLP_HIDDEN, MLP_HIDDEN, "relu"
    else:
        defaults = agent_defaults(context.spec)
        actor_hidden = list(defaults.phyn_actor_hidden)
        critic_hidden = list(defaults.phyn_critic_hidden)
        actor_act = "tanh"
    return {
        "actor_hidden": Option(actor_hidden, (list,), "actor hidden widths", low=1, item=int),
        "critic_hidden": Option(critic_hidden, (list,), "critic hidden widths", low=1, item=int),
        "actor_activation": Option(actor_act, (str,), "actor hidden activation", ACTIVATIONS),
        "critic_activation": Option("relu", (str,), "critic hidden activation", ACTIVATIONS),
    }


def phyn_options(context: AgentContext) -> dict[str, Option]:
    """PhyN editing: augmentation order, symmetry cuts, known critic part."""
    symmetric = plant_knowledge(context.spec, context.observation_space).odd_symmetric
    return {
        "order": Option(2, (int,), "augmentation order of the first layer", low=1, high=3),
        "symmetry": Option(symmetric, (bool,), "cut links by the plant's odd symmetry"),
        "known_critic": Option(True, (bool,), "add the linear model's known reward to Q"),
    }


class DDPGAgent(Agent):
    """Shared body of ``drl``, ``phydrl`` and ``mbdrl`` (see the module docstring)."""

    fixed_settings: ClassVar[dict[str, Any]] = {}
    """Settings that are not options of this agent (e.g. ``drl``'s ``residual: false``)."""

    @classmethod
    def fixed_settings_for(cls, context: AgentContext) -> dict[str, Any]:
        """:attr:`fixed_settings` (an agent whose fixed settings follow an option overrides
        this)."""
        return dict(cls.fixed_settings)

    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)
        torch.set_num_threads(context.torch_threads)
        self.settings = {**self.fixed_settings_for(context), **self.options}
        s = self.settings
        self.knowledge = plant_knowledge(context.spec, context.observation_space)
        m = context.spec.n_action
        self.low = np.asarray(context.action_space.low, dtype=np.float64)
        self.high = np.asarray(context.action_space.high, dtype=np.float64)
        self.scale = np.broadcast_to(np.asarray(s["scale"], dtype=np.float64), (m,)).copy()
        self.gain = np.asarray(context.design.F, dtype=np.float64)
        self.residual = bool(s["residual"])
        self.reward_scale = float(s["reward_scale"])
        z, p = reward_forms(context.design, s["reward"])
        self.reward_forms = (self.reward_scale * z, self.reward_scale * p)
        config = DDPGConfig(**{k: s[k] for k in DDPGConfig.__dataclass_fields__})
        generator = torch.Generator().manual_seed(int(context.rng.integers(2**62)))
        actor, make_critic = self._networks(generator)
        self.ddpg = DDPG(actor, make_critic, self.knowledge.n_features, m, config, context.rng)

    @classmethod
    def checked_options(cls, context: AgentContext) -> dict[str, Any]:
        """The options, checked one by one and then against each other and the plant."""
        options = super().checked_options(context)
        settings, source = {**cls.fixed_settings_for(context), **options}, cls.source()
        n_action = context.spec.n_action
        if len(np.atleast_1d(settings["scale"])) not in (1, n_action):
            raise UserInputError(
                source,
                field="options.scale",
                found=settings["scale"],
                expected=f"a number or {n_action} numbers",
            )
        if settings["network"] != "phyn" or not settings["symmetry"]:
            return options
        knowledge = plant_knowledge(context.spec, context.observation_space)
        if not knowledge.odd_symmetric:
            raise UserInputError(
                source,
                field="options.symmetry",
                found=True,
                expected=f"false: {knowledge.plant} has no sound symmetry ({knowledge.rationale})",
            )
        if settings["actor_activation"] not in ODD_ACTIVATIONS:
            raise UserInputError(
                source,
                field="options.actor_activation",
                found=settings["actor_activation"],
                expected=f"one of {ODD_ACTIVATIONS} (the odd actor of symmetry: true)",
            )
        return options

    def _networks(self, generator: torch.Generator) -> tuple[PhyNetwork, Callable[[], PhyNetwork]]:
        """The actor and a factory of critics, as the settings ask."""
        s, d, m = self.settings, self.knowledge.n_features, self.context.spec.n_action
        if s["network"] == "mlp":
            actor = mlp_network(
                d, m, s["actor_hidden"], s["actor_activation"], "tanh", generator=generator
            )

            def make_mlp_critic() -> PhyNetwork:
                return mlp_network(
                    d + m, 1, s["critic_hidden"], s["critic_activation"], "identity", generator
                )

            return actor, make_mlp_critic
        parity = self.knowledge.feature_parity() if s["symmetry"] else None
        critic_parity = None if parity is None else np.concatenate([parity, -np.ones(m, int)])
        known = None
        if s["known_critic"]:
            quadratic = self.reward_scale * reward_quadratic(
                self.context.design, self.scale, self.residual, s["reward"]
            )
            features_to_states = self.knowledge.state_from_features()
            lift = np.block(
                [
                    [features_to_states, np.zeros((len(features_to_states), m))],
                    [np.zeros((m, d)), np.eye(m)],
                ]
            )
            known = monomial_coefficients(quadratic, lift, monomials(d + m, s["order"]))[None]
        actor = phyn_network(
            d,
            m,
            s["actor_hidden"],
            s["order"],
            s["actor_activation"],
            "tanh",
            input_parity=parity,
            output_parity=None if parity is None else -1,
            generator=generator,
        )

        def make_phyn_critic() -> PhyNetwork:
            return phyn_network(
                d + m,
                1,
                s["critic_hidden"],
                s["order"],
                s["critic_activation"],
                "identity",
                input_parity=critic_parity,
                output_parity=None if parity is None else 1,
                known=known,
                generator=generator,
            )

        return actor, make_phyn_critic

    def plant_action(self, obs: np.ndarray, drl_action: np.ndarray) -> np.ndarray:
        """``clip(scale · a (+ F s), bounds)``; obs ``(..., n)``, actions ``(..., m)``."""
        u = drl_action * self.scale
        if self.residual:
            u += obs @ self.gain.T
        return np.minimum(np.maximum(u, self.low), self.high)

    def drl_action(self, obs: np.ndarray, plant_action: np.ndarray) -> np.ndarray:
        """The DRL action in [-1, 1] that yields ``plant_action`` (see module docstring)."""
        u = np.asarray(plant_action, dtype=np.float64)
        if self.residual:
            u = u - obs @ self.gain.T
        return np.minimum(np.maximum(u / self.scale, -1.0), 1.0)

    def training_reward(self, obs: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        """The agent's reward ``reward_scale · (sᵀ Z s − s'ᵀ P s')`` of transitions
        ``(..., n) -> (...)`` (:func:`benchmark.safety.rewards.reward_forms`)."""
        return quadratic_reward(self.reward_forms, obs, next_obs)

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        features = self.knowledge.features(observation)
        return self.plant_action(observation, self.ddpg.act(features, explore))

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
            self.knowledge.features(obs),
            self.drl_action(obs, action),
            self.training_reward(obs, next_obs),
            self.knowledge.features(next_obs),
            terminated,
        )

    def update(self) -> dict[str, float]:
        return self.ddpg.update()

    def save(self, path: Path) -> None:
        """Networks, targets and optimiser states (the replay buffer is not saved)."""
        torch.save(
            {"agent": self.source(), "settings": self.settings, **self.ddpg.state_dict()}, path
        )

    def load(self, path: Path) -> None:
        state = torch.load(path, weights_only=False)
        if state.get("agent") != self.source() or state.get("settings") != self.settings:
            raise UserInputError(
                str(path),
                field="settings",
                found=state.get("settings"),
                expected=f"a checkpoint of {self.source()} with settings {self.settings}",
            )
        self.ddpg.load_state_dict(state)

    def parameter_count(self) -> int:
        """Trained parameters of the actor and the critic(s), cut links excluded."""
        return self.ddpg.actor.trained_parameter_count() + sum(
            critic.net.trained_parameter_count() for critic in self.ddpg.critics
        )
