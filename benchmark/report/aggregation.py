"""The tables' numbers, aggregated from a run's stored episodes in three steps.

1. per cell (agent × seed), condition and checkpoint: rates and means over each random
   evaluation kind's episodes (``omega``: starts in Ω; ``reset``: starts from the reset
   range; an older run's ``random`` rows are its ``reset`` ones), suffixed by the kind;
   over the grid starts that lie in Ω, the envelope invariance and the unsafe share
   (:func:`checkpoint_table`);
2. per cell and condition over checkpoints: steps-to-safe and the area under the
   violation-rate curve of each kind; the final checkpoint's figures (the grid's: the
   last checkpoint with a grid) are the cell's result; the training-time safety counts
   of the cell's summary (:func:`benchmark.report.metrics.training_safety`)
   (:func:`cell_table`). A best-weights row (``<label>_best``) is evaluated once, with
   weights selected at a step of their own: it has no training curve
   (``training_curve`` False), so no steps-to-safe and no area; the grid has a
   steps-to-safe only where every checkpoint evaluated it (``grid_curve``);
3. per agent and condition over seeds: mean, std and the 95 % Student-t confidence
   interval (:func:`benchmark.report.metrics.seed_statistics`) (:func:`summary_table`).

What the run asked for is its manifest's (:class:`Plan`): the summary has one row for
every agent × test condition of the scenario (conditions and agents in the scenario's
order), also where a cell failed or has not run, and a column for every metric of
:data:`benchmark.report.metrics.METRICS` (``<key>_mean``, ``_std``, ``_ci95_low``,
``_ci95_high``). ``seeds_finished`` of ``seeds_asked`` seeds stand behind a row
(``seeds`` is the same number); ``failed_cells`` counts the seeds whose cell failed.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable
from dataclasses import dataclass

import pandas as pd

from benchmark.report.legacy import current_kinds, training_points
from benchmark.report.manifest import RunManifest
from benchmark.report.metrics import (
    AGENT_METRICS,
    EVALUATION_KINDS,
    METRICS,
    RANDOM_KINDS,
    episode_failed,
    seed_statistics,
    steps_to_safe,
    training_safety,
    violation_auc,
)
from benchmark.scenario_file import best_label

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


@dataclass(frozen=True)
class Plan:
    """What a run asked for, from its manifest: the agents (by label, in the scenario's
    order, each followed by its best-weights rows' label if ``evaluation.best_weights``
    selects its weights), the test conditions (in the scenario's order) and the seeds."""

    agents: tuple[str, ...]
    conditions: tuple[str, ...]
    seeds: tuple[int, ...]

    @classmethod
    def of(cls, manifest: RunManifest) -> Plan:
        """The plan of a run's manifest."""
        best = manifest.scenario.evaluation.best_weights
        selected = set(best.agents) if best is not None else set()
        return cls(
            agents=tuple(
                label
                for a in manifest.scenario.agents
                for label in (a.name, *([best_label(a.name)] if a.name in selected else []))
            ),
            conditions=tuple(t.name for t in manifest.scenario.test_conditions),
            seeds=manifest.seeds,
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
    where every checkpoint has grid starts in Ω; none for a best-weights row, or a
    condition evaluated at fewer checkpoints than its cell's others, such as a test
    grid's cells: their ``training_curve`` is False) and the cell's training counts."""
    rows = []
    by_key = {(m["agent"], m["seed"]): m for m in meta}
    selected = {best_label(m["agent"]) for m in meta if "best_weights" in m}
    cell_steps = checkpoints.groupby(["agent", "seed"])["step"].nunique().to_dict()
    for (agent, seed, _condition), group in checkpoints.groupby(["agent", "seed", "condition"]):
        group = group.sort_values("step")
        final = group.iloc[-1].to_dict()
        # a condition evaluated at fewer checkpoints than its cell (a test grid's cells:
        # the last one only) has no curve of its own to read steps-to-safe from
        complete = group["step"].nunique() == cell_steps[(agent, seed)]
        final["training_curve"] = curve = agent not in selected and complete
        steps = group["step"].to_numpy()
        for kind in RANDOM_KINDS:
            rates = group[f"violation_rate_{kind}"]
            measured = rates.notna().to_numpy() & curve
            at, values = steps[measured], rates.to_numpy()[measured]
            final[f"steps_to_safe_{kind}"] = steps_to_safe(at, values) if len(at) else math.nan
            final[f"violation_auc_{kind}"] = violation_auc(at, values) if len(at) else math.nan
        grid_rates = group["violation_rate_grid"]
        final["grid_curve"] = grid_curve = bool(curve and grid_rates.notna().all())
        final["steps_to_safe_grid"] = (
            steps_to_safe(steps, grid_rates.to_numpy()) if grid_curve else math.nan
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
            curves = group[group["training_curve"]] if len(group) else group
            for kind in EVALUATION_KINDS:
                # the grid's steps-to-safe needs the grid at every checkpoint
                of = curves[curves["grid_curve"]] if kind == "grid" and len(curves) else curves
                reached = int(of[f"steps_to_safe_{kind}"].notna().sum())
                row[f"steps_to_safe_{kind}_reached"] = f"{reached}/{len(of)}"
            rows.append(row)
    return pd.DataFrame(rows)
