"""The planar quadrotor FMU (fmus/quadrotor_2d), FMI 3.0 and 2.0 builds, against the
equations of its header integrated here: by SciPy's ``solve_ivp`` (DOP853, tight
tolerances) and by an independent NumPy RK4 with the FMU's substeps, period by period over
300 periods; and against closed forms of the equations: hover, free fall, a payload's
sag and the drift with the wind.

Both builds are made from the sources into a temporary folder and driven through FMPy.
"""

from __future__ import annotations

import math

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from scipy.integrate import solve_ivp

from tests.zoo_fmu import Slave, assert_valid_build, fixtures

PERIOD = 0.02
PERIODS = 300
TOLERANCE = 1e-9
STATE_NAMES = ("position_y", "velocity_y", "position_z", "velocity_z", "pitch", "pitch_rate")
INPUT_NAMES = ("thrust1_offset", "thrust2_offset", "wind_velocity")
GRAVITY = 9.81
MASS = 0.027  # kg, safe-control-gym's cf2x.urdf, as the next three
ARM_LENGTH = 0.0397  # m
PITCH_INERTIA = 1.4e-5  # kg m^2
THRUST_TO_WEIGHT = 2.25
KF = 3.16e-10  # N / rpm^2, thrust per squared rotor speed
DRAG_COEFF_XY = 9.1785e-7  # kg / rad: drag per unit of the rotors' summed speed [rad/s]
PARAMETERS = {
    "mass": MASS,
    "payload_mass": 0.0,
    "arm_length": ARM_LENGTH,
    "pitch_inertia": PITCH_INERTIA,
    "hover_thrust": 0.132435,
    "max_thrust": 0.29798,
    "drag_coefficient": 5.6e-3,
    "gravity": GRAVITY,
    "solver_step": 0.001,
}
START = {
    "position_y0": 0.2,
    "velocity_y0": -0.3,
    "position_z0": -0.1,
    "velocity_z0": 0.25,
    "pitch0": 0.15,
    "pitch_rate0": -0.8,
}


# ---- the header's equations, written out independently ------------------------------------


def thrusts(p: dict[str, float], inputs: dict[str, float]) -> tuple[float, float]:
    """Each rotor pair's thrust [N]: trim plus command, kept in ``[0, max_thrust]``."""
    return tuple(
        min(max(p["hover_thrust"] + inputs.get(name, 0.0), 0.0), p["max_thrust"])
        for name in ("thrust1_offset", "thrust2_offset")
    )


