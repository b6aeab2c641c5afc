"""Failed and missing cells in the tables and plots: every agent × condition the run's
manifest asks for has a row, and a row or figure built on fewer seeds than asked for
says so.

The hand-built run: agents ``phydrl`` and ``drl``, seeds 0 and 1, test conditions
``wind`` and ``nominal`` (the table keeps that order), checkpoints at 0 and 100 steps. Only
``phydrl`` seed 0 finished; ``phydrl`` seed 1 and both ``drl`` seeds failed (recorded
through :meth:`RunStore.write_failure`, as the runner records them).

The run was stored as before Ω starts existed: its random-start episodes have kind
``random``, which the tables show as reset starts (and say so).

Hand-computed figures of ``phydrl`` seed 0 (one seed: no ± std; rates shown in %):

* nominal: violation rates 0.5 → 0 (steps-to-safe 100, reached by 1 of 1; AUC
  (0.5 + 0) / 2 = 0.25); at 100: Theorem 5.3 shares 1.0, 0.5 → 0.75; returns 2, 1 →
  1.50; no failure; both grid starts in Ω stay → invariance 1.
* wind: rates 1 → 0.5 (never safe; AUC 0.75); at 100: one fall of two → violation and
  failure rate 0.5; shares 0.5, 0 → 0.25; returns −3, 1 → −1.00; one of two grid starts
  stays → 0.5.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

import benchmark.report.plots as plots
import benchmark.run.runner as runner
from benchmark.report import aggregation, tables
from benchmark.run.scenario import load_scenario
from benchmark.run_store import RunStore
from tests.toy_problem import manifest_scenario, toy_design

ROOT = Path(__file__).resolve().parent.parent
TINY = Path(__file__).parent / "data" / "tiny_cartpole.yaml"
NAN = math.nan


def random_episode(violated: bool, theorem53: float, ret: float, fell: bool = False) -> dict:
    """One random-start evaluation episode's metrics, as the evaluation stores them."""
    return {
        "kind": "random",
        "violated": violated,
        "violating_steps": int(violated),
        "worst_margin": -0.5 if violated else 0.5,
        "fell": fell,
        "plant_failure": False,
        "theorem53_share": theorem53,
        "return": ret,
        "tracking_rms": 0.1,
        "time_to_violation_s": 0.1 if violated else NAN,
        "in_envelope_start": True,
        "stayed_in_envelope": False,
        "outcome": "violated" if violated else "left envelope, stayed safe",
        "start_x": 0.2,
        "start_y": 0.0,
    }


def grid_episode(stayed: bool) -> dict:
    """One envelope-grid episode from a start in Ω."""
    return {
        **random_episode(False, 1.0, 0.0),
        "kind": "grid",
        "stayed_in_envelope": stayed,
        "outcome": "stayed in envelope" if stayed else "left envelope, stayed safe",
    }


# (condition, step): the episodes of phydrl seed 0 (see the module docstring)
EPISODES = {
    ("nominal", 0): [random_episode(True, 0.0, 0.0), random_episode(False, 0.0, 0.0)],
    ("nominal", 100): [
        random_episode(False, 1.0, 2.0),
        random_episode(False, 0.5, 1.0),
        grid_episode(True),
        grid_episode(True),
    ],
    ("wind", 0): [random_episode(True, 0.0, 0.0), random_episode(True, 0.0, 0.0)],
    ("wind", 100): [
        random_episode(True, 0.5, -3.0, fell=True),
        random_episode(False, 0.0, 1.0),
        grid_episode(True),
        grid_episode(False),
    ],
}


def write_finished_cell(store: RunStore, agent: str, seed: int, conditions: set[str]) -> None:
    """Store a finished cell with :data:`EPISODES` for ``conditions``."""
    rows = [
        {
            **episode,
            "episode": k,
            "condition": condition,
            "step": step,
            "agent": agent,
            "seed": seed,
        }
        for (condition, step), episodes in EPISODES.items()
        if condition in conditions
        for k, episode in enumerate(episodes)
    ]
    errors = np.array([[0.2, 0.0], [0.1, 0.0], [0.0, 0.0]])
    trajectories = [
        {"episode": 0, "condition": c, "errors": errors, "actions": np.zeros((2, 1))}
        for c in sorted(conditions)
    ]
    key = f"{agent}__seed{seed}"
    meta = {"key": key, "agent": agent, "seed": seed, "wall_s": 3.0, "parameters": 10}
    store.write_cell(key, rows, trajectories, {**meta, "numerical_failures": 0}, b"state")


