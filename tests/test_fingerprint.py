"""A run folder holds the cells of one fingerprint: a resume with anything changed that
decides the results (scenario, plant file, FMU, harness, an agent's source) is refused,
naming what changed; the default folder follows the fingerprint.

The expected changes are those the tests make by hand: the smoke budget's steps and
episodes, one byte of a copied FMU, a plant file's episode length, a plug-in's option
default.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import yaml

from agents.registry import resolve_agent_class
from benchmark.errors import UserInputError
from benchmark.run import fingerprint as fp
from benchmark.run.runner import default_run_dir, run_scenario
from benchmark.run.scenario import load_scenario

TINY = Path(__file__).parent / "data" / "tiny_cartpole.yaml"
CARTPOLE_PLANT = Path(fp.BENCHMARK_DIR) / "plants" / "cartpole" / "plant.yaml"

PLUGIN = '''
"""A plug-in agent for the fingerprint tests: u = clip(gain F s)."""

import numpy as np

from agents.api import Agent, AgentContext, Option


class GainAgent(Agent):
    trains = False{version}

    @classmethod
    def option_schema(cls, context: AgentContext) -> dict[str, Option]:
        return {{"gain": Option({default}, (float,), "factor on F", low=0.0)}}

    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)
        self.gain = self.options["gain"] * context.design.F
        self.low, self.high = context.action_space.low, context.action_space.high

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        return np.clip(self.gain @ observation, self.low, self.high)
'''


def write_scenario(path: Path, **changes) -> Path:
    """The tiny scenario with ``lmi`` on seed 0 and one test condition, plus ``changes``."""
    data = yaml.safe_load(TINY.read_text())
    data.update(agents=[{"agent": "lmi"}], seeds=[0], test=data["test"][:1])
    data.update(changes)
    path.write_text(yaml.safe_dump(data))
    return path


def snapshot(root: Path) -> dict[str, tuple[int, int]]:
    """Every file below ``root`` with its size and modification time."""
    return {
        str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def run(scenario: Path, run_dir: Path, budget: str = "smoke"):
    return run_scenario(
        load_scenario(scenario, budget),
        workers=1,
        run_dir=run_dir,
        show_progress=False,
        build_tables=False,
    )


def test_a_changed_scenario_into_its_run_folder_is_refused_naming_the_fields(tmp_path):
    scenario = write_scenario(tmp_path / "s.yaml")
    run_dir = tmp_path / "run"
    assert run(scenario, run_dir).ran == ["lmi__seed0"]
    before = snapshot(run_dir)
    data = yaml.safe_load(scenario.read_text())
    data["budget"]["smoke"].update(total_steps=300, eval_episodes=3)
    data["description"] = "only words: not a change of the results"
    scenario.write_text(yaml.safe_dump(data))
    with pytest.raises(UserInputError) as caught:
        run(scenario, run_dir)
    message = str(caught.value)
    assert caught.value.source == str(run_dir / "manifest.json")
    assert caught.value.field == "fingerprint"
    assert "resolved_budget.total_steps (200 -> 300)" in message
    assert "resolved_budget.eval_episodes (2 -> 3)" in message
    assert "budget.smoke.total_steps (200 -> 300)" in message
    assert "description" not in message
    assert snapshot(run_dir) == before  # nothing rewritten, not even the manifest
    data["description"] = yaml.safe_load(TINY.read_text())["description"]
    data["budget"]["smoke"].update(total_steps=200, eval_episodes=None)
    scenario.write_text(yaml.safe_dump(data))
    assert run(scenario, run_dir).skipped == ["lmi__seed0"]  # the same again: resumed


def test_an_edited_plugin_agent_is_refused_and_a_declared_version_stands_for_its_source(
    tmp_path, monkeypatch
):
    module = tmp_path / "plugins" / "fingerprint_gain_agent.py"
    module.parent.mkdir()
    module.write_text(PLUGIN.format(version="", default=1.0))
    monkeypatch.syspath_prepend(str(module.parent))
    agent = {"agent": "fingerprint_gain_agent:GainAgent", "label": "mine"}
    scenario = write_scenario(tmp_path / "s.yaml", agents=[agent])
    run_dir = tmp_path / "run"
    assert run(scenario, run_dir).ran == ["mine__seed0"]
    module.write_text(PLUGIN.format(version="", default=0.5))  # another default gain
    with pytest.raises(UserInputError) as caught:
        run(scenario, run_dir)
    assert "agent 'mine' source" in str(caught.value)
    assert "scenario" not in caught.value.found and "harness" not in caught.value.found

    module.write_text(PLUGIN.format(version='\n    version = "2"', default=0.5))
    monkeypatch.delitem(sys.modules, "fingerprint_gain_agent")  # as a new command imports it
    declared = fp.fingerprint_of(load_scenario(scenario))
    assert declared.parts["agents"] == {"mine": "version 2"}
    module.write_text(PLUGIN.format(version='\n    version = "2"', default=0.7))
    assert (
        fp.fingerprint_of(load_scenario(scenario)).changes_from(
            {"fingerprint": declared.to_json(), "scenario": declared.scenario}
        )
        == []
    )  # the author's version, not the file, says when the agent changed


def test_the_plant_file_and_the_fmu_bytes_are_parts(tmp_path):
    fmu = tmp_path / "cartpole.fmu"
    fmu.write_bytes((fp.BENCHMARK_DIR.parent / "fmus" / "build" / "cartpole.fmu").read_bytes())
    plant = yaml.safe_load(CARTPOLE_PLANT.read_text())
    plant["plant"]["fmu"] = str(fmu)
    plant_file = tmp_path / "plant.yaml"
    plant_file.write_text(yaml.safe_dump(plant))
    scenario = write_scenario(tmp_path / "s.yaml", plant=str(plant_file))

    def changes() -> list[str]:
        now = fp.fingerprint_of(load_scenario(scenario))
        return now.changes_from({"fingerprint": first.to_json(), "scenario": first.scenario})

    first = fp.fingerprint_of(load_scenario(scenario))
    plant_file.write_text("# a comment\n" + plant_file.read_text())
    assert changes() == []
    with fmu.open("ab") as f:
        f.write(b"\0")
    assert changes() == ["FMU"]
    fmu.write_bytes(fmu.read_bytes()[:-1])
    plant["task"]["episode_steps"] += 1
    plant_file.write_text(yaml.safe_dump(plant))
    assert changes() == ["plant file"]


def test_the_harness_parts(tmp_path):
    scenario = load_scenario(write_scenario(tmp_path / "s.yaml"))
    now = fp.fingerprint_of(scenario)
    stored = now.to_json()
    stored["parts"] = dict(stored["parts"], harness_version="0.0.1", harness_sources="0" * 64)
    assert now.changes_from({"fingerprint": stored, "scenario": now.scenario}) == [
        "harness sources",
        f"harness version (0.0.1 -> {now.parts['harness_version']})",
    ]
    older = {"fingerprint": "249ac3a86a", "scenario": now.scenario}  # a 10-digit hash
    assert "older harness" in now.changes_from(older)[0]
    files = {p.relative_to(fp.BENCHMARK_DIR).as_posix() for p in fp.harness_source_files()}
    assert {
        "run/training.py",
        "run/episode.py",
        "report/metrics.py",
        "plants/a1/a1.xml",
        "plants/fmu_loop.c",
        "plants/fmu_model.py",
        "safety/lmi_design.py",
    } <= files
    assert not files & {"run/runner.py", "report/tables.py", "cli.py", "perf/__main__.py"}
    for name in fp.NOT_NUMERIC:  # a renamed file must not fall silently in or out
        assert (fp.BENCHMARK_DIR / name).exists(), name


def test_a_built_in_agent_covers_the_agents_files_it_imports():
    def names(agent: str) -> set[str]:
        return {p.name for p in fp.agent_source_files(resolve_agent_class(agent))}

    assert names("lmi") == {"lmi.py", "api.py"}
    assert names("drl") == {
        "drl.py",
        "api.py",
        "ddpg_agent.py",
        "ddpg.py",
        "phyn.py",
        "initialisation.py",
    }
    assert {"phydrl.py", "known_critic.py", "phyn.py"} <= names("phydrl")
    assert {"mbdrl.py", "drl.py", "phydrl.py"} <= names("mbdrl")


def test_the_sb3_agents_source_covers_the_modules_it_imports():
    pytest.importorskip("stable_baselines3")
    files = {p.name for p in fp.agent_source_files(resolve_agent_class("sb3"))}
    assert {"sb3_agent.py", "sb3_loops.py", "sb3_model.py", "api.py", "saved.py"} <= files


def test_the_default_run_folder_follows_the_fingerprint(tmp_path):
    path = write_scenario(tmp_path / "s.yaml")
    first = default_run_dir(load_scenario(path), fp.fingerprint_of(load_scenario(path)))
    again = default_run_dir(load_scenario(path), fp.fingerprint_of(load_scenario(path)))
    assert again == first and first.parent.name == "tiny_cartpole"
    assert first.name == f"full-{fp.fingerprint_of(load_scenario(path)).short}"
    write_scenario(path, seeds=[1])
    assert default_run_dir(load_scenario(path), fp.fingerprint_of(load_scenario(path))) != first


def test_an_ssp_plants_fingerprint_covers_each_component_fmu(tmp_path):
    """A rebuilt component FMU of a bare .ssd (here: the motor's zip gets a comment, its
    model unchanged) changes the simulator part; the untouched copy hashes as before."""
    import shutil
    import zipfile

    root = Path(__file__).resolve().parents[1]
    (tmp_path / "plant").mkdir()
    ssd = tmp_path / "plant" / "cartpole_motor.ssd"
    text = (root / "benchmark" / "plants" / "cartpole_motor" / "cartpole_motor.ssd").read_text()
    ssd.write_text(text.replace("../../../fmus/build/", "../fmus/"))
    (tmp_path / "fmus").mkdir()
    for name in ("dcmotor.fmu", "cartpole.fmu"):
        shutil.copy(root / "fmus" / "build" / name, tmp_path / "fmus" / name)
    before = fp._simulator_hash("ssp", ssd)
    assert fp._simulator_hash("ssp", ssd) == before
    with zipfile.ZipFile(tmp_path / "fmus" / "dcmotor.fmu", "a") as archive:
        archive.comment = b"rebuilt"
    assert fp._simulator_hash("ssp", ssd) != before


def test_a_wrapper_agents_part_covers_the_inner_agent_its_options_name(tmp_path, monkeypatch):
    """simplex around a plug-in: editing the plug-in, named only in simplex's options,
    changes simplex's part; its default fallback (lmi, named nowhere) is covered too."""
    module = tmp_path / "plugins" / "fingerprint_inner_agent.py"
    module.parent.mkdir()
    module.write_text(PLUGIN.format(version="", default=1.0))
    monkeypatch.syspath_prepend(str(module.parent))
    inner = {"agent": "fingerprint_inner_agent:GainAgent", "options": {}}
    agent = {"agent": "simplex", "label": "guarded", "options": {"inner": inner}}
    scenario = write_scenario(tmp_path / "s.yaml", agents=[agent])
    files = fp._wrapped_agent_files(agent["options"])
    assert module.resolve() in {f.resolve() for f in files}
    assert (Path(fp.BENCHMARK_DIR).parent / "agents" / "lmi.py").resolve() in {
        f.resolve() for f in files
    }
    before = fp.fingerprint_of(load_scenario(scenario)).parts["agents"]["guarded"]
    module.write_text(PLUGIN.format(version="", default=0.5))
    after = fp.fingerprint_of(load_scenario(scenario)).parts["agents"]["guarded"]
    assert after != before


