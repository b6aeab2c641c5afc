"""The safe-region map (benchmark/report/safe_region.py, issue 29 item 2): per-cell
rates, the walking cells' tracking error and the safe-region share of a hand-written map,
and the comparisons against the reference on it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from benchmark import scenario_file
from benchmark.report.comparison_statistics import Samples
from benchmark.report.comparisons import compare, comparison_rng
from benchmark.report.safe_region import (
    cell_comparisons,
    cell_outcomes,
    grid_episodes,
    region_shares,
    share_markdown,
    share_table,
)
from benchmark.report.tables import write_summary
from benchmark.run.runner import run_scenario
from benchmark.run.scenario import load_scenario

GRID = scenario_file.TestGrid(
    parameters={"friction": [0.3, 0.6], "velocity_command": [-1.0, 1.0]},
    labels={"friction": "mu", "velocity_command": "v"},
)
CELLS = ["mu0.3_v-1.0", "mu0.3_v1.0", "mu0.6_v-1.0", "mu0.6_v1.0"]

# Falls per cell, by agent and seed: the episodes (omega 0, omega 1, reset 0, reset 1)
# of each cell, 1 = fell. lmi falls on the slippery floor at either speed on every
# seed; phydrl holds mu0.3_v-1.0 on seeds 0 and 1, and on seed 2 falls once on mu0.6_v1.0.
FALLS = {
    ("lmi", 0): {"mu0.3_v-1.0": [1, 0, 0, 0], "mu0.3_v1.0": [1, 1, 0, 0]},
    ("lmi", 1): {"mu0.3_v-1.0": [0, 0, 1, 0], "mu0.3_v1.0": [1, 1, 1, 1]},
    ("lmi", 2): {"mu0.3_v-1.0": [0, 1, 0, 0], "mu0.3_v1.0": [0, 1, 0, 0]},
    ("phydrl", 0): {"mu0.3_v1.0": [1, 0, 0, 0]},
    ("phydrl", 1): {"mu0.3_v1.0": [0, 0, 0, 1]},
    ("phydrl", 2): {
        "mu0.3_v-1.0": [1, 0, 0, 0],
        "mu0.3_v1.0": [1, 0, 0, 0],
        "mu0.6_v1.0": [0, 0, 0, 1],
    },
}
# Violations: only phydrl seed 0 violates without falling, on mu0.6_v-1.0 (episode reset 0).
VIOLATIONS = {("phydrl", 0, "mu0.6_v-1.0", 2)}
STARTS = [("omega", 0), ("omega", 1), ("reset", 0), ("reset", 1)]


def hand_written_episodes() -> pd.DataFrame:
    """The episodes of the map above at the last checkpoint (step 200), with an earlier
    checkpoint (step 100) of other outcomes that the map must not read, a grid start and
    a written-out condition's episodes."""
    rows = []
    for (agent, seed), falls in FALLS.items():
        for cell in [*CELLS, "wet_-1.4"]:
            for k, (kind, index) in enumerate(STARTS):
                fell = bool(falls.get(cell, [0, 0, 0, 0])[k])
                violated = fell or (agent, seed, cell, k) in VIOLATIONS
                tracking = 0.1 + 0.01 * seed + (0.05 if cell.endswith("v1.0") else 0.0)
                common = {"agent": agent, "seed": seed, "condition": cell, "kind": kind,
                          "episode": index, "plant_failure": False,
                          "numerical_failure": False}  # fmt: skip
                rows.append({**common, "step": 200, "fell": fell, "violated": violated,
                             "tracking_rms": tracking})  # fmt: skip
                rows.append({**common, "step": 100, "fell": True, "violated": True,
                             "tracking_rms": 9.0})  # fmt: skip
            rows.append({"agent": agent, "seed": seed, "condition": CELLS[0], "kind": "grid",
                         "episode": 0, "step": 200, "fell": True, "violated": True,
                         "plant_failure": False, "numerical_failure": False,
                         "tracking_rms": 9.0})  # fmt: skip
    return pd.DataFrame(rows)


def test_the_grid_cells_are_named_in_the_hand_written_order() -> None:
    assert [c.name for c in GRID.conditions()] == CELLS


