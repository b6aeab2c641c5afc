"""Test grids in scenarios (``test_grid``): a product of plant-parameter values expanded
into named test conditions, checked as written-out conditions are, evaluated at the last
checkpoint unless asked otherwise (issue 29, item 1)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
import yaml

from benchmark.cli import main
from benchmark.run.evaluation import EvaluationPlan
from benchmark.run.scenario import load_scenario
from benchmark.run.training import cell_work

TINY = Path(__file__).resolve().parent / "data" / "tiny_cartpole.yaml"


def tiny_with_grid(grid: dict[str, Any]) -> dict[str, Any]:
    data = yaml.safe_load(TINY.read_text())
    data.update(agents=[{"agent": "lmi"}], seeds=[0], test_grid=grid)
    return data


def write(folder: Path, data: dict[str, Any]) -> Path:
    path = folder / "grid.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


CARTPOLE_GRID = {
    "parameters": {"friction_cart": [0.0, 5.0], "mass_pole": [0.1, 0.35, 1.0]},
    "labels": {"friction_cart": "fc", "mass_pole": "mp"},
    "variations": {"beta_disturbance": {}, "parameters": {"length_pole": 0.64}},
}


def test_the_cartpole_grid_expands_into_named_conditions_in_row_major_order(tmp_path) -> None:
    """Friction × pole mass on the cart-pole: the cells after the written-out
    conditions, the first axis slowest, each named by label and value and holding the
    grid's value, the fixed parameters and the other variations (written out by hand)."""
    scenario = load_scenario(write(tmp_path, tiny_with_grid(CARTPOLE_GRID)))
    expected = [
        ("fc0.0_mp0.1", 0.0, 0.1),
        ("fc0.0_mp0.35", 0.0, 0.35),
        ("fc0.0_mp1.0", 0.0, 1.0),
        ("fc5.0_mp0.1", 5.0, 0.1),
        ("fc5.0_mp0.35", 5.0, 0.35),
        ("fc5.0_mp1.0", 5.0, 1.0),
    ]
    conditions = scenario.file.test_conditions
    assert [c.name for c in conditions] == ["beta", "delay"] + [name for name, *_ in expected]
    for condition, (_, friction, mass) in zip(conditions[2:], expected, strict=True):
        assert condition.variations.parameters == {
            "length_pole": 0.64,
            "friction_cart": friction,
            "mass_pole": mass,
        }
        assert condition.variations.beta_disturbance is not None
    assert len(scenario.test_variations) == 8
    assert scenario.file.grid_cells == frozenset(range(2, 8))


def test_a_grid_without_labels_names_cells_by_parameter_name(tmp_path) -> None:
    grid = {"parameters": {"friction_cart": [1.0, 2.5]}}
    scenario = load_scenario(write(tmp_path, tiny_with_grid(grid)))
    names = [c.name for c in scenario.file.test_conditions[2:]]
    assert names == ["friction_cart1.0", "friction_cart2.5"]


def test_the_a1_map_names_match_the_issue(tmp_path) -> None:
    """The issue's example: friction 0.3 and command -1.0 m/s is ``mu0.3_v-1.0``."""
    scenario = load_scenario("wet_road", "smoke")
    names = [c.name for c in scenario.file.test_conditions]
    assert "mu0.3_v-1.0" in names
    cell = next(c for c in scenario.file.test_conditions if c.name == "mu0.3_v-1.0")
    assert cell.variations.parameters["friction"] == 0.3
    assert cell.variations.parameters["velocity_command"] == -1.0


def test_grid_cells_are_evaluated_at_the_last_checkpoint_only(tmp_path) -> None:
    """The tiny scenario's smoke budget has checkpoints 0, 100, 200: the cells are
    skipped before the last one, the written-out conditions are not; asked for, the
    cells run at every checkpoint. The cell's work counts them once."""
    scenario = load_scenario(write(tmp_path, tiny_with_grid(CARTPOLE_GRID)), "smoke")
    plan = EvaluationPlan.from_scenario(scenario)
    assert plan.at_checkpoint(last=False).skipped == frozenset(range(2, 8))
    assert plan.at_checkpoint(last=True).skipped == frozenset()
    random_starts, grid = plan.steps_per_condition
    checkpoints = len(scenario.checkpoints())
    assert checkpoints == 3
    assert cell_work(scenario) == 200 + 2 * (3 * random_starts + 3 * grid) + 6 * (
        random_starts + grid
    )
    every = tiny_with_grid({**CARTPOLE_GRID, "every_checkpoint": True})
    every_plan = EvaluationPlan.from_scenario(load_scenario(write(tmp_path, every), "smoke"))
    assert every_plan.at_checkpoint(last=False).skipped == frozenset()


