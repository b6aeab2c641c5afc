"""No extracted FMU is left behind: a cell that fails closes its environments, an
environment that fails to open closes its plant, and the folders of a process killed
with SIGKILL are removed by the next plant opened, while those of live processes and
of other users stay.

Every test extracts into its own temp directory (``tempfile.tempdir``, or ``TMPDIR``
for a child process) and counts the ``phydrl-bench-fmu-*`` folders there.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

import benchmark.plants.fmu_model as fmu_model
from benchmark.env.episode_slot import EpisodeSlot
from benchmark.env.plant_env import PlantEnv
from benchmark.plants.plant_file import load_plant_definition, open_plant
from benchmark.run import training
from benchmark.run.scenario import load_scenario, scenario_design
from benchmark.run.training import Cell, run_cell

ROOT = Path(__file__).resolve().parent.parent
PREFIX = "phydrl-bench-fmu-"


@pytest.fixture
def temp_dir(tmp_path, monkeypatch) -> Path:
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


def extracted(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.name.startswith(PREFIX))


def dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_a_plant_extracts_into_a_folder_named_by_its_process_and_removes_it(temp_dir):
    plant = open_plant(load_plant_definition("cartpole").spec)
    (folder,) = extracted(temp_dir)
    assert folder.name.startswith(f"{PREFIX}{os.getpid()}-")
    assert (folder / "modelDescription.xml").is_file()
    plant.close()
    assert extracted(temp_dir) == []


def test_a_failing_cell_closes_all_its_environments(temp_dir, monkeypatch):
    scenario = load_scenario("tests/data/tiny_cartpole.yaml")
    design = scenario_design(scenario)
    assert extracted(temp_dir) == []

    def broken(*args, **kwargs):
        assert len(extracted(temp_dir)) == 1 + len(scenario.file.test)  # all open here
        raise RuntimeError("evaluation broke")

    monkeypatch.setattr(training, "evaluate_conditions", broken)
    lmi = next(a for a in scenario.file.agents if a.agent == "lmi")
    with pytest.raises(RuntimeError, match="evaluation broke"):
        run_cell(scenario, design, Cell(0, lmi, 0))
    assert extracted(temp_dir) == []


def test_an_environment_that_fails_to_open_closes_its_plant(temp_dir, monkeypatch):
    def broken(self):
        raise ValueError("no set points")

    monkeypatch.setattr(EpisodeSlot, "_set_point_range", broken)
    with pytest.raises(ValueError, match="no set points"):
        PlantEnv("cartpole")
    assert extracted(temp_dir) == []


def test_the_folder_of_a_killed_process_is_removed_by_the_next_plant(temp_dir):
    code = (
        "import os, signal\n"
        "from benchmark.plants.plant_file import load_plant_definition, open_plant\n"
        "plant = open_plant(load_plant_definition('cartpole').spec)\n"
        "print(plant._unzip_dir, flush=True)\n"
        "os.kill(os.getpid(), signal.SIGKILL)\n"
    )
    child = subprocess.Popen(
        [sys.executable, "-c", code],
        cwd=ROOT,
        env={**os.environ, "TMPDIR": str(temp_dir)},
        stdout=subprocess.PIPE,
        text=True,
    )
    out, _ = child.communicate(timeout=120)
    assert child.returncode == -signal.SIGKILL
    left = Path(out.strip())
    assert extracted(temp_dir) == [left] and left.name.startswith(f"{PREFIX}{child.pid}-")
    plant = open_plant(load_plant_definition("cartpole").spec)
    try:
        (mine,) = extracted(temp_dir)
        assert mine.name.startswith(f"{PREFIX}{os.getpid()}-")
    finally:
        plant.close()
    assert extracted(temp_dir) == []


def test_only_this_users_folders_of_dead_processes_are_removed(temp_dir, monkeypatch):
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        dead = dead_pid()
        live = temp_dir / f"{PREFIX}{sleeper.pid}-live"
        stale = temp_dir / f"{PREFIX}{dead}-stale"
        unrelated = temp_dir / f"{PREFIX}x{dead}-other"
        link = temp_dir / f"{PREFIX}{dead}-link"
        for folder in (live, stale, unrelated):
            folder.mkdir()
            (folder / "binaries").mkdir()
        target = temp_dir / "target"
        target.mkdir()
        link.symlink_to(target, target_is_directory=True)
        # as another user, every folder here is someone else's: nothing is removed
        uid = os.getuid()
        monkeypatch.setattr(fmu_model.os, "getuid", lambda: uid + 1)
        assert fmu_model.remove_stale_extractions() == []
        monkeypatch.setattr(fmu_model.os, "getuid", lambda: uid)
        assert fmu_model.remove_stale_extractions() == [stale]
        assert live.is_dir() and unrelated.is_dir() and link.is_symlink() and target.is_dir()
        assert not stale.exists()
    finally:
        sleeper.kill()
        sleeper.wait()
