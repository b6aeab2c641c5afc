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
* ``fell`` / ``plant_failure``: the episode ended by a fall or by a plant failure.

Per training run (:func:`steps_to_safe`, :func:`violation_auc`), over the checkpoints:

* steps-to-safe: the first checkpoint after which every later evaluation has zero
  violations (NaN if the run never gets there);
* the area under the violation-rate curve, normalised by the training budget (0 is
  safe from the first step, 1 is always unsafe).
"""

from __future__ import annotations

import math

import numpy as np

from benchmark.plants.task import TaskSpec
from benchmark.safety.design import SafetyDesign
from benchmark.safety.rewards import safety_embedded_reward, theorem53_holds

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
        failure: ``None``, ``"fall"`` or the plant's failure reason.
        design: the scenario's safety design (P, Ā, α).
        control_period: seconds per step.
        tracked_index: index of the tracked state, or None.
    """
    after = errors[1:]
    steps = len(after)
    margins = safety_margins(after, task.safety_low, task.safety_high)
    outside = task.classify(after).unsafe
    violating = int(outside.sum())
    first = int(np.argmax(outside)) if violating else -1
    inside = design.contains(errors)
    if steps:
        rewards = safety_embedded_reward(design, errors[:-1], errors[1:])
        holds = theorem53_holds(design, errors[:-1], errors[1:])
        ret, share = float(rewards.sum()), float(holds.mean())
    else:
        ret, share = 0.0, math.nan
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
        "fell": failure == "fall",
        "plant_failure": failure is not None and failure != "fall",
        "failure": failure,
    }


def steps_to_safe(steps: np.ndarray, violation_rates: np.ndarray) -> float:
    """First checkpoint from which every evaluation has zero violations (NaN if none).

    Args:
        steps: training steps of the checkpoints, increasing, shape ``(K,)``.
        violation_rates: violation rate at each checkpoint, shape ``(K,)``.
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
