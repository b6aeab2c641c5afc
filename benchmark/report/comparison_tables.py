"""The comparisons of :mod:`benchmark.report.comparisons` as they appear in a run's
tables: the Markdown "Comparisons" section of ``table.md`` (one row per condition,
agent and metric, then the sentences that say what each undecided comparison would
need), and the LaTeX markers on the values that differ from the reference, with their
meaning for the caption."""

from __future__ import annotations

import math
from collections.abc import Sequence

import pandas as pd

from benchmark.report.comparison_statistics import (
    ALPHA,
    BOOTSTRAP_RESAMPLES,
    LEVEL,
    PERMUTATION_RESAMPLES,
)
from benchmark.report.formats import display_format, metric_header
from benchmark.report.metrics import METRICS
from benchmark.report.seeds_to_decide import FELL_SHORT, POWER

MARKS_TEX = {"better": r"\uparrow", "worse": r"\downarrow"}
EXACT_PAIRED_SEEDS = 6
"""The fewest paired seeds at which an exact two-sided sign-flip test can reach 5 %
(its smallest p-value is 2 / 2ⁿ)."""


def _unit(key: str) -> str:
    """The unit of a difference of ``key``: percentage points for a percentage."""
    unit = display_format(key).unit
    return "pts" if unit == "%" else unit


def _signed(value: float, digits: int) -> str:
    text = f"{value:+.{digits}f}"
    return "0" if float(text) == 0 else text.replace("-", "−")


def _plain(value: float, digits: int) -> str:
    text = f"{value:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0 else text.replace("-", "−")


def difference_text(row: pd.Series) -> str:
    """``Δ [low, high]`` in the metric's display unit, or "—" where undefined."""
    if math.isnan(row["difference"]):
        return "—"
    fmt = display_format(row["metric"])
    columns = ("difference", "difference_ci95_low", "difference_ci95_high")
    values = [row[c] * fmt.scale for c in columns]
    return (
        f"{_signed(values[0], fmt.digits)} [{_signed(values[1], fmt.digits)}, "
        f"{_signed(values[2], fmt.digits)}]"
    )


def improvement_text(row: pd.Series) -> str:
    """``P(better) [low, high]`` with two decimals."""
    if math.isnan(row["probability_of_improvement"]):
        return "—"
    low = row["probability_of_improvement_ci95_low"]
    high = row["probability_of_improvement_ci95_high"]
    return f"{row['probability_of_improvement']:.2f} [{low:.2f}, {high:.2f}]"


def iqm_text(row: pd.Series) -> str:
    """``agent / reference`` interquartile means, "—" below 4 seeds."""
    if math.isnan(row["iqm_agent"]) or math.isnan(row["iqm_reference"]):
        return "—"
    fmt = display_format(row["metric"])
    return " / ".join(
        _plain(row[c] * fmt.scale, fmt.digits) for c in ("iqm_agent", "iqm_reference")
    )


def _seeds(row: pd.Series) -> str:
    if row["paired"]:
        return f"{row['seeds_agent']} paired"
    return f"{row['seeds_agent']} / {row['seeds_reference']}"


def _to_decide(row: pd.Series) -> str:
    if row["verdict"] != "no detectable difference":
        return ""
    if math.isnan(row["seeds_to_decide"]):
        return "—"
    return f"{int(row['seeds_to_decide'])}"


def _observed(row: pd.Series) -> str:
    """The observed difference in words, for the notes."""
    if math.isnan(row["difference"]):
        return f"P(better) of {row['probability_of_improvement']:.2f}"
    fmt = display_format(row["metric"])
    scaled = row["difference"] * fmt.scale
    value = _signed(scaled, fmt.digits)
    if value == "0":  # nonzero (else no sentence), below the table's digits: one figure
        value = f"{scaled:+.1g}".replace("-", "−")
    unit = _unit(row["metric"])
    return f"{value}-{'point' if unit == 'pts' else unit} difference".replace("- ", " ")


def undecided_sentence(row: pd.Series, several: bool) -> str | None:
    """What an undecided comparison would need, as in the notes: ``beta, drl vs lmi,
    Ω viol.: no detectable difference with 5 paired seeds; about 6 seeds would detect
    the observed +100-point difference``; None where nothing was observed to detect."""
    if row["verdict"] != "no detectable difference":
        return None
    method = row["seeds_to_decide_method"]
    if method == "no difference observed":
        return None
    where = f"{row['scenario']}: {row['condition']}" if several else row["condition"]
    head = (
        f"{where}, {row['agent']} vs {row['reference']}, {metric_header(row['metric'])}: "
        f"no detectable difference with {_seeds(row)} seeds"
    )
    if math.isnan(row["seeds_to_decide"]):
        return f"{head}; the observed {_observed(row)} is {method}"
    seeds = int(row["seeds_to_decide"])
    count = f"more than {seeds - 1}" if method.startswith(FELL_SHORT) else f"about {seeds}"
    return f"{head}; {count} seeds would detect the observed {_observed(row)} ({method})"


def sampled_permutations(row: pd.Series) -> bool:
    """Whether a comparison's p came from random sign flips or relabellings (more than
    :data:`PERMUTATION_RESAMPLES` of them), not all of them."""
    n_a, n_b = int(row["seeds_agent"]), int(row["seeds_reference"])
    count = 2**n_a if row["paired"] else math.comb(n_a + n_b, n_a)
    return count > PERMUTATION_RESAMPLES


