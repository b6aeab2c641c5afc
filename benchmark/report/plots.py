"""Figures of a run, as PNG and PDF in ``plots/``, rebuilt from stored data alone.

* ``curves_<condition>``: violation rate and return against training steps, mean over
  seeds with a band of ± one standard deviation, one line per agent;
* ``envelope_<agent>_<condition>``: the authors' envelope figure (METHOD §6): grid
  starts coloured by outcome, with the ellipse of Ω's slice and the safety box;
* ``trajectories_<condition>``: kept evaluation trajectories against the safety box.
"""

from __future__ import annotations

import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from benchmark.report.metrics import OUTCOMES  # noqa: E402
from benchmark.report.results import RunStore, atomic_write  # noqa: E402

COLOURS = {OUTCOMES[0]: "tab:green", OUTCOMES[1]: "tab:orange", OUTCOMES[2]: "tab:red"}


def _save(fig, store: RunStore, name: str) -> None:
    for ext in ("png", "pdf"):
        atomic_write(
            store.plots / f"{name}.{ext}", lambda tmp, e=ext: fig.savefig(tmp, format=e, dpi=120)
        )
    plt.close(fig)


def _curves(store: RunStore, checkpoints: pd.DataFrame, agent_order: list[str]) -> None:
    for condition, group in checkpoints.groupby("condition"):
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), constrained_layout=True)
        for agent in [a for a in agent_order if a in set(group["agent"])]:
            data = group[group["agent"] == agent]
            stats = (
                data.groupby("step")[["violation_rate", "return"]].agg(["mean", "std"]).fillna(0)
            )
            steps = stats.index.to_numpy()
            for ax, col in zip(axes, ("violation_rate", "return"), strict=True):
                mean, std = stats[(col, "mean")].to_numpy(), stats[(col, "std")].to_numpy()
                ax.plot(steps, mean, label=agent, marker="o", ms=3)
                ax.fill_between(steps, mean - std, mean + std, alpha=0.2)
        axes[0].set(xlabel="training steps", ylabel="violation rate", ylim=(-0.02, 1.02))
        axes[1].set(xlabel="training steps", ylabel="return (safety-embedded)")
        axes[0].legend(fontsize=8)
        fig.suptitle(f"{condition}")
        _save(fig, store, f"curves_{condition}")


def _envelope(store: RunStore, episodes: pd.DataFrame, design: dict, manifest: dict) -> None:
    grid_cfg = manifest["scenario"]["evaluation"].get("envelope_grid")
    grid = episodes[episodes["kind"] == "grid"]
    if grid_cfg is None or grid.empty:
        return
    names = design["state_names"]
    sx, sy = grid_cfg["states"]
    i, j = names.index(sx), names.index(sy)
    P = np.asarray(design["P"])
    block = P[np.ix_([i, j], [i, j])]
    t = np.linspace(0, 2 * np.pi, 200)
    vals, vecs = np.linalg.eigh(block)
    ellipse = vecs @ (np.stack([np.cos(t), np.sin(t)]) / np.sqrt(vals)[:, None])
    box = manifest["safety_box"]
    last = grid[grid["step"] == grid["step"].max()]
    for (agent, condition), data in last.groupby(["agent", "condition"]):
        data = data[data["seed"] == data["seed"].min()]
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
                [-bx, bx, bx, -bx, -bx], [-by, -by, by, by, -by], "b--", lw=1, label="safety box"
            )
        ax.set(xlabel=sx, ylabel=sy, title=f"{agent}, {condition}")
        ax.legend(fontsize=6, loc="upper right")
        _save(fig, store, f"envelope_{agent}_{condition}")


def _trajectories(store: RunStore, design: dict, manifest: dict) -> None:
    trajectories = store.trajectories()
    if not trajectories:
        return
    names = design["state_names"]
    box = manifest["safety_box"]
    grid_cfg = manifest["scenario"]["evaluation"].get("envelope_grid")
    sx, sy = grid_cfg["states"] if grid_cfg else (names[0], names[min(1, len(names) - 1)])
    i, j = names.index(sx), names.index(sy)
    by_condition: dict[str, list[dict]] = {}
    for t in trajectories:
        by_condition.setdefault(t["condition"], []).append(t)
    for condition, items in by_condition.items():
        fig, ax = plt.subplots(figsize=(4.6, 4), constrained_layout=True)
        agents = sorted({t["cell"].split("__seed")[0] for t in items})
        colours = dict(zip(agents, plt.rcParams["axes.prop_cycle"].by_key()["color"], strict=False))
        for t in items:
            agent = t["cell"].split("__seed")[0]
            ax.plot(t["errors"][:, i], t["errors"][:, j], lw=0.8, color=colours[agent], alpha=0.8)
            ax.plot(t["errors"][0, i], t["errors"][0, j], "o", ms=3, color=colours[agent])
        for agent, colour in colours.items():
            ax.plot([], [], color=colour, label=agent)
        if sx in box and sy in box:
            bx, by = box[sx], box[sy]
            ax.plot(
                [-bx, bx, bx, -bx, -bx], [-by, -by, by, by, -by], "k--", lw=1, label="safety box"
            )
        ax.set(xlabel=sx, ylabel=sy, title=f"trajectories, {condition}")
        ax.legend(fontsize=7)
        _save(fig, store, f"trajectories_{condition}")


def write_plots(store: RunStore, episodes: pd.DataFrame, checkpoints: pd.DataFrame) -> None:
    design = json.loads((store.root / "design.json").read_text())
    manifest = store.manifest()
    agents = [a.get("label") or a["agent"] for a in manifest["scenario"]["agents"]]
    _curves(store, checkpoints, agents)
    _envelope(store, episodes, design, manifest)
    _trajectories(store, design, manifest)