BAD_GRIDS = {
    "unknown parameter": (
        {"parameters": {"no_such": [1.0]}},
        ("test_grid.parameters.no_such", "a tunable parameter"),
    ),
    "empty list": (
        {"parameters": {"friction_cart": []}},
        ("test_grid.parameters.friction_cart", "at least 1"),
    ),
    "value outside the plant's range": (
        {"parameters": {"friction_cart": [1.0, 500.0]}},
        ("test_grid.parameters.friction_cart", "500.0", "[0, 100]"),
    ),
    "name clash with a written-out condition": (
        {"parameters": {"friction_cart": [1.0, 2.0]}, "labels": {"friction_cart": "delay"}},
        ("test_grid", "delay2.0"),
    ),
    "more than 10,000 cells": (
        {
            "parameters": {
                "friction_cart": [i / 10 for i in range(101)],
                "mass_pole": [0.1 + i / 100 for i in range(100)],
            }
        },
        ("test_grid.parameters", "10100", "101 x 100"),
    ),
    "a repeated value": (
        {"parameters": {"friction_cart": [1.0, 1.0]}},
        ("test_grid.parameters", "unique"),
    ),
    "zero twice, once negative (the same friction, one cell)": (
        {"parameters": {"friction_cart": [0.0, -0.0]}},
        ("test_grid.parameters", "unique", "['0.0', '0.0']"),
    ),
    "two axes of one label (cells named 'm1.0_m1.0')": (
        {
            "parameters": {"friction_cart": [1.0], "mass_pole": [1.0]},
            "labels": {"friction_cart": "m", "mass_pole": "m"},
        },
        ("test_grid", "labels must be unique"),
    ),
    "an axis also fixed": (
        {
            "parameters": {"friction_cart": [1.0]},
            "variations": {"parameters": {"friction_cart": 2.0}},
        },
        ("test_grid", "both a grid axis"),
    ),
    "a value the simulator refuses": (
        {"parameters": {"integrator": [0.0, 0.5]}},
        ("test_grid.parameters.integrator", "0.5"),
    ),
}


@pytest.mark.parametrize("name", list(BAD_GRIDS))
def test_a_bad_test_grid_exits_2_naming_the_file_and_field(name, tmp_path, capsys) -> None:
    grid, says = BAD_GRIDS[name]
    data = tiny_with_grid(grid)
    data["test"].append({"name": "delay2.0", "variations": {}})
    path = write(tmp_path, data)
    code = main(["validate", str(path)])
    out = capsys.readouterr()
    message = out.err + out.out
    assert code == 2, message
    assert "Traceback" not in message
    for text in (str(path), *says):
        assert text in message, message


def test_negative_zero_names_the_cell_of_zero(tmp_path) -> None:
    """-0.0 is the value 0.0: its cell is named and run as 0.0, so that a grid cannot hold
    one cell twice under two names."""
    data = tiny_with_grid({"parameters": {"friction_cart": [-0.0, 1.0]}})
    cells = load_scenario(write(tmp_path, data)).file.test_conditions[2:]
    assert [c.name for c in cells] == ["friction_cart0.0", "friction_cart1.0"]
    assert math.copysign(1.0, cells[0].variations.parameters["friction_cart"]) == 1.0


def test_the_10001_cells_message_quotes_the_lists_shortened(tmp_path, capsys) -> None:
    data = tiny_with_grid({"parameters": {"mass_pole": [0.01 + i / 1e4 for i in range(10001)]}})
    code = main(["validate", str(write(tmp_path, data))])
    message = capsys.readouterr().err
    assert code == 2 and "10001" in message
    assert "characters)" in message and len(message) < 1500, len(message)
