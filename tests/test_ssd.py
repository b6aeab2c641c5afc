"""Bad SSP system structures and SSP plant files through the real command line
(``python -m benchmark design PLANT_FILE``, run in-process): each exits with code 2 and a
message naming the SSD (or plant) file and the element (or field), written by hand here
from what the case broke. Also: a good ``.ssp`` archive runs as its ``.ssd`` does and
leaves no extracted folder behind."""

from __future__ import annotations

import os
import re
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest

from benchmark.cli import main
from benchmark.plants.plant_file import load_plant_definition, open_plant
from tests.ssp_files import BUILD, bundled_plant, bundled_ssd, component, system, write_ssp

MOTOR, CARTPOLE = BUILD / "dcmotor.fmu", BUILD / "cartpole.fmu"


def line_of(ssd: str, fragment: str) -> int:
    """The 1-based line of ``ssd`` where ``fragment`` starts an element."""
    for number, line in enumerate(ssd.splitlines(), start=1):
        if fragment in line:
            return number
    raise AssertionError(f"{fragment!r} not in the SSD")


def refused(plant_file: Path, capsys) -> str:
    """Run ``design`` on ``plant_file``; assert exit 2; return the message."""
    assert main(["design", str(plant_file)]) == 2
    message = capsys.readouterr().err
    assert "Traceback" not in message
    return message


WRONG_CONNECTOR = ('startConnector="force"', 'startConnector="forcee"')
UNIT_MISMATCH = ('startConnector="x_dot"', 'startConnector="x"')
TYPE_MISMATCH = (
    '<ssd:Connector name="voltage" kind="input"><ssc:Real unit="V"/>',
    '<ssd:Connector name="voltage" kind="input"><ssc:Integer/>',
)
CONNECTOR_UNIT = (
    'name="velocity" kind="input"><ssc:Real unit="m/s"/>',
    'name="velocity" kind="input"><ssc:Real unit="km/h"/>',
)


@pytest.mark.parametrize(
    "edit, element, said",
    [
        (
            WRONG_CONNECTOR,
            "Connection motor.forcee -> cartpole.force (line {line})",
            "found \"startConnector 'forcee'\", expected an output connector of "
            "Component 'motor' (line {component}): force, current",
        ),
        (
            UNIT_MISMATCH,
            "Connection cartpole.x -> motor.velocity (line {line})",
            "found \"units 'm' and 'm/s'\", expected the same unit at both ends",
        ),
        (
            TYPE_MISMATCH,
            "Connector 'voltage' of Component 'motor' (line {line})",
            "found 'type Integer on a Float64 variable', expected a scalar Real connector",
        ),
        (
            CONNECTOR_UNIT,
            "Connector 'velocity' of Component 'motor' (line {line})",
            "found \"unit 'km/h'\", expected the unit of DCMotor's velocity: 'm/s'",
        ),
    ],
    ids=["wrong_connector", "unit_mismatch", "type_mismatch", "connector_unit"],
)
def test_a_bad_connection_or_connector_is_refused_naming_the_element(
    tmp_path, capsys, edit, element, said
):
    ssd = bundled_ssd().replace(*edit)
    plant_file = bundled_plant(tmp_path, ssd)
    message = refused(plant_file, capsys)
    line = line_of(ssd, edit[1])
    component = line_of(ssd, '<ssd:Component name="motor"')
    assert str(tmp_path / "system.ssd") in message
    assert f"field '{element.format(line=line)}'" in message
    assert said.format(component=component) in message


def test_a_parameter_binding_in_another_unit_than_the_fmus_is_refused(tmp_path, capsys):
    """``pulley_radius`` bound as 100 mm would reach the FMU, whose unit is m, as 100 m."""
    metres = '<ssv:Real value="0.1" unit="m"/>'
    assert metres in bundled_ssd()
    ssd = bundled_ssd().replace(metres, '<ssv:Real value="100" unit="mm"/>')
    assert (
        "found \"pulley_radius = 100 in unit 'mm'\", expected the unit of DCMotor's "
        "pulley_radius: 'm'"
    ) in binding_refusal(tmp_path, ssd, capsys)


def binding_refusal(folder: Path, ssd: str, capsys) -> str:
    """The message of ``design`` refusing the bundled plant over ``ssd`` at the motor's
    parameter binding, naming the SSD and the binding's line."""
    message = refused(bundled_plant(folder, ssd), capsys)
    line = line_of(ssd, "<ssd:ParameterBinding>")
    assert str(folder / "system.ssd") in message
    assert f"field 'ParameterBinding of Component 'motor' (line {line})'" in message
    return message


