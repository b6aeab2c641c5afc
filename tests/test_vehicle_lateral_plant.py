"""The bundled ``vehicle_lateral`` plant and its scenario ``lane_wet_road``: the LMI design
is feasible on the FMU's finite-difference model, that model is the ZOH discretisation of
Rajamani's linear lane-error model (written out here), the plant is odd under
``(s, δ, d) → (−s, −δ, −d)`` as its knowledge states, and a scenario value outside a
declared parameter range exits 2 naming the field.
"""

from __future__ import annotations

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
from tests.test_vehicle_lateral_fmu import PARAMETERS, PERIOD

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "lane_wet_road.yaml"


@pytest.fixture(scope="module")
def design() -> dict:
    """The scenario's design, as ``python -m benchmark design`` prints it (JSON)."""
    return scenario_design(load_scenario(SCENARIO)).to_json()


def rajamani_model(p: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """The continuous lane-error model with linear tyres (Rajamani 2012, §2.5; C_f, C_r
    per axle): ``ds/dt = A s + B δ``, ``s = [e_y, e_ψ, v_y, r]``."""
    m, i_z, v = p["mass"], p["yaw_inertia"], p["speed"]
    l_f, l_r = p["front_axle_distance"], p["rear_axle_distance"]
    c_f, c_r = p["front_cornering_stiffness"], p["rear_cornering_stiffness"]
    a = np.array(
        [
            [0.0, v, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.0, 0.0, -(c_f + c_r) / (m * v), -(l_f * c_f - l_r * c_r) / (m * v) - v],
            [
                0.0,
                0.0,
                -(l_f * c_f - l_r * c_r) / (i_z * v),
                -(l_f**2 * c_f + l_r**2 * c_r) / (i_z * v),
            ],
        ]
    )
    b = np.array([[0.0], [0.0], [c_f / m], [l_f * c_f / i_z]])
    return a, b


def test_the_design_is_feasible_and_stabilises_the_model(design):
    assert design["status"] == "optimal" and design["outside_box"] == {}
    a, b, f = (np.array(design[k]) for k in ("A", "B", "F"))
    closed = a + b @ f
    assert np.max(np.abs(np.linalg.eigvals(closed))) < 1.0
    p = np.array(design["P"])
    assert np.all(np.linalg.eigvalsh(closed.T @ p @ closed - design["alpha"] * p) <= 1e-8)


def test_the_finite_difference_model_is_rajamanis_discretised(design):
    """ZOH over one period: ``[[A_d, B_d], [0, I]] = exp([[A, B], [0, 0]] T)``; the
    finite differences of the RK4 FMU agree to a relative 2e-5 (the differences' step
    meets the cubic term of the Fiala tyre: 4.5e-6 of ``B``)."""
    a, b = rajamani_model(PARAMETERS)
    block = np.zeros((5, 5))
    block[:4, :4], block[:4, 4:] = a, b
    discrete = expm(block * PERIOD)
    np.testing.assert_allclose(design["A"], discrete[:4, :4], rtol=2e-5, atol=1e-9)
    np.testing.assert_allclose(design["B"], discrete[:4, 4:], rtol=2e-5, atol=1e-9)


def test_the_plant_is_odd_as_its_knowledge_states():
    """From ``−s`` with ``−δ`` and ``−d``, every step is the mirror image, bit for bit,
    also where the tyres slide (snow, full steering)."""
    definition = load_plant_definition("vehicle_lateral")
    spec = definition.spec
    bounds = gymnasium.spaces.Box(spec.state_low, spec.state_high, dtype=np.float64)
    assert plant_knowledge(spec, definition.task, bounds).odd_symmetric
    plant = open_plant(spec)
    try:
        plant.set_parameters({"friction": 0.2})
        rng = np.random.default_rng(4)
        start = rng.uniform(-0.5, 0.5, 4) * np.array([1.0, 0.1, 1.0, 0.2])
        actions = rng.uniform(-0.1, 0.1, (40, 1))
        disturbances = rng.uniform(-0.5, 0.5, (40, 2))
        runs = []
        for sign in (1.0, -1.0):
            plant.reset(sign * start)
            runs.append(
                np.array(
                    [
                        plant.step(sign * u, sign * d).copy()
                        for u, d in zip(actions, disturbances, strict=True)
                    ]
                )
            )
        assert np.array_equal(runs[0], -runs[1])
        assert np.max(np.abs(runs[0][:, 3])) > 0.1, "the run should turn hard"
    finally:
        plant.close()


@pytest.mark.parametrize(
    ("where", "value", "says"),
    [
        (
            "test",
            {"friction": 2.0},
            ("test.1 (wet_30_latency)", "parameters.friction", "[0.05, 1.2]"),
        ),
        ("train", {"speed": 60.0}, ("train: field 'variations.parameters.speed'", "[5, 50]")),
    ],
)
def test_a_value_outside_its_range_exits_2_naming_the_field(where, value, says, tmp_path, capsys):
    data = yaml.safe_load(SCENARIO.read_text())
    variations = data["test"][1]["variations"] if where == "test" else data["train"]["variations"]
    variations["parameters"].update(value)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["validate", str(path)]) == 2
    message = capsys.readouterr().err
    for text in (str(path), *says):
        assert text in message, message
    assert "Traceback" not in message
