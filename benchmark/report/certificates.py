"""The certificates of a run (``certificates/<key>.json``, ``benchmark certify``; those
on the plant's nonlinear step in ``certificates/plant/``; those at another disturbance
bound than the scenario's declared one (``--disturbance D``) in a further folder
``disturbance-<D>/`` of either, so that one bound never overwrites another) in its tables
and figures.

* :func:`with_certificates`: from the linear model's certificates, the cell table's
  columns ``certified_share`` (the sound lower bound of the certified share of Ω's
  volume; a partial certificate's too, its certified boxes being proven) and
  ``falsified`` (1 where a counterexample was found, else 0), NaN for a cell without a
  certificate; the same for every condition of the cell, as the certificate is of the
  cell's agent;
* :func:`plot_certificate`: ``plots/certificate_<key>`` (``certificate_plant_<key>``
  on the plant's step), the boxes of the slice of Ω
  through the grid's plane (the other states at 0) coloured by outcome, with the
  envelope grid's outcomes of its starts in Ω (small dots, so that the boxes show
  between them) of the cell's first condition at its last checkpoint.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pandas as pd

from benchmark.run_store import RunStore

FOLDER = "certificates"
STATUS_COLOURS = {"certified": "#b7e4c7", "falsified": "#f4a6a6", "undecided": "#d9d9d9"}


LINEAR = "linear"
"""The model whose certificates fill the tables' columns."""


def bound_folder(disturbance: float | None) -> str | None:
    """The folder of the certificates at the bound ``disturbance`` given on the command
    line (``disturbance-<D>``, ``D`` with the fewest digits that write it back exactly), or
    None for the scenario's declared bound."""
    return None if disturbance is None else f"disturbance-{float(disturbance)!r}"


def certificate_path(
    store: RunStore, key: str, model: str = LINEAR, bound: str | None = None
) -> Any:
    """``certificates/<key>.json`` of the run on the linear model at the declared bound,
    ``certificates/<model>/<key>.json`` on another model (``plant``), each with the
    folder ``bound`` (:func:`bound_folder`) before the file at another bound."""
    folder = store.root / FOLDER
    if model != LINEAR:
        folder = folder / model
    if bound is not None:
        folder = folder / bound
    return folder / f"{key}.json"


def figure_name(key: str, model: str = LINEAR, bound: str | None = None) -> str:
    """``certificate_<key>``, with the model (not the linear one) and the bound folder
    (:func:`bound_folder`) before the key where given."""
    parts = ["certificate", *([model] if model != LINEAR else []), *([bound] if bound else [])]
    return "_".join([*parts, key])


def with_certificates(cells: pd.DataFrame, store: RunStore) -> pd.DataFrame:
    """``cells`` with ``certified_share`` and ``falsified`` from the certificates."""
    shares, falsified = [], []
    for agent, seed in zip(cells["agent"], cells["seed"], strict=True):
        path = certificate_path(store, f"{agent}__seed{int(seed)}")
        if path.is_file():
            data = json.loads(path.read_text())
            shares.append(float(data["certified_share"]))
            falsified.append(1.0 if data["status"] == "falsified" else 0.0)
        else:
            shares.append(math.nan)
            falsified.append(math.nan)
    return cells.assign(certified_share=shares, falsified=falsified)


def plot_certificate(
    store: RunStore,
    key: str,
    result: Any,
    design: Any,
    scenario: Any,
    model: str = LINEAR,
    bound: str | None = None,
) -> None:
    """``plots/<figure_name>`` (:func:`figure_name`; module docstring)."""
    from matplotlib.collections import PolyCollection

    from benchmark.report.plots import COLOURS, plt, save_figure

    grid_cfg = scenario.file.evaluation.envelope_grid
    names = list(design.model.state_names)
    sx, sy = grid_cfg.states if grid_cfg is not None else names[:2]
    i, j = names.index(sx), names.index(sy)
    others = [k for k in range(len(names)) if k not in (i, j)]
    fig, ax = plt.subplots(figsize=(4.4, 4), constrained_layout=True)
    for status, colour in STATUS_COLOURS.items():
        centre, half = result.boxes[status]
        on_slice = np.all(np.abs(centre[:, others]) <= half[:, others], axis=1)
        c, h = centre[on_slice][:, [i, j]], half[on_slice][:, [i, j]]
        corners = np.stack([c - h, c + [[1, -1]] * h, c + h, c + [[-1, 1]] * h], axis=1)
        ax.add_collection(PolyCollection(corners, facecolors=colour, linewidths=0, zorder=1))
        ax.fill([], [], color=colour, label=status)
    P = np.asarray(design.P)
    block = P[np.ix_([i, j], [i, j])]
    t = np.linspace(0, 2 * np.pi, 200)
    vals, vecs = np.linalg.eigh(block)
    ellipse = vecs @ (np.stack([np.cos(t), np.sin(t)]) / np.sqrt(vals)[:, None])
    ax.plot(ellipse[0], ellipse[1], "k-", lw=1.0, label="Ω slice", zorder=3)
    grid = _grid(store, key)
    if len(grid):
        grid = grid[grid["in_envelope_start"].astype(bool)]
    for outcome, colour in COLOURS.items():
        sel = grid[grid["outcome"] == outcome] if len(grid) else grid
        if len(sel):
            ax.scatter(sel[f"start_{sx}"], sel[f"start_{sy}"], s=1.2, c=colour, label=outcome,
                       marker="o", linewidths=0, zorder=2)  # fmt: skip
    extent = np.sqrt(np.diag(np.linalg.inv(P)))
    ax.set(
        xlim=(-1.05 * extent[i], 1.05 * extent[i]),
        ylim=(-1.05 * extent[j], 1.05 * extent[j]),
        xlabel=sx,
        ylabel=sy,
        title=f"{key} ({model}): {result.status} "
        f"({result.shares['certified']['low']:.1%} certified)",
    )
    ax.legend(fontsize=6, loc="upper right", markerscale=4)
    ax.title.set_fontsize(8)
    save_figure(fig, store, figure_name(key, model, bound))


def _grid(store: RunStore, key: str) -> pd.DataFrame:
    """The cell's grid episodes of its first condition at its last grid checkpoint."""
    path = store.cells / f"{key}.parquet"
    if not path.is_file():
        return pd.DataFrame()
    episodes = pd.read_parquet(path)
    grid = episodes[episodes["kind"] == "grid"]
    if grid.empty:
        return grid
    grid = grid[grid["condition"] == grid["condition"].iloc[0]]
    return grid[grid["step"] == grid["step"].max()]
