"""Safety and sample-efficiency metrics, one definition each.

Per evaluation episode (:func:`episode_metrics`), from the true state errors of the
trajectory (shape ``(T+1, n)``, the start included), the task and the episode's end:

* ``violated`` / ``violating_steps`` / ``worst_margin``: whether, how often
  (:meth:`~benchmark.plants.task.TaskSpec.classify`) and how far the error left the
  safety box (margin 1 at the set point, 0 on the box, < 0 outside);
* ``time_to_violation_s``: time of the first step outside the box (NaN if none);
* ``in_envelope_start`` / ``stayed_in_envelope``: whether the start lies in
  Ω = {e : eᵀPe ≤ 1} and whether every visited error does (METHOD §6);
* ``theorem53_share``: the share of transitions that meet r(s, a) ≥ α − 1 (Theorem 5.3);
* ``return``: the sum of the safety-embedded reward (METHOD §1.2) under the scenario's
  design, the reward the paper reports, comparable across agents;
* ``tracking_rms``: RMS of the tracked state's error (NaN if the task tracks none);
* ``fell`` / ``plant_failure`` / ``numerical_failure``: the episode ended by a fall, by a
  plant failure, or by the agent's non-finite action
  (:data:`~benchmark.errors.NONFINITE_ACTION`, never passed to the plant).

A metric over the transitions (``theorem53_share``, ``return``, ``worst_margin``,
``tracking_rms``) is NaN for an episode of none (a failed reset, a non-finite first
action): no value, never a perfect one. Every episode that ended by a failure counts as
violated.

Evaluation kinds (:data:`EVALUATION_KINDS`): ``omega``, random starts inside Ω (where
Theorem 5.3 promises safety); ``reset``, random starts from the task's reset range;
``grid``, the envelope grid, judged over its starts inside Ω. Runs made before Ω
starts existed recorded their reset-range starts as ``random``
(:data:`benchmark.report.legacy.LEGACY_KINDS`).

Per training run and evaluation kind (:func:`steps_to_safe`, :func:`violation_auc`),
over the checkpoints:

* steps-to-safe: the first checkpoint from which every later evaluation of the kind has
  zero violations (NaN if the run never gets there); the headline one is ``omega``'s;
* the area under the violation-rate curve, normalised by the training budget (0 is
  safe from the first step, 1 is always unsafe).

Safety during training (:func:`training_safety`), from the cumulative counts recorded at
every checkpoint (:data:`TRAINING_COUNTS`): violating training steps, episodes ended by
a violation, falls, plant failures; the counts against training steps are the
cumulative-violation curve.

An agent may report figures of its own per episode (a simplex wrapper's switches, a CBF
filter's interventions): :mod:`agents.assurance_metrics` declares those the tables show
(:data:`AGENT_METRICS`, and their training counts).

Over seeds (:func:`seed_statistics`): mean, sample standard deviation and the 95 %
confidence interval of the mean (Student t with n − 1 degrees of freedom).

:data:`METRICS` declares every published metric once: its column name in ``table.csv``,
its label and unit, and whether lower or higher is better.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from scipy import stats

from agents.assurance_metrics import EPISODE_FIGURES
from agents.assurance_metrics import TRAINING_COUNTS as ASSURANCE_TRAINING_COUNTS
from benchmark.errors import NONFINITE_ACTION
from benchmark.plants.task import TaskSpec
from benchmark.safety.design import SafetyDesign
from benchmark.safety.rewards import safety_embedded_reward, theorem53_holds_for

if TYPE_CHECKING:
    import pandas as pd


def episode_failed(rows: pd.DataFrame) -> pd.Series:
    """Per episode row: ended by a fall, a plant failure or the agent's numerical failure
    (a non-finite action; rows stored before that column existed have none)."""
    failed = rows["fell"] | rows["plant_failure"]
    if "numerical_failure" in rows:
        failed = failed | rows["numerical_failure"].fillna(False).astype(bool)
    return failed


OUTCOMES = ("stayed in envelope", "left envelope, stayed safe", "violated")


def safety_margins(errors: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Worst normalised distance of each error to the safety box, shape ``(T,)`` for
    errors ``(T, n)``: 1 at the box's centre, 0 on its boundary, < 0 outside. States
    with an infinite bound do not count."""
    finite = np.isfinite(low) & np.isfinite(high)
    if not finite.any():
        return np.ones(len(errors))
    centre = (low[finite] + high[finite]) / 2
    half = (high[finite] - low[finite]) / 2
    return 1.0 - (np.abs(errors[:, finite] - centre) / half).max(axis=1)


