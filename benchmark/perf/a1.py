"""Speed of the A1 plant, for ``make perf``: measurement functions that return dicts.

* :func:`measure_a1`: real-time factor of the plant with its full 500 Hz controller
  (the default stance MPC, zero residual, walking at the default 0.5 m/s), the MPC's
  time per agent step and its share of a step, the same for the single-step QP
  controller, and, in the same run, the bare ``mj_step`` rate from the same walking
  states.
* :func:`measure_a1_qp`: the stance problems met while walking (the MPC's and the
  single-step QP's), solved by the active-set solver and by Clarabel: agreement and
  time per solve; and the triangular solves of many constraints at once against
  :data:`~benchmark.plants.a1.qp_solvers.SOLVE_COLUMNS` at a time.
* :func:`a1_evaluation_breakdown`: where the CPU time of the batched evaluation of
  eight A1 robots goes (physics, the controller's tick, the MPC's parts, the adapter,
  the harness).
* :func:`a1_map_evaluation`: the safe-region map's evaluation of one agent and seed
  (``wet_road``'s test grid), all cells' episodes in one batch against one robot at a
  time.
* :func:`a1_tick_break_even`: robots stepped by the vectorised controller tick against
  one by one, per batch size: the break-even of
  :data:`~benchmark.plants.a1.plant_batch.TICK_BATCH_BREAK_EVEN`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace
from functools import partial
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import pandas as pd
from scipy.linalg import lapack

from benchmark.plants.a1.adapter import A1Plant
from benchmark.plants.a1.controller import CONTROL_DT
from benchmark.plants.a1.qp_solvers import SOLVE_COLUMNS, solve_active_set, solve_clarabel
from benchmark.plants.interface import PlantSpec
from benchmark.plants.plant_file import load_plant_definition

if TYPE_CHECKING:
    from agents.api import Agent
    from benchmark.env.plant_env import PlantEnv
    from benchmark.run.evaluation import EvaluationPlan
    from benchmark.run.scenario import Scenario
    from benchmark.safety.design import SafetyDesign


def a1_spec(**changes) -> PlantSpec:
    """The A1's spec from its plant file, with ``changes`` (dataclass fields)."""
    return replace(load_plant_definition("a1").spec, **changes)


def _timed(owner: object, name: str, clock: list[float]) -> None:
    """Wrap the method ``owner.name`` so that its wall and CPU times (s) add up in
    ``clock[0]`` and ``clock[1]``, and its calls in ``clock[2]``."""
    method = getattr(owner, name)

    def timed(*args, **kwargs):
        start, start_cpu = time.perf_counter(), time.process_time()
        try:
            return method(*args, **kwargs)
        finally:
            clock[0] += time.perf_counter() - start
            clock[1] += time.process_time() - start_cpu
            clock[2] += 1

    setattr(owner, name, timed)


def _walk_timing(
    stance: str, sim_seconds: float, repeats: int, warmup_seconds: float, seed: int
) -> tuple[A1Plant, dict]:
    """Timed walking segments of the A1 with the ``stance`` controller."""
    plant = A1Plant(a1_spec(options={"stance_controller": stance}), rng=np.random.default_rng(seed))
    plant.reset()
    action = np.zeros(plant.spec.n_action)
    for _ in range(round(warmup_seconds / plant.spec.control_period)):
        plant.step(action)
    mpc_clock = [0.0, 0.0, 0]
    if stance == "mpc":
        _timed(plant.controller, "replan", mpc_clock)
    n_steps = round(sim_seconds / plant.spec.control_period)
    simulated = n_steps * plant.spec.control_period
    walls, cpus, mpc, mpc_cpu, plans = [], [], [], [], []
    for _ in range(repeats):
        mpc_clock[:] = [0.0, 0.0, 0]
        start_wall, start_cpu = time.perf_counter(), time.process_time()
        for _ in range(n_steps):
            plant.step(action)
        walls.append(time.perf_counter() - start_wall)
        cpus.append(time.process_time() - start_cpu)
        mpc.append(mpc_clock[0])
        mpc_cpu.append(mpc_clock[1])
        plans.append(mpc_clock[2])
    best = int(np.argmin(walls))
    result = {
        "real_time_factor": simulated / float(np.median(walls)),
        "real_time_factor_best": simulated / walls[best],
        "real_time_factor_cpu": simulated / float(np.median(cpus)),
        "agent_step_us": 1e6 * walls[best] / n_steps,
    }
    if stance == "mpc":
        result["mpc_us_per_agent_step"] = 1e6 * mpc[best] / n_steps
        result["mpc_share_of_step"] = mpc[best] / walls[best]
        result["mpc_solves_per_agent_step"] = plans[best] / n_steps
        result["mpc_us_per_solve"] = 1e6 * mpc[best] / max(plans[best], 1)
        result["mpc_cpu_us_per_agent_step"] = 1e6 * float(np.median(mpc_cpu)) / n_steps
        result["mpc_cpu_share_of_step"] = float(np.median(mpc_cpu) / np.median(cpus))
    return plant, result


