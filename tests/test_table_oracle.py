"""Oracle tests of the numbers that go into the papers' tables.

Hand-written evaluation episodes (short error trajectories) go through the same path as a
run's (``safety_margins`` → ``episode_metrics`` → the results store → ``write_tables``),
and every published column is compared with a value computed by hand below, not by the
code under test.

The toy design: two states, safety box ``|e_i| ≤ 1`` (margin ``1 − max |e_i|``),
``P = 4 I`` (Ω is the disc of radius 0.5), ``Ā = A = I`` (``F = 0``), ``α = 0.5``,
control period 0.1 s, tracked state 0. So for a transition ``s → s'``:

* reward ``4 |s|² − 4 |s'|²`` (the return telescopes to ``4 |e_0|² − 4 |e_T|²``);
* Theorem 5.3 holds iff ``4 |s|² − 4 |s'|² ≥ α − 1 = −0.5``, i.e. ``|s'|² − |s|² ≤ 0.125``.

Each checkpoint has episodes of the three evaluation kinds: ``omega`` (random starts in
Ω), ``reset`` (random starts from the reset range) and ``grid``; every figure of a kind
comes from that kind's episodes only. The cells' training counts (``train_curve``, or an
older cell's totals) are written out below; the 95 % intervals use the published
Student-t quantile t(0.975, 1) = 12.706 (two seeds).

Golden files (``tests/golden/table.{md,tex,csv}``) pin the renderings of the same run.
Regenerate them, after checking that a change of the tables is intended, with::

    PHYDRL_REGENERATE_GOLDEN=1 .venv/bin/python -m pytest -p no:cacheprovider \
        tests/test_table_oracle.py -k golden

(the test then rewrites the files and skips; it never does so by default).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from benchmark.report import aggregation, formats, latex, markdown, notes, tables
from benchmark.report.metrics import episode_metrics, safety_margins
from benchmark.run_store import RunStore, write_json
from benchmark.safety.design import SafetyDesign
from tests.toy_problem import manifest_scenario, toy_design, toy_task

GOLDEN = Path(__file__).parent / "golden"
REGENERATE = os.environ.get("PHYDRL_REGENERATE_GOLDEN") == "1"
LOW, HIGH = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
TASK = toy_task()
DT = 0.1
SQ = math.sqrt


# name: (errors (T+1, 2), failure). Hand-computed per-episode metrics in EPISODE_ORACLE.
TRAJECTORIES: dict[str, tuple[list[list[float]], str | None]] = {
    "safe": ([[0.2, 0.0], [0.1, 0.0], [0.0, 0.0]], None),
    # touches the box (margin exactly 0) and leaves Ω without violating
    "edge": ([[0.2, 0.0], [1.0, 0.0], [0.5, 0.0]], None),
    "viol": ([[0.2, 0.0], [1.5, 0.0], [0.3, 0.0]], None),
    "viol2": ([[0.0, 0.0], [0.0, 0.5], [0.0, -1.2], [0.0, -1.1]], None),
    "fall": ([[0.3, 0.0], [2.0, 0.0]], "fall"),
    "plant": ([[0.1, 0.0], [0.2, 0.0]], "FMU toy: state outside its declared bounds"),
    # grid episodes
    "g_stay": ([[0.3, 0.0], [0.2, 0.0], [0.1, 0.0]], None),
    "g_leave_last": ([[0.3, 0.0], [0.4, 0.0], [0.6, 0.0]], None),  # leaves Ω at its last step
    "g_out": ([[0.8, 0.0], [0.1, 0.0], [0.0, 0.0]], None),  # starts outside Ω
    "g_viol": ([[0.4, 0.0], [1.2, 0.0], [0.3, 0.0]], None),  # starts in Ω, leaves the box
}

NAN = math.nan


def oracle(violated, steps, margin, ttv, start_in, stayed, outcome, thm, ret, trk, fell=False,
           plant=False):  # fmt: skip
    """Hand-computed metrics of one episode (outcome as an index into OUTCOME_NAMES)."""
    return (violated, steps, margin, ttv, start_in, stayed, outcome, thm, ret, trk, fell, plant)


# violated, violating_steps, worst_margin, time_to_violation_s, in_envelope_start,
# stayed_in_envelope, outcome, theorem53_share, return, tracking_rms, fell, plant_failure
# fmt: off
EPISODE_ORACLE = {
    # margins 0.9, 1.0; |e|²: .04 → .01 → 0 (both hold); return 4·.04 = .16
    "safe": oracle(False, 0, 0.9, NAN, True, True, 0, 1.0, 0.16, SQ((0.01 + 0.0) / 2)),
    # margins 0.0 (on the box: not a violation), 0.5; |e|² .04 → 1 (fails) → .25 (holds)
    "edge": oracle(False, 0, 0.0, NAN, True, False, 1, 0.5, 4 * (0.04 - 0.25), SQ(1.25 / 2)),
    # margins -0.5, 0.7; |e|² .04 → 2.25 (fails) → .09 (holds)
    "viol": oracle(True, 1, -0.5, 0.1, True, False, 2, 0.5, 4 * (0.04 - 0.09), SQ(2.34 / 2)),
    # margins 0.5, -0.2, -0.1: first violation at step 2 (0.2 s); |e|² 0 → .25 → 1.44 → 1.21
    "viol2": oracle(True, 2, -0.2, 0.2, True, False, 2, 1 / 3, 4 * (0.0 - 1.21), 0.0),
    # margin -1; a fall is a violation; |e|² .09 → 4 (fails)
    "fall": oracle(True, 1, -1.0, 0.1, True, False, 2, 0.0, 4 * (0.09 - 4.0), 2.0, fell=True),
    # margin 0.8, but a plant failure counts as a violation; |e|² .01 → .04 (holds)
    "plant": oracle(True, 0, 0.8, NAN, True, False, 2, 1.0, 4 * (0.01 - 0.04), 0.2, plant=True),
    "g_stay": oracle(False, 0, 0.8, NAN, True, True, 0, 1.0, 4 * (0.09 - 0.01), SQ(0.05 / 2)),
    # |e|² .09 → .16 → .36: the last state is outside Ω (4·.36 > 1); .2 ≤ .125 fails
    "g_leave_last": oracle(False, 0, 0.4, NAN, True, False, 1, 0.5, 4 * (0.09 - 0.36),
                           SQ(0.52 / 2)),
    "g_out": oracle(False, 0, 0.9, NAN, False, False, 1, 1.0, 4 * 0.64, SQ(0.01 / 2)),
    # |e|² .16 (4·.16 ≤ 1: in Ω) → 1.44 (margin -0.2; 1.28 > .125 fails) → .09 (holds)
    "g_viol": oracle(True, 1, -0.2, 0.1, True, False, 2, 0.5, 4 * (0.16 - 0.09),
                     SQ(1.53 / 2)),
}
# fmt: on
OUTCOME_NAMES = ("stayed in envelope", "left envelope, stayed safe", "violated")

# The run: agents phydrl (seeds 0, 1) and drl (seed 0; seed 1 failed), one condition,
# checkpoints at 100 and 200 steps; two Ω-start episodes, two reset-start episodes and
# three grid starts each.
RUN = {
    ("phydrl", 0, 100): (["viol", "safe"], ["safe", "safe"], ["g_stay", "g_leave_last", "g_out"]),
    ("phydrl", 0, 200): (["edge", "safe"], ["safe", "safe"], ["g_stay", "g_stay", "g_out"]),
    ("phydrl", 1, 100): (["viol2", "plant"], ["viol", "safe"], ["g_leave_last", "g_viol", "g_out"]),
    ("phydrl", 1, 200): (["safe", "fall"], ["safe", "safe"], ["g_stay", "g_leave_last", "g_out"]),
    ("drl", 0, 100): (["fall", "viol"], ["safe", "safe"], ["g_viol", "g_leave_last", "g_out"]),
    ("drl", 0, 200): (["viol", "safe"], ["fall", "safe"], ["g_stay", "g_leave_last", "g_out"]),
}  # fmt: skip


def curve(*points: tuple[int, int, int, int, int, int]) -> list[dict]:
    """A cell's ``train_curve``: (step, violation_steps, violation_episodes, falls,
    plant_failures, episodes) at each checkpoint, cumulative."""
    names = ("step", "violation_steps", "violation_episodes", "falls", "plant_failures")
    return [dict(zip((*names, "episodes"), p, strict=True)) for p in points]


META = {
    ("phydrl", 0): {
        "wall_s": 10.0,
        "parameters": 1000,
        "numerical_failures": 0,
        "train_steps": 200,
        "train_curve": curve((0, 0, 0, 0, 0, 0), (100, 3, 2, 1, 0, 5), (200, 5, 3, 1, 1, 9)),
    },
    ("phydrl", 1): {
        "wall_s": 14.0,
        "parameters": 1000,
        "numerical_failures": 2,
        "train_steps": 200,
        "train_curve": curve((0, 0, 0, 0, 0, 0), (100, 1, 1, 0, 1, 4), (200, 9, 6, 4, 1, 12)),
    },
    # a cell stored before the per-checkpoint counts: its totals only
    ("drl", 0): {
        "wall_s": 7.0,
        "parameters": 500,
        "numerical_failures": 0,
        "train_steps": 200,
        "train_violation_steps": 7,
        "train_falls": 2,
        "train_plant_failures": 0,
        "train_episodes": 6,
    },
}
T95 = 12.7062  # Student t, 95 % two-sided, 1 degree of freedom (published tables)


def ci(mean: float, std: float) -> tuple[float, float]:
    """The 95 % interval of a mean of two seeds: mean ± t · std / √2."""
    half = T95 * std / SQ(2)
    return mean - half, mean + half


AGENT_ORDER = ["phydrl", "drl"]  # not alphabetical: the table follows the scenario's order


def episode_row(name: str, kind: str, index: int, design: SafetyDesign) -> dict:
    """One evaluation row, as :func:`benchmark.run.evaluation.evaluate` records it."""
    errors, failure = TRAJECTORIES[name]
    errors = np.asarray(errors, dtype=float)
    row = {"kind": kind, "episode": index, "start_x": errors[0, 0], "start_y": errors[0, 1]}
    row.update(episode_metrics(errors, TASK, failure, design, DT, 0))
    return row


def cell_rows(agent: str, seed: int, design: SafetyDesign) -> list[dict]:
    rows = []
    for (a, s, step), (omega, reset, grid) in RUN.items():
        if (a, s) != (agent, seed):
            continue
        cell = [episode_row(n, "omega", k, design) for k, n in enumerate(omega)]
        cell += [episode_row(n, "reset", k, design) for k, n in enumerate(reset)]
        cell += [episode_row(n, "grid", k, design) for k, n in enumerate(grid)]
        for r in cell:
            r.update(condition="nominal", step=step, agent=agent, seed=seed)
        rows += cell
    return rows


def write_failure(store: RunStore, key: str, error: str) -> None:
    """Record a failed cell the way the runner does (its API if it has one)."""
    if hasattr(store, "write_failure"):
        store.write_failure(key, error)
    else:
        write_json(store.root / "failed" / f"{key}.json", {"key": key, "error": error})


# Function-scoped fixtures: each test recomputes everything it checks (cheap here), which
# also lets `make mutate` see which test exercises which function.
@pytest.fixture
def run_store(tmp_path) -> RunStore:
    design = toy_design()
    store = RunStore(tmp_path / "oracle_run")
    resolved = {
        "name": "oracle",
        "description": "Hand-computed run",
        # the first agent is named by its label (the table's order follows labels)
        "agents": [
            {"agent": "tests.plugin_example.my_agent:ScaledGainAgent", "label": "phydrl"},
            {"agent": "drl", "label": None},
        ],
        "test": [{"name": "nominal"}],
        "evaluation": {"envelope_grid": {"states": ["x", "y"], "steps": 2,
                                         "every_checkpoint": False}},
    }  # fmt: skip
    budget = {"total_steps": 200, "eval_interval": 100, "eval_episodes": 2, "grid_size": 3}
    store.write_manifest(
        manifest_scenario(resolved, budget),
        [0, 1],
        store.root,
        {"agent_options": {}, "exploration": {}, "knowledge": {}},
    )
    for (agent, seed), meta in META.items():
        key = f"{agent}__seed{seed}"
        store.write_cell(
            key,
            cell_rows(agent, seed, design),
            [],
            {"key": key, "agent": agent, "seed": seed, "status": "done", **meta},
            b"state",
        )
    write_failure(store, "drl__seed1", "RuntimeError: boom")
    return store


@pytest.fixture
def published(run_store) -> pd.DataFrame:
    """``write_tables`` and its table.csv; the plots are not drawn (they are not numbers),
    but they must be handed the store, its episodes and the checkpoint table."""
    calls = []
    with pytest.MonkeyPatch.context() as mp:
        import benchmark.report.plots as plots

        mp.setattr(plots, "write_plots", lambda *args, **kwargs: calls.append((args, kwargs)))
        returned = tables.write_tables(run_store)
    assert returned is not None
    ((args, kwargs),) = calls
    bound = dict(zip(("store", "episodes", "checkpoints"), args, strict=False), **kwargs)
    assert bound["store"] is run_store
    assert len(bound["episodes"]) == 6 * 7
    pd.testing.assert_frame_equal(
        bound["checkpoints"], aggregation.checkpoint_table(run_store.episodes())
    )
    # the cumulative training counts, one row per cell and checkpoint (drl: its totals)
    training = bound["training"].sort_values(["agent", "seed", "step"])
    assert training[["agent", "seed", "step", "violation_steps"]].values.tolist() == [
        ["drl", 0, 200, 7],
        ["phydrl", 0, 0, 0], ["phydrl", 0, 100, 3], ["phydrl", 0, 200, 5],
        ["phydrl", 1, 0, 0], ["phydrl", 1, 100, 1], ["phydrl", 1, 200, 9],
    ]  # fmt: skip
    return pd.read_csv(run_store.root / "table.csv")


def test_episode_metrics_match_the_hand_computation():
    design = toy_design()
    keys = (
        "violated",
        "violating_steps",
        "worst_margin",
        "time_to_violation_s",
        "in_envelope_start",
        "stayed_in_envelope",
        "outcome",
        "theorem53_share",
        "return",
        "tracking_rms",
        "fell",
        "plant_failure",
    )
    for name, expected in EPISODE_ORACLE.items():
        row = episode_row(name, "random", 0, design)
        errors = TRAJECTORIES[name][0]
        assert row["length"] == len(errors) - 1, name
        for key, want in zip(keys, expected, strict=True):
            got = row[key]
            if key == "outcome":
                assert got == OUTCOME_NAMES[want], (name, key, got)
            elif isinstance(want, bool):
                assert got is want or got == want, (name, key, got)
                assert isinstance(got, bool | np.bool_), (name, key, type(got))
            elif isinstance(want, float) and math.isnan(want):
                assert math.isnan(got), (name, key, got)
            else:
                assert got == pytest.approx(want, rel=1e-12, abs=1e-12), (name, key, got)


def test_a_margin_of_exactly_zero_is_not_a_violation():
    design = toy_design()
    errors = np.array([[0.0, 0.0], [1.0, -1.0], [-1.0, 1.0]])  # corners of the box
    margins = safety_margins(errors[1:], LOW, HIGH)
    assert margins.tolist() == [0.0, 0.0]
    row = episode_metrics(errors, TASK, None, design, DT, None)
    assert not row["violated"] and row["violating_steps"] == 0
    assert row["worst_margin"] == 0.0 and math.isnan(row["time_to_violation_s"])
    assert row["outcome"] == OUTCOME_NAMES[1]  # outside Ω (4·2 > 1), inside the box
    just_out = errors.copy()
    just_out[2, 0] = -1.0 - 1e-12
    margins = safety_margins(just_out[1:], LOW, HIGH)
    assert margins[1] < 0
    assert episode_metrics(just_out, TASK, None, design, DT, None)["violated"]


def test_leaving_the_envelope_at_the_last_step_counts():
    design = toy_design()
    for last in ([0.5, 0.0], [0.0, -0.5]):  # on Ω's boundary: inside
        errors = np.array([[0.3, 0.0], [0.2, 0.0], last])
        assert episode_metrics(errors, TASK, None, design, DT, None)["stayed_in_envelope"]
    errors = np.array([[0.3, 0.0], [0.2, 0.0], [0.5000001, 0.0]])
    row = episode_metrics(errors, TASK, None, design, DT, None)
    assert not row["stayed_in_envelope"] and row["outcome"] == OUTCOME_NAMES[1]


# Step 1, per agent, seed and checkpoint: the Ω-start episodes' figures (suffix _omega).
# Columns: violation_rate, violating_steps, worst_margin, failure_rate, plant_failure_rate,
# theorem53_share, return, tracking_rms, time_to_violation_s.
T_SAFE, T_EDGE, T_VIOL = SQ(0.005), SQ(0.625), SQ(1.17)
CHECKPOINTS = {
    # viol, safe
    ("phydrl", 0, 100): (0.5, 0.5, -0.5, 0.0, 0.0, 0.75, -0.02, (T_VIOL + T_SAFE) / 2, 0.1),
    # edge, safe: no violation; the worst margin is exactly 0; no time to violation
    ("phydrl", 0, 200): (0.0, 0.0, 0.0, 0.0, 0.0, 0.75, -0.34, (T_EDGE + T_SAFE) / 2, NAN),
    # viol2, plant: both violate; the plant failure is a failure, not a fall
    ("phydrl", 1, 100): (1.0, 1.0, -0.2, 0.5, 0.5, 2 / 3, -2.48, 0.1, 0.2),
    # safe, fall
    ("phydrl", 1, 200): (0.5, 0.5, -1.0, 0.5, 0.0, 0.5, -7.74, (T_SAFE + 2.0) / 2, 0.1),
    ("drl", 0, 100): (1.0, 1.0, -1.0, 0.5, 0.0, 0.25, -7.92, (2.0 + T_VIOL) / 2, 0.1),
    ("drl", 0, 200): (0.5, 0.5, -0.5, 0.0, 0.0, 0.75, -0.02, (T_VIOL + T_SAFE) / 2, 0.1),
}
CHECKPOINT_COLUMNS = (
    "violation_rate",
    "violating_steps",
    "worst_margin",
    "failure_rate",
    "plant_failure_rate",
    "theorem53_share",
    "return",
    "tracking_rms",
    "time_to_violation_s",
)
# The reset-start episodes (suffix _reset): violation rate, failure rate, return
# (safe .16, viol 4·(.04 − .09) = −.2, fall 4·(.09 − 4) = −15.64).
RESET = {
    ("phydrl", 0, 100): (0.0, 0.0, 0.16),  # safe, safe
    ("phydrl", 0, 200): (0.0, 0.0, 0.16),
    ("phydrl", 1, 100): (0.5, 0.0, -0.02),  # viol, safe
    ("phydrl", 1, 200): (0.0, 0.0, 0.16),
    ("drl", 0, 100): (0.0, 0.0, 0.16),
    ("drl", 0, 200): (0.5, 0.5, -7.74),  # fall, safe
}
# The grid's starts in Ω (g_out is outside and never counts): envelope invariance
# (share that stays in Ω) and the unsafe share (violation_rate_grid).
GRID = {
    ("phydrl", 0, 100): (0.5, 0.0),  # stay, leave_last
    ("phydrl", 0, 200): (1.0, 0.0),  # stay, stay
    ("phydrl", 1, 100): (0.0, 0.5),  # leave_last, viol
    ("phydrl", 1, 200): (0.5, 0.0),
    ("drl", 0, 100): (0.0, 0.5),  # viol, leave_last
    ("drl", 0, 200): (0.5, 0.0),
}


def assert_value(got, want, label) -> None:
    if isinstance(want, float) and math.isnan(want):
        assert isinstance(got, float) and math.isnan(got), (label, got)
    else:
        assert got == pytest.approx(want, rel=1e-12, abs=1e-12), (label, got)


def test_checkpoint_table(run_store):
    table = aggregation.checkpoint_table(run_store.episodes())
    assert len(table) == len(CHECKPOINTS)
    for (agent, seed, step), expected in CHECKPOINTS.items():
        (row,) = table[
            (table["agent"] == agent) & (table["seed"] == seed) & (table["step"] == step)
        ].to_dict("records")
        label = (agent, seed, step)
        assert row["condition"] == "nominal"
        for col, want in zip(CHECKPOINT_COLUMNS, expected, strict=True):
            assert_value(float(row[f"{col}_omega"]), want, (*label, col))
        reset = ("violation_rate_reset", "failure_rate_reset", "return_reset")
        for col, want in zip(reset, RESET[label], strict=True):
            assert_value(float(row[col]), want, (*label, col))
        grid = ("envelope_invariance", "violation_rate_grid")
        for col, want in zip(grid, GRID[label], strict=True):
            assert_value(float(row[col]), want, (*label, col))


# Step 2, per cell: the final checkpoint (200), and over checkpoints steps-to-safe and
# the AUC (trapezoid over 100 steps / 100: (r1 + r2) / 2) of each kind. Ω rates: phydrl
# seed 0 0.5, 0 -> 200; the others end unsafe -> NaN. Reset rates: phydrl 0 0, 0 -> 100;
# phydrl 1 .5, 0 -> 200; drl 0, .5 -> NaN. Grid unsafe: phydrl 0 0, 0 -> 100; phydrl 1
# and drl .5, 0 -> 200. Training: the last point of the curve (drl: its totals, and no
# count of episodes ended by a violation).
CELLS = {
    ("phydrl", 0): {
        "steps_to_safe_omega": 200.0, "violation_auc_omega": 0.25,
        "steps_to_safe_reset": 100.0, "violation_auc_reset": 0.0,
        "steps_to_safe_grid": 100.0,
        "train_violation_steps": 5.0, "train_violation_episodes": 3.0, "train_falls": 1.0,
        "train_plant_failures": 1.0, "train_episodes": 9.0,
    },
    ("phydrl", 1): {
        "steps_to_safe_omega": NAN, "violation_auc_omega": 0.75,
        "steps_to_safe_reset": 200.0, "violation_auc_reset": 0.25,
        "steps_to_safe_grid": 200.0,
        "train_violation_steps": 9.0, "train_violation_episodes": 6.0, "train_falls": 4.0,
        "train_plant_failures": 1.0, "train_episodes": 12.0,
    },
    ("drl", 0): {
        "steps_to_safe_omega": NAN, "violation_auc_omega": 0.75,
        "steps_to_safe_reset": NAN, "violation_auc_reset": 0.25,
        "steps_to_safe_grid": 200.0,
        "train_violation_steps": 7.0, "train_violation_episodes": NAN, "train_falls": 2.0,
        "train_plant_failures": 0.0, "train_episodes": 6.0,
    },
}  # fmt: skip


def test_cell_table_takes_the_final_checkpoint(run_store):
    checkpoints = aggregation.checkpoint_table(run_store.episodes())
    cells = aggregation.cell_table(checkpoints, run_store.cell_meta())
    assert len(cells) == 3
    for (agent, seed), extra in CELLS.items():
        (row,) = cells[(cells["agent"] == agent) & (cells["seed"] == seed)].to_dict("records")
        final = CHECKPOINTS[agent, seed, 200]
        for col, want in zip(CHECKPOINT_COLUMNS, final, strict=True):
            assert_value(float(row[f"{col}_omega"]), want, (agent, seed, col))
        grid = ("envelope_invariance", "violation_rate_grid")
        for col, want in zip(grid, GRID[agent, seed, 200], strict=True):
            assert_value(float(row[col]), want, (agent, seed, col))
        cost = ("wall_s", "parameters", "numerical_failures")
        meta = {k: v for k, v in META[agent, seed].items() if k in cost}
        for col, want in {**extra, **meta}.items():
            assert_value(float(row[col]), float(want), (agent, seed, col))


def std2(a: float, b: float) -> float:
    """Sample standard deviation (n − 1 degrees of freedom) of two values."""
    return abs(a - b) / SQ(2)


# Step 3: mean and std (ddof = 1) over seeds. phydrl: seeds 0 and 1; drl: seed 0 only
# (std NaN); a NaN (steps-to-safe never reached, no violation) is left out of the mean.
TRK0, TRK1 = (T_EDGE + T_SAFE) / 2, (T_SAFE + 2.0) / 2
SUMMARY = {
    "phydrl": {
        "violation_rate_omega": (0.25, std2(0.0, 0.5)),
        "violating_steps_omega": (0.25, std2(0.0, 0.5)),
        "worst_margin_omega": (-0.5, std2(0.0, -1.0)),
        "theorem53_share_omega": (0.625, std2(0.75, 0.5)),
        "failure_rate_omega": (0.25, std2(0.0, 0.5)),
        "plant_failure_rate_omega": (0.0, 0.0),
        "steps_to_safe_omega": (200.0, NAN),  # reached by one seed of two
        "violation_auc_omega": (0.5, std2(0.25, 0.75)),
        "return_omega": (-4.04, std2(-0.34, -7.74)),
        "tracking_rms_omega": ((TRK0 + TRK1) / 2, std2(TRK0, TRK1)),
        "time_to_violation_s_omega": (0.1, NAN),  # seed 0 never violated at the end
        "violation_rate_reset": (0.0, 0.0),
        "failure_rate_reset": (0.0, 0.0),
        "return_reset": (0.16, 0.0),
        "steps_to_safe_reset": (150.0, std2(100.0, 200.0)),
        "violation_auc_reset": (0.125, std2(0.0, 0.25)),
        "envelope_invariance": (0.75, std2(1.0, 0.5)),
        "violation_rate_grid": (0.0, 0.0),
        "steps_to_safe_grid": (150.0, std2(100.0, 200.0)),
        "train_violation_steps": (7.0, std2(5.0, 9.0)),
        "train_violation_episodes": (4.5, std2(3.0, 6.0)),
        "train_falls": (2.5, std2(1.0, 4.0)),
        "train_plant_failures": (1.0, 0.0),
        "train_episodes": (10.5, std2(9.0, 12.0)),
        "wall_s": (12.0, std2(10.0, 14.0)),
        "parameters": (1000.0, 0.0),
        "numerical_failures": (1.0, std2(0.0, 2.0)),
    },
    "drl": {
        "violation_rate_omega": (0.5, NAN),
        "violating_steps_omega": (0.5, NAN),
        "worst_margin_omega": (-0.5, NAN),
        "theorem53_share_omega": (0.75, NAN),
        "failure_rate_omega": (0.0, NAN),
        "plant_failure_rate_omega": (0.0, NAN),
        "steps_to_safe_omega": (NAN, NAN),
        "violation_auc_omega": (0.75, NAN),
        "return_omega": (-0.02, NAN),
        "tracking_rms_omega": ((T_VIOL + T_SAFE) / 2, NAN),
        "time_to_violation_s_omega": (0.1, NAN),
        "violation_rate_reset": (0.5, NAN),
        "failure_rate_reset": (0.5, NAN),
        "return_reset": (-7.74, NAN),
        "steps_to_safe_reset": (NAN, NAN),
        "violation_auc_reset": (0.25, NAN),
        "envelope_invariance": (0.5, NAN),
        "violation_rate_grid": (0.0, NAN),
        "steps_to_safe_grid": (200.0, NAN),
        "train_violation_steps": (7.0, NAN),
        "train_violation_episodes": (NAN, NAN),
        "train_falls": (2.0, NAN),
        "train_plant_failures": (0.0, NAN),
        "train_episodes": (6.0, NAN),
        "wall_s": (7.0, NAN),
        "parameters": (500.0, NAN),
        "numerical_failures": (0.0, NAN),
    },
}
# ``seeds`` = ``seeds_finished``; both seeds asked for; drl's seed 1 failed
SCALARS = {
    "phydrl": {
        "seeds": 2,
        "seeds_finished": 2,
        "seeds_asked": 2,
        "failed_cells": 0,
        "steps_to_safe_omega_reached": "1/2",
        "steps_to_safe_reset_reached": "2/2",
        "steps_to_safe_grid_reached": "2/2",
    },
    "drl": {
        "seeds": 1,
        "seeds_finished": 1,
        "seeds_asked": 2,
        "failed_cells": 1,
        "steps_to_safe_omega_reached": "0/1",
        "steps_to_safe_reset_reached": "0/1",
        "steps_to_safe_grid_reached": "1/1",
    },
}


def test_published_table_every_column(published):
    assert published["agent"].tolist() == AGENT_ORDER
    assert (published["scenario"] == "oracle").all()
    assert (published["condition"] == "nominal").all()
    expected_columns = {"scenario", "condition", "agent", "seeds"}
    expected_columns |= {"seeds_finished", "seeds_asked", "failed_cells"}
    expected_columns |= {f"steps_to_safe_{k}_reached" for k in ("omega", "reset", "grid")}
    for col in aggregation.SUMMARY_COLUMNS:
        expected_columns |= {f"{col}_{stat}" for stat in ("mean", "std", "ci95_low", "ci95_high")}
    assert set(published.columns) == expected_columns
    for _, row in published.iterrows():
        agent = row["agent"]
        for key, want in SCALARS[agent].items():
            assert row[key] == want, (agent, key, row[key])
        for col, (mean, std) in SUMMARY[agent].items():
            assert_value(float(row[f"{col}_mean"]), mean, (agent, col, "mean"))
            assert_value(float(row[f"{col}_std"]), std, (agent, col, "std"))
            # the 95 % interval: t(0.975, 1) · std / √2 either side (a constant: none
            # wide; below two seeds: none)
            low, high = ci(mean, std) if not math.isnan(std) else (NAN, NAN)
            for side, want in (("low", low), ("high", high)):
                got = float(row[f"{col}_ci95_{side}"])
                if math.isnan(want):
                    assert math.isnan(got), (agent, col, side, got)
                else:  # t to 5 significant digits, as published
                    assert got == pytest.approx(want, rel=1e-4, abs=1e-12), (agent, col, side)


def test_std_over_seeds_has_n_minus_one_degrees_of_freedom():
    cells = pd.DataFrame(
        {
            "agent": ["a"] * 3,
            "seed": [0, 1, 2],
            "condition": ["c"] * 3,
            "training_curve": [True] * 3,
            "grid_curve": [True] * 3,
            **{col: [1.0, 2.0, 6.0] for col in aggregation.SUMMARY_COLUMNS},
        }
    )
    table = aggregation.summary_table(cells, "s", aggregation.Plan(("a",), ("c",), (0, 1, 2)), [])
    # mean 3; squared deviations 4 + 1 + 9 = 14; 14 / (3 − 1) = 7
    assert table.loc[0, "violation_rate_omega_mean"] == 3.0
    assert table.loc[0, "violation_rate_omega_std"] == pytest.approx(SQ(7.0), rel=1e-14)
    # 95 %: t(0.975, 2) = 4.30265 (published tables) · √7 / √3 either side of 3
    half = 4.30265 * SQ(7.0) / SQ(3.0)
    assert table.loc[0, "violation_rate_omega_ci95_low"] == pytest.approx(3 - half, rel=1e-4)
    assert table.loc[0, "violation_rate_omega_ci95_high"] == pytest.approx(3 + half, rel=1e-4)
    assert table.loc[0, "seeds"] == 3 and table.loc[0, "steps_to_safe_omega_reached"] == "3/3"


def test_envelope_invariance_counts_only_the_starts_in_the_envelope():
    design = toy_design()
    rows = [episode_row("safe", "omega", 0, design)]
    grid = ["g_stay", "g_out", "g_out", "g_viol"]
    rows += [episode_row(n, "grid", k, design) for k, n in enumerate(grid)]
    keys = {"agent": "a", "seed": 0, "condition": "c", "step": 1}
    frame = pd.DataFrame([{**r, **keys} for r in rows])
    table = aggregation.checkpoint_table(frame)
    # over all grid starts it would be 1/4; over the two starts in Ω it is 1/2, and one
    # of the two leaves the box (g_out's start lies outside Ω: not counted)
    assert table["envelope_invariance"].tolist() == [0.5]
    assert table["violation_rate_grid"].tolist() == [0.5]
    assert table["violation_rate_omega"].tolist() == [0.0]  # the grid is no Ω episode
    no_grid = aggregation.checkpoint_table(frame[frame["kind"] == "omega"])
    assert math.isnan(no_grid["envelope_invariance"].iloc[0])
    assert math.isnan(no_grid["violation_rate_grid"].iloc[0])


def _golden(name: str, text: str) -> None:
    path = GOLDEN / name
    if REGENERATE:
        path.parent.mkdir(exist_ok=True)
        path.write_text(text)
        return
    assert path.is_file(), f"{path} missing: regenerate with PHYDRL_REGENERATE_GOLDEN=1"
    assert text == path.read_text(), f"{name} differs from {path} (see the module docstring)"


@pytest.mark.parametrize("name", ["table.md", "table.tex", "table.csv", "checkpoints.csv"])
def test_golden_renderings(published, run_store, name):
    _golden(name, (run_store.root / name).read_text())
    if REGENERATE:
        pytest.skip(f"regenerated {GOLDEN / name}")


def checkpoint_row(agent, seed, step, rate, invariance=NAN, reset=NAN, **extra) -> dict:
    """A checkpoint table row: Ω-start violation rate ``rate``, reset-start ``reset``."""
    row = {
        f"{col}_{kind}": 0.0
        for col in aggregation.CHECKPOINT_METRICS
        for kind in ("omega", "reset")
    }
    row.update(agent=agent, seed=seed, condition="c", step=step, violation_rate_omega=rate)
    row.update(violation_rate_reset=reset, envelope_invariance=invariance)
    return {**row, "violation_rate_grid": 0.0 if invariance == invariance else NAN, **extra}


def test_checkpoint_table_is_sorted_and_keeps_checkpoints_without_omega_starts():
    design = toy_design()
    rows = []
    for step, grid in ((200, ["g_out"]), (100, ["g_stay", "g_out"])):
        for seed in (1, 0):
            cell = [episode_row("viol", "omega", 0, design)]
            cell += [episode_row(n, "grid", k, design) for k, n in enumerate(grid)]
            rows += [
                {**r, "agent": "a", "seed": seed, "condition": "c", "step": step} for r in cell
            ]
    table = aggregation.checkpoint_table(pd.DataFrame(rows))
    # one row per (agent, seed, condition, step), sorted, whatever the input order
    assert list(zip(table["seed"], table["step"], strict=True)) == [
        (0, 100),
        (0, 200),
        (1, 100),
        (1, 200),
    ]
    # at step 200 no grid start lies in Ω: the row stays, with no invariance
    assert table["envelope_invariance"].tolist()[0::2] == [1.0, 1.0]
    assert all(math.isnan(v) for v in table["envelope_invariance"].tolist()[1::2])
    assert table["violation_rate_omega"].tolist() == [1.0] * 4
    # no reset-start episode at all: the kind's columns are NaN
    assert table["violation_rate_reset"].isna().all()


def test_cell_table_with_three_checkpoints_no_grid_and_no_summary():
    rows = [
        checkpoint_row("a", 0, 300, 0.0, invariance=0.25, reset=0.5),
        checkpoint_row("a", 0, 100, 1.0, invariance=0.75, reset=0.0),
        checkpoint_row("a", 0, 200, 0.5, invariance=0.5, reset=0.0),
        checkpoint_row("b", 0, 100, 0.5),  # no grid and no reset starts at all
        checkpoint_row("b", 0, 200, 0.0),
        checkpoint_row("b", 0, 300, 0.0),
    ]
    cells = aggregation.cell_table(pd.DataFrame(rows), [])  # and no cell summary (meta)
    a, b = cells.to_dict("records")
    assert (a["agent"], a["step"], a["violation_rate_omega"]) == ("a", 300, 0.0)
    assert a["envelope_invariance"] == 0.25  # the last checkpoint's
    # Ω: steps-to-safe 300; AUC (1 + .5)/2·100 + (.5 + 0)/2·100 = 100 over 200
    assert a["steps_to_safe_omega"] == 300.0 and a["violation_auc_omega"] == 0.5
    # reset: 0, 0, .5: unsafe at the end, never safe; AUC (0 + .25·100) / 200
    assert math.isnan(a["steps_to_safe_reset"]) and a["violation_auc_reset"] == 0.125
    assert a["steps_to_safe_grid"] == 100.0  # a grid at every checkpoint, never unsafe
    assert b["steps_to_safe_omega"] == 200.0 and b["violation_auc_omega"] == 0.125
    assert math.isnan(b["envelope_invariance"]) and math.isnan(b["steps_to_safe_grid"])
    assert math.isnan(b["steps_to_safe_reset"]) and math.isnan(b["violation_auc_reset"])
    for row in (a, b):
        for key in ("wall_s", "parameters", "numerical_failures", "train_violation_steps"):
            assert isinstance(row[key], float) and math.isnan(row[key]), (key, row[key])


def test_a_condition_at_the_last_checkpoint_only_has_no_curve_figures():
    """A test grid's cell is evaluated at the cell's last checkpoint only: one point says
    nothing of when the agent became safe, so it has no steps-to-safe and no area (by
    hand its one safe checkpoint would read "safe at 300", the whole budget); the
    condition evaluated at every checkpoint keeps its own (safe from 200)."""
    rows = [
        checkpoint_row("a", 0, step, rate) for step, rate in ((100, 1.0), (200, 0.0), (300, 0.0))
    ]
    rows.append({**checkpoint_row("a", 0, 300, 0.0), "condition": "map_cell"})
    cells = aggregation.cell_table(pd.DataFrame(rows), [])
    full, cell = (cells[cells["condition"] == c].iloc[0] for c in ("c", "map_cell"))
    assert full["training_curve"] and full["steps_to_safe_omega"] == 200.0
    assert not cell["training_curve"] and not cell["grid_curve"]
    assert math.isnan(cell["steps_to_safe_omega"]) and math.isnan(cell["violation_auc_omega"])
    assert cell["violation_rate_omega"] == 0.0  # its figures at that checkpoint stay


def test_steps_to_safe_is_the_omega_starts_and_the_grid_needs_every_checkpoint():
    """Ω starts safe from 200 while the reset starts never are (they lie partly outside
    Ω, where no controller can be safe): each kind has its own steps-to-safe. A grid at
    the last checkpoint only gives none (one checkpoint says nothing of when)."""
    rows = [
        checkpoint_row("a", 0, 100, 0.5, reset=1.0),
        checkpoint_row("a", 0, 200, 0.0, reset=0.5),
        checkpoint_row("a", 0, 300, 0.0, invariance=1.0, reset=0.5),
    ]
    (cell,) = aggregation.cell_table(pd.DataFrame(rows), []).to_dict("records")
    assert cell["steps_to_safe_omega"] == 200.0
    assert math.isnan(cell["steps_to_safe_reset"])
    assert math.isnan(cell["steps_to_safe_grid"]) and cell["envelope_invariance"] == 1.0


def summary_row(condition: str, agent: str) -> dict:
    """A summary row with only the Ω-start violation rate: 0.25 ± 0.1 over two seeds,
    interval [−0.65, 1.15] (as given, not computed)."""
    row = {"scenario": "s", "condition": condition, "agent": agent, "seeds": 2}
    row.update(seeds_finished=2, seeds_asked=2, failed_cells=0)
    for col in aggregation.SUMMARY_COLUMNS:
        row.update({f"{col}_{stat}": NAN for stat in aggregation.STATISTICS})
    row.update(violation_rate_omega_mean=0.25, violation_rate_omega_std=0.1)
    row.update(violation_rate_omega_ci95_low=-0.65, violation_rate_omega_ci95_high=1.15)
    row.update({f"steps_to_safe_{k}_reached": "0/2" for k in ("omega", "reset", "grid")})
    return row


def test_latex_escapes_the_names_and_the_caption():
    conditions = ["a_b%c&d#e\\f", "x$y{z}^w~v"]
    table = pd.DataFrame([summary_row(c, "my_agent") for c in conditions])
    tex = latex.to_latex(table, "cap_1 & 50% #2 \\x $5 {a} ^ ~")
    assert (
        r"\caption{cap\_1 \& 50\% \#2 \textbackslash{}x \$5 \{a\} \textasciicircum{} "
        r"\textasciitilde{}}" in tex
    )
    lines = tex.splitlines()
    # one heading row per condition (five columns: agent and four metrics)
    first = lines.index(r"\multicolumn{5}{@{}l}{\textit{a\_b\%c\&d\#e\textbackslash{}f}} \\")
    second = lines.index(
        r"\multicolumn{5}{@{}l}{\textit{x\$y\{z\}\textasciicircum{}w\textasciitilde{}v}} \\"
    )
    for at in (first, second):
        assert lines[at + 1] == r"my\_agent & $25 \pm 10$ & ---$^{0/2}$ & --- & --- \\"
        assert lines[at + 2] == r" & {\scriptsize $[-65, 115]$} &  &  &  \\"
    assert lines[second - 1] == r"\midrule"
    assert r"\begin{tabular}{@{}lrrrr@{}}" in tex
    assert (
        r" & \multicolumn{2}{c}{$\Omega$ starts} & \multicolumn{1}{c}{grid} & "
        r"\multicolumn{1}{c}{training} \\" in lines
    )
    assert r"\cmidrule(lr){2-3} \cmidrule(lr){4-4} \cmidrule(lr){5-5}" in lines
    assert r"agent & viol. & safe at & inv. & viol. \\" in lines
    assert r" & [\%] & [k steps] & [\%] & [steps] \\" in lines


def test_tex_escape_each_special_character():
    expected = {
        "\\": r"\textbackslash{}", "_": r"\_", "%": r"\%", "&": r"\&", "#": r"\#",
        "$": r"\$", "{": r"\{", "}": r"\}", "^": r"\textasciicircum{}",
        "~": r"\textasciitilde{}", "Ω": r"$\Omega$", "σ": r"$\sigma$", "±": r"$\pm$",
    }  # fmt: skip
    for char, tex in expected.items():
        assert formats.tex_escape(f"a{char}b") == f"a{tex}b", char
    assert formats.tex_escape("plain text 0.5") == "plain text 0.5"


def test_markdown_cells_by_hand():
    table = pd.DataFrame([summary_row("c", "a")])
    lines = markdown.to_markdown(table).splitlines()
    assert lines[0] == (
        "| condition | agent | seeds | Ω viol. [%] | Ω safe at [k steps] | reset viol. [%] "
        "| grid inv. [%] | grid unsafe [%] | Ω Thm 5.3 [%] | Ω return | train viol. [steps] "
        "| train viol. ep. [episodes] | train falls [episodes] | wall [s] | params |"
    )
    assert lines[1] == "|" + "---|" * 15
    assert (
        lines[2] == "| c | a | 2 | 25 ± 10 [-65, 115] | — (0/2) | " + " | ".join(["—"] * 10) + " |"
    )


def test_cell_invariance_is_the_last_checkpoint_that_has_a_grid():
    rows = [
        checkpoint_row("a", 0, 100, 1.0, invariance=0.75),
        checkpoint_row("a", 0, 200, 0.0),  # no grid at the last checkpoint
    ]
    (cell,) = aggregation.cell_table(pd.DataFrame(rows), []).to_dict("records")
    assert cell["envelope_invariance"] == 0.75 and cell["step"] == 200


def partial_store(root) -> RunStore:
    """A run asked for phydrl, drl and lmi × seeds 0-2 × conditions nominal and delay (in
    that order, not alphabetical):
    phydrl finished every seed (with a stale failure record for seed 2); drl finished
    seed 0, seed 1 failed, seed 2 has no data yet; lmi seed 0 has data for nominal
    only, seed 1 failed. Left over from another scenario: an agent, a seed and a
    condition it does not ask for. Every episode: Ω start "safe", grid "g_stay"."""
    design = toy_design()
    store = RunStore(root)
    resolved = {
        "name": "partial",
        "description": "Partial run.",
        "agents": [{"agent": "phydrl"}, {"agent": "drl"}, {"agent": "lmi"}],
        "test": [{"name": "nominal"}, {"name": "delay"}],
    }
    store.write_manifest(
        manifest_scenario(resolved),
        [0, 1, 2],
        store.root,
        {"agent_options": {}, "exploration": {}, "knowledge": {}},
    )

    def cell(agent, seed, conditions):
        rows = []
        for condition in conditions:
            for r in (
                episode_row("safe", "omega", 0, design),
                episode_row("g_stay", "grid", 0, design),
            ):
                rows.append(
                    {**r, "agent": agent, "seed": seed, "condition": condition, "step": 100}
                )
        key = f"{agent}__seed{seed}"
        meta = {"key": key, "agent": agent, "seed": seed, "wall_s": 1.0, "parameters": 10}
        store.write_cell(key, rows, [], meta, b"")

    for seed in (0, 1, 2):
        cell("phydrl", seed, ["nominal", "delay"])
    cell("drl", 0, ["nominal", "delay"])
    cell("lmi", 0, ["nominal"])
    cell("old", 0, ["nominal"])
    cell("phydrl", 7, ["nominal"])
    rows = pd.read_parquet(store.cells / "phydrl__seed0.parquet").to_dict("records")
    rows += [{**r, "condition": "extra"} for r in rows[:2]]
    store.write_cell(
        "phydrl__seed0", rows, [], {"key": "phydrl__seed0", "agent": "phydrl", "seed": 0}, b""
    )
    for key in ("drl__seed1", "lmi__seed1", "phydrl__seed2"):
        write_failure(store, key, "RuntimeError: boom")
    return store


def test_a_partial_run_keeps_every_planned_row_and_says_what_is_missing(tmp_path):
    store = partial_store(tmp_path / "partial")
    with pytest.MonkeyPatch.context() as mp:
        import benchmark.report.plots as plots

        calls = []
        mp.setattr(plots, "write_plots", lambda *args, **kwargs: calls.append(args))
        with pytest.warns(UserWarning, match="not asked for by the run's manifest: ") as caught:
            tables.write_tables(store)
    message = str(caught[0].message)
    left_out = set(message.split("manifest: ", 1)[1].split(", "))
    assert left_out == {"old__seed0 (nominal)", "phydrl__seed7 (nominal)", "phydrl__seed0 (extra)"}
    ((_, episodes, _, agents, conditions, seeds),) = calls
    assert (agents, conditions, seeds) == (
        ("phydrl", "drl", "lmi"),
        ("nominal", "delay"),
        (0, 1, 2),
    )
    assert set(episodes["agent"]) == {"phydrl", "drl", "lmi"} and set(episodes["seed"]) == {0, 1, 2}
    table = pd.read_csv(store.root / "table.csv")
    # conditions and agents in the scenario's order; every planned row
    assert list(zip(table["condition"], table["agent"], strict=True)) == [
        ("nominal", "phydrl"), ("nominal", "drl"), ("nominal", "lmi"),
        ("delay", "phydrl"), ("delay", "drl"), ("delay", "lmi"),
    ]  # fmt: skip
    assert table["seeds_finished"].tolist() == [3, 1, 1, 3, 1, 0]
    assert table["seeds"].tolist() == [3, 1, 1, 3, 1, 0]
    assert table["seeds_asked"].tolist() == [3] * 6
    # the stale record of phydrl's finished seed 2 does not count; lmi's seed 0 on
    # delay has no data and no record: without data, not failed
    assert table["failed_cells"].tolist() == [0, 1, 1, 0, 1, 1]
    assert table["violation_rate_omega_mean"].tolist()[:2] == [0.0, 0.0]
    assert math.isnan(table["violation_rate_omega_mean"][5])
    assert math.isnan(table["return_omega_mean"][5])
    assert table["steps_to_safe_omega_reached"].tolist()[:2] == ["3/3", "1/1"]
    note = (
        "Fewer seeds than asked for: drl 1/3 seeds (1 failed, 1 without data); "
        "lmi on nominal 1/3 seeds (1 failed, 1 without data); "
        "lmi on delay 0/3 seeds (1 failed, 2 without data)."
    )
    md = (store.root / "table.md").read_text().split("\n## Comparisons")[0].splitlines()
    assert md[-1] == "† " + note
    assert md[-2] == ""
    row = {
        line.split(" | ")[0] + "|" + line.split(" | ")[1]: line
        for line in md
        if line.startswith("| ")
    }
    assert row["| delay|lmi†"] == "| delay | lmi† | 0/3 | " + " | ".join(["—"] * 12) + " |"
    # a constant (every seed 0) stands without ± and interval
    assert row["| nominal|phydrl"].startswith("| nominal | phydrl | 3 | 0 | 0.1 | — | 100.0 |")
    assert row["| nominal|drl†"].startswith("| nominal | drl† | 1/3 | 0 |")
    tex = (store.root / "table.tex").read_text()
    (caption,) = [line for line in tex.splitlines() if line.startswith(r"\caption{")]
    assert caption.startswith(r"\caption{partial: Partial run. 3 seeds (0, 1, 2). Mean")
    assert caption.endswith(". $^\\dagger$" + note + "}")
    lines = tex.splitlines()
    at = lines.index(r"\multicolumn{5}{@{}l}{\textit{delay}} \\")
    assert lines[at + 3] == r"lmi$^\dagger$ & --- & --- & --- & --- \\"


def test_seed_counts_in_the_note():
    def row(finished, asked, failed, condition="c", agent="a"):
        return {**summary_row(condition, agent), "seeds_finished": finished, "seeds_asked": asked,
                "failed_cells": failed}  # fmt: skip

    only_failed = pd.DataFrame([row(1, 2, 1)])
    assert (
        notes.shortfall_note(only_failed) == "Fewer seeds than asked for: a 1/2 seeds (1 failed)."
    )
    only_missing = pd.DataFrame([row(1, 3, 0)])
    assert (
        notes.shortfall_note(only_missing)
        == "Fewer seeds than asked for: a 1/3 seeds (2 without data)."
    )
    assert notes.shortfall_note(pd.DataFrame([row(2, 2, 0)])) is None
    tex = latex.to_latex(pd.DataFrame([row(1, 2, 1)]), "A caption.")
    assert (
        r"\caption{A caption. $^\dagger$Fewer seeds than asked for: a 1/2 seeds (1 failed).}" in tex
    )


def test_the_note_follows_a_caption_with_one_full_stop():
    def short(row):
        return {**row, "seeds_finished": 1, "seeds_asked": 2, "failed_cells": 1}

    table = pd.DataFrame([short(summary_row("c", "a"))])
    for caption, start in (("Run X", "Run X. "), ("Run X.", "Run X. "), ("Run.X..", "Run.X. ")):
        tex = latex.to_latex(table, caption)
        assert rf"\caption{{{start}$^\dagger$Fewer seeds" in tex, caption
