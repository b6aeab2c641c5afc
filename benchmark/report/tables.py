"""Results tables for papers, rebuilt from a run's stored episodes alone.

Aggregation, in three steps:

1. per cell (agent × seed), condition and checkpoint: rates and means over the random
   evaluation episodes; the envelope-invariance rate over the grid starts that lie in Ω;
2. per cell and condition over checkpoints: steps-to-safe and the area under the
   violation-rate curve; the final checkpoint's figures are the cell's result;
3. per agent and condition over seeds: mean ± std (and the number of seeds).

What the run asked for is its manifest's (:class:`Plan`): ``table.csv`` has one row for
every agent × test condition of the scenario, also where a cell failed or has not run.
``seeds_finished`` of ``seeds_asked`` seeds stand behind a row (``seeds`` is the same
number); ``failed_cells`` counts the seeds whose cell failed. ``table.md`` and
``table.tex`` (booktabs) show the same rows with mean ± std; a row built on fewer seeds
than asked for has ``n/N`` seeds and a dagger, and a note says which (a line under the
Markdown table, the end of the LaTeX caption); a row without a finished seed shows "—".
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable
from dataclasses import dataclass

import pandas as pd

from benchmark.report.metrics import steps_to_safe, violation_auc
from benchmark.report.results import RunStore, atomic_write, write_text

CHECKPOINT_METRICS = {
    "violation_rate": ("violated", "mean"),
    "violating_steps": ("violating_steps", "mean"),
    "worst_margin": ("worst_margin", "min"),
    "failure_rate": ("failed", "mean"),
    "plant_failure_rate": ("plant_failure", "mean"),
    "theorem53_share": ("theorem53_share", "mean"),
    "return": ("return", "mean"),
    "tracking_rms": ("tracking_rms", "mean"),
    "time_to_violation_s": ("time_to_violation_s", "mean"),
}

SUMMARY_COLUMNS = [
    "violation_rate",
    "violating_steps",
    "worst_margin",
    "envelope_invariance",
    "theorem53_share",
    "failure_rate",
    "plant_failure_rate",
    "steps_to_safe",
    "violation_auc",
    "return",
    "tracking_rms",
    "time_to_violation_s",
    "wall_s",
    "parameters",
    "numerical_failures",
]

DISPLAY = [
    ("violation_rate", "viol. rate", 3),
    ("envelope_invariance", "env. inv.", 3),
    ("theorem53_share", "Thm 5.3", 3),
    ("failure_rate", "fail rate", 3),
    ("steps_to_safe", "steps to safe", 0),
    ("violation_auc", "viol. AUC", 3),
    ("return", "return", 2),
    ("wall_s", "wall [s]", 1),
    ("parameters", "params", 0),
]


DAGGER_MD, DAGGER_TEX = "†", r"$^\dagger$"


@dataclass(frozen=True)
class Plan:
    """What a run asked for, from its manifest: the agents (by label, in the scenario's
    order), the test conditions and the seeds."""

    agents: tuple[str, ...]
    conditions: tuple[str, ...]
    seeds: tuple[int, ...]

    @classmethod
    def of(cls, manifest: dict) -> Plan:
        """The plan of a run's ``manifest.json``."""
        scenario = manifest["scenario"]
        return cls(
            agents=tuple(a.get("label") or a["agent"] for a in scenario["agents"]),
            conditions=tuple(t["name"] for t in scenario["test"]),
            seeds=tuple(int(s) for s in manifest["seeds"]),
        )


def cell_key(agent: str, seed: int) -> str:
    """A cell's key in the store, as the runner names it (``run.training.Cell.key``)."""
    return f"{agent}__seed{seed}"


def planned_episodes(episodes: pd.DataFrame, plan: Plan) -> pd.DataFrame:
    """The episodes of the agents, seeds and conditions ``plan`` asks for; any others
    (cells of another scenario left in a reused run folder) are left out, with a warning."""
    if episodes.empty:
        return episodes
    keep = (
        episodes["agent"].isin(plan.agents)
        & episodes["seed"].isin(plan.seeds)
        & episodes["condition"].isin(plan.conditions)
    )
    if not keep.all():
        dropped = episodes.loc[~keep, ["agent", "seed", "condition"]].drop_duplicates()
        names = [f"{cell_key(a, s)} ({c})" for a, s, c in dropped.itertuples(index=False)]
        warnings.warn(
            "left out of the tables, not asked for by the run's manifest: " + ", ".join(names),
            stacklevel=2,
        )
    return episodes[keep]