def test_the_safe_region_share_of_a_hand_written_map() -> None:
    """Cells with no fall from any start, of 4: lmi 2/4 on every seed; phydrl 3/4 on
    seeds 0 and 1 and 1/4 on seed 2. Violation-free cells: the same, but phydrl seed 0
    violates on mu0.6_v-1.0 without falling (2/4)."""
    outcomes = cell_outcomes(grid_episodes(hand_written_episodes(), CELLS))
    shares = region_shares(outcomes, CELLS).set_index(["agent", "seed"])
    expected_safe = {("lmi", 0): 0.5, ("lmi", 1): 0.5, ("lmi", 2): 0.5,
                     ("phydrl", 0): 0.75, ("phydrl", 1): 0.75, ("phydrl", 2): 0.25}  # fmt: skip
    expected_free = {**expected_safe, ("phydrl", 0): 0.5}
    for key, value in expected_safe.items():
        assert shares.loc[key, "safe_region_share"] == value
        assert shares.loc[key, "violation_free_share"] == expected_free[key]
        assert shares.loc[key, "cells_measured"] == 4


def test_the_cell_rates_and_the_walking_cells_tracking_error() -> None:
    """lmi seed 1 on mu0.3_v1.0: 4 of 4 fell; phydrl seed 2 on mu0.6_v1.0: 1 of 4, so no
    tracking error; phydrl seed 0 on mu0.6_v-1.0 walks (tracking 0.1 + 0.01 * 0) with a
    violation rate of 1/4. The earlier checkpoint and the grid start are not read."""
    outcomes = cell_outcomes(grid_episodes(hand_written_episodes(), CELLS))
    at = outcomes.set_index(["agent", "seed", "condition"])
    assert at.loc[("lmi", 1, "mu0.3_v1.0"), "failure_rate"] == 1.0
    assert at.loc[("phydrl", 2, "mu0.6_v1.0"), "failure_rate"] == 0.25
    assert math.isnan(at.loc[("phydrl", 2, "mu0.6_v1.0"), "tracking_rms"])
    walks = at.loc[("phydrl", 0, "mu0.6_v-1.0")]
    assert walks["failure_rate"] == 0.0
    assert walks["violation_rate"] == 0.25
    assert walks["tracking_rms"] == pytest.approx(0.1)
    assert walks["episodes"] == 4
    assert len(outcomes) == 6 * 4


def test_a_seed_lacking_a_cell_has_no_share() -> None:
    outcomes = cell_outcomes(grid_episodes(hand_written_episodes(), CELLS))
    outcomes = outcomes[~((outcomes["seed"] == 1) & (outcomes["condition"] == CELLS[3]))]
    shares = region_shares(outcomes, CELLS).set_index(["agent", "seed"])
    assert math.isnan(shares.loc[("lmi", 1), "safe_region_share"])
    assert shares.loc[("lmi", 1), "cells_measured"] == 3


def test_the_share_table_compares_each_agent_with_the_reference() -> None:
    """phydrl's safe-region share: mean 7/12 with the Student-t interval of (0.75, 0.75,
    0.25); against lmi (0.5 on every seed) the comparison of comparisons.compare on the
    same per-seed values, higher better."""
    outcomes = cell_outcomes(grid_episodes(hand_written_episodes(), CELLS))
    table = share_table(region_shares(outcomes, CELLS), ["phydrl", "lmi"], "lmi")
    row = table[(table["share"] == "safe_region_share") & (table["agent"] == "phydrl")].iloc[0]
    values = np.array([0.75, 0.75, 0.25])
    half = 4.302652729911275 * values.std(ddof=1) / math.sqrt(3)  # t(0.975, 2)
    assert row["mean"] == pytest.approx(7 / 12)
    assert row["ci95_low"] == pytest.approx(7 / 12 - half)
    assert row["ci95_high"] == pytest.approx(7 / 12 + half)
    seeds = np.array([0, 1, 2])
    expected = compare(
        Samples(seeds, values),
        Samples(seeds, np.full(3, 0.5)),
        "higher",
        comparison_rng("safe_region_share", "phydrl", "lmi"),
    )
    assert row["difference"] == pytest.approx(1 / 12)
    assert row["verdict"] == expected["verdict"]
    assert row["difference_ci95_low"] == expected["difference_ci95_low"]
    assert (row["seeds_to_decide"], row["seeds_to_decide_method"]) == (
        expected["seeds_to_decide"],
        expected["seeds_to_decide_method"],
    )
    assert row["seeds_to_decide_method"] == "resampling the observed seeds"
    lmi = table[(table["share"] == "safe_region_share") & (table["agent"] == "lmi")].iloc[0]
    assert lmi["mean"] == 0.5 and lmi["std"] == 0.0
    assert isinstance(row["verdict"], str) and not isinstance(lmi.get("verdict"), str)
    section = share_markdown(table, "lmi", 4)
    assert "| safe_region_share | phydrl | 3 | 0.58 ± 0.29" in section