def measure_a1(
    sim_seconds: float = 2.0, repeats: int = 5, warmup_seconds: float = 1.0, seed: int = 0
) -> dict:
    """Real-time factors of the A1 with its controller and of bare ``mj_step``.

    The plant walks ``warmup_seconds`` untimed, then ``repeats`` timed segments of
    ``sim_seconds``; the real-time factor (simulated over wall seconds) is given as the
    median and the best segment (the machine is shared: the best is the least disturbed)
    and from process CPU time. For the default stance MPC: its time (feet, reference,
    QP and solve, ``LocomotionController.replan``) per agent step, per solve, and its
    share of the best segment's wall time, and its median CPU time per agent step and
    share of the segment's CPU time; the same walk with the single-step QP
    controller (``qp_*``). The bare rate replays ``mj_step`` from a snapshot of the
    walking state with the last torques held, in bursts of 100 steps (so the contacts
    stay those of walking), with the median and best burst. ``controller_tick_us`` is
    the median MPC segment's time per 500 Hz tick less its 2 physics steps at the
    median rate.
    """
    plant, result = _walk_timing("mpc", sim_seconds, repeats, warmup_seconds, seed)
    _, qp = _walk_timing("qp", sim_seconds, repeats, warmup_seconds, seed)
    result.update({f"qp_{key}": value for key, value in qp.items()})

    model, data = plant.model, plant.data
    qpos, qvel, ctrl = data.qpos.copy(), data.qvel.copy(), data.ctrl.copy()
    burst = 100
    step_times = []
    for _ in range(50):
        mujoco.mj_resetData(model, data)
        data.qpos[:], data.qvel[:], data.ctrl[:] = qpos, qvel, ctrl
        mujoco.mj_forward(model, data)
        start = time.perf_counter()
        for _ in range(burst):
            mujoco.mj_step(model, data)
        step_times.append((time.perf_counter() - start) / burst)
    plant.close()
    step_seconds = float(np.median(step_times))
    simulated = round(sim_seconds / plant.spec.control_period) * plant.spec.control_period
    wall = simulated / result["real_time_factor"]
    ticks = simulated / CONTROL_DT
    result.update(
        {
            "simulated_s_per_segment": simulated,
            "segments": repeats,
            "controller_tick_us": 1e6
            * (wall - simulated / model.opt.timestep * step_seconds)
            / ticks,
            "mj_step_us": 1e6 * step_seconds,
            "mj_step_per_s": 1.0 / step_seconds,
            "mj_step_real_time_factor": model.opt.timestep / step_seconds,
            "mj_step_real_time_factor_best": model.opt.timestep / min(step_times),
        }
    )
    return result


def _recorded_problems(stance: str, sim_seconds: float, seed: int) -> list[tuple]:
    """``(H, c, G, h)`` of every stance problem of ``sim_seconds`` of walking."""
    plant = A1Plant(a1_spec(options={"stance_controller": stance}), rng=np.random.default_rng(seed))
    plant.reset()  # builds the stance controller
    solver = plant.controller.mpc if stance == "mpc" else plant.controller.qp
    build_problem = solver.problem
    problems = []

    def recording_problem(*args):
        built = build_problem(*args)
        problems.append(tuple(part.copy() for part in built[:4]))
        return built

    solver.problem = recording_problem
    plant.reset()
    action = np.zeros(plant.spec.n_action)
    for _ in range(round(sim_seconds / plant.spec.control_period)):
        plant.step(action)
    plant.close()
    return problems