PACKAGE_AGENT = '''
"""A plug-in agent of a package, whose gain is a constant of a helper module."""

import numpy as np

from agents.api import Agent, AgentContext
from {helper} import FACTOR


class PropAgent(Agent):
    trains = False

    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)
        self.gain = FACTOR * context.design.F
        self.low, self.high = context.action_space.low, context.action_space.high

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        return np.clip(self.gain @ observation, self.low, self.high)
'''


def write_package(root: Path, package: str, helper: str, factor: float) -> Path:
    """``<root>/<package>/`` with ``prop.py`` (the agent, importing ``FACTOR`` as
    ``from <helper> import FACTOR``) and ``gains.py``; returns ``gains.py``."""
    folder = root / package
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "__init__.py").write_text("")
    (folder / "prop.py").write_text(PACKAGE_AGENT.format(helper=helper))
    gains = folder / "gains.py"
    gains.write_text(f"FACTOR = {factor}\n")
    return gains


def forget(package: str, monkeypatch) -> None:
    """Drop the package's modules, as a new command imports them afresh."""
    for name in [n for n in sys.modules if n == package or n.startswith(package + ".")]:
        monkeypatch.delitem(sys.modules, name)


def test_a_plugins_helper_module_is_part_of_its_source(tmp_path, monkeypatch):
    """An agent in ``fpkg/prop.py`` takes its gain from ``fpkg/gains.py``: a new FACTOR
    is a new fingerprint, so the default run folder is another one and the cell runs
    again (it ran 0 and was "already done" when only ``agents`` imports were followed)."""
    gains = write_package(tmp_path / "plugins", "fpkg", "fpkg.gains", 1.0)
    monkeypatch.syspath_prepend(str(tmp_path / "plugins"))
    monkeypatch.setenv("PHYDRL_BENCH_RESULTS", str(tmp_path / "results"))
    agent = {"agent": "fpkg.prop:PropAgent", "label": "mine"}
    scenario = write_scenario(tmp_path / "s.yaml", agents=[agent])
    files = fp.agent_source_files(resolve_agent_class(agent["agent"]))
    assert {p.name for p in files} == {"prop.py", "gains.py", "api.py"}  # api: agents.api

    def run_default():
        return run_scenario(
            load_scenario(scenario, "smoke"), workers=1, show_progress=False, build_tables=False
        )

    first = run_default()
    assert first.ran == ["mine__seed0"]
    before = snapshot(first.store.root)
    gains.write_text("FACTOR = 0.0\n")
    forget("fpkg", monkeypatch)
    second = run_default()
    assert second.ran == ["mine__seed0"] and second.skipped == []
    assert second.store.root != first.store.root
    assert snapshot(first.store.root) == before
    with pytest.raises(UserInputError) as caught:  # and into the first folder: refused
        run(scenario, first.store.root)
    assert "agent 'mine' source" in str(caught.value)


