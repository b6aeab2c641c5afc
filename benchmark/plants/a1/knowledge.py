"""Physics knowledge of the Unitree A1 (METHOD §5) for Phy-DRL's networks.

Features. The state errors (CoM position, roll/pitch/yaw, body-frame linear velocity,
angular rates), each divided by its observation bound. The angle errors stay small in
walking (a fall ends the episode), so they are fed as they are, not as sin/cos.

Cut: every link from the world position ``x, y``. The robot on a flat, uniform floor is
invariant under horizontal translation, and neither the safety design (``P`` and ``F``
have zero rows and columns for ``x, y``: they are not in the design's states) nor the
rewards built from it depend on ``x, y``; so the optimal policy and action value do not
depend on them, and the networks do not see them (they would only see a drifting input).

No other cuts, and why:

* the full sign flip ``(s, a) → (−s, −a)`` is not a symmetry: gravity acts on the
  height error one way only, and the set point carries a commanded forward velocity;
* the left-right mirror (``y``, roll, yaw, ``v_y``, roll and yaw rates flip) is a
  symmetry of the robot, but not of what the agent sees: the trot's phase (which
  diagonal pair is in stance) is not in the observation and is not mirrored, so the
  optimal policy of the observed state need not be mirror-odd;
* the linear CoM model decouples the axes (a double integrator per axis), but the true
  robot couples them through the stance forces and the friction pyramid, so cutting
  cross-axis links would contradict the plant, not just the model.

The known critic part from the linear model applies as for every plant
(:mod:`agents.known_critic`).
"""

from __future__ import annotations

import gymnasium

from benchmark.plants.interface import PlantSpec
from benchmark.plants.knowledge import KnowledgeSpec, observation_scale

RATIONALE = (
    "translation invariance: links from the world x, y are cut; no sound symmetry: gravity "
    "and the velocity command break (s, a) -> (-s, -a), the hidden gait phase breaks the "
    "left-right mirror"
)
TRANSLATION_INVARIANT = ("x", "y")


def a1_knowledge(spec: PlantSpec, observation_space: gymnasium.spaces.Box) -> KnowledgeSpec:
    """The A1's scaled state errors but the world position, without symmetry edits."""
    return KnowledgeSpec(
        plant=spec.name,
        state_names=spec.state_names,
        scale=observation_scale(observation_space.low, observation_space.high),
        dropped=tuple(spec.state_index(name) for name in TRANSLATION_INVARIANT),
        odd_symmetric=False,
        rationale=RATIONALE,
    )
