"""A plant's knowledge (network features, symmetry, learning-agent defaults) is named by
its plant file's ``knowledge``, never looked up by the plant's name: a copy of the
bundled cart-pole's file under another name gets the cart-pole's knowledge by saying so,
the generic one by saying that, and the run's manifest and tables name what each learning
agent had. The expected features are written out by hand from the plant file's bounds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from agents.api import AgentContext
from agents.registry import make_agent
from benchmark.env.plant_env import PlantEnv
from benchmark.plants.bundle import knowledge_names, plant_knowledge
from benchmark.plants.plant_file import load_plant_definition
from benchmark.run.fingerprint import fingerprint_of
from benchmark.run.runner import agent_knowledge, run_scenario
from benchmark.run.scenario import load_scenario
from benchmark.run_store import RunStore
from benchmark.safety.plant_design import design_for

ROOT = Path(__file__).resolve().parent.parent
CARTPOLE_FILE = ROOT / "benchmark" / "plants" / "cartpole" / "plant.yaml"
AUTHORS_FILE = ROOT / "scenarios" / "plants" / "cartpole_authors.yaml"
TINY = ROOT / "tests" / "data" / "tiny_cartpole.yaml"
SMALL = {"buffer_capacity": 1000}
# A state error [x, ẋ, θ, θ̇] near the upright and one with the pole turned over.
ERRORS = np.array([[0.3, -1.0, 0.2, 2.0], [-0.5, 4.0, 3.0, -8.0]])


def copied_plant(folder: Path, knowledge: str | None, name: str = "my_cartpole") -> Path:
    """The bundled cart-pole's plant file as ``name``, with ``knowledge`` (None: none)."""
    data = yaml.safe_load(CARTPOLE_FILE.read_text())
    data["name"] = name
    data["plant"]["fmu"] = str(ROOT / "fmus" / "build" / "cartpole.fmu")
    data.pop("knowledge")
    if knowledge is not None:
        data["knowledge"] = knowledge
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def phydrl_on(plant: str | Path):
    """A ``phydrl`` agent with its defaults on the plant, and its environment."""
    env = PlantEnv(load_plant_definition(plant), {"beta_disturbance": {}})
    env.reset(seed=0)
    design = design_for(env.definition, env.plant)
    context = AgentContext.for_env(env, design, np.random.default_rng(0), SMALL)
    return make_agent("phydrl", context), env


def test_a_copy_under_another_name_with_knowledge_cartpole_gets_the_cartpoles(tmp_path):
    copy, copy_env = phydrl_on(copied_plant(tmp_path, "cartpole"))
    bundled, bundled_env = phydrl_on("cartpole")
    try:
        x, x_dot, theta, theta_dot = ERRORS.T  # bounds ±5 m, ±20 m/s, ±40 rad/s (plant.yaml)
        by_hand = np.stack([x / 5, x_dot / 20, np.sin(theta), np.cos(theta), theta_dot / 40], 1)
        np.testing.assert_allclose(copy.knowledge.features(ERRORS), by_hand, rtol=1e-6)
        assert copy.knowledge.features(ERRORS).tobytes() == (
            bundled.knowledge.features(ERRORS).tobytes()
        )
        assert copy.knowledge.odd_symmetric and copy.options["symmetry"]
        assert copy.options["actor_hidden"] == [64, 64] == copy.options["critic_hidden"]
        # 64-wide PhyN with the symmetry cuts: the actor keeps 8 of the 20 degree-2
        # monomials of the five features, the critic 17 of 27 of [features, a].
        actor = 8 * 64 + 64 * 64 + 64 * 1
        critic = (17 * 64 + 64) + (64 * 64 + 64) + (64 + 1)
        assert copy.parameter_count() == actor + critic == bundled.parameter_count()
    finally:
        copy_env.close()
        bundled_env.close()


def test_knowledge_generic_is_the_generic_knowledge(tmp_path):
    agent, env = phydrl_on(copied_plant(tmp_path, "generic", name="cartpole"))
    try:
        # The plant file's name is the bundled plant's: it chooses nothing.
        np.testing.assert_allclose(
            agent.knowledge.features(ERRORS), ERRORS / [5.0, 20.0, 3.2, 40.0], rtol=1e-6
        )
        assert not agent.knowledge.odd_symmetric and not agent.options["symmetry"]
        assert agent.options["actor_hidden"] == [128, 128]
    finally:
        env.close()