def _best_time(solve: Callable, *args, repeats: int = 3) -> tuple[float, object]:
    """Shortest of ``repeats`` timed calls ``solve(*args)`` (s), and the result."""
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        result = solve(*args)
        best = min(best, time.perf_counter() - start)
    return best, result


def _compare_solvers(problems: list[tuple], force_scale: float) -> dict:
    """Active-set (cold, and warm from the previous problem of the same size) against
    Clarabel on ``problems``: agreement and time per solve."""
    times: dict[str, list[float]] = {"cold": [], "warm": [], "clarabel": []}
    guesses: dict[int, list[int]] = {}
    force_error, objective_excess, n_active = 0.0, 0.0, 0
    for H, c, G, h in problems:
        n = len(c)
        elapsed, (fast, active) = _best_time(solve_active_set, H, c, G, h)
        times["cold"].append(elapsed)
        elapsed, (warm, _) = _best_time(solve_active_set, H, c, G, h, guesses.get(n, []))
        times["warm"].append(elapsed)
        guesses[n] = active
        elapsed, reference = _best_time(solve_clarabel, H, c, G, h, force_scale)
        times["clarabel"].append(elapsed)
        force_error = max(force_error, float(np.abs(np.stack([fast, warm]) - reference).max()))
        objective_fast = 0.5 * fast @ H @ fast + c @ fast
        objective_reference = 0.5 * reference @ H @ reference + c @ reference
        objective_excess = max(
            objective_excess,
            float((objective_fast - objective_reference) / max(abs(objective_reference), 1e-12)),
        )
        n_active += bool(active)
    result = {
        "problems": len(problems),
        "mean_variables": float(np.mean([len(p[1]) for p in problems])),
        "problems_with_active_constraints": n_active,
        "max_force_difference_N": force_error,
        "max_relative_objective_excess": objective_excess,
    }
    labels = {"cold": "active_set_cold", "warm": "active_set_warm", "clarabel": "clarabel"}
    for name, values in times.items():
        result[f"{labels[name]}_mean_us"] = 1e6 * float(np.mean(values))
        result[f"{labels[name]}_median_us"] = 1e6 * float(np.median(values))
        result[f"{labels[name]}_max_us"] = 1e6 * float(np.max(values))
    result["clarabel_over_active_set_warm_median"] = float(
        np.median(times["clarabel"]) / np.median(times["warm"])
    )
    return result


def measure_a1_qp(sim_seconds: float = 1.0, seed: int = 0) -> dict:
    """The stance problems of ``sim_seconds`` of walking, solved by both solvers.

    For the MPC's problems (``mpc_*``) and the single-step QP's (``qp_*``): the number
    of problems and of their variables, how many had active constraints, the largest
    force difference (N) and the largest objective excess of the active-set solver over
    Clarabel (relative to |objective|), and the mean, median and worst time per solve
    (us, each the shortest of 3 calls) of Clarabel and of the active-set solver, cold
    and warm-started (from the previous problem's active set for as many variables; the
    MPC moves its active set by the intervals elapsed, which this does not).
    """
    force_scale = A1Plant(a1_spec()).controller.mass * 9.81
    result = {}
    for stance in ("mpc", "qp"):
        problems = _recorded_problems(stance, sim_seconds, seed)
        compared = _compare_solvers(problems, force_scale)
        result.update({f"{stance}_{key}": value for key, value in compared.items()})
        if stance == "mpc":
            result.update(_column_solves(problems))
    return result


