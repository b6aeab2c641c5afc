"""Model-based trot controller of the A1: CoM PD, stance forces (MPC or QP), swing legs.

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
   frames) is added and the sum clipped to ``+-1.8 (10, 10, 10, 20, 20, 20)``
   (:func:`pd_acceleration`).
2. Stance feet (from the trot schedule of :mod:`benchmark.plants.a1.gait`, whose
   frequency follows ``v*``) get ground-reaction forces from one of two stance
   controllers, both of which know the nominal mass and standing composite inertia (a
   payload is unknown to them) and the friction ``mu`` the controller assumes (the
   plant's ``assumed_friction``, not the floor's):

   * ``"mpc"`` (default): the convex MPC of :mod:`benchmark.plants.a1.stance_mpc`. Its
     reference is the CoM PD law above rolled forward over the horizon from the current
     state, the residual added over the first interval, the agent's period
     (:meth:`LocomotionController.mpc_reference`): the residual is an acceleration held
     for one agent step, as it is for the QP. Its effect is smaller, as the MPC also
     tracks the reference's later intervals: measured, a constant residual of -10
     rad/s^2 in roll tilts the trunk as far as under the QP (-0.10 rad), -10 in pitch
     0.7 times as far, +5 m/s^2 forward and -9 m/s^2 up move v_x and z about half as
     far (1.5 s at 0.5 m/s on friction 0.8). It is solved at
     every MPC interval (0.02 s by default: every agent step) and whenever a foot lands
     or lifts; the first interval's forces are held in between.
   * ``"qp"``: the authors' single-step QP of :mod:`benchmark.plants.a1.stance_qp`,
     solved at every tick for the PD's acceleration.

   Joint torques are ``tau = -J^T f``: ``J`` is the foot's world position Jacobian over
   the leg's joints and ``-f`` the force the foot pushes the ground with.
3. Swing feet follow the Raibert target of :mod:`benchmark.plants.a1.swing` by inverse
   kinematics and a joint PD with velocity feed-forward ``dq* = J^-1 (v* - v_base)``.
   The lift is the swing height at the gait's base frequency, scaled by base / current
   frequency, so that the foot rises no faster when the gait quickens (0.1 m at 2 Hz,
   0.067 m at 3 Hz).

Every leg's torque also compensates its own gravity and Coriolis forces (MuJoCo's
``qfrc_bias`` on the leg joints), so a stance foot really exerts the planned force.
Torques go into ``data.ctrl`` (N m; the motors clip them to +-33.5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from benchmark.plants.a1.com_pd import COMMAND_RAMP, NO_RESIDUAL, pd_acceleration
from benchmark.plants.a1.gait import TrotGait
from benchmark.plants.a1.kinematics import LEG_NAMES, LegGeometry, leg_inverse_kinematics
from benchmark.plants.a1.stance_mpc import (
    MPCInputs,
    MPCProblem,
    MPCSettings,
    StanceMPC,
    yaw_rotation,
)
from benchmark.plants.a1.stance_qp import StanceForceQP
from benchmark.plants.a1.swing import SwingSettings, raibert_landing, swing_target

CONTROL_DT = 0.002
STANCE_CONTROLLERS = ("mpc", "qp")
START_PHASE = 0.3
"""Gait phase at reset: FR and RL in mid-stance (with the default duty), where feet
under the hips belong in a steady trot; FL and RR in mid-swing, about to land."""


@dataclass(frozen=True)
class ControllerSettings:
    """Gait and controller settings (the A1 plant's ``spec.options``).

    Attributes:
        desired_height: trunk height target ``z*``, m.
        gait: the trot (base frequency, duty, longest stride).
        swing: swing-leg settings.
        stance: ``"mpc"`` or ``"qp"`` (module docstring).
        qp_solver: ``"active_set"`` (fast, default) or ``"clarabel"``, for either.
        mpc: the MPC's horizon and weights.
    """

    desired_height: float = 0.24
    gait: TrotGait = TrotGait(frequency=2.0, duty=0.6, max_stride=0.3)
    swing: SwingSettings = SwingSettings()
    stance: str = "mpc"
    qp_solver: str = "active_set"
    mpc: MPCSettings = field(default_factory=MPCSettings)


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
        self.gait = settings.gait
        self.geometry = geometry = LegGeometry.from_model(model)
        self.mass, self.inertia = standing_composite_inertia(model)
        self.inertia_inv_body = np.linalg.inv(self.inertia)
        self.mpc_ticks = round(settings.mpc.interval / CONTROL_DT)
        self.friction = math.nan
        self.qp: StanceForceQP | None = None
        self.mpc: StanceMPC | None = None
        self.trunk = model.body("trunk").id
        self.feet = np.array([model.geom(f"{leg}_foot").id for leg in LEG_NAMES])
        self.velocity_command = 0.0
        self.velocity_target = 0.0
        self.time = 0.0
        self.phase = 0.0
        self.ticks = 0
        self.reference_xy = [0.0, 0.0]
        self.swing_start = [(0.0, 0.0, 0.0)] * 4
        self.in_stance = [True] * 4
        self.plan = np.zeros((settings.mpc.horizon, 4, 3))
        self.planned_stance = [False] * 4
        self.planned_tick = 0
        self.planned_forces = self.plan[0].tolist()
        # Constants as plain floats, for the scalar arithmetic of a tick.
        self._hip_under_thigh = [
            (geometry.hip_offsets[leg, 0], geometry.hip_offsets[leg, 1] + geometry.lateral[leg])
            for leg in range(4)
        ]
        self._hip_offsets = geometry.hip_offsets.tolist()
        self._lateral = geometry.lateral.tolist()
        self._joint_low = geometry.joint_low.tolist()
        self._joint_high = geometry.joint_high.tolist()
        self._thigh, self._calf = geometry.thigh, geometry.calf
        self._foot_radius = geometry.foot_radius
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

    def reset(self, velocity_command: float, friction: float) -> None:
        """Start the gait at :data:`START_PHASE`, the x-y reference at the trunk and the
        velocity target at the trunk's forward velocity (``data`` must hold the initial
        kinematics); ``friction`` is the ``mu`` the stance controller assumes (a new
        value rebuilds it)."""
        self.velocity_command = velocity_command
        forward_axis = self.data.xmat[self.trunk].reshape(3, 3)[:, 0]
        self.velocity_target = float(self._qvel[0:3] @ forward_axis)
        self.time = 0.0
        self.phase = START_PHASE
        self.ticks = 0
        self.reference_xy = self._qpos[0:2].tolist()
        self.in_stance = [True] * 4
        settings = self.settings
        if friction != self.friction:
            self.friction = friction
            if settings.stance == "mpc":
                self.mpc = StanceMPC(
                    self.mass, self.inertia, friction, settings.mpc, settings.qp_solver
                )
            else:
                self.qp = StanceForceQP(self.mass, friction, settings.qp_solver)
        if self.mpc is not None:
            self.mpc.reset()

    def advance_targets(self, yaw: float) -> None:
        """Move the velocity target toward the command and the x-y reference along the
        heading ``yaw`` (rad) by one tick."""
        step = COMMAND_RAMP * CONTROL_DT
        command = self.velocity_target + min(
            step, max(-step, self.velocity_command - self.velocity_target)
        )
        self.velocity_target = command
        self.reference_xy[0] += CONTROL_DT * math.cos(yaw) * command
        self.reference_xy[1] += CONTROL_DT * math.sin(yaw) * command

    def com_errors(
        self, state: list[float], world_velocity: list[float]
    ) -> tuple[np.ndarray, np.ndarray]:
        """The CoM PD's errors ``q* - q`` and ``dq* - dq`` (6 each, frames of
        :func:`pd_acceleration`) at the current targets."""
        cos_yaw, sin_yaw = math.cos(state[5]), math.sin(state[5])
        error_x = self.reference_xy[0] - state[0]
        error_y = self.reference_xy[1] - state[1]
        vx, vy, vz = world_velocity
        position = np.array(
            [
                cos_yaw * error_x + sin_yaw * error_y,
                cos_yaw * error_y - sin_yaw * error_x,
                self.settings.desired_height - state[2],
                -state[3],
                -state[4],
                -math.remainder(state[5], 2.0 * math.pi),
            ]
        )
        velocity = np.array(
            [
                self.velocity_target - cos_yaw * vx - sin_yaw * vy,
                sin_yaw * vx - cos_yaw * vy,
                -vz,
                -state[9],
                -state[10],
                -state[11],
            ]
        )
        return position, velocity

    def mpc_reference(
        self, state: list[float], world_velocity: list[float], residual: np.ndarray
    ) -> np.ndarray:
        """The MPC's reference ``x*_1 .. x*_N`` ``(N, 12)`` (Theta, p, w, v; world frame):
        the CoM PD law, plus ``residual`` over the first interval (the agent's period),
        rolled forward over the horizon as a double integrator per axis from the current
        state, the velocity target still ramping toward the command."""
        settings = self.settings.mpc
        dt, n = settings.interval, settings.horizon
        position_error, velocity_error = self.com_errors(state, world_velocity)
        step = COMMAND_RAMP * dt
        displacements = np.empty((n, 6))  # of the CoM coordinates since now
        velocities = np.empty((n, 6))  # heading-frame vx, vy, vz and body rates
        displacement = np.zeros(6)
        target = np.zeros(6)
        target[0] = self.velocity_target
        velocity = target - velocity_error
        for k in range(n):
            a = pd_acceleration(
                position_error - displacement,
                target - velocity,
                residual if k == 0 else NO_RESIDUAL,
            )
            displacement += dt * velocity + 0.5 * dt * dt * a
            velocity += dt * a
            # the x reference point advances at the target velocity, which ramps on
            position_error[0] += dt * target[0]
            target[0] += min(step, max(-step, self.velocity_command - target[0]))
            displacements[k], velocities[k] = displacement, velocity
        heading = yaw_rotation(state[5])[:2, :2]
        rotation = self.data.xmat[self.trunk].reshape(3, 3)
        reference = np.empty((n, 12))
        reference[:, 0:3] = np.asarray(state[3:6]) + displacements[:, 3:6]
        reference[:, 3:5] = self._com[0:2] + displacements[:, 0:2] @ heading.T
        reference[:, 5] = self._com[2] + displacements[:, 2]
        reference[:, 6:9] = velocities[:, 3:6] @ rotation.T
        reference[:, 9:11] = velocities[:, 0:2] @ heading.T
        reference[:, 11] = velocities[:, 2]
        return reference

    def read_kinematics(
        self,
        qpos: np.ndarray,
        qvel: np.ndarray,
        feet: np.ndarray,
        com: np.ndarray,
        bias: np.ndarray,
        jacobians: np.ndarray,
    ) -> None:
        """Copy what a tick reads from ``data`` (after ``mj_step1``) into the given rows:
        ``qpos`` ``(nq,)``, ``qvel`` ``(nv,)``, the feet's world positions ``(4, 3)``, the
        CoM ``(3,)``, the legs' bias forces ``(12,)`` and the feet's position Jacobians
        ``(4, 3, nv)`` (:class:`~benchmark.plants.a1.tick_batch.TickBatch`)."""
        model, data = self.model, self.data
        for leg in range(4):
            mujoco.mj_jacGeom(model, data, jacobians[leg], None, self.feet[leg])
        qpos[:] = self._qpos
        qvel[:] = self._qvel
        feet[:] = self._geom_xpos[self.feet]
        com[:] = self._com
        bias[:] = self._leg_bias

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
        self.advance_targets(state[5])
        frequency = gait.frequency_at(self.velocity_target)
        swing_duration = gait.swing_duration(frequency)

        for leg, jacobian in enumerate(self._jacobian_rows):
            mujoco.mj_jacGeom(model, data, jacobian, None, self.feet[leg])
        # Each leg's 3x3 block: the foot's velocity per joint velocity of that leg.
        leg_jacobians = self._jacobians.take(self._leg_blocks).tolist()
        feet = self._geom_xpos[self.feet].tolist()
        com = self._com.tolist()
        torque = self._leg_bias.tolist()
        stance_legs = []
        for leg in range(4):
            was_stance = self.in_stance[leg]
            self.in_stance[leg], progress = gait.leg_phase(leg, self.phase)
            if self.in_stance[leg]:
                stance_legs.append(leg)
                continue
            if was_stance:
                self.swing_start[leg] = tuple(feet[leg])
            tau_ab, tau_hip, tau_knee = self._swing_torque(
                leg, progress, swing_duration, frequency, qpos, qvel, r, com, feet[leg],
                leg_jacobians[leg],
            )  # fmt: skip
            torque[3 * leg] += tau_ab
            torque[3 * leg + 1] += tau_hip
            torque[3 * leg + 2] += tau_knee
        if stance_legs:
            if self.settings.stance == "mpc":
                # re-planned at every MPC interval and whenever the stance feet changed
                if self.ticks % self.mpc_ticks == 0 or self.in_stance != self.planned_stance:
                    self.replan(state, rotation, qvel, residual, frequency)
                forces = self.planned_forces
            else:
                forces = self._qp_forces(state, rotation, qvel, residual, feet, com, stance_legs)
            for leg in stance_legs:
                fx, fy, fz = forces[leg]
                (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = leg_jacobians[leg]
                torque[3 * leg] -= fx * a0 + fy * b0 + fz * c0
                torque[3 * leg + 1] -= fx * a1 + fy * b1 + fz * c1
                torque[3 * leg + 2] -= fx * a2 + fy * b2 + fz * c2
        self._ctrl[:] = torque
        self.time += CONTROL_DT
        self.phase += frequency * CONTROL_DT
        self.ticks += 1

    def _qp_forces(
        self,
        state: list[float],
        rotation: np.ndarray,
        qvel: list[float],
        residual: list[float],
        feet: list[list[float]],
        com: list[float],
        stance_legs: list[int],
    ) -> dict[int, list[float]]:
        """The single-step QP's forces on ``stance_legs`` for the PD's acceleration."""
        position_error, velocity_error = self.com_errors(state, qvel[0:3])
        a = pd_acceleration(position_error, velocity_error, np.asarray(residual)).tolist()
        cos_yaw, sin_yaw = math.cos(state[5]), math.sin(state[5])
        r = rotation.ravel().tolist()
        self._world_acceleration[:] = (
            cos_yaw * a[0] - sin_yaw * a[1],
            sin_yaw * a[0] + cos_yaw * a[1],
            a[2],
            r[0] * a[3] + r[1] * a[4] + r[2] * a[5],
            r[3] * a[3] + r[4] * a[4] + r[5] * a[5],
            r[6] * a[3] + r[7] * a[4] + r[8] * a[5],
        )
        relative = [
            (feet[leg][0] - com[0], feet[leg][1] - com[1], feet[leg][2] - com[2])
            for leg in stance_legs
        ]
        inertia_inv = rotation @ self.inertia_inv_body @ rotation.T
        forces = self.qp.solve(relative, inertia_inv, self._world_acceleration).tolist()
        return dict(zip(stance_legs, forces, strict=True))

    def replan(
        self,
        state: list[float],
        rotation: np.ndarray,
        qvel: list[float],
        residual: list[float],
        frequency: float,
    ) -> None:
        """Solve the stance MPC from now (its feet, reference and QP) into :attr:`plan`
        ``(N, 4, 3)``, N; its first interval's forces are applied until the next plan."""
        reference = self.mpc_reference(state, qvel[0:3], np.asarray(residual))
        self.apply_plan(self.mpc_inputs(state, rotation, qvel, frequency, reference))

    def mpc_inputs(
        self,
        state: list[float],
        rotation: np.ndarray,
        qvel: list[float],
        frequency: float,
        reference: np.ndarray,
    ) -> MPCInputs:
        """What the MPC's solve of now starts from (:meth:`replan`), with the
        ``reference`` of :meth:`mpc_reference`."""
        feet, contact = self.mpc_feet(state, qvel, frequency)
        x0 = np.empty(12)
        x0[0:3] = state[3:6]
        x0[3:6] = self._com
        x0[6:9] = rotation @ self._qvel[3:6]
        x0[9:12] = self._qvel[0:3]
        return MPCInputs(x0, reference, rotation, feet, contact)

    def apply_plan(self, inputs: MPCInputs, problem: MPCProblem | None = None) -> None:
        """Solve the MPC from ``inputs`` (its QP ``problem`` of them, where the caller
        has it: :func:`~benchmark.plants.a1.mpc_batch.mpc_problems`) into :attr:`plan`."""
        elapsed = round((self.ticks - self.planned_tick) / self.mpc_ticks)
        self.plan = self.mpc.solve(inputs, elapsed, problem)
        self.planned_stance = list(self.in_stance)
        self.planned_tick = self.ticks
        self.planned_forces = self.plan[0].tolist()

    def mpc_feet(
        self, state: list[float], qvel: list[float], frequency: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """World foot positions ``(N, 4, 3)`` and stance flags ``(N, 4)`` of the MPC's
        intervals: interval 0 has the stance of now, interval ``k`` the gait's at its
        midpoint; a foot stands where it stands until it lifts, then where its next
        landing (the Raibert point for that touchdown) puts it."""
        settings, gait = self.settings.mpc, self.gait
        n, dt = settings.horizon, settings.interval
        midpoints = (np.arange(n) + 0.5) * dt
        midpoints[0] = 0.0
        contact = gait.stance_table(self.phase, frequency, midpoints)
        contact[0] = self.in_stance
        positions = np.empty((n, 4, 3))
        positions[:] = self._geom_xpos[self.feet]
        stance_duration = gait.stance_duration(frequency)
        cos_yaw, sin_yaw = math.cos(state[5]), math.sin(state[5])
        com = self._com.tolist()
        for leg in range(4):
            touchdown = gait.cycles_to_touchdown(leg, self.phase) / frequency
            if touchdown <= midpoints[-1]:
                landing = self._landing(
                    leg, cos_yaw, sin_yaw, com, qvel, touchdown, stance_duration
                )
                positions[midpoints >= touchdown, leg] = landing
        return positions, contact

    def _landing(
        self,
        leg: int,
        cos_yaw: float,
        sin_yaw: float,
        com: list[float],
        qvel: list[float],
        time_left: float,
        stance_duration: float,
    ) -> tuple[float, float, float]:
        """World landing point of ``leg`` touching down in ``time_left`` s (Raibert),
        for the heading ``(cos_yaw, sin_yaw)`` and the CoM at ``com``."""
        hip_x, hip_y = self._hip_under_thigh[leg]
        command = self.velocity_target
        landing_x, landing_y = raibert_landing(
            (
                com[0] + cos_yaw * hip_x - sin_yaw * hip_y,
                com[1] + sin_yaw * hip_x + cos_yaw * hip_y,
            ),
            (qvel[0], qvel[1]),
            (cos_yaw * command, sin_yaw * command),
            time_left,
            stance_duration,
            self.settings.swing.raibert_gain,
        )
        return landing_x, landing_y, self._foot_radius

    def _swing_torque(
        self,
        leg: int,
        progress: float,
        swing_duration: float,
        frequency: float,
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
        landing = self._landing(
            leg,
            r[0] / norm,
            r[3] / norm,
            com,
            qvel,
            (1.0 - progress) * swing_duration,
            self.gait.stance_duration(frequency),
        )
        target, target_velocity = swing_target(
            self.swing_start[leg],
            landing,
            progress,
            swing_duration,
            swing.height * self.gait.frequency / frequency,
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
