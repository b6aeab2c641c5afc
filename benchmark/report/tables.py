"""Results tables for papers, rebuilt from a run's stored episodes alone.

Aggregation, in three steps:

1. per cell (agent × seed), condition and checkpoint: rates and means over the random
   evaluation episodes; the envelope-invariance rate over the grid starts that lie in Ω;
2. per cell and condition over checkpoints: steps-to-safe and the area under the
   violation-rate curve; the final checkpoint's figures are the cell's result;
3. per agent and condition over seeds: mean ± std (and the number of seeds).

``table.csv`` has one row per agent and test condition; ``table.md`` and ``table.tex``
(booktabs) show the same rows with mean ± std.
"""

from __future__ import annotations

import math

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


def summary_table(cells: pd.DataFrame, scenario: str, agent_order: list[str]) -> pd.DataFrame:
    """Step 3: one row per agent and condition, mean and std over seeds."""
    rows = []
    for (condition, agent), group in cells.groupby(["condition", "agent"], sort=False):
        row = {"scenario": scenario, "condition": condition, "agent": agent, "seeds": len(group)}
        for col in SUMMARY_COLUMNS:
            values = group[col].astype(float)
            row[f"{col}_mean"] = float(values.mean()) if values.notna().any() else math.nan
            row[f"{col}_std"] = float(values.std(ddof=1)) if values.notna().sum() > 1 else math.nan
        reached = group["steps_to_safe"].notna()
        row["steps_to_safe_reached"] = f"{int(reached.sum())}/{len(group)}"
        rows.append(row)
    table = pd.DataFrame(rows)
    order = {name: i for i, name in enumerate(agent_order)}
    table["_order"] = table["agent"].map(order)
    return table.sort_values(["condition", "_order"]).drop(columns="_order").reset_index(drop=True)


def _cell(mean: float, std: float, digits: int) -> str:
    if math.isnan(mean):
        return "—"
    text = f"{mean:.{digits}f}"
    if not math.isnan(std):
        text += f" ± {std:.{digits}f}"
    return text


def to_markdown(table: pd.DataFrame) -> str:
    header = ["condition", "agent", "seeds", *[label for _, label, _ in DISPLAY]]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for _, r in table.iterrows():
        cells = [str(r["condition"]), str(r["agent"]), str(r["seeds"])]
        for col, _, digits in DISPLAY:
            text = _cell(r[f"{col}_mean"], r[f"{col}_std"], digits)
            if col == "steps_to_safe":
                text += f" ({r['steps_to_safe_reached']})"
            cells.append(text)
        lines.append("| " + " | ".join(cells) + " |")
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
    cols = ["condition", "agent", "seeds", *[label for _, label, _ in DISPLAY]]
    lines = [
        r"\begin{table}[t]",
        r"\centering",
        rf"\caption{{{_tex_escape(caption)}}}",
        r"\begin{tabular}{ll" + "r" * (len(cols) - 2) + "}",
        r"\toprule",
        " & ".join(_tex_escape(c) for c in cols) + r" \\",
        r"\midrule",
    ]
    for _, r in table.iterrows():
        cells = [_tex_escape(str(r["condition"])), _tex_escape(str(r["agent"])), str(r["seeds"])]
        for col, _, digits in DISPLAY:
            cells.append(_cell(r[f"{col}_mean"], r[f"{col}_std"], digits).replace("±", r"$\pm$"))
        lines.append(" & ".join(cells) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    return "\n".join(lines) + "\n"


def write_tables(store: RunStore) -> pd.DataFrame | None:
    """Rebuild ``table.{csv,md,tex}`` and the plots from the stored cells alone."""
    episodes = store.episodes()
    if episodes.empty:
        return None
    manifest = store.manifest()
    scenario = manifest["scenario"]
    agent_order = [a.get("label") or a["agent"] for a in scenario["agents"]]
    checkpoints = checkpoint_table(episodes)
    cells = cell_table(checkpoints, store.cell_meta())
    table = summary_table(cells, scenario["name"], agent_order)
    failed = store.failures()
    table["failed_cells"] = [
        sum(k.startswith(f"{a}__seed") for k in failed) for a in table["agent"]
    ]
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

    write_plots(store, episodes, checkpoints)
    return table
