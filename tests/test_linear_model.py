"""Linear models for the safety design: the analytic cart-pole and A1 models, and the
finite-difference model of a plant (checked on an exactly linear plant and on the FMU)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pytest
import scipy.linalg

from benchmark.errors import UserInputError
from benchmark.plants.a1.linear_model import (
    A1_COM_ACTION_NAMES,
    A1_COM_STATE_NAMES,
    a1_com_linear_model,
)
from benchmark.plants.bundle import linear_model_for
from benchmark.plants.cartpole.linear_model import CARTPOLE_STATE_NAMES, cartpole_linear_model
from benchmark.plants.interface import PlantSpec
from benchmark.plants.linear_model import LinearModel, finite_difference_model
from benchmark.plants.plant_file import load_plant_definition, open_plant

NOMINAL = {"mass_cart": 0.94, "mass_pole": 0.23, "length_pole": 0.64, "gravity": 9.8}
T = 1.0 / 30.0


class LinearPlant:
    """A plant that is exactly ``s' = A s + B a``: its finite differences must be exact."""

    def __init__(self, a: np.ndarray, b: np.ndarray, dt: float) -> None:
        n, m = b.shape
        self.spec = PlantSpec(
            name="linear",
            kind="fmu",
            control_period=dt,
            state_names=tuple(f"s{i}" for i in range(n)),
            state_low=np.full(n, -10.0),
            state_high=np.full(n, 10.0),
            action_names=tuple(f"a{j}" for j in range(m)),
            action_low=np.full(m, -1.0),
            action_high=np.full(m, 1.0),
            knowledge="generic",
        )
        self.a, self.b = a, b
        self._state = np.zeros(n)

    def parameters(self) -> dict[str, float]:
        return {}

    def set_parameters(self, values: Mapping[str, float]) -> None:
        raise AssertionError("not used")

    def reset(self, state: np.ndarray | None = None) -> np.ndarray:
        self._state = np.array(state, dtype=np.float64)
        return self._state

    def step(self, action: np.ndarray, disturbance: np.ndarray | None = None) -> np.ndarray:
        self._state = self.a @ self._state + self.b @ np.asarray(action, dtype=np.float64)
        return self._state

    def close(self) -> None:
        pass


def test_cartpole_model_gives_the_authors_matrices():
    model = cartpole_linear_model(NOMINAL, T)
    # METHOD §3, to the printed digits.
    assert np.round(model.A[1, 2], 5) == -0.05649
    assert np.round(model.A[3, 2], 5) == 0.89803
    assert np.round(model.B[1, 0], 6) == 0.033417
    assert np.round(model.B[3, 0], 6) == -0.078321
    expected_a = np.eye(4)
    expected_a[0, 1] = expected_a[2, 3] = T
    expected_a[1, 2], expected_a[3, 2] = model.A[1, 2], model.A[3, 2]
    np.testing.assert_array_equal(model.A, expected_a)
    assert model.B[0, 0] == model.B[2, 0] == 0.0
    assert model.state_names == CARTPOLE_STATE_NAMES
    assert model.dt == T


def test_cartpole_model_needs_its_parameters():
    with pytest.raises(UserInputError, match="gravity"):
        cartpole_linear_model({k: v for k, v in NOMINAL.items() if k != "gravity"}, T)


def test_a1_model_is_six_double_integrators():
    model = a1_com_linear_model({}, 0.1)
    assert model.state_names == A1_COM_STATE_NAMES
    assert model.action_names == A1_COM_ACTION_NAMES
    rng = np.random.default_rng(0)
    s, a = rng.normal(size=12), rng.normal(size=6)
    s_next = model.A @ s + model.B @ a
    np.testing.assert_allclose(s_next[:6], s[:6] + 0.1 * s[6:], rtol=0, atol=1e-15)
    np.testing.assert_allclose(s_next[6:], s[6:] + 0.1 * a, rtol=0, atol=1e-15)
    controllability = np.hstack([model.B, model.A @ model.B])
    assert np.linalg.matrix_rank(controllability) == 12


def test_linear_model_checks_shapes():
    with pytest.raises(ValueError, match="do not match"):
        LinearModel(np.eye(2), np.zeros((3, 1)), 0.1, ("a", "b"), ("u",))


def test_finite_differences_of_a_linear_plant_are_exact():
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(3, 3)), rng.normal(size=(3, 2))
    plant = LinearPlant(a, b, dt=0.05)
    model = finite_difference_model(plant, np.array([0.5, -2.0, 3.0]), np.array([0.2, -0.1]))
    np.testing.assert_allclose(model.A, a, rtol=0, atol=1e-8)
    np.testing.assert_allclose(model.B, b, rtol=0, atol=1e-8)
    assert model.dt == 0.05
    assert model.state_names == plant.spec.state_names


def test_finite_differences_refuse_an_operating_action_at_the_actuator_limit():
    plant = LinearPlant(np.eye(2), np.ones((2, 1)), dt=0.1)
    with pytest.raises(UserInputError, match="action0"):
        finite_difference_model(plant, np.zeros(2), np.array([1.0]))


