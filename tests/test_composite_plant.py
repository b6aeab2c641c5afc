"""The composite (SSP) plant and its masters, against references that do not use them:
the single cart-pole FMU, a hand-written loop over FMPy's FMI 3.0 API, FMPy's own
container FMU, and the exact solution of the FMI 2.0 test oscillator.

* With an ideal motor (no inductance, back-EMF or loss; 1 N per V) the Gauss–Seidel
  composite is the single cart-pole, period by period; under Jacobi it is the single
  cart-pole stepped at the communication step with the force one communication step late.
* With the real motor, one hand-written loop gives both masters: Gauss–Seidel hands the
  cart-pole the motor's force after the motor's step, Jacobi the one before it; nothing
  else differs.
"""

from __future__ import annotations

import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from benchmark.errors import PlantFailure, UserInputError
from benchmark.perf.composite import container_fmu
from benchmark.plants.batched import open_plant_batch
from benchmark.plants.fmu import FMUPlant
from benchmark.plants.interface import Plant
from benchmark.plants.linear_model import finite_difference_model
from benchmark.plants.plant_file import load_plant_definition, open_plant
from benchmark.run.scenario import load_scenario, scenario_design
from tests.ssp_files import BUILD, bundled_plant, bundled_ssd, component, fmi3_slave, system
from tests.test_fmi2_plant import PERIOD as OSCILLATOR_PERIOD
from tests.test_fmi2_plant import exact_step, fmu_path  # noqa: F401 (a fixture)

IDEAL = {"motor.inductance": 0.0, "motor.back_emf_constant": 0.0, "motor.viscous_loss": 0.0}
DEFINITION = load_plant_definition("cartpole_motor")
SINGLE = load_plant_definition("cartpole")
H = DEFINITION.spec.control_period / 2  # the bundled plant's communication step


def composite(master: str = "gauss_seidel", substeps: int = 2, **parameters) -> Plant:
    options = {"master": master, "communication_step": DEFINITION.spec.control_period / substeps}
    plant = open_plant(replace(DEFINITION.spec, options=options))
    plant.set_parameters(parameters)
    return plant


@pytest.fixture
def plants():
    opened: list[Plant] = []

    def open_(plant: Plant) -> Plant:
        opened.append(plant)
        return plant

    yield open_
    for plant in opened:
        plant.close()


