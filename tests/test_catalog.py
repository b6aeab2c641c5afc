"""How a name finds its scenario or plant file (benchmark/catalog.py): a user's folder of
``PHYDRL_BENCH_SCENARIOS`` adds names, and a name found twice is refused, so that a
bundled scenario's ``plant: cartpole`` never runs a user's ``plants/cartpole.yaml``."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from benchmark.catalog import (
    PLANTS_PACKAGE_DIR,
    SCENARIO_DIR,
    find_plant_file,
    find_scenario_file,
    list_scenario_files,
)
from benchmark.cli import main
from benchmark.errors import UserInputError


@pytest.fixture
def user_folder(tmp_path, monkeypatch) -> Path:
    (tmp_path / "plants").mkdir()
    monkeypatch.setenv("PHYDRL_BENCH_SCENARIOS", str(tmp_path))
    return tmp_path


def test_a_users_own_names_are_found_in_their_folder(user_folder) -> None:
    shutil.copy(
        PLANTS_PACKAGE_DIR / "cartpole" / "plant.yaml", user_folder / "plants" / "mine.yaml"
    )
    shutil.copy(SCENARIO_DIR / "cartpole_nominal.yaml", user_folder / "my_study.yaml")
    assert find_plant_file("mine") == user_folder / "plants" / "mine.yaml"
    assert find_scenario_file("my_study") == user_folder / "my_study.yaml"
    assert find_plant_file("cartpole") == PLANTS_PACKAGE_DIR / "cartpole" / "plant.yaml"


def test_a_plant_name_in_two_folders_is_refused_naming_both(user_folder, capsys) -> None:
    shadow = user_folder / "plants" / "cartpole.yaml"
    shutil.copy(PLANTS_PACKAGE_DIR / "cartpole" / "plant.yaml", shadow)
    with pytest.raises(UserInputError) as caught:
        find_plant_file("cartpole")
    message = str(caught.value)
    assert str(shadow) in message and str(PLANTS_PACKAGE_DIR / "cartpole" / "plant.yaml") in message
    assert main(["validate", "cartpole_nominal"]) == 2
    assert str(shadow) in capsys.readouterr().err
    assert find_plant_file(shadow) == shadow.resolve()  # a path still names one file


def test_a_scenario_name_in_two_folders_is_refused_and_listed_twice(user_folder) -> None:
    shutil.copy(SCENARIO_DIR / "wet_road.yaml", user_folder / "wet_road.yaml")
    with pytest.raises(UserInputError, match="found in one folder only"):
        find_scenario_file("wet_road")
    listed = [p for p in list_scenario_files() if p.stem == "wet_road"]
    assert listed == [user_folder / "wet_road.yaml", SCENARIO_DIR / "wet_road.yaml"]
