"""Figures of a run, as PNG and PDF in ``plots/``, rebuilt from stored data alone.

* ``curves_<condition>``: violation rate (Ω starts solid, reset starts dashed) and
  return (Ω starts, else reset starts) against training steps, mean over seeds with a
  band of ± one standard deviation, one line per agent;
* ``safety_<condition>``: the learning curve of safety, the paper's key plot: the unsafe
  share of the envelope grid's Ω starts and the envelope invariance against training
  steps, mean ± one standard deviation over seeds, per agent (a point per checkpoint
  with a grid);
* ``training_violations``: cumulative violating training steps and training episodes
  ended by a violation against training steps, mean ± one standard deviation over
  seeds, per learning agent;
* ``envelope_<agent>_<condition>``: the authors' envelope figure (METHOD §6): grid
  starts coloured by outcome, with the ellipse of Ω's slice and the safety box;
* ``trajectories_<condition>``: kept evaluation trajectories against the safety box.

Every agent the run asked for appears in each figure: its legend entry (or, for its own
envelope figure, the title) says "no finished seed" where it has none, and ``(n/N
seeds)`` where fewer seeds than asked for finished. An agent keeps one colour in every
figure. PDFs carry no creation date, so a rebuild from the same data gives the same files.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from benchmark.report.manifest import RunManifest, read_manifest  # noqa: E402
from benchmark.report.metrics import OUTCOMES  # noqa: E402
from benchmark.run_store import RunStore, atomic_write  # noqa: E402

COLOURS = {OUTCOMES[0]: "tab:green", OUTCOMES[1]: "tab:orange", OUTCOMES[2]: "tab:red"}
METADATA = {"png": None, "pdf": {"CreationDate": None}}  # no date: rebuilds are identical


def save_figure(fig: Figure, store: RunStore, name: str) -> None:
    """Write ``plots/<name>.png`` and ``.pdf`` and close the figure."""
    for ext, metadata in METADATA.items():
        atomic_write(
            store.plots / f"{name}.{ext}",
            lambda tmp, e=ext, m=metadata: fig.savefig(tmp, format=e, dpi=120, metadata=m),
        )
    plt.close(fig)


def _colours(agents: Sequence[str]) -> dict[str, str]:
    """One colour per agent of the run, the same in every figure."""
    return {agent: f"C{i % 10}" for i, agent in enumerate(agents)}


def legend_label(agent: str, finished: int, asked: int) -> str:
    """An agent's legend entry: its name, and on how many of the seeds asked for it stands."""
    if finished == 0:
        return f"{agent}: no finished seed"
    return agent if finished == asked else f"{agent} ({finished}/{asked} seeds)"


def _missing(ax: Axes, label: str, colour: str) -> None:
    """A legend entry, with nothing drawn, for an agent that has no data in a figure."""
    ax.plot([], [], ls="none", marker="x", color=colour, label=label)


def _band(ax: Axes, data: pd.DataFrame, column: str, colour: str, **style) -> bool:
    """Mean over seeds of ``column`` against ``step``, with a band of ± one std (none
    for one seed); False (nothing drawn) where the column has no value (or is absent:
    a cell stored before it was recorded)."""
    if column not in data:
        return False
    data = data[["step", column]].dropna()
    if data.empty:
        return False
    stats = data.groupby("step")[column].agg(["mean", "std"])
    steps, mean = stats.index.to_numpy(), stats["mean"].to_numpy()
    std = stats["std"].fillna(0).to_numpy()
    ax.plot(steps, mean, marker="o", ms=3, color=colour, **style)
    ax.fill_between(steps, mean - std, mean + std, alpha=0.2, color=colour)
    return True


def _agent_lines(
    axes: Sequence[Axes],
    data: pd.DataFrame,
    columns: Sequence[Sequence[tuple[str, str]]],
    label: str,
    colour: str,
) -> None:
    """One agent's lines: on ``axes[i]`` each ``(column, linestyle)`` of ``columns[i]``
    that has values; the legend entry (on ``axes[0]``) marks an agent with none."""
    drawn = False
    for ax, wanted in zip(axes, columns, strict=True):
        for column, style in wanted:
            drawn |= _band(ax, data, column, colour, ls=style)
    if drawn:
        axes[0].plot([], [], color=colour, label=label)
    else:
        _missing(axes[0], label, colour)