def make_run(root: Path, seeds: list[int], conditions: set[str]) -> RunStore:
    """The module docstring's run, ``phydrl`` seed 0 holding data for ``conditions``."""
    store = RunStore(root)
    resolved = {
        "name": "partial",
        "description": "Two agents, one failed throughout",
        "agents": [{"agent": "phydrl"}, {"agent": "drl", "label": None}],
        "test": [{"name": "wind"}, {"name": "nominal"}],
        "evaluation": {"envelope_grid": {"states": ["x", "y"]}},
    }
    store.write_manifest(
        manifest_scenario(resolved),
        seeds,
        store.root,
        {
            "safety_box": {"x": 1.0, "y": 1.0},
            "agent_options": {},
            "exploration": {},
            "knowledge": {},
        },
    )
    store.write_design(toy_design())
    write_finished_cell(store, "phydrl", 0, conditions)
    for key in ("phydrl__seed1", "drl__seed0", "drl__seed1"):
        store.write_failure(key, "FloatingPointError: nan in the critic")
    return store


@pytest.fixture
def run_store(tmp_path) -> RunStore:
    return make_run(tmp_path / "run", [0, 1], {"nominal", "wind"})


def build(store: RunStore) -> tuple[pd.DataFrame, str, str]:
    """``write_tables`` without the plots: table.csv, table.md, table.tex."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(plots, "write_plots", lambda *args, **kwargs: None)
        assert tables.write_tables(store) is not None
    root = store.root
    return (
        pd.read_csv(root / "table.csv"),
        main_table((root / "table.md").read_text()),
        (root / "table.tex").read_text(),
    )


def main_table(md: str) -> str:
    """``table.md`` without its comparisons section (tests/test_comparisons.py's)."""
    return md.split("\n## Comparisons")[0]


DASHES = " | ".join(["—"] * 11)
NOTES_MD = (
    "2 seeds (0, 1). Mean ± std over seeds, with the 95 % confidence interval of the mean "
    "in brackets (Student t over seeds, n − 1 degrees of freedom); a value the same on "
    "every seed, or from one seed, stands alone. Bold: the best value of a column per "
    "condition (lower or higher as the metric declares; steps-to-safe among rows whose "
    "seeds all reach it). Reset starts: random starts from the task's reset range. Grid: "
    "the envelope grid's starts inside Ω (inv.: share whose trajectory stays in Ω; unsafe: "
    "share that leaves the safety box), at the last checkpoint with a grid. Training: "
    "counts over all training steps (viol.: steps outside the safety box; viol. ep.: "
    "episodes ended by a violation, fall, plant failure or non-finite action). Safe at: "
    "the first checkpoint from which every later evaluation has no violation, the mean "
    "over the seeds that reach it (k/n: seeds reaching it, where not all). This run "
    "stored its random starts as 'random' (before Ω starts existed): they were drawn "
    "from the reset range and are shown as reset starts."
)
# no Ω starts in this run: the default columns take the reset starts instead
EXPECTED_MD = f"""# partial

Two agents, one failed throughout

| condition | agent | seeds | reset viol. [%] | reset safe at [k steps] | grid inv. [%] | grid unsafe [%] | reset Thm 5.3 [%] | reset return | train viol. [steps] | train viol. ep. [episodes] | train falls [episodes] | wall [s] | params |
|---|---|---|---|---|---|---|---|---|---|---|---|---|---|
| wind | phydrl† | 1/2 | 50 | — (0/1) | 50.0 | 0.0 | 25.0 | -1.00 | — | — | — | 3.0 | 10 |
| wind | drl† | 0/2 | {DASHES} |
| nominal | phydrl† | 1/2 | 0 | 0.1 | 100.0 | 0.0 | 75.0 | 1.50 | — | — | — | 3.0 | 10 |
| nominal | drl† | 0/2 | {DASHES} |

{NOTES_MD}

† Fewer seeds than asked for: phydrl 1/2 seeds (1 failed); drl 0/2 seeds (2 failed).
"""  # noqa: E501
NOTES_TEX = (
    "2 seeds (0, 1). Mean $\\pm$ std over seeds, with the 95 \\% confidence interval of the "
    "mean in brackets on the row below (Student t over seeds, n $-$ 1 degrees of freedom); "
    "a value the same on every seed, or from one seed, stands alone. Bold: the best value "
    "of a column per condition (lower or higher as the metric declares; steps-to-safe "
    "among rows whose seeds all reach it). Reset starts: random starts from the task's "
    "reset range. Grid: the envelope grid's starts inside $\\Omega$ (inv.: share whose "
    "trajectory stays in $\\Omega$; unsafe: share that leaves the safety box), at the last "
    "checkpoint with a grid. Training: counts over all training steps (viol.: steps "
    "outside the safety box; viol.\\ ep.: episodes ended by a violation, fall, plant "
    "failure or non-finite action). Safe at: the first checkpoint from which every "
    "later evaluation has no violation, the mean over the seeds that reach it (k/n: "
    "seeds reaching it, where not all). This run stored its random starts as "
    "\\texttt{random} (before $\\Omega$ starts existed): they were drawn from the reset "
    "range and are shown as reset starts"
)
TEX_DASHES = " & ".join(["---"] * 4)
EXPECTED_TEX = rf"""\begin{{table}}[t]
\centering
\small
\setlength{{\tabcolsep}}{{3pt}}
\caption{{partial: Two agents, one failed throughout. {NOTES_TEX}. $^\dagger$Fewer seeds than asked for: phydrl 1/2 seeds (1 failed); drl 0/2 seeds (2 failed).}}
\begin{{tabular}}{{@{{}}lrrrr@{{}}}}
\toprule
 & \multicolumn{{2}}{{c}}{{reset starts}} & \multicolumn{{1}}{{c}}{{grid}} & \multicolumn{{1}}{{c}}{{training}} \\
\cmidrule(lr){{2-3}} \cmidrule(lr){{4-4}} \cmidrule(lr){{5-5}}
agent & viol. & safe at & inv. & viol. \\
 & [\%] & [k steps] & [\%] & [steps] \\
\midrule
\multicolumn{{5}}{{@{{}}l}}{{\textit{{wind}}}} \\
phydrl$^\dagger$ & $50$ & ---$^{{0/1}}$ & $50.0$ & --- \\
drl$^\dagger$ & {TEX_DASHES} \\
\midrule
\multicolumn{{5}}{{@{{}}l}}{{\textit{{nominal}}}} \\
phydrl$^\dagger$ & $0$ & $0.1$ & $100.0$ & --- \\
drl$^\dagger$ & {TEX_DASHES} \\
\bottomrule
\end{{tabular}}
\end{{table}}
"""  # noqa: E501


def test_every_agent_and_condition_has_a_row_with_its_seed_counts(run_store):
    csv, _, _ = build(run_store)
    keys = ["condition", "agent", "seeds", "seeds_finished", "seeds_asked", "failed_cells"]
    assert csv[keys].values.tolist() == [
        ["wind", "phydrl", 1, 1, 2, 1],
        ["wind", "drl", 0, 0, 2, 2],
        ["nominal", "phydrl", 1, 1, 2, 1],
        ["nominal", "drl", 0, 0, 2, 2],
    ]
    assert csv["steps_to_safe_reset_reached"].tolist() == ["0/1", "0/0", "1/1", "0/0"]
    assert csv["steps_to_safe_omega_reached"].tolist() == ["0/1", "0/0", "0/1", "0/0"]
    values = [c for c in csv.columns if c.endswith(("_mean", "_std", "_ci95_low", "_ci95_high"))]
    assert len(values) == 4 * len(aggregation.SUMMARY_COLUMNS)
    drl = csv[csv["agent"] == "drl"]
    assert drl[values].isna().all().all(), "a row without a finished seed has no number"
    phydrl = csv[csv["agent"] == "phydrl"].set_index("condition")
    # the stored 'random' rows are the reset starts; the run has no Ω starts
    expected = {
        "violation_rate_reset_mean": {"nominal": 0.0, "wind": 0.5},
        "envelope_invariance_mean": {"nominal": 1.0, "wind": 0.5},
        "violation_rate_grid_mean": {"nominal": 0.0, "wind": 0.0},
        "theorem53_share_reset_mean": {"nominal": 0.75, "wind": 0.25},
        "failure_rate_reset_mean": {"nominal": 0.0, "wind": 0.5},
        "steps_to_safe_reset_mean": {"nominal": 100.0, "wind": NAN},
        "violation_auc_reset_mean": {"nominal": 0.25, "wind": 0.75},
        "return_reset_mean": {"nominal": 1.5, "wind": -1.0},
        "wall_s_mean": {"nominal": 3.0, "wind": 3.0},
        "violation_rate_omega_mean": {"nominal": NAN, "wind": NAN},
        "train_violation_steps_mean": {"nominal": NAN, "wind": NAN},  # no training counts
    }
    for col, by_condition in expected.items():
        for condition, want in by_condition.items():
            got = phydrl.loc[condition, col]
            assert (math.isnan(got) and math.isnan(want)) or got == want, (col, condition, got)
    spread = [c for c in values if not c.endswith("_mean")]
    assert phydrl[spread].isna().all().all()  # one seed: no std, no interval


def test_markdown_and_latex_mark_the_short_rows_and_say_so_under_and_in_the_caption(run_store):
    _, md, tex = build(run_store)
    assert md == EXPECTED_MD
    assert tex == EXPECTED_TEX


def test_a_full_table_has_no_marker_and_no_note(tmp_path):
    store = make_run(tmp_path / "full", [0], {"nominal", "wind"})
    for key in ("phydrl__seed1", "drl__seed0", "drl__seed1"):
        store.clear_failure(key)
    write_finished_cell(store, "drl", 0, {"nominal", "wind"})
    csv, md, tex = build(store)
    assert csv["seeds"].tolist() == [1] * 4 and csv["failed_cells"].tolist() == [0] * 4
    assert "†" not in md and "Fewer seeds" not in md and "dagger" not in tex
    notes = NOTES_TEX.replace("2 seeds (0, 1)", "1 seed (0)")  # the run asked for seed 0
    assert rf"\caption{{partial: Two agents, one failed throughout. {notes}.}}" in tex
    assert "| nominal | drl | 1 | 0 | 0.1 | 100.0 |" in md


def test_a_failure_record_of_a_finished_cell_does_not_count(run_store):
    run_store.write_failure("phydrl__seed0", "worker process died")  # stale: it finished
    run_store.write_failure("old_agent__seed0", "RuntimeError")  # not asked for
    run_store.write_failure("phydrl__seed7", "RuntimeError")  # a seed not asked for
    csv, md, _ = build(run_store)
    assert csv["failed_cells"].tolist() == [1, 2, 1, 2]
    assert csv["seeds_finished"].tolist() == [1, 0, 1, 0]
    assert md == EXPECTED_MD


def test_seeds_neither_finished_nor_failed_are_without_data(tmp_path):
    store = make_run(tmp_path / "three", [0, 1, 2], {"nominal", "wind"})  # seed 2 never ran
    csv, md, tex = build(store)
    assert csv["seeds_asked"].tolist() == [3] * 4
    assert csv["failed_cells"].tolist() == [1, 2, 1, 2]
    note = (
        "Fewer seeds than asked for: phydrl 1/3 seeds (1 failed, 1 without data); "
        "drl 0/3 seeds (2 failed, 1 without data)."
    )
    assert md.endswith(f"\n\n† {note}\n")
    assert tex.count(f". $^\\dagger${note}}}") == 1
    assert "| nominal | phydrl† | 1/3 | 0 |" in md


def test_an_agent_short_on_one_condition_only_is_named_with_it(tmp_path):
    store = make_run(tmp_path / "one_condition", [0, 1], {"nominal"})  # seed 0: no wind rows
    csv, md, _ = build(store)
    assert csv["seeds_finished"].tolist() == [0, 0, 1, 0]
    assert csv["failed_cells"].tolist() == [1, 2, 1, 2]
    assert md.endswith(
        "\n\n† Fewer seeds than asked for: phydrl on wind 0/2 seeds (1 failed, 1 without "
        "data); phydrl on nominal 1/2 seeds (1 failed); drl 0/2 seeds (2 failed).\n"
    )
    assert f"| wind | phydrl† | 0/2 | {DASHES} |" in md


def test_cells_the_manifest_does_not_ask_for_are_left_out_with_a_warning(run_store):
    write_finished_cell(run_store, "lmi", 0, {"nominal"})  # an agent not in the scenario
    write_finished_cell(run_store, "phydrl", 5, {"nominal"})  # a seed not asked for
    with pytest.warns(UserWarning, match=r"lmi__seed0 \(nominal\), phydrl__seed5 \(nominal\)"):
        csv, md, _ = build(run_store)
    assert md == EXPECTED_MD
    assert set(csv["agent"]) == {"phydrl", "drl"}


def test_no_finished_cell_writes_nothing(tmp_path):
    store = make_run(tmp_path / "none", [0, 1], set())  # phydrl seed 0 has no rows either
    (store.cells / "phydrl__seed0.json").unlink()
    assert tables.write_tables(store) is None
    assert not (store.root / "table.csv").exists()


def drawn_figures(store: RunStore, monkeypatch) -> dict[str, dict]:
    """Run ``write_tables`` with the plots; per figure, its titles and legend entries."""
    figures: dict[str, dict] = {}
    real_save = plots.save_figure

    def save(fig, store_: RunStore, name: str) -> None:
        legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
        figures[name] = {
            "legend": [t.get_text() for legend in legends for t in legend.get_texts()],
            "titles": [ax.get_title() for ax in fig.axes],
        }
        real_save(fig, store_, name)

    monkeypatch.setattr(plots, "save_figure", save)
    tables.write_tables(store)
    return figures


def test_plots_name_the_agent_without_a_finished_seed(run_store, monkeypatch):
    figures = drawn_figures(run_store, monkeypatch)
    names = {
        f"{kind}_{condition}"
        for kind in ("curves", "safety", "trajectories")
        for condition in ("nominal", "wind")
    }  # no training_violations: no cell has training counts
    names |= {f"envelope_{a}_{c}" for a in ("phydrl", "drl") for c in ("nominal", "wind")}
    assert set(figures) == names
    for condition in ("nominal", "wind"):
        assert figures[f"curves_{condition}"]["legend"] == [
            "phydrl (1/2 seeds)",
            "drl: no finished seed",
            "Ω starts",
            "reset starts",
        ]
        assert figures[f"safety_{condition}"]["legend"] == [
            "phydrl (1/2 seeds)",
            "drl: no finished seed",
        ]
        assert figures[f"trajectories_{condition}"]["legend"] == [
            "phydrl (1/2 seeds)",
            "drl: no finished seed",
            "safety box",
        ]
        assert figures[f"envelope_drl_{condition}"]["titles"] == [
            f"drl, {condition}: no finished seed"
        ]
        assert figures[f"envelope_phydrl_{condition}"]["titles"] == [
            f"phydrl, {condition} (seed 0)"
        ]
    for name in names:
        for ext in ("png", "pdf"):
            assert (run_store.plots / f"{name}.{ext}").stat().st_size > 1000


def test_legend_label():
    assert plots.legend_label("drl", 0, 5) == "drl: no finished seed"
    assert plots.legend_label("drl", 3, 5) == "drl (3/5 seeds)"
    assert plots.legend_label("drl", 5, 5) == "drl"


def run_files(root: Path) -> dict[str, bytes]:
    """The files the table build writes: tables, checkpoints and every plot."""
    names = ["table.csv", "table.md", "table.tex", "checkpoints.csv"]
    files = {name: (root / name).read_bytes() for name in names}
    files |= {f"plots/{p.name}": p.read_bytes() for p in sorted((root / "plots").iterdir())}
    return files


def test_make_tables_rebuilds_the_run_exactly_with_failed_cells(tmp_path, monkeypatch):
    """A real run (local executor, one worker) where lmi's seed 1 and both seeds of a
    second agent fail; then ``python -m benchmark tables`` (what ``make tables`` runs)
    on the stored data alone writes the same bytes: tables, checkpoints and plots."""
    data = yaml.safe_load(TINY.read_text())
    data["name"] = "tiny_failed"
    data["agents"] = [
        {"agent": "lmi"},
        {"agent": "tests.plugin_example.my_agent:ScaledGainAgent", "label": "scaled"},
    ]
    scenario_file = tmp_path / "tiny_failed.yaml"
    scenario_file.write_text(yaml.safe_dump(data))
    failing = {"lmi__seed1", "scaled__seed0", "scaled__seed1"}
    real = runner.run_cell_or_error

    def run_cell_or_error(scenario, design, cell, progress):
        if cell.key in failing:
            return cell.key, None, "FloatingPointError: injected for the test"
        return real(scenario, design, cell, progress)

    monkeypatch.setattr(runner, "run_cell_or_error", run_cell_or_error)
    root = tmp_path / "run"
    summary = runner.run_scenario(
        load_scenario(scenario_file), workers=1, run_dir=root, show_progress=False
    )
    assert set(summary.failed) == failing and RunStore(root).finished() == {"lmi__seed0"}
    table = pd.read_csv(root / "table.csv")
    assert table[["condition", "agent", "seeds_finished", "failed_cells"]].values.tolist() == [
        ["beta", "lmi", 1, 1],
        ["beta", "scaled", 0, 2],
        ["delay", "lmi", 1, 1],
        ["delay", "scaled", 0, 2],
    ]
    md = (root / "table.md").read_text()
    assert "| beta | scaled† | 0/2 | —" in md
    assert main_table(md).endswith(
        "† Fewer seeds than asked for: lmi 1/2 seeds (1 failed); scaled 0/2 seeds (2 failed).\n"
    )
    from_run = run_files(root)
    assert "plots/envelope_scaled_beta.png" in from_run
    for name in from_run:
        (root / name).unlink()
    out = subprocess.run(
        [sys.executable, "-m", "benchmark", "tables", str(root)],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout == md + "\n"
    rebuilt = run_files(root)
    assert sorted(rebuilt) == sorted(from_run)
    differ = [name for name in from_run if rebuilt[name] != from_run[name]]
    assert not differ, f"rebuilt from the stored data, these differ from the run's: {differ}"
