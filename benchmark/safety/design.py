"""The safety design of Phy-DRL (METHOD §2): the gain ``F`` and the envelope ``P``.

Given a linear model ``(A, B)``, a decay rate ``alpha``, a design box and an optional
action bound ``beta``, solve (cvxpy, Clarabel by default)::

    maximise   log det Q          over Q = Qᵀ (n×n), R (m×n)
    subject to [[α Q, (A Q + B R)ᵀ], [A Q + B R, Q]] ≽ 0     decay: ĀᵀPĀ ≼ αP
               D Q Dᵀ ≼ I                                    envelope inside the box
               [[Q, Rᵀ], [R, I/β]] ≽ 0                      ‖F s‖² ≤ 1/β on the envelope

with ``D`` one row ``e_i / h_i`` per boxed state ``i`` (half-width ``h_i``), then
``P = Q⁻¹`` and ``F = R P``; the residual action is ``a_phy = F s`` and
``Ā = A + B F``. The envelope is ``Ω = {s : sᵀ P s ≤ 1}`` over the error ``s`` (state
minus set point).

The box condition is the matrix inequality of the authors' LMI script, which reproduces
their cart-pole gain F ≈ [26.00, 19.42, 75.99, 13.86]. It implies the per-row condition
``d_i Q d_iᵀ ≤ 1`` (Ω inside the box) and is stricter: Ω lies inside the ellipsoid
``Σ (s_i / h_i)² ≤ 1`` inscribed in the box. (The per-row form gives a larger Ω and
F ≈ [25.91, 19.60, 76.42, 13.95].)

Every solution is checked before it is returned; a failed check raises
:class:`~benchmark.errors.DesignError` naming the condition and what to relax.

A design can also be given instead of solved (``design.fixed`` in a plant or scenario
file, :func:`fixed_design`): ``F`` and ``P`` are checked for shape, ``P ≻ 0``, the decay
(the smallest α that holds is reported) and Ω inside the box, each failure an input
error. ``design.residual_gain`` scales the model-based action the agents apply
(``residual_gain · F s``; the authors' runs use ``1.2 · F_s s``, METHOD §8) while Ā and
the rewards keep ``F``. ``design.json`` records the origin, ``"solved"`` or ``"fixed"``.
"""

from __future__ import annotations

import logging
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import cvxpy as cp
import numpy as np
import scipy.linalg

from benchmark.errors import DesignError, PlantFailure, UserInputError
from benchmark.plants.bundle import linear_model_for
from benchmark.plants.interface import Plant
from benchmark.plants.linear_model import DEGENERATE, LinearModel
from benchmark.plants.plant_file import PlantDefinition
from benchmark.plants.task import DesignSpec, FixedDesignSpec, TaskSpec

logger = logging.getLogger(__name__)

SOLVERS = ("CLARABEL", "SCS")
SOLVER_OPTIONS: dict[str, dict[str, Any]] = {
    "CLARABEL": {},
    # SCS's default accuracy leaves decay violations near 3e-4, far above the 1e-6 check.
    "SCS": {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 100_000},
}
MAX_ENVELOPE_CONDITION = 1e12
"""Largest accepted ``cond(P)``: beyond it the envelope is unbounded along some state."""

RELAX_HINT = (
    "relax: alpha closer to 1 (design.alpha), a looser design.box, a smaller beta "
    "(design.beta: a larger action bound) or none, or a linear model that matches the "
    "plant better (design.linear_model, design.model_parameters)"
)


