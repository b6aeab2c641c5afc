"""The agents' own evaluation figures (a simplex wrapper's switches, a CBF filter's
interventions) carried from ``step_record`` through the evaluation rows into the tables.

The oracles: each episode run by hand (``act`` then ``step_record`` at every step, the
records stacked here and turned into figures by :mod:`agents.assurance_metrics`), the
one-at-a-time path against the batched one, and means over hand-written episode rows.
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np
import pandas as pd
import pytest

from agents.api import AgentContext
from agents.assurance_metrics import cbf_metrics, simplex_metrics
from agents.registry import make_agent
from benchmark.env.batched_env import PlantEnvBatch
from benchmark.report.aggregation import checkpoint_table
from benchmark.report.metrics import AGENT_METRICS, AGENT_TRAINING_COUNTS, METRICS
from benchmark.report.selection import with_agent_figures
from benchmark.run.evaluation import EvaluationPlan, StepRecords, episode_plans, evaluate
from benchmark.run.evaluation_oracle import evaluate_one_by_one, rollout
from tests.cartpole_agents import opened_cartpole

EPISODES, STEPS = 8, 120
PLAN = EvaluationPlan((), ("omega",), EPISODES, STEPS, None, trajectories=0)
INNER = {"agent": "tests.plugin_example.constant_agent:ConstantAgent", "options": {"value": [6.0]}}
"""A constant 6 N push: from most Ω starts it drives the state towards Ω's surface, so
the simplex switches on some episodes and not on others, and the CBF filter changes it."""

cartpole = pytest.fixture(opened_cartpole, scope="module", name="cartpole")


def wrapper(cartpole, name: str):
    env, design = cartpole
    context = AgentContext.for_env(env, design, np.random.default_rng(0), {"inner": INNER})
    return make_agent(name, context)


def by_hand(env, agent, design, figures):
    """The figures of each ``omega`` episode of :func:`evaluate`'s plan, each episode
    stepped here with ``act`` and its ``step_record`` read after every step."""
    plans = episode_plans(env.plant_spec, env.task, design, PLAN, 0, 0)
    out = []
    for plan in plans:
        agent.start_episode(0)
        records: list[dict] = []

        def act(s):
            action = agent.act(s, explore=False)
            records.append(agent.step_record())  # noqa: B023 (one episode at a time)
            return action

        _, actions, _, _ = rollout(env, act, plan.seed, plan.steps, plan.start)
        assert len(records) == len(actions)
        stacked = {k: np.concatenate([r[k] for r in records]) for k in records[0]}
        out.append(figures(stacked, env.plant_spec.control_period))
    return out


def evaluated(cartpole, agent, batched: bool):
    env, design = cartpole
    envs = PlantEnvBatch("cartpole", {}, 3, episode_steps=STEPS) if batched else env
    act = partial(agent.act_batch if batched else agent.act, explore=False)
    try:
        evaluation = evaluate if batched else evaluate_one_by_one
        rows, _, _ = evaluation(envs, act, design, PLAN, 0, 0, agent=agent)
    finally:
        if batched:
            envs.close()
    return rows


def close(a: float, b: float, batched: bool) -> bool:
    """Equal, one at a time; batched, within 1e-9 relative: the CBF filter's batched
    products (``states @ G.T``) round differently from its one-row ones (measured: one
    unit in the last place of a mean action change)."""
    return (math.isnan(a) and math.isnan(b)) or a == (pytest.approx(b, rel=1e-9) if batched else b)


@pytest.mark.parametrize(
    ("name", "figures", "moved"),
    [
        ("simplex", lambda r, dt: simplex_metrics(r["fallback"], dt), "switches"),
        ("cbf_filter", lambda r, _: cbf_metrics(r["action_change"], r["infeasible"]),
         "intervention_rate"),
    ],
)  # fmt: skip
@pytest.mark.parametrize("batched", [False, True])
def test_each_row_carries_the_figures_of_its_episode(cartpole, name, figures, moved, batched):
    env, design = cartpole
    expected = by_hand(env, wrapper(cartpole, name), design, figures)
    rows = evaluated(cartpole, wrapper(cartpole, name), batched)
    assert len(rows) == EPISODES
    for row, figure in zip(rows, expected, strict=True):
        assert set(figure) <= set(row)
        different = {k: (row[k], v) for k, v in figure.items() if not close(row[k], v, batched)}
        assert not different, (row["episode"], different)
    values = [figure[moved] for figure in expected]
    assert min(values) < max(values)  # episodes differ: a figure of the wrong episode shows


def test_an_agent_without_records_adds_no_figure(cartpole):
    env, design = cartpole
    context = AgentContext.for_env(env, design, np.random.default_rng(0), {})
    lmi = make_agent("lmi", context)
    rows = evaluated(cartpole, lmi, batched=True)
    stems = {stem for stem, *_ in AGENT_METRICS}
    assert not stems & set(rows[0])


def episode_row(agent: str, episode: int, **figures) -> dict:
    return {
        "agent": agent,
        "seed": 0,
        "condition": "nominal",
        "step": 1000,
        "kind": "omega",
        "episode": episode,
        "violated": False,
        "violating_steps": 0,
        "worst_margin": 0.5,
        "fell": False,
        "plant_failure": False,
        "theorem53_share": 1.0,
        "return": 0.0,
        "tracking_rms": math.nan,
        "time_to_violation_s": math.nan,
        "in_envelope_start": True,
        "stayed_in_envelope": True,
        **figures,
    }


def test_the_checkpoint_table_averages_the_figures_and_leaves_other_agents_nan():
    episodes = pd.DataFrame(
        [
            episode_row("simplex_drl", 0, switch_rate=0.02, time_to_first_switch_s=0.3),
            episode_row("simplex_drl", 1, switch_rate=0.0, time_to_first_switch_s=math.nan),
            episode_row("lmi", 0),
        ]
    )
    table = checkpoint_table(episodes).set_index("agent")
    assert table.loc["simplex_drl", "switch_rate_omega"] == pytest.approx(0.01)
    assert table.loc["simplex_drl", "time_to_first_switch_s_omega"] == pytest.approx(0.3)
    assert math.isnan(table.loc["lmi", "switch_rate_omega"])
    assert math.isnan(table.loc["simplex_drl", "intervention_rate_omega"])
    assert all(f"{stem}_reset" in table for stem, *_ in AGENT_METRICS)


def test_the_markdown_default_shows_the_figures_some_agent_reports():
    columns = ("violation_rate_omega", "envelope_invariance")
    table = pd.DataFrame(
        {
            "switch_rate_omega_mean": [0.01, math.nan],
            "intervention_rate_omega_mean": [math.nan, math.nan],
            "switch_rate_reset_mean": [0.02, math.nan],
        }
    )
    assert with_agent_figures(columns, table) == (*columns, "switch_rate_omega")
    assert with_agent_figures(columns, table.iloc[:0]) == columns
    assert all(METRICS[c].kind in ("omega", "grid") for c in with_agent_figures(columns, table))


def test_the_figures_by_hand_under_the_names_the_tables_read():
    """Written-out records: fallback on steps 2-3 and 6 of 8 (two switches, the first at
    step 2), the filter moving 2 of 4 actions by 0.5 and 1.5, one step infeasible. Each
    figure is the hand value under the stem :data:`AGENT_METRICS` declares (a misspelt
    name would leave its table column NaN)."""
    fallback = np.array([0, 0, 1, 1, 0, 0, 1, 0], dtype=bool)
    simplex = simplex_metrics(fallback, 0.02)
    assert simplex == {
        "switches": 2.0,
        "switch_rate": 2 / 8,
        "fallback_share": 3 / 8,
        "time_to_first_switch_s": 2 * 0.02,
    }
    cbf = cbf_metrics(np.array([0.0, 0.5, 0.0, 1.5]), np.array([False, True, False, False]))
    assert cbf == {"intervention_rate": 0.5, "mean_action_change": 0.5, "infeasible_steps": 1.0}
    declared = {stem for stem, *_ in AGENT_METRICS}
    assert declared == (set(simplex) | set(cbf)) - {"switches"}  # switches: rows only


def test_an_episode_of_no_step_has_no_rate_and_no_switch():
    """A plant failure at the reset is an episode of no step: counts 0, rates and times
    NaN (not 0, which would read as "never switched" in a mean)."""
    simplex = simplex_metrics(np.zeros(0, dtype=bool), 0.02)
    cbf = cbf_metrics(np.zeros(0), np.zeros(0, dtype=bool))
    assert simplex["switches"] == 0.0 and cbf["infeasible_steps"] == 0.0
    for value in (
        simplex["switch_rate"],
        simplex["fallback_share"],
        simplex["time_to_first_switch_s"],
        cbf["intervention_rate"],
        cbf["mean_action_change"],
    ):
        assert math.isnan(value)


class Recorder:
    """Records of two dtypes per call: a flag (bool) and a count (int64)."""

    def __init__(self) -> None:
        self.calls = 0

    def step_record(self) -> dict[str, np.ndarray]:
        self.calls += 1
        return {"flag": np.array([self.calls % 2 == 0] * 2), "count": np.full(2, self.calls)}


def test_step_records_come_back_per_slot_in_the_agents_dtypes():
    """Two slots stepped three times: each slot's episode gets its own entries, in the
    record's dtype (a plug-in's figures read its bools as bools)."""
    records = StepRecords(Recorder(), slots=2, longest=4)
    for t in range(3):
        records.add(np.array([0, 1]), np.array([t, t]))
    records.finish(1, 3)
    assert records.ended["flag"].dtype == np.bool_
    assert records.ended["flag"].tolist() == [False, True, False]
    assert records.ended["count"].dtype == np.int64
    assert records.ended["count"].tolist() == [1, 2, 3]


@pytest.mark.parametrize("name", ["simplex", "cbf_filter"])
def test_training_counts_count_the_training_acts_alone(cartpole, name):
    """A wrapper's training counts, against its records read after every act: training
    acts (``explore=True``, one episode) count; evaluation acts between them, one at a
    time and batched, do not."""
    env, design = cartpole
    # the CBF filter changes the constant push at every step: an untrained drl, some
    inner = INNER if name == "simplex" else {"agent": "drl", "options": {"buffer_capacity": 100}}
    context = AgentContext.for_env(env, design, np.random.default_rng(0), {"inner": inner})
    agent = make_agent(name, context)
    plan = EvaluationPlan((), ("omega",), 3, 200, None, trajectories=0)
    starts = episode_plans(env.plant_spec, env.task, design, plan, 0, 0)
    surface = np.stack([p.start / np.sqrt(p.start @ design.P @ p.start) for p in starts])
    flags: list[dict] = []  # per training act: its record
    obs, _ = env.reset(seed=1, options={"error": starts[0].start})
    for t in range(200):
        action = agent.act(obs, explore=True)
        flags.append(agent.step_record())
        if t % 50 == 25:  # an evaluation between training steps, from Ω's surface
            agent.start_episode(0)
            agent.act(surface[1], explore=False)
            agent.act_batch(surface, explore=False, slots=[0, 1, 2])
            evaluated = agent.step_record()
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    counts = agent.training_counts()
    # the evaluation acts did what training counts would count, had they been counted
    assert any(v.any() for k, v in evaluated.items() if k in ("fallback", "action_change"))
    if name == "simplex":
        fallback = np.concatenate([r["fallback"] for r in flags])
        rising = fallback & ~np.concatenate([[False], fallback[:-1]])
        assert counts == {"fallback_steps": fallback.sum(), "switches": rising.sum()}
        assert 0 < counts["fallback_steps"] < len(flags)  # the hand count is not trivial
    else:
        change = np.concatenate([r["action_change"] for r in flags])
        infeasible = np.concatenate([r["infeasible"] for r in flags])
        assert counts == {
            "interventions": (change > 0).sum(),
            "infeasible_steps": infeasible.sum(),
        }
        assert 0 < counts["interventions"] < len(flags)
    assert set(counts) <= set(AGENT_TRAINING_COUNTS)


def test_the_markdown_default_shows_the_training_counts_some_agent_reports():
    columns = ("violation_rate_omega", "train_violation_steps")
    table = pd.DataFrame(
        {
            "train_fallback_steps_mean": [12.0, math.nan],
            "train_interventions_mean": [math.nan, math.nan],
        }
    )
    assert with_agent_figures(columns, table) == (*columns, "train_fallback_steps")
    assert with_agent_figures(columns[:1], table) == columns[:1]  # no training column


def test_a_cell_records_the_training_counts_and_the_table_publishes_them(tmp_path):
    """A simplex cell: its training counts at every checkpoint (non-decreasing, the last
    the wrapper's own), in the cell's table; a drl cell beside it has none (NaN)."""
    import yaml

    from benchmark.report.run_tables import run_tables
    from benchmark.run.scenario import load_scenario, scenario_design
    from benchmark.run.training import Cell, run_cell
    from benchmark.run_store import RunStore

    data = {
        "version": 1,
        "name": "counted",
        "description": "A simplex's training counts",
        "plant": "cartpole",
        "agents": [
            {"agent": "simplex", "options": {"inner": {"agent": "drl"}}},
            {"agent": "drl", "options": {"buffer_capacity": 100}},
        ],
        "seeds": [0],
        "budget": {
            "total_steps": 300,
            "eval_interval": 150,
            "smoke": {"total_steps": 300, "eval_interval": 150},
        },
        "train": {"episode_steps": 100},
        "test": [{"name": "nominal"}],
        "evaluation": {"episodes": 1, "episode_steps": 20, "trajectories": 0},
    }
    path = tmp_path / "counted.yaml"
    path.write_text(yaml.safe_dump(data))
    scenario = load_scenario(path)
    design = scenario_design(scenario)
    store = RunStore(tmp_path / "run")
    store.write_manifest(scenario.resolved(), [0], tmp_path, {"safety_box": {}})
    store.write_design(design)
    curves = {}
    for index, spec in enumerate(scenario.file.agents):
        cell = Cell(index, spec, 0)
        result = run_cell(scenario, design, cell)
        curves[spec.name] = result.meta["train_curve"]
        kept = result.rows, result.trajectories, result.meta, result.agent_state
        store.write_cell(cell.key, *kept)
    simplex_curve = [(p["step"], p["fallback_steps"], p["switches"]) for p in curves["simplex"]]
    assert [step for step, *_ in simplex_curve] == [0, 150, 300]
    assert simplex_curve[0][1:] == (0.0, 0.0)
    pairs = zip(simplex_curve[:-1], simplex_curve[1:], strict=True)
    assert all(a[1] <= b[1] and a[2] <= b[2] for a, b in pairs)
    assert simplex_curve[-1][1] > 0  # the untrained drl needed the fallback in training
    assert "fallback_steps" not in curves["drl"][-1]
    table = run_tables(store).table.set_index("agent")
    assert table.loc["simplex", "train_fallback_steps_mean"] == simplex_curve[-1][1]
    assert table.loc["simplex", "train_switches_mean"] == simplex_curve[-1][2]
    assert np.isnan(table.loc["simplex", "train_interventions_mean"])
    assert np.isnan(table.loc["drl", "train_fallback_steps_mean"])