def test_cartpole_authors_has_the_cartpoles_features_without_its_symmetry():
    """The authors' failure limit θ̇ > 15 is one-sided: the optimal critic of their task
    is not even, so the cart-pole's symmetry cuts would be wrong there."""
    definition = load_plant_definition(AUTHORS_FILE)
    assert definition.spec.knowledge == "cartpole"
    env = PlantEnv(definition)
    try:
        knowledge = plant_knowledge(env.plant_spec, env.task, env.observation_space)
    finally:
        env.close()
    x, x_dot, theta, theta_dot = ERRORS.T
    by_hand = np.stack([x / 5, x_dot / 20, np.sin(theta), np.cos(theta), theta_dot / 40], 1)
    np.testing.assert_allclose(knowledge.features(ERRORS), by_hand, rtol=1e-6)
    assert not knowledge.odd_symmetric
    assert knowledge.rationale.startswith("task.failure_box of theta_dot is [-inf, 15]")


@pytest.mark.parametrize(
    "path",
    [
        *sorted((ROOT / "benchmark" / "plants").glob("*/plant.yaml")),
        *sorted((ROOT / "scenarios" / "plants").glob("*.yaml")),
        *sorted((ROOT / "scenarios" / "trials").glob("*plant*.yaml")),
    ],
    ids=lambda p: str(p.relative_to(ROOT)),
)
def test_every_shipped_plant_file_names_its_knowledge(path):
    assert yaml.safe_load(path.read_text())["knowledge"] in knowledge_names()
    assert (
        load_plant_definition(path).spec.knowledge == yaml.safe_load(path.read_text())["knowledge"]
    )


def test_the_fingerprint_changes_with_the_knowledge(tmp_path):
    """A run with other knowledge is another run: its folder is not resumed."""
    data = yaml.safe_load(TINY.read_text())
    data["plant"] = str(copied_plant(tmp_path, "cartpole"))
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(data))
    cartpole = fingerprint_of(load_scenario(tmp_path / "s.yaml"))
    copied_plant(tmp_path, "generic")
    generic = fingerprint_of(load_scenario(tmp_path / "s.yaml"))
    assert cartpole.digest != generic.digest
    stored = {"fingerprint": cartpole.to_json(), "scenario": cartpole.scenario}
    assert generic.changes_from(stored) == ["plant file"]


def test_the_manifest_and_the_tables_name_each_learning_agents_knowledge(tmp_path):
    data = yaml.safe_load(TINY.read_text())
    data["plant"] = str(copied_plant(tmp_path, "cartpole", name="renamed"))
    data["agents"] = [{"agent": "drl"}, {"agent": "lmi"}]
    data["budget"]["smoke"].update(total_steps=100, eval_interval=100)
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(data))
    run = run_scenario(
        load_scenario(tmp_path / "s.yaml", "smoke"),
        workers=1,
        run_dir=tmp_path / "run",
        show_progress=False,
    )
    assert RunStore(run.store.root).manifest()["knowledge"] == {"drl": "cartpole"}
    note = (
        "plant knowledge (the learning agents' features, symmetry and defaults): cartpole for drl"
    )
    assert note in (run.store.root / "table.md").read_text()
    assert note in (run.store.root / "table.tex").read_text()


def test_a_wrapper_has_the_knowledge_of_the_agents_it_wraps(tmp_path):
    data = yaml.safe_load(TINY.read_text())
    data["agents"] = [{"agent": "simplex", "label": "safe"}, {"agent": "simplex"}, {"agent": "lmi"}]
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(data))
    scenario = load_scenario(tmp_path / "s.yaml")
    checked = {  # the options as checked: each agent spec with its inner options
        "safe": {"inner": {"agent": "drl", "options": {}}, "fallback": {"agent": "lmi"}},
        "simplex": {"inner": {"agent": "lmi", "options": {}}, "fallback": {"agent": "lmi"}},
        "lmi": {"residual_gain": True},
    }
    assert agent_knowledge(scenario, checked) == {"safe": "cartpole"}
