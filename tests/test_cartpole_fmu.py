"""The cart-pole FMU (fmus/cartpole) against an independent NumPy RK4 of METHOD §3.

The FMU is built into a temporary folder and driven through FMPy's FMI 3.0 co-simulation API.
Since the cart-pole is chaotic, every comparison is over one communication step from a state
read back from the FMU.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave, fmi3Error
from fmpy.validation import validate_fmu

REPO = Path(__file__).resolve().parents[1]
PERIOD = 1.0 / 30.0
TOLERANCE = 1e-9
TAKES_EFFECT = 1e-6  # a changed parameter must move the one-period state by more than this
STATE_NAMES = ("x", "x_dot", "theta", "theta_dot")
INPUT_NAMES = ("force", "dist_x_acc", "dist_theta_acc")
PARAMETERS = {  # METHOD §3
    "mass_cart": 0.94,
    "mass_pole": 0.23,
    "length_pole": 0.64,
    "friction_cart": 5.0,
    "friction_pole": 0.0011,
    "gravity": 9.8,
    "solver_step": 1.0 / 300.0,
    "x0": 0.0,
    "x_dot0": 0.0,
    "theta0": 0.0,
    "theta_dot0": 0.0,
    "integrator": 0.0,
}
START = {"x0": 0.1, "x_dot0": -0.2, "theta0": 0.15, "theta_dot0": 0.5}


# ---- independent reference ------------------------------------------------------------------


def reference_derivatives(p: dict[str, float], s: np.ndarray, inputs: dict[str, float]):
    """d/dt of s = [x, x_dot, theta, theta_dot] (METHOD §3, Barto/Florian with friction)."""
    _, x_dot, theta, theta_dot = s
    m_c, m_p, g = p["mass_cart"], p["mass_pole"], p["gravity"]
    l_half = p["length_pole"] / 2.0
    total = m_c + m_p
    sin_t, cos_t = np.sin(theta), np.cos(theta)
    u = inputs.get("force", 0.0)
    temp = (u + m_p * l_half * theta_dot**2 * sin_t - p["friction_cart"] * x_dot) / total
    pole_friction = p["friction_pole"] * theta_dot / (m_p * l_half)
    theta_acc = (g * sin_t - cos_t * temp - pole_friction) / (
        l_half * (4.0 / 3.0 - m_p * cos_t**2 / total)
    )
    x_acc = temp - m_p * l_half * theta_acc * cos_t / total
    x_acc += inputs.get("dist_x_acc", 0.0)
    theta_acc += inputs.get("dist_theta_acc", 0.0)
    return np.array([x_dot, x_acc, theta_dot, theta_acc])


def reference_step(
    p: dict[str, float], s: np.ndarray, inputs: dict[str, float], h: float = PERIOD
) -> np.ndarray:
    """State after h s of RK4 in ceil(h / solver_step - 1e-9) equal substeps, inputs held;
    with ``integrator`` 1, one explicit Euler step ``s + h f(s)`` (METHOD §8)."""
    s = np.asarray(s, dtype=float)
    if p["integrator"] == 1.0:
        return s + h * reference_derivatives(p, s, inputs)
    n = max(1, math.ceil(h / p["solver_step"] - 1e-9))
    dt = h / n
    for _ in range(n):
        k1 = reference_derivatives(p, s, inputs)
        k2 = reference_derivatives(p, s + dt / 2 * k1, inputs)
        k3 = reference_derivatives(p, s + dt / 2 * k2, inputs)
        k4 = reference_derivatives(p, s + dt * k3, inputs)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s


def initial_state(p: dict[str, float]) -> np.ndarray:
    return np.array([p["x0"], p["x_dot0"], p["theta0"], p["theta_dot0"]])


# ---- FMU fixtures and helpers ---------------------------------------------------------------


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("fmu") / "CartPole.fmu"
    build = [sys.executable, str(REPO / "fmus" / "build_fmu.py"), "cartpole", "--out", str(out)]
    subprocess.run(build, check=True, capture_output=True)
    return out


@pytest.fixture(scope="session")
def model_description(fmu_path: Path):
    return fmpy.read_model_description(str(fmu_path))


@pytest.fixture(scope="session")
def vr(model_description) -> dict[str, int]:
    return {v.name: v.valueReference for v in model_description.modelVariables}


@pytest.fixture(scope="session")
def log() -> list[str]:
    """Error messages the FMU logged since the last start()."""
    return []


@pytest.fixture(scope="session")
def slave(fmu_path, model_description, log, tmp_path_factory):
    def collect(environment, status, category, message):
        log.append(message.decode())

    fmu = FMU3Slave(
        guid=model_description.guid,
        unzipDirectory=fmpy.extract(str(fmu_path), str(tmp_path_factory.mktemp("unzipped"))),
        modelIdentifier=model_description.coSimulation.modelIdentifier,
        instanceName="test",
    )
    fmu.instantiate(logMessage=collect)
    yield fmu
    fmu.freeInstance()


def start(slave: FMU3Slave, vr: dict[str, int], log: list[str], values: dict[str, float]):
    """Reset the instance, set the given start values and initialise it (time 0)."""
    slave.reset()
    log.clear()
    if values:
        slave.setFloat64([vr[name] for name in values], list(values.values()))
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()


def read_state(slave: FMU3Slave, vr: dict[str, int]) -> np.ndarray:
    return np.array(slave.getFloat64([vr[name] for name in STATE_NAMES]))


def read_time(slave: FMU3Slave, vr: dict[str, int]) -> float:
    return slave.getFloat64([vr["time"]])[0]


def set_inputs(slave: FMU3Slave, vr: dict[str, int], inputs: dict[str, float]) -> None:
    full = {name: inputs.get(name, 0.0) for name in INPUT_NAMES}
    slave.setFloat64([vr[name] for name in full], list(full.values()))


# ---- tests ----------------------------------------------------------------------------------


def test_validate_is_clean(fmu_path):
    assert validate_fmu(str(fmu_path)) == []


def test_a_rebuild_of_the_same_sources_is_the_same_archive_byte_for_byte(fmu_path, tmp_path):
    """A run's fingerprint hashes the FMU: a rebuild of unchanged sources (make setup after
    a checkout, or a touched file) must not change its bytes. The second build's library
    is written more than the zip format's 2 s time resolution later, so an entry stamped
    with its file's time would differ."""
    time.sleep(2.1)
    again = tmp_path / "CartPole.fmu"
    build = [sys.executable, str(REPO / "fmus" / "build_fmu.py"), "cartpole", "--out", str(again)]
    subprocess.run(build, check=True, capture_output=True)
    assert again.read_bytes() == fmu_path.read_bytes()
    with zipfile.ZipFile(again) as archive:
        assert {e.date_time for e in archive.infolist()} == {(1980, 1, 1, 0, 0, 0)}


