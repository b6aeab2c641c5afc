"""The bound model of a plant's nonlinear one-period step, for certification.

A plant's bundle may declare one (:attr:`benchmark.plants.bundle.PlantBundle.step_bounds`,
a factory of :class:`StepEnclosure`): the plant's step ``s' = f(s, u, d)`` in floats,
and as a sound first-order Taylor model (:mod:`benchmark.taylor`) over boxes of its
inputs. ``benchmark certify --model plant`` certifies on it
(:class:`benchmark.safety.plant_model.PlantModel`); the cart-pole's is
:mod:`benchmark.plants.cartpole.step_bounds`.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from benchmark.taylor import Taylor


class StepEnclosure(Protocol):
    """A plant's one-period step in floats and as a Taylor model."""

    description: str
    """What the model is (equations, integrator, parameters), for the certificate."""

    def step(self, states: np.ndarray, actions: np.ndarray, disturbances: np.ndarray) -> np.ndarray:
        """``s'`` ``(N, n)`` in floats of states ``(N, n)``, actions ``(N, m)`` (within the
        actuator range) and disturbances ``(N, k)``."""
        ...

    def enclose(self, centre: np.ndarray, half: np.ndarray) -> list[Taylor]:
        """The ``n`` next-state components over boxes of inputs ``(s, u, d)``
        (``centre ± half``, ``(N, n + m + k)``, the actions within the actuator range),
        as sound Taylor models."""
        ...