@pytest.mark.parametrize(
    ("a", "b", "message"),
    [
        (np.zeros((2, 2)), np.ones((2, 1)), "A = 0"),
        (np.eye(2), np.array([[0.0, 1.0], [0.0, 2.0]]), "no effect of a0"),
    ],
)
def test_finite_differences_refuse_a_degenerate_model(a, b, message):
    """A plant that ignores its state (A = 0, as an FMU ignoring its initial state gives)
    or an input without effect would give an "optimal" design of nothing."""
    plant = LinearPlant(a, b, dt=0.1)
    with pytest.raises(UserInputError, match=message):
        finite_difference_model(plant, np.zeros(2))


def test_linear_model_for_dispatches_on_the_name():
    plant = LinearPlant(np.eye(2), np.ones((2, 1)), dt=0.1)
    by_name = linear_model_for("cartpole", None, NOMINAL, T, None)
    np.testing.assert_array_equal(by_name.A, cartpole_linear_model(NOMINAL, T).A)
    assert linear_model_for("a1_com", None, None, 0.1, None).state_names == A1_COM_STATE_NAMES
    fd = linear_model_for("finite_difference", plant, None, 0.1, np.zeros(2))
    np.testing.assert_allclose(fd.B, np.ones((2, 1)), atol=1e-8)
    with pytest.raises(UserInputError) as error:
        linear_model_for("pendulum", plant, None, 0.1, np.zeros(2))
    assert error.value.field == "design.linear_model"
    assert "pendulum" in str(error.value)
    assert "finite_difference" in str(error.value)


def _euler_error_bounds(model: LinearModel) -> tuple[np.ndarray, np.ndarray]:
    """Elementwise bounds on ``|exact − Euler|`` discretisation of the model's ``Ac, Bc``.

    ``exp(Ac dt) − (I + Ac dt) = Σ_{k≥2} (Ac dt)^k / k!`` and the input matrix's
    ``Σ_{k≥1} dt^{k+1} Ac^k Bc / (k+1)!`` are bounded entry by entry by the same series in
    ``|Ac|, |Bc|``, i.e. by the exponential of the nonnegative block matrix: O(dt²|Ac|²).
    """
    n, m = model.B.shape
    a_c, b_c = (model.A - np.eye(n)) / model.dt, model.B / model.dt
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = np.abs(a_c), np.abs(b_c)
    series = scipy.linalg.expm(block * model.dt)
    bound_a = series[:n, :n] - np.eye(n) - np.abs(a_c) * model.dt
    bound_b = series[:n, n:] - np.abs(b_c) * model.dt
    return bound_a, bound_b


def _exact_discretisation(model: LinearModel) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation of the Euler model's continuous ``Ac, Bc``."""
    n, m = model.B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = (model.A - np.eye(n)) / model.dt
    block[:n, n:] = model.B / model.dt
    exact = scipy.linalg.expm(block * model.dt)
    return exact[:n, :n], exact[:n, n:]


@pytest.mark.parametrize(
    "change",
    [{}, {"mass_pole": NOMINAL["mass_pole"] * 1.5, "length_pole": NOMINAL["length_pole"] * 0.8}],
    ids=["nominal", "heavier-shorter-pole"],
)
def test_analytic_cartpole_matches_the_frictionless_fmu(change):
    definition = load_plant_definition("cartpole")
    plant = open_plant(definition.spec)
    try:
        plant.set_parameters({"friction_cart": 0.0, "friction_pole": 0.0, **change})
        measured = finite_difference_model(plant, definition.task.set_point)
        analytic = cartpole_linear_model(plant.parameters(), measured.dt)
    finally:
        plant.close()
    # The FMU integrates by RK4 (10 substeps): its linearisation is the exact (matrix
    # exponential) discretisation of the analytic Ac, Bc, up to RK4 and finite-difference
    # errors (measured 7e-10).
    exact_a, exact_b = _exact_discretisation(analytic)
    np.testing.assert_allclose(measured.A, exact_a, rtol=0, atol=1e-7)
    np.testing.assert_allclose(measured.B, exact_b, rtol=0, atol=1e-7)
    # Euler differs from it by at most the series bound (plus those small errors).
    bound_a, bound_b = _euler_error_bounds(analytic)
    assert np.all(np.abs(measured.A - analytic.A) <= bound_a + 1e-7)
    assert np.all(np.abs(measured.B - analytic.B) <= bound_b + 1e-7)
    # The bound is tight enough to catch a sign or a transpose error.
    flipped_a = analytic.A.copy()
    flipped_a[1, 2] *= -1
    for wrong_a, wrong_b in [
        (flipped_a, analytic.B),
        (analytic.A.T, analytic.B),
        (analytic.A, -analytic.B),
    ]:
        a_fails = np.any(np.abs(measured.A - wrong_a) > bound_a + 1e-7)
        b_fails = np.any(np.abs(measured.B - wrong_b) > bound_b + 1e-7)
        assert a_fails or b_fails
