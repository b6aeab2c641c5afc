"""Leg geometry of the A1 model and the closed-form kinematics of one leg.

A leg has three joints: abduction ``q_ab`` about the trunk's x axis, hip ``q_hip`` and
knee ``q_knee`` about the (abducted) y axis. Positions are of the foot sphere's centre,
relative to the leg's abduction joint, in the trunk frame (metres). The thigh joint
sits ``lateral`` metres sideways from the abduction joint (+ on the left legs, - on the
right), and the thigh and calf have lengths ``thigh`` and ``calf``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

LEG_NAMES = ("FR", "FL", "RR", "RL")
JOINTS_PER_LEG = ("hip", "thigh", "calf")


@dataclass(frozen=True)
class LegGeometry:
    """Kinematic constants of the four legs, read from the compiled model.

    Attributes:
        hip_offsets: abduction joint positions in the trunk frame, shape ``(4, 3)``, m.
        lateral: signed thigh-joint offset from the abduction joint along y, ``(4,)``, m.
        thigh: thigh length, m.
        calf: calf length (knee to foot centre), m.
        foot_radius: foot sphere radius, m.
        joint_low, joint_high: joint ranges per leg, shape ``(4, 3)``, rad.
    """

    hip_offsets: np.ndarray
    lateral: np.ndarray
    thigh: float
    calf: float
    foot_radius: float
    joint_low: np.ndarray
    joint_high: np.ndarray

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> LegGeometry:
        def body(name: str) -> int:
            return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)

        hips = np.array([model.body_pos[body(f"{leg}_hip")] for leg in LEG_NAMES])
        lateral = np.array([model.body_pos[body(f"{leg}_thigh")][1] for leg in LEG_NAMES])
        foot = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "FR_foot")
        ranges = np.array(
            [
                model.jnt_range[
                    mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{leg}_{j}_joint")
                ]
                for leg in LEG_NAMES
                for j in JOINTS_PER_LEG
            ]
        ).reshape(4, 3, 2)
        return cls(
            hip_offsets=hips,
            lateral=lateral,
            thigh=float(-model.body_pos[body("FR_calf")][2]),
            calf=float(-model.geom_pos[foot][2]),
            foot_radius=float(model.geom_size[foot][0]),
            joint_low=ranges[..., 0].copy(),
            joint_high=ranges[..., 1].copy(),
        )


def leg_forward_kinematics(
    q_ab: float, q_hip: float, q_knee: float, lateral: float, thigh: float, calf: float
) -> tuple[float, float, float]:
    """Foot centre relative to the abduction joint, trunk frame, m."""
    x = -thigh * math.sin(q_hip) - calf * math.sin(q_hip + q_knee)
    z_leg = -thigh * math.cos(q_hip) - calf * math.cos(q_hip + q_knee)
    c, s = math.cos(q_ab), math.sin(q_ab)
    return x, lateral * c - z_leg * s, lateral * s + z_leg * c


def leg_inverse_kinematics(
    x: float, y: float, z: float, lateral: float, thigh: float, calf: float
) -> tuple[float, float, float]:
    """Joint angles ``(q_ab, q_hip, q_knee)`` that put the foot centre at ``(x, y, z)``.

    The knee-backward branch (``q_knee < 0``) with the foot below the thigh joint is
    returned. An unreachable point is replaced by the nearest reachable leg length.
    """
    reach_sq = max(y * y + z * z - lateral * lateral, 1e-12)
    leg_sq = x * x + reach_sq
    cos_knee = (leg_sq - thigh * thigh - calf * calf) / (2.0 * thigh * calf)
    q_knee = -math.acos(min(1.0, max(-1.0, cos_knee)))
    z_leg = -math.sqrt(reach_sq)
    a = thigh + calf * math.cos(q_knee)
    b = calf * math.sin(q_knee)
    q_hip = math.atan2(-x, -z_leg) - math.atan2(b, a)
    q_ab = math.atan2(z, y) - math.atan2(z_leg, lateral)
    q_ab = (q_ab + math.pi) % (2.0 * math.pi) - math.pi
    return q_ab, q_hip, q_knee
