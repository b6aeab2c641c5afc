"""The cart-pole of Phy-DRL (METHOD §3): an FMI 3.0 FMU built from ``fmus/cartpole/``.

This folder is the whole plant: ``plant.yaml`` (interface, task, design inputs), the
authors' analytic linear model (:mod:`.linear_model`), the physics knowledge of its
networks (:mod:`.knowledge`), the bound model of its FMU's nonlinear step
(:mod:`.step_bounds`) and the learning agents' defaults on it.
"""

from benchmark.plants.bundle import AgentDefaults, PlantBundle
from benchmark.plants.cartpole.knowledge import cartpole_knowledge
from benchmark.plants.cartpole.linear_model import cartpole_linear_model
from benchmark.plants.cartpole.step_bounds import cartpole_step_bounds

BUNDLE = PlantBundle(
    name="cartpole",
    linear_models={"cartpole": cartpole_linear_model},
    knowledge=cartpole_knowledge,
    step_bounds=cartpole_step_bounds,
    # METHOD §4: PhyN 64-64 on the cart-pole; γ = 0.4 and reward factor 1 (the defaults).
    agent_defaults=AgentDefaults(phyn_actor_hidden=(64, 64), phyn_critic_hidden=(64, 64)),
)