def test_reset_restores_start_values(slave, vr, log, model_description):
    start(slave, vr, log, {"mass_cart": 2.0, "theta0": 0.3, "solver_step": 0.01})
    set_inputs(slave, vr, {"force": 4.0, "dist_x_acc": 1.0})
    slave.doStep(0.0, PERIOD)
    slave.reset()
    slave.enterInitializationMode(startTime=0.0)
    declared = {v.name: float(v.start) for v in model_description.modelVariables if v.start}
    values = dict(zip(declared, slave.getFloat64([vr[n] for n in declared]), strict=True))
    assert values == declared
    assert {n: declared[n] for n in PARAMETERS} == PARAMETERS
    assert read_state(slave, vr).tolist() == [0.0, 0.0, 0.0, 0.0]
    assert read_time(slave, vr) == 0.0
    slave.exitInitializationMode()


def test_one_period_matches_reference_along_random_run(slave, vr, log):
    rng = np.random.default_rng(20240601)
    start(slave, vr, log, START)
    assert read_state(slave, vr).tolist() == initial_state(PARAMETERS | START).tolist()
    t, errors, states = 0.0, [], []
    for _ in range(300):
        s = read_state(slave, vr)
        d_x, d_theta = rng.uniform(-2.0, 2.0, size=2)
        inputs = {"force": rng.uniform(-15.0, 15.0), "dist_x_acc": d_x, "dist_theta_acc": d_theta}
        set_inputs(slave, vr, inputs)
        _, _, _, last_time = slave.doStep(t, PERIOD)
        t += PERIOD
        assert last_time == t and read_time(slave, vr) == t
        s_next = read_state(slave, vr)
        errors.append(np.max(np.abs(s_next - reference_step(PARAMETERS, s, inputs))))
        states.append(s_next)
    assert max(errors) <= TOLERANCE
    assert np.ptp(np.array(states)[:, 2]) > 1.0, "the run should leave the linear regime"


