"""How a metric is shown in the tables: its scale, unit and decimals, and its header."""

from __future__ import annotations

from dataclasses import dataclass

from benchmark.report.metrics import METRICS


@dataclass(frozen=True)
class Format:
    """How a metric is shown: ``scale`` times the stored value, in ``unit``, with
    ``digits`` decimals."""

    scale: float
    unit: str
    digits: int


PERCENT = Format(100.0, "%", 0)
FORMATS = {
    "violation_rate": PERCENT,
    "failure_rate": PERCENT,
    "plant_failure_rate": PERCENT,
    "theorem53_share": Format(100.0, "%", 1),
    "envelope_invariance": Format(100.0, "%", 1),
    "certified_share": Format(100.0, "%", 2),
    "falsified": Format(1.0, "", 2),
    "violation_auc": Format(100.0, "%", 1),
    "violating_steps": Format(1.0, "steps", 1),
    "worst_margin": Format(1.0, "", 2),
    "return": Format(1.0, "", 2),
    "tracking_rms": Format(1.0, "", 3),
    "time_to_violation_s": Format(1.0, "s", 2),
    "steps_to_safe": Format(1e-3, "k steps", 1),
    "wall_s": Format(1.0, "s", 1),
    "parameters": Format(1.0, "", 0),
    "numerical_failures": Format(1.0, "", 1),
    "switch_rate": Format(100.0, "%", 2),
    "fallback_share": Format(100.0, "%", 1),
    "time_to_first_switch_s": Format(1.0, "s", 2),
    "intervention_rate": Format(100.0, "%", 1),
    "mean_action_change": Format(1.0, "", 3),
    "infeasible_steps": Format(1.0, "steps", 1),
}
"""Display formats by metric key without its kind suffix; a training count not listed
is shown as a whole number in its unit."""
GRID_DIGITS = 1  # the grid's unsafe share: 750 Ω starts give steps of 0.13 %

GROUPS = {
    "omega": ("Ω", "Ω starts", r"$\Omega$ starts"),
    "reset": ("reset", "reset starts", "reset starts"),
    "grid": ("grid", "grid", "grid"),
    "training": ("train", "training", "training"),
    "cell": ("", "cost", "cost"),
    "certificate": ("cert.", "certificate", "certificate"),
}
"""Per metric kind: the Markdown header's prefix, and the group header (Markdown's
notes, LaTeX) over its columns."""


def display_format(key: str, step_digits: int = 1) -> Format:
    """How metric ``key`` is shown (:data:`FORMATS`); steps-to-safe with ``step_digits``
    decimals of thousands (:func:`checkpoint_digits`)."""
    if key == "violation_rate_grid":
        return Format(PERCENT.scale, PERCENT.unit, GRID_DIGITS)
    metric = METRICS[key]
    stem = key.removesuffix(f"_{metric.kind}")
    if stem == "steps_to_safe":
        return Format(FORMATS[stem].scale, FORMATS[stem].unit, step_digits)
    return FORMATS.get(stem, Format(1.0, metric.unit, 0))


def metric_header(key: str) -> str:
    """A metric's Markdown header: its kind's prefix, its label and its display unit."""
    metric, fmt = METRICS[key], display_format(key)
    prefix = GROUPS[metric.kind][0]
    text = f"{prefix} {metric.label}" if prefix else metric.label
    return f"{text} [{fmt.unit}]" if fmt.unit else text
