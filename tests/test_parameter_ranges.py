"""Plant-parameter ranges: every value a scenario gives a parameter (fixed, the bounds of
a drawn range, or the design's model parameters) is checked against the range that the
plant file declares, before any work; noise and saturation take no negative numbers;
a saturation limit given by name leaves the other actions unlimited.

The expected ranges are read from the plant files with PyYAML here, not through the
harness, so a range lost between the file and the check fails these tests.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import fmpy
import numpy as np
import pytest
import yaml

from benchmark.catalog import PLANTS_PACKAGE_DIR, SCENARIO_DIR
from benchmark.cli import main
from benchmark.env.variation_config import VariationConfig, build_variations
from benchmark.env.variations import ActuatorSaturation
from benchmark.errors import UserInputError
from benchmark.plants.a1.adapter import DEFAULT_PARAMETERS, A1Plant
from benchmark.plants.plant_file import load_plant_definition, open_plant, parse_plant_definition
from benchmark.run.scenario import load_scenario

CARTPOLE_FILE = PLANTS_PACKAGE_DIR / "cartpole" / "plant.yaml"
A1_FILE = PLANTS_PACKAGE_DIR / "a1" / "plant.yaml"


def declared_ranges(path: Path) -> dict[str, list[float]]:
    return yaml.safe_load(path.read_text())["plant"]["parameters"]


def write_scenario(tmp_path: Path, change) -> Path:
    data = yaml.safe_load((SCENARIO_DIR / "cartpole_friction.yaml").read_text())
    change(data)
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def set_test_parameters(**values):
    return lambda d: d["test"][1]["variations"].update(parameters=values)


BAD = {
    "negative_cart_mass": (
        set_test_parameters(mass_cart=-0.94),
        "test.1 (high_friction_heavy_pole)",
        "variations.parameters.mass_cart",
        "-0.94",
        "mass_cart",
    ),
    "negative_friction": (
        set_test_parameters(friction_cart=-1.0),
        "test.1",
        "variations.parameters.friction_cart",
        "-1.0",
        "friction_cart",
    ),
    "zero_pole_mass": (
        set_test_parameters(mass_pole=0.0),
        "test.1",
        "variations.parameters.mass_pole",
        "0.0",
        "mass_pole",
    ),
    "drawn_range_below": (
        set_test_parameters(mass_pole=[-0.1, 0.3]),
        "test.1",
        "variations.parameters.mass_pole",
        "[-0.1, 0.3]",
        "mass_pole",
    ),
    "drawn_range_above": (
        lambda d: d["train"]["variations"].update(parameters={"gravity": [9.0, 1000.0]}),
        "train",
        "variations.parameters.gravity",
        "[9.0, 1000.0]",
        "gravity",
    ),
    "model_parameters": (
        lambda d: d.update(design={"model_parameters": {"mass_pole": -0.23}}),
        "scenario.yaml",
        "design.model_parameters.mass_pole",
        "-0.23",
        "mass_pole",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_value_outside_the_declared_range_exits_2_naming_file_field_value_and_range(
    case, tmp_path, capsys
):
    change, where, field, value, name = BAD[case]
    path = write_scenario(tmp_path, change)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    low, high = declared_ranges(CARTPOLE_FILE)[name]
    assert f"{path}" in err and where in err
    assert f"field '{field}'" in err and f"found {value}" in err
    assert f"[{low:g}, {high:g}]" in err and str(CARTPOLE_FILE) in err
    run_dir = tmp_path / "out"
    assert main(["run", str(path), "--run-dir", str(run_dir), "--quiet"]) == 2
    assert not run_dir.exists()


def test_values_on_the_bounds_are_accepted(tmp_path):
    ranges = declared_ranges(CARTPOLE_FILE)
    path = write_scenario(
        tmp_path,
        set_test_parameters(
            mass_pole=ranges["mass_pole"][0], friction_cart=list(ranges["friction_cart"])
        ),
    )
    scenario = load_scenario(path)
    assert scenario.file.test[1].variations.parameters["mass_pole"] == ranges["mass_pole"][0]


def test_the_bundled_plants_declare_a_range_for_every_parameter_around_its_default():
    for path in (CARTPOLE_FILE, A1_FILE):
        spec = load_plant_definition(path).spec
        ranges = declared_ranges(path)
        assert set(ranges) == set(spec.parameter_names)
        assert {k: list(v) for k, v in spec.parameter_ranges.items()} == ranges
    cartpole = load_plant_definition("cartpole").spec
    plant = open_plant(cartpole)
    try:
        defaults = plant.parameters()  # the FMU's start values
    finally:
        plant.close()
    for defaults_of, path in ((defaults, CARTPOLE_FILE), (DEFAULT_PARAMETERS, A1_FILE)):
        for name, (low, high) in declared_ranges(path).items():
            assert low <= defaults_of[name] <= high, (path, name)


def single_fmu_plants() -> list[str]:
    """The bundled plants made of one FMU (``plant.fmu`` in their plant file)."""
    return sorted(
        p.parent.name
        for p in PLANTS_PACKAGE_DIR.glob("*/plant.yaml")
        if "fmu" in yaml.safe_load(p.read_text())["plant"]
    )


@pytest.mark.parametrize("name", single_fmu_plants())
def test_every_tunable_parameter_of_a_bundled_fmu_has_a_declared_range_around_its_default(name):
    """Read from the FMU's model description, not through the harness: every tunable
    parameter (the initial states aside: ``task.reset`` sets them) has a range in the plant
    file, and the range holds the FMU's start value."""
    path = PLANTS_PACKAGE_DIR / name / "plant.yaml"
    fmu = (path.parent / yaml.safe_load(path.read_text())["plant"]["fmu"]).resolve()
    description = fmpy.read_model_description(str(fmu))
    tunable = {
        v.name: float(v.start)
        for v in description.modelVariables
        if v.causality == "parameter" and v.variability == "tunable"
    }
    ranges = declared_ranges(path)
    assert set(ranges) == set(tunable)
    for parameter, (low, high) in ranges.items():
        assert low <= tunable[parameter] <= high, parameter