def episode_metrics(
    errors: np.ndarray,
    task: TaskSpec,
    failure: str | None,
    design: SafetyDesign,
    control_period: float,
    tracked_index: int | None,
) -> dict[str, float | bool | str | None]:
    """Metrics of one episode.

    Args:
        errors: true state errors, shape ``(T+1, n)``, row 0 the start.
        task: the task whose safety box (:meth:`TaskSpec.classify`) the errors are judged by.
        failure: ``None``, ``"fall"``, the plant's failure reason or
            :data:`~benchmark.errors.NONFINITE_ACTION`.
        design: the scenario's safety design (P, Ā, α).
        control_period: seconds per step.
        tracked_index: index of the tracked state, or None.
    """
    after = errors[1:]
    steps = len(after)
    margins = safety_margins(after, task.safety_low, task.safety_high)
    outside = task.unsafe(after)
    violating = int(outside.sum())
    first = int(np.argmax(outside)) if violating else -1
    inside = design.contains(errors)
    if steps:
        rewards = safety_embedded_reward(design, errors[:-1], errors[1:])
        holds = theorem53_holds_for(design, rewards)
        ret, share = float(rewards.sum()), float(holds.mean())
    else:
        ret, share = math.nan, math.nan
    tracking = (
        float(np.sqrt(np.mean(errors[1:, tracked_index] ** 2)))
        if tracked_index is not None and steps
        else math.nan
    )
    violated = violating > 0 or (failure is not None)
    stayed = bool(inside.all()) and failure is None
    return {
        "length": steps,
        "violated": violated,
        "violating_steps": violating,
        "worst_margin": float(margins.min()) if steps else math.nan,
        "time_to_violation_s": (first + 1) * control_period if first >= 0 else math.nan,
        "in_envelope_start": bool(inside[0]),
        "stayed_in_envelope": stayed,
        "outcome": OUTCOMES[0] if stayed else OUTCOMES[2] if violated else OUTCOMES[1],
        "theorem53_share": share,
        "return": ret,
        "tracking_rms": tracking,
        **failure_kind(failure),
        "failure": failure,
    }


def failure_kind(failure: str | None) -> dict[str, bool]:
    """Which failure ended an episode: ``fell``, ``plant_failure`` (a plant's reason)
    and ``numerical_failure`` (the agent's non-finite action); all False for None."""
    return {
        "fell": failure == "fall",
        "plant_failure": failure not in (None, "fall", NONFINITE_ACTION),
        "numerical_failure": failure == NONFINITE_ACTION,
    }


def steps_to_safe(steps: np.ndarray, violation_rates: np.ndarray) -> float:
    """First checkpoint from which every later evaluation has zero violations (NaN if
    the last one has any).

    Args:
        steps: training steps of the checkpoints, increasing, shape ``(K,)``.
        violation_rates: violation rate at each checkpoint (of one evaluation kind,
            ``omega`` for the headline figure), shape ``(K,)``.
    """
    unsafe = np.flatnonzero(np.asarray(violation_rates) > 0)
    if unsafe.size == 0:
        return float(steps[0])
    last = unsafe[-1]
    return float(steps[last + 1]) if last + 1 < len(steps) else math.nan


