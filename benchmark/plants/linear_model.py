"""Discrete-time linear models ``s(k+1) = A s(k) + B a(k)`` for the safety design.

The LMI of METHOD §2 needs the known linear part ``(A, B)`` of a plant. Two sources:

* an analytic model of a bundled plant, in its folder (``benchmark/plants/cartpole/
  linear_model.py``: the authors' cart-pole model, METHOD §3; ``benchmark/plants/a1/
  linear_model.py``: the A1's centre-of-mass double integrator, METHOD §5);
* :func:`finite_difference_model`: central differences of any plant's one-period
  response about a set point (what a user's own FMU gets).

:func:`benchmark.plants.bundle.linear_model_for` picks one by the name in
``DesignSpec.linear_model``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchmark.errors import UserInputError
from benchmark.plants.interface import Plant, PlantSpec, plant_source

DEGENERATE = 1e-12
"""Entries below this magnitude count as zero in :func:`finite_difference_model`'s check."""

FINITE_DIFFERENCE = "finite_difference"
"""The ``design.linear_model`` name of :func:`finite_difference_model`."""

RESET_TOLERANCE = 1e-4
"""How far, as a fraction of the difference step, the state read back after each reset
of :func:`finite_difference_model` may lie from the one asked for."""


@dataclass(frozen=True)
class LinearModel:
    """``s(k+1) = A s(k) + B a(k)`` about a set point, one step every ``dt`` seconds.

    Attributes:
        A: state matrix, shape ``(n, n)``.
        B: input matrix, shape ``(n, m)``.
        dt: seconds per step.
        state_names: names of the ``n`` states, in the order of ``A``'s rows.
        action_names: names of the ``m`` inputs, in the order of ``B``'s columns.
    """

    A: np.ndarray
    B: np.ndarray
    dt: float
    state_names: tuple[str, ...]
    action_names: tuple[str, ...]

    def __post_init__(self) -> None:
        n, m = len(self.state_names), len(self.action_names)
        if self.A.shape != (n, n) or self.B.shape != (n, m):
            raise ValueError(
                f"A {self.A.shape} and B {self.B.shape} do not match {n} states and {m} inputs"
            )

    @property
    def n_state(self) -> int:
        return len(self.state_names)

    @property
    def n_action(self) -> int:
        return len(self.action_names)