@dataclass(frozen=True)
class SafetyDesign:
    """A solved design: ``a_phy = F s`` and the envelope ``Ω = {s : sᵀ P s ≤ 1}``.

    Attributes:
        model: the linear model it was designed on.
        F: gain, shape ``(m, n)``; ``a = F s`` with ``s`` the error state.
        P: envelope matrix, shape ``(n, n)``, positive definite.
        alpha: decay rate used, ``ĀᵀPĀ ≼ alpha·P``.
        beta: action bound used (``‖F s‖² ≤ 1/beta`` on Ω), or None.
        box: design box, state name -> half-width.
        solver: ``"CLARABEL"`` or ``"SCS"``; ``"fixed"`` for a given design.
        status: the solver's status (``"optimal"``); ``"checked"`` for a given design.
        solve_time_s: seconds spent building and solving the problem.
        origin: ``"solved"`` (the LMI) or ``"fixed"`` (F and P given in a file).
        residual_gain: the agents apply ``residual_gain · F s``; Ā and the rewards use F.
        outside_box: for a fixed design whose Ω leaves its box (``box_check: report``),
            state name -> ``[extent of Ω, half-width of the box]``; empty otherwise.
    """

    model: LinearModel
    F: np.ndarray
    P: np.ndarray
    alpha: float
    beta: float | None
    box: dict[str, float]
    solver: str
    status: str
    solve_time_s: float
    origin: str = "solved"
    residual_gain: float = 1.0
    outside_box: dict[str, list[float]] = field(default_factory=dict)

    @property
    def A_bar(self) -> np.ndarray:
        """Closed-loop matrix ``A + B F``, shape ``(n, n)``."""
        return self.model.A + self.model.B @ self.F

    @property
    def residual_F(self) -> np.ndarray:
        """The gain of the model-based action the agents apply, ``residual_gain · F``,
        shape ``(m, n)``."""
        return self.residual_gain * self.F

    def half_widths(self) -> dict[str, float]:
        """Extent of Ω along each state axis, ``sqrt((P⁻¹)_ii)``, by state name; ``inf``
        along states the design leaves out (zero rows of ``P``)."""
        active = np.any(self.P != 0.0, axis=1)
        extents = np.full(len(self.P), np.inf)
        extents[active] = np.sqrt(np.diag(np.linalg.inv(self.P[np.ix_(active, active)])))
        return dict(zip(self.model.state_names, extents.tolist(), strict=True))

    def contains(self, states: np.ndarray) -> np.ndarray:
        """Whether error states (shape ``(..., n)``) lie in Ω; bool of shape ``(...)``."""
        s = np.asarray(states, dtype=np.float64)
        return np.einsum("...i,ij,...j->...", s, self.P, s) <= 1.0

    def to_json(self) -> dict[str, Any]:
        """The design as plain lists and numbers."""
        return {
            "state_names": list(self.model.state_names),
            "action_names": list(self.model.action_names),
            "dt": self.model.dt,
            "A": self.model.A.tolist(),
            "B": self.model.B.tolist(),
            "F": self.F.tolist(),
            "P": self.P.tolist(),
            "alpha": self.alpha,
            "beta": self.beta,
            "box": dict(self.box),
            "half_widths": {
                k: (v if np.isfinite(v) else None) for k, v in self.half_widths().items()
            },
            "solver": self.solver,
            "status": self.status,
            "solve_time_s": self.solve_time_s,
            "origin": self.origin,
            "residual_gain": self.residual_gain,
            "outside_box": dict(self.outside_box),
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> SafetyDesign:
        """The design that :meth:`to_json` wrote (its ``half_widths`` are derived, so
        not read back)."""
        model = LinearModel(
            A=np.array(data["A"], dtype=np.float64),
            B=np.array(data["B"], dtype=np.float64),
            dt=float(data["dt"]),
            state_names=tuple(data["state_names"]),
            action_names=tuple(data["action_names"]),
        )
        return cls(
            model=model,
            F=np.array(data["F"], dtype=np.float64),
            P=np.array(data["P"], dtype=np.float64),
            alpha=float(data["alpha"]),
            beta=None if data["beta"] is None else float(data["beta"]),
            box={name: float(width) for name, width in data["box"].items()},
            solver=data["solver"],
            status=data["status"],
            solve_time_s=float(data["solve_time_s"]),
            origin=data.get("origin", "solved"),
            residual_gain=float(data.get("residual_gain", 1.0)),
            outside_box={k: list(v) for k, v in data.get("outside_box", {}).items()},
        )


def _box_rows(model: LinearModel, box: Mapping[str, float], source: str) -> np.ndarray:
    """``D``: one row ``e_i / h_i`` per boxed state, in state order; shape ``(k, n)``."""
    rows = []
    for name, half_width in box.items():
        if name not in model.state_names:
            raise UserInputError(
                source,
                field=f"design.box.{name}",
                found=name,
                expected=f"a state of {model.state_names}",
            )
        if not (np.isfinite(half_width) and half_width > 0):
            raise UserInputError(
                source,
                field=f"design.box.{name}",
                found=half_width,
                expected="a finite half-width > 0",
            )
        rows.append((model.state_names.index(name), 1.0 / half_width))
    d = np.zeros((len(rows), model.n_state))
    for row, (index, inverse_width) in enumerate(sorted(rows)):
        d[row, index] = inverse_width
    return d


def _check_inputs(
    alpha: float, beta: float | None, solver: str, tolerance: float, source: str
) -> None:
    if not 0.0 < alpha < 1.0:
        raise UserInputError(source, field="design.alpha", found=alpha, expected="0 < alpha < 1")
    if beta is not None and not beta > 0.0:
        raise UserInputError(source, field="design.beta", found=beta, expected="beta > 0 or none")
    if solver not in SOLVERS:
        raise UserInputError(
            source, field="design.solver", found=solver, expected=f"one of {SOLVERS}"
        )
    if not 0.0 < tolerance < alpha:
        raise UserInputError(
            source, field="design.tolerance", found=tolerance, expected="0 < tolerance < alpha"
        )


def _symmetric(block: cp.Expression) -> cp.Expression:
    return (block + block.T) / 2


def _decay_block(
    model: LinearModel, q: cp.Variable, r: cp.Variable, alpha: float, action_scale: float
) -> cp.Constraint:
    """``[[α Q, (A Q + B̃ R)ᵀ], [A Q + B̃ R, Q]] ≽ 0`` with ``B̃ = B / action_scale``."""
    closed_loop = model.A @ q + (model.B / action_scale) @ r
    return _symmetric(cp.bmat([[alpha * q, closed_loop.T], [closed_loop, q]])) >> 0


def _envelope_problem(
    model: LinearModel, d: np.ndarray, alpha: float, beta: float | None
) -> tuple[cp.Problem, cp.Variable, cp.Variable, float]:
    """The LMI of the module docstring; returns ``(problem, Q, R̃, action_scale)``.

    With an action bound the input is scaled by ``sqrt(beta)`` (``R = R̃ / sqrt(beta)``)
    so that the bound block is ``[[Q, R̃ᵀ], [R̃, I]]``: unscaled, SCS stalls.
    """
    n, m = model.n_state, model.n_action
    action_scale = 1.0 if beta is None else float(np.sqrt(beta))
    q = cp.Variable((n, n), symmetric=True)
    r = cp.Variable((m, n))
    constraints = [_decay_block(model, q, r, alpha, action_scale)]
    if len(d):
        constraints.append(np.eye(len(d)) - d @ q @ d.T >> 0)
    if beta is not None:
        constraints.append(_symmetric(cp.bmat([[q, r.T], [r, np.eye(m)]])) >> 0)
    return cp.Problem(cp.Maximize(cp.log_det(q)), constraints), q, r, action_scale


def _slow_uncontrollable_modes(model: LinearModel, alpha: float) -> list[complex]:
    """Eigenvalues ``λ`` of ``A`` with ``|λ|² ≥ alpha`` that the input cannot move.

    PBH test: ``λ`` is uncontrollable when ``[A − λI, B]`` loses rank. Such a mode stays an
    eigenvalue of every ``Ā = A + B F``, so ``ĀᵀPĀ ≼ alpha·P`` has no solution; without
    one the decay condition alone is feasible (pole placement).
    """
    n = model.n_state
    modes = []
    for eigenvalue in np.linalg.eigvals(model.A):
        if abs(eigenvalue) ** 2 < alpha:
            continue
        pencil = np.hstack([model.A - eigenvalue * np.eye(n), model.B])
        singular_values = np.linalg.svd(pencil, compute_uv=False)
        if singular_values[-1] <= 1e-9 * max(1.0, singular_values[0]):
            modes.append(complex(eigenvalue))
    return modes


def _solve(problem: cp.Problem, solver: str) -> str:
    """Solve; return the status, or ``"solver error"`` when the solver gives up.

    cvxpy's warning on inaccurate solutions is silenced: the status it warns about is
    returned and turned into a DesignError.
    """
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            problem.solve(solver=solver, **SOLVER_OPTIONS[solver])
    except cp.SolverError:
        return "solver error"
    return problem.status


def _diagnosis(
    model: LinearModel,
    d: np.ndarray,
    box: Mapping[str, float],
    alpha: float,
    beta: float | None,
    solver: str,
    outcome: str,
    tolerance: float,
) -> str:
    """Which condition makes the LMI fail, found by re-solving parts of it."""
    failure = f"the LMI is not solved: {solver} gave {outcome!r} (alpha={alpha}, beta={beta})"
    slow_modes = _slow_uncontrollable_modes(model, alpha)
    if slow_modes:
        return (
            f"{failure}; the decay condition ĀᵀPĀ ≼ alpha·P has no solution: the modes "
            f"{slow_modes} of A cannot be moved by the input and have |λ|² ≥ alpha; relax: "
            "alpha above their |λ|² (design.alpha), or a linear model whose input reaches "
            "them (design.linear_model, design.model_parameters: model mismatch)"
        )
    # The probe asks only whether the LMI without the action bound has a solution: an
    # inaccurate optimum shows one too (without the bound, Q may grow along the loosely
    # boxed velocities, and Clarabel's optimum there is inaccurate on some CPUs).
    if beta is not None and _solve(
        _envelope_problem(model, d, alpha - tolerance, None)[0], solver
    ) in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        return (
            f"{failure}; it solves without the action bound, so ‖F s‖² ≤ 1/beta is too "
            "tight for decay at alpha; relax: a smaller beta (design.beta: a larger action "
            "bound) or none, or alpha closer to 1 (design.alpha)"
        )
    free = [name for name in model.state_names if name not in box]
    unbounded = (
        f", or bound the states outside design.box (the envelope may be unbounded along "
        f"them): {free}"
        if free
        else ""
    )
    return (
        f"{failure}; decay at alpha inside the design box {dict(box)} needs an envelope "
        f"too thin or too fast for the solver; relax: alpha closer to 1 (design.alpha), a "
        f"looser design.box{unbounded}, or a linear model that matches the plant better "
        "(design.linear_model, design.model_parameters)"
    )


def _check_solution(design: SafetyDesign, d: np.ndarray, q: np.ndarray, tolerance: float) -> None:
    """Raise DesignError unless ``P ≻ 0``, the decay, the box and the action bound hold
    for ``design`` (``d``: the box rows, ``q = P⁻¹`` as solved).

    The decay and action conditions are measured as generalised eigenvalues relative to
    ``P`` (scale-free): ``max_s (Ās)ᵀP(Ās) / sᵀPs ≤ alpha + tol``,
    ``λmax(D Q Dᵀ) ≤ 1 + tol`` and ``λmax(β F Q Fᵀ) ≤ 1 + tol``.
    """
    model, f, p, alpha, beta = design.model, design.F, design.P, design.alpha, design.beta
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(f))):
        raise DesignError(f"the LMI solution has non-finite entries; {RELAX_HINT}")
    p_eigenvalues = np.linalg.eigvalsh(p)
    if p_eigenvalues[0] <= 0.0:
        raise DesignError(
            f"P is not positive definite (smallest eigenvalue {p_eigenvalues[0]:.3g}); {RELAX_HINT}"
        )
    if p_eigenvalues[-1] / p_eigenvalues[0] > MAX_ENVELOPE_CONDITION:
        extents = np.sqrt(np.diag(q))
        widest = [model.state_names[i] for i in np.argsort(extents)[::-1][:3]]
        raise DesignError(
            f"the envelope is unbounded (cond(P) = {p_eigenvalues[-1] / p_eigenvalues[0]:.3g}"
            f" > {MAX_ENVELOPE_CONDITION:.0e}): log det Q grows without limit along {widest}; "
            "bound those states in design.box"
        )
    a_bar = design.A_bar
    achieved_decay = scipy.linalg.eigh(a_bar.T @ p @ a_bar, p, eigvals_only=True)[-1]
    if achieved_decay > alpha + tolerance:
        raise DesignError(
            f"decay condition ĀᵀPĀ ≼ alpha·P fails: achieved rate {achieved_decay:.9g} > "
            f"alpha {alpha} + tolerance {tolerance:g}; {RELAX_HINT}"
        )
    box_extent = np.linalg.eigvalsh(d @ q @ d.T)[-1] if len(d) else 0.0
    if box_extent > 1.0 + tolerance:
        raise DesignError(
            f"envelope condition D Q Dᵀ ≼ I fails: largest eigenvalue {box_extent:.9g} > "
            f"1 + tolerance {tolerance:g}; {RELAX_HINT}"
        )
    if beta is not None:
        action_extent = np.linalg.eigvalsh(beta * f @ q @ f.T)[-1]
        if action_extent > 1.0 + tolerance:
            raise DesignError(
                f"action bound ‖F s‖² ≤ 1/beta fails on the envelope: β·λmax(F Q Fᵀ) = "
                f"{action_extent:.9g} > 1 + tolerance {tolerance:g}; {RELAX_HINT}"
            )


