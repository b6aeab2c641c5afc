"""The lane-keeping FMU (fmus/vehicle_lateral), FMI 3.0 and 2.0 builds, against the
equations of its header integrated here: by SciPy's ``solve_ivp`` (DOP853, tight
tolerances) and by an independent NumPy RK4 with the FMU's substeps, period by period over
300 periods; and against a closed form of vehicle dynamics (R. Rajamani, "Vehicle
Dynamics and Control", 2nd ed., 2012): the steady-state yaw rate of a linear-tyre car with
its understeer gradient.

Both builds are made from the sources into a temporary folder and driven through FMPy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from scipy.integrate import solve_ivp

from tests.zoo_fmu import assert_valid_build, fixtures

PERIOD = 0.05
PERIODS = 300
TOLERANCE = 1e-9
STATE_NAMES = ("lateral_offset", "heading_error", "lateral_velocity", "yaw_rate")
INPUT_NAMES = ("steering", "dist_lateral_acc", "dist_yaw_acc")
PARAMETERS = {  # the header's defaults: Rajamani's sedan on dry asphalt (Wong 2008)
    "mass": 1573.0,
    "yaw_inertia": 2873.0,
    "front_axle_distance": 1.1,
    "rear_axle_distance": 1.58,
    "front_cornering_stiffness": 160000.0,
    "rear_cornering_stiffness": 160000.0,
    "friction": 0.9,
    "speed": 20.0,
    "gravity": 9.81,
    "solver_step": 0.005,
}
START = {
    "lateral_offset0": 0.4,
    "heading_error0": -0.03,
    "lateral_velocity0": 0.1,
    "yaw_rate0": 0.02,
}
SNOW = {"friction": 0.2}


# ---- the header's equations, written out independently ------------------------------------


def axle_force(alpha: float, stiffness: float, peak: float) -> float:
    """Fiala's brush-model lateral force [N] at slip angle ``alpha`` [rad]; ``peak = mu F_z``."""
    if abs(alpha) >= math.atan(3.0 * peak / stiffness):
        return math.copysign(peak, alpha)
    z = math.tan(alpha)
    return (
        stiffness * z
        - stiffness**2 / (3.0 * peak) * z * abs(z)
        + stiffness**3 / (27.0 * peak**2) * z**3
    )


def slip_angles(p: dict[str, float], s, steering: float) -> tuple[float, float]:
    """Front and rear slip angles [rad] at state ``s = [e_y, e_psi, v_y, r]``."""
    _, _, v_y, r = s
    l_f, l_r, v_x = p["front_axle_distance"], p["rear_axle_distance"], p["speed"]
    return steering - math.atan((v_y + l_f * r) / v_x), -math.atan((v_y - l_r * r) / v_x)


def peaks(p: dict[str, float]) -> tuple[float, float]:
    """``mu F_z`` of the front and rear axle [N], static loads."""
    l_f, l_r = p["front_axle_distance"], p["rear_axle_distance"]
    weight = p["friction"] * p["mass"] * p["gravity"] / (l_f + l_r)
    return weight * l_r, weight * l_f


def derivatives(p: dict[str, float], s, inputs: dict[str, float]) -> np.ndarray:
    """``d/dt [e_y, e_psi, v_y, r]`` of the single-track model in lane error coordinates."""
    _, e_psi, v_y, r = s
    delta = inputs.get("steering", 0.0)
    alpha_f, alpha_r = slip_angles(p, s, delta)
    peak_f, peak_r = peaks(p)
    f_front = axle_force(alpha_f, p["front_cornering_stiffness"], peak_f) * math.cos(delta)
    f_rear = axle_force(alpha_r, p["rear_cornering_stiffness"], peak_r)
    l_f, l_r = p["front_axle_distance"], p["rear_axle_distance"]
    return np.array(
        [
            p["speed"] * math.sin(e_psi) + v_y * math.cos(e_psi),
            r,
            (f_front + f_rear) / p["mass"] - p["speed"] * r + inputs.get("dist_lateral_acc", 0.0),
            (l_f * f_front - l_r * f_rear) / p["yaw_inertia"] + inputs.get("dist_yaw_acc", 0.0),
        ]
    )


def rk4_period(p: dict[str, float], s: np.ndarray, inputs: dict[str, float]) -> np.ndarray:
    """One period of RK4 in ``ceil(PERIOD / solver_step - 1e-9)`` equal substeps."""
    n = max(1, math.ceil(PERIOD / p["solver_step"] - 1e-9))
    dt = PERIOD / n
    for _ in range(n):
        k1 = derivatives(p, s, inputs)
        k2 = derivatives(p, s + dt / 2 * k1, inputs)
        k3 = derivatives(p, s + dt / 2 * k2, inputs)
        k4 = derivatives(p, s + dt * k3, inputs)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s


def scipy_period(p: dict[str, float], s: np.ndarray, inputs: dict[str, float]) -> np.ndarray:
    """One period by SciPy's DOP853 at rtol 1e-12, atol 1e-13."""
    solution = solve_ivp(
        lambda _, y: derivatives(p, y, inputs),
        (0.0, PERIOD),
        s,
        method="DOP853",
        rtol=1e-12,
        atol=1e-13,
    )
    assert solution.success
    return solution.y[:, -1]


def initial_state(values: dict[str, float]) -> np.ndarray:
    return np.array([values[f"{name}0"] for name in STATE_NAMES])


# ---- both builds -----------------------------------------------------------------------------


builds, slave = fixtures("vehicle_lateral", STATE_NAMES, INPUT_NAMES, PERIOD)


