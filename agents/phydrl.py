"""``phydrl``: Phy-DRL (METHOD §1, §4).

* residual action ``u = clip(scale · a + F s, bounds)`` (scale: a third of the actuator
  half-range by default, 5 N on the cart-pole);
* safety-embedded reward ``sᵀĀᵀPĀs − s'ᵀPs'``;
* PhyN actor and critic with the plant's knowledge (``benchmark/plants/<plant>/knowledge.py``): first
  layer augmented to order 2, symmetry link cuts where the plant has a symmetry, and
  the linear model's known reward as the critic's fixed part.

Ablations are options: ``residual: false`` (no ``F s``), ``reward: clf`` (no
safety-embedded reward), ``network: mlp`` (no PhyN; 128-128-128 ReLU by default),
``symmetry: false`` and ``known_critic: false`` (PhyN without those edits).
"""

from __future__ import annotations

from agents.api import AgentContext, Option
from agents.learner import DDPGAgent, ddpg_options, network_options, phyn_options, scale_option
from benchmark.safety.rewards import REWARDS

NETWORKS = ("phyn", "mlp")


class PhyDRLAgent(DDPGAgent):
    """Phy-DRL with DDPG (see the module docstring)."""

    name = "phydrl"

    @classmethod
    def option_schema(cls, context: AgentContext) -> dict[str, Option]:
        network = context.options.get("network", "phyn")
        return {
            **scale_option(context, 1.0 / 3.0),
            "residual": Option(True, (bool,), "add the model-based action F s"),
            "reward": Option("safety", (str,), "training reward", REWARDS),
            "network": Option("phyn", (str,), "actor and critic networks", NETWORKS),
            **network_options(context, "mlp" if network == "mlp" else "phyn"),
            **phyn_options(context),
            **ddpg_options(context),
        }
