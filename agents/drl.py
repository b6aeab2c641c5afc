"""``drl``: pure DRL (METHOD §4): ``u = clip(scale · a, bounds)``, CLF reward, MLP.

The CLF reward ``sᵀPs − s'ᵀPs'`` (Westenbroek et al., CoRL 2022) uses the design's
``P``; the networks are MLPs, 128-128-128 ReLU by default. The action scale defaults to
the actuator half-range (cart-pole: 15 N).
"""

from __future__ import annotations

from typing import Any, ClassVar

from agents.api import AgentContext, Option
from agents.learner import DDPGAgent, ddpg_options, network_options, scale_option


class DRLAgent(DDPGAgent):
    """Pure DRL with DDPG (see the module docstring)."""

    name = "drl"
    fixed_settings: ClassVar[dict[str, Any]] = {
        "residual": False,
        "reward": "clf",
        "network": "mlp",
    }

    @classmethod
    def option_schema(cls, context: AgentContext) -> dict[str, Option]:
        return {
            **scale_option(context, 1.0),
            **network_options(context, "mlp"),
            **ddpg_options(context),
        }