def _per_condition(
    checkpoints: pd.DataFrame,
    agents: Sequence[str],
    conditions: Sequence[str],
    asked: int,
    columns: Sequence[Sequence[tuple[str, str]]],
) -> Iterator[tuple[str, Figure, Sequence[Axes]]]:
    """Per condition, a figure of two axes with every agent's lines of ``columns``
    against training steps (:func:`_agent_lines`): ``(condition, figure, axes)``."""
    colours = _colours(agents)
    for condition in conditions:
        group = checkpoints[checkpoints["condition"] == condition]
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), constrained_layout=True)
        for agent in agents:
            data = group[group["agent"] == agent]
            label = legend_label(agent, data["seed"].nunique(), asked)
            _agent_lines(axes, data, columns, label, colours[agent])
        yield condition, fig, axes


def _curves(
    store: RunStore,
    checkpoints: pd.DataFrame,
    agents: Sequence[str],
    conditions: Sequence[str],
    asked: int,
) -> None:
    """Violation rate and return against training steps, one figure per condition."""
    has_omega = checkpoints["violation_rate_omega"].notna().any()
    ret = "return_omega" if has_omega else "return_reset"
    rates = [("violation_rate_omega", "-"), ("violation_rate_reset", "--")]
    figures = _per_condition(checkpoints, agents, conditions, asked, [rates, [(ret, "-")]])
    for condition, fig, axes in figures:
        for kind, style in (("Ω starts", "-"), ("reset starts", "--")):
            axes[0].plot([], [], color="k", ls=style, label=kind)
        axes[0].set(xlabel="training steps", ylabel="violation rate", ylim=(-0.02, 1.02))
        kind = "Ω starts" if has_omega else "reset starts"
        axes[1].set(xlabel="training steps", ylabel=f"return (safety-embedded, {kind})")
        axes[0].legend(fontsize=8)
        fig.suptitle(f"{condition} (band: ± 1 std over seeds)")
        save_figure(fig, store, f"curves_{condition}")


def _safety(
    store: RunStore,
    checkpoints: pd.DataFrame,
    agents: Sequence[str],
    conditions: Sequence[str],
    asked: int,
) -> None:
    """The learning curve of safety from the envelope grid's Ω starts: unsafe share and
    envelope invariance against training steps, one figure per condition."""
    if checkpoints["envelope_invariance"].isna().all():
        return
    columns = [[("violation_rate_grid", "-")], [("envelope_invariance", "-")]]
    for condition, fig, axes in _per_condition(checkpoints, agents, conditions, asked, columns):
        axes[0].set(xlabel="training steps", ylabel="unsafe share of Ω starts", ylim=(-0.02, 1.02))
        axes[1].set(xlabel="training steps", ylabel="envelope invariance", ylim=(-0.02, 1.02))
        axes[0].legend(fontsize=8)
        fig.suptitle(f"{condition}: envelope grid, starts in Ω (band: ± 1 std over seeds)")
        save_figure(fig, store, f"safety_{condition}")


def _training(store: RunStore, training: pd.DataFrame, agents: Sequence[str], asked: int) -> None:
    """Cumulative violating training steps and episodes ended by a violation against
    training steps, per learning agent (agents without training counts: none drawn)."""
    if training.empty:
        return
    colours = _colours(agents)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), constrained_layout=True)
    for agent in agents:
        data = training[training["agent"] == agent]
        if data.empty:
            continue
        label = legend_label(agent, data["seed"].nunique(), asked)
        columns = [[("violation_steps", "-")], [("violation_episodes", "-")]]
        _agent_lines(axes, data, columns, label, colours[agent])
    axes[0].set(xlabel="training steps", ylabel="cumulative violating steps")
    axes[1].set(xlabel="training steps", ylabel="cumulative episodes ended by a violation")
    axes[0].legend(fontsize=8)
    fig.suptitle("safety during training, learning agents (band: ± 1 std over seeds)")
    save_figure(fig, store, "training_violations")


