"""``phydrl``: Phy-DRL (METHOD §1, §4).

* residual action ``u = clip(scale · a + F s, bounds)`` (scale: a third of the actuator
  half-range by default, 5 N on the cart-pole; ``F s`` is ``residual_gain · F s`` when
  the design sets a gain, as the authors' ``1.2 · F_s s``, METHOD §8);
* safety-embedded reward ``sᵀĀᵀPĀs − s'ᵀPs'``;
* PhyN actor and critic with the plant's knowledge
  (``benchmark/plants/<plant>/knowledge.py``): first layer augmented to order 2,
  symmetry link cuts where the plant has a symmetry, and the linear model's known
  reward as the critic's fixed part (:mod:`agents.known_critic`).

Ablations are options: ``residual: false`` (no ``F s``), ``reward: clf`` (no
safety-embedded reward), ``network: mlp`` (no PhyN; 128-128-128 ReLU by default),
``symmetry: false`` and ``known_critic: false`` (PhyN without those edits).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from agents.api import AgentContext, Option
from agents.ddpg_agent import (
    MLP_HIDDEN,
    DDPGAgentBase,
    Networks,
    ddpg_options,
    initialised,
    mlp_networks,
    network_options,
    scale_option,
)
from agents.known_critic import monomial_coefficients, reward_quadratic
from agents.phyn import ODD_ACTIVATIONS, PhyNetwork, monomials, phyn_network
from benchmark.errors import UserInputError
from benchmark.plants.bundle import agent_defaults, plant_knowledge
from benchmark.safety.rewards import REWARDS

NETWORKS = ("phyn", "mlp")


class PhyDRLAgent(DDPGAgentBase):
    """Phy-DRL with DDPG (see the module docstring).

    Attributes:
        gain: ``residual_gain · F`` ``(m, n)``, the safety design's model-based gain.
    """

    name = "phydrl"

    @classmethod
    def option_schema(cls, context: AgentContext) -> dict[str, Option]:
        if context.options.get("network", "phyn") == "mlp":
            networks = network_options(MLP_HIDDEN, MLP_HIDDEN, "relu")
        else:
            defaults = agent_defaults(context.spec)
            networks = network_options(
                defaults.phyn_actor_hidden, defaults.phyn_critic_hidden, "tanh"
            )
        symmetric = plant_knowledge(
            context.spec, context.task, context.observation_space
        ).odd_symmetric
        return {
            **scale_option(context, 1.0 / 3.0),
            "residual": Option(True, (bool,), "add the model-based action F s"),
            "reward": Option("safety", (str,), "training reward", REWARDS),
            "network": Option("phyn", (str,), "actor and critic networks", NETWORKS),
            **networks,
            "order": Option(2, (int,), "augmentation order of the first layer", low=1, high=3),
            "symmetry": Option(symmetric, (bool,), "cut links by the plant's odd symmetry"),
            "known_critic": Option(True, (bool,), "add the linear model's known reward to Q"),
            **ddpg_options(context),
        }

    @classmethod
    def checked_options(cls, context: AgentContext) -> dict[str, Any]:
        """The options, and ``symmetry: true`` of a PhyN against the plant's knowledge
        and the actor's activation."""
        options = super().checked_options(context)
        if options["network"] != "phyn" or not options["symmetry"]:
            return options
        knowledge = plant_knowledge(context.spec, context.task, context.observation_space)
        if not knowledge.odd_symmetric:
            raise UserInputError(
                cls.source(),
                field="options.symmetry",
                found=True,
                expected=f"false: {knowledge.plant} has no sound symmetry ({knowledge.rationale})",
            )
        if options["actor_activation"] not in ODD_ACTIVATIONS:
            raise UserInputError(
                cls.source(),
                field="options.actor_activation",
                found=options["actor_activation"],
                expected=f"one of {ODD_ACTIVATIONS} (the odd actor of symmetry: true)",
            )
        return options

    def __init__(self, context: AgentContext) -> None:
        self.gain = np.asarray(context.design.residual_F, dtype=np.float64)
        super().__init__(context)

    @property
    def residual(self) -> bool:
        """Whether the plant action adds ``F s`` (option ``residual``)."""
        return self.options["residual"]

    @property
    def reward(self) -> str:
        """Option ``reward``: ``"safety"`` (``sᵀĀᵀPĀs − s'ᵀPs'``) or ``"clf"``."""
        return self.options["reward"]

    def plant_action(self, obs: np.ndarray, drl_action: np.ndarray) -> np.ndarray:
        """``clip(scale · a + F s, bounds)`` (without ``F s`` if not :attr:`residual`)."""
        u = drl_action * self.scale
        if self.residual:
            u += obs @ self.gain.T
        return self.clip(u)

    def drl_action(self, obs: np.ndarray, plant_action: np.ndarray) -> np.ndarray:
        """``clip((u − F s) / scale, ±1)`` (without ``F s`` if not :attr:`residual`)."""
        u = np.asarray(plant_action, dtype=np.float64)
        if self.residual:
            u = u - obs @ self.gain.T
        return np.minimum(np.maximum(u / self.scale, -1.0), 1.0)

    def networks(self, generator: torch.Generator) -> Networks:
        """PhyN actor and critics (option ``network: phyn``) or MLPs (``mlp``)."""
        o, d, m = self.options, self.knowledge.n_features, self.context.spec.n_action
        if o["network"] == "mlp":
            return mlp_networks(d, m, o, generator)
        parity = self.knowledge.feature_parity() if o["symmetry"] else None
        critic_parity = None if parity is None else np.concatenate([parity, -np.ones(m, int)])
        known = self._known_critic() if o["known_critic"] else None
        actor = phyn_network(
            d,
            m,
            o["actor_hidden"],
            o["order"],
            o["actor_activation"],
            "tanh",
            input_parity=parity,
            output_parity=None if parity is None else -1,
            generator=generator,
        )

        def make_critic() -> PhyNetwork:
            critic = phyn_network(
                d + m,
                1,
                o["critic_hidden"],
                o["order"],
                o["critic_activation"],
                "identity",
                input_parity=critic_parity,
                output_parity=None if parity is None else 1,
                known=known,
                generator=generator,
            )
            return initialised(critic, o, generator)

        return initialised(actor, o, generator), make_critic

    def _known_critic(self) -> np.ndarray:
        """The critic's known part ``(1, width)`` over its first-layer monomials: the
        training reward on the linear model (:mod:`agents.known_critic`)."""
        d, m = self.knowledge.n_features, self.context.spec.n_action
        quadratic = self.reward_scale * reward_quadratic(
            self.context.design, self.scale, self.residual, self.reward
        )
        features_to_states = self.knowledge.state_from_features()
        lift = np.block(
            [
                [features_to_states, np.zeros((len(features_to_states), m))],
                [np.zeros((m, d)), np.eye(m)],
            ]
        )
        return monomial_coefficients(quadratic, lift, monomials(d + m, self.options["order"]))[None]