def test_an_a1_scenario_value_outside_the_plant_file_range_exits_2_at_load(tmp_path):
    data = yaml.safe_load((Path(__file__).parent / "data" / "tiny_a1.yaml").read_text())
    low, high = declared_ranges(A1_FILE)["payload_mass"]
    data["test"][0]["variations"]["parameters"]["payload_mass"] = high + 0.5
    path = tmp_path / "heavy_a1.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(UserInputError) as caught:
        load_scenario(path)
    assert caught.value.field == "variations.parameters.payload_mass"
    assert caught.value.source == f"{path}: test.0 (nominal)"
    assert f"[{low:g}, {high:g}]" in str(caught.value) and str(A1_FILE) in str(caught.value)


def test_the_a1_refuses_only_what_its_model_cannot_simulate():
    """The plant file's ranges are the scenario's, checked once at load; the plant itself
    takes any value its MuJoCo model can simulate, and refuses the others."""
    spec = load_plant_definition("a1").spec
    plant = A1Plant(spec)
    _, high = declared_ranges(A1_FILE)["payload_mass"]
    plant.set_parameters({"payload_mass": high + 0.5, "velocity_command": -10.0})
    assert plant.parameters()["payload_mass"] == high + 0.5
    trunk = float(plant.model.body_mass[plant.model.body("trunk").id])
    bad = {
        "friction": 0.0,
        "assumed_friction": -0.1,
        "motor_strength": 0.0,
        "payload_mass": -trunk,
        "velocity_command": float("nan"),
    }
    for name, value in bad.items():
        with pytest.raises(UserInputError, match=rf"parameters\.{name}"):
            plant.set_parameters({"friction": 0.9, name: value})
        assert plant.parameters()["friction"] == DEFAULT_PARAMETERS["friction"]  # none set
    with pytest.raises(UserInputError, match="found 'gravity'"):
        plant.set_parameters({"gravity": 9.8})
    with pytest.raises(UserInputError, match="parameter_ranges"):
        A1Plant(replace(spec, parameter_ranges={}))


def _plant_file(parameters) -> dict:
    data = yaml.safe_load(CARTPOLE_FILE.read_text())
    data["plant"]["parameters"] = parameters
    return data


def test_a_plant_file_may_list_parameter_names_without_ranges():
    names = list(declared_ranges(CARTPOLE_FILE))
    definition = parse_plant_definition(_plant_file(names), CARTPOLE_FILE)
    assert definition.spec.parameter_names == tuple(names)
    assert definition.spec.parameter_ranges == {}
    definition.spec.check_parameters({"mass_pole": -1.0}, "s.yaml", "f")  # no range: no check
    with pytest.raises(UserInputError, match=r"f\.mass_kart"):
        definition.spec.check_parameters({"mass_kart": 1.0}, "s.yaml", "f")


@pytest.mark.parametrize("bad", [[2.0, 1.0], [float("nan"), 1.0]], ids=["reversed", "nan"])
def test_a_plant_file_range_needs_low_below_high(bad, tmp_path):
    with pytest.raises(UserInputError, match="mass_cart") as caught:
        parse_plant_definition(_plant_file({"mass_cart": bad}), tmp_path / "p.yaml")
    assert caught.value.field == "plant.parameters.mass_cart"
    assert np.array_equal(caught.value.found, bad, equal_nan=True)
    assert str(tmp_path / "p.yaml") in str(caught.value)


@pytest.mark.parametrize(
    ("variations", "field"),
    [
        ({"observation_noise": {"std": -0.1}}, "observation_noise.std"),
        ({"observation_noise": {"std": {"theta": -0.01}}}, "observation_noise.std"),
        ({"actuator_noise": {"std": float("inf")}}, "actuator_noise.std"),
        ({"actuator_saturation": {"limit": -3.0}}, "actuator_saturation.limit"),
        ({"actuator_saturation": {"limit": {"force": -3.0}}}, "actuator_saturation.limit"),
        ({"parameters": {"mass_pole": [0.5, 0.3]}}, "parameters"),
        ({"parameters": {"mass_pole": float("nan")}}, "parameters"),
    ],
)
def test_negative_noise_and_saturation_and_bad_ranges_are_schema_errors(
    variations, field, tmp_path, capsys
):
    path = write_scenario(tmp_path, lambda d: d["test"][0].update(variations=variations))
    assert main(["validate", str(path)]) == 2
    assert f"field 'test.0.variations.{field}'" in capsys.readouterr().err


def test_a_saturation_limit_by_name_leaves_the_other_actions_unlimited():
    spec = load_plant_definition("a1").spec  # six actions
    config = VariationConfig.model_validate({"actuator_saturation": {"limit": {"az": 2.0}}})
    (saturation,) = build_variations(config, spec, 100)
    assert isinstance(saturation, ActuatorSaturation)
    action = np.array([17.0, -18.0, 9.0, -36.0, 35.5, 20.0])
    expected = np.array([17.0, -18.0, 2.0, -36.0, 35.5, 20.0])
    np.testing.assert_array_equal(saturation.action(action), expected)
    np.testing.assert_array_equal(saturation.action(-action), -expected)
