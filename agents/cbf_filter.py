"""``cbf_filter``: a discrete-time control-barrier-function safety filter around any agent
(Ames et al., "Control Barrier Functions: Theory and Applications", ECC 2019).

The barrier is the design's envelope, ``h(s) = 1 − sᵀPs`` (``h ≥ 0`` on Ω). Each step
the filter applies the action nearest (Euclidean, plant units) the inner agent's action
``u_a`` that keeps ``h(s') ≥ (1 − γ) h(s)`` on the linear model ``s' = A s + B u``,
inside the action bounds::

    minimise ‖u − u_a‖²   subject to   (A s + B u)ᵀ P (A s + B u) ≤ γ + (1 − γ) sᵀPs,
                                       low ≤ u ≤ high

with ``γ = barrier_rate`` in ``(0, 1]`` (small: ``h`` may shrink slowly, the state
approaches the boundary of Ω slowly; 1: only ``s'`` in Ω is asked). Inside Ω the
design's own action ``F s`` meets the condition for every γ (``ĀᵀPĀ ≼ αP``), so the
program is feasible there whenever ``F s`` lies inside the bounds. When the clipped
``u_a`` meets the condition it is the answer and nothing is solved. Otherwise
(:class:`BarrierFilter`):

* one action (``m = 1``): the condition is a quadratic ``c₂u² + 2c₁u + c₀ ≤ r`` in ``u``,
  an interval in closed form; the answer is ``u_a`` clipped to the interval and the
  bounds;
* several actions: the program is a second-order cone program in Clarabel's standard
  form, ``min ½xᵀ(2I)x − 2u_aᵀx`` subject to ``high − u ≥ 0``, ``u − low ≥ 0`` and
  ``(√r, R(A s + B u)) ∈ SOC`` with ``RᵀR = P``: the matrices are built once, and each
  step only updates the linear term and the cone offsets (``√r``, ``R A s``) and
  re-solves. cvxpy would state the same program with Parameters, but its re-solve
  spends about 2 ms a step rebuilding sparse matrices (against about 0.05 ms for the
  solve); ``tests/test_cbf_filter.py`` solves the cvxpy statement of the program and
  holds this one to it.

When no bounded action meets the condition (the interval misses the bounds, or Clarabel
finds the program infeasible), the step counts as infeasible and the filter applies, by
its ``when_infeasible`` option:

* ``least_violation`` (the default): the bounded action that violates the condition
  least, ``argmin_{low ≤ u ≤ high} (A s + B u)ᵀP(A s + B u)``, the best bounded action
  for ``h(s')``. It is the standard slack relaxation's answer (``h(s') ≥ (1 − γ) h(s) −
  δ``, ``δ ≥ 0`` with ``M δ`` added to the objective) as its penalty ``M`` grows: one
  action, ``−c₁/c₂`` clipped to the bounds; several, a bounded least-squares problem
  (SciPy's ``lsq_linear``, BVLS), unique for a ``R B`` of full column rank;
* ``agent_action_clipped``: the inner agent's action ``u_a`` clipped to the bounds, which
  may push the state farther out where a bounded action would pull it in.

A solver failure (any other status, or a solution that misses the condition) applies
``u_a`` clipped and is counted apart.

Figures (:mod:`agents.assurance_metrics`): :meth:`CBFFilterAgent.step_record` gives the
last step's ``action_change`` ``‖u − u_a‖₂`` and ``infeasible``;
:meth:`CBFFilterAgent.diagnostics` counts steps, interventions, the summed action
change, infeasible steps and solver failures since construction and since
:meth:`CBFFilterAgent.reset_diagnostics`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

import clarabel
import numpy as np
import scipy.optimize
import scipy.sparse

from agents.api import AgentContext, Option
from agents.assurance_metrics import cbf_metrics
from agents.envelope import envelope_root
from agents.wrapped import WrapperAgent, agent_spec_option
from benchmark.errors import UserInputError
from benchmark.safety.design import SafetyDesign

CLARABEL_TOLERANCE = 1e-10
"""Clarabel's gap, feasibility and KKT-ratio tolerances: at its defaults (1e-8) the
action can be 1e-4 N off the closed form's on the cart-pole, whose ``‖R B‖`` is 0.03."""
SOLUTION_TOLERANCE = 1e-6
"""Relative slack on the barrier condition accepted of a Clarabel solution."""
METHODS = ("auto", "closed_form", "socp")
WHEN_INFEASIBLE = ("least_violation", "agent_action_clipped")
SOLVED = (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved)
INFEASIBLE = (clarabel.SolverStatus.PrimalInfeasible, clarabel.SolverStatus.AlmostPrimalInfeasible)


