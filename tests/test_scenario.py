"""Scenario files: the shipped ones validate; every bad input exits 2 naming file and field."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from benchmark.catalog import SCENARIO_DIR
from benchmark.cli import main
from benchmark.run.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenarios_validate(name):
    full, smoke = load_scenario(name), load_scenario(name, "smoke")
    assert full.total_steps >= smoke.total_steps
    assert full.checkpoints()[0] == 0 and full.checkpoints()[-1] == full.total_steps
    # every shipped scenario compares the method with pure DRL and its own model-based
    # part (mbdrl is left out only where a scenario reproduces runs that had none), but
    # the sweep, which measures the model-based controller alone
    agents = {a.agent for a in full.file.agents}
    assert agents == {"lmi"} if name == "a1_sweep" else agents >= {"phydrl", "drl", "lmi"}


def _write(tmp_path: Path, change) -> Path:
    data = yaml.safe_load((SCENARIO_DIR / "cartpole_nominal.yaml").read_text())
    change(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


BAD = {
    "unknown_key": (lambda d: d.update(colour="blue"), "unknown key 'colour'"),
    "wrong_type": (lambda d: d["budget"].update(total_steps="many"), "budget.total_steps"),
    "unknown_agent": (lambda d: d["agents"].append({"agent": "nosuch"}), "agents.5.agent"),
    "unknown_plant": (lambda d: d.update(plant="nosuchplant"), "nosuchplant"),
    "bad_variation": (
        lambda d: d["test"][0]["variations"].update(parameters={"mass_kart": 1}),
        "variations.parameters.mass_kart",
    ),
    "bad_beta_law": (
        lambda d: d["test"][0]["variations"]["beta_disturbance"].update(law="theirs"),
        "field 'test.0.variations.beta_disturbance.law': found 'theirs', expected Input "
        "should be 'independent' or 'authors'",
    ),
    "authors_law_per_episode": (
        lambda d: d["test"][0]["variations"]["beta_disturbance"].update(
            law="authors", per_episode=True
        ),
        "field 'test.0.variations.beta_disturbance.per_episode': found True, expected false "
        "(or absent) with law authors",
    ),
    "bad_grid_state": (
        lambda d: d["evaluation"]["envelope_grid"].update(states=["x", "phi"]),
        "evaluation.envelope_grid.states",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scenario_exits_2_and_names_the_field(case, tmp_path, capsys):
    change, expected = BAD[case]
    path = _write(tmp_path, change)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert expected in err
    if case not in ("unknown_plant",):
        assert str(path) in err


def test_bad_run_writes_nothing(tmp_path, capsys):
    path = _write(tmp_path, lambda d: d["agents"].append({"agent": "nosuch"}))
    run_dir = tmp_path / "out"
    assert main(["run", str(path), "--run-dir", str(run_dir), "--quiet"]) == 2
    assert not run_dir.exists()


def test_missing_file_and_bad_option_exit_2():
    cmd = [sys.executable, "-m", "benchmark"]
    missing = subprocess.run(
        [*cmd, "validate", "nope.yaml"], capture_output=True, text=True, cwd=ROOT
    )
    assert missing.returncode == 2 and "nope.yaml" in missing.stderr
    workers = subprocess.run(
        [*cmd, "run", "cartpole_nominal", "--workers", "0"],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert workers.returncode == 2 and "--workers" in workers.stderr


def test_list_shows_every_scenario(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in SHIPPED:
        assert name in out


def test_validate_checks_a_plant_file_among_scenarios_as_a_plant_file(capsys):
    """``validate scenarios/trials/*.yaml scenarios/plants/*.yaml``: each plant file
    (``plant`` a section) is checked as one, each scenario as one; every shipped plant
    file lives in a ``plants/`` folder, so a folder's scenarios are all scenarios."""
    plant_files = [
        path
        for path in sorted(SCENARIO_DIR.rglob("*.yaml"))
        if isinstance(yaml.safe_load(path.read_text()).get("plant"), dict)
    ]
    assert plant_files and {p.parent.name for p in plant_files} == {"plants"}
    trial_plant = SCENARIO_DIR / "plants" / "cartpole_trial_resets.yaml"
    trial = SCENARIO_DIR / "trials" / "drl_resets.yaml"
    assert main(["validate", str(trial_plant), str(trial)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines == [
        f"{trial_plant}: ok (plant file of cartpole_trial_resets; states x, x_dot, theta, "
        "theta_dot; actions force)",
        f"{trial}: ok (cartpole_trial_resets; agents drl; test beta_disturbance)",
    ]