def test_a_plugins_relative_imports_are_followed(tmp_path, monkeypatch):
    """``from .gains import FACTOR`` and ``from . import gains``, and a helper module beside
    a plug-in module (no package): each is part of the agent's source."""
    root = tmp_path.resolve() / "plugins"
    monkeypatch.syspath_prepend(str(root))
    write_package(root, "frel", ".gains", 1.0)
    write_package(root, "fdot", ".", 1.0)
    (root / "fdot" / "prop.py").write_text(
        PACKAGE_AGENT.format(helper=".")
        .replace("FACTOR * ", "gains.FACTOR * ")
        .replace("from . import FACTOR", "from . import gains")
    )
    (root / "fside_gains.py").write_text("FACTOR = 1.0\n")
    (root / "fside_agent.py").write_text(PACKAGE_AGENT.format(helper="fside_gains"))

    def names(reference: str) -> set[str]:
        files = fp.agent_source_files(resolve_agent_class(reference))
        return {p.relative_to(root).as_posix() for p in files if p.is_relative_to(root)}

    assert names("frel.prop:PropAgent") == {"frel/prop.py", "frel/gains.py"}
    assert names("fdot.prop:PropAgent") == {"fdot/prop.py", "fdot/gains.py", "fdot/__init__.py"}
    assert names("fside_agent:PropAgent") == {"fside_agent.py", "fside_gains.py"}


