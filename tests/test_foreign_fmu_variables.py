"""What a user's FMU declares about the variables a plant file names is held against the
plant file before any work: one variable in two roles, two names of one variable (FMI 2.0
aliases), a parameter ``start`` that the binary does not use or that is not a number, a
range beyond the FMU's ``min``/``max``, a unit other than the one a bundled plant's
knowledge or linear model assumes. Each is exit 2 from ``benchmark validate``, naming the
plant file, the field and both sides, with nothing written.

The FMUs are the bundled cart-pole's (FMI 3.0 and 2.0 builds, ``fmus/build/``) with
their ``modelDescription.xml`` edited (the same binary).
"""

from __future__ import annotations

import math
import zipfile
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml

from benchmark.cli import main
from benchmark.errors import UserInputError
from benchmark.plants.plant_file import load_plant_definition, open_plant
from tests.ssp_files import BUILD, REPO
from tests.test_bad_fmus import contents

CARTPOLE_FILE = REPO / "benchmark" / "plants" / "cartpole" / "plant.yaml"
FMUS = {"3.0": "cartpole.fmu", "2.0": "cartpole_fmi2.fmu"}
Edit = Callable[[dict], None]


def edited_fmu(folder: Path, version: str, *edits: tuple[str, str]) -> Path:
    """The bundled cart-pole FMU of FMI ``version`` with each ``(old, new)`` of ``edits``
    replaced in its ``modelDescription.xml`` (``old`` found exactly once)."""
    path = folder / f"edited_{version}.fmu"
    with zipfile.ZipFile(BUILD / FMUS[version]) as src, zipfile.ZipFile(path, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                for old, new in edits:
                    assert text.count(old) == 1, old
                    text = text.replace(old, new)
                data = text.encode()
            dst.writestr(item, data)
    return path


def cartpole_plant(folder: Path, fmu: Path, edit: Edit | None = None) -> Path:
    """The bundled cart-pole's plant file over ``fmu``, changed by ``edit`` (of its data)."""
    data = yaml.safe_load(CARTPOLE_FILE.read_text())
    data["plant"]["fmu"] = str(fmu)
    if edit is not None:
        edit(data)
    path = folder / "plant.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def refusal(plant_file: Path, capsys) -> str:
    """The message of ``benchmark validate plant_file``, which must exit 2 without a
    traceback, print nothing on stdout and write nothing beside the plant file."""
    before = contents(plant_file.parent)
    code = main(["validate", str(plant_file)])
    out = capsys.readouterr()
    assert code == 2, out.out + out.err
    assert out.out == "" and "Traceback" not in out.err
    assert contents(plant_file.parent) == before
    assert f"{plant_file}: " in out.err
    return out.err


def accepted(plant_file: Path, capsys) -> None:
    """``benchmark validate plant_file`` passes."""
    code = main(["validate", str(plant_file)])
    out = capsys.readouterr()
    assert code == 0 and ": ok (plant file of" in out.out, out.err


@pytest.fixture(autouse=True)
def _results(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("PHYDRL_BENCH_RESULTS", str(tmp_path / "results"))


# ---- one variable in two roles, or two names of one variable ----------------------------------


def _set(section: str, key: str, value: object) -> Edit:
    return lambda data: data[section].__setitem__(key, value)


ROLES = {
    "the action as a disturbance": (
        _set("plant", "disturbance", ["dist_x_acc", "force"]),
        "field 'plant.disturbance'",
        "force (also in plant.action)",
    ),
    "a disturbance named twice": (
        _set("plant", "disturbance", ["dist_x_acc", "dist_x_acc"]),
        "field 'plant.disturbance'",
        "dist_x_acc (twice)",
    ),
    "an initial-state parameter that is also tunable": (
        _set("plant", "initial_state", ["x0", "x_dot0", "theta0", "mass_cart"]),
        "field 'plant.parameters'",
        "mass_cart (also in plant.initial_state)",
    ),
}


@pytest.mark.parametrize("case", list(ROLES))
def test_a_variable_in_two_roles_is_refused_at_its_second_field(case, tmp_path, capsys):
    edit, field, found = ROLES[case]
    message = refusal(cartpole_plant(tmp_path, BUILD / "cartpole.fmu", edit), capsys)
    assert field in message and found in message, message


@pytest.mark.parametrize("version", FMUS)
def test_two_names_of_one_value_reference_are_refused_naming_both(version, tmp_path, capsys):
    """``dist_x_acc`` given ``force``'s value reference: the harness would write the
    disturbance (0) over the action, and the cart would never be pushed."""
    fmu = edited_fmu(
        tmp_path,
        version,
        ('name="dist_x_acc" valueReference="2"', 'name="dist_x_acc" valueReference="1"'),
    )
    message = refusal(cartpole_plant(tmp_path, fmu), capsys)
    assert "field 'plant.disturbance'" in message
    assert f"dist_x_acc (value reference 1 in {fmu.name}, as force of plant.action)" in message


# ---- parameter start values ---------------------------------------------------------------------


@pytest.mark.parametrize("version", FMUS)
def test_a_start_that_the_binary_does_not_use_is_refused_naming_both(version, tmp_path, capsys):
    """The XML says 3 kg, the binary simulates 0.94 kg: the design would be solved for
    the one and the plant run with the other."""
    fmu = edited_fmu(tmp_path, version, ('start="0.94" unit="kg"', 'start="3.0" unit="kg"'))
    message = refusal(cartpole_plant(tmp_path, fmu), capsys)
    assert "field 'plant.parameters'" in message
    assert "mass_cart: 0.94 in the FMU, start=3 in modelDescription.xml" in message


def test_the_defaults_are_the_binarys_values_where_the_start_rounds_them(tmp_path):
    """A start written to fewer digits than the binary's value (within 1e-6) is accepted,
    and the plant reports, and the design uses, the value the FMU simulates."""
    fmu = edited_fmu(
        tmp_path,
        "3.0",
        ('start="0.0033333333333333335" unit="s"', 'start="0.00333333333" unit="s"'),
    )
    plant = open_plant(load_plant_definition(cartpole_plant(tmp_path, fmu)).spec)
    try:
        assert plant.parameters()["solver_step"] == 1 / 300
    finally:
        plant.close()


@pytest.mark.parametrize("start", ["abc", "NaN", "inf"])
def test_a_start_that_is_not_a_finite_number_is_refused(start, tmp_path, capsys):
    fmu = edited_fmu(tmp_path, "3.0", ('start="0.94" unit="kg"', f'start="{start}" unit="kg"'))
    message = refusal(cartpole_plant(tmp_path, fmu), capsys)
    assert "field 'plant.parameters'" in message
    assert f'mass_cart start="{start}" in {fmu.name}' in message and "a finite number" in message


# ---- declared min and max -----------------------------------------------------------------------

FORCE = (
    'name="force" valueReference="1" causality="input" variability="continuous" start="0" unit="N"'
)
THETA = (
    'name="theta" valueReference="6" causality="output" variability="continuous" '
    'initial="calculated" unit="rad"'
)
MASS = (
    'name="mass_cart" valueReference="8" causality="parameter" variability="tunable" '
    'start="0.94" unit="kg"'
)
FORCE_TYPE = (
    "</UnitDefinitions>",
    '</UnitDefinitions><TypeDefinitions><Float64Type name="LimitedForce" unit="N" min="-5" '
    'max="5"/></TypeDefinitions>',
)

RANGES = {
    "an action beyond the FMU's max": (
        [(FORCE, f'{FORCE} min="-5" max="5"')],
        "field 'plant.action.force'",
        "[-15, 15], beyond force's declared min -5 and max 5",
    ),
    "an action beyond the max of the FMU's declared type": (
        [FORCE_TYPE, (FORCE, f'{FORCE} declaredType="LimitedForce"')],
        "field 'plant.action.force'",
        "[-15, 15], beyond force's declared min -5 and max 5",
    ),
    "a state beyond the FMU's min and max": (
        [(THETA, f'{THETA} min="-1" max="1"')],
        "field 'plant.state.theta'",
        "[-3.2, 3.2], beyond theta's declared min -1 and max 1",
    ),
    "a parameter range beyond the FMU's min and max": (
        [(MASS, f'{MASS} min="0.5" max="2"')],
        "field 'plant.parameters.mass_cart'",
        "[0.01, 100], beyond mass_cart's declared min 0.5 and max 2",
    ),
}


@pytest.mark.parametrize("case", list(RANGES))
def test_a_range_beyond_the_fmus_min_and_max_is_refused(case, tmp_path, capsys):
    edits, field, found = RANGES[case]
    message = refusal(cartpole_plant(tmp_path, edited_fmu(tmp_path, "3.0", *edits)), capsys)
    assert field in message and found in message, message


def test_a_parameter_range_is_accepted_inside_min_and_max_and_refused_open(tmp_path, capsys):
    """``[0.01, 100]`` within the declared ``[0.01, 100]`` passes; an open side, ``.inf``,
    reaches beyond the declared max."""
    fmu = edited_fmu(tmp_path, "3.0", (MASS, f'{MASS} min="0.01" max="100"'))
    accepted(cartpole_plant(tmp_path, fmu), capsys)
    plant_file = cartpole_plant(
        tmp_path, fmu, lambda data: data["plant"]["parameters"].update(mass_cart=[0.01, math.inf])
    )
    with pytest.raises(UserInputError, match=r"\[0.01, inf\], beyond mass_cart's") as caught:
        open_plant(load_plant_definition(plant_file).spec)
    assert caught.value.field == "plant.parameters.mass_cart"


# ---- units against a bundled plant's knowledge and linear model --------------------------------

IN_DEGREES = [
    (
        '<Unit name="rad"><BaseUnit rad="1"/></Unit>',
        '<Unit name="rad"><BaseUnit rad="1"/></Unit>'
        '<Unit name="deg"><BaseUnit rad="1" factor="0.017453292519943295"/></Unit>',
    ),
    (THETA, THETA.replace('unit="rad"', 'unit="deg"')),
]


def _generic(data: dict) -> None:
    data["knowledge"] = "generic"


def _generic_measured(data: dict) -> None:
    data["knowledge"] = "generic"
    data["design"]["linear_model"] = "finite_difference"


UNITS = {
    "theta in degrees under the cart-pole's knowledge": (
        IN_DEGREES,
        None,
        "field 'knowledge'",
        "cartpole, which assumes theta in 'rad' (the unit in cartpole's FMU), over "
        "edited_3.0.fmu, which declares theta (plant.state) in 'deg'",
    ),
    "theta in degrees under the cart-pole's linear model": (
        IN_DEGREES,
        _generic,
        "field 'design.linear_model'",
        "which declares theta (plant.state) in 'deg'",
    ),
    "the cart mass in grams under the cart-pole's linear model": (
        [(MASS, MASS.replace('unit="kg"', 'unit="g"'))],
        _generic,
        "field 'design.linear_model'",
        "cartpole, which assumes mass_cart in 'kg'",
    ),
}


@pytest.mark.parametrize("case", list(UNITS))
def test_a_unit_other_than_the_bundled_plants_is_refused(case, tmp_path, capsys):
    edits, edit, field, found = UNITS[case]
    plant_file = cartpole_plant(tmp_path, edited_fmu(tmp_path, "3.0", *edits), edit)
    message = refusal(plant_file, capsys)
    assert field in message and found in message, message


def test_degrees_are_refused_only_where_a_bundle_assumes_radians(tmp_path, capsys):
    """theta in degrees with generic knowledge and the measured linear model passes (the
    design measures the FMU as it is); the cart-pole's knowledge and model refuse it."""
    fmu = edited_fmu(tmp_path, "3.0", *IN_DEGREES)
    accepted(cartpole_plant(tmp_path, fmu, _generic_measured), capsys)
    assert "field 'knowledge'" in refusal(cartpole_plant(tmp_path, fmu), capsys)
