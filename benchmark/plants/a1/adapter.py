"""The MuJoCo Unitree A1 behind the :class:`benchmark.plants.interface.Plant` interface.

One :meth:`A1Plant.step` is one agent control period (``spec.control_period``, a
multiple of the 2 ms controller tick; 0.02 s by default = 10 ticks of the 500 Hz
:class:`~benchmark.plants.a1.controller.LocomotionController` over 20 physics steps of 1 ms).

* State (12): the CoM state of :mod:`benchmark.plants.a1.com_state`.
* Action (6): the CoM-acceleration residual ``(ax, ay, az, droll, dpitch, dyaw)`` in
  m/s^2 and rad/s^2, clipped to ``+-1.8 (10, 10, 10, 20, 20, 20)`` and added to the CoM
  PD's desired acceleration (whose sum is clipped to the same box).
* Disturbance (6, optional): accelerations ``(ax, ay, az, droll, dpitch, dyaw)`` of
  the trunk in the world frame (m/s^2, rad/s^2), applied for the whole period as an
  external wrench on the trunk (``xfrc_applied``): force = nominal total mass x linear
  part (N), torque = standing composite inertia x angular part (N m).
* Parameters (take effect at the next :meth:`reset`; their ranges are in
  ``plant.yaml``): ``friction`` (sliding friction written into the floor and all four
  feet, so MuJoCo's max-of-the-pair rule yields exactly it), ``assumed_friction``
  (the ``mu`` of the stance MPC's or QP's friction pyramid: what the controller believes
  the floor's friction to be, a design input apart from the floor), ``payload_mass`` (kg
  added to the trunk, its inertia scaled alike; the controller is not told),
  ``motor_strength`` (scale of every motor's gear: torque = strength x command, command
  limited to +-33.5 N m), ``velocity_command`` (the v_x in m/s that the controller
  tracks).
* Reset: the robot stands with its feet on the floor under the thigh joints. Without a
  state it is the standing pose (thigh 0.9, calf -1.8, trunk 0.269 m high), perturbed
  by draws from the plant's generator if it has one (height +-5 mm, roll/pitch/yaw
  +-0.02 rad, body velocities +-0.05 m/s, angular rates +-0.1 rad/s, uniform). With a
  state, its x, y, z, roll, pitch, yaw set the trunk pose, the legs are solved by
  inverse kinematics to keep the feet on the floor, its body-frame velocities set the
  trunk's, and the leg joints get the velocities that keep the feet still.
* Fall (:class:`~benchmark.errors.PlantFall`, an episode ended by a fall, as the task's
  failure box says at the end of a step): trunk height below 0.12 m, roll or pitch
  beyond 30 degrees at any physics tick.
* Failure (:class:`~benchmark.errors.PlantFailure`): a non-finite state, a MuJoCo
  instability warning, or a failure of the stance MPC's or QP's solver.
"""

from __future__ import annotations

import copy
import functools
import math
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np

from benchmark.errors import PlantFailure, PlantFall, UserInputError
from benchmark.plants.a1.com_state import STATE_NAMES, read_com_state
from benchmark.plants.a1.controller import (
    CONTROL_DT,
    STANCE_CONTROLLERS,
    ControllerSettings,
    LocomotionController,
)
from benchmark.plants.a1.gait import TrotGait
from benchmark.plants.a1.kinematics import LEG_NAMES, leg_forward_kinematics, leg_inverse_kinematics
from benchmark.plants.a1.stance_qp import QP_SOLVERS
from benchmark.plants.a1.swing import SwingSettings
from benchmark.plants.interface import PlantSpec, plant_source

