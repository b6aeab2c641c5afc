"""The controller tick of ``N`` A1 robots at once, bit for bit the per-robot tick.

:class:`TickBatch` runs :meth:`LocomotionController.compute_torques
<benchmark.plants.a1.controller.LocomotionController.compute_torques>` of the stance-MPC
controller for ``N`` robots with NumPy over a leading robot axis: the command ramp, the
gait, the swing legs (Raibert landing, swing path, inverse kinematics, joint PD) and
the stance torques ``-J^T f``. Each robot's MuJoCo calls (its foot Jacobians) and its
MPC re-plans (:meth:`~benchmark.plants.a1.controller.LocomotionController.replan`, a QP
of its own size) stay per robot.

Exactness. Every entry is computed by the same floating-point operations in the same
order as the per-robot code does it with Python floats: elementwise ``+ - * /`` and
``sqrt`` are IEEE-exact in both, so the expressions are written out as there (no
matrix products, whose BLAS kernels may sum in another order or fuse); Python's
``min`` and ``max`` are mirrored by :func:`py_min` and :func:`py_max` (the same
operand on ties and NaN); the transcendental functions are Python's ``math`` ones,
called per robot (:func:`each`: NumPy's own may differ in the last bit). The batch
loads each robot's controller state from its controller at the start of an agent step
and stores it back (:meth:`TickBatch.store`) at the end, before a re-plan, and where
the robot's step fails, so the controllers hold what the per-robot ticks leave.
``tests/test_a1_tick_batch.py`` checks every torque and trajectory against the
per-robot path.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from benchmark.errors import PlantFailure
from benchmark.plants.a1.com_pd import (
    COMMAND_RAMP,
    com_pd_errors,
    reference_states,
    roll_reference,
)
from benchmark.plants.a1.controller import CONTROL_DT, LocomotionController
from benchmark.plants.a1.gait import TROT_OFFSETS
from benchmark.plants.a1.mpc_batch import mpc_problems
from benchmark.plants.a1.stance_mpc import yaw_rotation


def each(function: Callable[..., float], *columns: np.ndarray | float) -> np.ndarray:
    """``function`` (a ``math`` function) of each row's entries of ``columns`` ``(k,)``
    (a float stands for the same value in every row), as a ``(k,)`` array."""
    k = next(len(c) for c in columns if isinstance(c, np.ndarray))
    lists = [c.tolist() if isinstance(c, np.ndarray) else [c] * k for c in columns]
    return np.array(list(map(function, *lists)), dtype=np.float64)


def py_max(a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray:
    """Python's ``max(a, b)`` per entry: ``b`` where ``b > a``, else ``a``."""
    return np.where(b > a, b, a)


