"""Checks before a run: parameter names (one check for variations and the design's
model parameters), the agents' options against the solved design, the scenario
checked once, before any cell, the cells taking what was built, and the plant reset
once by ``validate`` and ``design`` (of a plant file or a scenario), a plant that cannot
start refused."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest
import yaml

import benchmark.run.checks as checks
import benchmark.run.runner as runner
from benchmark.catalog import PLANTS_PACKAGE_DIR
from benchmark.cli import main
from benchmark.errors import UserInputError
from benchmark.plants.interface import PlantSpec
from benchmark.run.checks import check_agent_options
from benchmark.run.runner import run_scenario
from benchmark.run.scenario import load_scenario, scenario_design
from tests.ssp_files import BUILD

TINY = Path(__file__).parent / "data" / "tiny_cartpole.yaml"


def _scenario_file(tmp_path: Path, change) -> Path:
    data = yaml.safe_load(TINY.read_text())
    change(data)
    path = tmp_path / "changed.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (
            lambda d: d["train"]["variations"].update(parameters={"mass_kart": 1.0}),
            "variations.parameters.mass_kart",
        ),
        (
            lambda d: d.update(design={"model_parameters": {"pole_mass": 0.2}}),
            "design.model_parameters.pole_mass",
        ),
    ],
)
def test_an_unknown_parameter_name_is_a_user_error_listing_the_parameters(tmp_path, change, field):
    with pytest.raises(UserInputError) as caught:
        load_scenario(_scenario_file(tmp_path, change))
    assert caught.value.field == field
    assert "a tunable parameter of cartpole" in caught.value.expected
    assert "mass_pole" in caught.value.expected


def test_agent_options_are_checked_against_the_design(tmp_path):
    scenario = load_scenario(TINY)
    design = scenario_design(scenario)
    check_agent_options(scenario, design)  # the shipped options pass
    bad = load_scenario(
        _scenario_file(tmp_path, lambda d: d["agents"][1].update(options={"gamma": 2.0}))
    )
    with pytest.raises(UserInputError) as caught:
        check_agent_options(bad, design)
    assert caught.value.field == "agents.1.options.gamma"


def _with_parameters(data: dict) -> None:
    data.update(agents=[{"agent": "lmi"}], seeds=[0])
    data["train"]["variations"]["parameters"] = {"mass_pole": [0.2, 0.3]}
    data["test"][0]["variations"]["parameters"] = {"mass_pole": 0.25}


def test_a_run_checks_its_parameter_values_once_before_any_cell(tmp_path, monkeypatch):
    """``load_scenario`` checks every parameter value against the plant file's ranges,
    ``preflight`` tries them on the simulator once, before any cell; the cells (run in
    this process) check nothing again: they run on the variations built at load."""
    scenario = load_scenario(_scenario_file(tmp_path, _with_parameters), "smoke")
    events: list[str] = []

    def recorded(name: str, function):
        def call(*args, **kwargs):
            events.append(name)
            return function(*args, **kwargs)

        return call

    monkeypatch.setattr(
        PlantSpec, "check_parameters", recorded("range check", PlantSpec.check_parameters)
    )
    monkeypatch.setattr(
        checks, "probe_parameter_values", recorded("probe", checks.probe_parameter_values)
    )
    monkeypatch.setattr(runner, "run_cell_or_error", recorded("cell", runner.run_cell_or_error))
    summary = run_scenario(
        scenario, workers=1, run_dir=tmp_path / "run", show_progress=False, build_tables=False
    )
    assert not summary.failed and summary.ran == ["lmi__seed0"]
    assert events == ["probe", "cell"]


def edited_cartpole(folder: Path, *edits: tuple[str, str]) -> Path:
    """A copy of the cart-pole FMU (the same binary) with textual ``(old, new)`` edits of
    its model description."""
    copy = folder / "edited.fmu"
    with zipfile.ZipFile(BUILD / "cartpole.fmu") as src, zipfile.ZipFile(copy, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                for old, new in edits:
                    assert old in text
                    text = text.replace(old, new)
                data = text.encode()
            dst.writestr(item, data)
    return copy


SWAPPED_STARTS = (  # x0 sets the cart's velocity, x_dot0 its position
    ('name="x0" valueReference="15"', 'name="x0" valueReference="16"'),
    ('name="x_dot0" valueReference="16"', 'name="x_dot0" valueReference="15"'),
)
X0_IS_THE_INTEGRATOR = (  # setting x0 sets the integrator, which takes only 0 or 1
    ('name="x0" valueReference="15"', 'name="x0" valueReference="19"'),
    ('name="integrator" valueReference="19"', 'name="integrator" valueReference="15"'),
)


def broken_plant_file(folder: Path, edits: tuple[tuple[str, str], ...]) -> tuple[Path, Path]:
    """The cart-pole's plant file over :func:`edited_cartpole` (without the integrator
    among its parameters), and that FMU."""
    fmu = edited_cartpole(folder, *edits)
    data = yaml.safe_load((PLANTS_PACKAGE_DIR / "cartpole" / "plant.yaml").read_text())
    data["plant"]["fmu"] = str(fmu)
    del data["plant"]["parameters"]["integrator"]
    path = folder / "plant.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path, fmu


def scenario_over(folder: Path, plant_file: Path) -> Path:
    """A one-agent scenario (the LMI controller, whose design is analytic) over
    ``plant_file``."""
    data = yaml.safe_load(TINY.read_text())
    data.update(plant=str(plant_file), agents=[{"agent": "lmi"}], seeds=[0])
    path = folder / "scenario.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("target", ["plant_file", "scenario"])
@pytest.mark.parametrize("command", ["validate", "design"])
def test_a_plant_that_fails_at_its_first_reset_exits_2_naming_the_fmu(
    tmp_path, capsys, command, target
):
    """The cart-pole's design is analytic: nothing but this reset would start the FMU."""
    plant_file, fmu = broken_plant_file(tmp_path, X0_IS_THE_INTEGRATOR)
    path = plant_file if target == "plant_file" else scenario_over(tmp_path, plant_file)
    assert main([command, str(path)]) == 2
    out = capsys.readouterr()
    assert out.out == ""
    assert (
        f"error: {plant_file}: field 'plant.fmu': found '{fmu}', expected a plant that "
        "starts: its first reset failed (FMU cartpole: cannot initialise:"
    ) in out.err
    assert "the FMU said: parameter integrator = " in out.err
    assert "must be 0 (RK4) or 1 (explicit Euler)" in out.err