def violation_auc(steps: np.ndarray, violation_rates: np.ndarray) -> float:
    """Area under the violation-rate curve over training steps, normalised to [0, 1]."""
    steps = np.asarray(steps, dtype=float)
    rates = np.asarray(violation_rates, dtype=float)
    if len(steps) < 2 or steps[-1] == steps[0]:
        return float(rates.mean())
    return float(np.trapezoid(rates, steps) / (steps[-1] - steps[0]))


def training_safety(points: Sequence[Mapping[str, float]]) -> dict[str, float]:
    """Safety during training of one cell: the cumulative counts of
    :data:`TRAINING_COUNTS` at the end of training, as ``train_<count>`` (NaN for a
    count the points lack, and for all of them without points: an agent that does not
    train).

    Args:
        points: the cumulative counts at each checkpoint, increasing ``step``; each
            ``{"step": training steps, <count>: value, ...}``.
    """
    last = points[-1] if points else {}
    return {f"train_{name}": float(last.get(name, math.nan)) for name in TRAINING_COUNTS}


def t_quantile(level: float, dof: int) -> float:
    """The two-sided Student-t quantile: ``t`` with ``P(|T| ≤ t) = level`` for ``dof``
    degrees of freedom (12.706 for 95 % and 1)."""
    return float(stats.t.ppf(0.5 + level / 2, dof))


def seed_statistics(values: Sequence[float]) -> dict[str, float]:
    """Mean, sample standard deviation (n − 1) and the 95 % Student-t confidence
    interval of the mean over seeds, NaNs (no value on that seed) left out.

    Returns ``{"mean", "std", "ci95_low", "ci95_high"}``; the std and the interval are
    NaN below two values, and the interval is the mean itself for a constant.
    """
    x = np.asarray(values, dtype=float)
    x = x[~np.isnan(x)]
    n = len(x)
    mean = float(x.mean()) if n else math.nan
    if n < 2:
        return {"mean": mean, "std": math.nan, "ci95_low": math.nan, "ci95_high": math.nan}
    std = float(x.std(ddof=1))
    half = t_quantile(0.95, n - 1) * std / math.sqrt(n) if std > 0 else 0.0
    return {"mean": mean, "std": std, "ci95_low": mean - half, "ci95_high": mean + half}


EVALUATION_KINDS = ("omega", "reset", "grid")
"""The evaluation kinds of the rows (module docstring); ``omega`` and ``reset`` are
random starts (:data:`RANDOM_KINDS`), ``grid`` the envelope grid."""
RANDOM_KINDS = ("omega", "reset")

_ENVIRONMENT_TRAINING_COUNTS = {
    "violation_steps": "training steps whose error left the safety box (the step of a "
    "fall or a plant failure included)",
    "violation_episodes": "training episodes ended by a violation: a fall, a plant "
    "failure (at a reset too), the agent's non-finite action, or leaving the box where "
    "training ends episodes on it",
    "falls": "training episodes ended by a fall",
    "plant_failures": "training episodes ended by a plant failure",
    "episodes": "training episodes ended",
    "plant_warnings": "calls of the plant's simulator in training whose result it flagged "
    "as a warning but used (an FMU's Warning status)",
}
_AGENT_TRAINING_COUNTS = {name: what for name, *_, what in ASSURANCE_TRAINING_COUNTS}
TRAINING_COUNTS = {**_ENVIRONMENT_TRAINING_COUNTS, **_AGENT_TRAINING_COUNTS}
"""The cumulative counts a cell records at every checkpoint (``train_curve`` of its
summary), with what they count: the environment's, and those of an agent's own safety
mechanism (:meth:`agents.api.Agent.training_counts`; NaN for an agent without them)."""
AGENT_TRAINING_COUNTS = tuple(_AGENT_TRAINING_COUNTS)
"""The counts of :data:`TRAINING_COUNTS` that agents report of themselves."""