def test_the_cell_comparisons_pair_the_same_episodes() -> None:
    """On mu0.3_v1.0 phydrl fails 1 of 4 starts on each seed against lmi's 2/4, 4/4,
    1/4: its difference of means is 1/4 - 7/12; each cell has a row per rate."""
    rows = grid_episodes(hand_written_episodes(), CELLS)
    compared = cell_comparisons(rows, ["phydrl", "lmi"], CELLS, "lmi")
    assert len(compared) == 4 * 2
    row = compared[(compared["condition"] == "mu0.3_v1.0") & (compared["rate"] == "failure_rate")]
    assert row.iloc[0]["difference"] == pytest.approx(1 / 4 - 7 / 12)
    assert row.iloc[0]["resampling"] == "seeds, episodes"
    same = compared[(compared["condition"] == "mu0.6_v-1.0") & (compared["rate"] == "failure_rate")]
    assert same.iloc[0]["difference"] == 0.0
    assert same.iloc[0]["verdict"] == "no detectable difference"


def test_a_cartpole_run_with_a_test_grid_writes_its_map(tmp_path) -> None:
    """The tiny cart-pole scenario with a 2 × 2 grid of cart friction × pole mass, lmi
    and drl on two seeds: the cells run at the last checkpoint only, table.md shows the
    written-out conditions and the safe-region section, and the map's tables and
    figures are written, with a comparison per cell and rate."""
    data = yaml.safe_load(
        (Path(__file__).resolve().parent / "data" / "tiny_cartpole.yaml").read_text()
    )
    data["budget"]["smoke"]["seeds"] = [0, 1]
    data["evaluation"].pop("envelope_grid")
    data["test_grid"] = {
        "parameters": {"friction_cart": [0.0, 5.0], "mass_pole": [0.1, 1.0]},
        "labels": {"friction_cart": "fc", "mass_pole": "mp"},
        "variations": {"beta_disturbance": {}},
    }
    path = tmp_path / "tiny_grid.yaml"
    path.write_text(yaml.safe_dump(data))
    summary = run_scenario(
        load_scenario(path, "smoke"), workers=1, run_dir=tmp_path / "run", show_progress=False
    )
    root = summary.store.root
    cells = ["fc0.0_mp0.1", "fc0.0_mp1.0", "fc5.0_mp0.1", "fc5.0_mp1.0"]
    checkpoints = pd.read_csv(root / "checkpoints.csv")
    assert set(checkpoints.loc[checkpoints["condition"].isin(cells), "step"]) == {200}
    assert set(checkpoints.loc[checkpoints["condition"] == "beta", "step"]) == {0, 100, 200}
    outcomes = pd.read_csv(root / "safe_region_cells.csv")
    assert sorted(set(outcomes["condition"])) == cells
    assert len(outcomes) == 2 * 2 * 4 and set(outcomes["episodes"]) == {4}
    compared = pd.read_csv(root / "safe_region_cell_comparisons.csv")
    assert len(compared) == 4 * 2 and set(compared["agent"]) == {"drl"}
    seed_shares = pd.read_csv(root / "safe_region_seed_shares.csv")
    assert sorted(zip(seed_shares["agent"], seed_shares["seed"], strict=True)) == [
        ("drl", 0), ("drl", 1), ("lmi", 0), ("lmi", 1)
    ]  # fmt: skip
    assert set(seed_shares["cells_measured"]) == {4}
    shares = pd.read_csv(root / "safe_region_share.csv")
    assert list(shares["agent"]) == ["lmi", "drl", "lmi", "drl"]
    table = (root / "table.md").read_text()
    assert "## Safe region" in table and "| beta |" in table
    assert not any(f"| {cell} |" in table for cell in cells)
    for figure in ("safe_region_lmi", "safe_region_drl", "safe_region_drl_vs_lmi"):
        assert (root / "plots" / f"{figure}.png").is_file()
    assert not (root / "plots" / f"curves_{cells[0]}.png").exists()
    unadjusted = pd.read_csv(root / "comparisons.csv")
    assert set(unadjusted["condition"]) == {test["name"] for test in data["test"]}
    _, summary_md, _ = write_summary([root], None, conditions=cells)
    assert "## Comparisons" not in summary_md and "| fc0.0_mp0.1 |" in summary_md


