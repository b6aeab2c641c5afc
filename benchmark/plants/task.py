"""The control task on a plant: set point, safety box, failure limits, resets, episodes.

A :class:`TaskSpec` is plant-independent data read from a plant file's ``task`` section
(a set point that follows a plant parameter is filled in by
:meth:`~benchmark.plants.plant_file.PlantDefinition.task_for`). States are indexed by
name in the plant's state order. :meth:`TaskSpec.classify` says where an error lies:
inside the safety box, outside it (a safety violation), outside the failure box (a fall)
or outside the plant's declared bounds (a plant failure). It and :meth:`TaskSpec.error_of`
are thin calls of the compiled kernel (:mod:`benchmark.plants.task_kernel`), their one
definition, which the control loop's step calls too.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np

from benchmark.plants import task_kernel


class Classification(NamedTuple):
    """Where errors lie; each entry is a bool array of the errors' leading shape ``(...)``.

    Attributes:
        unsafe: outside the safety box (a safety violation).
        fallen: outside the failure box (the episode ends as a fall).
        out_of_bounds: the state outside the plant's declared bounds (a plant failure).
    """

    unsafe: np.ndarray
    fallen: np.ndarray
    out_of_bounds: np.ndarray


_BITS = (task_kernel.UNSAFE, task_kernel.FALLEN, task_kernel.OUT_OF_BOUNDS)
"""The kernel's flag of each of :class:`Classification`'s entries, in its order."""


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
        state_low, state_high: the plant's declared (finite) state bounds, shape ``(n,)``;
            a state outside them is a plant failure.
        episode_steps: control steps per episode.
        tracked_state: name of the state whose error is the tracking error (or None).
        wrapped: indices of angle states whose error is wrapped into ``[−π, π)``
            (:meth:`error_of`); empty by default (errors unwrapped).
    """

    set_point: np.ndarray
    safety_low: np.ndarray
    safety_high: np.ndarray
    failure_low: np.ndarray
    failure_high: np.ndarray
    reset_low: np.ndarray
    reset_high: np.ndarray
    state_low: np.ndarray
    state_high: np.ndarray
    episode_steps: int
    tracked_state: str | None = None
    wrapped: tuple[int, ...] = ()

    def error_of(self, state: np.ndarray, set_point: np.ndarray) -> np.ndarray:
        """The error ``state − set_point`` (shape ``(..., n)``), with the angle states of
        :attr:`wrapped` wrapped into ``[−π, π)`` (a pole that turned over counts from
        upright again, as in the authors' code)."""
        return task_kernel.errors_of(state, set_point, self.wrap_mask)

    def start_of(self, state: np.ndarray) -> tuple[np.ndarray, bool]:
        """:meth:`error_of` one state ``(n,)`` against :attr:`set_point` (a new array), and
        whether it is :meth:`unsafe`, in one call of the kernel (an episode's start)."""
        error, flags = self._start(state)
        return error, bool(flags & task_kernel.UNSAFE)

    @cached_property
    def _start(self) -> task_kernel.Start:
        return task_kernel.Start(self.set_point, self.wrap_mask, self.boxes)

    @cached_property
    def wrap_mask(self) -> np.ndarray:
        """:attr:`wrapped` as the compiled kernel takes it: ``(n,)`` uint8, 1 where wrapped."""
        return task_kernel.wrap_mask(len(self.set_point), self.wrapped)

    @cached_property
    def error_low(self) -> np.ndarray:
        """The declared state bounds as error bounds, ``state_low − set_point``, ``(n,)``."""
        return self.state_low - self.set_point

    @cached_property
    def error_high(self) -> np.ndarray:
        """``state_high − set_point``, shape ``(n,)``."""
        return self.state_high - self.set_point

    @cached_property
    def boxes(self) -> tuple[np.ndarray, np.ndarray]:
        """The three boxes on the error, in :class:`Classification`'s order (the safety
        box, the failure box, the declared bounds): ``(low, high)``, each ``(3, n)``."""
        low = np.stack([self.safety_low, self.failure_low, self.error_low])
        high = np.stack([self.safety_high, self.failure_high, self.error_high])
        return low, high

    def classify(
        self, error: np.ndarray, boxes: tuple[np.ndarray, np.ndarray] | None = None
    ) -> Classification:
        """Where errors of shape ``(..., n)`` lie, as bool arrays of shape ``(...)``: the
        one definition, for one error (shape ``()``) as for a batch's.

        ``boxes``: the :attr:`boxes` of each error's own task, box-major: each
        ``(3, ..., n)`` (the three boxes along the first axis, as a batch keeps them, so
        that each box's flags are one contiguous row), for errors whose set points are
        their own (a batch's episodes, each with its parameters); default this task's. A
        NaN entry compares false, so it counts as outside all three boxes."""
        low, high = self.boxes if boxes is None else boxes
        flags = task_kernel.classify(error, np.asarray(low), np.asarray(high))
        return Classification(*(_flagged(flags, bit) for bit in _BITS))

    def unsafe(self, error: np.ndarray) -> np.ndarray:
        """:meth:`classify`'s ``unsafe`` alone: whether errors ``(..., n)`` leave the safety
        box, ``(...)``."""
        low, high = self.boxes
        return _flagged(task_kernel.classify(error, low, high), task_kernel.UNSAFE)


def _flagged(flags: np.ndarray, bit: int) -> np.ndarray:
    """Where ``flags`` (uint8 ``(...)``) have ``bit``: bool ``(...)``, a NumPy bool for
    one error (as a reduction over its states gives)."""
    if flags.ndim == 0:
        return np.bool_(int(flags) & bit)
    return flags & bit != 0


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
        fixed: a design given directly instead of solved (:class:`FixedDesignSpec`), or
            None. ``alpha`` is then the decay rate to check (None: the smallest that
            holds) and ``box`` the box Ω must lie in (empty: the safety box).
        residual_gain: factor on the model-based action: the agents apply
            ``residual_gain · F s`` (the authors apply ``1.2 · F_s s``, METHOD §8); the
            rewards and checks use ``F``.
    """

    linear_model: str
    alpha: float | None
    beta: float | None
    box: dict[str, float] = field(default_factory=dict)
    solver: str = "CLARABEL"
    tolerance: float = 1e-6
    states: tuple[str, ...] | None = None
    fixed: FixedDesignSpec | None = None
    residual_gain: float = 1.0


@dataclass(frozen=True)
class FixedDesignSpec:
    """A safety design given by its matrices (a plant or scenario file's ``design.fixed``).

    Attributes:
        F: gain, shape ``(m, n)``.
        P: envelope matrix, shape ``(n, n)``.
        box_check: ``"refuse"`` (Ω outside the box is an input error) or ``"report"``
            (it is recorded in the design and logged, for reproducing a published design
            whose envelope pokes out of its box).
    """

    F: np.ndarray
    P: np.ndarray
    box_check: str = "refuse"