def design_safety(
    model: LinearModel,
    box: Mapping[str, float],
    alpha: float,
    beta: float | None = None,
    solver: str = "CLARABEL",
    tolerance: float = 1e-6,
    source: str = "design",
) -> SafetyDesign:
    """Solve and check the LMI of METHOD §2 on ``model``.

    The decay is imposed at ``alpha − tolerance`` and checked at ``alpha + tolerance``:
    the margin absorbs the solver's round-off (up to ~1e-6 in the achieved rate on stiff
    models such as the A1 at 50 Hz), so a feasible design is not refused for it.

    Args:
        model: discrete-time ``(A, B)``.
        box: half-widths of the design box by state name (states not named are free).
        alpha: decay rate, ``0 < alpha < 1``.
        beta: action bound (``‖F s‖² ≤ 1/beta`` on the envelope), or None.
        solver: ``"CLARABEL"`` or ``"SCS"``.
        tolerance: slack of the post-solve checks (dimensionless, see the checks).
        source: where the design's inputs are written (a scenario or plant file), the
            first words of every error.

    Raises:
        UserInputError: a box name that is not a state, or an out-of-range input.
        DesignError: the LMI is infeasible, unbounded, inaccurately solved, or its
            solution fails a check; the message names the design fields to relax.
    """
    _check_inputs(alpha, beta, solver, tolerance, source)
    d = _box_rows(model, box, source)
    try:
        return _solve_and_check(model, d, box, alpha, beta, solver, tolerance)
    except DesignError as exc:
        raise DesignError(f"{source}: {exc}") from None


