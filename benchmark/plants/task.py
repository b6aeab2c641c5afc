"""The control task on a plant: set point, safety box, failure limits, resets, episodes.

A :class:`TaskSpec` is plant-independent data read from a plant file's ``task`` section
(and overridable by a scenario). States are indexed by name in the plant's state order.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class TaskSpec:
    """What the agent must do on a plant, and what counts as unsafe.

    Attributes:
        set_point: target state, shape ``(n,)``; errors are ``state - set_point``.
        safety_low, safety_high: the safety box on the error, shape ``(n,)``; unbounded
            states have ``-inf``/``+inf``. Leaving it is a safety violation.
        failure_low, failure_high: limits on the error beyond which the episode ends as
            a fall, shape ``(n,)`` (``inf`` where none).
        reset_low, reset_high: uniform range of the initial error, shape ``(n,)``.
        episode_steps: control steps per episode.
        tracked_state: name of the state whose error is the tracking error (or None).
    """

    set_point: np.ndarray
    safety_low: np.ndarray
    safety_high: np.ndarray
    failure_low: np.ndarray
    failure_high: np.ndarray
    reset_low: np.ndarray
    reset_high: np.ndarray
    episode_steps: int
    tracked_state: str | None = None


@dataclass(frozen=True)
class DesignSpec:
    """Inputs of the LMI safety design (METHOD §2).

    Attributes:
        linear_model: ``"finite_difference"`` or the name of an analytic model
            (``"cartpole"``).
        alpha: decay rate, ``0 < alpha < 1``.
        beta: action bound (``(F s)^2 <= 1/beta`` on the envelope), or None.
        box: half-widths of the design box by state name (states not named are free).
        solver: ``"CLARABEL"`` (default) or ``"SCS"``.
        tolerance: eigenvalue tolerance of the post-solve checks.
        states: the states the design acts on (default: all). The others get zero gain
            in ``F`` and zero rows in ``P`` (Ω does not bound them); the chosen states'
            dynamics must not depend on the others (e.g. the A1's world x, y).
    """

    linear_model: str
    alpha: float
    beta: float | None
    box: dict[str, float] = field(default_factory=dict)
    solver: str = "CLARABEL"
    tolerance: float = 1e-6
    states: tuple[str, ...] | None = None
