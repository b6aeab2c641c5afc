"""The authors' linear model of the cart-pole (METHOD §3), from the plant's parameters."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from benchmark.errors import UserInputError
from benchmark.plants.linear_model import LinearModel

CARTPOLE_STATE_NAMES = ("x", "x_dot", "theta", "theta_dot")
CARTPOLE_ACTION_NAMES = ("force",)
CARTPOLE_PARAMETER_NAMES = ("mass_cart", "mass_pole", "length_pole", "gravity")


def cartpole_linear_model(params: Mapping[str, float], dt: float) -> LinearModel:
    """The cart-pole linearised upright, frictionless, Euler-discretised at ``dt`` seconds.

    ``params`` needs ``mass_cart`` ``m_c`` [kg], ``mass_pole`` ``m_p`` [kg],
    ``length_pole`` [m] (the full length; the equations use the half length
    ``l = length_pole / 2``) and ``gravity`` ``g`` [m/s²]; friction is left out. State
    ``(x, x_dot, theta, theta_dot)`` [m, m/s, rad, rad/s], input the force ``u`` [N].

    Derivation. With ``M = m_c + m_p``, the Barto/Florian equations without friction are
    ``temp = (u + m_p l θ̇² sinθ) / M``,
    ``θ̈ = (g sinθ − cosθ·temp) / (l (4/3 − m_p cos²θ / M))``,
    ``ẍ = temp − m_p l θ̈ cosθ / M``.
    At ``θ = θ̇ = u = 0`` the ``θ̇²`` terms and the derivative of ``cos²θ`` vanish, so with
    ``L = l (4/3 − m_p / M)``::

        ∂θ̈/∂θ = g / L                  ∂θ̈/∂u = −1 / (M L)
        ∂ẍ/∂θ = −(m_p l / M) · g / L    ∂ẍ/∂u = 1/M + (m_p l / M) / (M L)

    which fill ``Ac`` (rows ``ẋ, ẍ, θ̇, θ̈``) and ``Bc``; then ``A = I + dt·Ac``,
    ``B = dt·Bc``. Nominal parameters and ``dt = 1/30`` give METHOD §3's matrices.
    """
    missing = [name for name in CARTPOLE_PARAMETER_NAMES if name not in params]
    if missing:
        raise UserInputError(
            "cartpole linear model",
            field="parameters",
            found=sorted(params),
            expected=f"values for {CARTPOLE_PARAMETER_NAMES} (missing {missing})",
        )
    m_cart, m_pole = float(params["mass_cart"]), float(params["mass_pole"])
    half_length = float(params["length_pole"]) / 2.0
    gravity = float(params["gravity"])
    total_mass = m_cart + m_pole
    effective_length = half_length * (4.0 / 3.0 - m_pole / total_mass)
    coupling = m_pole * half_length / total_mass

    theta_acc_per_theta = gravity / effective_length
    theta_acc_per_force = -1.0 / (total_mass * effective_length)
    a_c = np.zeros((4, 4))
    a_c[0, 1] = 1.0
    a_c[1, 2] = -coupling * theta_acc_per_theta
    a_c[2, 3] = 1.0
    a_c[3, 2] = theta_acc_per_theta
    b_c = np.array(
        [[0.0], [1.0 / total_mass - coupling * theta_acc_per_force], [0.0], [theta_acc_per_force]]
    )
    return LinearModel(
        A=np.eye(4) + dt * a_c,
        B=dt * b_c,
        dt=dt,
        state_names=CARTPOLE_STATE_NAMES,
        action_names=CARTPOLE_ACTION_NAMES,
    )
