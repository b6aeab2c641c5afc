"""A scenario's ``plant:`` path is relative to the scenario file (as a plant file's
``plant.fmu`` is relative to the plant file), whatever the working directory; a bare
name still finds a bundled plant."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml

from benchmark.catalog import PLANTS_PACKAGE_DIR, SCENARIO_DIR
from benchmark.cli import main
from benchmark.plants.plant_file import load_plant_definition
from benchmark.run.scenario import load_scenario

CARTPOLE_FILE = PLANTS_PACKAGE_DIR / "cartpole" / "plant.yaml"


def write_plant(path: Path, name: str) -> Path:
    """The cart-pole's plant file as ``name`` at ``path``, its FMU copied beside it and
    named relatively (``fmu: <name>.fmu``)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(load_plant_definition("cartpole").spec.fmu_path, path.parent / f"{name}.fmu")
    data = yaml.safe_load(CARTPOLE_FILE.read_text())
    data.update(name=name)
    data["plant"]["fmu"] = f"{name}.fmu"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def write_scenario(path: Path, plant: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    data = yaml.safe_load((SCENARIO_DIR / "cartpole_nominal.yaml").read_text())
    data["plant"] = plant
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture
def elsewhere(tmp_path, monkeypatch) -> Path:
    """A working directory away from the scenario, holding decoy plant files."""
    cwd = tmp_path / "elsewhere"
    write_plant(cwd / "mine.yaml", "decoy")
    write_plant(cwd / "plants" / "mine.yaml", "decoy")
    write_plant(cwd / "cartpole.yaml", "decoy")
    monkeypatch.chdir(cwd)
    return cwd


@pytest.mark.parametrize("reference", ["mine.yaml", "plants/mine.yaml", "../shared/mine.yaml"])
def test_a_plant_path_is_relative_to_the_scenario_file(reference, tmp_path, elsewhere):
    scenario_file = write_scenario(tmp_path / "project" / "sub" / "s.yaml", reference)
    plant_file = write_plant((scenario_file.parent / reference).resolve(), "mine")
    scenario = load_scenario(scenario_file)
    assert scenario.plant.name == "mine"
    assert scenario.plant.source == plant_file
    assert scenario.plant.spec.fmu_path == plant_file.parent / "mine.fmu"


def test_an_absolute_plant_path_stays_as_it_is(tmp_path, elsewhere):
    plant_file = write_plant(tmp_path / "abs" / "mine.yaml", "mine")
    scenario = load_scenario(write_scenario(tmp_path / "project" / "s.yaml", str(plant_file)))
    assert scenario.plant.source == plant_file


def test_a_bare_name_still_finds_the_bundled_plant(tmp_path, elsewhere):
    scenario = load_scenario(write_scenario(tmp_path / "project" / "s.yaml", "cartpole"))
    assert scenario.plant.source == CARTPOLE_FILE and scenario.plant.name == "cartpole"


def test_a_missing_plant_path_names_the_scenario_field_and_the_path_tried(
    tmp_path, elsewhere, capsys
):
    scenario_file = write_scenario(tmp_path / "project" / "s.yaml", "plants/mine.yaml")
    assert main(["validate", str(scenario_file)]) == 2
    err = capsys.readouterr().err
    tried = tmp_path / "project" / "plants" / "mine.yaml"
    assert f"{scenario_file}: field 'plant': found 'plants/mine.yaml'" in err
    assert f"({tried} does not exist)" in err