PARAMETER_CHANGES = {
    "mass_cart": 1.5,
    "mass_pole": 0.4,
    "length_pole": 1.0,
    "friction_cart": 1.0,
    "friction_pole": 0.05,
    "gravity": 3.7,
    "solver_step": PERIOD,
    "x0": -0.3,
    "x_dot0": 0.6,
    "theta0": -0.25,
    "theta_dot0": -1.0,
    "integrator": 1.0,
}
INPUT_CHANGES = {"dist_x_acc": 0.8, "dist_theta_acc": -1.5}
BASE_INPUTS = {"force": 3.0}


def one_period(slave, vr, log, values: dict[str, float], inputs: dict[str, float]) -> np.ndarray:
    start(slave, vr, log, values)
    set_inputs(slave, vr, inputs)
    slave.doStep(0.0, PERIOD)
    return read_state(slave, vr)


@pytest.mark.parametrize("name", [*PARAMETER_CHANGES, *INPUT_CHANGES])
def test_each_parameter_and_input_takes_effect(slave, vr, log, name):
    base = one_period(slave, vr, log, START, BASE_INPUTS)
    values, inputs = dict(START), dict(BASE_INPUTS)
    if name in PARAMETER_CHANGES:
        values[name] = PARAMETER_CHANGES[name]
    else:
        inputs[name] = INPUT_CHANGES[name]
    changed = one_period(slave, vr, log, values, inputs)
    p = PARAMETERS | values
    np.testing.assert_allclose(changed, reference_step(p, initial_state(p), inputs), atol=TOLERANCE)
    assert np.max(np.abs(changed - base)) > TAKES_EFFECT


@pytest.mark.parametrize(
    ("h", "solver_step"),
    [
        (0.0123, 1.0 / 300.0),  # 3.69 solver steps: 4 substeps of 0.003075 s
        (0.1, 0.04),  # 2.5 solver steps: 3 substeps (2 would differ by ~1e-4)
    ],
)
def test_non_multiple_step_ends_at_requested_time(slave, vr, log, h, solver_step):
    start(slave, vr, log, START | {"solver_step": solver_step})
    p = PARAMETERS | {"solver_step": solver_step}
    t = 0.0
    for force in (2.0, -5.0):
        s = read_state(slave, vr)
        set_inputs(slave, vr, {"force": force})
        _, _, _, last_time = slave.doStep(t, h)
        t += h
        assert last_time == t and read_time(slave, vr) == t
        expected = reference_step(p, s, {"force": force}, h)
        np.testing.assert_allclose(read_state(slave, vr), expected, atol=TOLERANCE)


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("solver_step", 0.0),
        ("solver_step", -0.01),
        ("mass_cart", -1.0),
        ("mass_pole", 0.0),
        ("length_pole", -0.64),
        ("friction_cart", -1.0),
        ("gravity", math.nan),
        ("integrator", 0.5),
        ("integrator", 2.0),
    ],
)
def test_invalid_parameter_is_an_error(slave, vr, log, name, value):
    with pytest.raises(FMICallException) as failure:
        start(slave, vr, log, {name: value})
    assert failure.value.function == "fmi3ExitInitializationMode"
    assert failure.value.status == fmi3Error
    assert any(name in message for message in log)
    start(slave, vr, log, {})  # the instance stays usable after reset


def test_euler_integrator_matches_one_hand_written_euler_step_along_a_run(slave, vr, log):
    """integrator = 1: every period is one explicit Euler step of the reference derivatives,
    disturbance inside the step (the authors' integrator), and differs from RK4."""
    rng = np.random.default_rng(7)
    p = PARAMETERS | {"integrator": 1.0}
    start(slave, vr, log, START | {"integrator": 1.0})
    t, gaps = 0.0, []
    for _ in range(100):
        s = read_state(slave, vr)
        inputs = {"force": rng.uniform(-15, 15), "dist_theta_acc": rng.uniform(-2, 2)}
        set_inputs(slave, vr, inputs)
        slave.doStep(t, PERIOD)
        t += PERIOD
        euler = s + PERIOD * reference_derivatives(p, s, inputs)
        np.testing.assert_allclose(read_state(slave, vr), euler, rtol=0, atol=1e-12)
        gaps.append(np.max(np.abs(euler - reference_step(PARAMETERS, s, inputs))))
    assert max(gaps) > 1e-4, "Euler and RK4 should differ visibly over a period"