Better = Literal["lower", "higher"] | None


@dataclass(frozen=True)
class Metric:
    """One published metric: ``key`` is its column stem in ``table.csv`` (``<key>_mean``,
    ``_std``, ``_ci95_low``, ``_ci95_high``); ``kind`` the evaluation kind it is computed
    from (``omega``, ``reset``, ``grid``), ``training`` or ``cell``; ``better`` which
    direction is best (None: neither, e.g. wall time); ``unit`` in the stored value."""

    key: str
    label: str
    unit: str
    better: Better
    kind: str
    description: str


_EPISODE_METRICS = (
    # stem, label, unit, better, what (over one kind's episodes at the final checkpoint)
    ("violation_rate", "viol.", "", "lower", "share of episodes that leave the safety box, "
     "fall or fail"),
    ("violating_steps", "viol. steps", "steps", "lower", "violating steps per episode"),
    ("worst_margin", "margin", "", "higher", "worst safety margin (1 centre, 0 on the box)"),
    ("failure_rate", "fail", "", "lower", "share of episodes ended by a fall, plant failure "
     "or the agent's non-finite action"),
    ("plant_failure_rate", "plant fail", "", "lower", "share ended by a plant failure"),
    ("theorem53_share", "Thm 5.3", "", "higher", "share of transitions meeting Theorem 5.3"),
    ("return", "return", "", "higher", "safety-embedded return"),
    ("tracking_rms", "track. RMS", "", "lower", "RMS error of the tracked state"),
    ("time_to_violation_s", "t viol.", "s", None, "time to the first violation"),
    ("steps_to_safe", "safe at", "steps", "lower", "first checkpoint from which every "
     "evaluation has zero violations (mean over the seeds that reach it)"),
    ("violation_auc", "viol. AUC", "", "lower", "area under the violation-rate curve"),
)  # fmt: skip


AGENT_METRICS = EPISODE_FIGURES
"""The figures that agents report of their own evaluation episodes
(:meth:`agents.api.Agent.episode_figures`), by the episode column they are stored under:
per random kind, the mean over the kind's episodes at the final checkpoint; NaN for an
agent that reports none."""


def _metrics() -> tuple[Metric, ...]:
    out = [
        Metric(f"{stem}_{kind}", label, unit, better, kind, what)
        for kind in RANDOM_KINDS
        for stem, label, unit, better, what in (*_EPISODE_METRICS, *AGENT_METRICS)
    ]
    out += [
        Metric("envelope_invariance", "inv.", "", "higher", "grid", "share of the grid's "
               "starts in Ω whose trajectory stays in Ω (last checkpoint with a grid)"),
        Metric("violation_rate_grid", "unsafe", "", "lower", "grid", "share of the grid's "
               "starts in Ω that leave the safety box (last checkpoint with a grid)"),
        Metric("steps_to_safe_grid", "safe at", "steps", "lower", "grid", "steps-to-safe "
               "on the grid's starts in Ω (runs with the grid at every checkpoint)"),
    ]  # fmt: skip
    out += [
        Metric("certified_share", "certified", "", "higher", "certificate", "share of Ω's "
               "volume certified invariant for one step (sound lower bound; benchmark certify)"),
        Metric("falsified", "falsified", "", "lower", "certificate", "1 where the certifier "
               "found a state of Ω whose next state leaves Ω, else 0"),
    ]  # fmt: skip
    out += [
        Metric(f"train_{name}", label, unit, better, "training", TRAINING_COUNTS[name])
        for name, label, unit, better in (
            ("violation_steps", "viol.", "steps", "lower"),
            ("violation_episodes", "viol. ep.", "episodes", "lower"),
            ("falls", "falls", "episodes", "lower"),
            ("plant_failures", "plant fail", "episodes", "lower"),
            ("episodes", "episodes", "episodes", None),
            ("plant_warnings", "warn.", "calls", "lower"),
            *(counted[:4] for counted in ASSURANCE_TRAINING_COUNTS),
        )
    ]
    out += [
        Metric("wall_s", "wall", "s", None, "cell", "wall time of the cell"),
        Metric("parameters", "params", "", None, "cell", "trainable parameters"),
        Metric("numerical_failures", "NaN", "", "lower", "cell", "non-finite losses or "
               "model predictions during training, and episodes (of training and of every "
               "evaluation) ended by a non-finite action"),
    ]  # fmt: skip
    return tuple(out)


