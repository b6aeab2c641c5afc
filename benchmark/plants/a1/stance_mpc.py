"""Convex model-predictive stance controller (Di Carlo et al., IROS 2018, "Dynamic
Locomotion in the MIT Cheetah 3 Through Convex Model-Predictive Control").

Model. The robot is one rigid body of mass ``m`` and world inertia ``I_w`` (the
standing composite inertia turned by the trunk's current rotation), with the state

    x = (Theta, p, w, v)   (12,)

of roll, pitch, yaw (rad), CoM position (m, world), angular velocity (rad/s, world)
and CoM velocity (m/s, world). With small roll and pitch and the gyroscopic term
dropped (the paper's simplifications):

    dTheta/dt = R_z(yaw)^T w,   dp/dt = v,   dw/dt = I_w^-1 sum_i r_i x f_i,
    dv/dt = sum_i f_i / m + g,

with ``r_i`` foot ``i`` relative to the CoM and ``f_i`` its ground-reaction force
(N, world). Over an interval ``dt`` with the forces held, the continuous state matrix
``A_c`` is nilpotent (``A_c^2 = 0``), so the zero-order-hold discretisation is exact:
``x_{k+1} = (I + dt A_c) x_k + (dt I + dt^2/2 A_c) B_c(k) f_k`` plus gravity. The
yaw, the inertia and the feet are fixed over the horizon at their current values
(stance feet where they stand, feet that will land where the swing controller puts
them), each ``r_i`` taken from the reference CoM position of its interval.

Horizon. ``N`` intervals of ``dt`` s. Interval 0 has the stance feet of now; interval
``k >= 1`` those the gait schedules at its midpoint.

Problem. The future states are affine in the forces, ``X = X_free + B U`` (condensed:
the forces of the stance feet of every interval are the only variables, 3 per foot
and interval), and the QP is

    minimise    sum_{k=1}^{N} |x_k - x*_k|^2_Q + alpha sum_k |f_k|^2
    subject to  |f_x| <= mu f_z,  |f_y| <= mu f_z,  f_min <= f_z <= f_max
                (every stance foot of every interval),

i.e. ``1/2 U^T H U + c^T U`` with ``H = B^T Q B + alpha I``, ``c = B^T Q (X_free - X*)``.
The reference ``X*`` is given by the caller (the controller rolls its CoM PD law
forward over the horizon, the agent's residual in the first interval). ``Q`` defaults
to (20, 20, 1; 0, 0, 50; 0.5, 0.5, 0.5; 2, 2, 0.5) on (Theta; p; w; v) and ``alpha``
to 1e-5: tuned from the weights of the convex MPC of Google's A1 locomotion code
(motion_imitation, ``mpc_controller``: (5, 5, 0.2; 0, 0, 10; 0, 0, 1; 1, 1, 0),
1e-5). In one setting of early trials (10 s on friction 0.8, ``lmi``, the gait then
starting at phase 0) those let the trunk sag by 7 cm at +-1 m/s and fall at 1.5 m/s;
these kept it within 2.5 cm and walked at 1.5 m/s. ``mu`` is the friction the
controller believes in (the plant's ``assumed_friction``), ``f_min = 0.1 m g`` and
``f_max = 10 m g`` as in the stance QP.

Solvers (:mod:`benchmark.plants.a1.qp_solvers`): the dense dual active-set method
(default), warm-started from the previous solve's active set moved by the intervals
elapsed, and Clarabel (re-used per problem size with updated data), the reference.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from benchmark.plants.a1.qp_solvers import ClarabelQP, solve_active_set
from benchmark.plants.a1.stance_qp import GRAVITY, QP_SOLVERS, friction_constraints

GRAVITY_VECTOR = np.array([0.0, 0.0, -GRAVITY])


@dataclass(frozen=True)
class MPCSettings:
    """Horizon and weights of the stance MPC.

    Attributes:
        horizon: intervals ``N``.
        interval: seconds per interval ``dt`` (a multiple of the controller tick).
        state_weights: ``Q``'s diagonal over (roll, pitch, yaw, x, y, z, wx, wy, wz,
            vx, vy, vz), in the units of the squared state errors.
        force_weight: ``alpha``, per N^2.
    """

    horizon: int = 10
    interval: float = 0.02
    state_weights: tuple[float, ...] = (
        20.0,
        20.0,
        1.0,
        0.0,
        0.0,
        50.0,
        0.5,
        0.5,
        0.5,
        2.0,
        2.0,
        0.5,
    )
    force_weight: float = 1e-5


class MPCInputs(NamedTuple):
    """What one solve of the MPC starts from.

    Attributes:
        state: current ``x_0`` (12: Theta, p, w, v; world frame).
        reference: ``x*_1 .. x*_N``, ``(N, 12)``.
        rotation: trunk body-to-world rotation, ``(3, 3)``.
        feet: world foot positions per interval and leg, ``(N, 4, 3)``, m.
        contact: stance per interval and leg, ``(N, 4)`` bool.
    """

    state: np.ndarray
    reference: np.ndarray
    rotation: np.ndarray
    feet: np.ndarray
    contact: np.ndarray


MPCProblem = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""``(H, c, G, h, pairs)`` of one MPC QP (:meth:`StanceMPC.problem`)."""


