"""Model-based trot controller of the A1: CoM PD, stance-force QP, Raibert swing legs.

One :meth:`LocomotionController.compute_torques` call is one 500 Hz controller tick:

1. CoM PD (METHOD section 5): ``ddq = KP (q* - q) + KD (dq* - dq)`` over
   ``(x, y, z, roll, pitch, yaw)`` with ``KP = diag(0.1, 0.1, 100, 100, 100, 0.1)`` and
   ``KD = diag(40, 30, 10, 10, 10, 30)``. The linear rows act in the heading frame (the
   world frame turned by the trunk's yaw): ``x*, y*`` is a reference point that starts
   at the trunk and advances at the commanded speed along the heading, ``z*`` is the
   desired height, and the velocity targets are ``(v_cmd, 0, 0)``. The angular rows act
   on roll, pitch and yaw (targets 0) and on the body-frame angular velocity
   (target 0). The agent's residual ``(ax, ay, az, droll, dpitch, dyaw)`` (m/s^2,
   rad/s^2, same frames) is added and the sum clipped to ``+-1.8 (10, 10, 10, 20, 20,
   20)``.
2. Stance feet (from the trot schedule) get ground-reaction forces from the QP of
   :mod:`benchmark.a1.stance_qp`, which sees the nominal mass and the standing
   composite inertia (a payload is unknown to it), and joint torques
   ``tau = -J^T f``, ``J`` the foot's position Jacobian over the leg's joints (``-f``
   is the force the foot pushes the ground with).
3. Swing feet follow the Raibert target of :mod:`benchmark.a1.swing` by inverse
   kinematics and a joint PD.

Torques go into ``data.ctrl`` (N m, clipped by the motors' ctrlrange of +-33.5).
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

COM_KP = np.array([0.1, 0.1, 100.0, 100.0, 100.0, 0.1])
COM_KD = np.array([40.0, 30.0, 10.0, 10.0, 10.0, 30.0])
ACCELERATION_LIMIT = 1.8 * np.array([10.0, 10.0, 10.0, 20.0, 20.0, 20.0])
CONTROL_DT = 0.002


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


class LocomotionController:
    """The trot controller for one model; call :meth:`reset` at each episode start."""

    def __init__(self, model: mujoco.MjModel, settings: ControllerSettings) -> None:
        self.model = model
        self.settings = settings
        self.gait = TrotGait(settings.gait_frequency, settings.duty)
        self.geometry = LegGeometry.from_model(model)
        self.mass, inertia = standing_composite_inertia(model)
        self.inertia_inv_body = np.linalg.inv(inertia)
        self.qp = StanceForceQP(self.mass, settings.friction_coefficient, settings.qp_solver)
        self.trunk = model.body("trunk").id
        self.feet = [model.geom(f"{leg}_foot").id for leg in LEG_NAMES]
        self.calves = [model.body(f"{leg}_calf").id for leg in LEG_NAMES]
        self.kp = np.array(settings.swing.kp)
        self.kd = np.array(settings.swing.kd)
        self.velocity_command = 0.0
        self.time = 0.0
        self.reference_xy = np.zeros(2)
        self.swing_start = np.zeros((4, 3))
        self.was_stance = [True] * 4
        self.desired_acceleration = np.zeros(6)
        self._jacobian = np.zeros((3, model.nv))
        self._leg_jacobians = np.zeros((4, 3, 3))
        self._stance_feet = np.zeros((4, 3))
        self._world_acceleration = np.zeros(6)
        self._swing_position = np.zeros(3)
        self._swing_velocity = np.zeros(3)
        self._torque = np.zeros(12)

    def reset(self, data: mujoco.MjData, velocity_command: float) -> None:
        """Start the gait at phase 0 with the position reference at the trunk."""
        self.velocity_command = velocity_command
        self.time = 0.0
        self.reference_xy[:] = data.qpos[0:2]
        self.was_stance = [True] * 4

    def com_acceleration(self, state: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """Desired CoM acceleration ``(6,)`` (heading-frame linear m/s^2, body-frame
        angular rad/s^2): the CoM PD plus ``residual``, clipped. Advances the x-y
        reference by one tick."""
        yaw = state[5]
        cos_yaw, sin_yaw = math.cos(yaw), math.sin(yaw)
        self.reference_xy[0] += CONTROL_DT * cos_yaw * self.velocity_command
        self.reference_xy[1] += CONTROL_DT * sin_yaw * self.velocity_command
        error_x = self.reference_xy[0] - state[0]
        error_y = self.reference_xy[1] - state[1]
        world_vx, world_vy, world_vz = self._world_velocity
        ddq = self.desired_acceleration
        ddq[0] = COM_KP[0] * (cos_yaw * error_x + sin_yaw * error_y) + COM_KD[0] * (
            self.velocity_command - (cos_yaw * world_vx + sin_yaw * world_vy)
        )
        ddq[1] = COM_KP[1] * (cos_yaw * error_y - sin_yaw * error_x) - COM_KD[1] * (
            cos_yaw * world_vy - sin_yaw * world_vx
        )
        ddq[2] = COM_KP[2] * (self.settings.desired_height - state[2]) - COM_KD[2] * world_vz
        ddq[3] = -COM_KP[3] * state[3] - COM_KD[3] * state[9]
        ddq[4] = -COM_KP[4] * state[4] - COM_KD[4] * state[10]
        ddq[5] = -COM_KP[5] * math.remainder(yaw, 2.0 * math.pi) - COM_KD[5] * state[11]
        ddq += residual
        np.clip(ddq, -ACCELERATION_LIMIT, ACCELERATION_LIMIT, out=ddq)
        return ddq

    def compute_torques(
        self, data: mujoco.MjData, state: np.ndarray, rotation: np.ndarray, residual: np.ndarray
    ) -> None:
        """One controller tick: write the 12 joint torques into ``data.ctrl``.

        ``data`` must hold the current kinematics (after ``mj_step1``); ``state`` is the
        CoM state ``(12,)`` and ``rotation`` the trunk's body-to-world rotation.
        """
        model, gait = self.model, self.gait
        self._world_velocity = data.qvel[0:3]
        ddq = self.com_acceleration(state, residual)
        yaw = state[5]
        cos_yaw, sin_yaw = math.cos(yaw), math.sin(yaw)
        accel = self._world_acceleration
        accel[0] = cos_yaw * ddq[0] - sin_yaw * ddq[1]
        accel[1] = sin_yaw * ddq[0] + cos_yaw * ddq[1]
        accel[2] = ddq[2]
        accel[3:6] = rotation @ ddq[3:6]

        trunk_position = data.qpos[0:3]
        velocity_xy = (data.qvel[0], data.qvel[1])
        command_xy = (cos_yaw * self.velocity_command, sin_yaw * self.velocity_command)
        angular_world = rotation @ data.qvel[3:6]
        com = data.subtree_com[self.trunk]
        torque = self._torque
        stance_legs = []
        for leg in range(4):
            foot = data.geom_xpos[self.feet[leg]]
            mujoco.mj_jac(model, data, self._jacobian, None, foot, self.calves[leg])
            jacobian = self._leg_jacobians[leg]
            jacobian[:] = self._jacobian[:, 6 + 3 * leg : 9 + 3 * leg]
            in_stance, progress = gait.leg_phase(leg, self.time)
            if in_stance:
                self._stance_feet[len(stance_legs)] = foot - com
                stance_legs.append(leg)
                self.was_stance[leg] = True
                continue
            if self.was_stance[leg]:
                self.swing_start[leg] = foot
                self.was_stance[leg] = False
            self._swing_torque(
                data,
                leg,
                progress,
                rotation,
                trunk_position,
                velocity_xy,
                command_xy,
                angular_world,
                foot,
            )
        if stance_legs:
            inertia_inv = rotation @ self.inertia_inv_body @ rotation.T
            forces = self.qp.solve(self._stance_feet[: len(stance_legs)], inertia_inv, accel)
            for force, leg in zip(forces, stance_legs, strict=True):
                torque[3 * leg : 3 * leg + 3] = -(force @ self._leg_jacobians[leg])
        torque += data.qfrc_bias[6:18]
        data.ctrl[:] = torque
        self.time += CONTROL_DT

    def _swing_torque(
        self,
        data: mujoco.MjData,
        leg: int,
        progress: float,
        rotation: np.ndarray,
        trunk_position: np.ndarray,
        velocity_xy: tuple[float, float],
        command_xy: tuple[float, float],
        angular_world: np.ndarray,
        foot: np.ndarray,
    ) -> None:
        geometry, gait, swing = self.geometry, self.gait, self.settings.swing
        com = data.subtree_com[self.trunk]
        yaw_cos, yaw_sin = rotation[0, 0], rotation[1, 0]
        norm = math.hypot(yaw_cos, yaw_sin)
        yaw_cos, yaw_sin = yaw_cos / norm, yaw_sin / norm
        hip_x = geometry.hip_offsets[leg, 0]
        hip_y = geometry.hip_offsets[leg, 1] + geometry.lateral[leg]
        hip_xy = (
            com[0] + yaw_cos * hip_x - yaw_sin * hip_y,
            com[1] + yaw_sin * hip_x + yaw_cos * hip_y,
        )
        time_left = (1.0 - progress) * gait.swing_duration
        landing_xy = raibert_landing(
            hip_xy, velocity_xy, command_xy, time_left, gait.stance_duration, swing.raibert_gain
        )
        landing = (landing_xy[0], landing_xy[1], geometry.foot_radius)
        target, target_velocity = self._swing_position, self._swing_velocity
        swing_target(
            self.swing_start[leg],
            landing,
            progress,
            gait.swing_duration,
            swing.height,
            target,
            target_velocity,
        )
        relative = (target - trunk_position) @ rotation - geometry.hip_offsets[leg]
        q_des = np.clip(
            leg_inverse_kinematics(*relative, geometry.lateral[leg], geometry.thigh, geometry.calf),
            geometry.joint_low[leg],
            geometry.joint_high[leg],
        )
        base_velocity = data.qvel[0:3] + np.cross(angular_world, foot - trunk_position)
        dq_des = np.linalg.solve(self._leg_jacobians[leg], target_velocity - base_velocity)
        joints = slice(7 + 3 * leg, 10 + 3 * leg)
        dofs = slice(6 + 3 * leg, 9 + 3 * leg)
        self._torque[3 * leg : 3 * leg + 3] = self.kp * (q_des - data.qpos[joints]) + self.kd * (
            dq_des - data.qvel[dofs]
        )
