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
   :mod:`benchmark.a1.stance_qp`, which knows the nominal mass and standing composite
   inertia (a payload is unknown to it), and joint torques ``tau = -J^T f``: ``J`` is
   the foot's world position Jacobian over the leg's joints and ``-f`` the force the
   foot pushes the ground with.
3. Swing feet follow the Raibert target of :mod:`benchmark.a1.swing` by inverse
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

from benchmark.a1.gait import TrotGait
from benchmark.a1.kinematics import LEG_NAMES, LegGeometry, leg_inverse_kinematics
from benchmark.a1.stance_qp import StanceForceQP
from benchmark.a1.swing import SwingSettings, raibert_landing, swing_target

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
    """The trot controller for one model; call :meth:`reset` at each episode start."""

    def __init__(self, model: mujoco.MjModel, settings: ControllerSettings) -> None:
        self.model = model
        self.settings = settings
        self.gait = TrotGait(settings.gait_frequency, settings.duty)
        self.geometry = LegGeometry.from_model(model)
        self.mass, self.inertia = standing_composite_inertia(model)
        self.inertia_inv_body = np.linalg.inv(self.inertia)
        self.qp = StanceForceQP(self.mass, settings.friction_coefficient, settings.qp_solver)
        self.trunk = model.body("trunk").id
        self.feet = np.array([model.geom(f"{leg}_foot").id for leg in LEG_NAMES])
        self.calves = [model.body(f"{leg}_calf").id for leg in LEG_NAMES]
        geometry = self.geometry
        self._hip_under_thigh = [
            (geometry.hip_offsets[leg, 0], geometry.hip_offsets[leg, 1] + geometry.lateral[leg])
            for leg in range(4)
        ]
        self._hip_offsets = geometry.hip_offsets.tolist()
        self._lateral = geometry.lateral.tolist()
        self._joint_low = geometry.joint_low.tolist()
        self._joint_high = geometry.joint_high.tolist()
        self.velocity_command = 0.0
        self.velocity_target = 0.0
        self.time = 0.0
        self.reference_xy = [0.0, 0.0]
        self.swing_start: list[tuple[float, float, float]] = [(0.0, 0.0, 0.0)] * 4
        self.in_stance = [True] * 4
        self.desired_acceleration = [0.0] * 6
        self._jacobians = np.zeros((4, 3, model.nv))
        # Flat indices of each leg's 3x3 block (foot rows, that leg's joint columns).
        self._leg_blocks = (
            np.array(
                [
                    [[row * model.nv + 6 + 3 * leg + j for j in range(3)] for row in range(3)]
                    for leg in range(4)
                ]
            )
            + (3 * model.nv) * np.arange(4)[:, None, None]
        )
        self._stance_rows = {}
        self._limit = ACCELERATION_LIMIT.tolist()
        self._world_acceleration = np.zeros(6)

    def reset(self, data: mujoco.MjData, velocity_command: float) -> None:
        """Start the gait at phase 0, the x-y reference at the trunk and the velocity
        target at the trunk's forward velocity."""
        self.velocity_command = velocity_command
        rotation = data.xmat[self.trunk].reshape(3, 3)
        self.velocity_target = float(data.qvel[0:3] @ rotation[:, 0])
        self.time = 0.0
        self.reference_xy = [float(data.qpos[0]), float(data.qpos[1])]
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
        self.desired_acceleration = [
            min(limit, max(-limit, value + extra))
            for value, extra, limit in zip(pd, residual, self._limit, strict=True)
        ]
        return self.desired_acceleration

    def compute_torques(
        self, data: mujoco.MjData, state: list[float], rotation: np.ndarray, residual: list[float]
    ) -> None:
        """One controller tick: write the 12 joint torques into ``data.ctrl``.

        ``data`` must hold the current kinematics (after ``mj_step1``); ``state`` is the
        CoM state (12 floats), ``rotation`` the trunk's body-to-world rotation
        ``(3, 3)`` and ``residual`` the agent's 6 accelerations.
        """
        model, gait = self.model, self.gait
        qpos, qvel = data.qpos.tolist(), data.qvel.tolist()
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

        com = data.subtree_com[self.trunk]
        feet = data.geom_xpos[self.feet]
        for leg in range(4):
            mujoco.mj_jac(model, data, self._jacobians[leg], None, feet[leg], self.calves[leg])
        # Each leg's 3x3 block: the foot's velocity per joint velocity of that leg.
        leg_jacobians = (
            self._jacobians[:, :, 6:18].reshape(4, 3, 4, 3)[self._legs, :, self._legs, :].tolist()
        )
        feet_list, com_list = feet.tolist(), com.tolist()
        torque = data.qfrc_bias[6:18].tolist()
        stance_legs = []
        for leg in range(4):
            was_stance = self.in_stance[leg]
            self.in_stance[leg], progress = gait.leg_phase(leg, self.time)
            if self.in_stance[leg]:
                stance_legs.append(leg)
                continue
            if was_stance:
                self.swing_start[leg] = tuple(feet_list[leg])
            swing = self._swing_torque(
                leg, progress, qpos, qvel, r, com_list, feet_list[leg], leg_jacobians[leg]
            )
            for joint in range(3):
                torque[3 * leg + joint] += swing[joint]
        if stance_legs:
            inertia_inv = rotation @ self.inertia_inv_body @ rotation.T
            pattern = tuple(stance_legs)
            if pattern not in self._stance_rows:
                self._stance_rows[pattern] = np.array(pattern)
            relative = (feet - com)[self._stance_rows[pattern]]
            forces = self.qp.solve(relative, inertia_inv, self._world_acceleration).tolist()
            for (fx, fy, fz), leg in zip(forces, stance_legs, strict=True):
                for joint, (jx, jy, jz) in enumerate(zip(*leg_jacobians[leg], strict=True)):
                    torque[3 * leg + joint] -= fx * jx + fy * jy + fz * jz
        data.ctrl[:] = torque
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
        gait, swing = self.gait, self.settings.swing
        norm = math.hypot(r[0], r[3])
        cos_yaw, sin_yaw = r[0] / norm, r[3] / norm
        hip_x, hip_y = self._hip_under_thigh[leg]
        hip_xy = (
            com[0] + cos_yaw * hip_x - sin_yaw * hip_y,
            com[1] + sin_yaw * hip_x + cos_yaw * hip_y,
        )
        command = self.velocity_target
        landing_x, landing_y = raibert_landing(
            hip_xy,
            (qvel[0], qvel[1]),
            (cos_yaw * command, sin_yaw * command),
            (1.0 - progress) * gait.swing_duration,
            gait.stance_duration,
            swing.raibert_gain,
        )
        target, target_velocity = swing_target(
            self.swing_start[leg],
            (landing_x, landing_y, self.geometry.foot_radius),
            progress,
            gait.swing_duration,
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
            self.geometry.thigh,
            self.geometry.calf,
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
        low, high = self._joint_low[leg], self._joint_high[leg]
        kp, kd = swing.kp, swing.kd
        base = 3 * leg
        return tuple(
            kp[j] * (min(high[j], max(low[j], q_des[j])) - qpos[7 + base + j])
            + kd[j] * (dq_des[j] - qvel[6 + base + j])
            for j in range(3)
        )
