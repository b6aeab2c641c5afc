"""What a plant's networks are told: their input features and the plant's symmetry.

A :class:`KnowledgeSpec` turns an observation (the state error ``s``, shape ``(..., n)``)
into the network features: each state divided by its scale, except angles, which become
``sin`` and ``cos`` of the angle, and states the physics says are irrelevant, which are
dropped. It also records how the states are recovered from the
features near the set point (``s ≈ L f``, used to write known quadratic forms of ``s``
in the features) and whether the plant's closed loop is odd-symmetric (invariant under
``(s, a) → (−s, −a)``), which decides the parity edits of the networks
(:func:`agents.phyn.phyn_network`).

Each bundled plant's folder has its own ``knowledge.py`` that documents what it assumes
and why; a plant file names the knowledge it gets (``knowledge: cartpole``, or
``knowledge: generic`` for :func:`generic_knowledge`). A plant's odd symmetry is a
symmetry of the whole problem only where the task and the spaces are symmetric too
(:func:`task_asymmetry`): a plant file that takes the cart-pole's knowledge with a
one-sided failure limit gets its features without the symmetry.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import gymnasium
import numpy as np

from benchmark.plants.interface import PlantSpec
from benchmark.plants.task import TaskSpec


@dataclass(frozen=True)
class KnowledgeSpec:
    """Features and symmetry of one plant.

    Attributes:
        plant: plant name.
        state_names: the states, shape ``(n,)``.
        scale: divisor of each non-angle state, shape ``(n,)`` (angles: unused).
        angles: indices of states fed as ``(sin, cos)``.
        dropped: indices of states the networks do not see (every link from them cut).
        odd_symmetric: True if dynamics, disturbance, task and rewards are invariant
            under ``(s, a) → (−s, −a)`` (then the optimal critic is even and an odd
            optimal residual policy exists).
        rationale: why, in words.
    """

    plant: str
    state_names: tuple[str, ...]
    scale: np.ndarray
    angles: tuple[int, ...] = ()
    dropped: tuple[int, ...] = ()
    odd_symmetric: bool = False
    rationale: str = ""

    @property
    def n_features(self) -> int:
        return len(self.state_names) + len(self.angles) - len(self.dropped)

    @cached_property
    def _layout(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """For each feature, its source state and divisor; the sine and cosine columns."""
        source, divisor, sines, cosines = [], [], [], []
        for i in range(len(self.state_names)):
            if i in self.angles:
                sines.append(len(source))
                cosines.append(len(source) + 1)
                source += [i, i]
                divisor += [1.0, 1.0]
            elif i not in self.dropped:
                source.append(i)
                divisor.append(float(self.scale[i]))
        return np.array(source), np.array(divisor), np.array(sines, int), np.array(cosines, int)

    def features(self, observation: np.ndarray) -> np.ndarray:
        """Features of observations, ``(..., n) -> (..., n_features)``, float32."""
        source, divisor, sines, cosines = self._layout
        out = np.asarray(observation, dtype=np.float64)[..., source] / divisor
        if self.angles:
            out[..., sines] = np.sin(out[..., sines])
            out[..., cosines] = np.cos(out[..., cosines])
        return out.astype(np.float32)

    def state_from_features(self) -> np.ndarray:
        """``L`` with ``s ≈ L f`` near the set point (``θ ≈ sin θ``), shape ``(n, n_features)``."""
        source, divisor, _, cosines = self._layout
        lift = np.zeros((len(self.state_names), self.n_features))
        lift[source, np.arange(self.n_features)] = divisor
        lift[:, cosines] = 0.0
        return lift

    def feature_parity(self) -> np.ndarray | None:
        """Each feature's sign under ``s → −s`` (cosines are even), or None if the plant
        is not odd-symmetric."""
        if not self.odd_symmetric:
            return None
        parity = -np.ones(self.n_features, dtype=np.int64)
        parity[self._layout[3]] = 1
        return parity


def observation_scale(low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """``max(|low|, |high|)`` per state: dividing by it maps the observation box into
    ``[-1, 1]`` and keeps the sign (so it commutes with ``s → −s``)."""
    return np.maximum(np.abs(np.asarray(low, float)), np.abs(np.asarray(high, float)))


GENERIC = "generic"
"""The plant-file ``knowledge`` that names :func:`generic_knowledge` (and the agents' own
defaults)."""


def generic_knowledge(spec: PlantSpec, observation_space: gymnasium.spaces.Box) -> KnowledgeSpec:
    """Scaled state errors, no symmetry: what is sound for a plant we know nothing about."""
    return KnowledgeSpec(
        plant=spec.name,
        state_names=spec.state_names,
        scale=observation_scale(observation_space.low, observation_space.high),
        rationale="unknown plant: scaled state errors, no symmetry edits",
    )


def task_asymmetry(
    spec: PlantSpec, task: TaskSpec, observation_space: gymnasium.spaces.Box
) -> str | None:
    """What breaks ``(s, a) → (−s, −a)`` outside the dynamics, or None if nothing: the
    safety box, the failure box, the reset range and the observation bounds (all on the
    error ``s``) and the actuator range must each be symmetric about zero for an odd
    plant to make the optimal critic even (an asymmetric failure limit ends episodes on
    one side only)."""
    boxes = [
        ("task.safety_box", spec.state_names, task.safety_low, task.safety_high),
        ("task.failure_box", spec.state_names, task.failure_low, task.failure_high),
        ("task.reset", spec.state_names, task.reset_low, task.reset_high),
        ("the observation bounds", spec.state_names, observation_space.low, observation_space.high),
        ("plant.action", spec.action_names, spec.action_low, spec.action_high),
    ]
    for where, names, low, high in boxes:
        low, high = np.asarray(low, np.float64), np.asarray(high, np.float64)
        for i in np.flatnonzero(low != -high):
            return f"{where} of {names[i]} is [{low[i]:g}, {high[i]:g}], not symmetric about 0"
    return None
