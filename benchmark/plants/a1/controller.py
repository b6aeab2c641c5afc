"""Model-based trot controller of the A1: CoM PD, stance-force QP, Raibert swing legs.

One :meth:`LocomotionController.compute_torques` call is one 500 Hz controller tick:

1. CoM PD (METHOD section 5): ``ddq = KP (q* - q) + KD (dq* - dq)`` over
   ``(x, y, z, roll, pitch, yaw)`` with ``KP = diag(0.1, 0.1, 100, 100, 100, 0.1)`` and
   ``KD = diag(40, 30, 10, 10, 10, 30)``. The linear rows act in the heading frame (the
   world frame turned by the trunk's yaw): the velocity targets are ``(v*, 0, 0)``,
   where ``v*`` starts at the trunk's forward velocity at reset and moves toward the
   commanded ``v_cmd`` by at most 1 m/s^2 (a start-up ramp: 0.5 s to reach 0.5 m/s);
   ``x*, y*`` is a reference point that starts at the trunk and advances at ``v*``
   along the heading; ``z*`` is the desired height. The angular rows act
   on roll, pitch and yaw (targets 0) and on the body-frame angular velocity (target
   0). The agent's residual ``(ax, ay, az, droll, dpitch, dyaw)`` (m/s^2, rad/s^2, same
   frames) is added and the sum clipped to ``+-1.8 (10, 10, 10, 20, 20, 20)``.
2. Stance feet (from the trot schedule) get ground-reaction forces from the QP of
   :mod:`benchmark.plants.a1.stance_qp`, which knows the nominal mass and standing composite
   inertia (a payload is unknown to it), and joint torques ``tau = -J^T f``: ``J`` is
   the foot's world position Jacobian over the leg's joints and ``-f`` the force the
   foot pushes the ground with.
3. Swing feet follow the Raibert target of :mod:`benchmark.plants.a1.swing` by inverse
   kinematics and a joint PD with velocity feed-forward ``dq* = J^-1 (v* - v_base)``.

Every leg's torque also compensates its own gravity and Coriolis forces (MuJoCo's
``qfrc_bias`` on the leg joints), so a stance foot really exerts the QP force. Torques
go into ``data.ctrl`` (N m; the motors clip them to +-33.5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from benchmark.plants.a1.gait import TrotGait
from benchmark.plants.a1.kinematics import LEG_NAMES, LegGeometry, leg_inverse_kinematics
from benchmark.plants.a1.stance_qp import StanceForceQP
from benchmark.plants.a1.swing import SwingSettings, raibert_landing, swing_target

COM_KP = (0.1, 0.1, 100.0, 100.0, 100.0, 0.1)
COM_KD = (40.0, 30.0, 10.0, 10.0, 10.0, 30.0)
ACCELERATION_LIMIT = 1.8 * np.array([10.0, 10.0, 10.0, 20.0, 20.0, 20.0])
CONTROL_DT = 0.002
COMMAND_RAMP = 1.0


@dataclass(frozen=True)
class ControllerSettings:
    """Gait and controller settings (the A1 plant's ``spec.options``).

    Attributes:
        desired_height: trunk height target ``z*``, m.
        gait_frequency: trot cycles per second, Hz.
        duty: stance fraction of a cycle.
        swing: swing-leg settings.
        friction_coefficient: ``mu`` of the QP's friction pyramid.
        qp_solver: ``"active_set"`` (fast, default) or ``"clarabel"``.
    """

    desired_height: float = 0.24
    gait_frequency: float = 2.0
    duty: float = 0.6
    swing: SwingSettings = SwingSettings()
    friction_coefficient: float = 0.45
    qp_solver: str = "active_set"


def standing_composite_inertia(model: mujoco.MjModel) -> tuple[float, np.ndarray]:
    """Total mass (kg) and inertia about the whole-body CoM (kg m^2, ``(3, 3)``, trunk
    frame) of the model in its ``stand`` keyframe."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    trunk = model.body("trunk").id
    com = data.subtree_com[trunk]
    inertia = np.zeros((3, 3))
    for body in range(1, model.nbody):
        axes = data.ximat[body].reshape(3, 3)
        offset = data.xipos[body] - com
        inertia += axes @ np.diag(model.body_inertia[body]) @ axes.T
        inertia += model.body_mass[body] * (offset @ offset * np.eye(3) - np.outer(offset, offset))
    return float(model.body_subtreemass[trunk]), inertia


def solve_3x3(m: list[list[float]], b: tuple[float, float, float]) -> tuple[float, float, float]:
    """``m^-1 b`` by Cramer's rule; zeros if ``m`` is singular."""
    (a, b1, c), (d, e, f), (g, h, i) = m
    co0, co1, co2 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * co0 + b1 * co1 + c * co2
    if abs(det) < 1e-12:
        return 0.0, 0.0, 0.0
    x, y, z = b
    return (
        (x * co0 + y * (c * h - b1 * i) + z * (b1 * f - c * e)) / det,
        (x * co1 + y * (a * i - c * g) + z * (c * d - a * f)) / det,
        (x * co2 + y * (b1 * g - a * h) + z * (a * e - b1 * d)) / det,
    )


class LocomotionController:
    """The trot controller of one simulation (``model``, ``data``); call :meth:`reset`
    at each episode start and :meth:`compute_torques` at every tick."""

    def __init__(
        self, model: mujoco.MjModel, data: mujoco.MjData, settings: ControllerSettings
    ) -> None:
        self.model, self.data, self.settings = model, data, settings
        self.gait = TrotGait(settings.gait_frequency, settings.duty)
        self.geometry = geometry = LegGeometry.from_model(model)
        self.mass, self.inertia = standing_composite_inertia(model)
        self.inertia_inv_body = np.linalg.inv(self.inertia)
        self.qp = StanceForceQP(self.mass, settings.friction_coefficient, settings.qp_solver)
        self.trunk = model.body("trunk").id
        self.feet = np.array([model.geom(f"{leg}_foot").id for leg in LEG_NAMES])
        self.velocity_command = 0.0
        self.velocity_target = 0.0
        self.time = 0.0
        self.reference_xy = [0.0, 0.0]
        self.swing_start = [(0.0, 0.0, 0.0)] * 4
        self.in_stance = [True] * 4
        self.desired_acceleration = [0.0] * 6
        # Constants as plain floats, for the scalar arithmetic of a tick.
        self._hip_under_thigh = [
            (geometry.hip_offsets[leg, 0], geometry.hip_offsets[leg, 1] + geometry.lateral[leg])
            for leg in range(4)
        ]
        self._hip_offsets = geometry.hip_offsets.tolist()
        self._lateral = geometry.lateral.tolist()
        self._joint_low = geometry.joint_low.tolist()
        self._joint_high = geometry.joint_high.tolist()
        self._limit = ACCELERATION_LIMIT.tolist()
        self._thigh, self._calf = geometry.thigh, geometry.calf
        self._foot_radius = geometry.foot_radius
        self._swing_duration = self.gait.swing_duration
        self._stance_duration = self.gait.stance_duration
        # Preallocated buffers and views into ``data`` (valid as long as ``data`` is).
        self._jacobians = np.zeros((4, 3, model.nv))
        self._jacobian_rows = list(self._jacobians)
        # Flat indices into the (4, 3, nv) Jacobians of each leg's own 3x3 joint block.
        blocks = np.arange(3)[:, None] * model.nv + 6 + np.arange(3)[None, :]
        self._leg_blocks = np.array([leg * 3 * model.nv + 3 * leg + blocks for leg in range(4)])
        self._world_acceleration = np.zeros(6)
        self._qpos, self._qvel, self._ctrl = data.qpos, data.qvel, data.ctrl
        self._leg_bias = data.qfrc_bias[6:18]
        self._geom_xpos = data.geom_xpos
        self._com = data.subtree_com[self.trunk]

    def reset(self, velocity_command: float) -> None:
        """Start the gait at phase 0, the x-y reference at the trunk and the velocity
        target at the trunk's forward velocity (``data`` must hold the initial
        kinematics)."""
        self.velocity_command = velocity_command
        forward_axis = self.data.xmat[self.trunk].reshape(3, 3)[:, 0]
        self.velocity_target = float(self._qvel[0:3] @ forward_axis)
        self.time = 0.0
        self.reference_xy = self._qpos[0:2].tolist()
        self.in_stance = [True] * 4

    def com_acceleration(
        self, state: list[float], world_velocity: list[float], residual: list[float]
    ) -> list[float]:
        """Desired CoM acceleration (6 floats: heading-frame linear m/s^2, body-frame
        angular rad/s^2): the CoM PD plus ``residual``, clipped. Advances the velocity
        target and the x-y reference by one tick."""
        cos_yaw, sin_yaw = math.cos(state[5]), math.sin(state[5])
        step = COMMAND_RAMP * CONTROL_DT
        command = self.velocity_target + min(
            step, max(-step, self.velocity_command - self.velocity_target)
        )
        self.velocity_target = command
        self.reference_xy[0] += CONTROL_DT * cos_yaw * command
        self.reference_xy[1] += CONTROL_DT * sin_yaw * command
        error_x = self.reference_xy[0] - state[0]
        error_y = self.reference_xy[1] - state[1]
        vx, vy, vz = world_velocity
        pd = (
            COM_KP[0] * (cos_yaw * error_x + sin_yaw * error_y)
            + COM_KD[0] * (command - cos_yaw * vx - sin_yaw * vy),
            COM_KP[1] * (cos_yaw * error_y - sin_yaw * error_x)
            - COM_KD[1] * (cos_yaw * vy - sin_yaw * vx),
            COM_KP[2] * (self.settings.desired_height - state[2]) - COM_KD[2] * vz,
            -COM_KP[3] * state[3] - COM_KD[3] * state[9],
            -COM_KP[4] * state[4] - COM_KD[4] * state[10],
            -COM_KP[5] * math.remainder(state[5], 2.0 * math.pi) - COM_KD[5] * state[11],
        )
        limit = self._limit
        self.desired_acceleration = [
            min(limit[0], max(-limit[0], pd[0] + residual[0])),
            min(limit[1], max(-limit[1], pd[1] + residual[1])),
            min(limit[2], max(-limit[2], pd[2] + residual[2])),
            min(limit[3], max(-limit[3], pd[3] + residual[3])),
            min(limit[4], max(-limit[4], pd[4] + residual[4])),
            min(limit[5], max(-limit[5], pd[5] + residual[5])),
        ]
        return self.desired_acceleration

    def compute_torques(
        self, state: list[float], rotation: np.ndarray, residual: list[float]
    ) -> None:
        """One controller tick: write the 12 joint torques into ``data.ctrl``.

        ``data`` must hold the current kinematics (after ``mj_step1``); ``state`` is the
        CoM state (12 floats), ``rotation`` the trunk's body-to-world rotation
        ``(3, 3)`` and ``residual`` the agent's 6 accelerations.
        """
        model, data, gait = self.model, self.data, self.gait
        qpos, qvel = self._qpos.tolist(), self._qvel.tolist()
        r = rotation.ravel().tolist()
        a = self.com_acceleration(state, qvel[0:3], residual)
        cos_yaw, sin_yaw = math.cos(state[5]), math.sin(state[5])
        self._world_acceleration[:] = (
            cos_yaw * a[0] - sin_yaw * a[1],
            sin_yaw * a[0] + cos_yaw * a[1],
            a[2],
            r[0] * a[3] + r[1] * a[4] + r[2] * a[5],
            r[3] * a[3] + r[4] * a[4] + r[5] * a[5],
            r[6] * a[3] + r[7] * a[4] + r[8] * a[5],
        )

        for leg, jacobian in enumerate(self._jacobian_rows):
            mujoco.mj_jacGeom(model, data, jacobian, None, self.feet[leg])
        # Each leg's 3x3 block: the foot's velocity per joint velocity of that leg.
        leg_jacobians = self._jacobians.take(self._leg_blocks).tolist()
        feet = self._geom_xpos[self.feet].tolist()
        com = self._com.tolist()
        torque = self._leg_bias.tolist()
        stance_feet, stance_legs = [], []
        for leg in range(4):
            was_stance = self.in_stance[leg]
            self.in_stance[leg], progress = gait.leg_phase(leg, self.time)
            foot = feet[leg]
            if self.in_stance[leg]:
                stance_legs.append(leg)
                stance_feet.append((foot[0] - com[0], foot[1] - com[1], foot[2] - com[2]))
                continue
            if was_stance:
                self.swing_start[leg] = tuple(foot)
            tau_ab, tau_hip, tau_knee = self._swing_torque(
                leg, progress, qpos, qvel, r, com, foot, leg_jacobians[leg]
            )
            torque[3 * leg] += tau_ab
            torque[3 * leg + 1] += tau_hip
            torque[3 * leg + 2] += tau_knee
        if stance_legs:
            inertia_inv = rotation @ self.inertia_inv_body @ rotation.T
            forces = self.qp.solve(stance_feet, inertia_inv, self._world_acceleration).tolist()
            for (fx, fy, fz), leg in zip(forces, stance_legs, strict=True):
                (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = leg_jacobians[leg]
                torque[3 * leg] -= fx * a0 + fy * b0 + fz * c0
                torque[3 * leg + 1] -= fx * a1 + fy * b1 + fz * c1
                torque[3 * leg + 2] -= fx * a2 + fy * b2 + fz * c2
        self._ctrl[:] = torque
        self.time += CONTROL_DT

    def _swing_torque(
        self,
        leg: int,
        progress: float,
        qpos: list[float],
        qvel: list[float],
        r: list[float],
        com: list[float],
        foot: list[float],
        jacobian: list[list[float]],
    ) -> tuple[float, float, float]:
        """Joint PD torques (before bias compensation) of swing ``leg``; ``r`` is the
        trunk rotation row by row, ``jacobian`` the leg's 3x3 foot Jacobian, all plain
        floats."""
        swing = self.settings.swing
        norm = math.hypot(r[0], r[3])
        cos_yaw, sin_yaw = r[0] / norm, r[3] / norm
        hip_x, hip_y = self._hip_under_thigh[leg]
        command = self.velocity_target
        landing_x, landing_y = raibert_landing(
            (
                com[0] + cos_yaw * hip_x - sin_yaw * hip_y,
                com[1] + sin_yaw * hip_x + cos_yaw * hip_y,
            ),
            (qvel[0], qvel[1]),
            (cos_yaw * command, sin_yaw * command),
            (1.0 - progress) * self._swing_duration,
            self._stance_duration,
            swing.raibert_gain,
        )
        target, target_velocity = swing_target(
            self.swing_start[leg],
            (landing_x, landing_y, self._foot_radius),
            progress,
            self._swing_duration,
            swing.height,
        )
        # Target relative to the abduction joint, in the trunk frame.
        dx, dy, dz = target[0] - qpos[0], target[1] - qpos[1], target[2] - qpos[2]
        hip = self._hip_offsets[leg]
        q_des = leg_inverse_kinematics(
            r[0] * dx + r[3] * dy + r[6] * dz - hip[0],
            r[1] * dx + r[4] * dy + r[7] * dz - hip[1],
            r[2] * dx + r[5] * dy + r[8] * dz - hip[2],
            self._lateral[leg],
            self._thigh,
            self._calf,
        )
        # Foot velocity the trunk's motion alone would give: v + w x (foot - trunk).
        wx = r[0] * qvel[3] + r[1] * qvel[4] + r[2] * qvel[5]
        wy = r[3] * qvel[3] + r[4] * qvel[4] + r[5] * qvel[5]
        wz = r[6] * qvel[3] + r[7] * qvel[4] + r[8] * qvel[5]
        fx, fy, fz = foot[0] - qpos[0], foot[1] - qpos[1], foot[2] - qpos[2]
        dq_des = solve_3x3(
            jacobian,
            (
                target_velocity[0] - qvel[0] - (wy * fz - wz * fy),
                target_velocity[1] - qvel[1] - (wz * fx - wx * fz),
                target_velocity[2] - qvel[2] - (wx * fy - wy * fx),
            ),
        )
        low, high, kp, kd = self._joint_low[leg], self._joint_high[leg], swing.kp, swing.kd
        q, dq = qpos[7 + 3 * leg : 10 + 3 * leg], qvel[6 + 3 * leg : 9 + 3 * leg]
        return (
            kp[0] * (min(high[0], max(low[0], q_des[0])) - q[0]) + kd[0] * (dq_des[0] - dq[0]),
            kp[1] * (min(high[1], max(low[1], q_des[1])) - q[1]) + kd[1] * (dq_des[1] - dq[1]),
            kp[2] * (min(high[2], max(low[2], q_des[2])) - q[2]) + kd[2] * (dq_des[2] - dq[2]),
        )