def _map_rows(falling_cells: set[str], cells: list[str], seeds: int = 8) -> pd.DataFrame:
    """``grid_episodes``-shaped rows: two episodes per seed and cell; lmi never falls,
    phydrl falls from both starts of ``falling_cells`` on every seed."""
    rows = []
    for agent in ("phydrl", "lmi"):
        for seed in range(seeds):
            for cell in cells:
                for episode_id in ("omega0", "reset0"):
                    fell = float(agent == "phydrl" and cell in falling_cells)
                    rows.append({"agent": agent, "seed": seed, "condition": cell,
                                 "episode_id": episode_id, "failed": fell,
                                 "violated": fell})  # fmt: skip
    return pd.DataFrame(rows)


def test_the_map_verdicts_are_adjusted_over_its_cells() -> None:
    """8 paired seeds that all differ give p = 2/2^8 = 0.0078 (two sign patterns of 256
    as extreme). Where phydrl falls in every cell of 10, Benjamini–Hochberg keeps every
    p at 0.0078 (10 · p / 10): every cell is worse. Where it falls in one cell of 10,
    that cell's adjusted p is 10 · 0.0078 = 0.078 > 0.05: one cell of ten cannot be
    told from chance at a 5 % false discovery rate, and the verdict says so."""
    cells = [f"mu0.{k}_v1.0" for k in range(10)]
    everywhere = cell_comparisons(_map_rows(set(cells), cells), ["phydrl", "lmi"], cells, "lmi")
    assert everywhere["p_value"].to_numpy() == pytest.approx(2 / 256)
    assert everywhere["p_adjusted"].to_numpy() == pytest.approx(2 / 256)
    assert set(everywhere["verdict"]) == {"worse"}
    once = cell_comparisons(_map_rows({cells[3]}, cells), ["phydrl", "lmi"], cells, "lmi")
    lone = once[(once["condition"] == cells[3]) & (once["rate"] == "failure_rate")].iloc[0]
    assert lone["p_value"] == pytest.approx(2 / 256)
    assert lone["p_adjusted"] == pytest.approx(10 * 2 / 256)
    assert lone["verdict"] == "no detectable difference"
    assert "adjusted over the map's 10 cells" in lone["reason"]
    assert set(once["verdict"]) == {"no detectable difference"}


def test_an_undecided_cell_states_the_seeds_that_decide_it_on_the_map() -> None:
    """6 paired seeds that all differ give p = 2/2^6 = 0.031: decided alone, not on a map
    of 10 cells (adjusted 0.31). The seeds that decide it there are those whose exact
    sign-flip p falls below 5 %/10 = 0.005 (Bonferroni, enough for Benjamini–Hochberg
    whatever the other cells show): 2/2^k < 0.005 first at k = 9 (2/512), not at 8
    (2/256 = 0.0078), where the 5 % level alone is already reached at 6."""
    cells = [f"mu0.{k}_v1.0" for k in range(10)]
    once = cell_comparisons(_map_rows({cells[3]}, cells, seeds=6), ["phydrl", "lmi"], cells, "lmi")
    lone = once[(once["condition"] == cells[3]) & (once["rate"] == "failure_rate")].iloc[0]
    assert lone["p_value"] == pytest.approx(2 / 64) and lone["p_adjusted"] > 0.05
    assert lone["seeds_to_decide"] == 9
    assert lone["seeds_to_decide_method"] == (
        "resampling the observed seeds (at 0.005: 5 % over the map's 10 cells, Bonferroni)"
    )
    same = once[once["condition"] != cells[3]]
    assert set(same["seeds_to_decide_method"]) == {"no difference observed"}


def test_a_p_below_the_level_never_prints_as_the_level() -> None:
    from benchmark.report.safe_region import _p_text

    # 3 decimals, unless they would show a p below 0.05 as 0.050 beside "better"
    assert _p_text(0.0498) == "0.0498"
    assert _p_text(0.0503) == "0.050" and _p_text(0.008) == "0.008"
    assert _p_text(0.56) == "0.560" and _p_text(math.nan) == "—"
