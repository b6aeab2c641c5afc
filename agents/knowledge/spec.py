"""What a plant's networks are told: their input features and the plant's symmetry.

A :class:`KnowledgeSpec` turns an observation (the state error ``s``, shape ``(..., n)``)
into the network features: each state divided by its scale, except angles, which become
``sin`` and ``cos`` of the angle. It also records how the states are recovered from the
features near the set point (``s ≈ L f``, used to write known quadratic forms of ``s``
in the features) and whether the plant's closed loop is odd-symmetric (invariant under
``(s, a) → (−s, −a)``), which decides the parity edits of the networks
(:func:`agents.phyn.phyn_network`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class KnowledgeSpec:
    """Features and symmetry of one plant.

    Attributes:
        plant: plant name.
        state_names: the states, shape ``(n,)``.
        scale: divisor of each non-angle state, shape ``(n,)`` (angles: unused).
        angles: indices of states fed as ``(sin, cos)``.
        odd_symmetric: True if dynamics, disturbance, task and rewards are invariant
            under ``(s, a) → (−s, −a)`` (then the optimal critic is even and an odd
            optimal residual policy exists).
        rationale: why, in words.
    """

    plant: str
    state_names: tuple[str, ...]
    scale: np.ndarray
    angles: tuple[int, ...] = ()
    odd_symmetric: bool = False
    rationale: str = ""

    def feature_names(self) -> tuple[str, ...]:
        names: list[str] = []
        for i, name in enumerate(self.state_names):
            names += [f"sin({name})", f"cos({name})"] if i in self.angles else [name]
        return tuple(names)

    @property
    def n_features(self) -> int:
        return len(self.state_names) + len(self.angles)

    def _columns(self) -> tuple[list[int], list[int], list[int]]:
        """Feature columns of the scaled states, of the sines and of the cosines."""
        linear, sines, cosines, col = [], [], [], 0
        for i in range(len(self.state_names)):
            if i in self.angles:
                sines.append(col)
                cosines.append(col + 1)
                col += 2
            else:
                linear.append(col)
                col += 1
        return linear, sines, cosines

    def features(self, observation: np.ndarray) -> np.ndarray:
        """Features of observations, ``(..., n) -> (..., n_features)``, float32."""
        s = np.asarray(observation, dtype=np.float64)
        if not self.angles:
            return (s / self.scale).astype(np.float32)
        linear, sines, cosines = self._columns()
        angles = list(self.angles)
        states = [i for i in range(len(self.state_names)) if i not in self.angles]
        out = np.empty((*s.shape[:-1], self.n_features), dtype=np.float32)
        out[..., linear] = s[..., states] / self.scale[states]
        out[..., sines] = np.sin(s[..., angles])
        out[..., cosines] = np.cos(s[..., angles])
        return out

    def state_from_features(self) -> np.ndarray:
        """``L`` with ``s ≈ L f`` near the set point (``θ ≈ sin θ``), shape ``(n, n_features)``."""
        n = len(self.state_names)
        lift = np.zeros((n, self.n_features))
        linear, sines, _ = self._columns()
        states = [i for i in range(n) if i not in self.angles]
        for i, col in zip(states, linear, strict=True):
            lift[i, col] = self.scale[i]
        for i, col in zip(self.angles, sines, strict=True):
            lift[i, col] = 1.0
        return lift

    def feature_parity(self) -> np.ndarray | None:
        """Each feature's sign under ``s → −s`` (cosines are even), or None if the plant
        is not odd-symmetric."""
        if not self.odd_symmetric:
            return None
        parity = -np.ones(self.n_features, dtype=np.int64)
        parity[self._columns()[2]] = 1
        return parity


def observation_scale(low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """``max(|low|, |high|)`` per state: dividing by it maps the observation box into
    ``[-1, 1]`` and keeps the sign (so it commutes with ``s → −s``)."""
    return np.maximum(np.abs(np.asarray(low, float)), np.abs(np.asarray(high, float)))
