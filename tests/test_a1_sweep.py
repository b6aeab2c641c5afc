"""The ``a1_sweep`` scenario (lmi alone over floor friction x velocity command): its grid
covers the issue's targets and the protocol's roads as snow_road and wet_road set them,
and a small part of it runs through the runner to a table."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import yaml

from benchmark.run.runner import run_scenario
from benchmark.run.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def conditions(name: str) -> dict[str, dict]:
    """Test condition name -> its plant parameters, of ``scenarios/<name>.yaml``."""
    data = yaml.safe_load((SCENARIOS / f"{name}.yaml").read_text())
    return {c["name"]: c["variations"]["parameters"] for c in data["test"]}


def grid_of(parameters: dict[str, dict]) -> set[tuple[float, float]]:
    return {(p["friction"], p["velocity_command"]) for p in parameters.values()}


def test_the_sweep_covers_the_targets_and_the_protocol_s_roads() -> None:
    sweep = conditions("a1_sweep")
    grid = grid_of(sweep)
    commands = {v for _, v in grid}
    assert {-1.5, -1.0, 0.0, 1.0, 1.5} <= commands
    for friction in (0.6, 1.0):
        assert {(friction, v) for v in commands} <= grid
    assert {(0.4, v) for v in commands if abs(v) <= 1.0} <= grid
    # the protocol's test and training conditions, with the frictions those files set
    roads = {**conditions("snow_road"), **conditions("wet_road")}
    assert grid_of(roads) <= grid
    snow = yaml.safe_load((SCENARIOS / "snow_road.yaml").read_text())["train"]
    assert grid_of({"train": snow["variations"]["parameters"]}) <= grid
    # one controller belief everywhere, the one the protocol's scenarios use
    beliefs = {p["assumed_friction"] for p in [*sweep.values(), *roads.values()]}
    assert beliefs == {0.45}


def test_a_part_of_the_sweep_runs_to_a_table(tmp_path: Path) -> None:
    """Two conditions, one 5 s episode each: the runner writes a table with both rows,
    and lmi walks on the nominal floor at 1 m/s (no fall, no violation)."""
    data = yaml.safe_load((SCENARIOS / "a1_sweep.yaml").read_text())
    keep = {"mu0.6_v+1", "mu0.25_v+0.5"}
    data["test"] = [c for c in data["test"] if c["name"] in keep]
    assert {c["name"] for c in data["test"]} == keep
    data["evaluation"].update(episodes=1, episode_steps=250)
    path = tmp_path / "a1_sweep_part.yaml"
    path.write_text(yaml.safe_dump(data))
    summary = run_scenario(
        load_scenario(path), workers=1, run_dir=tmp_path / "run", show_progress=False
    )
    table = pd.read_csv(summary.store.root / "table.csv").set_index("condition")
    assert set(table.index) == keep
    nominal = table.loc["mu0.6_v+1"]
    assert nominal["failure_rate_reset_mean"] == 0.0
    assert nominal["violation_rate_reset_mean"] == 0.0
    assert 0.0 < nominal["tracking_rms_reset_mean"] < 0.3


def test_a1_fig4_is_snow_road_and_wet_road_in_one_run() -> None:
    """``a1_fig4`` holds both halves of Fig. 4: every key of ``snow_road`` and
    ``wet_road`` but the name, description and test conditions is the same in all three,
    and its conditions are snow's then wet's, so each half's numbers are its own run's."""
    files = {n: yaml.safe_load((SCENARIOS / f"{n}.yaml").read_text()) for n in
             ("a1_fig4", "snow_road", "wet_road")}  # fmt: skip
    own = {"name", "description", "test"}
    shared = [{k: v for k, v in data.items() if k not in own} for data in files.values()]
    assert shared[0] == shared[1] == shared[2] and "test_grid" in shared[0]
    assert files["a1_fig4"]["test"] == files["snow_road"]["test"] + files["wet_road"]["test"]
