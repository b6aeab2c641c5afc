"""The A1's convex stance MPC: its prediction model against the exact zero-order hold of
the rigid body, its forces against the friction pyramid and the normal-force limits,
its two solvers against each other, its reference against the CoM PD law, and walks."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.linalg import expm

import benchmark.plants.a1.controller as controller_module
from benchmark.errors import UserInputError
from benchmark.plants.a1.adapter import A1Plant
from benchmark.plants.a1.com_pd import pd_acceleration
from benchmark.plants.a1.qp_solvers import solve_active_set, solve_clarabel
from benchmark.plants.a1.stance_mpc import MPCInputs, MPCSettings, StanceMPC
from benchmark.plants.a1.swing import swing_target
from benchmark.plants.interface import PlantSpec
from benchmark.plants.plant_file import load_plant_definition

MASS = 12.45
INERTIA = np.diag([0.07, 0.26, 0.30])
GRAVITY = 9.81


def a1_spec(**changes) -> PlantSpec:
    return replace(load_plant_definition("a1").spec, **changes)


def skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def random_problem(rng: np.random.Generator, horizon: int = 6, interval: float = 0.03):
    """A random MPC instance: state, reference, rotation, feet, contact table."""
    weights = tuple(rng.uniform(0.5, 3.0, 12))
    settings = MPCSettings(horizon, interval, weights, force_weight=1e-4)
    rotation = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    rotation *= np.sign(np.linalg.det(rotation))
    state = rng.normal(size=12)
    reference = rng.normal(size=(horizon, 12))
    feet = rng.normal(size=(horizon, 4, 3)) * 0.2
    contact = rng.random((horizon, 4)) < 0.6
    contact[0, 0] = True
    return settings, state, reference, rotation, feet, contact


def zero_order_hold(state, reference, rotation, feet, contact, forces, settings) -> np.ndarray:
    """``x_1 .. x_N`` of the rigid body of the module docstring of ``stance_mpc``
    integrated exactly (matrix exponential of the continuous system with the forces and
    gravity held over each interval), written out independently of the module."""
    inertia_inv = rotation @ np.linalg.inv(INERTIA) @ rotation.T
    yaw = state[2]
    yaw_rotation = np.array(
        [[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]]
    )
    a_c = np.zeros((12, 12))
    a_c[0:3, 6:9] = yaw_rotation.T
    a_c[3:6, 9:12] = np.eye(3)
    com = np.vstack([state[3:6], reference[:-1, 3:6]])
    x, states = state.copy(), []
    for k in range(settings.horizon):
        b_c = np.zeros((12, 13))
        b_c[11, 12] = -GRAVITY
        for leg in range(4):
            if contact[k, leg]:
                b_c[6:9, 3 * leg : 3 * leg + 3] = inertia_inv @ skew(feet[k, leg] - com[k])
                b_c[9:12, 3 * leg : 3 * leg + 3] = np.eye(3) / MASS
        augmented = np.zeros((25, 25))
        augmented[:12, :12], augmented[:12, 12:] = a_c, b_c
        step = expm(augmented * settings.interval)
        x = step[:12, :12] @ x + step[:12, 12:] @ np.append(forces[k].ravel(), 1.0)
        states.append(x)
    return np.array(states)


def test_condensed_qp_equals_the_exact_discretisation_of_the_rigid_body() -> None:
    """H and c from the block sums equal B^T Q B + alpha I and B^T Q (X_free - X*) with
    B and X_free taken column by column from the matrix-exponential simulation."""
    rng = np.random.default_rng(3)
    for _ in range(3):
        settings, state, reference, rotation, feet, contact = random_problem(rng)
        mpc = StanceMPC(MASS, INERTIA, 0.5, settings)
        H, c, G, h, pairs = mpc.problem(MPCInputs(state, reference, rotation, feet, contact))
        columns = []
        for z in np.vstack([np.zeros(len(c)), np.eye(len(c))]):
            forces = np.zeros((settings.horizon, 4, 3))
            forces[pairs[:, 0], pairs[:, 1]] = z.reshape(-1, 3)
            args = (state, reference, rotation, feet, contact, forces, settings)
            columns.append(zero_order_hold(*args).ravel())
        free = columns[0]
        B = np.column_stack(columns[1:]) - free[:, None]
        Q = np.tile(settings.state_weights, settings.horizon)
        assert np.allclose(mpc.free_response(state).ravel(), free, atol=1e-12)
        expected_H = B.T @ (Q[:, None] * B) + settings.force_weight * np.eye(len(c))
        assert np.allclose(H, expected_H, rtol=1e-10, atol=1e-14)
        assert np.allclose(c, B.T @ (Q * (free - reference.ravel())), rtol=1e-10, atol=1e-14)
        assert G.shape == (2 * len(c), len(c)) and len(pairs) == contact.sum()


def walking_problems(friction: float, seconds: float = 1.0, command: float = 1.0):
    """The MPC, the problems it met while the A1 walked (assumed friction ``friction``)
    and the plans it returned, ``(N, 4, 3)`` each."""
    plant = A1Plant(a1_spec(), rng=np.random.default_rng(0))
    plant.set_parameters(
        {"velocity_command": command, "friction": 0.8, "assumed_friction": friction}
    )
    plant.reset()
    mpc, problems, plans = plant.controller.mpc, [], []
    build, solve = mpc.problem, mpc.solve

    def recording_problem(*args):
        problems.append(build(*args))
        return problems[-1]

    def recording_solve(*args):
        plans.append(solve(*args))
        return plans[-1]

    mpc.problem, mpc.solve = recording_problem, recording_solve
    for _ in range(round(seconds / plant.spec.control_period)):
        plant.step(np.zeros(6))
    return mpc, problems, plans


def test_mpc_forces_keep_the_friction_pyramid_and_normal_force_limits() -> None:
    """On walking problems with an assumed mu of 0.2, the unconstrained minimiser leaves
    the pyramid (so the limits bind); the solution of every interval, as the solver
    gives it and as the MPC planned it while walking, keeps |f_x|, |f_y| <= mu f_z and
    0.1 m g <= f_z <= 10 m g (m g of the model's mass) on every stance foot."""
    mpc, problems, plans = walking_problems(friction=0.2)
    weight = mpc.mass * GRAVITY
    tolerance = 1e-7 * weight
    binding = 0
    solved = [solve_active_set(H, c, G, h)[0].reshape(-1, 3) for H, c, G, h, _ in problems]
    planned = [plan[np.any(plan != 0.0, axis=2)] for plan in plans]
    for H, c, *_ in problems:
        unconstrained = np.linalg.solve(H, -c).reshape(-1, 3)
        binding += bool(np.any(np.abs(unconstrained[:, :2]) > 0.2 * unconstrained[:, 2:]))
    assert len(plans) == len(problems) and [len(f) for f in planned] == [
        len(p[4]) for p in problems
    ]
    for forces in solved + planned:
        assert np.all(np.abs(forces[:, 0]) <= 0.2 * forces[:, 2] + tolerance)
        assert np.all(np.abs(forces[:, 1]) <= 0.2 * forces[:, 2] + tolerance)
        assert np.all(forces[:, 2] >= 0.1 * weight - tolerance)
        assert np.all(forces[:, 2] <= 10.0 * weight + tolerance)
    assert binding > len(problems) / 4, (binding, len(problems))


def test_active_set_and_clarabel_give_the_same_mpc_forces() -> None:
    mpc, problems, _ = walking_problems(friction=0.3, seconds=0.5)
    weight = mpc.mass * GRAVITY
    for H, c, G, h, _ in problems[::3]:
        fast, active = solve_active_set(H, c, G, h)
        reference = solve_clarabel(H, c, G, h, weight)
        objective = 0.5 * fast @ H @ fast + c @ fast
        objective_reference = 0.5 * reference @ H @ reference + c @ reference
        assert objective <= objective_reference + 1e-7 * abs(objective_reference)
        assert np.allclose(fast, reference, atol=1e-3 * weight)
        assert np.allclose(G[active] @ fast, h[active], atol=1e-9 * weight)


def test_the_warm_start_of_the_mpc_gives_the_cold_answer() -> None:
    """Solving the walking problems in sequence (each warm-started from the previous
    active set) gives what a cold start gives."""
    _, problems, _ = walking_problems(friction=0.3, seconds=0.5)
    previous: list[int] = []
    for H, c, G, h, _ in problems:
        cold, active = solve_active_set(H, c, G, h)
        warm, warm_active = solve_active_set(H, c, G, h, [i for i in previous if i < len(h)])
        assert np.allclose(warm, cold, atol=1e-7 * (1.0 + np.abs(cold).max()))
        previous = active


def test_the_mpc_reference_follows_the_pd_law_with_the_residual_for_one_interval() -> None:
    """By hand on the height axis: the reference's vertical velocity changes over each
    interval by dt times the PD's acceleration 100 (0.24 - z_k) - 10 vz_k at the
    reference's own state, plus the residual in the first interval only."""
    plant = A1Plant(a1_spec())
    plant.set_parameters({"velocity_command": 0.5})
    plant.reset()
    for _ in range(10):
        plant.step(np.zeros(6))
    controller = plant.controller
    state = plant._state.tolist()
    velocity = plant.data.qvel[0:3].tolist()
    residual = np.array([0.0, 0.0, 1.5, 0.0, 0.0, 0.0])
    dt = controller.settings.mpc.interval
    reference = controller.mpc_reference(state, velocity, residual)
    com_z = plant.data.subtree_com[controller.trunk][2]
    trunk_z = np.concatenate([[state[2]], state[2] + reference[:-1, 5] - com_z])
    vz = np.concatenate([[velocity[2]], reference[:-1, 11]])
    pd = 100.0 * (0.24 - trunk_z) - 10.0 * vz
    pd[0] += residual[2]
    assert np.allclose(np.diff(np.concatenate([[velocity[2]], reference[:, 11]])), dt * pd)
    assert np.allclose(
        np.diff(np.concatenate([[com_z], reference[:, 5]])), dt * vz + dt**2 / 2 * pd
    )
    first = pd_acceleration(*controller.com_errors(state, velocity), residual)
    assert first[2] == pytest.approx(pd[0])


def test_walk_at_1_m_s_on_friction_0p6_keeps_height_and_pitch_in_their_bands() -> None:
    """5 s at 1.0 m/s on a floor of mu 0.6 (assumed 0.45), zero residual, from the reset
    noise of seed 0: after the first 0.5 s the height stays within 0.24 +- 0.04 m, the
    pitch within +-0.15 rad, and v_x within 0.3 m/s of the command on average."""
    plant = A1Plant(a1_spec(), rng=np.random.default_rng(0))
    plant.set_parameters({"velocity_command": 1.0, "friction": 0.6, "assumed_friction": 0.45})
    plant.reset()
    states = np.array([plant.step(np.zeros(6)).copy() for _ in range(250)])[25:]
    assert np.all(np.abs(states[:, 2] - 0.24) <= 0.04), states[:, 2].min()
    assert np.all(np.abs(states[:, 4]) <= 0.15), np.abs(states[:, 4]).max()
    assert abs(states[:, 6].mean() - 1.0) < 0.3


def test_the_assumed_friction_is_the_mpc_s_and_not_the_floor_s() -> None:
    plant = A1Plant(a1_spec())
    plant.set_parameters({"friction": 0.9, "assumed_friction": 0.25})
    plant.reset()
    assert plant.controller.mpc.mu == 0.25
    assert plant.model.geom("floor").friction[0] == pytest.approx(0.9)
    G, h = plant.controller.mpc.constraints(6)
    assert G[0].tolist() == [1.0, 0.0, -0.25, 0.0, 0.0, 0.0]
    plant.set_parameters({"assumed_friction": 0.5})
    plant.reset()
    assert plant.controller.mpc.mu == 0.5


def test_the_single_step_qp_stays_selectable() -> None:
    plant = A1Plant(a1_spec(options={"stance_controller": "qp"}))
    plant.set_parameters({"velocity_command": 0.5})
    plant.reset()
    states = np.array([plant.step(np.zeros(6)).copy() for _ in range(100)])
    assert plant.controller.mpc is None and plant.controller.qp is not None
    assert states[-1, 0] > 0.5 and np.all(states[:, 2] > 0.2)


def test_bad_mpc_options_are_user_errors() -> None:
    for options, field in (
        ({"stance_controller": "lqr"}, "stance_controller"),
        ({"mpc_horizon": 2.5}, "mpc_horizon"),
        ({"mpc_interval": 0.003}, "mpc_interval"),
        ({"max_stride": 0.0}, "max_stride"),
    ):
        with pytest.raises(UserInputError, match=f"options.{field}"):
            A1Plant(a1_spec(options=options))


def swing_heights(command: float, monkeypatch: pytest.MonkeyPatch) -> list[float]:
    """The lift the controller asks of each swing (``swing_target``'s height, m) over
    the last 0.5 s of 2.5 s of walking at ``command`` (the target has ramped up)."""
    asked: list[float] = []

    def recording(start, landing, progress, duration, height):
        asked.append(height)
        return swing_target(start, landing, progress, duration, height)

    monkeypatch.setattr(controller_module, "swing_target", recording)
    plant = A1Plant(a1_spec())
    plant.set_parameters({"velocity_command": command})
    plant.reset()
    for _ in range(100):
        plant.step(np.zeros(6))
    asked.clear()
    for _ in range(25):
        plant.step(np.zeros(6))
    return asked


def test_the_swing_height_shrinks_as_the_gait_quickens(monkeypatch: pytest.MonkeyPatch) -> None:
    """By hand: 2 Hz at 0.5 m/s, lift 0.1 m (the authors'); 3 Hz at 1.5 m/s (stride
    0.3 m), lift 0.1 x 2/3 m."""
    slow, fast = swing_heights(0.5, monkeypatch), swing_heights(1.5, monkeypatch)
    assert len(slow) > 0 and np.allclose(slow, 0.1)
    assert len(fast) > 0 and np.allclose(fast, 0.1 * 2.0 / 3.0)
