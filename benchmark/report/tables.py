"""Results tables for papers, rebuilt from a run's stored episodes alone.

Aggregation, in three steps:

1. per cell (agent × seed), condition and checkpoint: rates and means over each random
   evaluation kind's episodes (``omega``: starts in Ω; ``reset``: starts from the reset
   range; an older run's ``random`` rows are its ``reset`` ones), suffixed by the kind;
   over the grid starts that lie in Ω, the envelope invariance and the unsafe share;
2. per cell and condition over checkpoints: steps-to-safe and the area under the
   violation-rate curve of each kind; the final checkpoint's figures (the grid's: the
   last checkpoint with a grid) are the cell's result; the training-time safety counts
   of the cell's summary (:func:`benchmark.report.metrics.training_safety`);
3. per agent and condition over seeds: mean, std and the 95 % Student-t confidence
   interval (:func:`benchmark.report.metrics.seed_statistics`).

What the run asked for is its manifest's (:class:`Plan`): ``table.csv`` has one row for
every agent × test condition of the scenario (conditions and agents in the scenario's
order), also where a cell failed or has not run, and a column for every metric of
:data:`benchmark.report.metrics.METRICS` (``<key>_mean``, ``_std``, ``_ci95_low``,
``_ci95_high``). ``seeds_finished`` of ``seeds_asked`` seeds stand behind a row
(``seeds`` is the same number); ``failed_cells`` counts the seeds whose cell failed.

``table.md`` and ``table.tex`` (booktabs) show chosen columns (:data:`MARKDOWN_COLUMNS`,
and the compact :data:`LATEX_COLUMNS`, by default) and conditions: mean ± std with the
interval in brackets (a constant without either), the best value of each column and
condition in bold (the direction each metric declares), headers grouped by evaluation
kind with units, and the seeds, budget and kinds in the caption. A row built on fewer
seeds than asked for has a dagger (and ``n/N`` seeds in Markdown), and a note says which
(a line under the Markdown table, the end of the LaTeX caption); a row without a
finished seed shows "—". :func:`write_summary` puts chosen rows of several runs into one
table.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import pandas as pd

from benchmark.errors import UserInputError
from benchmark.report.certificates import with_certificates
from benchmark.report.formats import GROUPS, display_format, metric_header
from benchmark.report.metrics import (
    AGENT_METRICS,
    AGENT_TRAINING_COUNTS,
    EVALUATION_KINDS,
    LEGACY_KINDS,
    METRICS,
    RANDOM_KINDS,
    episode_failed,
    seed_statistics,
    steps_to_safe,
    training_safety,
    violation_auc,
)
from benchmark.report.results import RunStore, atomic_write, write_text

KEYS = ["agent", "seed", "condition", "step"]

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
"""Per random kind: the checkpoint table's column ``<name>_<kind>`` from the episodes'
column, by the aggregation."""
AGENT_CHECKPOINT_METRICS = {stem: (stem, "mean") for stem, *_ in AGENT_METRICS}
"""Per random kind, the same for the agents' own figures: NaN for episodes (or whole
runs) of agents that report none."""
GRID_METRICS = {
    "envelope_invariance": ("stayed_in_envelope", "mean"),
    "violation_rate_grid": ("violated", "mean"),
}
"""Over the grid starts in Ω: the checkpoint table's column from the episodes' column."""

SUMMARY_COLUMNS = list(METRICS)
STATISTICS = ("mean", "std", "ci95_low", "ci95_high")

MARKDOWN_COLUMNS = (
    "violation_rate_omega",
    "steps_to_safe_omega",
    "violation_rate_reset",
    "envelope_invariance",
    "violation_rate_grid",
    "theorem53_share_omega",
    "return_omega",
    "train_violation_steps",
    "train_violation_episodes",
    "train_falls",
    "wall_s",
    "parameters",
)
"""The Markdown table's default columns (and the agents' own figures where some agent
reports them: :func:`with_agent_figures`)."""
LATEX_COLUMNS = (
    "violation_rate_omega",
    "steps_to_safe_omega",
    "envelope_invariance",
    "train_violation_steps",
)
"""The compact LaTeX table's default columns: with the agent (and, for several
conditions, a heading row per condition), it fits a 3.3 in column at ``\\small``."""

DAGGER_MD, DAGGER_TEX = "†", r"$^\dagger$"
MISSING_MD, MISSING_TEX = "—", "---"


KIND_NOTES = {
    "omega": (
        "Ω starts: random starts drawn uniformly inside Ω = {s : sᵀPs ≤ 1} within the reset range",
        r"$\Omega$ starts: random starts drawn uniformly inside "
        r"$\Omega = \{s : s^\top P s \le 1\}$ within the reset range",
    ),
    "reset": (
        "Reset starts: random starts from the task's reset range",
        "Reset starts: random starts from the task's reset range",
    ),
    "grid": (
        "Grid: the envelope grid's starts inside Ω (inv.: share whose trajectory stays "
        "in Ω; unsafe: share that leaves the safety box), at the last checkpoint with a grid",
        r"Grid: the envelope grid's starts inside $\Omega$ (inv.: share whose trajectory "
        r"stays in $\Omega$; unsafe: share that leaves the safety box), at the last "
        "checkpoint with a grid",
    ),
    "training": (
        "Training: counts over all training steps (viol.: steps outside the safety box; "
        "viol. ep.: episodes ended by a violation, fall, plant failure or non-finite action)",
        "Training: counts over all training steps (viol.: steps outside the safety box; "
        "viol.\\ ep.: episodes ended by a violation, fall, plant failure or non-finite "
        "action)",
    ),
}
LEGACY_NOTE = (
    "This run stored its random starts as 'random' (before Ω starts existed): they were "
    "drawn from the reset range and are shown as reset starts"
)


@dataclass(frozen=True)
class Plan:
    """What a run asked for, from its manifest: the agents (by label, in the scenario's
    order), the test conditions (in the scenario's order) and the seeds."""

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


def current_kinds(episodes: pd.DataFrame) -> pd.DataFrame:
    """The episodes with an older run's kinds renamed to what they are (``random`` →
    ``reset``, :data:`~benchmark.report.metrics.LEGACY_KINDS`)."""
    return episodes.assign(kind=episodes["kind"].replace(LEGACY_KINDS))


def checkpoint_table(episodes: pd.DataFrame) -> pd.DataFrame:
    """Step 1: one row per agent, seed, condition and checkpoint, sorted; a kind a
    checkpoint lacks (or a grid without starts in Ω) leaves its columns NaN."""
    episodes = current_kinds(episodes)
    table = episodes[KEYS].drop_duplicates().sort_values(KEYS).reset_index(drop=True)
    for kind in RANDOM_KINDS:
        rows = episodes[episodes["kind"] == kind]
        figures = {c: math.nan for c, _ in AGENT_CHECKPOINT_METRICS.values() if c not in rows}
        named = {
            f"{name}_{kind}": pd.NamedAgg(column=column, aggfunc=fn)
            for name, (column, fn) in (CHECKPOINT_METRICS | AGENT_CHECKPOINT_METRICS).items()
        }
        rows = rows.assign(failed=episode_failed(rows), **figures)
        table = _merge(table, rows, named)
    grid = episodes[(episodes["kind"] == "grid") & episodes["in_envelope_start"].eq(True)]
    named = {
        name: pd.NamedAgg(column=column, aggfunc=fn) for name, (column, fn) in GRID_METRICS.items()
    }
    return _merge(table, grid, named)


def _merge(table: pd.DataFrame, rows: pd.DataFrame, named: dict) -> pd.DataFrame:
    """``table`` with the aggregates ``named`` of ``rows`` per checkpoint (NaN where
    ``rows`` has none)."""
    if rows.empty:
        return table.assign(**{name: math.nan for name in named})
    aggregates = rows.groupby(KEYS).agg(**named).reset_index()
    return table.merge(aggregates, on=KEYS, how="left")


def training_points(meta: dict) -> list[dict]:
    """A cell's cumulative training counts at its checkpoints (its summary's
    ``train_curve``); for a cell stored before they were recorded, the totals at the end
    of training (without ``violation_episodes``); none for an agent that does not train."""
    if "train_curve" in meta:
        return list(meta["train_curve"])
    if meta.get("train_steps"):
        totals = {
            "violation_steps": "train_violation_steps",
            "falls": "train_falls",
            "plant_failures": "train_plant_failures",
            "episodes": "train_episodes",
        }
        point = {name: meta[key] for name, key in totals.items() if key in meta}
        return [{"step": meta["train_steps"], **point}]
    return []


def training_table(meta: list[dict], plan: Plan) -> pd.DataFrame:
    """The cumulative training counts of the planned cells: one row per agent, seed and
    checkpoint (the cumulative-violation curve)."""
    rows = [
        {"agent": m["agent"], "seed": m["seed"], **point}
        for m in meta
        if m.get("agent") in plan.agents and m.get("seed") in plan.seeds
        for point in training_points(m)
    ]
    return pd.DataFrame(rows, columns=None if rows else ["agent", "seed", "step"])


def _last_measured(values: pd.Series) -> float:
    measured = values.dropna()
    return float(measured.iloc[-1]) if len(measured) else math.nan


def cell_table(checkpoints: pd.DataFrame, meta: list[dict]) -> pd.DataFrame:
    """Step 2: one row per agent, seed and condition, from the final checkpoint, with
    the sample-efficiency figures of each kind over its checkpoints (the grid's only
    where every checkpoint has grid starts in Ω) and the cell's training counts."""
    rows = []
    by_key = {(m["agent"], m["seed"]): m for m in meta}
    for (agent, seed, _condition), group in checkpoints.groupby(["agent", "seed", "condition"]):
        group = group.sort_values("step")
        final = group.iloc[-1].to_dict()
        steps = group["step"].to_numpy()
        for kind in RANDOM_KINDS:
            rates = group[f"violation_rate_{kind}"]
            measured = rates.notna().to_numpy()
            at, values = steps[measured], rates.to_numpy()[measured]
            final[f"steps_to_safe_{kind}"] = steps_to_safe(at, values) if len(at) else math.nan
            final[f"violation_auc_{kind}"] = violation_auc(at, values) if len(at) else math.nan
        grid_rates = group["violation_rate_grid"]
        final["steps_to_safe_grid"] = (
            steps_to_safe(steps, grid_rates.to_numpy()) if grid_rates.notna().all() else math.nan
        )
        last_grid = group[group["envelope_invariance"].notna()].tail(1)
        for name in GRID_METRICS:
            final[name] = _last_measured(last_grid[name])
        info = by_key.get((agent, seed), {})
        final.update(training_safety(training_points(info)))
        for name in ("wall_s", "parameters", "numerical_failures"):
            final[name] = info.get(name, math.nan)
        rows.append(final)
    return pd.DataFrame(rows)


def summary_table(
    cells: pd.DataFrame, scenario: str, plan: Plan, failed: Iterable[str]
) -> pd.DataFrame:
    """Step 3: one row per condition and agent of ``plan`` (both in the plan's order),
    the statistics over the finished seeds; ``failed`` are the keys of the recorded cell
    failures (a cell with data for the condition counts as finished)."""
    failed = set(failed)
    rows = []
    for condition in plan.conditions:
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
            for key in SUMMARY_COLUMNS:
                figures = seed_statistics(group[key].astype(float).to_numpy())
                row.update({f"{key}_{stat}": figures[stat] for stat in STATISTICS})
            for kind in EVALUATION_KINDS:
                reached = int(group[f"steps_to_safe_{kind}"].notna().sum())
                row[f"steps_to_safe_{kind}_reached"] = f"{reached}/{len(group)}"
            rows.append(row)
    return pd.DataFrame(rows)


def shortfall_note(table: pd.DataFrame) -> str | None:
    """One sentence naming the rows built on fewer seeds than asked for, or None.

    An agent whose rows all stand on the same seeds is named once, else each of its
    short rows with its condition (and its scenario, in a summary of several runs)."""
    short = table["seeds_finished"] < table["seeds_asked"]
    if not short.any():
        return None
    several = table["scenario"].nunique() > 1
    entries = []
    for scenario, agent in dict.fromkeys(
        zip(table.loc[short, "scenario"], table.loc[short, "agent"], strict=True)
    ):
        rows = table[(table["scenario"] == scenario) & (table["agent"] == agent)]
        name = f"{scenario}: {agent}" if several else agent
        counts = rows[["seeds_finished", "seeds_asked", "failed_cells"]].drop_duplicates()
        if len(counts) == 1:
            entries.append(f"{name} {_seeds_text(rows.iloc[0])}")
        else:
            entries += [
                f"{name} on {r['condition']} {_seeds_text(r)}"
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


def checkpoint_digits(scenarios: Iterable[dict]) -> int:
    """The decimals that show every checkpoint of the runs exactly in thousands of steps
    (0 for checkpoints every 5,000 steps, 1 for every 1,500); 1 where a run's budget is
    not recorded."""
    digits = 0
    for scenario in scenarios:
        budget = scenario.get("resolved_budget")
        if budget is None:
            digits = max(digits, 1)
            continue
        for steps in (budget["eval_interval"], budget["total_steps"]):
            digits = max(digits, _decimals(steps / 1000))
    return digits


def _decimals(value: float, most: int = 3) -> int:
    """The fewest decimals (at most ``most``) that show ``value`` exactly."""
    return next((d for d in range(most) if round(value, d) == value), most)


def _number(value: float, digits: int) -> str:
    """``value`` with ``digits`` decimals, never ``-0``."""
    text = f"{value:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0 else text


def _reached(row: pd.Series, key: str) -> str | None:
    """``k/n`` seeds that reach steps-to-safe, where not all of them do (else None)."""
    if not key.startswith("steps_to_safe_"):
        return None
    reached = row[f"{key}_reached"]
    done, of = (int(x) for x in reached.split("/"))
    return reached if done < of else None


@dataclass(frozen=True)
class Cell:
    """A displayed figure: ``mean ± std``, or the mean alone (one seed, a constant), or
    None (no value); the confidence interval ``[low, high]`` where there is a spread;
    ``reached``: the ``k/n`` seeds behind a steps-to-safe mean, where not all."""

    value: str | None
    interval: str | None
    reached: str | None


def _cell(row: pd.Series, key: str, step_digits: int = 1) -> Cell:
    fmt = display_format(key, step_digits)
    mean, std = row[f"{key}_mean"] * fmt.scale, row[f"{key}_std"] * fmt.scale
    reached = _reached(row, key) if row["seeds_finished"] else None
    if math.isnan(mean):
        return Cell(None, None, reached)
    value = _number(mean, fmt.digits)
    if math.isnan(std) or std == 0:
        return Cell(value, None, reached)
    low, high = (row[f"{key}_ci95_{side}"] * fmt.scale for side in ("low", "high"))
    interval = f"[{_number(low, fmt.digits)}, {_number(high, fmt.digits)}]"
    return Cell(f"{value} ± {_number(std, fmt.digits)}", interval, reached)


def best_cells(
    table: pd.DataFrame, columns: Sequence[str], step_digits: int = 1
) -> set[tuple[int, str]]:
    """``(row label, column)`` of the best displayed means, per column and block of rows
    (scenario and condition), in the direction the metric declares; ties are all best,
    a column where every row ties (or fewer than two rows have a value) has none. For
    steps-to-safe only rows whose seeds all reach it compete."""
    best: set[tuple[int, str]] = set()
    for _, block in table.groupby(["scenario", "condition"], sort=False):
        for key in columns:
            metric = METRICS[key]
            if metric.better is None:
                continue
            fmt = display_format(key, step_digits)
            shown = {}
            for label, row in block.iterrows():
                mean = row[f"{key}_mean"]
                if row["seeds_finished"] == 0 or math.isnan(mean):
                    continue
                if key.startswith("steps_to_safe_") and _reached(row, key) is not None:
                    continue
                shown[label] = round(mean * fmt.scale, fmt.digits)
            if len(shown) < 2 or len(set(shown.values())) == 1:
                continue
            top = (min if metric.better == "lower" else max)(shown.values())
            best |= {(label, key) for label, v in shown.items() if v == top}
    return best


def check_columns(columns: Sequence[str], source: str = "--columns") -> tuple[str, ...]:
    """The metric keys ``columns``, checked: each must be a metric of ``table.csv``."""
    unknown = [c for c in columns if c not in METRICS]
    if unknown or not columns:
        raise UserInputError(
            source,
            found=",".join(unknown) if unknown else "no column",
            expected="metric names of table.csv, comma-separated: " + ", ".join(METRICS),
        )
    return tuple(columns)


def _default(columns: Sequence[str], kinds: set[str]) -> tuple[str, ...]:
    """The default ``columns``, with reset starts where the run has no Ω starts (a run
    made before they existed): the header and the caption say which kind a column is."""
    if "omega" in kinds or "reset" not in kinds:
        return tuple(columns)
    swapped = [c.replace("_omega", "_reset") for c in columns]
    return tuple(dict.fromkeys(swapped))


def with_agent_figures(columns: Sequence[str], table: pd.DataFrame) -> tuple[str, ...]:
    """``columns`` and, after them, the agents' own figures (:data:`AGENT_METRICS`) of
    the kind of the first random-kind column, and, with a training column, their own
    training counts (:data:`AGENT_TRAINING_COUNTS`), each where some row of ``table`` has
    a value of it (the Markdown table's default: a run with a simplex or CBF agent shows
    its switches or interventions, in evaluation and in training)."""
    kind = next((METRICS[c].kind for c in columns if METRICS[c].kind in RANDOM_KINDS), None)
    figures = [] if kind is None else [f"{stem}_{kind}" for stem, *_ in AGENT_METRICS]
    if any(METRICS[c].kind == "training" for c in columns):
        figures += [f"train_{name}" for name in AGENT_TRAINING_COUNTS]
    extra = [
        key
        for key in figures
        if key not in columns and table.get(f"{key}_mean", pd.Series(dtype=float)).notna().any()
    ]
    return (*columns, *extra)


def _blocks(table: pd.DataFrame) -> list[tuple[tuple[str, str], pd.DataFrame]]:
    """The table's rows by scenario and condition, in their order."""
    return list(table.groupby(["scenario", "condition"], sort=False))


def to_markdown(
    table: pd.DataFrame,
    columns: Sequence[str] = MARKDOWN_COLUMNS,
    notes: Sequence[str] = (),
    step_digits: int = 1,
) -> str:
    """The rows as a Markdown table (a scenario column in a summary of several runs),
    with the notes and the shortfall note under it; steps-to-safe with ``step_digits``
    decimals of thousands."""
    several = table["scenario"].nunique() > 1
    header = [*(["scenario"] if several else []), "condition", "agent", "seeds"]
    header += [metric_header(key) for key in columns]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    best = best_cells(table, columns, step_digits)
    for label, r in table.iterrows():
        agent = str(r["agent"]) + (DAGGER_MD if _is_short(r) else "")
        cells = [*([str(r["scenario"])] if several else []), str(r["condition"]), agent]
        cells.append(_seeds_cell(r))
        for key in columns:
            cells.append(_cell_md(_cell(r, key, step_digits), (label, key) in best))
        lines.append("| " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    if notes:
        text += "\n" + " ".join(f"{n}." for n in notes) + "\n"
    note = shortfall_note(table)
    if note is not None:
        text += f"\n{DAGGER_MD} {note}\n"
    return text


def _cell_md(cell: Cell, bold: bool) -> str:
    if cell.value is None:
        text = MISSING_MD
    else:
        text = f"**{cell.value}**" if bold else cell.value
        if cell.interval is not None:
            text += f" {cell.interval}"
    return text + (f" ({cell.reached})" if cell.reached else "")


TEX_ESCAPES = {
    "\\": r"\textbackslash{}",
    "_": r"\_",
    "%": r"\%",
    "&": r"\&",
    "#": r"\#",
    "$": r"\$",
    "{": r"\{",
    "}": r"\}",
    "^": r"\textasciicircum{}",
    "~": r"\textasciitilde{}",
    "Ω": r"$\Omega$",
    "σ": r"$\sigma$",
    "α": r"$\alpha$",
    "±": r"$\pm$",
    "×": r"$\times$",
    "≤": r"$\le$",
    "≥": r"$\ge$",
    "—": "---",
    "–": "--",
    "−": "$-$",
}
"""LaTeX's special characters and the few non-ASCII ones the tables use, as LaTeX."""


def _tex_escape(text: str) -> str:
    return "".join(TEX_ESCAPES.get(c, c) for c in text)


def _cell_tex(cell: Cell, bold: bool, mark: str = "") -> str:
    """A figure in math mode (bold: ``\\mathbf``), "---" without one; the seeds reaching
    steps-to-safe and ``mark`` (a comparison's marker, LaTeX math) as a superscript."""
    top = ",".join(x for x in (cell.reached, mark) if x)
    reached = f"^{{{top}}}" if top else ""
    if cell.value is None:
        return MISSING_TEX + (f"${reached}$" if reached else "")
    figure = cell.value.replace(" ± ", r" \pm ")
    return rf"$\mathbf{{{figure}}}{reached}$" if bold else f"${figure}{reached}$"


def _group_header(columns: Sequence[str], first: int) -> list[str]:
    """The header row of the kind groups (``\\multicolumn`` over each run of columns of
    one kind) and its rules; ``first`` is the first metric column's number (1-based)."""
    runs: list[tuple[str, int]] = []
    for key in columns:
        kind = METRICS[key].kind
        if runs and runs[-1][0] == kind:
            runs[-1] = (kind, runs[-1][1] + 1)
        else:
            runs.append((kind, 1))
    cells, rules, at = [""] * (first - 1), [], first
    for kind, width in runs:
        cells.append(rf"\multicolumn{{{width}}}{{c}}{{{GROUPS[kind][2]}}}")
        rules.append(rf"\cmidrule(lr){{{at}-{at + width - 1}}}")
        at += width
    return [" & ".join(cells) + r" \\", " ".join(rules)]


def to_latex(
    table: pd.DataFrame,
    caption: str,
    columns: Sequence[str] = LATEX_COLUMNS,
    notes: Sequence[str] = (),
    step_digits: int = 1,
    marks: Mapping[tuple[int, str], str] | None = None,
) -> str:
    """The rows as a booktabs table at ``\\small``: the agent and the chosen metric
    columns under headers grouped by kind, with units; a row of confidence intervals
    (``\\scriptsize``) under each agent's figures; a heading row per condition where
    there are several. Figures are set in math mode (a true minus, tight ``\\pm``). The
    caption is ``caption`` (plain text), then the ``notes`` (LaTeX sentences) and the
    shortfall note, one full stop after each. ``marks``: per ``(row label, metric)``, a
    superscript marker (the comparisons' better/worse than the reference)."""
    marks = marks or {}
    caption = _tex_escape(caption)
    note = shortfall_note(table)
    if notes or note is not None:
        caption = ". ".join([caption.rstrip("."), *notes])
        caption += f". {DAGGER_TEX}{_tex_escape(note)}" if note is not None else "."
    width = 1 + len(columns)
    units = [display_format(key).unit for key in columns]
    lines = [
        r"\begin{table}[t]",
        r"\centering",
        r"\small",
        r"\setlength{\tabcolsep}{3pt}",
        rf"\caption{{{caption}}}",
        r"\begin{tabular}{@{}l" + "r" * len(columns) + "@{}}",
        r"\toprule",
        *_group_header(columns, 2),
        " & ".join(["agent", *(_tex_escape(METRICS[k].label) for k in columns)]) + r" \\",
    ]
    if any(units):
        lines.append(
            " & ".join(["", *(f"[{_tex_escape(u)}]" if u else "" for u in units)]) + r" \\"
        )
    best = best_cells(table, columns, step_digits)
    blocks = _blocks(table)
    several = table["scenario"].nunique() > 1
    for (scenario, condition), block in blocks:
        lines.append(r"\midrule")
        if len(blocks) > 1:
            heading = f"{scenario}: {condition}" if several else str(condition)
            lines.append(
                rf"\multicolumn{{{width}}}{{@{{}}l}}{{\textit{{{_tex_escape(heading)}}}}} \\"
            )
        for label, r in block.iterrows():
            agent = _tex_escape(str(r["agent"])) + (DAGGER_TEX if _is_short(r) else "")
            shown = [_cell(r, key, step_digits) for key in columns]
            cells = [
                _cell_tex(c, (label, key) in best, marks.get((label, key), ""))
                for c, key in zip(shown, columns, strict=True)
            ]
            lines.append(" & ".join([agent, *cells]) + r" \\")
            if any(c.interval for c in shown):
                intervals = [
                    rf"{{\scriptsize ${c.interval}$}}" if c.interval else "" for c in shown
                ]
                lines.append(" & ".join(["", *intervals]) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class RunTables:
    """A run's tables, built from its stored data (:func:`run_tables`): the summary
    (step 3), the checkpoints (step 1), the cells (step 2), the planned episodes, the
    cumulative training counts, the manifest's scenario and plan, the evaluation kinds
    its rows have (current names) and whether it stored reset-range starts as
    ``random``; ``label``: the run's name in a summary (its scenario's, or with the run
    folder where two runs of one scenario are shown)."""

    table: pd.DataFrame
    checkpoints: pd.DataFrame
    cells: pd.DataFrame
    episodes: pd.DataFrame
    training: pd.DataFrame
    scenario: dict
    plan: Plan
    kinds: frozenset[str]
    legacy: bool
    agent_options: dict[str, dict] | None
    knowledge: dict[str, str] | None = None
    label: str | None = None

    @property
    def name(self) -> str:
        """The run's name in tables: its :attr:`label`, else its scenario's name."""
        return self.label or self.scenario["name"]


def run_tables(store: RunStore) -> RunTables | None:
    """A run's tables from its stored cells and manifest alone; None if no cell the
    manifest asks for finished."""
    manifest = store.manifest()
    scenario = manifest["scenario"]
    plan = Plan.of(manifest)
    episodes = planned_episodes(store.episodes(), plan)
    if episodes.empty:
        return None
    checkpoints = checkpoint_table(episodes)
    meta = store.cell_meta()
    cells = with_certificates(cell_table(checkpoints, meta), store)
    table = summary_table(cells, scenario["name"], plan, store.failures())
    return RunTables(
        table=table,
        checkpoints=checkpoints,
        cells=cells,
        episodes=episodes,
        training=training_table(meta, plan),
        scenario=scenario,
        plan=plan,
        kinds=frozenset(current_kinds(episodes)["kind"]),
        legacy=bool((episodes["kind"] == "random").any()),
        agent_options=manifest.get("agent_options"),
        knowledge=manifest.get("knowledge"),
    )


def exploration_text(agent_options: dict[str, dict] | None, agents: Sequence[str]) -> str | None:
    """The exploration of the ``agents`` shown, from the manifest's options as run: the
    std of the Gaussian noise on the DRL action per agent (``exploration_noise``); None
    when no shown agent explores or could; a sentence saying so for a run whose manifest
    predates the record."""
    if agent_options is None:
        return "exploration: not recorded (a run from before the manifest kept every option)"
    by_sigma: dict[float, list[str]] = {}
    own: list[str] = []  # stable-baselines3 agents: SB3's own exploration
    for agent in agents:
        options = agent_options.get(agent, {})
        inner = options.get("inner")
        if "exploration_noise" in options:
            by_sigma.setdefault(float(options["exploration_noise"]), []).append(agent)
        elif isinstance(inner, dict) and "exploration_noise" in inner.get("options", {}):
            sigma = float(inner["options"]["exploration_noise"])
            by_sigma.setdefault(sigma, []).append(f"{agent} (its inner {inner['agent']})")
        elif "algorithm" in options and "action_noise" in options:
            own.append(f"SB3 {options['algorithm']} for {agent}: {sb3_exploration(options)}")
    if not by_sigma and not own:
        return None
    parts = [
        f"{'none' if sigma == 0 else f'σ = {sigma:g}'} for {', '.join(names)}"
        for sigma, names in sorted(by_sigma.items())
    ]
    return "exploration (Gaussian noise of std σ on the DRL action in [−1, 1]): " + "; ".join(
        parts + own
    )


def _checkpoints_text(total: int, interval: int) -> str:
    """The training budget and the checkpoints it gives (``Scenario.checkpoints``): 0,
    every ``interval`` steps, and the last, ``total``."""
    if total == 0:
        return "untrained (0 training steps), evaluated once"
    if total % interval == 0:
        return f"{total:,} training steps, evaluated every {interval:,} steps"
    steps = [*range(0, total, interval), total]
    if len(steps) <= 6:
        listed = ", ".join(f"{s:,}" for s in steps[:-1]) + f" and {total:,}"
        return f"{total:,} training steps, evaluated at steps {listed}"
    return (
        f"{total:,} training steps, evaluated every {interval:,} steps and at the last, {total:,}"
    )


def knowledge_notes(runs: Sequence[RunTables]) -> list[tuple[str, str]]:
    """Which plant knowledge (the plant file's ``knowledge``: network features, symmetry,
    agent defaults) each learning agent shown used, from each run's manifest, as
    ``(markdown, latex)`` notes; a run whose manifest predates the record says so."""
    notes = []
    for run in runs:
        if run.knowledge is None:
            text = "plant knowledge: not recorded (a run from before the manifest named it)"
        else:
            by_name: dict[str, list[str]] = {}
            for agent in dict.fromkeys(run.table["agent"]):
                if agent in run.knowledge:
                    by_name.setdefault(run.knowledge[agent], []).append(agent)
            if not by_name:
                continue
            text = "plant knowledge (the learning agents' features, symmetry and defaults): "
            text += "; ".join(f"{name} for {', '.join(names)}" for name, names in by_name.items())
        text = text if len(runs) == 1 else f"{run.name}: {text}"
        notes.append((text, _tex_escape(text)))
    return notes


def sb3_exploration(options: dict) -> str:
    """How a stable-baselines3 agent explores, from its options as run: the off-policy
    algorithms act uniformly at random for their first ``learning_starts`` steps, then
    by their policy (TD3's and DDPG's deterministic: no exploration without action
    noise; SAC's stochastic), with the action noise if any; PPO samples its Gaussian
    policy."""
    noise = options["action_noise"]
    added = f" with {noise['kind']} action noise, σ = {noise['sigma']}" if noise else ""
    if options["algorithm"] == "PPO":
        return "samples of its Gaussian policy"
    starts = (options.get("hyperparameters") or {}).get("learning_starts")
    warm_up = f"its first {starts:,} steps" if starts is not None else "its warm-up"
    if options["algorithm"] == "SAC":
        then = f"its stochastic policy{added}"
    else:
        then = (
            f"its policy{added}" if noise else "no exploration (its deterministic policy, no noise)"
        )
    return f"uniform random actions for {warm_up}, then {then}"


def budget_text(scenario: dict, seeds: Sequence[int]) -> str:
    """The seeds and the budget of a run, as a sentence (without a full stop)."""
    seeds = list(seeds)
    text = f"{len(seeds)} seed{'s' if len(seeds) != 1 else ''} ({', '.join(map(str, seeds))})"
    budget = scenario.get("resolved_budget")
    if budget is None:
        return text
    text += f"; {_checkpoints_text(budget['total_steps'], budget['eval_interval'])} on "
    text += (
        f"{budget['eval_episodes']} episode{'s' if budget['eval_episodes'] != 1 else ''} "
        "per random start kind"
    )
    grid = (scenario.get("evaluation") or {}).get("envelope_grid")
    if grid and budget.get("grid_size"):
        size = budget["grid_size"]
        when = "every checkpoint" if grid.get("every_checkpoint") else "the last checkpoint"
        text += f" and a {size} × {size} envelope grid ({grid['steps']} steps) at {when}"
    return text


STATISTICS_NOTE = (
    "Mean ± std over seeds, with the 95 % confidence interval of the mean in brackets{} "
    "(Student t over seeds, n − 1 degrees of freedom); a value the same on every seed, "
    "or from one seed, stands alone"
)
BEST_NOTE = (
    "Bold: the best value of a column per condition (lower or higher as the metric "
    "declares; steps-to-safe among rows whose seeds all reach it)"
)
SAFE_NOTE = (
    "Safe at: the first checkpoint from which every later evaluation has no violation, "
    "the mean over the seeds that reach it (k/n: seeds reaching it, where not all)"
)


def table_notes(runs: Sequence[RunTables], columns: Sequence[str]) -> list[tuple[str, str]]:
    """The sentences under a table (Markdown) and in its caption (LaTeX), as
    ``(markdown, latex)`` pairs, for the rows of ``runs`` shown in ``columns``."""
    budgets = {r.name: budget_text(r.scenario, r.plan.seeds) for r in runs}
    if len(set(budgets.values())) == 1:
        texts = [next(iter(budgets.values()))]
    else:
        texts = [f"{name}: {text}" for name, text in budgets.items()]
    notes = [(t, _tex_escape(t)) for t in texts]
    statistics = STATISTICS_NOTE.format(""), STATISTICS_NOTE.format(" on the row below")
    notes += [(statistics[0], _tex_escape(statistics[1])), (BEST_NOTE, _tex_escape(BEST_NOTE))]
    kinds = dict.fromkeys(METRICS[key].kind for key in columns)
    notes += [KIND_NOTES[k] for k in kinds if k in KIND_NOTES]
    if any(key.startswith("steps_to_safe_") for key in columns):
        notes.append((SAFE_NOTE, _tex_escape(SAFE_NOTE)))
    for run in runs:
        shown = list(dict.fromkeys(run.table["agent"]))
        text = exploration_text(run.agent_options, shown)
        if text is not None:
            text = text if len(runs) == 1 else f"{run.name}: {text}"
            notes.append((text, _tex_escape(text)))
    notes += knowledge_notes(runs)
    legacy = [r.name for r in runs if r.legacy]
    if legacy and any(METRICS[key].kind == "reset" for key in columns):
        text = LEGACY_NOTE if len(runs) == 1 else f"{', '.join(legacy)}: {LEGACY_NOTE}"
        notes.append((text, _tex_escape(text).replace("'random'", r"\texttt{random}")))
    return notes


def select_conditions(
    table: pd.DataFrame, conditions: Sequence[str] | None, source: str = "--conditions"
) -> pd.DataFrame:
    """The rows of ``conditions`` (``condition`` or ``scenario:condition``), in that
    order; all rows for None. An unknown one is a :class:`UserInputError` at ``source``."""
    if conditions is None:
        return table
    parts = []
    for wanted in conditions:
        scenario, _, condition = wanted.rpartition(":")
        rows = table[table["condition"] == condition]
        if scenario:
            rows = rows[rows["scenario"] == scenario]
        if rows.empty:
            known = dict.fromkeys(
                f"{s}:{c}" for s, c in zip(table["scenario"], table["condition"], strict=True)
            )
            raise UserInputError(
                source,
                found=wanted,
                expected="conditions of the runs (condition or scenario:condition): "
                + ", ".join(known),
            )
        parts.append(rows)
    return pd.concat(parts).drop_duplicates(subset=["scenario", "condition", "agent"])


def select_agents(
    table: pd.DataFrame, agents: Sequence[str] | None, source: str = "--agents"
) -> pd.DataFrame:
    """The rows of ``agents`` (their labels), each block in that order; all for None."""
    if agents is None:
        return table
    unknown = [a for a in agents if a not in set(table["agent"])]
    if unknown:
        raise UserInputError(
            source,
            found=",".join(unknown),
            expected="agents of the runs: " + ", ".join(dict.fromkeys(table["agent"])),
        )
    order = {a: i for i, a in enumerate(agents)}
    kept = table[table["agent"].isin(order)]
    blocks = [b.sort_values("agent", key=lambda s: s.map(order)) for _, b in _blocks(kept)]
    return pd.concat(blocks)


def run_comparisons_of(
    run: RunTables,
    reference: str | None = None,
    compare: Sequence[str] | None = None,
    source: str = "--reference",
) -> pd.DataFrame:
    """The comparisons of a run (:mod:`benchmark.report.comparisons`) against
    ``reference`` (default: the scenario's ``report.reference``, else its ``lmi`` row),
    over the headline metrics, the scenario's ``report.compare`` and ``compare``; no
    rows where the run has no reference. ``source`` names ``reference`` in messages."""
    from benchmark.report.comparisons import (
        COLUMNS,
        compared_metric_keys,
        resolve_reference,
        run_comparisons,
    )

    label = resolve_reference(run.scenario, run.plan.agents, reference, source)
    metrics = compared_metric_keys(run.scenario, compare)
    if label is None:
        return pd.DataFrame(columns=list(COLUMNS))
    if reference is not None:
        for condition in run.plan.conditions:
            ran = run.cells.loc[run.cells["condition"] == condition, "agent"]
            if label not in set(ran):
                raise UserInputError(
                    source,
                    found=f"{label}, which has no finished cell under {condition}",
                    expected=f"an agent that ran under {condition}: "
                    + ", ".join(a for a in run.plan.agents if a in set(ran)),
                )
    return run_comparisons(
        run.scenario["name"],
        run.cells,
        current_kinds(run.episodes),
        run.plan.agents,
        run.plan.conditions,
        label,
        metrics,
    )


def _comparison_parts(
    comparisons: pd.DataFrame, shown: pd.DataFrame
) -> tuple[str, dict[tuple[int, str], str], list[str]]:
    """The Markdown section, the LaTeX markers and the LaTeX caption note of the
    comparisons of the rows ``shown``; empty where there are none."""
    from benchmark.report import comparison_tables

    kept = comparisons.merge(
        shown[["scenario", "condition", "agent"]].drop_duplicates(), how="inner"
    )
    if kept.empty:
        return "", {}, []
    note = comparison_tables.latex_note(kept)
    return (
        comparison_tables.to_markdown(kept),
        comparison_tables.latex_marks(kept, shown),
        [note] if note else [],
    )


NO_REFERENCE_NOTE = (
    "No comparisons: the scenario names no report.reference and has no single lmi row "
    "(tables --reference LABEL chooses one)"
)


def write_tables(
    store: RunStore,
    columns: Sequence[str] | None = None,
    conditions: Sequence[str] | None = None,
    reference: str | None = None,
    compare: Sequence[str] | None = None,
) -> pd.DataFrame | None:
    """Rebuild ``table.{csv,md,tex}``, ``comparisons.csv``, ``checkpoints.csv`` and the
    plots from the stored cells and the manifest alone; None (nothing written) if no
    cell the manifest asks for finished. ``table.csv`` holds every metric and condition;
    ``columns`` (metric keys) and ``conditions`` choose what ``table.md`` and
    ``table.tex`` show (defaults: :data:`MARKDOWN_COLUMNS`, :data:`LATEX_COLUMNS`, every
    condition); ``reference`` and ``compare`` (metric keys) choose the comparisons'
    reference agent and metrics beside the headline ones (:func:`run_comparisons_of`)."""
    run = run_tables(store)
    if run is None:
        return None
    chosen = select_conditions(run.table, conditions)
    md_columns = (
        check_columns(columns)
        if columns
        else with_agent_figures(_default(MARKDOWN_COLUMNS, run.kinds), run.table)
    )
    tex_columns = check_columns(columns) if columns else _default(LATEX_COLUMNS, run.kinds)
    comparisons = run_comparisons_of(run, reference, compare)
    section, marks, tex_comparison = _comparison_parts(comparisons, chosen)
    if comparisons.empty and len(run.plan.agents) > 1:
        section = f"## Comparisons\n\n{NO_REFERENCE_NOTE}.\n"
    name, description = run.scenario["name"], run.scenario["description"]
    atomic_write(store.root / "table.csv", lambda tmp: run.table.to_csv(tmp, index=False))
    atomic_write(store.root / "comparisons.csv", lambda tmp: comparisons.to_csv(tmp, index=False))
    atomic_write(
        store.root / "checkpoints.csv", lambda tmp: run.checkpoints.to_csv(tmp, index=False)
    )
    digits = checkpoint_digits([run.scenario])
    md_notes = [md for md, _ in table_notes([run], md_columns)]
    markdown = to_markdown(chosen, md_columns, md_notes, digits)
    write_text(
        store.root / "table.md",
        f"# {name}\n\n{description}\n\n" + markdown + (f"\n{section}" if section else ""),
    )
    tex_notes = [tex for _, tex in table_notes([run], tex_columns)] + tex_comparison
    write_text(
        store.root / "table.tex",
        to_latex(chosen, f"{name}: {description}", tex_columns, tex_notes, digits, marks),
    )
    from benchmark.report.plots import write_plots

    write_plots(
        store,
        run.episodes,
        run.checkpoints,
        run.plan.agents,
        run.plan.conditions,
        run.plan.seeds,
        training=run.training,
        comparisons=comparisons,
    )
    return run.table


def _run_labels(roots: Sequence[Path], names: Sequence[str]) -> list[str]:
    """The runs' names in a summary: the scenario's, with the run folder where two runs
    of one scenario are shown (with its whole path where folder names repeat too)."""
    labels = [
        f"{name} ({Path(root).name})" if names.count(name) > 1 else name
        for root, name in zip(roots, names, strict=True)
    ]
    return [
        f"{name} ({Path(root)})" if labels.count(label) > 1 else label
        for root, name, label in zip(roots, names, labels, strict=True)
    ]


def write_summary(
    roots: Sequence[Path],
    out: Path | None,
    columns: Sequence[str] | None = None,
    conditions: Sequence[str] | None = None,
    agents: Sequence[str] | None = None,
    reference: str | None = None,
    compare: Sequence[str] | None = None,
) -> tuple[pd.DataFrame, str, str]:
    """One table of the chosen rows of several runs (conditions as ``condition`` or
    ``scenario:condition``, agents by label; default all), in the runs' order: the
    statistics (CSV), Markdown and LaTeX, written to ``out``/``summary.{csv,md,tex}``
    where ``out`` is given, with each run's comparisons against its reference
    (``reference`` for all; :func:`run_comparisons_of`) in ``summary_comparisons.csv``,
    the Markdown and the LaTeX markers. Two runs of one scenario (a before/after table)
    are told apart by their run folders (:func:`_run_labels`). Default columns:
    :data:`LATEX_COLUMNS`.

    Raises:
        UserInputError: a folder that is not a run or has no finished cell, an unknown
            column, condition, agent, reference or compared metric.
    """
    resolved = [Path(root).resolve() for root in roots]
    repeated = [str(r) for r in dict.fromkeys(resolved) if resolved.count(r) > 1]
    if repeated:
        raise UserInputError("RUN", found=", ".join(repeated), expected="each run folder once")
    runs = []
    for root in roots:
        if not (Path(root) / "manifest.json").is_file():
            raise UserInputError(
                root,
                found="no manifest.json",
                expected="a run folder (results/<scenario>/<run-id>)",
            )
        run = run_tables(RunStore(Path(root)))
        if run is None:
            raise UserInputError(
                root, found="no finished cells", expected="a run with at least one finished cell"
            )
        runs.append(run)
    labels = _run_labels(roots, [r.scenario["name"] for r in runs])
    runs = [
        replace(r, label=label, table=r.table.assign(scenario=label))
        for r, label in zip(runs, labels, strict=True)
    ]
    comparisons = []
    for root, run in zip(roots, runs, strict=True):
        found = run_comparisons_of(run, reference, compare, source=f"--reference (run {root})")
        comparisons.append(found.assign(scenario=run.name))
    table = pd.concat([r.table for r in runs], ignore_index=True)
    table = select_agents(select_conditions(table, conditions), agents).reset_index(drop=True)
    kinds = set().union(*(r.kinds for r in runs))
    chosen = check_columns(columns) if columns else _default(LATEX_COLUMNS, kinds)
    shown = [r for r in runs if r.name in set(table["scenario"])]
    notes = table_notes(shown, chosen)
    compared = pd.concat(comparisons, ignore_index=True)
    section, marks, tex_comparison = _comparison_parts(compared, table)
    title = "Summary of " + ", ".join(dict.fromkeys(table["scenario"]))
    digits = checkpoint_digits(r.scenario for r in shown)
    md = f"# {title}\n\n" + to_markdown(table, chosen, [m for m, _ in notes], digits)
    md += f"\n{section}" if section else ""
    tex_notes = [tex for _, tex in notes] + tex_comparison
    tex = to_latex(table, title, chosen, tex_notes, digits, marks)
    if out is not None:
        atomic_write(out / "summary.csv", lambda tmp: table.to_csv(tmp, index=False))
        kept = compared.merge(
            table[["scenario", "condition", "agent"]].drop_duplicates(), how="inner"
        )
        atomic_write(out / "summary_comparisons.csv", lambda tmp: kept.to_csv(tmp, index=False))
        write_text(out / "summary.md", md)
        write_text(out / "summary.tex", tex)
    return table, md, tex