def unitless_motor(folder: Path) -> Path:
    """The motor FMU with every unit removed from its model description (the same
    binary), so that two of them may be wired force to velocity."""
    copy = folder / "unitless_motor.fmu"
    with zipfile.ZipFile(MOTOR) as src, zipfile.ZipFile(copy, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = re.sub(rb' unit="[^"]*"', b"", data)
            dst.writestr(item, data)
    return copy


def limited_motor(folder: Path, variable: str, limits: str) -> Path:
    """The motor FMU with ``limits`` (``min="-12" max="12"``) declared on ``variable`` in
    its model description (the same binary)."""
    copy = folder / "limited_motor.fmu"
    declaration = f'<Float64 name="{variable}" '.encode()
    with zipfile.ZipFile(MOTOR) as src, zipfile.ZipFile(copy, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                assert data.count(declaration) == 1
                data = data.replace(declaration, declaration + limits.encode() + b" ")
            dst.writestr(item, data)
    return copy


def over_limited_motor(folder: Path, variable: str, limits: str) -> str:
    """The bundled SSD over :func:`limited_motor`."""
    motor = limited_motor(folder, variable, limits)
    return bundled_ssd().replace(f'source="{MOTOR}"', f'source="{motor}"')


@pytest.mark.parametrize(
    "variable, limits, field, found",
    [
        (
            "voltage",
            'min="-12" max="12"',
            "plant.action.motor.voltage",
            "[-15, 15], beyond voltage's declared min -12 and max 12",
        ),
        (
            "resistance",
            'min="0.5"',
            "plant.parameters.motor.resistance",
            "[0.1, 100], beyond resistance's declared min 0.5 and max inf",
        ),
    ],
    ids=["action", "parameter"],
)
def test_a_range_beyond_a_components_min_and_max_is_refused_at_its_connector(
    tmp_path, capsys, variable, limits, field, found
):
    """The plant file's 15 V would reach a motor that clamps at 12 V as 12 V."""
    message = refused(
        bundled_plant(tmp_path, over_limited_motor(tmp_path, variable, limits)), capsys
    )
    assert str(tmp_path / "plant.yaml") in message
    assert f"field '{field}'" in message
    assert f'found "{found} in limited_motor.fmu"' in message
    assert "(component motor)" in message


def test_a_range_inside_a_components_min_and_max_is_accepted(tmp_path, capsys):
    ssd = over_limited_motor(tmp_path, "voltage", 'min="-15" max="15"')
    assert main(["design", str(bundled_plant(tmp_path, ssd))]) == 0, capsys.readouterr().err


def test_a_parameter_binding_beyond_the_fmus_min_and_max_is_refused(tmp_path, capsys):
    """The SSD binds ``pulley_radius`` to 0.1 m; the FMU here allows at most 0.05 m."""
    ssd = over_limited_motor(tmp_path, "pulley_radius", 'min="0.01" max="0.05"')
    assert (
        "found \"pulley_radius = 0.1, beyond pulley_radius's declared min 0.01 and max 0.05 "
        'in limited_motor.fmu"'
    ) in binding_refusal(tmp_path, ssd, capsys)


@pytest.mark.parametrize("value", ["NaN", "INF"])
def test_a_parameter_binding_that_is_not_finite_is_refused_at_the_binding(tmp_path, capsys, value):
    metres = '<ssv:Real value="0.1" unit="m"/>'
    ssd = bundled_ssd().replace(metres, f'<ssv:Real value="{value}" unit="m"/>')
    message = binding_refusal(tmp_path, ssd, capsys)
    assert f"found 'pulley_radius = {value}', expected a finite number" in message


def loop_plant(folder: Path, master: str) -> tuple[Path, str]:
    """Two motors, each one's force driving the other's velocity input: both outputs
    respond directly to those inputs, an algebraic loop."""
    fmu = unitless_motor(folder)
    connectors = {
        "voltage": ("input", None),
        "velocity": ("input", None),
        "force": ("output", None),
        "current": ("output", None),
    }
    ssd = system(
        [component("a", fmu, connectors), component("b", fmu, connectors)],
        [("a.force", "b.velocity"), ("b.force", "a.velocity")],
    )

    def edit(data: dict) -> None:
        data["knowledge"] = "generic"  # not the cart-pole's states
        data["plant"].update(
            master=master,
            state={"a.current": [-100.0, 100.0]},
            action={"a.voltage": [-15.0, 15.0]},
            disturbance=[],
            initial_state=[],
            parameters={},
        )
        data["task"] = {"safety_box": {"a.current": 50.0}, "episode_steps": 10}
        data["design"] = {
            "linear_model": "finite_difference",
            "alpha": 0.9,
            "box": {"a.current": 50.0},
        }

    return bundled_plant(folder, ssd, edit), ssd


def test_an_algebraic_loop_under_gauss_seidel_is_refused_naming_its_connections(tmp_path, capsys):
    plant_file, ssd = loop_plant(tmp_path, "gauss_seidel")
    message = refused(plant_file, capsys)
    first = line_of(ssd, 'startElement="a" startConnector="force"')
    second = line_of(ssd, 'startElement="b" startConnector="force"')
    assert "an algebraic loop under Gauss-Seidel" in message
    assert f"Connection a.force -> b.velocity (line {first})" in message
    assert f"Connection b.force -> a.velocity (line {second})" in message
    assert "plant.master: jacobi" in message


def test_the_same_loop_runs_under_jacobi(tmp_path):
    plant_file, _ = loop_plant(tmp_path, "jacobi")
    plant = open_plant(load_plant_definition(plant_file).spec)
    try:
        plant.reset()
        # Over both 1/60 s steps of the period a's velocity input is b's force at the
        # step's start, 0 (b has no voltage and, at first, no velocity), so a's current
        # rises from 0 at 2 V: i = (2 V / 1 ohm)(1 - exp(-(1/30 s) / (1 mH / 1 ohm)))
        a_current = plant.step(np.array([2.0]))[0]
        assert a_current == pytest.approx(2.0 * -np.expm1(-1000.0 / 30.0), rel=1e-14)
    finally:
        plant.close()


def archive_members() -> dict[str, Path]:
    return {"resources/dcmotor.fmu": MOTOR, "resources/cartpole.fmu": CARTPOLE}


def ssp_text() -> str:
    return bundled_ssd().replace(f'source="{BUILD}/', 'source="resources/')


def test_a_missing_fmu_inside_an_ssp_is_refused_naming_the_component(tmp_path, capsys):
    members = archive_members()
    del members["resources/dcmotor.fmu"]
    ssp = write_ssp(tmp_path / "system.ssp", ssp_text(), members)
    plant_file = bundled_plant(tmp_path, edit=lambda d: d["plant"].update(ssd=ssp.name))
    message = refused(plant_file, capsys)
    line = line_of(ssp_text(), '<ssd:Component name="motor"')
    assert str(ssp) in message
    assert f"field 'Component 'motor' (line {line}) source'" in message
    assert "found 'resources/dcmotor.fmu', expected an FMU, a member of system.ssp" in message


def extracted_folders() -> set[str]:
    return {
        entry
        for entry in os.listdir(tempfile.gettempdir())
        if entry.startswith(f"phydrl-bench-fmu-{os.getpid()}-")
    }


def test_an_ssp_archive_runs_as_its_ssd_and_leaves_nothing_extracted(tmp_path):
    (tmp_path / "archive").mkdir()
    ssp = write_ssp(tmp_path / "archive" / "system.ssp", ssp_text(), archive_members())
    before = extracted_folders()
    from_archive = load_plant_definition(
        bundled_plant(tmp_path / "archive", edit=lambda d: d["plant"].update(ssd=ssp.name))
    )
    from_ssd = load_plant_definition(bundled_plant(tmp_path))
    rng = np.random.default_rng(3)
    actions = rng.uniform(-15.0, 15.0, size=(20, 1))
    runs = []
    for definition in (from_archive, from_ssd):
        plant = open_plant(definition.spec)
        try:
            plant.reset(np.array([0.1, 0.0, -0.1, 0.2]))
            runs.append(np.array([plant.step(a).copy() for a in actions]))
        finally:
            plant.close()
    np.testing.assert_array_equal(runs[0], runs[1])
    assert extracted_folders() == before


@pytest.mark.parametrize(
    "edit, field, said",
    [
        (
            lambda d: d["plant"]["initial_state"].__setitem__(0, "cartpol.x0"),
            "plant.initial_state",
            "found 'cartpol.x0', expected component.variable with a component of system.ssd: "
            "motor, cartpole",
        ),
        (
            lambda d: d["plant"].update(action={"cartpole.force": [-15.0, 15.0]}),
            "plant.action",
            "expected an input that no connection drives (Connection motor.force -> "
            "cartpole.force (line {line}) drives it)",
        ),
        (
            lambda d: d["plant"]["parameters"].update({"motor.resistanc": [0.1, 10.0]}),
            "plant.parameters",
            "found 'motor.resistanc', expected a Float64 parameter of dcmotor.fmu",
        ),
        (
            lambda d: d["plant"].update(communication_step=0.02),
            "plant",
            "communication_step 0.02 s does not divide control_period 0.0333333 s",
        ),
    ],
    ids=["unknown_component", "driven_action", "unknown_parameter", "communication_step"],
)
def test_a_bad_ssp_plant_file_is_refused_naming_the_field(tmp_path, capsys, edit, field, said):
    message = refused(bundled_plant(tmp_path, edit=edit), capsys)
    line = line_of(bundled_ssd(), 'startElement="motor" startConnector="force"')
    assert str(tmp_path / "plant.yaml") in message
    assert f"field '{field}'" in message
    assert said.format(line=line) in message


def test_a_missing_ssd_is_refused_naming_the_plant_file(tmp_path, capsys):
    plant_file = bundled_plant(tmp_path, edit=lambda d: d["plant"].update(ssd="nope.ssd"))
    message = refused(plant_file, capsys)
    assert f"{plant_file}: field 'plant.ssd': found '{tmp_path / 'nope.ssd'}'" in message
