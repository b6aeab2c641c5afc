"""The 12-D CoM state of the A1, read from the simulator (ground-truth estimation).

The "CoM" is the trunk's body frame, whose origin is the trunk's centre of mass (as in
the authors' controller, which tracks the base). The state is

    [x, y, z, roll, pitch, yaw, vx, vy, vz, wx, wy, wz]

with the trunk position in the world frame (m), Z-Y-X Euler angles roll, pitch, yaw
(rad), the trunk's linear velocity in its own body frame (m/s), and the body-frame
angular velocity (rad/s). MuJoCo's free joint stores the linear velocity in the world
frame and the angular velocity in the body frame.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

STATE_NAMES = ("x", "y", "z", "roll", "pitch", "yaw", "vx", "vy", "vz", "wx", "wy", "wz")


def read_com_state(qpos: np.ndarray, qvel: np.ndarray, rotation: np.ndarray) -> list[float]:
    """The CoM state (12 floats) from the free joint's ``qpos[:7]`` and ``qvel[:6]``;
    writes the trunk's body-to-world rotation into ``rotation`` (``(3, 3)``)."""
    mujoco.mju_quat2Mat(rotation.reshape(9), qpos[3:7])
    r = rotation.ravel().tolist()
    x, y, z = qpos[0:3].tolist()
    vx, vy, vz, wx, wy, wz = qvel[0:6].tolist()
    return [
        x,
        y,
        z,
        math.atan2(r[7], r[8]),
        math.asin(max(-1.0, min(1.0, -r[6]))),
        math.atan2(r[3], r[0]),
        r[0] * vx + r[3] * vy + r[6] * vz,
        r[1] * vx + r[4] * vy + r[7] * vz,
        r[2] * vx + r[5] * vy + r[8] * vz,
        wx,
        wy,
        wz,
    ]
