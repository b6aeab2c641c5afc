"""The A1's centre-of-mass linear model (METHOD §5)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from benchmark.plants.linear_model import LinearModel

A1_COM_STATE_NAMES = ("x", "y", "z", "roll", "pitch", "yaw", "vx", "vy", "vz", "wx", "wy", "wz")
A1_COM_ACTION_NAMES = ("ax", "ay", "az", "droll", "dpitch", "dyaw")


def a1_com_linear_model(params: Mapping[str, float], dt: float) -> LinearModel:
    """The A1's centre of mass as six Euler-discretised double integrators (METHOD §5).

    State (12): CoM position ``x, y, z`` [m], ``roll, pitch, yaw`` [rad], linear velocity
    ``vx, vy, vz`` [m/s], angular rates ``wx, wy, wz`` [rad/s]; input (6): the CoM
    acceleration, linear [m/s²] then angular [rad/s²]. ``params`` is unused: the model does
    not depend on the robot's parameters. Linearised at zero attitude
    (body and world frames coincide, Euler-angle rates equal body rates) and without
    friction or gravity (the stance forces cancel gravity):
    ``position/orientation += dt·velocity``, ``velocity += dt·acceleration``.
    The authors' LMI used ``dt = 0.1`` with a Lyapunov-only reward; the harness designs at
    the agent's control period so that ``Ā = A + B F`` is the one-step closed loop that
    the safety-embedded reward and Theorem 5.3 compare transitions against.
    """
    a = np.eye(12)
    a[:6, 6:] = dt * np.eye(6)
    b = np.zeros((12, 6))
    b[6:, :] = dt * np.eye(6)
    return LinearModel(
        A=a, B=b, dt=dt, state_names=A1_COM_STATE_NAMES, action_names=A1_COM_ACTION_NAMES
    )
