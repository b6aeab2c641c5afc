"""The vectorised controller tick of many A1 robots (:mod:`benchmark.plants.a1.tick_batch`,
stepped by :class:`~benchmark.plants.a1.plant_batch.A1PlantBatch`) against the per-robot
path: every state, torque, failure and controller variable equal, bit for bit, at and
above the break-even, with robots on different frictions and commands."""

from __future__ import annotations

import math
from functools import partial
from pathlib import Path

import numpy as np
import pytest

from agents.api import AgentContext
from agents.registry import make_agent
from benchmark.env.batched_env import PlantEnvBatch
from benchmark.env.plant_env import PlantEnv
from benchmark.plants.a1 import tick_batch
from benchmark.plants.a1.adapter import A1Plant
from benchmark.plants.a1.controller import solve_3x3
from benchmark.plants.a1.kinematics import leg_inverse_kinematics
from benchmark.plants.a1.plant_batch import (
    TICK_BATCH_BREAK_EVEN,
    TICK_BATCH_LARGEST,
    A1PlantBatch,
    walking,
)
from benchmark.plants.a1.tick_batch import (
    leg_inverse_kinematics_batch,
    py_max,
    py_min,
    solve_3x3_batch,
)
from benchmark.plants.batched import open_plant_batch
from benchmark.plants.plant_file import load_plant_definition
from benchmark.run.evaluation import (
    EvaluationPlan,
    condition_groups,
    evaluate,
    evaluate_conditions,
)
from benchmark.run.scenario import load_scenario, scenario_design


def same_figures(a: dict, b: dict) -> bool:
    """Whether two evaluation rows hold the same figures (NaN equal to NaN)."""
    return a.keys() == b.keys() and all(
        a[k] == b[k] or (isinstance(a[k], float) and math.isnan(a[k]) and math.isnan(b[k]))
        for k in a
    )


SCRATCH = ("_jacobians", "_jacobian_rows")
"""The per-robot tick's own buffers of the foot Jacobians, written afresh at each of its
ticks (the vectorised tick has its own)."""


def plain_state(owner: object) -> dict:
    """The attributes of ``owner`` that hold numbers (floats, ints, bools, their lists
    and tuples, arrays), but :data:`SCRATCH`: a controller's or an MPC's state between
    ticks."""
    plain = (float, int, bool, list, tuple, np.ndarray)
    return {k: v for k, v in vars(owner).items() if isinstance(v, plain) and k not in SCRATCH}


def same_state(a: dict, b: dict) -> bool:
    """Whether two :func:`plain_state` dicts hold the same values (arrays bit for bit)."""
    return a.keys() == b.keys() and all(
        np.array_equal(a[k], b[k]) if isinstance(a[k], np.ndarray) else a[k] == b[k] for k in a
    )


def robots(frictions: np.ndarray, commands: np.ndarray, rolling: int = 0) -> list[A1Plant]:
    """One reset A1 per friction and command, each from its own noisy standing pose but
    the first ``rolling``, which start rolled by 0.2 rad at 8 rad/s (and fall)."""
    spec = load_plant_definition("a1").spec
    made = []
    for i, (friction, command) in enumerate(zip(frictions, commands, strict=True)):
        robot = A1Plant(spec, rng=np.random.default_rng(i))
        robot.set_parameters({"friction": float(friction), "velocity_command": float(command)})
        start = None
        if i < rolling:
            start = np.zeros(12)
            start[[2, 3, 9]] = 0.26, 0.2, 8.0
        robot.reset(start)
        made.append(robot)
    return made


def walk(batch, actions: np.ndarray) -> tuple[np.ndarray, dict[int, tuple[int, str]]]:
    """States ``(steps, N, 12)`` (NaN after a robot's end) and each failure's step and
    reason, stepping the robots still walking with ``actions`` ``(steps, N, 6)``."""
    steps, size, _ = actions.shape
    states = np.full((steps, size, 12), np.nan)
    failures: dict[int, tuple[int, str]] = {}
    for t in range(steps):
        rows = np.array([i for i in range(size) if i not in failures], dtype=np.int64)
        for i, reason in batch.step(rows, actions[t, rows]).items():
            failures[i] = (t, reason)
        stepped = [i for i in rows.tolist() if i not in failures]
        states[t, stepped] = batch.states[stepped]
    return states, failures


