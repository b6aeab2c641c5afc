"""The MuJoCo A1 plant: model, controller, stance QP, parameters, failures, resets."""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from benchmark.env.plant_env import PlantEnv
from benchmark.errors import PlantFailure, PlantFall, UserInputError
from benchmark.plants.a1.adapter import MODEL_PATH, A1Plant
from benchmark.plants.a1.controller import solve_3x3
from benchmark.plants.a1.gait import TrotGait
from benchmark.plants.a1.kinematics import (
    LEG_NAMES,
    LegGeometry,
    leg_forward_kinematics,
    leg_inverse_kinematics,
)
from benchmark.plants.a1.qp_solvers import solve_active_set, solve_clarabel
from benchmark.plants.a1.stance_qp import StanceForceQP
from benchmark.plants.interface import Plant, PlantSpec
from benchmark.plants.plant_file import load_plant_definition
from benchmark.report.metrics import episode_metrics
from benchmark.safety.plant_design import design_for

NOMINAL_MASS = 4.713 + 4 * (0.696 + 1.013 + 0.226)


def a1_spec(**changes) -> PlantSpec:
    """The A1's spec from its plant file, with ``changes`` (dataclass fields)."""
    return replace(load_plant_definition("a1").spec, **changes)


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(MODEL_PATH))


def walk(plant: A1Plant, seconds: float, action: np.ndarray | None = None) -> np.ndarray:
    """States after each control period, shape ``(steps, 12)``."""
    action = np.zeros(6) if action is None else action
    steps = round(seconds / plant.spec.control_period)
    return np.array([plant.step(action).copy() for _ in range(steps)])


def test_model_dimensions_masses_ranges_and_motors(model: mujoco.MjModel) -> None:
    assert model.opt.timestep == pytest.approx(0.001)
    assert model.body_mass.sum() == pytest.approx(NOMINAL_MASS, abs=1e-6)
    assert model.body("trunk").mass[0] == pytest.approx(4.713)
    for leg in LEG_NAMES:
        assert model.body(f"{leg}_hip").mass[0] == pytest.approx(0.696)
        assert model.body(f"{leg}_thigh").mass[0] == pytest.approx(1.013)
        assert model.body(f"{leg}_calf").mass[0] == pytest.approx(0.226)
        assert np.allclose(model.joint(f"{leg}_hip_joint").range, [-0.8029, 0.8029])
        assert np.allclose(model.joint(f"{leg}_thigh_joint").range, [-1.0472, 4.1888])
        assert np.allclose(model.joint(f"{leg}_calf_joint").range, [-2.6965, -0.9163])
        assert model.geom(f"{leg}_foot").size[0] == pytest.approx(0.02)
    assert model.nu == 12
    assert np.allclose(model.actuator_ctrlrange, [[-33.5, 33.5]] * 12)
    assert np.all(model.actuator_ctrllimited)
    geometry = LegGeometry.from_model(model)
    assert np.allclose(np.abs(geometry.hip_offsets[:, :2]), [[0.183, 0.047]] * 4)
    assert np.allclose(geometry.lateral, [-0.08505, 0.08505, -0.08505, 0.08505])
    assert geometry.thigh == pytest.approx(0.2) and geometry.calf == pytest.approx(0.2)


def test_leg_kinematics_match_mujoco_and_invert(model: mujoco.MjModel) -> None:
    geometry = LegGeometry.from_model(model)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(geometry.joint_low, geometry.joint_high)
        q[:, 1] = rng.uniform(-0.5, 1.5, 4)
        data.qpos[:] = 0.0
        data.qpos[3] = 1.0
        data.qpos[7:] = q.ravel()
        mujoco.mj_kinematics(model, data)
        for leg, name in enumerate(LEG_NAMES):
            foot = data.geom(f"{name}_foot").xpos - data.qpos[:3] - geometry.hip_offsets[leg]
            args = (geometry.lateral[leg], geometry.thigh, geometry.calf)
            assert np.allclose(leg_forward_kinematics(*q[leg], *args), foot, atol=1e-12)
            joints = leg_inverse_kinematics(*foot, *args)
            assert np.allclose(leg_forward_kinematics(*joints, *args), foot, atol=1e-9)


def test_trot_schedule_pairs_diagonals_with_stance_0p3_s_and_swing_0p2_s() -> None:
    gait = TrotGait(frequency=2.0, duty=0.6)
    times = np.arange(0.0, 2.0, 0.001)
    stance = np.array([[gait.leg_phase(leg, 2.0 * t)[0] for leg in range(4)] for t in times])
    assert gait.stance_duration(2.0) == pytest.approx(0.3)
    assert gait.swing_duration(2.0) == pytest.approx(0.2)
    assert np.array_equal(stance[:, 0], stance[:, 3])  # FR with RL
    assert np.array_equal(stance[:, 1], stance[:, 2])  # FL with RR
    assert stance.mean(axis=0) == pytest.approx([0.6] * 4, abs=0.01)
    assert stance.sum(axis=1).min() == 2