MODEL_PATH = Path(__file__).with_name("a1.xml")
ACTION_NAMES = ("ax", "ay", "az", "droll", "dpitch", "dyaw")
DISTURBANCE_NAMES = tuple(f"disturbance_{name}" for name in ACTION_NAMES)
DEFAULT_PARAMETERS = {
    "friction": 0.8,
    "assumed_friction": 0.45,
    "payload_mass": 0.0,
    "motor_strength": 1.0,
    "velocity_command": 0.5,
}
POSITIVE_PARAMETERS = ("friction", "assumed_friction", "motor_strength")
"""The parameters the model takes only above 0: a friction coefficient (the floor's, the
controller's friction pyramid's) and the motors' gear scale."""
OPTION_NAMES = (
    "desired_height",
    "gait_frequency",
    "duty",
    "max_stride",
    "swing_height",
    "raibert_gain_x",
    "raibert_gain_y",
    "stance_controller",
    "qp_solver",
    "mpc_horizon",
    "mpc_interval",
)
STANDING_JOINTS = (0.0, 0.9, -1.8)
FAILURE_HEIGHT = 0.12
FAILURE_TILT = math.radians(30.0)
RESET_NOISE = np.array([0.0, 0.0, 0.005, 0.02, 0.02, 0.02, 0.05, 0.05, 0.05, 0.1, 0.1, 0.1])
INSTABILITY_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
)


def controller_settings(spec: PlantSpec) -> ControllerSettings:
    """Controller settings from ``spec.options`` (names in :data:`OPTION_NAMES`)."""
    source = plant_source(spec)
    for key in spec.options:
        if key not in OPTION_NAMES:
            raise UserInputError(source, f"options.{key}", key, f"one of {OPTION_NAMES}")
    defaults = ControllerSettings()

    def number(key: str, default: float, low: float, high: float) -> float:
        value = spec.options.get(key, default)
        if not isinstance(value, int | float) or not low <= value <= high:
            raise UserInputError(source, f"options.{key}", value, f"a number in [{low}, {high}]")
        return float(value)

    def choice(key: str, default: str, allowed: tuple[str, ...]) -> str:
        value = spec.options.get(key, default)
        if value not in allowed:
            raise UserInputError(source, f"options.{key}", value, f"one of {allowed}")
        return str(value)

    gait, mpc = defaults.gait, defaults.mpc
    horizon = number("mpc_horizon", mpc.horizon, 1, 50)
    if horizon != round(horizon):
        raise UserInputError(source, "options.mpc_horizon", horizon, "a whole number in [1, 50]")
    interval = number("mpc_interval", mpc.interval, CONTROL_DT, 0.1)
    if abs(interval / CONTROL_DT - round(interval / CONTROL_DT)) > 1e-9:
        raise UserInputError(
            source, "options.mpc_interval", interval, f"a multiple of the {CONTROL_DT} s tick"
        )
    return ControllerSettings(
        desired_height=number("desired_height", defaults.desired_height, 0.15, 0.35),
        gait=TrotGait(
            frequency=number("gait_frequency", gait.frequency, 0.5, 5.0),
            duty=number("duty", gait.duty, 0.5, 0.9),
            max_stride=number("max_stride", gait.max_stride, 0.05, math.inf),
        ),
        swing=SwingSettings(
            height=number("swing_height", defaults.swing.height, 0.0, 0.15),
            raibert_gain=(
                number("raibert_gain_x", defaults.swing.raibert_gain[0], 0.0, 0.5),
                number("raibert_gain_y", defaults.swing.raibert_gain[1], 0.0, 0.5),
            ),
        ),
        stance=choice("stance_controller", defaults.stance, STANCE_CONTROLLERS),
        qp_solver=choice("qp_solver", defaults.qp_solver, QP_SOLVERS),
        mpc=replace(mpc, horizon=round(horizon), interval=interval),
    )


