"""Swing feet: where to land (Raibert heuristic) and how to get there.

A swinging foot travels, in the world frame, from where it left the ground to a landing
point that is re-planned every controller tick:

    landing_xy = hip_xy + v_xy * (t_left + T_stance / 2) + k * (v_xy - v_cmd_xy)

where ``hip_xy`` is the point under the leg's thigh joint (heading frame, roll and pitch
ignored), ``v_xy`` the trunk's world velocity, ``t_left`` the swing time left and ``k``
the Raibert feedback gain (s). Horizontally the foot follows a smoothstep
``s = 3 p^2 - 2 p^3`` of the swing progress ``p``; vertically it rises by
``height (1 - cos 2 pi p) / 2`` above the line from lift-off to the ground, so it
leaves and lands with zero vertical velocity. The target is turned into joint angles by
the leg's inverse kinematics and tracked by a joint-space PD with velocity feed-forward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SwingSettings:
    """Swing-leg settings.

    Attributes:
        height: peak foot lift above the lift-off/landing line, m.
        raibert_gain: velocity-feedback gain ``k`` of the landing point, s.
        kp: joint stiffness (abduction, hip, knee), N m/rad.
        kd: joint damping (abduction, hip, knee), N m s/rad.
    """

    height: float = 0.1
    raibert_gain: float = 0.03
    kp: tuple[float, float, float] = (100.0, 100.0, 100.0)
    kd: tuple[float, float, float] = (1.0, 2.0, 2.0)


def raibert_landing(
    hip_xy: tuple[float, float],
    velocity_xy: tuple[float, float],
    command_xy: tuple[float, float],
    time_left: float,
    stance_duration: float,
    gain: float,
) -> tuple[float, float]:
    """World ``(x, y)`` landing point of a swinging foot, m."""
    lead = time_left + 0.5 * stance_duration
    return (
        hip_xy[0] + velocity_xy[0] * lead + gain * (velocity_xy[0] - command_xy[0]),
        hip_xy[1] + velocity_xy[1] * lead + 0.03 * (velocity_xy[1] - command_xy[1]),
    )


def swing_target(
    start: np.ndarray,
    landing: tuple[float, float, float],
    progress: float,
    duration: float,
    height: float,
    position: np.ndarray,
    velocity: np.ndarray,
) -> None:
    """Write the foot's desired world position (m) and velocity (m/s) at swing
    ``progress`` in ``[0, 1)`` into ``position`` and ``velocity`` (``(3,)`` each).

    ``start`` is the lift-off point. The landing point is treated as fixed: at a steady
    trunk velocity the Raibert point does not move, since ``hip_xy`` advances as fast
    as ``v_xy * t_left`` shrinks; the foot thus lands at rest.
    """
    s = progress * progress * (3.0 - 2.0 * progress)
    s_rate = 6.0 * progress * (1.0 - progress) / duration
    for axis in range(3):
        delta = landing[axis] - start[axis]
        position[axis] = start[axis] + s * delta
        velocity[axis] = s_rate * delta
    phase = 2.0 * math.pi * progress
    position[2] += 0.5 * height * (1.0 - math.cos(phase))
    velocity[2] += 0.5 * height * math.sin(phase) * 2.0 * math.pi / duration