def test_gait_frequency_keeps_the_stride_and_touchdowns_follow_the_schedule() -> None:
    """By hand: duty 0.6, stride at most 0.3 m: 2 Hz up to 1 m/s, then |v| 0.6 / 0.3;
    the next touchdown is where the leg's own phase wraps to 0."""
    gait = TrotGait(frequency=2.0, duty=0.6, max_stride=0.3)
    for speed, frequency in ((0.0, 2.0), (0.5, 2.0), (-1.0, 2.0), (1.5, 3.0), (-2.0, 4.0)):
        assert gait.frequency_at(speed) == pytest.approx(frequency)
        assert abs(speed) * gait.stance_duration(frequency) <= 0.3 + 1e-12
    assert gait.cycles_to_touchdown(0, 0.3) == pytest.approx(0.7)  # FR at own phase 0.3
    assert gait.cycles_to_touchdown(1, 0.3) == pytest.approx(0.2)  # FL at own phase 0.8
    phases = np.arange(0.0, 2.0, 1e-4)
    for leg in range(4):
        stance = np.array([gait.leg_phase(leg, phase)[0] for phase in phases])
        landings = phases[1:][stance[1:] & ~stance[:-1]]
        first_after = landings[landings > 0.3][0]
        assert first_after == pytest.approx(0.3 + gait.cycles_to_touchdown(leg, 0.3), abs=2e-4)


def test_solve_3x3_matches_numpy() -> None:
    rng = np.random.default_rng(2)
    for _ in range(20):
        matrix, rhs = rng.normal(size=(3, 3)), rng.normal(size=3)
        expected = np.linalg.solve(matrix, rhs)
        assert np.allclose(solve_3x3(matrix.tolist(), tuple(rhs)), expected, atol=1e-10)


def test_plant_satisfies_protocol_and_resets_to_standing() -> None:
    plant = A1Plant(a1_spec())
    assert isinstance(plant, Plant)
    state = plant.reset()
    assert plant.spec.state_names == (
        "x", "y", "z", "roll", "pitch", "yaw", "vx", "vy", "vz", "wx", "wy", "wz",
    )  # fmt: skip
    assert np.allclose(plant.data.qpos[7:], [0.0, 0.9, -1.8] * 4)
    assert state[2] == pytest.approx(0.2687, abs=1e-3)
    assert np.allclose(state[3:], 0.0)
    feet = plant.data.geom_xpos[plant.controller.feet]
    assert np.allclose(feet[:, 2], 0.02, atol=1e-9)


def test_controller_alone_walks_and_tracks_velocity() -> None:
    """Acceptance: 20 s at 0.5 m/s on friction 0.8 with zero residual, no fall, v_x RMS
    error below 0.1 m/s after the first second."""
    plant = A1Plant(a1_spec(), rng=np.random.default_rng(0))
    plant.set_parameters({"velocity_command": 0.5, "friction": 0.8})
    plant.reset()
    states = walk(plant, 20.0)
    after_first_second = states[round(1.0 / plant.spec.control_period) :]
    rms = math.sqrt(np.mean((after_first_second[:, 6] - 0.5) ** 2))
    assert rms < 0.1, rms
    assert states[-1, 0] > 0.8 * 0.5 * 19.0
    assert np.all(states[:, 2] > 0.2)
    assert np.all(np.abs(states[:, 3:5]) < 0.2)


def test_walks_backwards_on_command() -> None:
    plant = A1Plant(a1_spec())
    plant.set_parameters({"velocity_command": -0.4})
    plant.reset()
    states = walk(plant, 3.0)
    assert np.mean(states[50:, 6]) == pytest.approx(-0.4, abs=0.1)
    assert states[-1, 0] < -0.6


def random_qp(rng: np.random.Generator, qp: StanceForceQP) -> tuple[np.ndarray, ...]:
    k = int(rng.integers(1, 5))
    feet = np.column_stack(
        [rng.uniform(-0.25, 0.25, k), rng.uniform(-0.18, 0.18, k), rng.uniform(-0.3, -0.15, k)]
    )
    rotation = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    inertia = rotation @ np.diag(rng.uniform(0.05, 0.5, 3)) @ rotation.T
    acceleration = rng.uniform(-1.0, 1.0, 6) * 1.8 * np.array([10, 10, 10, 20, 20, 20])
    return qp.problem(feet, np.linalg.inv(inertia), acceleration)