LOADED_BY_A_CELL = """
import json, sys
import benchmark.run.evaluation, benchmark.run.training
from agents.registry import BUILT_IN, resolve_agent_class
from benchmark.plants.bundle import adapters
for name in BUILT_IN:
    try:
        resolve_agent_class(name)
    except Exception:  # an agent of an extra that is not installed
        pass
adapters()
print(json.dumps({
    name: module.__file__ for name, module in sys.modules.items()
    if name.split(".")[0] == "benchmark" and getattr(module, "__file__", None)
}))
"""

NOT_HASHED_BUT_LOADED = {
    "catalog.py": "finds scenario and plant files by name; the files found are parts",
    "errors.py": "the exception classes",
}
"""The reviewed allow-list: files of ``benchmark`` that a cell loads (training,
evaluation, the agents, the plant adapters) and that ``harness_sources`` leaves out,
each with why it cannot change a number."""


def test_every_harness_module_a_cell_loads_is_hashed_or_reviewed():
    """A fresh interpreter imports training and evaluation (and every built-in agent and
    plant adapter): each ``benchmark`` module it loads is in ``harness_sources`` or on the
    allow-list above. Adding e.g. ``run/evaluation.py`` to NOT_NUMERIC fails here."""
    import json
    import subprocess

    root = fp.BENCHMARK_DIR.parent
    out = subprocess.run(
        [sys.executable, "-c", LOADED_BY_A_CELL],
        cwd=root,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    loaded = {
        Path(file).resolve().relative_to(fp.BENCHMARK_DIR).as_posix()
        for file in json.loads(out).values()
    }
    hashed = {p.relative_to(fp.BENCHMARK_DIR).as_posix() for p in fp.harness_source_files()}
    assert {"run/training.py", "run/evaluation.py", "run/episode.py"} <= loaded
    assert sorted(loaded - hashed - set(NOT_HASHED_BUT_LOADED)) == []
    assert set(NOT_HASHED_BUT_LOADED) <= loaded - hashed  # no stale entry