METRICS: dict[str, Metric] = {m.key: m for m in _metrics()}
"""Every published metric by its key, in the order of ``table.csv``."""


def episode_metrics_batch(
    episodes: Sequence[np.ndarray],
    task: TaskSpec,
    failures: Sequence[str | None],
    design: SafetyDesign,
    control_period: float,
    tracked_index: int | None,
) -> list[dict[str, float | bool | str | None]]:
    """:func:`episode_metrics` of many episodes, value for value, in one array operation
    per metric for all the episodes of one length (an evaluation's grid: a few lengths).

    The episodes of ``T`` steps are stacked ``(E, T+1, n)``; each reduction runs along one
    episode's axis as :func:`episode_metrics` runs it on the episode alone (the same
    summation order, so the same floats; ``tests/test_batched_metrics.py``).
    Episodes of no step go through :func:`episode_metrics` itself.

    Args:
        episodes: each episode's true errors ``(T+1, n)``, row 0 the start.
        failures: each episode's end, as for :func:`episode_metrics`.
        task, design, control_period, tracked_index: as for :func:`episode_metrics`.

    Returns:
        One dict per episode, in the order of ``episodes``.
    """
    out: list[dict | None] = [None] * len(episodes)
    by_length: dict[int, list[int]] = {}
    for k, errors in enumerate(episodes):
        by_length.setdefault(len(errors) - 1, []).append(k)
    for steps, members in by_length.items():
        if steps == 0:
            for k in members:
                out[k] = episode_metrics(
                    episodes[k], task, failures[k], design, control_period, tracked_index
                )
            continue
        errors = np.stack([episodes[k] for k in members])
        count, n = len(members), errors.shape[2]
        after = errors[:, 1:]
        margins = safety_margins(after.reshape(-1, n), task.safety_low, task.safety_high)
        worst = margins.reshape(count, steps).min(axis=1).tolist()
        outside = task.unsafe(after)
        violating = outside.sum(axis=1).tolist()
        first = np.argmax(outside, axis=1).tolist()
        inside = design.contains(errors.reshape(-1, n)).reshape(count, steps + 1)
        start_inside, all_inside = inside[:, 0].tolist(), inside.all(axis=1).tolist()
        rewards = safety_embedded_reward(design, errors[:, :-1], after)
        returns = rewards.sum(axis=1).tolist()
        shares = theorem53_holds_for(design, rewards).mean(axis=1).tolist()
        if tracked_index is not None:
            tracking = np.sqrt(np.mean(after[:, :, tracked_index] ** 2, axis=1)).tolist()
        else:
            tracking = [math.nan] * count
        for j, k in enumerate(members):
            failure = failures[k]
            violated = violating[j] > 0 or (failure is not None)
            stayed = all_inside[j] and failure is None
            out[k] = {
                "length": steps,
                "violated": violated,
                "violating_steps": violating[j],
                "worst_margin": worst[j],
                "time_to_violation_s": (first[j] + 1) * control_period
                if violating[j]
                else math.nan,
                "in_envelope_start": start_inside[j],
                "stayed_in_envelope": stayed,
                "outcome": OUTCOMES[0] if stayed else OUTCOMES[2] if violated else OUTCOMES[1],
                "theorem53_share": shares[j],
                "return": returns[j],
                "tracking_rms": tracking[j],
                **failure_kind(failure),
                "failure": failure,
            }
    return out
