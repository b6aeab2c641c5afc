"""The cart-pole's one-period step as its FMU computes it, in floats and as a Taylor model.

The equations, integrator and step size are those of ``fmus/cartpole/cartpole.c`` (the
ground truth; METHOD §3): with ``M = m_c + m_p`` and ``l = length_pole / 2``::

    temp = (u + m_p l θ̇² sin θ − f_c ẋ) / M
    θ̈    = (g sin θ − cos θ · temp − f_p θ̇ / (m_p l)) / (l (4/3 − m_p cos² θ / M)) + d_θ
    ẍ    = temp − m_p l θ̈_0 cos θ / M + d_x

(``θ̈_0`` the pole's acceleration before its disturbance ``d_θ`` is added), integrated
over one control period ``h`` by ``n = ceil(h / solver_step − 1e-9)`` classical RK4
substeps of ``h / n`` (``integrator: 0``), or by one explicit Euler step of ``h``
(``integrator: 1``), the inputs held over the period. :meth:`CartPoleStep.step` runs it
in float64, vectorised; :meth:`CartPoleStep.enclose` runs the same operations on
:class:`~benchmark.taylor.Taylor` models, which makes it a sound enclosure of
the exact map; the denominator ``l (4/3 − m_p cos² θ / M) ≥ l (4/3 − m_p / M) > 0``
keeps the reciprocal's range off 0 wherever ``cos²``'s enclosure stays near ``[0, 1]``.
The FMU's own float step differs from the exact map by its rounding, about 1e-15 of
each state over ten substeps; :data:`FMU_ROUNDING` adds that to every remainder.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from benchmark.errors import UserInputError
from benchmark.plants.interface import PlantSpec, plant_source
from benchmark.taylor import Taylor

STATE_NAMES = ("x", "x_dot", "theta", "theta_dot")
PARAMETER_NAMES = (
    "mass_cart",
    "mass_pole",
    "length_pole",
    "friction_cart",
    "friction_pole",
    "gravity",
    "solver_step",
    "integrator",
)
FMU_ROUNDING = 1e-12
"""Margin for the FMU's float rounding, relative to ``1 + |s'_i|``."""


@dataclass(frozen=True)
class Operations:
    """The nonlinear functions of the equations, for floats or for Taylor models."""

    sin: Callable[[Any], Any]
    cos: Callable[[Any], Any]
    square: Callable[[Any], Any]


FLOATS = Operations(np.sin, np.cos, np.square)
TAYLOR = Operations(Taylor.sin, Taylor.cos, Taylor.square)


@dataclass(frozen=True)
class CartPoleStep:
    """The cart-pole's step (module docstring), for one set of parameters.

    Attributes:
        mass_cart, mass_pole, length_pole, friction_cart, friction_pole, gravity: the
            FMU's parameters [kg, kg, m, N s/m, N m s, m/s²].
        period: the control period ``h`` [s].
        substeps: RK4 substeps per period (ignored by Euler).
        euler: one explicit Euler step per period instead.
    """

    mass_cart: float
    mass_pole: float
    length_pole: float
    friction_cart: float
    friction_pole: float
    gravity: float
    period: float
    substeps: int
    euler: bool

    @property
    def description(self) -> str:
        integrator = "one explicit Euler step" if self.euler else f"RK4, {self.substeps} substeps"
        return (
            f"cart-pole FMU equations (fmus/cartpole/cartpole.c), {integrator} per "
            f"{self.period:.6g} s; m_c={self.mass_cart:g}, m_p={self.mass_pole:g}, "
            f"length={self.length_pole:g}, f_c={self.friction_cart:g}, "
            f"f_p={self.friction_pole:g}, g={self.gravity:g}"
        )

    def _derivatives(self, s: list, force: Any, dist: list, ops: Operations) -> list:
        """``d/dt [x, ẋ, θ, θ̇]`` as ``derivatives`` of ``cartpole.c`` computes it."""
        m_p, total = self.mass_pole, self.mass_cart + self.mass_pole
        l_half = 0.5 * self.length_pole
        x_dot, theta, theta_dot = s[1], s[2], s[3]
        sin_t, cos_t = ops.sin(theta), ops.cos(theta)
        temp = (
            force + m_p * l_half * ops.square(theta_dot) * sin_t - self.friction_cart * x_dot
        ) / total
        theta_acc = (
            self.gravity * sin_t - cos_t * temp - self.friction_pole * theta_dot / (m_p * l_half)
        ) / (l_half * (4.0 / 3.0 - m_p * ops.square(cos_t) / total))
        x_acc = temp - m_p * l_half * theta_acc * cos_t / total
        return [x_dot, x_acc + dist[0], theta_dot, theta_acc + dist[1]]

    def _advance(self, s: list, force: Any, dist: list, ops: Operations) -> list:
        """One control period from ``s`` (module docstring: RK4 substeps, or Euler)."""
        if self.euler:
            ds = self._derivatives(s, force, dist, ops)
            return [a + self.period * b for a, b in zip(s, ds, strict=True)]
        dt = self.period / self.substeps
        for _ in range(self.substeps):
            k1 = self._derivatives(s, force, dist, ops)
            k2 = self._derivatives([a + 0.5 * dt * b for a, b in zip(s, k1, strict=True)],
                                   force, dist, ops)  # fmt: skip
            k3 = self._derivatives([a + 0.5 * dt * b for a, b in zip(s, k2, strict=True)],
                                   force, dist, ops)  # fmt: skip
            k4 = self._derivatives([a + dt * b for a, b in zip(s, k3, strict=True)],
                                   force, dist, ops)  # fmt: skip
            s = [
                a + dt / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4, strict=True)
            ]
        return s

    def step(self, states: np.ndarray, actions: np.ndarray, disturbances: np.ndarray) -> np.ndarray:
        """``s'`` ``(N, 4)`` of states ``(N, 4)``, forces ``(N, 1)`` (clipped by the
        caller) and disturbances ``(N, 2)``, in float64."""
        s = [states[:, i] for i in range(4)]
        dist = [disturbances[:, 0], disturbances[:, 1]]
        return np.stack(self._advance(s, actions[:, 0], dist, FLOATS), axis=1)

    def enclose(self, centre: np.ndarray, half: np.ndarray) -> list[Taylor]:
        """The four next-state components over boxes of ``(s, u, d)`` (``(N, 7)``)."""
        inputs = Taylor.inputs(centre, half)
        out = self._advance(inputs[:4], inputs[4], inputs[5:7], TAYLOR)
        return [
            Taylor(t.value, t.gradient, t.remainder + FMU_ROUNDING * (1 + np.abs(t.value)), half)
            for t in out
        ]


def cartpole_step_bounds(spec: PlantSpec, parameters: Mapping[str, float]) -> CartPoleStep:
    """The step of the cart-pole FMU ``spec`` names, with ``parameters`` (its values of
    :data:`PARAMETER_NAMES`); refused unless the plant has the cart-pole's states, one
    action and two disturbance inputs, and the parameters are the FMU's."""
    names = (tuple(spec.state_names), len(spec.action_names), len(spec.disturbance_names))
    missing = [p for p in PARAMETER_NAMES if p not in parameters]
    if names != (STATE_NAMES, 1, 2) or missing:
        raise UserInputError(
            plant_source(spec),
            field="knowledge (the cart-pole's step bounds, --model plant)",
            found=f"states {spec.state_names}, actions {spec.action_names}, disturbances "
            f"{spec.disturbance_names}, parameters {sorted(parameters)}",
            expected=f"the cart-pole FMU: states {STATE_NAMES}, one force, two disturbance "
            f"accelerations, parameters {PARAMETER_NAMES}",
        )
    euler = float(parameters["integrator"]) == 1.0
    h = float(spec.control_period)
    return CartPoleStep(
        mass_cart=float(parameters["mass_cart"]),
        mass_pole=float(parameters["mass_pole"]),
        length_pole=float(parameters["length_pole"]),
        friction_cart=float(parameters["friction_cart"]),
        friction_pole=float(parameters["friction_pole"]),
        gravity=float(parameters["gravity"]),
        period=h,
        substeps=max(1, math.ceil(h / float(parameters["solver_step"]) - 1e-9)),
        euler=euler,
    )
