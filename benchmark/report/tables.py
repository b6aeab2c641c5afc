"""Results tables for papers, rebuilt from a run's stored episodes alone: the writers.

:func:`write_tables` writes a run's ``table.csv`` (every metric and condition:
:mod:`benchmark.report.aggregation`), ``table.md`` (:mod:`benchmark.report.markdown`)
and ``table.tex`` (:mod:`benchmark.report.latex`), its comparisons and plots;
:func:`write_summary` puts chosen rows of several runs into one table.

``table.md`` and ``table.tex`` (booktabs) show chosen columns
(:data:`~benchmark.report.selection.MARKDOWN_COLUMNS`, and the compact
:data:`~benchmark.report.selection.LATEX_COLUMNS`, by default) and conditions: mean ±
std with the interval in brackets (a constant without either), the best value of each
column and condition in bold (the direction each metric declares), headers grouped by
evaluation kind with units, and the seeds, budget and kinds in the caption
(:mod:`benchmark.report.notes`). A row built on fewer seeds than asked for has a dagger
(and ``n/N`` seeds in Markdown), and a note says which (a line under the Markdown
table, the end of the LaTeX caption); a row without a finished seed shows "—".
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import pandas as pd

from benchmark.errors import UserInputError
from benchmark.report.formats import checkpoint_digits
from benchmark.report.latex import to_latex
from benchmark.report.legacy import columns_for_kinds, current_kinds
from benchmark.report.markdown import to_markdown
from benchmark.report.notes import NO_REFERENCE_NOTE, table_notes
from benchmark.report.run_tables import RunTables, run_tables
from benchmark.report.selection import (
    LATEX_COLUMNS,
    MARKDOWN_COLUMNS,
    check_columns,
    select_agents,
    select_conditions,
    with_agent_figures,
)
from benchmark.run_store import RunStore, atomic_write, write_text


def run_comparisons_of(
    run: RunTables,
    reference: str | None = None,
    compare: Sequence[str] | None = None,
    source: str = "--reference",
) -> pd.DataFrame:
    """The comparisons of a run (:mod:`benchmark.report.comparisons`) against
    ``reference`` (default: the scenario's ``report.reference``, else its ``lmi`` row),
    over the headline metrics, the scenario's ``report.compare`` and ``compare``; no
    rows where the run has no reference. ``source`` names ``reference`` in messages.
    A scenario's written-out conditions are compared here; the cells of its test grid
    are compared in its safe-region map, whose verdicts are adjusted for the number of
    cells (:func:`benchmark.report.safe_region.cell_comparisons`), and have no rows
    here, where an unadjusted verdict per cell would mark about one in twenty by chance."""
    from benchmark.report.comparisons import (
        COLUMNS,
        compared_metric_keys,
        resolve_reference,
        run_comparisons,
    )

    scenario = run.manifest.scenario
    label = resolve_reference(scenario, run.plan.agents, reference, source)
    metrics = compared_metric_keys(scenario, compare)
    if label is None:
        return pd.DataFrame(columns=list(COLUMNS))
    written = {t.name for t in scenario.test}
    conditions = [c for c in run.plan.conditions if scenario.test_grid is None or c in written]
    if reference is not None:
        for condition in conditions:
            ran = run.cells.loc[run.cells["condition"] == condition, "agent"]
            if label not in set(ran):
                raise UserInputError(
                    source,
                    found=f"{label}, which has no finished cell under {condition}",
                    expected=f"an agent that ran under {condition}: "
                    + ", ".join(a for a in run.plan.agents if a in set(ran)),
                )
    return run_comparisons(
        scenario.name,
        run.cells,
        current_kinds(run.episodes),
        run.plan.agents,
        conditions,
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
    scenario = run.manifest.scenario
    written = [t.name for t in scenario.test]
    grid = scenario.test_grid
    chosen = select_conditions(run.table, conditions or (written if grid else None))
    md_columns = (
        check_columns(columns)
        if columns
        else with_agent_figures(columns_for_kinds(MARKDOWN_COLUMNS, run.kinds), run.table)
    )
    tex_columns = check_columns(columns) if columns else columns_for_kinds(LATEX_COLUMNS, run.kinds)
    comparisons = run_comparisons_of(run, reference, compare)
    section, marks, tex_comparison = _comparison_parts(comparisons, chosen)
    if comparisons.empty and len(run.plan.agents) > 1:
        section = f"## Comparisons\n\n{NO_REFERENCE_NOTE}.\n"
    if grid is not None:
        from benchmark.report.comparisons import resolve_reference
        from benchmark.report.safe_region import write_safe_region

        label = resolve_reference(scenario, run.plan.agents, reference)
        section += "\n" + write_safe_region(store, run.episodes, grid, run.plan.agents, label)
    name, description = scenario.name, scenario.description
    atomic_write(store.root / "table.csv", lambda tmp: run.table.to_csv(tmp, index=False))
    atomic_write(store.root / "comparisons.csv", lambda tmp: comparisons.to_csv(tmp, index=False))
    atomic_write(
        store.root / "checkpoints.csv", lambda tmp: run.checkpoints.to_csv(tmp, index=False)
    )
    digits = checkpoint_digits([run.manifest.budget])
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
        written if grid else run.plan.conditions,
        run.plan.seeds,
        training=run.training,
        comparisons=comparisons[comparisons["condition"].isin(written)] if grid else comparisons,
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
    labels = _run_labels(roots, [r.manifest.scenario.name for r in runs])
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
    chosen = check_columns(columns) if columns else columns_for_kinds(LATEX_COLUMNS, kinds)
    shown = [r for r in runs if r.name in set(table["scenario"])]
    notes = table_notes(shown, chosen)
    compared = pd.concat(comparisons, ignore_index=True)
    section, marks, tex_comparison = _comparison_parts(compared, table)
    title = "Summary of " + ", ".join(dict.fromkeys(table["scenario"]))
    digits = checkpoint_digits(r.manifest.budget for r in shown)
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
