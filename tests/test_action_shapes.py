"""An agent's actions of the wrong shape are found where they are made, naming the agent
(its label), the method and the shapes (issue "No silent wrong result, round 2", item
11): before a run (exit 2, nothing written) for a shape wrong from the first action, and
in the cell (its failure, before any plant sees the action) for one that goes wrong
later. The plug-ins are ``tests/plugin_example/shape_agents.py``; the cart-pole has one
action."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from benchmark.errors import ActionShapeError
from benchmark.run.episode import actions_checked
from benchmark.run.runner import run_scenario
from benchmark.run.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
TINY = ROOT / "tests" / "data" / "tiny_cartpole.yaml"
PLUGINS = "tests.plugin_example.shape_agents"


def scenario_with(tmp_path: Path, agent: str, label: str) -> Path:
    data = yaml.safe_load(TINY.read_text())
    data["agents"] = [{"agent": "lmi"}, {"agent": f"{PLUGINS}:{agent}", "label": label}]
    path = tmp_path / f"{label}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(
    ("agent", "method", "found", "expected"),
    [("WideAgent", "act", "(3,)", "(1,)"), ("FlatBatchAgent", "act_batch", "(2,)", "(2, 1)")],
)
def test_a_wrong_shape_from_the_first_action_exits_2_before_any_work(
    tmp_path, agent, method, found, expected
):
    scenario = scenario_with(tmp_path, agent, "shaped")
    run_dir = tmp_path / "run"
    out = subprocess.run(
        [sys.executable, "-m", "benchmark", "run", str(scenario), "--run-dir", str(run_dir)],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2, out.stderr
    assert "Traceback" not in out.stderr
    message = out.stderr
    assert str(scenario) in message and "agents.1" in message
    assert f"agent 'shaped' ({PLUGINS}:{agent})" in message
    assert f"{method} returned actions of shape {found}, expected {expected}" in message
    assert not run_dir.exists()


def test_a_shape_that_goes_wrong_later_fails_the_cell_naming_the_agent(tmp_path):
    scenario = load_scenario(scenario_with(tmp_path, "LateWideAgent", "late"), "smoke")
    summary = run_scenario(scenario, workers=1, run_dir=tmp_path / "run", show_progress=False)
    assert set(summary.failed) == {"late__seed0"}
    # evaluation's act_batch is the default, act row by row: act is named
    error = summary.failed["late__seed0"].splitlines()[0]
    assert error == (
        f"ActionShapeError: agent 'late' ({PLUGINS}:LateWideAgent): act returned actions of "
        "shape (3,), expected (1,) (one value per plant action)"
    )


def test_every_output_is_checked_against_its_rows_and_the_plants_actions():
    def act_batch(observations, slots=None):
        return np.zeros((len(observations), 2 if len(observations) > 2 else 1))

    checked = actions_checked(act_batch, "agent 'x' (y)", "act_batch", 1)
    assert checked(np.zeros((2, 4)), slots=np.arange(2)).shape == (2, 1)
    with pytest.raises(ActionShapeError) as caught:
        checked(np.zeros((3, 4)), slots=np.arange(3))
    assert str(caught.value) == (
        "agent 'x' (y): act_batch returned actions of shape (3, 2), expected (3, 1) "
        "(one row per observation, one value per plant action)"
    )
    act = actions_checked(lambda o: np.zeros(()), "agent 'x' (y)", "act", 1)
    with pytest.raises(ActionShapeError, match=r"act returned actions of shape \(\), expected"):
        act(np.zeros(4))