def py_min(a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray:
    """Python's ``min(a, b)`` per entry: ``b`` where ``b < a``, else ``a``."""
    return np.where(b < a, b, a)


def leg_inverse_kinematics_batch(
    x: np.ndarray, y: np.ndarray, z: np.ndarray, lateral: float, thigh: float, calf: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`~benchmark.plants.a1.kinematics.leg_inverse_kinematics` of ``(k,)`` foot
    positions (m, relative to the abduction joint, trunk frame): ``(q_ab, q_hip,
    q_knee)``, ``(k,)`` each, rad."""
    reach_sq = py_max(y * y + z * z - lateral * lateral, 1e-12)
    leg_sq = x * x + reach_sq
    cos_knee = (leg_sq - thigh * thigh - calf * calf) / (2.0 * thigh * calf)
    q_knee = -each(math.acos, py_max(-1.0, py_min(1.0, cos_knee)))
    z_leg = -np.sqrt(reach_sq)
    a = thigh + calf * each(math.cos, q_knee)
    b = calf * each(math.sin, q_knee)
    q_hip = each(math.atan2, -x, -z_leg) - each(math.atan2, b, a)
    q_ab = each(math.atan2, z, y) - each(math.atan2, z_leg, lateral)
    q_ab = (q_ab + math.pi) % (2.0 * math.pi) - math.pi
    return q_ab, q_hip, q_knee


def solve_3x3_batch(m: np.ndarray, b: Sequence[np.ndarray]) -> list[np.ndarray]:
    """:func:`~benchmark.plants.a1.controller.solve_3x3` of ``m`` ``(k, 3, 3)`` and
    ``b`` (3 arrays ``(k,)``): 3 arrays ``(k,)``, zeros where ``m`` is singular."""
    a, b1, c = m[:, 0, 0], m[:, 0, 1], m[:, 0, 2]
    d, e, f = m[:, 1, 0], m[:, 1, 1], m[:, 1, 2]
    g, h, i = m[:, 2, 0], m[:, 2, 1], m[:, 2, 2]
    co0, co1, co2 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * co0 + b1 * co1 + c * co2
    singular = np.abs(det) < 1e-12
    det = np.where(singular, 1.0, det)
    x, y, z = b
    solved = (
        (x * co0 + y * (c * h - b1 * i) + z * (b1 * f - c * e)) / det,
        (x * co1 + y * (a * i - c * g) + z * (c * d - a * f)) / det,
        (x * co2 + y * (b1 * g - a * h) + z * (a * e - b1 * d)) / det,
    )
    return [np.where(singular, 0.0, value) for value in solved]


class TickBatch:
    """The controller ticks of one agent step of the robots of ``controllers`` (all of
    one plant spec, stance ``"mpc"``), from their state now (module docstring).

    Args:
        controllers: the robots' controllers, row ``i`` of every array is robot ``i``'s.
        residuals: each robot's residual of this step (6 floats).

    Attributes:
        rotations: the trunk rotations ``(k, 3, 3)`` the caller writes before each tick.
        states: the CoM states ``(k, 12)`` of the tick (:meth:`com_states`).
    """

    def __init__(
        self, controllers: Sequence[LocomotionController], residuals: Sequence[list[float]]
    ) -> None:
        self.controllers = list(controllers)
        self.residuals = list(residuals)
        first = self.controllers[0]
        k, nv = len(self.controllers), first.model.nv
        self.rotations = np.zeros((k, 3, 3))
        self.states = np.zeros((k, 12))
        self.jacobians = np.zeros((k, 4, 3, nv))
        blocks = np.arange(3)[:, None] * nv + 6 + np.arange(3)[None, :]
        self._leg_blocks = np.array([leg * 3 * nv + 3 * leg + blocks for leg in range(4)])
        self.qpos = np.zeros((k, first.model.nq))
        self.qvel = np.zeros((k, nv))
        self.feet = np.zeros((k, 4, 3))
        self.com = np.zeros((k, 3))
        self.bias = np.zeros((k, 12))
        self.velocity_command = np.array([c.velocity_command for c in self.controllers])
        self.velocity_target = np.array([c.velocity_target for c in self.controllers])
        self.time = np.array([c.time for c in self.controllers])
        self.phase = np.array([c.phase for c in self.controllers])
        self.ticks = np.array([c.ticks for c in self.controllers], dtype=np.int64)
        self.reference_xy = np.array([c.reference_xy for c in self.controllers])
        self.swing_start = np.array([c.swing_start for c in self.controllers])
        self.in_stance = np.array([c.in_stance for c in self.controllers])
        self.planned_stance = np.array([c.planned_stance for c in self.controllers])
        self.planned_forces = np.array([c.planned_forces for c in self.controllers])
        geometry, settings = first.geometry, first.settings
        self._hip_under_thigh = [
            (geometry.hip_offsets[leg, 0], geometry.hip_offsets[leg, 1] + geometry.lateral[leg])
            for leg in range(4)
        ]
        self._geometry, self._settings, self._gait = geometry, settings, settings.gait
        self._trunk = first.trunk

    _ROW_ARRAYS = (
        "rotations",
        "states",
        "jacobians",
        "qpos",
        "qvel",
        "feet",
        "com",
        "bias",
        "velocity_command",
        "velocity_target",
        "time",
        "phase",
        "ticks",
        "reference_xy",
        "swing_start",
        "in_stance",
        "planned_stance",
        "planned_forces",
    )

    def drop(self, row: int) -> None:
        """Take robot ``row`` out of the batch (its step failed; store it first)."""
        del self.controllers[row]
        del self.residuals[row]
        for name in self._ROW_ARRAYS:
            setattr(self, name, np.delete(getattr(self, name), row, axis=0))

    def store(self, row: int) -> None:
        """Write robot ``row``'s controller state into its controller."""
        c = self.controllers[row]
        c.velocity_target = float(self.velocity_target[row])
        c.time = float(self.time[row])
        c.phase = float(self.phase[row])
        c.ticks = int(self.ticks[row])
        c.reference_xy = self.reference_xy[row].tolist()
        c.swing_start = [tuple(foot) for foot in self.swing_start[row].tolist()]
        c.in_stance = self.in_stance[row].tolist()
        c.planned_stance = self.planned_stance[row].tolist()
        c.planned_forces = self.planned_forces[row].tolist()

    def gather(self) -> None:
        """Read each robot's kinematics after its ``mj_step1`` (and its foot Jacobians)."""
        for row, c in enumerate(self.controllers):
            c.read_kinematics(
                self.qpos[row],
                self.qvel[row],
                self.feet[row],
                self.com[row],
                self.bias[row],
                self.jacobians[row],
            )

    def com_states(self) -> np.ndarray:
        """:func:`~benchmark.plants.a1.com_state.read_com_state` of every robot into
        :attr:`states` (from :attr:`rotations` and the gathered ``qpos``, ``qvel``)."""
        r = self.rotations.reshape(-1, 9).T
        v = self.qvel.T
        states = self.states
        states[:, 0:3] = self.qpos[:, 0:3]
        states[:, 3] = each(math.atan2, r[7], r[8])
        states[:, 4] = each(math.asin, py_max(-1.0, py_min(1.0, -r[6])))
        states[:, 5] = each(math.atan2, r[3], r[0])
        states[:, 6] = r[0] * v[0] + r[3] * v[1] + r[6] * v[2]
        states[:, 7] = r[1] * v[0] + r[4] * v[1] + r[7] * v[2]
        states[:, 8] = r[2] * v[0] + r[5] * v[1] + r[8] * v[2]
        states[:, 9:12] = self.qvel[:, 3:6]
        return states

    def tick(self) -> dict[int, str]:
        """One controller tick of every robot (after :meth:`gather` and
        :meth:`com_states`): the torques into each robot's ``data.ctrl``. Returns the
        rows whose re-plan failed, with the reason (their torques are not written)."""
        gait, state = self._gait, self.states.T
        step = COMMAND_RAMP * CONTROL_DT
        command = self.velocity_target + py_min(
            step, py_max(-step, self.velocity_command - self.velocity_target)
        )
        self.velocity_target = command
        self.reference_xy[:, 0] += CONTROL_DT * each(math.cos, state[5]) * command
        self.reference_xy[:, 1] += CONTROL_DT * each(math.sin, state[5]) * command
        frequency = py_max(gait.frequency, np.abs(command) * gait.duty / gait.max_stride)
        leg_jacobians = self.jacobians.reshape(len(frequency), -1)[:, self._leg_blocks]
        torque = self.bias.copy()
        r = self.rotations.reshape(-1, 9).T
        norm = each(math.hypot, r[0], r[3])
        heading = (r[0] / norm, r[3] / norm)
        for leg in range(4):
            own = (self.phase + TROT_OFFSETS[leg]) % 1.0
            stance = own < gait.duty
            lifted = self.in_stance[:, leg] & ~stance
            self.swing_start[lifted, leg] = self.feet[lifted, leg]
            self.in_stance[:, leg] = stance
            rows = np.flatnonzero(~stance)
            if len(rows):
                progress = (own[rows] - gait.duty) / (1.0 - gait.duty)
                torque[rows, 3 * leg : 3 * leg + 3] += self._swing_torque(
                    leg, rows, progress, frequency[rows], heading, leg_jacobians[rows, leg]
                )
        failures = self._replan(frequency)
        for leg in range(4):
            rows = np.flatnonzero(self.in_stance[:, leg])
            fx, fy, fz = self.planned_forces[rows, leg].T
            jacobian = leg_jacobians[rows, leg]
            for joint in range(3):
                torque[rows, 3 * leg + joint] -= (
                    fx * jacobian[:, 0, joint]
                    + fy * jacobian[:, 1, joint]
                    + fz * jacobian[:, 2, joint]
                )
        for row, c in enumerate(self.controllers):
            if row not in failures:
                c.data.ctrl[:] = torque[row]
        self.time += CONTROL_DT
        self.phase += frequency * CONTROL_DT
        self.ticks += 1
        return failures

    def _replan(self, frequency: np.ndarray) -> dict[int, str]:
        """The MPC re-plans due now (at every MPC interval and where the stance feet
        changed), robot by robot; the rows whose re-plan failed, with the reason."""
        mpc_ticks = self.controllers[0].mpc_ticks
        due = self.in_stance.any(axis=1) & (
            (self.ticks % mpc_ticks == 0) | (self.in_stance != self.planned_stance).any(axis=1)
        )
        failures: dict[int, str] = {}
        rows = np.flatnonzero(due).tolist()
        if not rows:
            return failures
        for row in rows:
            self.store(row)
        references = self.mpc_references(np.array(rows))
        controllers = [self.controllers[row] for row in rows]
        inputs = [
            c.mpc_inputs(
                self.states[row].tolist(),
                self.rotations[row].copy(),
                self.qvel[row].tolist(),
                float(frequency[row]),
                reference,
            )
            for c, row, reference in zip(controllers, rows, references, strict=True)
        ]
        problems = mpc_problems([c.mpc for c in controllers], inputs)
        for row, c, x, problem in zip(rows, controllers, inputs, problems, strict=True):
            try:
                c.apply_plan(x, problem)
            except PlantFailure as failure:
                failures[row] = failure.reason
                continue
            self.planned_forces[row] = c.planned_forces
            self.planned_stance[row] = c.planned_stance
        return failures

    def mpc_references(self, rows: np.ndarray) -> np.ndarray:
        """:meth:`LocomotionController.mpc_reference
        <benchmark.plants.a1.controller.LocomotionController.mpc_reference>` of the robots
        ``rows`` ``(g,)`` at once (after this tick's command ramp): ``(g, N, 12)``."""
        settings = self._settings.mpc
        s = self.states[rows].T
        position_error, velocity_error = com_pd_errors(
            s,
            self.qvel[rows, 0:3].T,
            self.reference_xy[rows].T,
            (self.velocity_target[rows], self._settings.desired_height),
            (each(math.cos, s[5]), each(math.sin, s[5]), each(math.remainder, s[5], 2.0 * math.pi)),
        )
        residual = np.array([self.residuals[row] for row in rows.tolist()])
        rolled = roll_reference(
            position_error,
            velocity_error,
            self.velocity_target[rows],
            self.velocity_command[rows],
            residual,
            settings,
        )
        # the heading and trunk rotations as the per-robot code has them ((3, 3) arrays)
        heading = np.array([yaw_rotation(yaw) for yaw in s[5].tolist()])[:, :2, :2]
        rotation = np.array(
            [self.controllers[row].data.xmat[self._trunk].reshape(3, 3) for row in rows]
        )
        return reference_states(s[3:6].T, self.com[rows], rolled, heading, rotation)

    def _swing_torque(
        self,
        leg: int,
        rows: np.ndarray,
        progress: np.ndarray,
        frequency: np.ndarray,
        heading: tuple[np.ndarray, np.ndarray],
        jacobian: np.ndarray,
    ) -> np.ndarray:
        """Joint PD torques ``(k_rows, 3)`` of ``leg`` swinging in robots ``rows``, as
        :meth:`LocomotionController._swing_torque` gives them."""
        gait, swing, geometry = self._gait, self._settings.swing, self._geometry
        q, v = self.qpos[rows].T, self.qvel[rows].T
        r = self.rotations[rows].reshape(-1, 9).T
        com = self.com[rows].T
        cos_yaw, sin_yaw = heading[0][rows], heading[1][rows]
        swing_duration = (1.0 - gait.duty) / frequency
        # the Raibert landing (LocomotionController._landing)
        hip_x, hip_y = self._hip_under_thigh[leg]
        time_left = (1.0 - progress) * swing_duration
        half = 0.5 * (gait.duty / frequency)
        command = self.velocity_target[rows]
        command_x, command_y = cos_yaw * command, sin_yaw * command
        gain_x, gain_y = swing.raibert_gain
        landing_x = (
            com[0]
            + cos_yaw * hip_x
            - sin_yaw * hip_y
            + v[0] * time_left
            + command_x * half
            + gain_x * (v[0] - command_x)
        )
        landing_y = (
            com[1]
            + sin_yaw * hip_x
            + cos_yaw * hip_y
            + v[1] * time_left
            + command_y * half
            + gain_y * (v[1] - command_y)
        )
        # the swing path (swing.swing_target)
        start = self.swing_start[rows, leg].T
        height = swing.height * gait.frequency / frequency
        s = progress * progress * (3.0 - 2.0 * progress)
        s_rate = 6.0 * progress * (1.0 - progress) / swing_duration
        phase = 2.0 * math.pi * progress
        dx, dy, dz = landing_x - start[0], landing_y - start[1], geometry.foot_radius - start[2]
        target = (
            start[0] + s * dx,
            start[1] + s * dy,
            start[2] + s * dz + 0.5 * height * (1.0 - each(math.cos, phase)),
        )
        target_velocity = (
            s_rate * dx,
            s_rate * dy,
            s_rate * dz + height * math.pi * each(math.sin, phase) / swing_duration,
        )
        ex, ey, ez = target[0] - q[0], target[1] - q[1], target[2] - q[2]
        hip = geometry.hip_offsets[leg].tolist()
        q_des = leg_inverse_kinematics_batch(
            r[0] * ex + r[3] * ey + r[6] * ez - hip[0],
            r[1] * ex + r[4] * ey + r[7] * ez - hip[1],
            r[2] * ex + r[5] * ey + r[8] * ez - hip[2],
            float(geometry.lateral[leg]),
            geometry.thigh,
            geometry.calf,
        )
        wx = r[0] * v[3] + r[1] * v[4] + r[2] * v[5]
        wy = r[3] * v[3] + r[4] * v[4] + r[5] * v[5]
        wz = r[6] * v[3] + r[7] * v[4] + r[8] * v[5]
        foot = self.feet[rows, leg].T
        fx, fy, fz = foot[0] - q[0], foot[1] - q[1], foot[2] - q[2]
        dq_des = solve_3x3_batch(
            jacobian,
            (
                target_velocity[0] - v[0] - (wy * fz - wz * fy),
                target_velocity[1] - v[1] - (wz * fx - wx * fz),
                target_velocity[2] - v[2] - (wx * fy - wy * fx),
            ),
        )
        low, high = geometry.joint_low[leg].tolist(), geometry.joint_high[leg].tolist()
        torques = np.empty((len(rows), 3))
        for j in range(3):
            torques[:, j] = swing.kp[j] * (
                py_min(high[j], py_max(low[j], q_des[j])) - q[7 + 3 * leg + j]
            ) + swing.kd[j] * (dq_des[j] - v[6 + 3 * leg + j])
        return torques
