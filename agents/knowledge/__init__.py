"""Physics knowledge per plant: network features, symmetry, and the known critic part.

:func:`knowledge_for` picks the plant's :class:`~agents.knowledge.spec.KnowledgeSpec`
by ``spec.name`` (``cartpole``, ``a1``); any other plant gets its scaled state errors
as features and no symmetry edits. Each plant's module documents what it assumes and why.
"""

from __future__ import annotations

import gymnasium

from agents.knowledge.a1 import a1_knowledge
from agents.knowledge.cartpole import cartpole_knowledge
from agents.knowledge.spec import KnowledgeSpec, observation_scale
from benchmark.plant import PlantSpec

__all__ = ["KnowledgeSpec", "generic_knowledge", "knowledge_for"]


def generic_knowledge(spec: PlantSpec, observation_space: gymnasium.spaces.Box) -> KnowledgeSpec:
    """Scaled state errors, no symmetry: what is sound for a plant we know nothing about."""
    return KnowledgeSpec(
        plant=spec.name,
        state_names=spec.state_names,
        scale=observation_scale(observation_space.low, observation_space.high),
        rationale="unknown plant: scaled state errors, no symmetry edits",
    )


def knowledge_for(spec: PlantSpec, observation_space: gymnasium.spaces.Box) -> KnowledgeSpec:
    """The knowledge spec of ``spec``'s plant."""
    if spec.name == "cartpole":
        return cartpole_knowledge(spec, observation_space)
    if spec.name == "a1":
        return a1_knowledge(spec, observation_space)
    return generic_knowledge(spec, observation_space)
