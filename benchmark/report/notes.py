"""The sentences under a table (Markdown) and in its caption (LaTeX): the seeds and the
budget, how to read the figures, what each evaluation kind is, the agents' exploration
and plant knowledge as the manifest recorded them, and which rows stand on fewer seeds
than asked for. Each note comes as a ``(markdown, latex)`` pair (:func:`table_notes`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import pandas as pd

from benchmark.report.formats import tex_escape
from benchmark.report.legacy import (
    EXPLORATION_NOT_RECORDED,
    KNOWLEDGE_NOT_RECORDED,
    RANDOM_KIND_NOTE,
)
from benchmark.report.manifest import RunManifest
from benchmark.report.metrics import METRICS
from benchmark.report.run_tables import RunTables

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


NO_REFERENCE_NOTE = (
    "No comparisons: the scenario names no report.reference and has no single lmi row "
    "(tables --reference LABEL chooses one)"
)
GAUSSIAN_EXPLORATION = "exploration (Gaussian noise of std σ on the DRL action in [−1, 1]): "
"""The exploration note's start: agents that explore by Gaussian noise on the DRL action
are grouped by its σ, those that explore their own way follow."""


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


def exploration_text(
    explorations: Mapping[str, Mapping | None] | None, agents: Sequence[str]
) -> str | None:
    """The exploration of the ``agents`` shown, as the manifest recorded it per agent
    (:meth:`agents.api.Agent.exploration`: ``action_noise_std``, or ``method`` and
    ``description``; ``inner``: the wrapped agent whose exploration it is); None when no
    shown agent explores or could; a sentence saying so for a run whose manifest
    predates the record."""
    if explorations is None:
        return EXPLORATION_NOT_RECORDED
    by_sigma: dict[float, list[str]] = {}
    own: list[str] = []
    for agent in agents:
        record = explorations.get(agent)
        if record is None:
            continue
        name = agent if record.get("inner") is None else f"{agent} (its inner {record['inner']})"
        if record.get("action_noise_std") is not None:
            by_sigma.setdefault(float(record["action_noise_std"]), []).append(name)
        else:
            own.append(f"{record['method']} for {name}: {record['description']}")
    if not by_sigma and not own:
        return None
    parts = [
        f"{'none' if sigma == 0 else f'σ = {sigma:g}'} for {', '.join(names)}"
        for sigma, names in sorted(by_sigma.items())
    ]
    return GAUSSIAN_EXPLORATION + "; ".join(parts + own)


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
        knowledge = run.manifest.knowledge
        if knowledge is None:
            text = KNOWLEDGE_NOT_RECORDED
        else:
            by_name: dict[str, list[str]] = {}
            for agent in dict.fromkeys(run.table["agent"]):
                if agent in knowledge:
                    by_name.setdefault(knowledge[agent], []).append(agent)
            if not by_name:
                continue
            text = "plant knowledge (the learning agents' features, symmetry and defaults): "
            text += "; ".join(f"{name} for {', '.join(names)}" for name, names in by_name.items())
        text = text if len(runs) == 1 else f"{run.name}: {text}"
        notes.append((text, tex_escape(text)))
    return notes


def budget_text(manifest: RunManifest) -> str:
    """The seeds and the budget of a run, as a sentence (without a full stop); the seeds
    alone for a run whose budget was not recorded."""
    seeds = manifest.seeds
    text = f"{len(seeds)} seed{'s' if len(seeds) != 1 else ''} ({', '.join(map(str, seeds))})"
    budget = manifest.budget
    if budget is None:
        return text
    text += f"; {_checkpoints_text(budget.total_steps, budget.eval_interval)} on "
    text += (
        f"{budget.eval_episodes} episode{'s' if budget.eval_episodes != 1 else ''} "
        "per random start kind"
    )
    grid = manifest.scenario.evaluation.envelope_grid
    if grid is not None and budget.grid_size:
        size = budget.grid_size
        when = "every checkpoint" if grid.every_checkpoint else "the last checkpoint"
        text += f" and a {size} × {size} envelope grid ({grid.steps} steps) at {when}"
    return text


def warnings_notes(runs: Sequence[RunTables]) -> list[tuple[str, str]]:
    """A sentence per run whose episodes of the agents and conditions its table shows met
    plant warnings (calls whose result the simulator flagged but used, an FMU's Warning
    status): how many evaluation episodes (at any checkpoint) of how many that count
    them, and the calls in all; and the calls in the training of how many of the shown
    agents' cells. None where no episode met one. Cells written before the counts existed
    have none and are left out."""
    notes = []
    for run in runs:
        parts = []
        episodes = run.episodes
        if "plant_warnings" in episodes:
            shown = episodes["agent"].isin(run.table["agent"]) & episodes["condition"].isin(
                run.table["condition"]
            )
            warned = episodes.loc[shown, "plant_warnings"].dropna()
            if warned.gt(0).any():
                parts.append(
                    f"{int(warned.gt(0).sum())} of {len(warned)} evaluation episodes met "
                    "calls that the plant's simulator flagged as Warning, "
                    f"{int(warned.sum())} in all (the episode rows' plant_warnings)"
                )
        cells = run.cells
        if "train_plant_warnings" in cells:
            trained = cells[cells["agent"].isin(run.table["agent"])].drop_duplicates(
                ["agent", "seed"]
            )
            counted = trained["train_plant_warnings"].dropna()
            if counted.gt(0).any():
                what = (
                    "such calls" if parts else "calls that the plant's simulator flagged as Warning"
                )
                parts.append(
                    f"training met {int(counted.sum())} {what}, in "
                    f"{int(counted.gt(0).sum())} of {len(counted)} cells (train_plant_warnings)"
                )
        if not parts:
            continue
        text = f"Plant warnings: {'; '.join(parts)}; their results were used"
        text = text if len(runs) == 1 else f"{run.name}: {text}"
        notes.append((text, tex_escape(text)))
    return notes


def table_notes(runs: Sequence[RunTables], columns: Sequence[str]) -> list[tuple[str, str]]:
    """The sentences under a table (Markdown) and in its caption (LaTeX), as
    ``(markdown, latex)`` pairs, for the rows of ``runs`` shown in ``columns``."""
    budgets = {r.name: budget_text(r.manifest) for r in runs}
    if len(set(budgets.values())) == 1:
        texts = [next(iter(budgets.values()))]
    else:
        texts = [f"{name}: {text}" for name, text in budgets.items()]
    notes = [(t, tex_escape(t)) for t in texts]
    statistics = STATISTICS_NOTE.format(""), STATISTICS_NOTE.format(" on the row below")
    notes += [(statistics[0], tex_escape(statistics[1])), (BEST_NOTE, tex_escape(BEST_NOTE))]
    kinds = dict.fromkeys(METRICS[key].kind for key in columns)
    notes += [KIND_NOTES[k] for k in kinds if k in KIND_NOTES]
    if any(key.startswith("steps_to_safe_") for key in columns):
        notes.append((SAFE_NOTE, tex_escape(SAFE_NOTE)))
    for run in runs:
        shown = list(dict.fromkeys(run.table["agent"]))
        text = exploration_text(run.manifest.exploration, shown)
        if text is not None:
            text = text if len(runs) == 1 else f"{run.name}: {text}"
            notes.append((text, tex_escape(text)))
    notes += knowledge_notes(runs)
    notes += warnings_notes(runs)
    legacy = [r.name for r in runs if r.legacy]
    if legacy and any(METRICS[key].kind == "reset" for key in columns):
        text = RANDOM_KIND_NOTE if len(runs) == 1 else f"{', '.join(legacy)}: {RANDOM_KIND_NOTE}"
        notes.append((text, tex_escape(text).replace("'random'", r"\texttt{random}")))
    return notes
