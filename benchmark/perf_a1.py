"""Speed of the A1 plant, for ``make perf``: measurement functions that return dicts.

* :func:`measure_a1`: real-time factor of the plant with its full 500 Hz controller
  (zero residual, walking at the default 0.5 m/s), and, in the same run, the bare
  ``mj_step`` rate from the same walking states.
* :func:`measure_a1_qp`: the stance QPs met while walking, solved by the fast
  active-set solver and by Clarabel: agreement and time per solve.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from benchmark.a1 import A1Plant, a1_plant_spec
from benchmark.a1.stance_qp import GRAVITY, solve_active_set, solve_clarabel


def measure_a1(sim_seconds: float = 5.0, warmup_seconds: float = 1.0, seed: int = 0) -> dict:
    """Real-time factors of the A1 with its controller and of bare ``mj_step``.

    The plant walks ``warmup_seconds`` untimed, then ``sim_seconds`` timed. The bare rate
    replays ``mj_step`` from a snapshot of the walking state with the last torques held,
    in bursts of 100 steps (so the contacts stay those of walking).
    """
    plant = A1Plant(a1_plant_spec(), rng=np.random.default_rng(seed))
    plant.reset()
    action = np.zeros(plant.spec.n_action)
    for _ in range(round(warmup_seconds / plant.spec.control_period)):
        plant.step(action)
    n_steps = round(sim_seconds / plant.spec.control_period)
    start_wall, start_cpu = time.perf_counter(), time.process_time()
    for _ in range(n_steps):
        plant.step(action)
    wall = time.perf_counter() - start_wall
    cpu = time.process_time() - start_cpu
    simulated = n_steps * plant.spec.control_period

    model, data = plant.model, plant.data
    qpos, qvel, ctrl = data.qpos.copy(), data.qvel.copy(), data.ctrl.copy()
    bursts, burst = 50, 100
    physics_wall = 0.0
    for _ in range(bursts):
        mujoco.mj_resetData(model, data)
        data.qpos[:], data.qvel[:], data.ctrl[:] = qpos, qvel, ctrl
        mujoco.mj_forward(model, data)
        start = time.perf_counter()
        for _ in range(burst):
            mujoco.mj_step(model, data)
        physics_wall += time.perf_counter() - start
    physics_steps = bursts * burst
    step_seconds = physics_wall / physics_steps
    physics_steps_run = simulated / model.opt.timestep
    ticks = simulated / 0.002
    plant.close()
    return {
        "simulated_s": simulated,
        "wall_s": wall,
        "cpu_s": cpu,
        "real_time_factor": simulated / wall,
        "real_time_factor_cpu": simulated / cpu,
        "controller_tick_us": 1e6 * (wall - physics_steps_run * step_seconds) / ticks,
        "mj_step_us": 1e6 * step_seconds,
        "mj_step_per_s": 1.0 / step_seconds,
        "mj_step_real_time_factor": model.opt.timestep / step_seconds,
    }


def measure_a1_qp(sim_seconds: float = 2.0, seed: int = 0) -> dict:
    """The stance QPs of ``sim_seconds`` of walking, solved by both solvers.

    Returns the number of problems, how many had active constraints, the largest force
    difference (N) and the largest objective excess of the fast solver over Clarabel
    (relative to |objective|), and the mean and worst time per solve of each (us).
    """
    plant = A1Plant(a1_plant_spec(), rng=np.random.default_rng(seed))
    qp = plant.controller.qp
    problems = []

    def recording_solver(H, c, G, h):
        problems.append((H.copy(), c.copy(), G, h))
        return solve_active_set(H, c, G, h)

    qp.solve_qp = recording_solver
    plant.reset()
    action = np.zeros(plant.spec.n_action)
    for _ in range(round(sim_seconds / plant.spec.control_period)):
        plant.step(action)
    plant.close()

    fast_times, reference_times = [], []
    force_error, objective_excess, n_active = 0.0, 0.0, 0
    for H, c, G, h in problems:
        start = time.perf_counter()
        fast = solve_active_set(H, c, G, h)
        fast_times.append(time.perf_counter() - start)
        start = time.perf_counter()
        reference = solve_clarabel(H, c, G, h, force_scale=qp.mass * GRAVITY)
        reference_times.append(time.perf_counter() - start)
        force_error = max(force_error, float(np.abs(fast - reference).max()))
        objective_fast = 0.5 * fast @ H @ fast + c @ fast
        objective_reference = 0.5 * reference @ H @ reference + c @ reference
        objective_excess = max(
            objective_excess,
            float((objective_fast - objective_reference) / max(abs(objective_reference), 1e-12)),
        )
        n_active += bool(np.any(G @ fast - h > -1e-7))
    return {
        "problems": len(problems),
        "problems_with_active_constraints": n_active,
        "max_force_difference_N": force_error,
        "max_relative_objective_excess": objective_excess,
        "active_set_mean_us": 1e6 * float(np.mean(fast_times)),
        "active_set_max_us": 1e6 * float(np.max(fast_times)),
        "clarabel_mean_us": 1e6 * float(np.mean(reference_times)),
        "clarabel_max_us": 1e6 * float(np.max(reference_times)),
    }
