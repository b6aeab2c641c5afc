"""Discrete-time linear models ``s(k+1) = A s(k) + B a(k)`` for the safety design.

The LMI of METHOD §2 needs the known linear part ``(A, B)`` of a plant. Three sources:

* :func:`cartpole_linear_model`: the authors' cart-pole model (METHOD §3), derived from
  the plant's parameters;
* :func:`a1_com_linear_model`: the A1's centre-of-mass double integrator (METHOD §5);
* :func:`finite_difference_model`: central differences of any plant's one-period
  response about a set point (what a user's own FMU gets).

:func:`linear_model_for` picks one by the name in ``DesignSpec.linear_model``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from benchmark.errors import UserInputError
from benchmark.plant import Plant

CARTPOLE_STATE_NAMES = ("x", "x_dot", "theta", "theta_dot")
CARTPOLE_ACTION_NAMES = ("force",)
CARTPOLE_PARAMETER_NAMES = ("mass_cart", "mass_pole", "length_pole", "gravity")

A1_COM_STATE_NAMES = ("x", "y", "z", "roll", "pitch", "yaw", "vx", "vy", "vz", "wx", "wy", "wz")
A1_COM_ACTION_NAMES = ("ax", "ay", "az", "droll", "dpitch", "dyaw")

LINEAR_MODEL_NAMES = ("cartpole", "a1_com", "finite_difference")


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


def cartpole_linear_model(params: Mapping[str, float], dt: float) -> LinearModel:
    """The cart-pole linearised upright, frictionless, Euler-discretised at ``dt`` seconds.

    ``params`` needs ``mass_cart`` ``m_c`` [kg], ``mass_pole`` ``m_p`` [kg],
    ``length_pole`` [m] (the full length; the equations use the half length
    ``l = length_pole / 2``) and ``gravity`` ``g`` [m/s²]; friction is left out. State
    ``(x, x_dot, theta, theta_dot)`` [m, m/s, rad, rad/s], input the force ``u`` [N].

    Derivation. With ``M = m_c + m_p``, the Barto/Florian equations without friction are
    ``temp = (u + m_p l θ̇² sinθ) / M``,
    ``θ̈ = (g sinθ − cosθ·temp) / (l (4/3 − m_p cos²θ / M))``,
    ``ẍ = temp − m_p l θ̈ cosθ / M``.
    At ``θ = θ̇ = u = 0`` the ``θ̇²`` terms and the derivative of ``cos²θ`` vanish, so with
    ``L = l (4/3 − m_p / M)``::

        ∂θ̈/∂θ = g / L                  ∂θ̈/∂u = −1 / (M L)
        ∂ẍ/∂θ = −(m_p l / M) · g / L    ∂ẍ/∂u = 1/M + (m_p l / M) / (M L)

    which fill ``Ac`` (rows ``ẋ, ẍ, θ̇, θ̈``) and ``Bc``; then ``A = I + dt·Ac``,
    ``B = dt·Bc``. Nominal parameters and ``dt = 1/30`` give METHOD §3's matrices.
    """
    missing = [name for name in CARTPOLE_PARAMETER_NAMES if name not in params]
    if missing:
        raise UserInputError(
            "cartpole linear model",
            field="parameters",
            found=sorted(params),
            expected=f"values for {CARTPOLE_PARAMETER_NAMES} (missing {missing})",
        )
    m_cart, m_pole = float(params["mass_cart"]), float(params["mass_pole"])
    half_length = float(params["length_pole"]) / 2.0
    gravity = float(params["gravity"])
    total_mass = m_cart + m_pole
    effective_length = half_length * (4.0 / 3.0 - m_pole / total_mass)
    coupling = m_pole * half_length / total_mass

    theta_acc_per_theta = gravity / effective_length
    theta_acc_per_force = -1.0 / (total_mass * effective_length)
    a_c = np.zeros((4, 4))
    a_c[0, 1] = 1.0
    a_c[1, 2] = -coupling * theta_acc_per_theta
    a_c[2, 3] = 1.0
    a_c[3, 2] = theta_acc_per_theta
    b_c = np.array(
        [[0.0], [1.0 / total_mass - coupling * theta_acc_per_force], [0.0], [theta_acc_per_force]]
    )
    return LinearModel(
        A=np.eye(4) + dt * a_c,
        B=dt * b_c,
        dt=dt,
        state_names=CARTPOLE_STATE_NAMES,
        action_names=CARTPOLE_ACTION_NAMES,
    )


def a1_com_linear_model(dt: float) -> LinearModel:
    """The A1's centre of mass as six Euler-discretised double integrators (METHOD §5).

    State (12): CoM position ``x, y, z`` [m], ``roll, pitch, yaw`` [rad], linear velocity
    ``vx, vy, vz`` [m/s], angular rates ``wx, wy, wz`` [rad/s]; input (6): the CoM
    acceleration, linear [m/s²] then angular [rad/s²]. Linearised at zero attitude
    (body and world frames coincide, Euler-angle rates equal body rates) and without
    friction or gravity (the stance forces cancel gravity):
    ``position/orientation += dt·velocity``, ``velocity += dt·acceleration``.
    The authors' LMI used ``dt = 0.1`` with a Lyapunov-only reward; the harness designs at
    the agent's control period so that ``Ā = A + B F`` is the one-step closed loop that
    the safety-embedded reward and Theorem 5.3 compare transitions against.
    """
    a = np.eye(12)
    a[:6, 6:] = dt * np.eye(6)
    b = np.zeros((12, 6))
    b[6:, :] = dt * np.eye(6)
    return LinearModel(
        A=a, B=b, dt=dt, state_names=A1_COM_STATE_NAMES, action_names=A1_COM_ACTION_NAMES
    )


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
            spec.name,
            field="action0",
            found=action0.tolist(),
            expected=f"an operating action inside [{spec.action_low}, {spec.action_high}]",
        )

    def next_state(state: np.ndarray, action: np.ndarray) -> np.ndarray:
        plant.reset(state)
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
    return LinearModel(
        A=a,
        B=b,
        dt=spec.control_period,
        state_names=spec.state_names,
        action_names=spec.action_names,
    )


def linear_model_for(
    spec_name_or_kind: str,
    plant: Plant | None,
    params: Mapping[str, float] | None,
    dt: float,
    set_point: np.ndarray | None,
) -> LinearModel:
    """The linear model named by ``DesignSpec.linear_model``.

    Args:
        spec_name_or_kind: ``"cartpole"``, ``"a1_com"`` or ``"finite_difference"``.
        plant: the plant (needed by ``"finite_difference"``, and by ``"cartpole"`` when
            ``params`` is None).
        params: plant parameters for the analytic models (default ``plant.parameters()``).
        dt: seconds per step of the analytic models; the finite-difference model always
            steps one control period of the plant.
        set_point: operating state of the finite-difference model, shape ``(n,)``.
    """
    if spec_name_or_kind == "cartpole":
        if params is None:
            if plant is None:
                raise ValueError("the cartpole model needs params or a plant to read them from")
            params = plant.parameters()
        return cartpole_linear_model(params, dt)
    if spec_name_or_kind == "a1_com":
        return a1_com_linear_model(dt)
    if spec_name_or_kind == "finite_difference":
        if plant is None or set_point is None:
            raise ValueError("the finite-difference model needs a plant and a set point")
        return finite_difference_model(plant, set_point)
    raise UserInputError(
        "design",
        field="design.linear_model",
        found=spec_name_or_kind,
        expected=f"one of {LINEAR_MODEL_NAMES}",
    )