def skew_matrices(r: np.ndarray) -> np.ndarray:
    """The cross-product matrices ``[r]x`` of ``r`` ``(J, 3)``, shape ``(J, 3, 3)``."""
    skew = np.zeros((len(r), 3, 3))
    skew[:, 0, 1], skew[:, 0, 2] = -r[:, 2], r[:, 1]
    skew[:, 1, 0], skew[:, 1, 2] = r[:, 2], -r[:, 0]
    skew[:, 2, 0], skew[:, 2, 1] = -r[:, 1], r[:, 0]
    return skew


def yaw_rotation(yaw: float) -> np.ndarray:
    """``R_z(yaw)``, ``(3, 3)``."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class StanceMPC:
    """The condensed convex MPC of the module docstring.

    Args:
        mass: robot mass the controller assumes, kg.
        inertia: its inertia about the CoM in the trunk frame, ``(3, 3)``, kg m^2.
        mu: friction-pyramid coefficient.
        settings: horizon and weights.
        solver: ``"active_set"`` or ``"clarabel"``.
    """

    def __init__(
        self,
        mass: float,
        inertia: np.ndarray,
        mu: float,
        settings: MPCSettings = MPCSettings(),
        solver: str = "active_set",
    ) -> None:
        if solver not in QP_SOLVERS:
            raise ValueError(f"unknown QP solver {solver!r}; expected one of {QP_SOLVERS}")
        self.mass, self.mu, self.settings, self.solver = mass, mu, settings, solver
        self.inertia_inv = np.linalg.inv(inertia)
        weight = mass * GRAVITY
        self.f_min, self.f_max = 0.1 * weight, 10.0 * weight
        n = settings.horizon
        self.group_weights = np.asarray(settings.state_weights, dtype=np.float64).reshape(4, 3)
        steps = np.arange(1, n + 1)
        self._times = steps * settings.interval
        # Intervals from each force's interval k (columns) to each predicted state k'
        # (rows, 1..N): a force acts on x_k' for k' > k.
        self.lag = steps[:, None] - np.arange(n)[None, :]
        self._constraint_cache: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._clarabel = ClarabelQP(self.constraints, weight)
        self._active: list[tuple[int, int, int]] = []

    def reset(self) -> None:
        """Forget the last active set (a new episode starts cold)."""
        self._active = []

    def constraints(self, n_variables: int) -> tuple[np.ndarray, np.ndarray]:
        """``(G, h)`` of ``n_variables / 3`` foot forces (cached per size)."""
        if n_variables not in self._constraint_cache:
            self._constraint_cache[n_variables] = friction_constraints(
                n_variables // 3, self.mu, self.f_min, self.f_max
            )
        return self._constraint_cache[n_variables]

    def free_response(self, state: np.ndarray) -> np.ndarray:
        """States ``x_1 .. x_N`` without ground forces (gravity alone), ``(N, 12)``."""
        t = self._times[:, None]
        theta, p, w, v = state[0:3], state[3:6], state[6:9], state[9:12]
        rate = yaw_rotation(state[2]).T @ w
        free = np.empty((len(t), 12))
        free[:, 0:3] = theta + t * rate
        free[:, 3:6] = p + t * v + 0.5 * t * t * GRAVITY_VECTOR
        free[:, 6:9] = w
        free[:, 9:12] = v + t * GRAVITY_VECTOR
        return free

    def problem(self, inputs: MPCInputs) -> MPCProblem:
        """``(H, c, G, h, pairs)`` of the MPC QP from ``inputs``.

        ``pairs`` ``(J, 2)`` lists the (interval, leg) of each variable block, in order.

        ``H`` and ``c`` are summed block by block rather than from ``B``: the force of
        pair ``j`` moves ``x_k`` by ``c2[k, j] T_j`` (angles), ``c2[k, j] / m`` (position),
        ``c1[k, j] M_j`` (angular velocity) and ``c1[k, j] / m`` (velocity), with
        ``M_j = I_w^-1 [r_j]x``, ``T_j = R_z^T M_j``, ``c1 = dt`` and
        ``c2 = (k - k_j - 1/2) dt^2`` for ``k > k_j`` (zero before). So
        ``H_jl = S2_jl T_j^T Q_Theta T_l + S1_jl M_j^T Q_w M_l + (S2_jl Q_p + S1_jl Q_v) / m^2``
        with ``S1 = c1^T c1``, ``S2 = c2^T c2``: small products only (a dense ``B^T Q B``
        is a matrix product large enough for a multi-threaded BLAS to stall on a busy
        machine).
        """
        state, reference, rotation, feet, contact = inputs
        dt, m = self.settings.interval, self.mass
        pairs = np.argwhere(contact)
        com = np.vstack([state[3:6], reference[:-1, 3:6]])  # CoM of each interval
        relative = feet[pairs[:, 0], pairs[:, 1]] - com[pairs[:, 0]]
        inertia_inv = rotation @ self.inertia_inv @ rotation.T
        moment = inertia_inv @ skew_matrices(relative)  # (J, 3, 3): M_j
        turned = yaw_rotation(state[2]).T @ moment  # T_j
        lag = self.lag[:, pairs[:, 0]]
        acts = lag > 0
        c1 = dt * acts  # (N, J)
        c2 = dt * dt * (lag - 0.5) * acts
        w_angle, w_position, w_rate, w_velocity = self.group_weights
        j = len(pairs)
        s1, s2 = c1.T @ c1, c2.T @ c2
        turned_row = turned.transpose(1, 0, 2).reshape(3, 3 * j)  # [T_1 ... T_J]
        moment_row = moment.transpose(1, 0, 2).reshape(3, 3 * j)
        angular = s2[:, None, :, None] * (turned_row.T @ (w_angle[:, None] * turned_row)).reshape(
            j, 3, j, 3
        )
        angular += s1[:, None, :, None] * (moment_row.T @ (w_rate[:, None] * moment_row)).reshape(
            j, 3, j, 3
        )
        diagonal = np.arange(3)
        angular[:, diagonal, :, diagonal] += (
            w_position[:, None, None] * s2 + w_velocity[:, None, None] * s1
        ) / m**2
        H = angular.reshape(3 * j, 3 * j)
        H.flat[:: 3 * j + 1] += self.settings.force_weight
        error = self.free_response(state) - reference
        c = np.einsum("jrc,jr->jc", turned, c2.T @ (w_angle * error[:, 0:3]))
        c += c2.T @ (w_position * error[:, 3:6]) / m
        c += np.einsum("jrc,jr->jc", moment, c1.T @ (w_rate * error[:, 6:9]))
        c += c1.T @ (w_velocity * error[:, 9:12]) / m
        c = c.ravel()
        G, h = self.constraints(len(c))
        return H, c, G, h, pairs

    def solve(
        self, inputs: MPCInputs, elapsed_intervals: int = 0, problem: MPCProblem | None = None
    ) -> np.ndarray:
        """Planned forces, ``(N, 4, 3)`` N (world frame; zero for swinging legs).

        ``elapsed_intervals``: intervals since the previous solve, by which its active
        set is moved to warm-start this one (active-set solver). ``problem``: the
        :meth:`problem` of ``inputs``, where the caller has it.
        """
        n = self.settings.horizon
        plan = np.zeros((n, 4, 3))
        if not inputs.contact.any():
            self._active = []
            return plan
        H, c, G, h, pairs = self.problem(inputs) if problem is None else problem
        if self.solver == "clarabel":
            forces = self._clarabel.solve(H, c)
        else:
            listed = pairs.tolist()
            index = {(k, leg): j for j, (k, leg) in enumerate(listed)}
            guess = sorted(
                6 * index[(k - elapsed_intervals, leg)] + row
                for k, leg, row in self._active
                if (k - elapsed_intervals, leg) in index
            )
            forces, active = solve_active_set(H, c, G, h, guess)
            self._active = [(*listed[i // 6], i % 6) for i in active]
        plan[pairs[:, 0], pairs[:, 1]] = forces.reshape(-1, 3)
        return plan