def _solve_and_check(
    model: LinearModel,
    d: np.ndarray,
    box: Mapping[str, float],
    alpha: float,
    beta: float | None,
    solver: str,
    tolerance: float,
) -> SafetyDesign:
    """The solved and checked design of :func:`design_safety` (``d``: the box rows)."""
    started = time.perf_counter()
    problem, q_variable, r_variable, action_scale = _envelope_problem(
        model, d, alpha - tolerance, beta
    )
    status = _solve(problem, solver)
    solve_time_s = time.perf_counter() - started
    if status != cp.OPTIMAL or q_variable.value is None:
        raise DesignError(_diagnosis(model, d, box, alpha, beta, solver, status, tolerance))
    q = (q_variable.value + q_variable.value.T) / 2
    r = r_variable.value / action_scale
    p = np.linalg.inv(q)
    p = (p + p.T) / 2
    design = SafetyDesign(
        model=model,
        F=r @ p,
        P=p,
        alpha=float(alpha),
        beta=None if beta is None else float(beta),
        box={name: float(width) for name, width in box.items()},
        solver=solver,
        status=status,
        solve_time_s=solve_time_s,
    )
    _check_solution(design, d, q, tolerance)
    return design


def design_for(
    definition: PlantDefinition, plant: Plant | None = None, source: str | None = None
) -> SafetyDesign:
    """The design that a plant definition's ``design`` section asks for.

    The model steps one control period of the plant. The analytic ``cartpole`` model
    reads the plant's current parameters, so it needs ``plant``. ``source`` names where
    the design's inputs are written in every error (default: the plant file); a plant
    failure while the model is measured is a DesignError.
    """
    spec = definition.design
    source = str(definition.source) if source is None else source
    params = None if plant is None else plant.parameters()
    task = definition.task if params is None else definition.task_for(params)
    dt = definition.spec.control_period
    try:
        model = linear_model_for(spec.linear_model, plant, params, dt, task.set_point, source)
    except PlantFailure as failure:
        raise DesignError(
            f"{source}: the plant failed while its linear model was measured "
            f"({failure.reason}); check the plant parameters it has (design.model_parameters, "
            "and the plant's own)"
        ) from None
    if model.state_names != definition.spec.state_names:
        raise UserInputError(
            source,
            field="design.linear_model",
            found=f"{spec.linear_model} over {model.state_names}",
            expected=f"a model over the plant's states {definition.spec.state_names}",
        )
    _refuse_unfelt_states(model, spec, source)
    if spec.fixed is not None:
        design = fixed_design(model, spec.fixed, spec.alpha, spec.box, task, spec.tolerance, source)
    elif spec.states is None:
        design = design_safety(
            model, spec.box, spec.alpha, spec.beta, spec.solver, spec.tolerance, source
        )
    else:
        design = _design_on_states(model, spec, source)
    return replace(design, residual_gain=spec.residual_gain)