def euler_to_quaternion(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Quaternion ``(w, x, y, z)`` of the Z-Y-X Euler angles (rad)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


class A1Plant:
    """The A1 quadruped with its trot controller, stepped at ``spec.control_period``.

    Args:
        spec: a PlantSpec of kind ``"a1"`` (the plant file ``plant.yaml`` beside this module).
        rng: generator of the reset noise; ``None`` resets to the exact standing pose.
    """

    def __init__(self, spec: PlantSpec, rng: np.random.Generator | None = None) -> None:
        self._check_spec(spec)
        self.spec = spec
        self.rng = rng
        self.model = copy.copy(_parsed_model())  # the robot's own: its parameters edit it
        self.data = mujoco.MjData(self.model)
        self.controller = LocomotionController(self.model, self.data, controller_settings(spec))
        self.geometry = self.controller.geometry
        self.ticks_per_step = round(spec.control_period / CONTROL_DT)
        self.steps_per_tick = round(CONTROL_DT / self.model.opt.timestep)
        self._trunk = self.model.body("trunk").id
        self._friction_geoms = [self.model.geom("floor").id] + [
            self.model.geom(f"{leg}_foot").id for leg in LEG_NAMES
        ]
        self._nominal_trunk_mass = float(self.model.body_mass[self._trunk])
        self._nominal_trunk_inertia = self.model.body_inertia[self._trunk].copy()
        self._nominal_inertia = self.controller.inertia
        self._parameters = dict(DEFAULT_PARAMETERS)
        self._state = np.zeros(12)
        self._rotation = np.zeros((3, 3))
        self._residual = np.zeros(6)
        self._failed = True
        stand = leg_forward_kinematics(
            *STANDING_JOINTS, self.geometry.lateral[0], self.geometry.thigh, self.geometry.calf
        )
        self.standing_height = self.geometry.foot_radius - stand[2]

    @staticmethod
    def _check_spec(spec: PlantSpec) -> None:
        source = plant_source(spec)
        checks = [
            ("kind", spec.kind, "a1", spec.kind == "a1"),
            ("state_names", spec.state_names, str(STATE_NAMES), spec.state_names == STATE_NAMES),
            (
                "action_names",
                spec.action_names,
                str(ACTION_NAMES),
                spec.action_names == ACTION_NAMES,
            ),
            (
                "disturbance_names",
                spec.disturbance_names,
                f"() or 6 names such as {DISTURBANCE_NAMES}",
                len(spec.disturbance_names) in (0, 6),
            ),
            (
                "parameter_names",
                spec.parameter_names,
                f"names among {tuple(DEFAULT_PARAMETERS)}",
                set(spec.parameter_names) <= set(DEFAULT_PARAMETERS),
            ),
            (
                "parameter_ranges",
                dict(spec.parameter_ranges),
                "a range [low, high] for every parameter (plant.parameters as a mapping)",
                set(spec.parameter_ranges) == set(spec.parameter_names),
            ),
            (
                "control_period",
                spec.control_period,
                f"a positive multiple of the {CONTROL_DT} s controller tick",
                spec.control_period >= CONTROL_DT
                and abs(spec.control_period / CONTROL_DT - round(spec.control_period / CONTROL_DT))
                < 1e-9,
            ),
        ]
        for field, found, expected, ok in checks:
            if not ok:
                raise UserInputError(source, field, found, expected)

    def parameters(self) -> dict[str, float]:
        """Current values of ``friction``, ``payload_mass``, ``motor_strength`` and
        ``velocity_command``."""
        return dict(self._parameters)

    def set_parameters(self, values: Mapping[str, float]) -> None:
        """Set parameters (effective from the next :meth:`reset`).

        A scenario's values are checked against the plant file's ranges once, when it is
        loaded (:meth:`~benchmark.plants.interface.PlantSpec.check_parameters`); this
        method, which any caller of the plant can reach, refuses only what the MuJoCo
        model cannot simulate: a name that is not a parameter of the plant, a value that
        is not finite, a friction, assumed friction or motor strength that is not
        positive, or a payload that leaves the trunk no mass.

        Raises:
            UserInputError: at ``parameters.<name>`` of the plant.
        """
        for name, value in values.items():
            if name not in self.spec.parameter_names:
                raise UserInputError(
                    plant_source(self.spec),
                    field="parameters",
                    found=name,
                    expected="one of " + ", ".join(self.spec.parameter_names),
                )
            lowest = self._lowest(name)
            if not (math.isfinite(value) and value > lowest):
                raise UserInputError(
                    plant_source(self.spec),
                    field=f"parameters.{name}",
                    found=value,
                    expected=f"a finite number above {lowest:g}"
                    + (" (the trunk's own mass, negated)" if name == "payload_mass" else ""),
                )
        self._parameters.update({name: float(value) for name, value in values.items()})

    def _lowest(self, name: str) -> float:
        """The bound a parameter's value must lie above for the model to simulate it."""
        if name in POSITIVE_PARAMETERS:
            return 0.0
        return -self._nominal_trunk_mass if name == "payload_mass" else -math.inf

    def _apply_parameters(self) -> None:
        model, p = self.model, self._parameters
        model.geom_friction[self._friction_geoms, 0] = p["friction"]
        trunk_mass = self._nominal_trunk_mass + p["payload_mass"]
        model.body_mass[self._trunk] = trunk_mass
        model.body_inertia[self._trunk] = self._nominal_trunk_inertia * (
            trunk_mass / self._nominal_trunk_mass
        )
        model.actuator_gear[:, 0] = p["motor_strength"]
        mujoco.mj_setConst(model, self.data)

    def _initial_state(self, state: np.ndarray | None) -> np.ndarray:
        if state is None:
            initial = np.zeros(12)
            initial[2] = self.standing_height
            if self.rng is not None:
                initial += self.rng.uniform(-RESET_NOISE, RESET_NOISE)
            return initial
        initial = np.array(state, dtype=np.float64)
        if initial.shape != (12,) or not np.all(np.isfinite(initial)):
            raise UserInputError(plant_source(self.spec), "reset state", state, "12 finite numbers")
        return initial

    def reset(self, state: np.ndarray | None = None) -> np.ndarray:
        """Start an episode standing, at ``state`` (``(12,)``) or the noisy standing pose;
        returns the state (a view overwritten by the next call)."""
        self._apply_parameters()
        model, data, geometry = self.model, self.data, self.geometry
        mujoco.mj_resetData(model, data)
        initial = self._initial_state(state)
        data.qpos[0:3] = initial[0:3]
        data.qpos[3:7] = euler_to_quaternion(*initial[3:6])
        rotation = self._rotation
        mujoco.mju_quat2Mat(rotation.reshape(9), data.qpos[3:7])
        cos_yaw, sin_yaw = math.cos(initial[5]), math.sin(initial[5])
        for leg in range(4):
            hip_x = geometry.hip_offsets[leg, 0]
            hip_y = geometry.hip_offsets[leg, 1] + geometry.lateral[leg]
            foot = np.array(
                [
                    initial[0] + cos_yaw * hip_x - sin_yaw * hip_y,
                    initial[1] + sin_yaw * hip_x + cos_yaw * hip_y,
                    geometry.foot_radius,
                ]
            )
            relative = (foot - initial[0:3]) @ rotation - geometry.hip_offsets[leg]
            joints = leg_inverse_kinematics(
                *relative, geometry.lateral[leg], geometry.thigh, geometry.calf
            )
            reached = leg_forward_kinematics(
                *joints, geometry.lateral[leg], geometry.thigh, geometry.calf
            )
            if not (
                np.allclose(reached, relative, atol=1e-6)
                and np.all(geometry.joint_low[leg] <= joints)
                and np.all(joints <= geometry.joint_high[leg])
            ):
                raise UserInputError(
                    plant_source(self.spec),
                    "reset state",
                    initial[:6].round(4).tolist(),
                    f"a trunk pose from which {LEG_NAMES[leg]}'s foot reaches the floor",
                )
            data.qpos[7 + 3 * leg : 10 + 3 * leg] = joints
        data.qvel[0:3] = rotation @ initial[6:9]
        data.qvel[3:6] = initial[9:12]
        mujoco.mj_forward(model, data)
        self._plant_feet()
        self.controller.reset(
            self._parameters["velocity_command"], self._parameters["assumed_friction"]
        )
        self._state[:] = read_com_state(data.qpos, data.qvel, rotation)
        self._failed = False
        return self._state

    def _plant_feet(self) -> None:
        """Give the leg joints the velocities that hold every foot still on the floor
        while the trunk moves (``data`` must hold the kinematics)."""
        model, data = self.model, self.data
        jacobian = np.zeros((3, model.nv))
        for leg, foot in enumerate(self.controller.feet):
            mujoco.mj_jacGeom(model, data, jacobian, None, foot)
            dofs = slice(6 + 3 * leg, 9 + 3 * leg)
            data.qvel[dofs] = np.linalg.solve(jacobian[:, dofs], -jacobian[:, :6] @ data.qvel[:6])
        mujoco.mj_forward(model, data)

    def step(self, action: np.ndarray, disturbance: np.ndarray | None = None) -> np.ndarray:
        """Advance one control period with the residual ``action`` (``(6,)``) and the
        trunk ``disturbance`` accelerations (``(6,)``); returns the state (a view)."""
        residual = self.begin_step(action, disturbance)
        model, data, controller = self.model, self.data, self.controller
        rotation = self._rotation
        for _ in range(self.ticks_per_step):
            mujoco.mj_step1(model, data)
            state_list = read_com_state(data.qpos, data.qvel, rotation)
            self.check_failure(state_list)
            try:
                controller.compute_torques(state_list, rotation, residual)
            except PlantFailure:
                self.fail()
                raise
            self.finish_tick()
        return self.end_step()

    def begin_step(self, action: np.ndarray, disturbance: np.ndarray | None) -> list[float]:
        """Check and clip ``action`` and apply ``disturbance`` (as :meth:`step`); returns
        the residual (6 floats) the controller's ticks of this step add."""
        if self._failed:
            raise PlantFailure("A1 stepped after a failure or before reset()")
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (6,):
            raise UserInputError(plant_source(self.spec), "action", action.shape, "shape (6,)")
        if not np.all(np.isfinite(action)):
            self._failed = True
            raise PlantFailure(f"non-finite action {action.tolist()}")
        np.clip(action, self.spec.action_low, self.spec.action_high, out=self._residual)
        self._apply_disturbance(disturbance)
        return self._residual.tolist()

    def fail(self) -> None:
        """Mark the robot failed (its controller's tick raised): it steps again only
        after a :meth:`reset`."""
        self._failed = True

    def finish_tick(self) -> None:
        """The physics of one controller tick after its torques: ``mj_step2``, then the
        tick's remaining ``mj_step`` calls."""
        model, data = self.model, self.data
        mujoco.mj_step2(model, data)
        for _ in range(self.steps_per_tick - 1):
            mujoco.mj_step(model, data)

    def end_step(self) -> np.ndarray:
        """The end of :meth:`step` after its ticks: the instability and fall checks;
        returns the state (a view)."""
        data, state, rotation = self.data, self._state, self._rotation
        for warning in INSTABILITY_WARNINGS:
            if data.warning[warning].number > 0:
                self._failed = True
                raise PlantFailure(f"MuJoCo instability ({mujoco.mjtWarning(warning).name})")
        state_list = read_com_state(data.qpos, data.qvel, rotation)
        self.check_failure(state_list)
        state[:] = state_list
        return state

    def _apply_disturbance(self, disturbance: np.ndarray | None) -> None:
        wrench = self.data.xfrc_applied[self._trunk]
        if disturbance is None:
            wrench[:] = 0.0
            return
        disturbance = np.asarray(disturbance, dtype=np.float64)
        if disturbance.shape != (6,) or not np.all(np.isfinite(disturbance)):
            raise UserInputError(
                plant_source(self.spec), "disturbance", disturbance, "6 finite numbers"
            )
        wrench[0:3] = self.controller.mass * disturbance[0:3]
        wrench[3:6] = self._nominal_inertia @ disturbance[3:6]

    def check_failure(self, state: list[float]) -> None:
        """Raise :class:`PlantFall` (trunk too low or tilted) or :class:`PlantFailure`
        (a non-finite entry) for the CoM ``state`` (12 floats), marking the plant
        failed; return if it walks."""
        if (
            state[2] >= FAILURE_HEIGHT
            and abs(state[3]) <= FAILURE_TILT
            and abs(state[4]) <= FAILURE_TILT
            and math.isfinite(sum(state))
        ):
            return
        self._failed = True
        time = f"at t = {self.controller.time:.3f} s"
        if not all(math.isfinite(value) for value in state):
            raise PlantFailure(f"non-finite A1 state {time}")
        if state[2] < FAILURE_HEIGHT:
            raise PlantFall(f"trunk height {state[2]:.3f} m < {FAILURE_HEIGHT} m {time}")
        raise PlantFall(
            f"trunk tilt roll {math.degrees(state[3]):.1f} deg, pitch "
            f"{math.degrees(state[4]):.1f} deg beyond 30 deg {time}"
        )

    def close(self) -> None:
        """Release the simulator (nothing is held outside Python objects)."""
        self._failed = True


@functools.cache
def _parsed_model() -> mujoco.MjModel:
    """``a1.xml`` parsed once per process; each robot takes a copy (``mj_copyModel``,
    every field the same as a parse of its own, at a tenth of the time)."""
    return mujoco.MjModel.from_xml_path(str(MODEL_PATH))