@pytest.mark.parametrize("command", ["validate", "design"])
def test_a_plant_file_whose_fmu_swaps_two_starts_exits_2(tmp_path, capsys, command):
    """Only a reset to a start where x and x_dot differ tells the swap (the defaults are
    both 0); a scenario's preflight made one, a plant file's ``validate`` did not."""
    plant_file, _ = broken_plant_file(tmp_path, SWAPPED_STARTS)
    assert main([command, str(plant_file)]) == 2
    err = capsys.readouterr().err
    assert f"error: {plant_file}: field 'plant.initial_state': found 'x = " in err
    assert "through x0; x_dot = " in err and "through x_dot0" in err


def test_a_first_training_reset_that_fails_is_refused_at_the_training_variations(tmp_path):
    """A value the plant refuses at its reset, here on every draw (the cart-pole FMU's
    integrator takes 0 or 1 only): the agents' check resets the training environment."""

    def refused_integrator(data: dict) -> None:
        data["train"]["variations"]["parameters"] = {"integrator": 0.5}

    scenario = load_scenario(_scenario_file(tmp_path, refused_integrator))
    with pytest.raises(UserInputError) as caught:
        check_agent_options(scenario, scenario_design(scenario))
    assert caught.value.source == str(scenario.source)
    assert caught.value.field == "train.variations"
    assert caught.value.found.startswith("reset: FMU cartpole: cannot initialise")
    assert "starts under (it starts without them)" in caught.value.expected