def method_note(
    references: Sequence[str], paired: bool, few_paired: bool, sampled: bool = False
) -> str:
    """How the comparisons were made, in one paragraph (``sampled``: some p came from
    random permutations, :func:`sampled_permutations`)."""
    against = ", ".join(dict.fromkeys(references))
    text = (
        f"Comparisons against {against}: Δ is the difference of means over seeds (agent − "
        f"reference; pts: percentage points) with its {LEVEL:.0%} bootstrap interval "
        f"({BOOTSTRAP_RESAMPLES:,} seeded resamples of the seeds and, for a mean over "
        "evaluation episodes, of the episodes within each drawn seed); P(better) is the "
        "probability of improvement over seeds (Agarwal et al. 2021, rliable), ties one "
        "half, in the metric's direction, with its interval from resamples of the seeds "
        "alone, as rliable's; IQM is the interquartile mean (from 4 seeds); p is the exact "
        "two-sided permutation test of the difference of means"
    )
    if sampled:
        text += (
            f" (from {PERMUTATION_RESAMPLES:,} seeded random permutations where they number more)"
        )
    if paired:
        text += (
            " (paired by seed where both agents have a seed: agents of one seed face the "
            "same evaluation starts and disturbances; sign flips of the paired differences)"
        )
    text += (
        f". Verdict better or worse: p < {ALPHA:g} and the interval of Δ excludes 0; seeds "
        f"to decide: the fewest seeds per agent at which the test detects the observed "
        f"difference with {POWER:.0%} power at the {ALPHA:.0%} level"
    )
    if few_paired:
        text += (
            f". With fewer than {EXACT_PAIRED_SEEDS} paired seeds no exact paired test can "
            f"reach {ALPHA:.0%} (its smallest two-sided p is 2/2ⁿ)"
        )
    return text


def not_compared_note(frame: pd.DataFrame) -> str | None:
    """The metrics and agents left out of the comparisons, with why."""
    rows = frame[frame["verdict"] == "not compared"]
    if rows.empty:
        return None
    parts = [
        f"{metric_header(key)} ({', '.join(dict.fromkeys(group['reason']))})"
        for key, group in rows.groupby("metric", sort=False)
    ]
    return "Not compared: " + "; ".join(parts)


def to_markdown(frame: pd.DataFrame) -> str:
    """The "Comparisons" section of ``table.md`` (or ``summary.md``)."""
    several = frame["scenario"].nunique() > 1
    references = list(dict.fromkeys(frame["reference"]))
    shown = frame[frame["verdict"] != "not compared"]
    title = "## Comparisons against " + ", ".join(f"`{r}`" for r in references) + "\n\n"
    lines = []
    if not shown.empty:
        header = [*(["scenario"] if several else []), "condition", "agent", "metric",
                  "seeds", "Δ [95 % CI]", "P(better) [95 % CI]", "IQM agent / ref.", "p",
                  "verdict", "seeds to decide"]  # fmt: skip
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for _, r in shown.iterrows():
            cells = [*([str(r["scenario"])] if several else []), str(r["condition"]),
                     str(r["agent"]), metric_header(r["metric"]), _seeds(r), difference_text(r),
                     improvement_text(r), iqm_text(r), f"{r['p_value']:.3g}",
                     f"**{r['verdict']}**" if r["verdict"] in MARKS_TEX else r["verdict"],
                     _to_decide(r)]  # fmt: skip
            lines.append("| " + " | ".join(cells) + " |")
    few = bool((shown["paired"] & (shown["seeds_agent"] < EXACT_PAIRED_SEEDS)).any())
    text = title + ("\n".join(lines) + "\n\n" if lines else "")
    if not shown.empty:
        sampled = bool(shown.apply(sampled_permutations, axis=1).any())
        text += method_note(references, bool(shown["paired"].any()), few, sampled) + ".\n"
    note = not_compared_note(frame)
    if note is not None:
        text += f"\n{note}.\n"
    sentences = [s for _, r in shown.iterrows() if (s := undecided_sentence(r, several))]
    if sentences:
        text += "\n" + "".join(f"- {s}.\n" for s in sentences)
    return text


def latex_marks(frame: pd.DataFrame, table: pd.DataFrame) -> dict[tuple[int, str], str]:
    """``(row label of table, metric)`` → the LaTeX marker of a value that differs from
    its reference (:data:`MARKS_TEX`)."""
    decided = frame[frame["verdict"].isin(list(MARKS_TEX))]
    lookup = {
        (r["scenario"], r["condition"], r["agent"], r["metric"]): MARKS_TEX[r["verdict"]]
        for _, r in decided.iterrows()
    }
    return {
        (label, key): mark
        for label, row in table.iterrows()
        for (scenario, condition, agent, key), mark in lookup.items()
        if (row["scenario"], row["condition"], row["agent"]) == (scenario, condition, agent)
    }


def latex_note(frame: pd.DataFrame) -> str | None:
    """The caption's sentence on the markers (LaTeX), or None without comparisons."""
    if frame.empty:
        return None
    references = ", ".join(dict.fromkeys(frame["reference"]))
    references = references.replace("_", r"\_")
    return (
        rf"$^{{{MARKS_TEX['better']}}}$/$^{{{MARKS_TEX['worse']}}}$: better/worse than "
        rf"{references} (exact permutation test $p < {ALPHA:g}$ and the "
        rf"{LEVEL * 100:.0f}\,\% bootstrap interval of the difference excluding 0, over "
        r"seeds; comparisons.csv); unmarked: no detectable difference or not compared"
    )


def compared_metrics(frame: pd.DataFrame) -> tuple[str, ...]:
    """The metrics of ``frame`` in :data:`~benchmark.report.metrics.METRICS` order."""
    present = set(frame["metric"])
    return tuple(k for k in METRICS if k in present)