def _refuse_unfelt_states(model: LinearModel, spec: DesignSpec, source: str) -> None:
    """Refuse a state with a zero column of ``A`` (the next state does not depend on it,
    e.g. an FMU that ignores its initial-state parameter) that the design feeds back: a
    gain on it would be designed for a plant that is not there. A state is not fed back
    when ``design.states`` leaves it out, or a fixed design's ``F`` has a zero column."""
    unfelt = [
        name
        for name, column in zip(model.state_names, model.A.T, strict=True)
        if np.all(np.abs(column) < DEGENERATE)
    ]
    if not unfelt:
        return
    if spec.fixed is not None:
        gain = np.asarray(spec.fixed.F)
        if gain.ndim != 2 or gain.shape[1] != model.n_state:
            return  # the shape is refused by fixed_design
        fed = {n for n, column in zip(model.state_names, gain.T, strict=True) if np.any(column)}
        way = "a zero column of design.fixed.F for them"
    else:
        fed = set(spec.states or model.state_names)
        way = "design.states without them"
    refused = [name for name in unfelt if name in fed]
    if refused:
        raise UserInputError(
            source,
            field="design.linear_model",
            found=f"{spec.linear_model}: A has a zero column for {', '.join(refused)} (the next "
            "state does not depend on them: does the plant apply their initial state?)",
            expected=f"a model in which every state fed back acts on the next state, or {way} "
            "(states the design does not feed back)",
        )


