"""The ``quadrotor_2d`` plant and its scenario ``drone_wind``: the LMI design is feasible
on the FMU's finite-difference model at hover, that model is the ZOH discretisation of the
planar quadrotor linearised at hover (written out here), the plant has the mirror symmetry
its plant file states but not the odd one (so its knowledge is generic), and a scenario
value outside a declared parameter range exits 2 naming the field.
"""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium
import numpy as np
import pytest
import yaml
from scipy.linalg import expm

from benchmark.cli import main
from benchmark.plants.bundle import plant_knowledge
from benchmark.plants.plant_file import load_plant_definition, open_plant
from benchmark.run.scenario import load_scenario, scenario_design
from tests.test_quadrotor_2d_fmu import PARAMETERS, PERIOD

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "drone_wind.yaml"
MIRROR = np.array([-1.0, -1.0, 1.0, 1.0, -1.0, -1.0])  # (y, v_y, z, v_z, phi, q)


@pytest.fixture(scope="module")
def design() -> dict:
    """The scenario's design, as ``python -m benchmark design`` prints it (JSON)."""
    return scenario_design(load_scenario(SCENARIO)).to_json()


def hover_model(p: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """The planar quadrotor linearised at hover (phi = 0, both thrusts m g / 2, no wind):
    ``ds/dt = A s + B u``, ``s = [y, v_y, z, v_z, phi, q]``, ``u`` the two commands."""
    m, k_d = p["mass"], p["drag_coefficient"]
    lever = p["arm_length"] / (math.sqrt(2.0) * p["pitch_inertia"])
    a = np.zeros((6, 6))
    a[0, 1] = a[2, 3] = a[4, 5] = 1.0
    a[1, 1] = -k_d / m
    a[1, 4] = 2.0 * p["hover_thrust"] / m  # = g: the tilted weight
    b = np.zeros((6, 2))
    b[3, :] = 1.0 / m
    b[5, :] = [-lever, lever]
    return a, b


def test_the_design_is_feasible_and_its_envelope_lies_in_the_safety_box(design):
    assert design["status"] == "optimal" and design["outside_box"] == {}
    a, b, f, p = (np.array(design[k]) for k in ("A", "B", "F", "P"))
    closed = a + b @ f
    assert np.max(np.abs(np.linalg.eigvals(closed))) < 1.0
    assert np.all(np.linalg.eigvalsh(closed.T @ p @ closed - design["alpha"] * p) <= 1e-8)
    extent = np.sqrt(np.diag(np.linalg.inv(p)))  # the envelope's reach along each state
    assert extent[0] <= 0.5 + 1e-6 and extent[2] <= 0.5 + 1e-6 and extent[4] <= 0.5 + 1e-6
    # |F s| <= 1 / sqrt(beta), inside the command range, on the envelope
    reach = np.sqrt(np.diag(f @ np.linalg.inv(p) @ f.T))
    assert np.all(reach <= 1.0 / math.sqrt(design["beta"]) * (1 + 1e-6))
    assert np.all(reach <= PARAMETERS["hover_thrust"])


def test_the_finite_difference_model_is_the_hover_linearisation_discretised(design):
    """ZOH over one period: ``[[A_d, B_d], [0, I]] = exp([[A, B], [0, 0]] T)``; the
    finite differences of the RK4 FMU agree to a relative 1e-6."""
    a, b = hover_model(PARAMETERS)
    block = np.zeros((8, 8))
    block[:6, :6], block[:6, 6:] = a, b
    discrete = expm(block * PERIOD)
    np.testing.assert_allclose(design["A"], discrete[:6, :6], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(design["B"], discrete[:6, 6:], rtol=1e-6, atol=1e-9)


def test_the_plant_is_mirror_symmetric_but_not_odd_so_its_knowledge_is_generic():
    """Mirrored about the vertical (y, v_y, phi, q and the wind negated, the rotors
    swapped) every step is the mirror image, bit for bit; negating state and commands
    instead, as PhyN's parity edits assume, is not (gravity does not flip)."""
    definition = load_plant_definition("quadrotor_2d")
    spec = definition.spec
    bounds = gymnasium.spaces.Box(spec.state_low, spec.state_high, dtype=np.float64)
    assert not plant_knowledge(spec, definition.task, bounds).odd_symmetric
    plant = open_plant(spec)
    try:
        rng = np.random.default_rng(8)
        start = rng.uniform(-1.0, 1.0, 6) * np.array([0.3, 0.3, 0.3, 0.3, 0.2, 0.5])
        actions = rng.uniform(-0.05, 0.05, (40, 2))
        winds = rng.uniform(-6.0, 6.0, (40, 1))

        def run(state_sign: np.ndarray, command: np.ndarray, wind_sign: float) -> np.ndarray:
            """The states of 40 steps from ``state_sign * start``, each command
            ``command @ u`` and wind ``wind_sign * w``."""
            plant.reset(state_sign * start)
            steps = zip(actions, winds, strict=True)
            return np.array([plant.step(command @ u, wind_sign * w).copy() for u, w in steps])

        plain = run(np.ones(6), np.eye(2), 1.0)
        swapped = np.array([[0.0, 1.0], [1.0, 0.0]])
        assert np.array_equal(run(MIRROR, swapped, -1.0), MIRROR * plain)
        assert not np.allclose(run(-np.ones(6), -np.eye(2), -1.0), -plain, atol=1e-3)
        assert np.max(np.abs(plain[:, 4])) > 0.1, "the run should tilt"
    finally:
        plant.close()


@pytest.mark.parametrize(
    ("where", "value", "says"),
    [
        (
            "test",
            {"payload_mass": 0.08},
            ("test.2 (payload_10g)", "parameters.payload_mass", "[0, 0.05]"),
        ),
        ("train", {"mass": 0.5}, ("train: field 'variations.parameters.mass'", "[0.01, 0.2]")),
    ],
)
def test_a_value_outside_its_range_exits_2_naming_the_field(where, value, says, tmp_path, capsys):
    data = yaml.safe_load(SCENARIO.read_text())
    variations = data["test"][2]["variations"] if where == "test" else data["train"]["variations"]
    variations.setdefault("parameters", {}).update(value)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["validate", str(path)]) == 2
    message = capsys.readouterr().err
    for text in (str(path), *says):
        assert text in message, message
    assert "Traceback" not in message


def test_the_scenario_pairs_six_seeds_of_the_four_agents_and_its_gusts_are_as_stated():
    """Six seeds (the exact paired test's smallest p, 2 / 2^n, is below 0.05 from n = 6);
    a 6 m/s gust pushes with k_d w, about an eighth of the weight, and holding station
    against it takes a tilt of atan(k_d w / (m g)) = 0.13 rad."""
    data = yaml.safe_load(SCENARIO.read_text())
    assert len(data["seeds"]) >= 6
    assert [a["agent"] for a in data["agents"]] == ["phydrl", "drl", "mbdrl", "lmi"]
    strong = {c["name"]: c["variations"]["push"]["magnitude"] for c in data["test"]}["gusts_6"]
    force = PARAMETERS["drag_coefficient"] * strong["wind_velocity"]
    weight = PARAMETERS["mass"] * PARAMETERS["gravity"]
    assert force / weight == pytest.approx(1 / 8, rel=0.05)
    assert math.atan(force / weight) == pytest.approx(0.13, abs=0.005)