def checkpoint_table(episodes: pd.DataFrame) -> pd.DataFrame:
    """Step 1: one row per agent, seed, condition and checkpoint."""
    random = episodes[episodes["kind"] == "random"].copy()
    random["failed"] = random["fell"] | random["plant_failure"]
    keys = ["agent", "seed", "condition", "step"]
    named = {
        name: pd.NamedAgg(column=col, aggfunc=fn) for name, (col, fn) in CHECKPOINT_METRICS.items()
    }
    table = random.groupby(keys, sort=True).agg(**named).reset_index()
    grid = episodes[(episodes["kind"] == "grid") & episodes["in_envelope_start"]]
    if len(grid):
        inv = grid.groupby(keys)["stayed_in_envelope"].mean().rename("envelope_invariance")
        table = table.merge(inv.reset_index(), on=keys, how="left")
    else:
        table["envelope_invariance"] = math.nan
    return table


def cell_table(checkpoints: pd.DataFrame, meta: list[dict]) -> pd.DataFrame:
    """Step 2: one row per agent, seed and condition, from the final checkpoint, with
    the sample-efficiency figures over all checkpoints."""
    rows = []
    by_key = {(m["agent"], m["seed"]): m for m in meta}
    for (agent, seed, _condition), group in checkpoints.groupby(["agent", "seed", "condition"]):
        group = group.sort_values("step")
        final = group.iloc[-1].to_dict()
        steps, rates = group["step"].to_numpy(), group["violation_rate"].to_numpy()
        grids = group["envelope_invariance"].dropna()
        info = by_key.get((agent, seed), {})
        final.update(
            steps_to_safe=steps_to_safe(steps, rates),
            violation_auc=violation_auc(steps, rates),
            envelope_invariance=float(grids.iloc[-1]) if len(grids) else math.nan,
            wall_s=info.get("wall_s", math.nan),
            parameters=info.get("parameters", math.nan),
            numerical_failures=info.get("numerical_failures", math.nan),
        )
        rows.append(final)
    return pd.DataFrame(rows)


def summary_table(
    cells: pd.DataFrame, scenario: str, plan: Plan, failed: Iterable[str]
) -> pd.DataFrame:
    """Step 3: one row per agent and condition of ``plan`` (conditions sorted, agents in
    the plan's order), mean and std over the finished seeds; ``failed`` are the keys of
    the recorded cell failures (a cell with data for the condition counts as finished)."""
    failed = set(failed)
    rows = []
    for condition in sorted(plan.conditions):
        for agent in plan.agents:
            group = cells[(cells["agent"] == agent) & (cells["condition"] == condition)]
            finished = set(group["seed"])
            failures = [s for s in plan.seeds if s not in finished and cell_key(agent, s) in failed]
            row = {
                "scenario": scenario,
                "condition": condition,
                "agent": agent,
                "seeds": len(group),
                "seeds_finished": len(group),
                "seeds_asked": len(plan.seeds),
                "failed_cells": len(failures),
            }
            for col in SUMMARY_COLUMNS:
                values = group[col].astype(float)
                row[f"{col}_mean"] = float(values.mean()) if values.notna().any() else math.nan
                n = values.notna().sum()
                row[f"{col}_std"] = float(values.std(ddof=1)) if n > 1 else math.nan
            reached = group["steps_to_safe"].notna()
            row["steps_to_safe_reached"] = f"{int(reached.sum())}/{len(group)}"
            rows.append(row)
    return pd.DataFrame(rows)


def shortfall_note(table: pd.DataFrame) -> str | None:
    """One sentence naming the rows built on fewer seeds than asked for, or None.

    An agent whose rows all stand on the same seeds is named once, else each of its
    short rows with its condition."""
    short = table["seeds_finished"] < table["seeds_asked"]
    if not short.any():
        return None
    entries = []
    for agent in dict.fromkeys(table.loc[short, "agent"]):
        rows = table[table["agent"] == agent]
        counts = rows[["seeds_finished", "seeds_asked", "failed_cells"]].drop_duplicates()
        if len(counts) == 1:
            entries.append(f"{agent} {_seeds_text(rows.iloc[0])}")
        else:
            entries += [
                f"{agent} on {r['condition']} {_seeds_text(r)}"
                for _, r in rows[short[rows.index]].iterrows()
            ]
    return "Fewer seeds than asked for: " + "; ".join(entries) + "."


def _seeds_text(row: pd.Series) -> str:
    """``1/2 seeds (1 failed)``: finished of asked, and why the others are missing."""
    finished, asked, failed = (
        int(row[k]) for k in ("seeds_finished", "seeds_asked", "failed_cells")
    )
    reasons = [f"{failed} failed"] if failed else []
    if asked - finished - failed:
        reasons.append(f"{asked - finished - failed} without data")
    return f"{finished}/{asked} seeds ({', '.join(reasons)})"


