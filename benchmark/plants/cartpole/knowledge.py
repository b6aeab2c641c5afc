"""Physics knowledge of the cart-pole (METHOD §3) for Phy-DRL's networks.

Features. The networks see ``[x, ẋ, sin θ, cos θ, θ̇]`` (the authors' choice), each
non-angle state divided by its observation bound, so that the features lie in [-1, 1].

Symmetry (the link cuts). With ``(s, u) → (−s, −u)``:

* the dynamics are odd: ``sin θ``, ``θ̇² sin θ``, the viscous frictions ``−5 ẋ`` and
  ``−0.0011 θ̇`` and the force change sign, ``cos θ`` and ``cos² θ`` do not, so
  ``ẍ`` and ``θ̈`` change sign;
* the disturbance ``2(Beta(a,b) − Beta(a,b))`` is a difference of two independent draws
  of one law, so it is symmetric in distribution;
* the safety box, the failure box and the reset range are symmetric;
* both rewards (safety-embedded and CLF) are quadratic forms in ``s``, hence even;
* the residual ``F s`` is odd and the actuator range ``±15 N`` is symmetric.

So the optimal action value is even, ``Q(−s, −a) = Q(s, a)``, and an odd optimal policy
exists (mirror any optimal policy's half-space choice). The critic therefore keeps only
even first-layer monomials of ``[features, a]`` (``cos θ``, ``cos² θ`` and the 15
products of two odd inputs: 17 of 27); the actor keeps only odd ones (the four odd
features and their products with ``cos θ``: 8 of 20), has no biases and uses ``tanh``.
:func:`agents.phyn.phyn_network` states why these edits are exact; they lose nothing in
the limit of width (an even function is a function of the degree-2 monomials; sums of
``tanh(w·z)`` without bias are dense in the odd continuous functions, since every odd
Taylor coefficient of tanh is nonzero).

What is *not* cut. The dynamics do not depend on ``x`` (translation invariance), but
the task does (the safety box bounds ``x`` and ``P`` couples ``x`` to the other
states), so no link from ``x`` is cut. The known critic part is derived from the
linear model for every plant alike (:mod:`agents.known_critic`).
"""

from __future__ import annotations

import gymnasium

from benchmark.plants.interface import PlantSpec
from benchmark.plants.knowledge import KnowledgeSpec, observation_scale

RATIONALE = (
    "cart-pole dynamics are odd under (s, u) -> (-s, -u), the Beta-difference "
    "disturbance is symmetric, boxes are symmetric and rewards are quadratic: "
    "critic even (keep even monomials), actor odd (odd monomials, no bias, tanh)"
)


def cartpole_knowledge(spec: PlantSpec, observation_space: gymnasium.spaces.Box) -> KnowledgeSpec:
    """Features ``[x, ẋ, sin θ, cos θ, θ̇]`` (scaled by the observation bounds) and the
    odd symmetry of the cart-pole."""
    return KnowledgeSpec(
        plant=spec.name,
        state_names=spec.state_names,
        scale=observation_scale(observation_space.low, observation_space.high),
        angles=(spec.state_index("theta"),),
        odd_symmetric=True,
        rationale=RATIONALE,
    )
