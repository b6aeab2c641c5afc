"""Checks before a run: parameter names (one check for variations and the design's
model parameters) and the agents' options against the solved design."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from benchmark.errors import UserInputError
from benchmark.run.checks import check_agent_options
from benchmark.run.scenario import load_scenario, scenario_design

TINY = Path(__file__).parent / "data" / "tiny_cartpole.yaml"


def _scenario_file(tmp_path: Path, change) -> Path:
    data = yaml.safe_load(TINY.read_text())
    change(data)
    path = tmp_path / "changed.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (
            lambda d: d["train"]["variations"].update(parameters={"mass_kart": 1.0}),
            "variations.parameters.mass_kart",
        ),
        (
            lambda d: d.update(design={"model_parameters": {"pole_mass": 0.2}}),
            "design.model_parameters.pole_mass",
        ),
    ],
)
def test_an_unknown_parameter_name_is_a_user_error_listing_the_parameters(tmp_path, change, field):
    with pytest.raises(UserInputError) as caught:
        load_scenario(_scenario_file(tmp_path, change))
    assert caught.value.field == field
    assert "a tunable parameter of cartpole" in caught.value.expected
    assert "mass_pole" in caught.value.expected


def test_agent_options_are_checked_against_the_design(tmp_path):
    scenario = load_scenario(TINY)
    design = scenario_design(scenario)
    check_agent_options(scenario, design)  # the shipped options pass
    bad = load_scenario(
        _scenario_file(tmp_path, lambda d: d["agents"][1].update(options={"gamma": 2.0}))
    )
    with pytest.raises(UserInputError) as caught:
        check_agent_options(bad, design)
    assert caught.value.field == "agents.1.options.gamma"