def test_fast_qp_agrees_with_clarabel() -> None:
    qp = StanceForceQP(NOMINAL_MASS)
    rng = np.random.default_rng(1)
    with_active = 0
    for _ in range(150):
        H, c, G, h = random_qp(rng, qp)
        fast, active = solve_active_set(H, c, G, h)
        reference = solve_clarabel(H, c, G, h, force_scale=NOMINAL_MASS * 9.81)
        assert np.all(G @ fast - h <= 1e-7 * (1.0 + np.abs(h)))
        objective_fast = 0.5 * fast @ H @ fast + c @ fast
        objective_reference = 0.5 * reference @ H @ reference + c @ reference
        assert objective_fast <= objective_reference + 1e-7 * abs(objective_reference)
        assert np.allclose(fast, reference, atol=0.05), np.abs(fast - reference).max()
        with_active += bool(active)
        assert np.allclose(G[active] @ fast, h[active], atol=1e-9 * (1.0 + np.abs(h).max()))
        wrong_guess = sorted(rng.choice(len(h), size=min(3, len(h) // 2), replace=False))
        for guess in (active, wrong_guess):
            warm, warm_active = solve_active_set(H, c, G, h, guess)
            assert np.allclose(warm, fast, atol=1e-8 * (1.0 + np.abs(fast).max()))
            assert sorted(warm_active) == sorted(active)
    assert with_active > 50


def test_clarabel_is_selectable_and_gives_the_same_walk() -> None:
    fast = A1Plant(a1_spec())
    reference = A1Plant(a1_spec(options={"qp_solver": "clarabel"}))
    fast.reset()
    reference.reset()
    assert np.allclose(walk(fast, 0.3), walk(reference, 0.3), atol=1e-4)


def test_friction_reaches_floor_feet_and_contacts() -> None:
    plant = A1Plant(a1_spec())
    plant.set_parameters({"friction": 0.37})
    plant.reset()
    model, data = plant.model, plant.data
    geoms = ["floor"] + [f"{leg}_foot" for leg in LEG_NAMES]
    assert [model.geom(name).friction[0] for name in geoms] == pytest.approx([0.37] * 5)
    walk(plant, 0.1)
    assert data.ncon > 0
    assert [data.contact[i].friction[0] for i in range(data.ncon)] == pytest.approx(
        [0.37] * data.ncon
    )


def test_each_robot_has_its_own_model_equal_to_a_parse_of_the_file(
    model: mujoco.MjModel,
) -> None:
    """A robot's model (a copy of the process's one parse) has every array of a fresh
    parse of ``a1.xml``, bit for bit; one robot's parameters leave another's model and
    the next robot's as parsed."""
    first, second = A1Plant(a1_spec()), A1Plant(a1_spec())
    first.set_parameters({"friction": 0.37, "payload_mass": 3.0})
    first.reset()
    arrays = [
        name
        for name in dir(model)
        if not name.startswith("_") and isinstance(getattr(model, name), np.ndarray)
    ]
    assert len(arrays) > 100
    for robot in (second, A1Plant(a1_spec())):
        for name in arrays:
            assert np.array_equal(getattr(robot.model, name), getattr(model, name)), name
        assert robot.model.opt.timestep == model.opt.timestep
    assert first.model.geom("floor").friction[0] == pytest.approx(0.37)
    assert second.model.geom("floor").friction[0] == model.geom("floor").friction[0]


def test_payload_sets_total_mass_without_accumulating() -> None:
    plant = A1Plant(a1_spec())
    plant.set_parameters({"payload_mass": 3.0})
    plant.reset()
    plant.reset()
    assert plant.model.body_mass.sum() == pytest.approx(NOMINAL_MASS + 3.0)
    plant.set_parameters({"payload_mass": 0.0})
    plant.reset()
    assert plant.model.body_mass.sum() == pytest.approx(NOMINAL_MASS)


def test_motor_strength_scales_applied_torque() -> None:
    plant = A1Plant(a1_spec())
    plant.set_parameters({"motor_strength": 0.5})
    plant.reset()
    walk(plant, 0.1)
    commanded = np.clip(plant.data.ctrl, -33.5, 33.5)
    assert np.allclose(plant.data.qfrc_actuator[6:], 0.5 * commanded)
    assert np.abs(commanded).max() > 1.0


def test_disturbance_pushes_trunk_sideways() -> None:
    pushed, free = A1Plant(a1_spec()), A1Plant(a1_spec())
    pushed.reset()
    free.reset()
    push = np.array([0.0, 4.0, 0.0, 0.0, 0.0, 0.0])
    for _ in range(10):
        pushed_state = pushed.step(np.zeros(6), push)
        free_state = free.step(np.zeros(6))
    assert pushed_state[1] - free_state[1] > 0.01
    assert pushed_state[7] - free_state[7] > 0.1


def test_failures_raise_plant_failure() -> None:
    plant = A1Plant(a1_spec())
    with pytest.raises(PlantFailure, match="before reset"):
        plant.step(np.zeros(6))
    plant.reset()
    with pytest.raises(PlantFall, match="height") as fell:
        for _ in range(50):
            plant.step(np.zeros(6), np.array([0.0, 0.0, -40.0, 0.0, 0.0, 0.0]))
    assert fell.value.reason == "fall"  # what the metrics count as a fall
    with pytest.raises(PlantFailure, match="after a failure") as failed:
        plant.step(np.zeros(6))
    assert not isinstance(failed.value, PlantFall)
    plant.reset()
    roll_push = np.array([0.0, 0.0, 0.0, 80.0, 0.0, 0.0])
    with pytest.raises(PlantFall, match="tilt"):
        for _ in range(50):
            plant.step(np.zeros(6), roll_push)
    plant.reset()
    with pytest.raises(PlantFailure, match="non-finite") as failed:
        plant.step(np.array([np.nan, 0.0, 0.0, 0.0, 0.0, 0.0]))
    assert not isinstance(failed.value, PlantFall)


def test_a_fall_between_ticks_ends_the_episode_as_a_fall_not_a_plant_failure() -> None:
    """A start 5 mm above the fall height, sinking at 2 m/s: the adapter finds the trunk
    below 0.12 m between two physics ticks of the first step; the environment's episode
    ends with the failure ``"fall"`` (the metrics' ``fell``, not ``plant_failure``), as
    when the state leaves the failure box at the end of a step."""
    env = PlantEnv("a1")
    try:
        start = np.zeros(12)
        z, vz = env.plant_spec.state_index("z"), env.plant_spec.state_index("vz")
        start[z], start[vz] = 0.125 - env.set_point[z], -2.0
        env.reset(seed=0, options={"error": start})
        _, _, terminated, _, info = env.step(np.zeros(6))
        assert terminated and info["failure"] == "fall"
        design = design_for(env.definition, env.plant)
        metrics = episode_metrics(np.zeros((2, 12)), env.task, "fall", design, 0.02, None)
        assert metrics["fell"] and not metrics["plant_failure"]
    finally:
        env.close()


def test_pushed_over_start_fails_on_first_step() -> None:
    plant = A1Plant(a1_spec())
    start = np.zeros(12)
    start[2], start[3] = 0.26, math.radians(31.0)
    plant.reset(start)
    with pytest.raises(PlantFailure, match="roll 3"):
        plant.step(np.zeros(6))


def test_reset_from_state_sets_pose_velocity_and_grounds_feet() -> None:
    plant = A1Plant(a1_spec())
    start = np.array([0.1, -0.2, 0.25, 0.05, -0.03, 0.2, 0.3, -0.1, 0.05, 0.2, -0.1, 0.3])
    state = plant.reset(start)
    assert np.allclose(state, start, atol=1e-12)
    feet = plant.data.geom_xpos[plant.controller.feet]
    assert np.allclose(feet[:, 2], 0.02, atol=1e-9)
    jacobian = np.zeros((3, plant.model.nv))
    for foot in plant.controller.feet:
        mujoco.mj_jacGeom(plant.model, plant.data, jacobian, None, foot)
        assert np.allclose(jacobian @ plant.data.qvel, 0.0, atol=1e-9)
    with pytest.raises(UserInputError):
        plant.reset(np.array([0.0, 0.0, 0.45] + [0.0] * 9))


def test_reset_with_same_seed_gives_same_state() -> None:
    first = A1Plant(a1_spec(), rng=np.random.default_rng(7))
    second = A1Plant(a1_spec(), rng=np.random.default_rng(7))
    start = first.reset().copy()
    assert np.array_equal(start, second.reset())
    assert np.array_equal(walk(first, 0.2), walk(second, 0.2))
    assert not np.allclose(start, first.reset())
    other = A1Plant(a1_spec(), rng=np.random.default_rng(8))
    assert not np.allclose(start, other.reset())


def test_bad_spec_options_and_parameters_are_user_errors() -> None:
    spec = a1_spec()
    with pytest.raises(UserInputError, match="options.gait"):
        A1Plant(a1_spec(options={"gait": "bound"}))
    with pytest.raises(UserInputError, match="control_period"):
        A1Plant(a1_spec(control_period=0.003))
    with pytest.raises(UserInputError, match="qp_solver"):
        A1Plant(a1_spec(options={"qp_solver": "osqp"}))
    plant = A1Plant(spec)
    with pytest.raises(UserInputError, match="friction"):
        plant.set_parameters({"friction": -1.0})
    with pytest.raises(UserInputError, match="parameter"):
        plant.set_parameters({"gravity": 9.8})