def _envelope(
    store: RunStore,
    episodes: pd.DataFrame,
    design: dict,
    manifest: RunManifest,
    agents: Sequence[str],
    conditions: Sequence[str],
) -> None:
    """One figure per agent and condition: the final grid of the agent's lowest finished
    seed; an agent without a finished seed gets the empty frame, titled so."""
    grid_spec = manifest.scenario.evaluation.envelope_grid
    grid = episodes[episodes["kind"] == "grid"]
    if grid_spec is None or grid.empty:
        return
    names = design["state_names"]
    sx, sy = grid_spec.states
    i, j = names.index(sx), names.index(sy)
    P = np.asarray(design["P"])
    block = P[np.ix_([i, j], [i, j])]
    t = np.linspace(0, 2 * np.pi, 200)
    vals, vecs = np.linalg.eigh(block)
    ellipse = vecs @ (np.stack([np.cos(t), np.sin(t)]) / np.sqrt(vals)[:, None])
    box = manifest.safety_box
    last = grid[grid["step"] == grid["step"].max()]
    for agent in agents:
        for condition in conditions:
            data = last[(last["agent"] == agent) & (last["condition"] == condition)]
            if data.empty:
                title = f"{agent}, {condition}: no finished seed"
            else:
                seed = int(data["seed"].min())
                data = data[data["seed"] == seed]
                title = f"{agent}, {condition} (seed {seed})"
            fig, ax = plt.subplots(figsize=(4.2, 4), constrained_layout=True)
            for outcome, colour in COLOURS.items():
                sel = data[data["outcome"] == outcome]
                ax.scatter(
                    sel[f"start_{sx}"], sel[f"start_{sy}"], s=6, c=colour, label=outcome, marker="s"
                )
            ax.plot(ellipse[0], ellipse[1], "k-", lw=1.2, label="Ω slice")
            if sx in box and sy in box:
                bx, by = box[sx], box[sy]
                ax.plot(
                    [-bx, bx, bx, -bx, -bx],
                    [-by, -by, by, by, -by],
                    "b--",
                    lw=1,
                    label="safety box",
                )
            ax.set(xlabel=sx, ylabel=sy, title=title)
            ax.legend(fontsize=6, loc="upper right")
            save_figure(fig, store, f"envelope_{agent}_{condition}")


def _trajectories(
    store: RunStore,
    design: dict,
    manifest: RunManifest,
    agents: Sequence[str],
    conditions: Sequence[str],
    seeds: Sequence[int],
    finished: pd.Series,
) -> None:
    """Kept trajectories of the planned cells, one figure per condition; ``finished`` is
    the number of finished seeds by agent and condition."""
    planned = {f"{a}__seed{s}" for a in agents for s in seeds}  # run.training.Cell.key
    trajectories = [t for t in store.trajectories() if t["cell"] in planned]
    if not trajectories:
        return
    names = design["state_names"]
    box = manifest.safety_box
    grid_spec = manifest.scenario.evaluation.envelope_grid
    sx, sy = grid_spec.states if grid_spec else (names[0], names[min(1, len(names) - 1)])
    i, j = names.index(sx), names.index(sy)
    colours = _colours(agents)
    for condition in conditions:
        fig, ax = plt.subplots(figsize=(4.6, 4), constrained_layout=True)
        for t in trajectories:
            if t["condition"] != condition:
                continue
            colour = colours[t["cell"].split("__seed")[0]]
            ax.plot(t["errors"][:, i], t["errors"][:, j], lw=0.8, color=colour, alpha=0.8)
            ax.plot(t["errors"][0, i], t["errors"][0, j], "o", ms=3, color=colour)
        for agent in agents:
            count = int(finished.get((agent, condition), 0))
            label = legend_label(agent, count, len(seeds))
            if count:
                ax.plot([], [], color=colours[agent], label=label)
            else:
                _missing(ax, label, colours[agent])
        if sx in box and sy in box:
            bx, by = box[sx], box[sy]
            ax.plot(
                [-bx, bx, bx, -bx, -bx], [-by, -by, by, by, -by], "k--", lw=1, label="safety box"
            )
        ax.set(xlabel=sx, ylabel=sy, title=f"trajectories, {condition}")
        ax.legend(fontsize=7)
        save_figure(fig, store, f"trajectories_{condition}")