def derivatives(p: dict[str, float], s, inputs: dict[str, float]) -> np.ndarray:
    """``d/dt [y, v_y, z, v_z, phi, q]`` of the planar quadrotor in a horizontal wind."""
    _, v_y, _, v_z, phi, q = s
    t_1, t_2 = thrusts(p, inputs)
    m = p["mass"] + p["payload_mass"]
    drag = p["drag_coefficient"] * (inputs.get("wind_velocity", 0.0) - v_y)
    return np.array(
        [
            v_y,
            ((t_1 + t_2) * math.sin(phi) + drag) / m,
            v_z,
            (t_1 + t_2) * math.cos(phi) / m - p["gravity"],
            q,
            p["arm_length"] * (t_2 - t_1) / (math.sqrt(2.0) * p["pitch_inertia"]),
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
    return np.array([values.get(f"{name}0", 0.0) for name in STATE_NAMES])


# ---- both builds -----------------------------------------------------------------------------


builds, slave = fixtures("quadrotor_2d", STATE_NAMES, INPUT_NAMES, PERIOD)


def random_inputs(rng: np.random.Generator) -> dict[str, float]:
    """Thrust commands past both ends of the thrust range (0 and max_thrust), gusts."""
    return {
        "thrust1_offset": rng.uniform(-0.2, 0.2),
        "thrust2_offset": rng.uniform(-0.2, 0.2),
        "wind_velocity": rng.uniform(-8.0, 8.0),
    }


# ---- tests ----------------------------------------------------------------------------------


@pytest.mark.parametrize("version", ["3", "2"])
def test_validate_is_clean(builds, version):
    assert_valid_build(builds[version], version)


def test_start_values_are_the_crazyflies_from_its_urdf(builds):
    """Hover thrust m g / 2, max thrust 2.25 m g / 2 per side; drag: drag_coeff_xy times
    the four rotors' speed [rad/s] at which each lifts m g / 4 (kf rpm^2 = m g / 4)."""
    md = fmpy.read_model_description(str(builds["3"]))
    starts = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    assert {name: starts[name] for name in PARAMETERS} == PARAMETERS
    assert [starts[f"{name}0"] for name in STATE_NAMES] == [0.0] * 6
    weight = MASS * GRAVITY
    assert starts["hover_thrust"] == pytest.approx(weight / 2, rel=1e-5)
    assert starts["max_thrust"] == pytest.approx(THRUST_TO_WEIGHT * weight / 2, rel=1e-5)
    rotor_speed = math.sqrt(weight / 4 / KF) * 2 * math.pi / 60  # rad/s
    assert starts["drag_coefficient"] == pytest.approx(4 * rotor_speed * DRAG_COEFF_XY, rel=0.01)


@pytest.mark.parametrize(
    ("reference", "values"),
    [
        (scipy_period, {"solver_step": 0.0005}),  # RK4 at 40 substeps: ~1e-10 per period
        (rk4_period, {}),  # the default 20 substeps, the same algorithm
    ],
    ids=["solve_ivp", "rk4"],
)
def test_each_period_matches_the_independent_integration(slave, reference, values):
    """300 periods of random thrust commands, some past 0 or max_thrust, and gusts of up
    to 8 m/s: each period from the state read back, to 1e-9."""
    p = PARAMETERS | values
    slave.start(START | values)
    assert slave.state().tolist() == initial_state(START).tolist()
    rng = np.random.default_rng(31)
    errors, clamped = [], 0
    for _ in range(PERIODS):
        s = slave.state()
        inputs = random_inputs(rng)
        errors.append(np.max(np.abs(slave.period(inputs) - reference(p, s, inputs))))
        clamped += any(t in (0.0, p["max_thrust"]) for t in thrusts(p, inputs))
    assert max(errors) <= TOLERANCE
    assert slave.get("time")[0] == pytest.approx(PERIODS * PERIOD, abs=1e-12)
    assert clamped > 30, "the run should reach both ends of the thrust range"


def test_fmi2_and_fmi3_builds_agree_bit_for_bit(builds, tmp_path):
    runs = []
    for version in ("3", "2"):
        instance = Slave(builds[version], tmp_path / version, STATE_NAMES, INPUT_NAMES, PERIOD)
        instance.start(START)
        rng = np.random.default_rng(5)
        runs.append([instance.period(random_inputs(rng)).tolist() for _ in range(50)])
        instance.fmu.freeInstance()
    assert runs[0] == runs[1]


def test_the_hover_thrust_holds_the_drone_still(slave):
    slave.start({})
    np.testing.assert_allclose(slave.period({}, periods=500), 0.0, rtol=0, atol=1e-12)


def test_a_payload_sinks_the_drone_at_its_share_of_gravity(slave):
    """At the nominal hover thrust a payload m_p falls at g m_p / (m + m_p)."""
    payload, t = 0.01, 10 * PERIOD
    slave.start({"payload_mass": payload})
    s = slave.period({}, periods=10)
    sink = GRAVITY * payload / (MASS + payload)
    np.testing.assert_allclose(s[2:4], [-sink * t**2 / 2, -sink * t], rtol=1e-9)


def test_a_command_below_minus_the_hover_thrust_is_free_fall(slave):
    slave.start({})
    s = slave.period({"thrust1_offset": -1.0, "thrust2_offset": -0.5}, periods=5)
    t = 5 * PERIOD
    np.testing.assert_allclose(s, [0, 0, -GRAVITY * t**2 / 2, -GRAVITY * t, 0, 0], atol=1e-12)


def test_a_command_past_max_thrust_acts_as_max_thrust(slave):
    slave.start(START)
    beyond = slave.period({"thrust1_offset": 5.0})
    slave.start(START)
    at_max = slave.period({"thrust1_offset": PARAMETERS["max_thrust"] - PARAMETERS["hover_thrust"]})
    assert beyond.tolist() == at_max.tolist()


def test_the_wind_carries_the_level_drone_at_its_speed(slave):
    """Level and at hover thrust, v_y obeys M dv_y/dt = k_d (w - v_y): it approaches w
    with the time constant M / k_d = 4.8 s."""
    wind, periods = 3.0, 250
    slave.start({})
    s = slave.period({"wind_velocity": wind}, periods=periods)
    decay = math.exp(-PARAMETERS["drag_coefficient"] / MASS * periods * PERIOD)
    assert s[1] == pytest.approx(wind * (1 - decay), rel=1e-9)
    assert s[2:].tolist() == [0.0] * 4


def test_the_rotor_on_the_minus_y_side_pitches_the_thrust_towards_plus_y(slave):
    slave.start({})
    s = slave.period({"thrust2_offset": 0.01}, periods=10)
    assert s[4] > 0 and s[5] > 0 and s[1] > 0


PARAMETER_CHANGES = {
    "mass": 0.035,
    "payload_mass": 0.01,
    "arm_length": 0.05,
    "pitch_inertia": 2.0e-5,
    "hover_thrust": 0.15,
    "max_thrust": 0.14,
    "drag_coefficient": 0.02,
    "gravity": 9.5,
    "solver_step": 0.02,
    "position_y0": -0.2,
    "velocity_y0": 0.3,
    "position_z0": 0.4,
    "velocity_z0": -0.2,
    "pitch0": -0.1,
    "pitch_rate0": 0.5,
}
INPUT_CHANGES = {"thrust2_offset": -0.03, "wind_velocity": 4.0}
BASE_INPUTS = {"thrust1_offset": 0.02}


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
    assert np.max(np.abs(changed - base)) > 1e-9


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("mass", 0.0),
        ("payload_mass", -0.01),
        ("pitch_inertia", 0.0),
        ("max_thrust", -1.0),
        ("solver_step", math.nan),
    ],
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
        slave.period({"wind_velocity": math.inf})
    assert slave.state().tolist() == before.tolist()
