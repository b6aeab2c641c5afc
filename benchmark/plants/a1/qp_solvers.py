"""Dense convex QP solvers for the A1's stance-force problems.

Both solve

    minimise  1/2 x^T H x + c^T x   subject to  G x <= h

with ``H`` positive definite (``n`` variables, ``m`` inequality rows):

* :func:`solve_active_set`: a dense dual active-set method (Goldfarb and Idnani, 1983),
  warm-started from a guessed active set; the default of the stance QP
  (:mod:`benchmark.plants.a1.stance_qp`) and of the stance MPC
  (:mod:`benchmark.plants.a1.stance_mpc`).
* :class:`ClarabelQP`: Clarabel's interior-point method, the reference. One Clarabel
  solver is kept per problem size and re-used with updated ``H`` and ``c`` (Clarabel's
  data updates; ``G`` and ``h`` of a size are fixed), which saves its set-up.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import clarabel
import numpy as np
import scipy.sparse as sparse
from scipy.linalg import lapack

from benchmark.errors import PlantFailure

SOLVE_COLUMNS = 8
"""The most constraints whose ``H^-1 g_i`` one triangular solve pair computes. OpenBLAS
spreads a solve of more right-hand sides over its threads, which on a busy machine
costs far more than it saves: measured on this 2-core machine for the MPC's problems
(72 variables), 24 columns in one solve took 2.7 ms on average, in groups of 8 57 us
(``benchmark/perf/a1.py``, :func:`~benchmark.perf.a1.measure_a1_qp`), so a warm start
from a guess of that many constraints (a robot near a fall) cost milliseconds. The groups change the
solution by rounding only (1e-14 relative on the walking problems of the 8-robot
evaluation, the same active sets)."""


def solve_active_set(
    H: np.ndarray,
    c: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    guess: Sequence[int] = (),
    max_iter: int = 100,
) -> tuple[np.ndarray, list[int]]:
    """Minimise ``1/2 x^T H x + c^T x`` s.t. ``G x <= h`` (``H`` positive definite);
    returns the minimiser and the indices of its active constraints.

    Dual active-set method (Goldfarb and Idnani): start at the unconstrained minimum
    and add the most violated constraint, moving the primal point and the multipliers
    so that the active constraints stay satisfied and their multipliers non-negative;
    a constraint whose multiplier reaches zero first is dropped. The projections
    ``H^-1 N^T`` of the active rows ``N`` are recomputed at every step from
    ``H^-1 g_i``, which is solved (from the Cholesky factor of ``H``) once for each
    constraint ``g_i`` the method meets, at most :data:`SOLVE_COLUMNS` in one solve (a
    warm start's guess meets many at once): ``H^-1`` itself is never formed, whose
    many-column solve is slow in a multi-threaded BLAS on a busy machine.

    ``guess`` (e.g. the previous solve's active set) is a warm start: if the minimum
    with those constraints held as equalities has non-negative multipliers, it is a
    valid starting point of the method (often already optimal), else the start is cold.
    Raises :class:`PlantFailure` if the problem is infeasible or the step limit is
    reached.
    """
    factor, info = lapack.dpotrf(H, lower=1)
    if info != 0:
        raise PlantFailure("stance QP: Hessian is not positive definite")
    x = lapack.dpotrs(factor, -c, lower=1)[0]
    violation = G @ x - h
    p = int(np.argmax(violation))
    if violation[p] <= 1e-9 * (1.0 + abs(h[p])):
        return x, []
    # H^-1 g_i of the constraints met so far, rows of ``projected`` (one triangular
    # solve pair per constraint: no inverse of H, no many-column solves).
    projected: dict[int, np.ndarray] = {}

    def project(rows: list[int]) -> np.ndarray:
        missing = [i for i in rows if i not in projected]
        for start in range(0, len(missing), SOLVE_COLUMNS):
            part = missing[start : start + SOLVE_COLUMNS]
            solved = lapack.dpotrs(factor, G[part].T, lower=1)[0]
            for i, column in zip(part, solved.T.reshape(len(part), -1), strict=True):
                projected[i] = column
        return np.array([projected[i] for i in rows])

    active: list[int] = []
    multipliers: list[float] = []
    if guess:
        guess = list(guess)
        N = G[guess]
        H_inv_N = project(guess).T
        warm, info = lapack.dposv(N @ H_inv_N, N @ x - h[guess])[1:]
        if info == 0 and warm.min() >= 0.0:
            x = x - H_inv_N @ warm
            active, multipliers = guess, warm.tolist()
            violation = G @ x - h
            violation[active] = -np.inf
            p = int(np.argmax(violation))
            if violation[p] <= 1e-9 * (1.0 + abs(h[p])):
                return x, active
    iterations = 0
    while True:
        g_p = G[p]
        H_inv_g = project([p])[0]
        multiplier_p = 0.0
        while True:
            iterations += 1
            if iterations > max_iter:
                raise PlantFailure(f"stance QP: active-set solver exceeded {max_iter} steps")
            if active:
                N = G[active]
                H_inv_N = project(active).T
                dual_step, info = lapack.dposv(N @ H_inv_N, N @ H_inv_g)[1:]
                if info != 0:
                    raise PlantFailure("stance QP: active constraints are degenerate")
                dual_step = dual_step.tolist()
                primal_step = H_inv_g - H_inv_N @ dual_step
            else:
                dual_step = []
                primal_step = H_inv_g
            blocking, t_dual = -1, math.inf
            for j, r_j in enumerate(dual_step):
                if r_j > 0.0 and multipliers[j] / r_j < t_dual:
                    blocking, t_dual = j, multipliers[j] / r_j
            curvature = float(g_p @ primal_step)
            if curvature <= 1e-12 * float(g_p @ H_inv_g):
                if blocking < 0:
                    raise PlantFailure("stance QP: constraints are infeasible")
                t = t_dual
            else:
                t = min(t_dual, float(g_p @ x - h[p]) / curvature)
                x = x - t * primal_step
            multipliers = [lam - t * r for lam, r in zip(multipliers, dual_step, strict=True)]
            multiplier_p += t
            if t < t_dual:
                active.append(p)
                multipliers.append(multiplier_p)
                break
            del active[blocking]
            del multipliers[blocking]
        violation = G @ x - h
        violation[active] = -np.inf
        p = int(np.argmax(violation))
        if violation[p] <= 1e-9 * (1.0 + abs(h[p])):
            return x, active


def clarabel_settings() -> clarabel.DefaultSettings:
    """Quiet Clarabel settings with 1e-10 tolerances that allow data updates (no
    presolve, structural zeros kept)."""
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-10
    settings.presolve_enable = False
    settings.input_sparse_dropzeros = False
    return settings


def solve_clarabel(
    H: np.ndarray, c: np.ndarray, G: np.ndarray, h: np.ndarray, force_scale: float = 1.0
) -> np.ndarray:
    """The QP by a fresh Clarabel solver, in units of ``force_scale`` (the robot's
    weight keeps the scaled problem near unit size, which Clarabel needs for its 1e-10
    tolerances); raises :class:`PlantFailure` unless Clarabel reports it solved."""
    solver = clarabel.DefaultSolver(
        sparse.csc_matrix(np.triu(H) * force_scale**2),
        c * force_scale,
        sparse.csc_matrix(G),
        h / force_scale,
        [clarabel.NonnegativeConeT(len(h))],
        clarabel_settings(),
    )
    return _clarabel_solution(solver) * force_scale


def _clarabel_solution(solver: clarabel.DefaultSolver) -> np.ndarray:
    solution = solver.solve()
    if solution.status != clarabel.SolverStatus.Solved:
        raise PlantFailure(f"stance QP: Clarabel returned {solution.status}")
    return np.array(solution.x)


class ClarabelQP:
    """Clarabel solvers re-used across solves: one per number of variables ``n``, whose
    constraints ``constraints(n) -> (G, h)`` are fixed, built on first use with a dense
    upper-triangular ``H`` pattern and afterwards given the new ``H`` and ``c`` only.

    Args:
        constraints: ``G`` ``(m, n)`` and ``h`` ``(m,)`` for ``n`` variables.
        force_scale: unit of the variables inside Clarabel (see :func:`solve_clarabel`).
    """

    def __init__(
        self,
        constraints: Callable[[int], tuple[np.ndarray, np.ndarray]],
        force_scale: float = 1.0,
    ) -> None:
        self.constraints = constraints
        self.force_scale = force_scale
        self._solvers: dict[int, tuple[clarabel.DefaultSolver, np.ndarray, np.ndarray]] = {}

    def solve(self, H: np.ndarray, c: np.ndarray) -> np.ndarray:
        """The minimiser ``(n,)``; raises :class:`PlantFailure` unless Clarabel reports
        the problem solved."""
        n = len(c)
        scale = self.force_scale
        if n not in self._solvers:
            rows, cols = np.triu_indices(n)
            order = np.lexsort((rows, cols))  # column-major: CSC order of the triangle
            rows, cols = rows[order], cols[order]
            pointers = np.concatenate([[0], np.cumsum(np.arange(1, n + 1))])
            G, h = self.constraints(n)
            solver = clarabel.DefaultSolver(
                sparse.csc_matrix((H[rows, cols] * scale**2, rows, pointers), shape=(n, n)),
                c * scale,
                sparse.csc_matrix(G),
                h / scale,
                [clarabel.NonnegativeConeT(len(h))],
                clarabel_settings(),
            )
            self._solvers[n] = (solver, rows, cols)
        else:
            solver, rows, cols = self._solvers[n]
            solver.update(P=H[rows, cols] * scale**2, q=c * scale)
        return _clarabel_solution(solver) * scale