@pytest.mark.parametrize(
    ("size", "break_even", "largest"),
    [
        (TICK_BATCH_BREAK_EVEN, TICK_BATCH_BREAK_EVEN, TICK_BATCH_LARGEST),
        (TICK_BATCH_BREAK_EVEN + 3, TICK_BATCH_BREAK_EVEN, TICK_BATCH_LARGEST),
        (TICK_BATCH_BREAK_EVEN + 3, 5, 7),
    ],
)
def test_the_vectorised_tick_gives_every_robot_its_per_robot_trajectory(
    size: int, break_even: int, largest: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``size`` robots on frictions 0.25-0.8 and commands -1.5 to 1.5 m/s, 60 agent steps
    (600 ticks) of random residuals, two of them started to fall within a step: the batch
    (vectorised at this size, in chunks of at most ``largest`` robots: 16 robots as 5, 5
    and 6) and each robot stepped by itself give equal states after every step, the same
    failures at the same steps with the same reasons, the same last torques and the same
    controller and MPC variables (the warm starts' active sets)."""
    chunks = []
    original = tick_batch.TickBatch.__init__

    def recording(self, controllers, residuals) -> None:
        chunks.append(len(controllers))
        original(self, controllers, residuals)

    monkeypatch.setattr(tick_batch.TickBatch, "__init__", recording)
    rng = np.random.default_rng(7)
    frictions = rng.choice([0.25, 0.3, 0.35, 0.5, 0.8], size)
    commands = rng.choice([-1.5, -1.0, -0.5, 0.5, 1.0, 1.5], size)
    actions = rng.uniform(-4.0, 4.0, (60, size, 6))
    alone, together = robots(frictions, commands, 2), robots(frictions, commands, 2)
    one_by_one = A1PlantBatch(alone, break_even=size + 1)
    batched = A1PlantBatch(together, break_even, largest)
    states_alone, failures_alone = walk(one_by_one, actions)
    assert not chunks
    states_together, failures_together = walk(batched, actions)
    expected = [size] if size <= largest else [5, 5, 6]
    assert chunks[: len(expected)] == expected  # the first step's vectorised ticks
    assert {0, 1} <= set(failures_alone) != set(range(size))
    assert failures_together == failures_alone
    assert np.array_equal(states_together, states_alone, equal_nan=True)
    for a, b in zip(alone, together, strict=True):
        assert np.array_equal(a.data.ctrl, b.data.ctrl)
        assert np.array_equal(a.data.qpos, b.data.qpos)
        assert same_state(plain_state(a.controller), plain_state(b.controller))
        assert same_state(plain_state(a.controller.mpc), plain_state(b.controller.mpc))


def test_below_the_break_even_each_robot_steps_by_itself(monkeypatch: pytest.MonkeyPatch) -> None:
    """The harness's batch of fewer robots than the break-even never runs the
    vectorised tick."""
    ticks = []
    monkeypatch.setattr(tick_batch.TickBatch, "tick", lambda self: ticks.append(1))
    batch = open_plant_batch(load_plant_definition("a1").spec, TICK_BATCH_BREAK_EVEN - 1)
    try:
        assert isinstance(batch, A1PlantBatch)
        for robot in batch.plants:
            robot.reset()
        batch.step(None, np.zeros((batch.size, 6)))
    finally:
        batch.close()
    assert not ticks


def test_python_min_and_max_are_mirrored_on_ties_nan_and_signed_zeros() -> None:
    pairs = [(-0.0, 0.0), (0.0, -0.0), (1.0, math.nan), (math.nan, 1.0), (2.0, 2.0), (1.0, 3.0)]
    for a, b in pairs:
        for mirrored, python in ((py_max, max), (py_min, min)):
            found, expected = float(mirrored(np.array([a]), np.array([b]))[0]), python(a, b)
            assert math.copysign(1.0, found) == math.copysign(1.0, expected)
            assert found == expected or (math.isnan(found) and math.isnan(expected))


def test_batched_leg_kinematics_and_3x3_solves_equal_the_scalar_ones() -> None:
    """Random foot targets (also unreachable ones) and Jacobians (also a singular one)."""
    rng = np.random.default_rng(3)
    points = rng.uniform([-0.4, -0.3, -0.45], [0.4, 0.3, 0.05], (500, 3))
    batched = leg_inverse_kinematics_batch(*points.T, -0.08505, 0.2, 0.2)
    scalar = np.array([leg_inverse_kinematics(*p, -0.08505, 0.2, 0.2) for p in points])
    assert np.array_equal(np.stack(batched, axis=1), scalar)
    matrices = rng.normal(size=(200, 3, 3))
    matrices[0] = [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 0.0]]
    rhs = rng.normal(size=(200, 3))
    solved = np.stack(solve_3x3_batch(matrices, tuple(rhs.T)), axis=1)
    expected = np.array(
        [solve_3x3(m.tolist(), tuple(b)) for m, b in zip(matrices, rhs, strict=True)]
    )
    assert np.array_equal(solved, expected)
    assert not solved[0].any()


def test_the_fall_check_of_many_states_is_the_plants() -> None:
    """:func:`walking` says of each state what :meth:`A1Plant.check_failure` says."""
    robot = A1Plant(load_plant_definition("a1").spec)
    states = np.tile([0.0, 0.0, 0.25, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0], (6, 1))
    states[1, 2] = 0.11
    states[2, 3] = math.radians(31.0)
    states[3, 4] = -math.radians(31.0)
    states[4, 7] = math.nan
    states[5, 9] = math.inf
    expected = []
    for state in states:
        try:
            robot.check_failure(state.tolist())
            expected.append(True)
        except Exception:
            expected.append(False)
    assert walking(states).tolist() == expected == [True, False, False, False, False, False]


def test_a_maps_cells_on_one_batch_give_the_rows_of_each_cell_alone() -> None:
    """Six cells of ``wet_road``'s map (frictions 0.25-0.3, commands -1.5 to 1.5 m/s),
    three reset-range starts of 60 steps each: one batch of their 18 robots (vectorised)
    gives every cell's rows, figure for figure, that the cell's own batch of three
    (robot by robot) gives."""
    scenario = load_scenario("wet_road", "smoke")
    design = scenario_design(scenario)
    cells = sorted(scenario.file.grid_cells)[:6]
    plan = EvaluationPlan((), ("reset",), 3, 60, None, trajectories=1)
    first = PlantEnv(scenario.plant, scenario.test_variations[cells[0]].copies())
    try:
        first.reset(seed=0)
        lmi = make_agent("lmi", AgentContext.for_env(first, design, np.random.default_rng(0)))
    finally:
        first.close()
    act = partial(lmi.act_batch, explore=False)
    alone = []
    for cell in cells:
        batch = PlantEnvBatch(
            scenario.plant, scenario.test_variations[cell].copies(), 3, episode_steps=60
        )
        try:
            alone.append(evaluate(batch, act, design, plan, 0, cell)[:2])
        finally:
            batch.close()
    per_slot = [scenario.test_variations[c].copies() for c in cells for _ in range(3)]
    batch = PlantEnvBatch(
        scenario.plant, size=18, episode_steps=60, one_run=True, slot_variations=per_slot
    )
    try:
        together, _ = evaluate_conditions(batch, act, design, plan, 0, cells)
    finally:
        batch.close()
    assert len(together) == len(alone) == 6
    for (rows, kept), (rows_alone, kept_alone) in zip(together, alone, strict=True):
        assert len(rows) == 3
        assert all(same_figures(a, b) for a, b in zip(rows, rows_alone, strict=True))
        assert np.array_equal(kept[0]["errors"], kept_alone[0]["errors"])
    assert len({row["length"] for rows, _ in together for row in rows}) > 1  # some fell


def test_the_map_cells_of_a_plant_with_its_own_batch_are_evaluated_together() -> None:
    """``wet_road``: its 36 cells in one group (36 × 10 episodes fit a batch of 512),
    its two written conditions alone; the cart-pole's grid (an FMU): every cell alone."""
    scenario = load_scenario("wet_road")
    plan = EvaluationPlan.from_scenario(scenario)
    groups = condition_groups(scenario, plan)
    cells = tuple(sorted(scenario.file.grid_cells))
    assert len(cells) == 36 and plan.episodes_per_condition == 10
    assert sorted(groups) == sorted([(0,), (1,), cells])
    tiny = load_scenario(Path(__file__).parent / "data" / "tiny_cartpole.yaml")
    assert condition_groups(tiny, EvaluationPlan.from_scenario(tiny)) == [
        (c,) for c in range(len(tiny.file.test_conditions))
    ]
