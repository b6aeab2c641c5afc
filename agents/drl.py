"""``drl``: pure DRL (METHOD §4): ``u = clip(scale · a, bounds)``, CLF reward, MLP.

The CLF reward ``sᵀPs − s'ᵀPs'`` (Westenbroek et al., CoRL 2022) uses the design's
``P``; the networks are MLPs, 128-128-128 ReLU by default. The action scale defaults to
the actuator half-range (cart-pole: 15 N).
"""

from __future__ import annotations

import numpy as np
import torch

from agents.api import AgentContext, Option
from agents.ddpg_agent import (
    MLP_HIDDEN,
    DDPGAgentBase,
    Networks,
    ddpg_options,
    mlp_networks,
    network_options,
    scale_option,
)


class DRLAgent(DDPGAgentBase):
    """Pure DRL with DDPG (see the module docstring)."""

    name = "drl"

    @classmethod
    def option_schema(cls, context: AgentContext) -> dict[str, Option]:
        return {
            **scale_option(context, 1.0),
            **network_options(MLP_HIDDEN, MLP_HIDDEN, "relu"),
            **ddpg_options(context),
        }

    @property
    def reward(self) -> str:
        """``"clf"``: ``sᵀPs − s'ᵀPs'``."""
        return "clf"

    def networks(self, generator: torch.Generator) -> Networks:
        """MLP actor and critics."""
        return mlp_networks(
            self.knowledge.n_features, self.context.spec.n_action, self.options, generator
        )

    def plant_action(self, obs: np.ndarray, drl_action: np.ndarray) -> np.ndarray:
        """``clip(scale · a, bounds)``."""
        return self.clip(drl_action * self.scale)

    def drl_action(self, obs: np.ndarray, plant_action: np.ndarray) -> np.ndarray:
        """``clip(u / scale, ±1)``."""
        u = np.asarray(plant_action, dtype=np.float64)
        return np.minimum(np.maximum(u / self.scale, -1.0), 1.0)
