"""The safe-region map of a run whose scenario has a ``test_grid`` (issue 29): where on
the grid of plant parameters (the A1's floor friction × velocity command) each agent
keeps the plant safe, and how far that region reaches against the reference agent's.

Per agent, seed and grid cell, at the cell's last checkpoint, over the random-start
episodes of every kind (:func:`cell_outcomes`):

* ``failure_rate``: the share of episodes ended by a fall (the A1), a plant failure or
  the agent's numerical failure (:func:`~benchmark.report.metrics.episode_failed`);
* ``violation_rate``: the share of episodes that left the safety box (the unsafe share
  of plants without falls, such as the cart-pole);
* ``tracking_rms``: the mean tracking error of the cell's episodes where none failed
  (where the robot walks), else NaN.

Per agent and seed, two scalars (:func:`region_shares`): the **safe-region share**, the
share of grid cells with no failure from any start, and the **violation-free share**,
the share with no violation from any start. :func:`share_table` gives each agent's mean
and 95 % interval over seeds and its comparison against the reference agent;
:func:`cell_comparisons` compares each cell's failure and violation rates against the
reference's, with the statistics of :mod:`benchmark.report.comparisons` (the episodes
resampled within seeds, paired by seed and episode), its verdicts adjusted over the
cells (Benjamini–Hochberg, a 5 % false discovery rate per agent and rate).

:func:`write_safe_region` writes ``safe_region_cells.csv``, ``safe_region_cell_comparisons.csv``,
``safe_region_seed_shares.csv`` (the shares per agent and seed), ``safe_region_share.csv``
(:func:`share_table`), the share table's Markdown section, and per agent the figure
``safe_region_<agent>`` (heatmaps of the mean over seeds) and, beside the reference, the
figure ``safe_region_<agent>_vs_<reference>`` (the difference, each cell marked by its
verdict: ``+`` better, ``-`` worse, ``=`` no detectable difference, ``?`` not compared).
Figures need a grid of one or two parameters (rows: the first, columns: the second).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

from benchmark.report.comparison_statistics import ALPHA, Samples, benjamini_hochberg
from benchmark.report.comparisons import compare, comparison_rng
from benchmark.report.legacy import current_kinds
from benchmark.report.metrics import RANDOM_KINDS, episode_failed, seed_statistics
from benchmark.report.plots import plt, save_figure
from benchmark.run_store import RunStore, atomic_write
from benchmark.scenario_file import TestGrid

CELL_KEYS = ["agent", "seed", "condition"]
MAPPED = ("failure_rate", "violation_rate")
"""The per-cell rates the map compares against the reference (lower is better)."""
SHARES = {
    "safe_region_share": ("failure_rate", "cells with no failure (A1: no fall) from any start"),
    "violation_free_share": ("violation_rate", "cells with no violation from any start"),
}
"""Per share of :func:`region_shares`: the rate that is zero in its cells, and what it counts."""
VERDICT_MARKS = {
    "better": "+",
    "worse": "-",
    "no detectable difference": "=",
    "not compared": "?",
}


def grid_episodes(episodes: pd.DataFrame, cells: Sequence[str]) -> pd.DataFrame:
    """The random-start episodes of the grid's ``cells`` (condition names) at each
    cell's last checkpoint, with ``failed`` and ``violated`` as 0/1 floats and
    ``episode_id`` (kind and index: the same start for every agent of a seed)."""
    rows = current_kinds(episodes)
    rows = rows[rows["kind"].isin(RANDOM_KINDS) & rows["condition"].isin(list(cells))]
    last = rows.groupby(CELL_KEYS)["step"].transform("max")
    rows = rows[rows["step"] == last]
    return rows.assign(
        failed=episode_failed(rows).astype(float),
        violated=rows["violated"].astype(float),
        episode_id=rows["kind"] + rows["episode"].astype(str),
    )


def cell_outcomes(rows: pd.DataFrame) -> pd.DataFrame:
    """Per agent, seed and cell of :func:`grid_episodes`' ``rows``: ``episodes``,
    ``failure_rate``, ``violation_rate`` and ``tracking_rms`` (module docstring)."""
    out = (
        rows.groupby(CELL_KEYS)
        .agg(
            episodes=("failed", "size"),
            failure_rate=("failed", "mean"),
            violation_rate=("violated", "mean"),
            tracking_rms=("tracking_rms", "mean"),
        )
        .reset_index()
    )
    out.loc[out["failure_rate"] > 0, "tracking_rms"] = math.nan
    return out


def region_shares(outcomes: pd.DataFrame, cells: Sequence[str]) -> pd.DataFrame:
    """Per agent and seed: the shares of :data:`SHARES` over the grid's ``cells``, NaN
    for a seed that lacks a cell (``cells_measured`` says how many it has)."""
    rows = []
    for (agent, seed), group in outcomes.groupby(["agent", "seed"]):
        measured = group[group["condition"].isin(list(cells))]
        row = {"agent": agent, "seed": seed, "cells_measured": len(measured)}
        for share, (rate, _) in SHARES.items():
            complete = len(measured) == len(cells)
            row[share] = float((measured[rate] == 0).mean()) if complete else math.nan
        rows.append(row)
    return pd.DataFrame(rows, columns=["agent", "seed", "cells_measured", *SHARES])


def _seed_samples(shares: pd.DataFrame, agent: str, column: str) -> Samples:
    rows = shares[(shares["agent"] == agent) & shares[column].notna()].sort_values("seed")
    return Samples(rows["seed"].to_numpy(), rows[column].to_numpy(dtype=float))


def share_table(shares: pd.DataFrame, agents: Sequence[str], reference: str | None) -> pd.DataFrame:
    """Per share of :data:`SHARES` and agent (in ``agents``' order): the seeds, mean,
    std and 95 % Student-t interval over seeds, and against ``reference`` (higher is
    better) the difference of means with its bootstrap interval, p and the verdict of
    :func:`~benchmark.report.comparisons.compare` (empty for the reference itself)."""
    rows = []
    for share in SHARES:
        for agent in agents:
            own = _seed_samples(shares, agent, share)
            row = {"share": share, "agent": agent, "seeds": len(own.seeds)}
            row.update(seed_statistics(own.values))
            if reference is not None and agent != reference:
                ref = _seed_samples(shares, reference, share)
                figures = compare(own, ref, "higher", comparison_rng(share, agent, reference))
                row.update(
                    {
                        k: figures[k]
                        for k in (
                            "difference",
                            "difference_ci95_low",
                            "difference_ci95_high",
                            "p_value",
                            "verdict",
                            "seeds_to_decide",
                            "seeds_to_decide_method",
                        )
                    }  # fmt: skip
                )
            rows.append(row)
    return pd.DataFrame(rows)


def _episode_samples(rows: pd.DataFrame, agent: str, cell: str, column: str) -> Samples:
    """``agent``'s per-seed mean of ``column`` under ``cell``, with each seed's episodes."""
    own = rows[(rows["agent"] == agent) & (rows["condition"] == cell)]
    seeds, values, episodes, ids = [], [], [], []
    for seed, group in own.sort_values(["seed", "episode_id"]).groupby("seed"):
        seeds.append(seed)
        values.append(float(group[column].mean()))
        episodes.append(group[column].to_numpy(dtype=float))
        ids.append(group["episode_id"].to_numpy())
    return Samples(np.array(seeds), np.array(values), tuple(episodes), tuple(ids))


def cell_comparisons(
    rows: pd.DataFrame, agents: Sequence[str], cells: Sequence[str], reference: str
) -> pd.DataFrame:
    """Per agent other than ``reference``, cell and rate of :data:`MAPPED`: the
    comparison of :func:`~benchmark.report.comparisons.compare` against ``reference``
    (lower is better), from :func:`grid_episodes`' ``rows``."""
    columns = {"failure_rate": "failed", "violation_rate": "violated"}
    out, samples = [], []
    for agent in agents:
        if agent == reference:
            continue
        for cell in cells:
            for rate in MAPPED:
                own = _episode_samples(rows, agent, cell, columns[rate])
                ref = _episode_samples(rows, reference, cell, columns[rate])
                rng = comparison_rng(cell, rate, agent, reference)
                figures = compare(own, ref, "lower", rng)
                out.append({"agent": agent, "reference": reference, "condition": cell,
                            "rate": rate, **figures})  # fmt: skip
                samples.append((own, ref))
    return _seeds_over_the_map(_adjusted_over_cells(pd.DataFrame(out)), samples)


def _adjusted_over_cells(compared: pd.DataFrame) -> pd.DataFrame:
    """``compared`` with ``p_adjusted``, the Benjamini–Hochberg adjustment of ``p_value``
    over the cells of each agent and rate (a family of as many tests as cells), and each
    verdict of better or worse kept only where ``p_adjusted < α``: the map's verdicts
    hold at a false discovery rate of 5 % over its cells, where the raw p-values would
    mark about one cell in twenty by chance alone."""
    if compared.empty:
        return compared.assign(p_adjusted=pd.Series(dtype=float))
    families = compared.groupby(["agent", "rate"])["p_value"]
    compared = compared.assign(
        p_adjusted=families.transform(lambda p: benjamini_hochberg(p.to_numpy(dtype=float)))
    )
    cells = families.transform("count")
    decided = compared["verdict"].isin(["better", "worse"])
    dropped = decided & ~(compared["p_adjusted"] < ALPHA)
    compared.loc[dropped, "verdict"] = "no detectable difference"
    compared.loc[dropped, "reason"] = [
        f"p = {p:.3g} alone, {q:.3g} adjusted over the map's {int(m)} cells (Benjamini–Hochberg)"
        for p, q, m in zip(
            compared.loc[dropped, "p_value"],
            compared.loc[dropped, "p_adjusted"],
            cells[dropped],
            strict=True,
        )
    ]
    return compared


def _seeds_over_the_map(
    compared: pd.DataFrame, samples: list[tuple[Samples, Samples]]
) -> pd.DataFrame:
    """``compared`` with the seeds to decide of each undecided cell at the level that
    decides it on the map: 5 % over the ``m`` cells of its agent and rate (Bonferroni,
    α/m), a raw p-value under which its Benjamini–Hochberg adjusted one is below 5 %
    whatever the other cells show; the seeds at 5 % alone would understate it.
    ``samples``: each row's (agent, reference) samples, in ``compared``'s order."""
    cells = compared.groupby(["agent", "rate"])["p_value"].transform("count")
    redo = (compared["verdict"] == "no detectable difference") & (
        compared["seeds_to_decide_method"] != "no difference observed"
    )
    for i in np.flatnonzero(redo.to_numpy()):
        row = compared.iloc[i]
        level = ALPHA / cells.iloc[i]
        rng = comparison_rng(row["condition"], row["rate"], row["agent"], row["reference"])
        figures = compare(*samples[i], "lower", rng, alpha=level)
        compared.loc[compared.index[i], ["seeds_to_decide", "seeds_to_decide_method"]] = [
            figures["seeds_to_decide"],
            f"{figures['seeds_to_decide_method']} (at {level:.2g}: 5 % over the map's "
            f"{int(cells.iloc[i])} cells, Bonferroni)",
        ]
    return compared


def _number(value: float, digits: int = 2) -> str:
    return (
        "—"
        if value is None or (isinstance(value, float) and math.isnan(value))
        else (f"{value:.{digits}f}")
    )


def _p_text(p: float) -> str:
    """``p`` with 3 decimals, or with 3 significant digits where 3 decimals would round a
    p below :data:`ALPHA` up to it (0.0498, not 0.050, beside "better")."""
    text = _number(p, 3)
    return f"{p:.3g}" if p < ALPHA and float(text) >= ALPHA else text


def share_markdown(table: pd.DataFrame, reference: str | None, cells: int) -> str:
    """The Markdown section of :func:`share_table`'s rows."""
    lines = [
        "## Safe region",
        "",
        f"Shares of the test grid's {cells} cells, per seed, mean ± std [95 % interval] "
        "over seeds"
        + (
            f"; against `{reference}`: difference [95 % interval], p, verdict."
            if reference
            else "."
        ),
        "",
        "| share | agent | seeds | mean ± std [95 %] | difference [95 %] | p | verdict "
        "| seeds to decide |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in table.to_dict("records"):
        versus = r.get("verdict")
        compared = isinstance(versus, str)
        lines.append(
            f"| {r['share']} | {r['agent']} | {r['seeds']} | {_number(r['mean'])} ± "
            f"{_number(r['std'])} [{_number(r['ci95_low'])}, {_number(r['ci95_high'])}] | "
            + (
                f"{_number(r['difference'])} [{_number(r['difference_ci95_low'])}, "
                f"{_number(r['difference_ci95_high'])}] | {_p_text(r['p_value'])} | {versus} "
                f"| {_number(r['seeds_to_decide'], 0)} |"
                if compared
                else "| | | |"
            )
        )
    notes = [f"- `{name}`: the share of {what}." for name, (_, what) in SHARES.items()]
    return "\n".join([*lines, "", *notes, ""])


def _matrix(values: pd.Series, grid: TestGrid) -> np.ndarray:
    """Per cell name -> value, as the grid's matrix (rows: first axis; one row for a
    grid of one parameter)."""
    names = [c.name for c in grid.conditions()]
    shape = [len(v) for v in grid.parameters.values()]
    flat = np.array([values.get(name, math.nan) for name in names], dtype=float)
    return flat.reshape(shape if len(shape) == 2 else (1, shape[0]))


def _axes_labels(ax, grid: TestGrid) -> None:
    names = list(grid.parameters)
    columns = grid.parameters[names[-1]]
    ax.set_xticks(range(len(columns)), [f"{v:g}" for v in columns], fontsize=7)
    ax.set_xlabel(names[-1], fontsize=8)
    if len(names) == 2:
        rows = grid.parameters[names[0]]
        ax.set_yticks(range(len(rows)), [f"{v:g}" for v in rows], fontsize=7)
        ax.set_ylabel(names[0], fontsize=8)
    else:
        ax.set_yticks([])


def _heatmap(ax, matrix: np.ndarray, grid: TestGrid, title: str, scale: tuple, marks=None) -> None:
    """One panel: ``matrix`` coloured on ``scale`` (colour map, low, high), each cell
    annotated with its value (and its mark of ``marks``, a matrix of strings)."""
    cmap, low, high = scale
    image = ax.imshow(matrix, cmap=cmap, vmin=low, vmax=high, origin="lower", aspect="auto")
    for (i, j), value in np.ndenumerate(matrix):
        mark = "" if marks is None else f" {marks[i, j]}"
        ax.text(j, i, _number(value) + mark, ha="center", va="center", fontsize=6)
    ax.set_title(title, fontsize=8)
    _axes_labels(ax, grid)
    plt.colorbar(image, ax=ax, fraction=0.046)


def agent_figure(store: RunStore, outcomes: pd.DataFrame, grid: TestGrid, agent: str) -> None:
    """``plots/safe_region_<agent>``: the failure rate, violation rate and walking
    tracking error per cell, means over the agent's seeds."""
    own = outcomes[outcomes["agent"] == agent].groupby("condition")
    seeds = outcomes.loc[outcomes["agent"] == agent, "seed"].nunique()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    panels = (
        ("failure_rate", "failure (fall) rate", ("RdYlGn_r", 0, 1)),
        ("violation_rate", "violation rate", ("RdYlGn_r", 0, 1)),
        ("tracking_rms", "tracking RMS where no start fails", ("viridis", None, None)),
    )
    for ax, (column, title, scale) in zip(axes, panels, strict=True):
        _heatmap(ax, _matrix(own[column].mean(), grid), grid, title, scale)
    fig.suptitle(f"{agent}: safe-region map, mean over {seeds} seed(s)", fontsize=9)
    fig.tight_layout()
    save_figure(fig, store, f"safe_region_{agent}")


def difference_figure(
    store: RunStore, outcomes: pd.DataFrame, comparisons: pd.DataFrame, grid: TestGrid, agent: str
) -> None:
    """``plots/safe_region_<agent>_vs_<reference>``: per cell the agent's mean rate minus
    the reference's, marked by the cell's verdict (module docstring)."""
    reference = str(comparisons["reference"].iloc[0])
    means = {a: outcomes[outcomes["agent"] == a].groupby("condition") for a in (agent, reference)}
    fig, axes = plt.subplots(1, len(MAPPED), figsize=(9, 3.8))
    for ax, rate in zip(axes, MAPPED, strict=True):
        difference = _matrix(means[agent][rate].mean() - means[reference][rate].mean(), grid)
        chosen = comparisons[(comparisons["agent"] == agent) & (comparisons["rate"] == rate)]
        verdicts = chosen.set_index("condition")["verdict"].map(VERDICT_MARKS)
        marks = np.array(
            [verdicts.get(c.name, "?") for c in grid.conditions()], dtype=object
        ).reshape(difference.shape)
        _heatmap(ax, difference, grid, f"{rate}: {agent} − {reference}", ("RdBu_r", -1, 1), marks)
    fig.suptitle(
        f"{agent} against {reference} (+ better, - worse, = no detectable difference, "
        "? not compared)",
        fontsize=9,
    )
    fig.tight_layout()
    save_figure(fig, store, f"safe_region_{agent}_vs_{reference}")


def write_safe_region(
    store: RunStore,
    episodes: pd.DataFrame,
    grid: TestGrid,
    agents: Sequence[str],
    reference: str | None,
) -> str:
    """Write the map's tables and figures (module docstring) from the run's planned
    ``episodes``; returns the share table's Markdown section."""
    cells = [c.name for c in grid.conditions()]
    rows = grid_episodes(episodes, cells)
    outcomes = cell_outcomes(rows)
    per_seed = region_shares(outcomes, cells)
    shares = share_table(per_seed, agents, reference)
    ran = [a for a in agents if a in set(outcomes["agent"])]
    compared = (
        cell_comparisons(rows, ran, cells, reference)
        if reference in ran and len(ran) > 1
        else pd.DataFrame(columns=["agent", "reference", "condition", "rate", "verdict"])
    )
    for name, table in (
        ("safe_region_cells", outcomes),
        ("safe_region_cell_comparisons", compared),
        ("safe_region_seed_shares", per_seed),
        ("safe_region_share", shares),
    ):
        atomic_write(store.root / f"{name}.csv", lambda tmp, t=table: t.to_csv(tmp, index=False))
    if len(grid.parameters) <= 2:
        for agent in ran:
            agent_figure(store, outcomes, grid, agent)
            if not compared.empty and agent != reference:
                difference_figure(store, outcomes, compared, grid, agent)
    return share_markdown(shares, reference, len(cells))