def test_invalid_tunable_parameter_in_step_mode_fails_the_step(slave, vr, log):
    start(slave, vr, log, START)
    slave.setFloat64([vr["solver_step"]], [0.0])
    with pytest.raises(FMICallException) as failure:
        slave.doStep(0.0, PERIOD)
    assert failure.value.status == fmi3Error
    assert any("solver_step" in message for message in log)
    assert read_state(slave, vr).tolist() == initial_state(PARAMETERS | START).tolist()


def test_non_finite_state_is_an_error_and_keeps_the_state(slave, vr, log):
    start(slave, vr, log, START)
    slave.doStep(0.0, PERIOD)
    before = read_state(slave, vr)
    set_inputs(slave, vr, {"dist_theta_acc": 1e300})  # theta_dot**2 overflows
    with pytest.raises(FMICallException) as failure:
        slave.doStep(PERIOD, PERIOD)
    assert failure.value.status == fmi3Error
    # the states named in their order, the time the first substep reached, the time kept
    (message,) = [m for m in log if "non-finite" in m]
    found = re.fullmatch(
        r"non-finite state at t = (\S+): x = \S+, x_dot = \S+, theta = \S+, "
        r"theta_dot = \S+; state left at t = (\S+)",
        message,
    )
    assert found is not None, message
    substep = PERIOD / math.ceil(PERIOD / PARAMETERS["solver_step"] - 1e-9)  # 10 of 1/300 s
    assert float(found[1]) == PERIOD + substep  # the first substep overflows
    assert float(found[2]) == PERIOD
    assert read_state(slave, vr).tolist() == before.tolist()
    assert read_time(slave, vr) == PERIOD


def test_a_solver_step_past_the_substep_limit_fails_the_step_and_keeps_the_state(slave, vr, log):
    # 1/30 s in substeps of at most 1e-12 s: 3.3e10 substeps, past the limit of 1e7
    start(slave, vr, log, START | {"solver_step": 1e-12})
    with pytest.raises(FMICallException) as failure:
        slave.doStep(0.0, PERIOD)
    assert failure.value.status == fmi3Error
    assert any("needs 3.33333e+10 substeps" in m and "limit 1e+07" in m for m in log), log
    assert read_state(slave, vr).tolist() == initial_state(PARAMETERS | START).tolist()


def test_fmu_state_get_set_and_serialize_round_trip(slave, vr, log):
    start(slave, vr, log, START)
    t = 0.0
    for force in (1.0, -2.0, 3.0):
        set_inputs(slave, vr, {"force": force})
        slave.doStep(t, PERIOD)
        t += PERIOD
    saved = slave.getFMUState()
    serialized = slave.serializeFMUState(saved)

    def step_from_saved() -> tuple[list[float], float]:
        set_inputs(slave, vr, {"force": 7.0})
        slave.doStep(t, PERIOD)
        return read_state(slave, vr).tolist(), read_time(slave, vr)

    first = step_from_saved()
    slave.setFMUState(saved)
    assert read_time(slave, vr) == t
    assert step_from_saved() == first
    restored = slave.deserializeFMUState(serialized)
    slave.setFMUState(restored)
    assert step_from_saved() == first
    slave.freeFMUState(saved)
    slave.freeFMUState(restored)


def test_fmpy_simulate_fmu_matches_reference(fmu_path):
    result = fmpy.simulate_fmu(
        str(fmu_path), stop_time=1.0, output_interval=PERIOD, start_values={"theta0": 0.1}
    )
    assert len(result) == 31
    s = initial_state(PARAMETERS | {"theta0": 0.1})
    for _ in range(30):
        s = reference_step(PARAMETERS, s, {})
    final = np.array([result[name][-1] for name in STATE_NAMES])
    np.testing.assert_allclose(final, s, atol=TOLERANCE)