class Filtered(NamedTuple):
    """One filtered action.

    Attributes:
        action: the action to apply, ``(m,)``, inside the bounds.
        infeasible: no bounded action met the condition (``action`` is the filter's
            ``when_infeasible`` choice).
        solver_failed: Clarabel failed (``action`` is ``u_a`` clipped).
    """

    action: np.ndarray
    infeasible: bool
    solver_failed: bool


class BarrierFilter:
    """The projection of the module docstring for one design, rate and action box.

    Args:
        design: the safety design (``P`` and the linear model ``A``, ``B``).
        rate: γ in ``h(s') ≥ (1 − γ) h(s)``.
        low, high: the action bounds, ``(m,)``.
        method: ``"closed_form"`` (one action only), ``"socp"``, or ``"auto"`` (the
            closed form for one action, else the SOCP).
        when_infeasible: the action where none meets the condition, one of
            :data:`WHEN_INFEASIBLE` (module docstring).
    """

    def __init__(
        self,
        design: SafetyDesign,
        rate: float,
        low: np.ndarray,
        high: np.ndarray,
        method: str = "auto",
        when_infeasible: str = "least_violation",
    ) -> None:
        a = np.asarray(design.model.A, dtype=np.float64)
        b = np.asarray(design.model.B, dtype=np.float64)
        root = envelope_root(np.asarray(design.P, dtype=np.float64))
        n, m = b.shape
        self.rate = float(rate)
        self.low = np.asarray(low, dtype=np.float64)
        self.high = np.asarray(high, dtype=np.float64)
        self.method = ("closed_form" if m == 1 else "socp") if method == "auto" else method
        if self.method == "closed_form" and m != 1:
            raise ValueError(f"the closed form filters one action, not {m}")
        if when_infeasible not in WHEN_INFEASIBLE:
            raise ValueError(f"when_infeasible is one of {WHEN_INFEASIBLE}, not {when_infeasible}")
        self.least_violation = when_infeasible == "least_violation"
        # y = G s gives R A s (first n) and R s (last n); R B maps u into the same space.
        self._G = np.vstack([root @ a, root])
        self._RB = root @ b
        self._n = n
        self._c2 = float(self._RB[:, 0] @ self._RB[:, 0]) if m == 1 else math.nan
        if self.method == "socp":
            # rows: high − u ≥ 0, u − low ≥ 0, then the cone (√r, R A s + R B u)
            constraints = np.vstack([np.eye(m), -np.eye(m), np.zeros((1, m)), -self._RB])
            self._b = np.concatenate([self.high, -self.low, np.zeros(1 + n)])
            settings = clarabel.DefaultSettings()
            settings.verbose = False
            settings.presolve_enable = False  # keeps every row, so the data may be updated
            for name in ("tol_gap_abs", "tol_gap_rel", "tol_feas", "tol_ktratio"):
                setattr(settings, name, CLARABEL_TOLERANCE)
            self._solver = clarabel.DefaultSolver(
                scipy.sparse.csc_matrix(2.0 * np.eye(m)),
                np.zeros(m),
                scipy.sparse.csc_matrix(constraints),
                self._b,
                [clarabel.NonnegativeConeT(2 * m), clarabel.SecondOrderConeT(n + 1)],
                settings,
            )
            self._cone_start = 2 * m

    def __call__(self, s: np.ndarray, u_agent: np.ndarray) -> Filtered:
        """The filtered action at error state ``s`` ``(n,)`` for the agent's ``u_agent``
        ``(m,)``."""
        y = self._G @ s
        center, rs = y[: self._n], y[self._n :]
        bound = self.rate + (1.0 - self.rate) * float(rs @ rs)  # γ + (1 − γ) sᵀPs
        clipped = np.minimum(np.maximum(u_agent, self.low), self.high)
        z = center + self._RB @ clipped
        if z @ z <= bound:
            return Filtered(clipped, False, False)
        if self.method == "closed_form":
            return self._interval(center, bound, clipped)
        return self._socp(center, bound, clipped)

    def batch(
        self, states: np.ndarray, u_agent: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`__call__` on rows: states ``(N, n)``, agent actions ``(N, m)``; returns
        the actions ``(N, m)`` and the ``infeasible`` and ``solver_failed`` flags
        ``(N,)``. The closed form runs on all rows at once, the SOCP row by row."""
        y = states @ self._G.T
        center, rs = y[:, : self._n], y[:, self._n :]
        bound = self.rate + (1.0 - self.rate) * np.einsum("ij,ij->i", rs, rs)
        actions = np.minimum(np.maximum(u_agent, self.low), self.high)
        infeasible = np.zeros(len(states), dtype=bool)
        failed = np.zeros(len(states), dtype=bool)
        z = center + actions @ self._RB.T
        outside = np.flatnonzero(np.einsum("ij,ij->i", z, z) > bound)
        if self.method == "closed_form":
            rb = self._RB[:, 0]
            c, b = center[outside], bound[outside]
            c1, c0 = c @ rb, np.einsum("ij,ij->i", c, c)
            disc = c1 * c1 - self._c2 * (c0 - b)
            root = np.sqrt(np.maximum(disc, 0.0))
            lo = np.maximum((-c1 - root) / self._c2, self.low[0])
            hi = np.minimum((-c1 + root) / self._c2, self.high[0])
            ok = (disc >= 0.0) & (lo <= hi)
            rows = outside[ok]
            actions[rows, 0] = np.minimum(np.maximum(actions[rows, 0], lo[ok]), hi[ok])
            infeasible[outside[~ok]] = True
            if self.least_violation:
                best = np.minimum(np.maximum(-c1[~ok] / self._c2, self.low[0]), self.high[0])
                actions[outside[~ok], 0] = best
        else:
            for i in outside:
                actions[i], infeasible[i], failed[i] = self._socp(center[i], bound[i], actions[i])
        return actions, infeasible, failed

    def _interval(self, center: np.ndarray, bound: float, clipped: np.ndarray) -> Filtered:
        rb = self._RB[:, 0]
        c1, c0, c2 = float(center @ rb), float(center @ center), self._c2
        disc = c1 * c1 - c2 * (c0 - bound)
        if disc >= 0.0:
            root = math.sqrt(disc)
            lo = max((-c1 - root) / c2, self.low[0])
            hi = min((-c1 + root) / c2, self.high[0])
            if lo <= hi:
                return Filtered(np.array([min(max(clipped[0], lo), hi)]), False, False)
        if self.least_violation:  # the minimum of c₂u² + 2c₁u + c₀ on the bounds
            return Filtered(np.array([min(max(-c1 / c2, self.low[0]), self.high[0])]), True, False)
        return Filtered(clipped, True, False)

    def _least_violation(self, center: np.ndarray) -> np.ndarray:
        """The bounded action minimising ``‖R(A s + B u)‖²`` (``center`` = ``R A s``)."""
        fit = scipy.optimize.lsq_linear(
            self._RB, -center, bounds=(self.low, self.high), method="bvls", tol=1e-12
        )
        return np.minimum(np.maximum(fit.x, self.low), self.high)

    def _socp(self, center: np.ndarray, bound: float, clipped: np.ndarray) -> Filtered:
        k = self._cone_start
        self._b[k] = math.sqrt(bound)
        self._b[k + 1 :] = center
        self._solver.update(q=-2.0 * clipped, b=self._b)
        solution = self._solver.solve()
        status = solution.status
        if status in INFEASIBLE:
            if self.least_violation:
                return Filtered(self._least_violation(center), True, False)
            return Filtered(clipped, True, False)
        if status not in SOLVED:
            return Filtered(clipped, False, True)
        u = np.minimum(np.maximum(np.asarray(solution.x), self.low), self.high)
        z = center + self._RB @ u
        if not z @ z <= bound * (1.0 + SOLUTION_TOLERANCE) + SOLUTION_TOLERANCE:
            return Filtered(clipped, False, True)
        return Filtered(u, False, False)


@dataclass
class FilterCounts:
    """Steps, steps whose action changed, the summed change, infeasible steps and
    solver failures."""

    steps: int = 0
    interventions: int = 0
    action_change_sum: float = 0.0
    infeasible: int = 0
    solver_failures: int = 0


class CBFFilterAgent(WrapperAgent):
    """The inner agent's action through :class:`BarrierFilter` (module docstring)."""

    name = "cbf_filter"

    @classmethod
    def option_schema(cls, context: AgentContext) -> dict[str, Option]:
        return {
            "inner": agent_spec_option(None, "the agent whose actions are filtered"),
            "barrier_rate": Option(
                0.1, (float,), "γ in h(s') ≥ (1 − γ) h(s), h(s) = 1 − sᵀPs", low=0, high=1
            ),
            "method": Option(
                "auto",
                (str,),
                "auto: the closed form for one action, the SOCP (Clarabel) otherwise",
                METHODS,
            ),
            "when_infeasible": Option(
                "least_violation",
                (str,),
                "where no bounded action meets the condition: least_violation, the bounded "
                "action maximising h(s'); agent_action_clipped, the inner action clipped",
                WHEN_INFEASIBLE,
            ),
        }

    @classmethod
    def checked_options(cls, context: AgentContext) -> dict[str, Any]:
        """The options, with a positive rate and the closed form only for one action."""
        options = super().checked_options(context)
        if options["barrier_rate"] <= 0:
            raise UserInputError(
                cls.source(),
                field="options.barrier_rate",
                found=options["barrier_rate"],
                expected="a rate in (0, 1]",
            )
        if options["method"] == "closed_form" and context.spec.n_action != 1:
            raise UserInputError(
                cls.source(),
                field="options.method",
                found="closed_form",
                expected=f"auto or socp for a plant of {context.spec.n_action} actions",
            )
        return options

    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)
        space = context.action_space
        self.filter = BarrierFilter(
            context.design,
            self.options["barrier_rate"],
            space.low,
            space.high,
            self.options["method"],
            self.options["when_infeasible"],
        )
        self._last: tuple[float | np.ndarray, bool | np.ndarray] = (np.zeros(0), np.zeros(0, bool))
        self._total = FilterCounts()
        self._window_start = FilterCounts()  # the totals at the last reset_diagnostics
        self._in_training = FilterCounts()  # of the acts with explore=True

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        proposed = self.inner.act(observation, explore)
        action, infeasible, failed = self.filter(observation, proposed)
        delta = action - proposed
        change = math.sqrt(float(delta @ delta))
        self._last = (change, infeasible)
        for counts in (self._total, self._in_training) if explore else (self._total,):
            counts.steps += 1
            counts.interventions += change > 0.0
            counts.action_change_sum += change
            counts.infeasible += infeasible
            counts.solver_failures += failed
        return action

    def act_batch(
        self, observations: np.ndarray, explore: bool, slots: np.ndarray | None = None
    ) -> np.ndarray:
        """The inner agent's ``act_batch`` (with the rows' ``slots``), each row filtered
        (:meth:`BarrierFilter.batch`)."""
        obs = np.asarray(observations, dtype=np.float64)
        proposed = self.inner.act_batch(obs, explore, slots)
        actions, infeasible, failed = self.filter.batch(obs, proposed)
        change = np.linalg.norm(actions - proposed, axis=1)
        self._last = (change, infeasible)
        self._count(self._total, change, infeasible, failed)
        if explore:
            self._count(self._in_training, change, infeasible, failed)
        return actions

    @staticmethod
    def _count(
        counts: FilterCounts, change: np.ndarray, infeasible: np.ndarray, failed: np.ndarray
    ) -> None:
        counts.steps += len(change)
        counts.interventions += int(np.count_nonzero(change > 0.0))
        counts.action_change_sum += float(change.sum())
        counts.infeasible += int(np.count_nonzero(infeasible))
        counts.solver_failures += int(np.count_nonzero(failed))

    def step_record(self) -> dict[str, np.ndarray]:
        """The last call's record, one entry per row (one after :meth:`act`):
        ``action_change`` (``‖u − u_a‖₂``, plant units) and ``infeasible`` (bool)."""
        change, infeasible = self._last
        return {
            "action_change": np.array(change, dtype=np.float64, ndmin=1),
            "infeasible": np.array(infeasible, dtype=bool, ndmin=1),
        }

    def episode_figures(
        self, records: Mapping[str, np.ndarray], control_period: float
    ) -> dict[str, float]:
        """Intervention rate, mean action change and infeasible steps of one evaluation
        episode (:func:`agents.assurance_metrics.cbf_metrics`)."""
        return cbf_metrics(records["action_change"], records["infeasible"])

    def training_counts(self) -> dict[str, float]:
        """Over the training acts (``explore=True``) so far: ``interventions``, the steps
        whose action the filter changed, and ``infeasible_steps``, those without a bounded
        action meeting the barrier condition."""
        counts = self._in_training
        return {
            "interventions": float(counts.interventions),
            "infeasible_steps": float(counts.infeasible),
        }

    def diagnostics(self) -> dict[str, float]:
        """Counts over all acts: ``steps``, ``interventions``, ``action_change_sum``
        (plant units), ``infeasible`` and ``solver_failures`` since the last
        :meth:`reset_diagnostics` (or construction), and the same with a ``total_``
        prefix since construction."""
        out: dict[str, float] = {}
        for name in (
            "steps",
            "interventions",
            "action_change_sum",
            "infeasible",
            "solver_failures",
        ):
            total = float(getattr(self._total, name))
            out[name] = total - float(getattr(self._window_start, name))
            out["total_" + name] = total
        return out

    def reset_diagnostics(self) -> None:
        """Start the counts of :meth:`diagnostics` since the last reset anew."""
        self._window_start = replace(self._total)