def _solve_at_once(factor: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``H^-1 rows`` by one triangular solve pair (``factor``: ``H``'s Cholesky factor)."""
    return lapack.dpotrs(factor, rows, lower=1)[0]


def _solve_split(factor: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``H^-1 rows`` by pairs of at most ``SOLVE_COLUMNS`` columns, as the solver does."""
    return np.hstack(
        [
            lapack.dpotrs(factor, rows[:, s : s + SOLVE_COLUMNS], lower=1)[0]
            for s in range(0, rows.shape[1], SOLVE_COLUMNS)
        ]
    )


def _column_solves(problems: list[tuple], columns: int = 24, repeats: int = 20) -> dict:
    """``H^-1 g_i`` of the first ``columns`` constraints of each MPC problem, by one
    triangular solve pair of all of them and by pairs of
    :data:`~benchmark.plants.a1.qp_solvers.SOLVE_COLUMNS`: the mean time over problems
    and ``repeats`` (us, wall and process CPU, which counts BLAS threads that spin),
    and the largest difference (relative to the largest entry)."""
    ways = {"at_once": _solve_at_once, "split": _solve_split}
    times: dict[str, list[float]] = {"at_once": [], "at_once_cpu": [], "split": [], "split_cpu": []}
    difference = 0.0
    for H, _, G, _ in problems:
        factor = lapack.dpotrf(H, lower=1)[0]
        rows = G[: min(columns, len(G))].T
        solved = {}
        for name, solve in ways.items():
            start, start_cpu = time.perf_counter(), time.process_time()
            for _ in range(repeats):
                solved[name] = solve(factor, rows)
            times[name].append((time.perf_counter() - start) / repeats)
            times[name + "_cpu"].append((time.process_time() - start_cpu) / repeats)
        scale = np.abs(solved["at_once"]).max()
        difference = max(
            difference, float(np.abs(solved["split"] - solved["at_once"]).max() / scale)
        )
    result = {
        f"mpc_{columns}_columns_{k}_mean_us": 1e6 * float(np.mean(v)) for k, v in times.items()
    }
    result[f"mpc_{columns}_columns_split_max_relative_difference"] = difference
    return result


def a1_evaluation_breakdown(robots: int = 8, steps: int = 200) -> dict:
    """Where the process CPU time of :func:`benchmark.perf.evaluation.a1_evaluation`'s
    batched evaluation goes: ``robots`` episodes of ``lmi`` (``snow_road``'s first test
    condition, ``steps`` steps, half from Ω, half from the reset range) on the batch
    that ``open_plant_batch`` opens, each part timed by a wrapper around its calls.

    Parts (``*_cpu_s``, and each one's ``share`` of ``total_cpu_s``): ``physics``
    (``mj_step1``, ``mj_step2``, ``mj_step``), the controller's ``tick`` without its
    re-plans, the MPC's ``mpc_feet``, ``mpc_reference``, ``mpc_problem``, ``mpc_qp``
    (the active-set solver) and ``mpc_other`` (the rest of a re-plan: the initial state,
    the warm start's bookkeeping), ``adapter`` (the rest of :meth:`A1Plant.step`: CoM
    states, fall checks, the loop) and ``harness`` (all outside the plants' steps: the
    agent, the environments, resets, metrics). The wrappers add about a microsecond a
    call to the part they time.
    """
    from benchmark.env.batched_env import PlantEnvBatch
    from benchmark.env.plant_env import PlantEnv
    from benchmark.perf.evaluation import evaluation_plan, snow_condition, snow_lmi
    from benchmark.plants.a1 import stance_mpc
    from benchmark.plants.a1.controller import LocomotionController
    from benchmark.run.evaluation import evaluate

    plant, variations, design = snow_condition()
    single = PlantEnv(plant, variations, episode_steps=steps)
    try:
        lmi = snow_lmi(single, design)
    finally:
        single.close()
    batch = PlantEnvBatch(plant, variations, robots, episode_steps=steps, one_run=True)
    timed = {
        "mj_step1": (mujoco, "mj_step1"),
        "mj_step2": (mujoco, "mj_step2"),
        "mj_step": (mujoco, "mj_step"),
        "compute_torques": (LocomotionController, "compute_torques"),
        "replan": (LocomotionController, "replan"),
        "mpc_feet": (LocomotionController, "mpc_feet"),
        "mpc_reference": (LocomotionController, "mpc_reference"),
        "mpc_problem": (stance_mpc.StanceMPC, "problem"),
        "mpc_qp": (stance_mpc, "solve_active_set"),
        "plant_step": (A1Plant, "step"),
    }
    originals = [(owner, name, getattr(owner, name)) for owner, name in timed.values()]
    clocks = {key: [0.0, 0.0, 0] for key in timed}
    try:
        for key, (owner, name) in timed.items():
            _timed(owner, name, clocks[key])
        start_cpu = time.process_time()
        plan = evaluation_plan(robots // 2, ("omega", "reset"), None, steps)
        rows, _, _ = evaluate(batch, partial(lmi.act_batch, explore=False), design, plan, 0, 0)
        total = time.process_time() - start_cpu
    finally:
        for owner, name, original in originals:
            setattr(owner, name, original)
        batch.close()
    cpu = {key: clock[1] for key, clock in clocks.items()}
    physics = cpu["mj_step1"] + cpu["mj_step2"] + cpu["mj_step"]
    mpc_parts = ("mpc_feet", "mpc_reference", "mpc_problem", "mpc_qp")
    parts = {
        "physics": physics,
        "tick": cpu["compute_torques"] - cpu["replan"],
        **{key: cpu[key] for key in mpc_parts},
        "mpc_other": cpu["replan"] - sum(cpu[key] for key in mpc_parts),
        "adapter": cpu["plant_step"] - cpu["compute_torques"] - physics,
        "harness": total - cpu["plant_step"],
    }
    result: dict = {
        "robots": robots,
        "robot_steps": sum(row["length"] for row in rows),
        "controller_ticks": clocks["compute_torques"][2],
        "mpc_solves": clocks["replan"][2],
        "total_cpu_s": total,
    }
    for key, value in parts.items():
        result[f"{key}_cpu_s"] = value
        result[f"{key}_share"] = value / total
    result["mpc_qp_us_per_solve"] = 1e6 * cpu["mpc_qp"] / max(clocks["mpc_qp"][2], 1)
    result["tick_us_per_robot_tick"] = 1e6 * parts["tick"] / max(clocks["compute_torques"][2], 1)
    return result


def a1_map_evaluation(
    cells: int = 36, episodes: int = 3, steps: int = 500, rounds: int = 1
) -> dict:
    """The first ``cells`` cells of ``wet_road``'s test grid (friction × command), each
    evaluated with ``lmi`` over ``episodes`` reset-range starts of ``steps`` steps, as a
    cell evaluates them (condition ``c``'s episode seeds): batched across the cells, as
    the harness evaluates a grid (:func:`~benchmark.run.evaluation.evaluate_conditions`
    on one :class:`~benchmark.env.batched_env.PlantEnvBatch` of ``cells × episodes``
    robots, each cell's variations in its slots), against one robot at a time
    (:func:`~benchmark.run.evaluation_oracle.evaluate_one_by_one` on a
    :class:`~benchmark.env.plant_env.PlantEnv` per cell). Target: ≥ 2× faster batched
    at 36 cells × 3 episodes × 10 s. The two ways alternate over ``rounds`` rounds
    (one by one first in odd rounds, batched first in even ones; the machine may be
    shared), the shortest of each counted. ``same_rows``: whether both give every row's
    figures."""
    from benchmark.perf.evaluation import evaluation_plan, snow_lmi
    from benchmark.run.scenario import load_scenario, scenario_design

    scenario = load_scenario("wet_road", "smoke")
    design = scenario_design(scenario)
    grid = sorted(scenario.file.grid_cells)[:cells]
    plan = evaluation_plan(episodes, ("reset",), None, steps)
    first = _map_env(scenario, grid[0], steps)
    try:
        lmi = snow_lmi(first, design)
    finally:
        first.close()
    ways = {"one_by_one": _map_one_by_one, "batched": _map_batched}
    walls = {way: math.inf for way in ways}
    rows: dict[str, list] = {}
    for round_ in range(rounds):
        for way in ways if round_ % 2 == 0 else reversed(ways):
            start = time.perf_counter()
            rows[way] = ways[way](scenario, design, plan, grid, lmi)
            walls[way] = min(walls[way], time.perf_counter() - start)
    return {
        "cells": len(grid),
        "episodes_per_cell": episodes,
        "episode_steps": steps,
        "rounds": rounds,
        "robot_steps": sum(r["length"] for r in rows["batched"]),
        "one_by_one_wall_s": walls["one_by_one"],
        "batched_wall_s": walls["batched"],
        "ratio_batched_map_to_one_by_one": walls["one_by_one"] / walls["batched"],
        "same_rows": pd.DataFrame(rows["one_by_one"]).equals(pd.DataFrame(rows["batched"])),
    }


def _map_env(scenario: Scenario, condition: int, steps: int) -> PlantEnv:
    """A :class:`~benchmark.env.plant_env.PlantEnv` of the map's cell ``condition``."""
    from benchmark.env.plant_env import PlantEnv

    variations = scenario.test_variations[condition].copies()
    return PlantEnv(scenario.plant, variations, episode_steps=steps)


def _map_one_by_one(
    scenario: Scenario, design: SafetyDesign, plan: EvaluationPlan, grid: list[int], lmi: Agent
) -> list[dict]:
    """The map's rows, each cell's episodes one after another on an environment."""
    from benchmark.run.evaluation_oracle import evaluate_one_by_one

    rows = []
    for condition in grid:
        env = _map_env(scenario, condition, plan.episode_steps)
        try:
            act = partial(lmi.act, explore=False)
            rows.extend(evaluate_one_by_one(env, act, design, plan, 0, condition)[0])
        finally:
            env.close()
    return rows


def _map_batched(
    scenario: Scenario, design: SafetyDesign, plan: EvaluationPlan, grid: list[int], lmi: Agent
) -> list[dict]:
    """The map's rows, every cell's episodes on one batch (a robot per episode)."""
    from benchmark.run.evaluation import conditions_batch, evaluate_conditions

    batch = conditions_batch(scenario, grid, plan.episodes, plan.episode_steps)
    try:
        act = partial(lmi.act_batch, explore=False)
        results, _ = evaluate_conditions(batch, act, design, plan, 0, grid)
    finally:
        batch.close()
    return [row for found, _ in results for row in found]


def _walking_robots(size: int, seed: int) -> list[A1Plant]:
    """``size`` A1 robots reset from the plant's noisy standing pose, each on its own
    friction and command of the safe-region map's ranges (0.3 to 0.6; -1.0 to 1.0 m/s,
    where the MPC alone walks)."""
    rng = np.random.default_rng(seed)
    robots = []
    for i in range(size):
        robot = A1Plant(a1_spec(), rng=np.random.default_rng([seed, i]))
        robot.set_parameters(
            {"friction": rng.uniform(0.3, 0.6), "velocity_command": rng.uniform(-1.0, 1.0)}
        )
        robot.reset()
        robots.append(robot)
    return robots


def a1_tick_break_even(
    sizes: tuple[int, ...] = (4, 8, 13, 16, 32, 64, 108, 360), steps: int = 25, seed: int = 0
) -> dict:
    """Time per robot and agent step (us) of ``size`` walking robots (zero residual)
    stepped one by one and by :class:`~benchmark.plants.a1.plant_batch.A1PlantBatch`'s
    vectorised tick (above :data:`~benchmark.plants.a1.plant_batch.TICK_BATCH_LARGEST`
    robots in chunks, as the harness steps them; 360 is ``wet_road``'s map), for each of
    ``sizes``: the break-even is the smallest size whose ratio (one by one over batched)
    exceeds 1. The two ways alternate in rounds on copies of the same robots (the
    machine may be shared), the best of 2 rounds each."""
    from benchmark.plants.a1.plant_batch import A1PlantBatch

    result: dict = {}
    for size in sizes:
        best = {"one_by_one": math.inf, "batched": math.inf}
        for _ in range(2):
            for way in best:
                robots = _walking_robots(size, seed)
                batch = A1PlantBatch(robots, break_even=1 if way == "batched" else size + 1)
                actions = np.zeros((size, 6))
                start = time.perf_counter()
                for _ in range(steps):
                    batch.step(None, actions)
                best[way] = min(best[way], time.perf_counter() - start)
        for way, seconds in best.items():
            result[f"{way}_us_per_robot_step_{size}"] = 1e6 * seconds / (size * steps)
        result[f"ratio_{size}"] = best["one_by_one"] / best["batched"]
    return result
