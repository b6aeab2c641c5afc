"""The Unitree A1 quadruped in MuJoCo with its model-based trot controller (METHOD §5).

This folder is the whole plant: ``plant.yaml`` (interface, task, design inputs), the
MuJoCo model ``a1.xml``, the plant adapter (:mod:`.adapter`, kind ``a1``) over the
locomotion controller (:mod:`.controller` and the gait, swing, stance-QP and kinematics
modules), the centre-of-mass linear model (:mod:`.linear_model`), the physics knowledge
of its networks (:mod:`.knowledge`) and the learning agents' defaults on it. The adapter
(and MuJoCo) is imported only when an A1 is opened.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from benchmark.plants.a1.knowledge import a1_knowledge
from benchmark.plants.a1.linear_model import a1_com_linear_model
from benchmark.plants.bundle import AgentDefaults, PlantBundle
from benchmark.plants.interface import Plant, PlantSpec

if TYPE_CHECKING:
    from benchmark.plants.batched import PlantBatch

A1_BATCH_SIZE = 512
"""The most A1 robots a batch opens (each a MuJoCo model and data of its own, about
2.7 MB: a map of 36 cells × 10 episodes is 1 GB)."""


def open_a1(spec: PlantSpec, rng: np.random.Generator | None) -> Plant:
    """The MuJoCo A1 behind ``spec`` (imports MuJoCo)."""
    from benchmark.plants.a1.adapter import A1Plant

    return A1Plant(spec, rng=rng)


def open_a1_batch(plants: list[Plant]) -> PlantBatch:
    """The A1 robots ``plants`` stepped together, their controller ticks at once above
    the break-even (:mod:`.plant_batch`)."""
    from benchmark.plants.a1.plant_batch import A1PlantBatch

    return A1PlantBatch(plants)


BUNDLE = PlantBundle(
    name="a1",
    linear_models={"a1_com": a1_com_linear_model},
    knowledge=a1_knowledge,
    # METHOD §4: γ = 0.2 on the A1; the authors' A1 reward is 0.01 (…).
    agent_defaults=AgentDefaults(gamma=0.2, reward_scale=0.01),
    adapter=open_a1,
    batch=open_a1_batch,
    batch_size=A1_BATCH_SIZE,
)