def random_inputs(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Voltages beyond the ±15 V range (so the clipping is exercised) and disturbances."""
    return rng.uniform(-25.0, 25.0, size=(n, 1)), rng.uniform(-2.0, 2.0, size=(n, 2))


@pytest.mark.parametrize("substeps", [1, 2])
def test_an_ideal_motor_reproduces_the_single_cartpole_every_period(plants, substeps):
    ours = plants(composite(substeps=substeps, **IDEAL))
    single = plants(open_plant(SINGLE.spec))
    rng = np.random.default_rng(16)
    worst = 0.0
    for _ in range(12):
        start = rng.uniform(DEFINITION.task.reset_low, DEFINITION.task.reset_high)
        np.testing.assert_array_equal(ours.reset(start), single.reset(start))
        for action, disturbance in zip(*random_inputs(rng, 25), strict=True):
            a = ours.step(action, disturbance).copy()
            b = single.step(action, disturbance)
            worst = max(worst, float(np.max(np.abs(a - b))))
    assert worst <= 1e-9


def test_jacobi_is_the_single_cartpole_with_the_force_one_communication_step_late(plants):
    ours = plants(composite("jacobi", **IDEAL))
    fine = plants(open_plant(replace(SINGLE.spec, control_period=H)))
    rng = np.random.default_rng(17)
    start = np.array([0.2, -0.1, 0.1, 0.3])
    ours.reset(start)
    fine.reset(start)
    previous = 0.0  # the motor's force as it initialised: 0 V in
    actions, disturbances = random_inputs(rng, 60)
    for action, disturbance in zip(actions, disturbances, strict=True):
        voltage = float(np.clip(action[0], -15.0, 15.0))
        for _ in range(2):
            expected = fine.step(np.array([previous]), disturbance)
            previous = voltage
        np.testing.assert_allclose(ours.step(action, disturbance), expected, rtol=0, atol=1e-9)


def hand_written_loop(voltages: np.ndarray, start: np.ndarray, jacobi: bool) -> np.ndarray:
    """The motor and the cart-pole stepped by hand through FMPy, at the bundled plant's
    communication step; the one master-dependent line hands the cart-pole the motor's
    force before (Jacobi) or after (Gauss–Seidel) the motor's step."""
    with tempfile.TemporaryDirectory() as tmp:
        motor, m = fmi3_slave(BUILD / "dcmotor.fmu", Path(tmp) / "motor", "motor")
        cart, c = fmi3_slave(BUILD / "cartpole.fmu", Path(tmp) / "cartpole", "cartpole")
        cart.setFloat64([c[n] for n in ("x0", "x_dot0", "theta0", "theta_dot0")], list(start))
        for slave in (motor, cart):
            slave.enterInitializationMode(startTime=0.0)
            slave.exitInitializationMode()
        states = ("x", "x_dot", "theta", "theta_dot")
        force = motor.getFloat64([m["force"]])[0]
        velocity = cart.getFloat64([c["x_dot"]])[0]
        trajectory, k = [], 0
        for voltage in voltages:
            for _ in range(2):
                motor.setFloat64([m["voltage"], m["velocity"]], [voltage, velocity])
                motor.doStep(k * H, H)
                new_force = motor.getFloat64([m["force"]])[0]
                cart.setFloat64([c["force"]], [force if jacobi else new_force])
                cart.doStep(k * H, H)
                velocity = cart.getFloat64([c["x_dot"]])[0]
                force, k = new_force, k + 1
            trajectory.append(cart.getFloat64([c[n] for n in states]))
        for slave in (motor, cart):
            slave.terminate()
            slave.freeInstance()
    return np.array(trajectory)


@pytest.mark.parametrize("master", ["gauss_seidel", "jacobi"])
def test_each_master_is_the_hand_written_loop_with_the_real_motor(plants, master):
    ours = plants(composite(master))
    voltages = np.random.default_rng(18).uniform(-15.0, 15.0, size=80)
    start = np.array([0.1, 0.2, -0.15, 0.1])
    ours.reset(start)
    trajectory = np.array([ours.step(np.array([v])).copy() for v in voltages])
    expected = hand_written_loop(voltages, start, jacobi=master == "jacobi")
    np.testing.assert_array_equal(trajectory, expected)
    other = hand_written_loop(voltages, start, jacobi=master != "jacobi")
    assert np.max(np.abs(other - expected)) > 1e-3, "the masters should differ measurably"


def test_jacobi_is_fmpys_container_fmu(plants, tmp_path):
    container, refs = fmi3_slave(container_fmu(tmp_path), tmp_path / "unzipped", "container")
    container.enterInitializationMode(startTime=0.0)
    container.exitInitializationMode()
    ours = plants(composite("jacobi"))
    ours.reset()
    outputs = [refs[name.replace(".", "_")] for name in DEFINITION.spec.state_names]
    period = DEFINITION.spec.control_period
    for k, voltage in enumerate(np.random.default_rng(19).uniform(-15.0, 15.0, size=60)):
        container.setFloat64([refs["motor_voltage"]], [voltage])
        container.doStep(k * period, period)
        expected = container.getFloat64(outputs)
        np.testing.assert_allclose(ours.step(np.array([voltage])), expected, rtol=0, atol=1e-12)
    container.terminate()
    container.freeInstance()


def test_the_ssds_parameter_values_are_applied(tmp_path, plants):
    """A pulley of half the radius doubles the ideal actuator's gain: 2 N per V."""
    ssd = bundled_ssd().replace(
        '"pulley_radius"><ssv:Real value="0.1"', '"pulley_radius"><ssv:Real value="0.05"'
    )
    definition = load_plant_definition(bundled_plant(tmp_path, ssd))
    ours = plants(open_plant(definition.spec))
    ours.set_parameters(IDEAL)
    single = plants(open_plant(SINGLE.spec))
    start = np.array([0.0, 0.1, 0.05, 0.0])
    ours.reset(start)
    single.reset(start)
    for voltage in (3.0, -2.0, 7.0, 1.5):
        np.testing.assert_allclose(
            ours.step(np.array([voltage])), single.step(np.array([2.0 * voltage])), atol=1e-9
        )


def test_parameters_are_the_fmus_and_the_ssds_and_take_effect_at_reset(plants):
    ours = plants(composite())
    assert ours.parameters() == {
        "motor.resistance": 1.0,
        "motor.inductance": 0.001,
        "motor.torque_constant": 0.02,
        "motor.back_emf_constant": 0.02,
        "motor.viscous_loss": 0.0001,
        "cartpole.mass_cart": 0.94,
        "cartpole.mass_pole": 0.23,
        "cartpole.length_pole": 0.64,
        "cartpole.friction_cart": 5.0,
    }
    start = np.zeros(4)
    ours.reset(start)
    nominal = ours.step(np.array([10.0])).copy()
    ours.set_parameters({"motor.resistance": 2.0})
    assert ours.parameters()["motor.resistance"] == 2.0
    ours.reset(start)
    weaker = ours.step(np.array([10.0]))
    # from rest, the first period's speed gain is about proportional to the force 10 V / R
    assert weaker[1] == pytest.approx(nominal[1] / 2, rel=0.05)
    with pytest.raises(UserInputError, match="found 'motor.gear_ratio'"):
        ours.set_parameters({"motor.gear_ratio": 4.0})
    with pytest.raises(UserInputError, match="parameters.motor.resistance"):
        ours.set_parameters({"motor.resistance": float("nan")})


def test_a_reset_restores_the_start_by_snapshot_or_reinitialisation(plants):
    ours = plants(composite())
    voltages = np.random.default_rng(20).uniform(-15.0, 15.0, size=(30, 1))

    def run(state=None) -> np.ndarray:
        first = ours.reset(state).copy()
        return np.array([first, *[ours.step(v).copy() for v in voltages]])

    default = run()
    np.testing.assert_array_equal(default[0], np.zeros(4))
    np.testing.assert_array_equal(run(), default)  # the snapshots of both components
    start = np.array([0.3, -0.2, 0.1, 0.4])
    moved = run(start)
    np.testing.assert_array_equal(moved[0], start)
    np.testing.assert_array_equal(run(start), moved)
    np.testing.assert_array_equal(run(), default)  # back at the FMUs' own start


def test_an_initial_state_the_components_ignore_is_a_plant_file_error(tmp_path):
    def swap(data: dict) -> None:
        data["plant"]["initial_state"][:2] = ["cartpole.x_dot0", "cartpole.x0"]

    definition = load_plant_definition(bundled_plant(tmp_path, edit=swap))
    plant = open_plant(definition.spec)
    try:
        with pytest.raises(UserInputError) as caught:
            plant.reset(np.array([0.5, 0.1, 0.0, 0.0]))
    finally:
        plant.close()
    assert caught.value.field == "plant.initial_state"
    assert "cartpole.x = 0.1 after asking 0.5 through cartpole.x_dot0" in str(caught.value)


def test_a_component_that_cannot_initialise_fails_the_reset_and_recovers(plants):
    """The failed reset keeps none of the last episode's warnings, in any component (the
    ones after the failing one are never reset); the next reset starts as before."""
    ours = plants(composite())
    start = np.array([0.1, 0.0, 0.0, 0.0])
    ours.reset(start)
    expected = ours.step(np.array([4.0])).copy()
    ours.set_parameters({"motor.resistance": 0.0})
    for part in ours._plants:  # as if the last episode had met warnings in each
        part.warnings = 3
    with pytest.raises(PlantFailure, match="FMU motor: cannot initialise"):
        ours.reset(start)
    assert ours.warnings == 0
    ours.set_parameters({"motor.resistance": 1.0})
    ours.reset(start)
    np.testing.assert_array_equal(ours.step(np.array([4.0])), expected)


def test_a_failed_step_names_the_component(tmp_path, plants):
    """An infinite force (a linear transformation of factor 1e308 on 15 N) makes the
    cart-pole's integration fail: its FMI error status is the plant failure."""
    ssd = bundled_ssd().replace(
        'endElement="cartpole" endConnector="force"/>',
        'endElement="cartpole" endConnector="force">'
        '<ssc:LinearTransformation factor="1e308"/></ssd:Connection>',
    )
    ours = plants(open_plant(load_plant_definition(bundled_plant(tmp_path, ssd)).spec))
    ours.reset(np.zeros(4))
    with pytest.raises(PlantFailure, match=r"FMU cartpole: doStep at t=0 s returned FMI status 3"):
        ours.step(np.array([15.0]))
    np.testing.assert_array_equal(ours.reset(np.zeros(4)), np.zeros(4))


def test_a_non_finite_output_is_a_plant_failure_of_its_component(monkeypatch, plants):
    """A component whose step reports success but leaves a NaN output (written here into
    the cart-pole's output buffer) fails the step, named; the next reset recovers it."""
    advance = FMUPlant.advance

    def leaves_nan(self) -> str | None:
        reason = advance(self)
        if self.spec.name == "cartpole" and self._k == 3:
            self._state[2] = np.nan
        return reason

    monkeypatch.setattr(FMUPlant, "advance", leaves_nan)
    ours = plants(composite())
    ours.reset(np.zeros(4))
    ours.step(np.array([1.0]))
    with pytest.raises(PlantFailure, match=r"FMU cartpole: non-finite output .*'theta': nan"):
        ours.step(np.array([1.0]))
    assert np.isfinite(ours.reset(np.zeros(4))).all()


def oscillator_plant(folder: Path, oscillator: Path) -> Path:
    """The motor (FMI 3.0) driving the test oscillator (FMI 2.0): force to u, v back."""
    ssd = system(
        [
            component(
                "motor",
                BUILD / "dcmotor.fmu",
                {"voltage": ("input", "V"), "velocity": ("input", "m/s"), "force": ("output", "N")},
                {"inductance": 0.0, "back_emf_constant": 0.0, "viscous_loss": 0.0},
            ),
            component(
                "spring",
                oscillator,
                {"u": ("input", "N"), "x": ("output", "m"), "v": ("output", "m/s")},
            ),
        ],
        [("motor.force", "spring.u"), ("spring.v", "motor.velocity")],
    )

    def edit(data: dict) -> None:
        data["knowledge"] = "generic"  # not the cart-pole's states
        data["plant"].update(
            control_period=OSCILLATOR_PERIOD,
            communication_step=OSCILLATOR_PERIOD / 2,
            state={"spring.x": [-50.0, 50.0], "spring.v": [-200.0, 200.0]},
            action={"motor.voltage": [-10.0, 10.0]},
            disturbance=["spring.d"],
            initial_state=["spring.x0", "spring.v0"],
            parameters={},
        )
        data["task"] = {"safety_box": {"spring.x": 1.0}, "episode_steps": 50}
        data["design"] = {
            "linear_model": "finite_difference",
            "alpha": 0.9,
            "box": {"spring.x": 1.0, "spring.v": 2.0},
        }

    return bundled_plant(folder, ssd, edit)


def test_an_fmi3_motor_drives_an_fmi2_oscillator_exactly(tmp_path, plants, fmu_path):  # noqa: F811
    ours = plants(open_plant(load_plant_definition(oscillator_plant(tmp_path, fmu_path)).spec))
    phi = exact_step(mass=1.0, stiffness=4.0, damping=0.5)
    rng = np.random.default_rng(21)
    state = np.array([0.4, -0.3])
    ours.reset(state)
    for _ in range(40):
        u, d = rng.uniform(-10.0, 10.0), rng.uniform(-1.0, 1.0)
        state = phi @ [*state, u, d]
        np.testing.assert_allclose(
            ours.step(np.array([u]), np.array([d])), state, rtol=0, atol=1e-9
        )


def test_a_batch_of_composites_steps_as_each_alone(plants):
    batch = open_plant_batch(DEFINITION.spec, 3)
    alone = plants(open_plant(DEFINITION.spec))
    try:
        starts = np.array([[0.1, 0.0, 0.0, 0.0], [0.0, 0.2, -0.1, 0.0], [-0.3, 0.0, 0.2, 0.1]])
        for plant, start in zip(batch.plants, starts, strict=True):
            plant.reset(start)
        actions = np.array([[2.0], [-5.0], [9.0]])
        for _ in range(5):
            assert batch.step(np.arange(3), actions) == {}
        for i, start in enumerate(starts):
            alone.reset(start)
            for _ in range(5):
                expected = alone.step(actions[i])
            np.testing.assert_array_equal(batch.states[i], expected)
    finally:
        batch.close()


def test_the_scenario_designs_against_an_ideal_force_actuator():
    """``cartpole_actuator``'s design model (the composite with the ideal motor) is the
    single cart-pole's one-period finite differences, while the plant file's own design
    (the composite with its motor) sees the back-EMF and viscous damping."""
    design = scenario_design(load_scenario("cartpole_actuator"))
    single = open_plant(SINGLE.spec)
    try:
        reference = finite_difference_model(single, np.zeros(4))
    finally:
        single.close()
    np.testing.assert_allclose(design.model.A, reference.A, rtol=0, atol=1e-8)
    np.testing.assert_allclose(design.model.B, reference.B, rtol=0, atol=1e-8)
    motor = composite()
    try:
        with_motor = finite_difference_model(motor, np.zeros(4))
    finally:
        motor.close()
    # x_dot's decay over one period: the extra 1 + 0.25 N s/m of back-EMF and loss
    assert with_motor.A[1, 1] < reference.A[1, 1] - 0.02