def finite_difference_model(
    plant: Plant,
    set_point: np.ndarray,
    action0: np.ndarray | None = None,
    eps: float = 1e-6,
) -> LinearModel:
    """Jacobians of one control period of ``plant`` about ``(set_point, action0)``.

    Each column is a central difference ``(f(c + h e_i) − f(c − h e_i)) / 2h`` of the state
    after ``plant.reset(state); plant.step(action)`` (no disturbance), in the plant's own
    state coordinates; ``dt = plant.spec.control_period``. The step is relative,
    ``h = eps · max(1, |c_i|)``: the truncation error ``h²|f'''|/6`` and the rounding error
    ``~1e-16 |f| / h`` balance near ``h ≈ 1e-5``, and the default ``1e-6`` keeps both near
    ``1e-10`` for unit-scale plants (a plant that integrates in single precision would
    need a larger ``eps``).

    Each reset must start the plant where it was asked to, within :data:`RESET_TOLERANCE`
    of the step in every state: the plant's own reset check is relative to the state,
    ``1e-6 · (1 + |s|)``, as large as the step itself near zero, so an FMU that ignores an
    initial-state parameter whose default is the set point would pass it and give a zero
    column of ``A``.

    Args:
        plant: a plant whose ``reset`` accepts any state, left reset at the set point.
        set_point: operating state, shape ``(n,)``.
        action0: operating action, shape ``(m,)`` (default zeros); ``action0 ± h`` must lie
            inside the actuator range, or clipping would hide the input's effect.
        eps: relative step.
    """
    spec = plant.spec
    state0 = np.asarray(set_point, dtype=np.float64).reshape(spec.n_state)
    action0 = (
        np.zeros(spec.n_action)
        if action0 is None
        else np.asarray(action0, dtype=np.float64).reshape(spec.n_action)
    )
    state_step = eps * np.maximum(1.0, np.abs(state0))
    action_step = eps * np.maximum(1.0, np.abs(action0))
    if np.any(action0 - action_step < spec.action_low) or np.any(
        action0 + action_step > spec.action_high
    ):
        raise UserInputError(
            plant_source(spec),
            field="action0",
            found=action0.tolist(),
            expected=f"an operating action inside [{spec.action_low}, {spec.action_high}]",
        )

    def next_state(state: np.ndarray, action: np.ndarray) -> np.ndarray:
        _check_reset(spec, state, np.array(plant.reset(state)), state_step)
        return np.array(plant.step(action), dtype=np.float64)

    def column(direction_state: np.ndarray, direction_action: np.ndarray, h: float) -> np.ndarray:
        forward = next_state(state0 + direction_state, action0 + direction_action)
        backward = next_state(state0 - direction_state, action0 - direction_action)
        return (forward - backward) / (2.0 * h)

    eye_n, eye_m = np.eye(spec.n_state), np.eye(spec.n_action)
    zero_n, zero_m = np.zeros(spec.n_state), np.zeros(spec.n_action)
    a = np.column_stack([column(h * eye_n[i], zero_m, h) for i, h in enumerate(state_step)])
    b = np.column_stack([column(zero_n, h * eye_m[j], h) for j, h in enumerate(action_step)])
    plant.reset(state0)
    _refuse_degenerate(spec, a, b)
    return LinearModel(
        A=a,
        B=b,
        dt=spec.control_period,
        state_names=spec.state_names,
        action_names=spec.action_names,
    )


def _check_reset(spec: PlantSpec, asked: np.ndarray, read: np.ndarray, step: np.ndarray) -> None:
    """The state ``read`` back after a reset to ``asked`` lies within
    :data:`RESET_TOLERANCE` of the difference ``step`` of it, in every state (shapes
    ``(n,)``)."""
    off = np.abs(read - asked) > RESET_TOLERANCE * step
    if not np.any(off):
        return
    through = [f" through {name}" for name in spec.initial_state_names] or [""] * spec.n_state
    wrong = [
        f"{name} = {read[i]:.6g} after asking {asked[i]:.6g}{through[i]}"
        for i, name in enumerate(spec.state_names)
        if off[i]
    ]
    raise UserInputError(
        plant_source(spec),
        field="plant.initial_state",
        found="; ".join(wrong) + f" (a finite-difference step of {step[off][0]:.3g})",
        expected="initial-state variables that the FMU applies at initialisation (the "
        f"state read back within {RESET_TOLERANCE:g} of the step, for design.linear_model: "
        f"{FINITE_DIFFERENCE})",
    )


def _refuse_degenerate(spec: PlantSpec, a: np.ndarray, b: np.ndarray) -> None:
    """A zero ``A`` (the plant ignores its state, e.g. an FMU that ignores the initial
    state it is reset to) or an input with no effect (a zero column of ``B``) is no model
    to design against: the LMI would come out "optimal" for a plant that is not there."""
    source = plant_source(spec)
    if np.all(np.abs(a) < DEGENERATE):
        raise UserInputError(
            source,
            field="design.linear_model",
            found="finite differences with A = 0 (the next state ignores the current one)",
            expected="a plant whose reset applies the state it is given (plant.initial_state)",
        )
    dead = [
        name
        for name, col in zip(spec.action_names, b.T, strict=True)
        if np.all(np.abs(col) < DEGENERATE)
    ]
    if dead:
        raise UserInputError(
            source,
            field="plant.action",
            found=f"finite differences with no effect of {', '.join(dead)} on the state",
            expected="inputs that act on the state within one control period",
        )
