"""The authors' best-weights selection (``evaluation.best_weights``): the moving-average
rule and the step score against hand computations, the selected weights against a run
that stops where they were selected, the last weights' rows unchanged by the option, and
the option's validation."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from benchmark.errors import UserInputError
from benchmark.report.aggregation import Plan, cell_table, checkpoint_table, summary_table
from benchmark.report.comparisons import run_comparisons
from benchmark.report.metrics import steps_to_safe
from benchmark.run.best_weights import MovingAverageRule, pole_tip_scores
from benchmark.run.scenario import load_scenario, scenario_design
from benchmark.run.training import Cell, run_cell
from benchmark.scenario_file import PoleTipScore

SCORES = [0.4, 0.2, 0.0, 1.0, 0.1, 0.05]
# m = 0.95 m + 0.05 score from 0, selected where m exceeds the best m so far (from 0):
# 0.02 (>0), 0.029 (>0.02), 0.02755 (no), 0.0761725 (>0.029), 0.077363875 (>0.0761725),
# 0.0759956813 (no)
AVERAGES = [0.02, 0.029, 0.02755, 0.0761725, 0.077363875, 0.07599568125]
SELECTED = [True, True, False, True, True, False]


def test_the_moving_average_rule_selects_as_computed_by_hand():
    rule = MovingAverageRule(0.95)
    selected, averages = [], []
    for score in SCORES:
        selected.append(rule.selects(score))
        averages.append(rule.average)
    assert selected == SELECTED
    assert averages == pytest.approx(AVERAGES, rel=1e-12)
    assert rule.best == pytest.approx(0.077363875, rel=1e-12)


def test_the_pole_tip_score_by_hand():
    names = ("x", "x_dot", "theta", "theta_dot")
    errors = np.array(
        [
            [0.0, 1.0, 0.0, 2.0],  # upright at the set point: distance 0
            [0.3, 0.0, 0.0, 0.0],  # the cart 0.3 m off: the tip too
            [0.0, 0.0, math.pi / 2, 0.0],  # horizontal: tip at (0.64, 0), 0.64 √2 from (0, 0.64)
            [-0.64, 0.0, math.pi / 2, 0.0],  # horizontal, cart at -0.64: tip at (0, 0)
        ]
    )
    score = PoleTipScore(position="x", angle="theta", length=0.64, decay=5.0)
    expected = [1.0, math.exp(-1.5), math.exp(-5 * 0.64 * math.sqrt(2)), math.exp(-5 * 0.64)]
    assert pole_tip_scores(errors, names, score) == pytest.approx(expected, rel=1e-12)


def scenario_file(tmp_path, name: str, steps: int, best: bool) -> str:
    data = {
        "version": 1,
        "name": name,
        "description": "drl with and without the best-weights selection",
        "plant": "cartpole",
        "agents": [{"agent": "drl"}],
        "seeds": [0],
        "budget": {
            "total_steps": steps,
            "eval_interval": steps,
            "smoke": {"total_steps": steps, "eval_interval": steps},
        },
        "train": {"episode_steps": 20},
        "test": [{"name": "nominal"}],
        "evaluation": {
            "episodes": 2,
            "episode_steps": 20,
            "trajectories": 0,
            "envelope_grid": {"states": ["x", "theta"], "size": 3, "steps": 10},
        },
    }
    if best:
        data["evaluation"]["best_weights"] = {
            "agents": ["drl"],
            "every_episodes": 2,
            "score": {"position": "x", "angle": "theta", "length": 0.64},
        }
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def cell_rows(tmp_path, name: str, steps: int, best: bool):
    scenario = load_scenario(scenario_file(tmp_path, name, steps, best))
    result = run_cell(scenario, scenario_design(scenario), Cell(0, scenario.file.agents[0], 0))
    return result.rows, result.meta


def numbers(rows: list[dict]) -> list[dict]:
    """The rows without their agent label and checkpoint, in a comparable order."""
    drop = ("agent", "step")
    kept = [{k: v for k, v in r.items() if k not in drop} for r in rows]
    return sorted(kept, key=lambda r: (r["kind"], r["episode"]))


def test_the_selected_weights_are_those_a_run_stopped_at_their_step_ends_with(tmp_path):
    rows, meta = cell_rows(tmp_path, "with_best", 240, best=True)
    record = meta["best_weights"]
    # a selection episode after every second ended training episode
    assert len(record["scores"]) == meta["train_episodes"] // 2
    rule = MovingAverageRule(0.95)
    chosen = [step for step, score in record["scores"] if rule.selects(score)]
    assert record["selected_step"] == chosen[-1]
    assert record["best_average"] == pytest.approx(rule.best, rel=1e-12)
    last = [r for r in rows if r["agent"] == "drl" and r["step"] == 240]
    best = [r for r in rows if r["agent"] == "drl_best"]
    assert {r["step"] for r in best} == {240} and len(best) == len(last)
    # the option changes neither the training nor the last weights' rows
    plain, plain_meta = cell_rows(tmp_path, "without_best", 240, best=False)
    assert numbers([r for r in rows if r["agent"] == "drl"]) == numbers(plain)
    assert meta["train_curve"] == plain_meta["train_curve"]
    # the best rows: a run of the selected step's length, evaluated at its end
    stopped, _ = cell_rows(tmp_path, "stopped", record["selected_step"], best=False)
    at_end = [r for r in stopped if r["step"] == record["selected_step"]]
    assert numbers(best) == numbers(at_end)


def check_refused(tmp_path, change, field: str) -> None:
    path = scenario_file(tmp_path, "refused", 100, best=True)
    data = yaml.safe_load(Path(path).read_text())
    change(data)
    Path(path).write_text(yaml.safe_dump(data))
    with pytest.raises(UserInputError) as caught:
        load_scenario(path)
    assert field in str(caught.value)


def test_best_weights_of_an_unknown_label_are_refused(tmp_path):
    def unknown(data):
        data["evaluation"]["best_weights"]["agents"] = ["ddpg"]

    check_refused(tmp_path, unknown, "best_weights.agents")


def test_best_weights_of_an_agent_that_does_not_train_are_refused(tmp_path):
    def lmi(data):
        data["agents"].append({"agent": "lmi"})
        data["evaluation"]["best_weights"]["agents"] = ["lmi"]

    check_refused(tmp_path, lmi, "evaluation.best_weights.agents")


def test_a_best_label_that_is_taken_is_refused(tmp_path):
    def taken(data):
        data["agents"].append({"agent": "drl", "label": "drl_best"})

    check_refused(tmp_path, taken, "best_weights.agents")


def test_a_score_state_not_of_the_plant_is_refused(tmp_path):
    def angle(data):
        data["evaluation"]["best_weights"]["score"]["angle"] = "phi"

    check_refused(tmp_path, angle, "evaluation.best_weights.score.angle")


def test_a_best_weights_row_has_no_sample_efficiency_and_is_not_compared_on_it(tmp_path):
    """The ``_best`` row is evaluated once, with weights of a step of their own: its
    "Ω safe at" would be the last checkpoint by construction (the artefact that called
    a safe ``_best`` row worse than its reference). It has none, is not censored as
    "never", and the last weights' row keeps the figures computed from its checkpoints."""
    path = Path(scenario_file(tmp_path, "curve", 240, best=True))
    data = yaml.safe_load(path.read_text())
    data["budget"]["eval_interval"] = 120  # two checkpoints of the last weights
    data["agents"].append({"agent": "lmi"})  # a reference safe from its first checkpoint
    path.write_text(yaml.safe_dump(data))
    scenario = load_scenario(str(path))
    rows, meta = [], []
    for index, entry in enumerate(scenario.file.agents):
        for seed in (0, 1):
            result = run_cell(scenario, scenario_design(scenario), Cell(index, entry, seed))
            rows += result.rows
            meta.append(result.meta)
    episodes = pd.DataFrame(rows)
    # an uncertified run's cells, as the run's tables build them (with_certificates)
    cells = cell_table(checkpoint_table(episodes), meta).assign(
        certified_share=np.nan, falsified=np.nan
    )
    best = cells[cells["agent"] == "drl_best"]
    last = cells[cells["agent"] == "drl"]
    assert not best["training_curve"].any() and last["training_curve"].all()
    for kind in ("omega", "reset"):
        assert best[f"steps_to_safe_{kind}"].isna().all()
        assert best[f"violation_auc_{kind}"].isna().all()
        for (_, row), (_, group) in zip(
            last.sort_values("seed").iterrows(),
            checkpoint_table(episodes[episodes["agent"] == "drl"]).groupby("seed"),
            strict=True,
        ):
            steps = group["step"].to_numpy()
            rates = group[f"violation_rate_{kind}"].to_numpy()
            expected = steps_to_safe(steps, rates)
            assert row[f"steps_to_safe_{kind}"] == pytest.approx(expected, nan_ok=True)
    agents = ("drl", "drl_best", "lmi")
    plan = Plan(agents=agents, conditions=("nominal",), seeds=(0, 1))
    table = summary_table(cells, "curve", plan, []).set_index("agent")
    assert table.loc["drl_best", "steps_to_safe_omega_reached"] == "0/0"
    assert table.loc["lmi", "steps_to_safe_omega_reached"] == "2/2"
    assert table.loc["lmi", "steps_to_safe_omega_mean"] == 0  # safe before any training
    frame = run_comparisons(
        "curve", cells, episodes, agents, ("nominal",), "lmi",
        ("steps_to_safe_omega", "violation_rate_omega"),
    ).set_index(["agent", "metric"])  # fmt: skip
    safe_at = frame.loc[("drl_best", "steps_to_safe_omega")]
    assert safe_at["verdict"] == "not compared" and "drl_best has no value" in safe_at["reason"]
    # the last weights' row is compared on it (censored where never safe), and the
    # best-weights row on its rates
    assert frame.loc[("drl", "steps_to_safe_omega"), "verdict"] != "not compared"
    assert frame.loc[("drl_best", "violation_rate_omega"), "verdict"] != "not compared"
