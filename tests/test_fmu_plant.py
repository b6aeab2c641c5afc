"""The FMU plant adapter: stepping, resets, parameters, failures and error messages."""

from __future__ import annotations

import shutil
import zipfile
from dataclasses import replace

import numpy as np
import pytest

from benchmark.errors import PlantFailure, UserInputError
from benchmark.plants.plant_file import load_plant_definition, open_plant


@pytest.fixture(scope="module")
def definition():
    return load_plant_definition("cartpole")


@pytest.fixture
def plant(definition):
    p = open_plant(definition.spec)
    yield p
    p.close()


def test_reset_sets_the_initial_state(plant):
    start = np.array([0.1, -0.2, 0.3, -0.4])
    np.testing.assert_array_equal(plant.reset(start), start)
    moved = plant.step(np.array([2.0])).copy()
    assert not np.allclose(moved, start)
    np.testing.assert_array_equal(plant.reset(start), start)
    np.testing.assert_array_equal(plant.step(np.array([2.0])), moved)


def test_snapshot_reset_returns_to_the_default_start(plant):
    first = plant.reset().copy()
    for _ in range(20):
        plant.step(np.array([5.0]))
    np.testing.assert_array_equal(plant.reset(), first)


def test_parameters_take_effect_at_the_next_reset(plant):
    start = np.array([0.0, 0.0, 0.2, 0.0])
    plant.reset(start)
    nominal = plant.step(np.array([0.0])).copy()
    plant.set_parameters({"length_pole": 1.2})
    assert plant.parameters()["length_pole"] == 1.2
    plant.reset(start)
    longer = plant.step(np.array([0.0])).copy()
    assert abs(longer[3]) < abs(nominal[3])  # a longer pole falls more slowly


def test_action_is_clipped_to_the_actuator_range(plant):
    start = np.zeros(4)
    plant.reset(start)
    at_limit = plant.step(np.array([15.0])).copy()
    plant.reset(start)
    np.testing.assert_array_equal(plant.step(np.array([1000.0])), at_limit)


def test_disturbance_inputs_reach_the_fmu(plant):
    plant.reset(np.zeros(4))
    quiet = plant.step(np.zeros(1), np.zeros(2)).copy()
    plant.reset(np.zeros(4))
    pushed = plant.step(np.zeros(1), np.array([1.0, 0.0])).copy()
    assert pushed[1] > quiet[1] + 0.01


def test_solver_failure_is_a_plant_failure_and_the_plant_recovers(plant):
    plant.set_parameters({"solver_step": 0.0})
    with pytest.raises(PlantFailure):
        plant.reset(np.zeros(4))
        plant.step(np.zeros(1))
    plant.set_parameters({"solver_step": 1 / 300})
    np.testing.assert_array_equal(plant.reset(np.zeros(4)), np.zeros(4))
    assert np.isfinite(plant.step(np.array([1.0]))).all()


def test_non_finite_output_is_a_plant_failure(plant):
    plant.reset(np.array([0.0, 0.0, 0.0, 1e300]))
    with pytest.raises(PlantFailure):
        for _ in range(3):
            plant.step(np.array([0.0]))
    assert np.isfinite(plant.reset(np.zeros(4))).all()


def test_missing_fmu_names_the_field(definition, tmp_path):
    spec = replace(definition.spec, fmu_path=tmp_path / "nope.fmu")
    with pytest.raises(UserInputError) as err:
        open_plant(spec)
    assert "plant.fmu" in str(err.value) and "nope.fmu" in str(err.value)


def test_corrupt_fmu_is_rejected(definition, tmp_path):
    bad = tmp_path / "bad.fmu"
    bad.write_bytes(b"not a zip")
    with pytest.raises(UserInputError, match="zip"):
        open_plant(replace(definition.spec, fmu_path=bad))
    empty = tmp_path / "empty.fmu"
    with zipfile.ZipFile(empty, "w") as z:
        z.writestr("readme.txt", "no model description")
    with pytest.raises(UserInputError, match="modelDescription"):
        open_plant(replace(definition.spec, fmu_path=empty))


def test_unknown_variable_lists_the_names_the_fmu_has(definition):
    spec = replace(definition.spec, state_names=("x", "x_dot", "angle", "theta_dot"))
    with pytest.raises(UserInputError) as err:
        open_plant(spec)
    message = str(err.value)
    assert "angle" in message and "plant.state" in message
    for name in ("x", "x_dot", "theta", "theta_dot"):
        assert name in message


def test_unknown_parameter_is_rejected(plant):
    with pytest.raises(UserInputError, match="mass_cart"):
        plant.set_parameters({"mass_kart": 1.0})


def test_any_fmu_by_path(definition, tmp_path):
    """A user's FMU at another path, opened through the same spec, behaves the same."""
    copy = tmp_path / "MyPlant.fmu"
    shutil.copy(definition.spec.fmu_path, copy)
    theirs = open_plant(replace(definition.spec, fmu_path=copy))
    ours = open_plant(definition.spec)
    try:
        start = np.array([0.1, 0.0, 0.1, 0.0])
        theirs.reset(start)
        ours.reset(start)
        np.testing.assert_array_equal(theirs.step(np.array([1.0])), ours.step(np.array([1.0])))
    finally:
        theirs.close()
        ours.close()


def test_an_array_variable_is_refused_naming_it(definition, tmp_path):
    """FMI 3.0 array variables (``<Dimension>``) are not supported: the state ``x`` made
    a 2-vector in a copy of the cart-pole FMU is refused before any instance exists."""
    copy = tmp_path / "array.fmu"
    with zipfile.ZipFile(definition.spec.fmu_path) as src, zipfile.ZipFile(copy, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                start = text.index('<Float64 name="x" ')
                end = text.index("/>", start)
                text = text[:end] + '><Dimension start="2"/></Float64>' + text[end + 2 :]
                data = text.encode()
            dst.writestr(item, data)
    with pytest.raises(UserInputError, match="array variable") as caught:
        open_plant(replace(definition.spec, fmu_path=copy))
    assert caught.value.field == "plant.state" and "x (an array variable)" in str(caught.value)
