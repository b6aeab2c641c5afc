"""Stance-foot force QP: ground reaction forces that realise a desired CoM acceleration.

With ``k`` feet on the ground at positions ``r_i`` relative to the robot's centre of
mass (world frame, m), the variables are the world-frame ground-reaction forces on
those feet, ``f = (f_1, ..., f_k)`` (N, shape ``(3k,)``). A single rigid body of mass
``m`` and world inertia ``I_w`` accelerates by

    A f = [ sum_i f_i / m ; I_w^-1 sum_i r_i x f_i ] - [0, 0, g, 0, 0, 0].

The QP asks for the desired acceleration ``a_des = (linear m/s^2, angular rad/s^2)``:

    minimise    1/2 |A f - b|^2_W + 1/2 rho |f|^2,   b = a_des + (0, 0, g, 0, 0, 0),
    subject to  |f_x| <= mu f_z,  |f_y| <= mu f_z,  f_min <= f_z <= f_max  (every foot),

with the friction pyramid ``mu = 0.45``, ``f_min = 0.1 m g`` and ``f_max = 10 m g`` per
stance foot, ``W = diag(1, 1, 1, 10, 10, 1)`` and ``rho = 1e-4`` (the weights of the
authors' QP stance controller). In the form ``1/2 f^T H f + c^T f`` s.t. ``G f <= h``,
``H = A^T W A + rho I`` is positive definite.

Two solvers: :func:`solve_active_set`, a dense dual active-set method (Goldfarb and
Idnani, 1983) for these small problems (the default), and :func:`solve_clarabel`, the
interior-point reference.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import clarabel
import numpy as np
import scipy.sparse as sparse
from scipy.linalg import lapack

from benchmark.errors import PlantFailure

GRAVITY = 9.81
QP_SOLVERS = ("active_set", "clarabel")
ACCELERATION_WEIGHTS = np.array([1.0, 1.0, 1.0, 10.0, 10.0, 1.0])
FORCE_REGULARISATION = 1e-4


def friction_constraints(
    n_feet: int, mu: float, f_min: float, f_max: float
) -> tuple[np.ndarray, np.ndarray]:
    """``(G, h)`` of the friction pyramid and normal-force bounds of ``n_feet`` feet:
    six rows per foot, ``G`` shape ``(6 k, 3 k)``, ``h`` shape ``(6 k,)``."""
    block = np.array(
        [
            [1.0, 0.0, -mu],
            [-1.0, 0.0, -mu],
            [0.0, 1.0, -mu],
            [0.0, -1.0, -mu],
            [0.0, 0.0, -1.0],
            [0.0, 0.0, 1.0],
        ]
    )
    G = np.kron(np.eye(n_feet), block)
    h = np.tile([0.0, 0.0, 0.0, 0.0, -f_min, f_max], n_feet)
    return G, h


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
    a constraint whose multiplier reaches zero first is dropped. The projections are
    recomputed from ``H^-1`` at every step, cheap for the ``n <= 12`` variables here,
    and ``H^-1`` is formed only when the unconstrained minimum is infeasible.

    ``guess`` (e.g. the previous tick's active set) is a warm start: if the minimum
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
    H_inv = lapack.dpotrs(factor, np.eye(len(c)), lower=1)[0]
    active: list[int] = []
    multipliers: list[float] = []
    if guess:
        N = G[list(guess)]
        H_inv_N = H_inv @ N.T
        warm, info = lapack.dposv(N @ H_inv_N, N @ x - h[list(guess)])[1:]
        if info == 0 and warm.min() >= 0.0:
            x = x - H_inv_N @ warm
            active, multipliers = list(guess), warm.tolist()
            violation = G @ x - h
            violation[active] = -np.inf
            p = int(np.argmax(violation))
            if violation[p] <= 1e-9 * (1.0 + abs(h[p])):
                return x, active
    iterations = 0
    while True:
        g_p = G[p]
        H_inv_g = H_inv @ g_p
        multiplier_p = 0.0
        while True:
            iterations += 1
            if iterations > max_iter:
                raise PlantFailure(f"stance QP: active-set solver exceeded {max_iter} steps")
            if active:
                N = G[active]
                H_inv_N = H_inv @ N.T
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


def solve_clarabel(
    H: np.ndarray, c: np.ndarray, G: np.ndarray, h: np.ndarray, force_scale: float = 1.0
) -> np.ndarray:
    """The same QP by Clarabel's interior-point method, in units of ``force_scale``
    (the robot's weight keeps the scaled problem near unit size, which Clarabel needs
    for its 1e-10 tolerances); raises :class:`PlantFailure` unless Clarabel reports it
    solved."""
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-10
    solver = clarabel.DefaultSolver(
        sparse.csc_matrix(np.triu(H) * force_scale**2),
        c * force_scale,
        sparse.csc_matrix(G),
        h / force_scale,
        [clarabel.NonnegativeConeT(len(h))],
        settings,
    )
    solution = solver.solve()
    if solution.status != clarabel.SolverStatus.Solved:
        raise PlantFailure(f"stance QP: Clarabel returned {solution.status}")
    return np.array(solution.x) * force_scale


class StanceForceQP:
    """Builds and solves the force QP for the current stance feet (the active-set
    solver is warm-started from the last active set found for as many feet).

    Args:
        mass: robot mass the controller assumes, kg.
        mu: friction-pyramid coefficient.
        solver: ``"active_set"`` or ``"clarabel"``.
    """

    def __init__(self, mass: float, mu: float = 0.45, solver: str = "active_set") -> None:
        if solver not in QP_SOLVERS:
            raise ValueError(f"unknown QP solver {solver!r}; expected one of {QP_SOLVERS}")
        self.mass = mass
        weight = mass * GRAVITY
        self.solver = solver
        self.force_scale = weight
        self._active_guess: list[list[int]] = [[] for _ in range(5)]
        self._constraints = [
            friction_constraints(k, mu, 0.1 * weight, 10.0 * weight) for k in range(5)
        ]
        # A = [[I/m, ..., I/m], [I_w^-1 [r_1]x, ..., I_w^-1 [r_k]x]], one buffer per k.
        self._wrench_maps = [np.zeros((6, 3 * k)) for k in range(5)]
        for k, wrench_map in enumerate(self._wrench_maps):
            wrench_map[:3] = np.tile(np.eye(3), k) / mass
        # Entries (0,1), (0,2), (1,0), (1,2), (2,0), (2,1) of each foot's [r]x block,
        # filled with (-z, y, z, -x, -y, x).
        rows, cols = np.array([0, 0, 1, 1, 2, 2]), np.array([1, 2, 0, 2, 0, 1])
        self._skew_index = [
            (np.tile(rows, k), (cols[None, :] + 3 * np.arange(k)[:, None]).ravel())
            for k in range(5)
        ]
        self._skews = [np.zeros((3, 3 * k)) for k in range(5)]
        self._weights = ACCELERATION_WEIGHTS[:, None].copy()
        self._target = np.zeros(6)

    def problem(
        self,
        feet: Sequence[Sequence[float]],
        inertia_inv: np.ndarray,
        acceleration: Sequence[float],
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(H, c, G, h)`` for ``k`` stance feet at ``feet`` (``k`` rows ``(x, y, z)``, m,
        relative to the CoM, world frame), world inverse inertia ``(3, 3)`` and desired
        ``acceleration`` (6: linear m/s^2, angular rad/s^2, world frame)."""
        k = len(feet)
        skew = self._skews[k]
        skew[self._skew_index[k]] = [v for x, y, z in feet for v in (-z, y, z, -x, -y, x)]
        wrench_map = self._wrench_maps[k]
        np.matmul(inertia_inv, skew, out=wrench_map[3:])
        weighted = self._weights * wrench_map
        H = wrench_map.T @ weighted
        H.flat[:: 3 * k + 1] += FORCE_REGULARISATION
        target = self._target
        target[:] = acceleration
        target[2] += GRAVITY
        c = target @ weighted
        np.negative(c, out=c)
        G, h = self._constraints[k]
        return H, c, G, h

    def solve(
        self,
        feet: Sequence[Sequence[float]],
        inertia_inv: np.ndarray,
        acceleration: Sequence[float],
    ) -> np.ndarray:
        """Ground-reaction forces on the stance feet, shape ``(k, 3)``, N (world frame)."""
        k = len(feet)
        if k == 0:
            return np.zeros((0, 3))
        H, c, G, h = self.problem(feet, inertia_inv, acceleration)
        if self.solver == "clarabel":
            return solve_clarabel(H, c, G, h, self.force_scale).reshape(k, 3)
        forces, self._active_guess[k] = solve_active_set(H, c, G, h, self._active_guess[k])
        return forces.reshape(k, 3)