def random_inputs(rng: np.random.Generator) -> dict[str, float]:
    """Steering over its range, side-wind and yaw disturbances."""
    return {
        "steering": rng.uniform(-0.1, 0.1),
        "dist_lateral_acc": rng.uniform(-0.5, 0.5),
        "dist_yaw_acc": rng.uniform(-0.1, 0.1),
    }


# ---- tests ----------------------------------------------------------------------------------


@pytest.mark.parametrize("version", ["3", "2"])
def test_validate_is_clean(builds, version):
    assert_valid_build(builds[version], version)


@pytest.mark.parametrize(
    ("reference", "values"),
    [
        (scipy_period, {"solver_step": 0.0005}),  # RK4 at 100 substeps: ~1e-13 per period
        (rk4_period, {}),  # the default 10 substeps, the same algorithm
    ],
    ids=["solve_ivp", "rk4"],
)
def test_each_period_matches_the_independent_integration_on_snow(slave, reference, values):
    """300 periods of random steering on snow, where the front axle slides at times: each
    period from the state read back, to 1e-9."""
    p = PARAMETERS | SNOW | values
    slave.start(START | SNOW | values)
    assert slave.state().tolist() == initial_state(START).tolist()
    rng = np.random.default_rng(31)
    errors, sliding = [], 0
    for _ in range(PERIODS):
        s = slave.state()
        inputs = random_inputs(rng)
        errors.append(np.max(np.abs(slave.period(inputs) - reference(p, s, inputs))))
        alpha_f, _ = slip_angles(p, s, inputs["steering"])
        sliding += abs(alpha_f) >= math.atan(3.0 * peaks(p)[0] / p["front_cornering_stiffness"])
    assert max(errors) <= TOLERANCE
    assert slave.get("time")[0] == pytest.approx(PERIODS * PERIOD, abs=1e-12)
    assert sliding > 10, "the run should reach the tyres' sliding limit"


def test_steady_yaw_rate_is_rajamanis_with_the_understeer_gradient(slave):
    """A small steering angle held (linear tyres): r -> v_x delta / (L + K_v v_x^2), with
    the understeer gradient K_v = m (l_r / C_f - l_f / C_r) / L [rad s^2/m] (Rajamani §3.2,
    axle stiffnesses)."""
    p, delta = PARAMETERS, 1e-4
    slave.start({})
    for _ in range(200):  # 10 s: the yaw mode decays at ~10 /s
        slave.period({"steering": delta})
    length = p["front_axle_distance"] + p["rear_axle_distance"]
    gradient = (
        p["mass"]
        * (
            p["rear_axle_distance"] / p["front_cornering_stiffness"]
            - p["front_axle_distance"] / p["rear_cornering_stiffness"]
        )
        / length
    )
    expected = p["speed"] * delta / (length + gradient * p["speed"] ** 2)
    assert gradient > 0, "Rajamani's sedan understeers"
    assert slave.get("yaw_rate")[0] == pytest.approx(expected, rel=1e-3)


PARAMETER_CHANGES = {
    "mass": 2000.0,
    "yaw_inertia": 3500.0,
    "front_axle_distance": 1.3,
    "rear_axle_distance": 1.4,
    "front_cornering_stiffness": 120000.0,
    "rear_cornering_stiffness": 200000.0,
    "friction": 0.3,
    "speed": 30.0,
    "gravity": 9.5,
    "solver_step": 0.05,
    "lateral_offset0": -0.2,
    "heading_error0": 0.05,
    "lateral_velocity0": -0.3,
    "yaw_rate0": -0.1,
}
INPUT_CHANGES = {"dist_lateral_acc": 0.4, "dist_yaw_acc": -0.2}
BASE_INPUTS = {"steering": 0.06}


@pytest.mark.parametrize("name", [*PARAMETER_CHANGES, *INPUT_CHANGES])
def test_each_parameter_and_input_takes_effect(slave, name):
    def one_period(values: dict[str, float], inputs: dict[str, float]) -> np.ndarray:
        slave.start(values)
        return slave.period(inputs)

    base = one_period(START, BASE_INPUTS)
    values, inputs = dict(START), dict(BASE_INPUTS)
    if name in PARAMETER_CHANGES:
        values[name] = PARAMETER_CHANGES[name]
    else:
        inputs[name] = INPUT_CHANGES[name]
    changed = one_period(values, inputs)
    p = PARAMETERS | values
    expected = rk4_period(p, initial_state(values), inputs)
    np.testing.assert_allclose(changed, expected, rtol=0, atol=TOLERANCE)
    assert np.max(np.abs(changed - base)) > 1e-6


@pytest.mark.parametrize(
    ("name", "value"),
    [("mass", 0.0), ("friction", -0.1), ("speed", 0.0), ("solver_step", math.nan)],
)
def test_an_invalid_parameter_fails_initialisation_and_reset_recovers(slave, name, value):
    with pytest.raises(FMICallException) as failure:
        slave.start({name: value})
    assert failure.value.function.endswith("ExitInitializationMode")
    slave.start(START)
    assert slave.state().tolist() == initial_state(START).tolist()


def test_a_non_finite_state_fails_the_step_and_keeps_the_state(slave):
    slave.start(START)
    slave.period({})
    before = slave.state()
    with pytest.raises(FMICallException):
        slave.period({"dist_lateral_acc": math.inf})
    assert slave.state().tolist() == before.tolist()


def test_an_fmu_state_restores_the_run(slave):
    slave.start(START)
    slave.period({"steering": 0.05})
    get, put = (
        (slave.fmu.getFMUState, slave.fmu.setFMUState)
        if slave.fmi3
        else (slave.fmu.getFMUstate, slave.fmu.setFMUstate)
    )
    saved, t = get(), slave.t
    first = slave.period({"steering": -0.08}).tolist()
    put(saved)
    slave.t = t
    assert slave.period({"steering": -0.08}).tolist() == first