def _comparisons(
    store: RunStore, comparisons: pd.DataFrame, agents: Sequence[str], conditions: Sequence[str]
) -> None:
    """``comparisons``: per condition (columns) and compared metric (rows), each agent's
    probability of improvement over the reference with its 95 % interval (rliable's
    style), 0.5 marked; a verdict of better or worse in bold."""
    compared = comparisons[comparisons["verdict"] != "not compared"]
    if compared.empty:
        return
    metrics = list(dict.fromkeys(compared["metric"]))
    shown = [a for a in agents if a in set(compared["agent"])]
    colours = _colours(agents)
    fig, axes = plt.subplots(
        len(metrics),
        len(conditions),
        figsize=(max(5.0, 3.2 * len(conditions)), 0.5 + (0.35 * len(shown) + 0.6) * len(metrics)),
        squeeze=False,
        sharex=True,
    )
    for i, key in enumerate(metrics):
        for j, condition in enumerate(conditions):
            ax = axes[i, j]
            rows = compared[(compared["metric"] == key) & (compared["condition"] == condition)]
            ax.axvline(0.5, color="grey", linewidth=0.8, linestyle="--")
            for y, agent in enumerate(shown):
                row = rows[rows["agent"] == agent]
                if row.empty:
                    continue
                r = row.iloc[0]
                low, high = (r[f"probability_of_improvement_ci95_{s}"] for s in ("low", "high"))
                # the interval from its ends: with few seeds and ties a percentile interval
                # of resampled seeds can leave out the point value itself
                ax.hlines(y, low, high, color=colours[agent], linewidth=1.2)
                ax.plot([low, high], [y, y], "|", color=colours[agent], markersize=7)
                ax.plot(r["probability_of_improvement"], y, "o", color=colours[agent])
            ax.set_yticks(range(len(shown)))
            labels = ax.set_yticklabels(shown if j == 0 else [""] * len(shown), fontsize=8)
            for label, agent in zip(labels, shown, strict=True):
                row = rows[rows["agent"] == agent]
                if not row.empty and row.iloc[0]["verdict"] in ("better", "worse"):
                    label.set_fontweight("bold")
            ax.set_ylim(-0.6, len(shown) - 0.4)
            ax.set_xlim(-0.02, 1.02)
            ax.set_title(f"{condition}: {key}", fontsize=8)
            if i == len(metrics) - 1:
                ax.set_xlabel("P(agent better than reference)", fontsize=8)
    reference = ", ".join(dict.fromkeys(compared["reference"]))
    fig.suptitle(f"probability of improvement over {reference} (95 % intervals)", fontsize=9)
    fig.tight_layout()
    save_figure(fig, store, "comparisons")


def write_plots(
    store: RunStore,
    episodes: pd.DataFrame,
    checkpoints: pd.DataFrame,
    agents: Sequence[str],
    conditions: Sequence[str],
    seeds: Sequence[int],
    training: pd.DataFrame | None = None,
    comparisons: pd.DataFrame | None = None,
) -> None:
    """Every figure of a run from its planned data: the episodes and checkpoints of the
    ``agents`` × ``seeds`` × ``conditions`` the manifest asks for (agents in its order),
    the cumulative training counts (one row per agent, seed and checkpoint) and the
    comparisons against the reference (``comparisons.csv``'s rows)."""
    design = json.loads((store.root / "design.json").read_text())
    manifest = read_manifest(store)
    finished = checkpoints.groupby(["agent", "condition"])["seed"].nunique()
    _curves(store, checkpoints, agents, conditions, len(seeds))
    _safety(store, checkpoints, agents, conditions, len(seeds))
    if training is not None:
        _training(store, training, agents, len(seeds))
    _envelope(store, episodes, design, manifest, agents, conditions)
    _trajectories(store, design, manifest, agents, conditions, seeds, finished)
    if comparisons is not None:
        _comparisons(store, comparisons, agents, conditions)