def fixed_design(
    model: LinearModel,
    fixed: FixedDesignSpec,
    alpha: float | None,
    box: Mapping[str, float],
    task: TaskSpec,
    tolerance: float,
    source: str,
) -> SafetyDesign:
    """A design given by ``F`` and ``P`` (``design.fixed``), checked on ``model``.

    Checks, each a :class:`~benchmark.errors.UserInputError` naming ``source`` and the
    field: the shapes ``F (m, n)`` and ``P (n, n)``; ``P`` symmetric and positive
    definite; the decay ``ĀᵀPĀ ≼ αP`` with ``Ā = A + B F``, where the smallest α that
    holds (the largest generalised eigenvalue) is computed and must be below 1, and at
    most ``alpha + tolerance`` when ``alpha`` is given; and Ω inside the box (``box``,
    or the task's safety box where ``box`` is empty) along every boxed state, measured by
    the extent ``sqrt((P⁻¹)_ii)``. With ``box_check: report`` an envelope outside the box
    is recorded in ``outside_box`` and logged instead of refused.
    """
    n, m = model.n_state, model.n_action
    f, p = np.asarray(fixed.F, dtype=np.float64), np.asarray(fixed.P, dtype=np.float64)
    for name, matrix, shape in (("F", f, (m, n)), ("P", p, (n, n))):
        if matrix.shape != shape:
            raise UserInputError(
                source,
                field=f"design.fixed.{name}",
                found=f"shape {matrix.shape}",
                expected=f"shape {shape} over states {model.state_names} and actions "
                f"{model.action_names}",
            )
        if not np.all(np.isfinite(matrix)):
            raise UserInputError(
                source, field=f"design.fixed.{name}", found="non-finite entries", expected="numbers"
            )
    asymmetry = np.max(np.abs(p - p.T))
    if asymmetry > 1e-9 * max(1.0, np.max(np.abs(p))):
        raise UserInputError(
            source,
            field="design.fixed.P",
            found=f"an asymmetric matrix (largest |P - Pᵀ| = {asymmetry:.3g})",
            expected="a symmetric positive definite matrix",
        )
    p = (p + p.T) / 2
    smallest = float(np.linalg.eigvalsh(p)[0])
    if smallest <= 0.0:
        raise UserInputError(
            source,
            field="design.fixed.P",
            found=f"smallest eigenvalue {smallest:.6g}",
            expected="a positive definite matrix (all eigenvalues > 0)",
        )
    a_bar = model.A + model.B @ f
    achieved = float(scipy.linalg.eigh(a_bar.T @ p @ a_bar, p, eigvals_only=True)[-1])
    if achieved >= 1.0 or (alpha is not None and achieved > alpha + tolerance):
        raise UserInputError(
            source,
            field="design.fixed" if alpha is None else "design.alpha",
            found=f"the smallest decay rate that holds, α = {achieved:.9g}",
            expected=f"ĀᵀPĀ ≼ αP with α < 1 (Ā = A + B F on the linear model {model.state_names})"
            + ("" if alpha is None else f" and α ≤ design.alpha = {alpha} + {tolerance:g}"),
        )
    if not box:
        box = {
            name: float(high)
            for name, low, high in zip(
                model.state_names, task.safety_low, task.safety_high, strict=True
            )
            if np.isfinite(high) and low == -high
        }
    extents = np.sqrt(np.diag(np.linalg.inv(p)))
    outside = {
        name: [float(extents[model.state_names.index(name)]), float(width)]
        for name, width in box.items()
        if extents[model.state_names.index(name)] > width * (1.0 + tolerance)
    }
    if outside and fixed.box_check == "refuse":
        raise UserInputError(
            source,
            field="design.fixed.P",
            found="an envelope Ω = {s : sᵀPs ≤ 1} reaching "
            + ", ".join(f"|{k}| ≤ {v[0]:.6g}" for k, v in outside.items()),
            expected=f"Ω inside the box {dict(box)}, or design.fixed.box_check: report",
        )
    if outside:
        logger.warning(
            "%s: the fixed design's envelope leaves its box: %s (box_check: report)",
            source,
            ", ".join(f"{k} reaches {v[0]:.4g} > {v[1]:.4g}" for k, v in outside.items()),
        )
    return SafetyDesign(
        model=model,
        F=f,
        P=p,
        alpha=achieved if alpha is None else float(alpha),
        beta=None,
        box={name: float(width) for name, width in box.items()},
        solver="fixed",
        status="checked",
        solve_time_s=0.0,
        origin="fixed",
        outside_box=outside,
    )


def _design_on_states(model: LinearModel, spec: DesignSpec, source: str) -> SafetyDesign:
    """Design on the states ``spec.states`` and embed the result in the full state:
    zero gain on, and no envelope along, the states left out."""
    names = model.state_names
    chosen = np.array([names.index(s) for s in spec.states])
    others = np.setdiff1d(np.arange(len(names)), chosen)
    if np.any(model.A[np.ix_(chosen, others)] != 0.0):
        raise UserInputError(
            source,
            field="design.states",
            found=list(spec.states),
            expected="states whose linear dynamics do not depend on the states left out",
        )
    sub = LinearModel(
        A=model.A[np.ix_(chosen, chosen)],
        B=model.B[chosen],
        dt=model.dt,
        state_names=tuple(spec.states),
        action_names=model.action_names,
    )
    part = design_safety(sub, spec.box, spec.alpha, spec.beta, spec.solver, spec.tolerance, source)
    f = np.zeros((model.n_action, len(names)))
    f[:, chosen] = part.F
    p = np.zeros((len(names), len(names)))
    p[np.ix_(chosen, chosen)] = part.P
    return replace(part, model=model, F=f, P=p)