def _seeds_cell(row: pd.Series) -> str:
    """The seeds column: ``n`` when all seeds asked for finished, else ``n/N``."""
    finished = row["seeds_finished"]
    return f"{finished}/{row['seeds_asked']}" if _is_short(row) else str(finished)


def _is_short(row: pd.Series) -> bool:
    return row["seeds_finished"] < row["seeds_asked"]


def _cell(mean: float, std: float, digits: int) -> str:
    if math.isnan(mean):
        return "—"
    text = f"{mean:.{digits}f}"
    if not math.isnan(std):
        text += f" ± {std:.{digits}f}"
    return text


def _values(row: pd.Series) -> list[str]:
    """The displayed metric cells of a row ("—" throughout without a finished seed)."""
    if row["seeds_finished"] == 0:
        return ["—"] * len(DISPLAY)
    return [_cell(row[f"{col}_mean"], row[f"{col}_std"], digits) for col, _, digits in DISPLAY]


def to_markdown(table: pd.DataFrame) -> str:
    """The rows as a Markdown table, with the shortfall note under it."""
    header = ["condition", "agent", "seeds", *[label for _, label, _ in DISPLAY]]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    steps_at = [col for col, _, _ in DISPLAY].index("steps_to_safe")
    for _, r in table.iterrows():
        agent = str(r["agent"]) + (DAGGER_MD if _is_short(r) else "")
        values = _values(r)
        if r["seeds_finished"]:
            values[steps_at] += f" ({r['steps_to_safe_reached']})"
        cells = [str(r["condition"]), agent, _seeds_cell(r), *values]
        lines.append("| " + " | ".join(cells) + " |")
    note = shortfall_note(table)
    if note is not None:
        lines += ["", f"{DAGGER_MD} {note}"]
    return "\n".join(lines) + "\n"


def _tex_escape(text: str) -> str:
    for a, b in (
        ("\\", r"\textbackslash{}"),
        ("_", r"\_"),
        ("%", r"\%"),
        ("&", r"\&"),
        ("#", r"\#"),
    ):
        text = text.replace(a, b)
    return text


def to_latex(table: pd.DataFrame, caption: str) -> str:
    """The rows as a booktabs table; the caption ends with the shortfall note."""
    cols = ["condition", "agent", "seeds", *[label for _, label, _ in DISPLAY]]
    caption = _tex_escape(caption)
    note = shortfall_note(table)
    if note is not None:
        caption = f"{caption.rstrip('.')}. {DAGGER_TEX}{_tex_escape(note)}"
    lines = [
        r"\begin{table}[t]",
        r"\centering",
        rf"\caption{{{caption}}}",
        r"\begin{tabular}{ll" + "r" * (len(cols) - 2) + "}",
        r"\toprule",
        " & ".join(_tex_escape(c) for c in cols) + r" \\",
        r"\midrule",
    ]
    for _, r in table.iterrows():
        agent = _tex_escape(str(r["agent"])) + (DAGGER_TEX if _is_short(r) else "")
        values = [v.replace("±", r"$\pm$") for v in _values(r)]
        cells = [_tex_escape(str(r["condition"])), agent, _seeds_cell(r), *values]
        lines.append(" & ".join(cells) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    return "\n".join(lines) + "\n"


def write_tables(store: RunStore) -> pd.DataFrame | None:
    """Rebuild ``table.{csv,md,tex}`` and the plots from the stored cells and the
    manifest alone; None (nothing written) if no cell the manifest asks for finished."""
    manifest = store.manifest()
    scenario = manifest["scenario"]
    plan = Plan.of(manifest)
    episodes = planned_episodes(store.episodes(), plan)
    if episodes.empty:
        return None
    checkpoints = checkpoint_table(episodes)
    cells = cell_table(checkpoints, store.cell_meta())
    table = summary_table(cells, scenario["name"], plan, store.failures())
    atomic_write(store.root / "table.csv", lambda tmp: table.to_csv(tmp, index=False))
    atomic_write(store.root / "checkpoints.csv", lambda tmp: checkpoints.to_csv(tmp, index=False))
    write_text(
        store.root / "table.md",
        f"# {scenario['name']}\n\n{scenario['description']}\n\n" + to_markdown(table),
    )
    write_text(
        store.root / "table.tex", to_latex(table, f"{scenario['name']}: {scenario['description']}")
    )
    from benchmark.report.plots import write_plots

    write_plots(store, episodes, checkpoints, plan.agents, plan.conditions, plan.seeds)
    return table
