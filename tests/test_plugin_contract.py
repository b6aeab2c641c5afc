"""What the harness holds a plug-in agent to, so that one nobody here wrote gets numbers
as right as the bundled agents' or a clear failure: a context it cannot change, its
actions copied and real, its best weights checked to survive save and load, the global
generators seeded per cell, non-finite update figures counted, an abstract class refused.

The plug-ins are defined here, on the tiny scenario's smoke budget with one seed.
"""

from __future__ import annotations

import json
import random
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
import yaml

from agents.api import Agent, AgentContext, Option
from agents.registry import make_agent, resolve_agent_class
from benchmark.errors import ActionDtypeError, UserInputError
from benchmark.run.checks import preflight
from benchmark.run.scenario import Scenario, load_scenario, scenario_design
from benchmark.run.training import (
    Cell,
    CellResult,
    agent_context,
    run_cell,
    training_condition_env,
)
from benchmark.safety.design import SafetyDesign

TINY = Path(__file__).resolve().parent / "data" / "tiny_cartpole.yaml"


class GainAgent(Agent):
    """``clip(gain · F s)``; ``gain`` 1 unless a subclass learns it."""

    name = "gain"
    trains = False

    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)
        self.F = np.array(context.design.F)
        self.gain = 1.0
        self.low, self.high = context.action_space.low, context.action_space.high

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        return np.clip(self.gain * self.F @ observation, self.low, self.high)


class ChangesContext(GainAgent):
    """Scales one array of its context in place, as a plug-in normalising what it is
    handed would."""

    name = "changes_context"

    @classmethod
    def option_schema(cls, context: AgentContext) -> dict[str, Option]:
        return {"what": Option("F", (str,), "the array changed", choices=tuple(WHERE))}

    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)
        array = WHERE[self.options["what"]](context)
        array *= 0.5


WHERE = {
    "F": lambda c: c.design.F,
    "P": lambda c: c.design.P,
    "A": lambda c: c.design.model.A,
    "safety_high": lambda c: c.task.safety_high,
    "action_high": lambda c: c.action_space.high,
    "spec_action_high": lambda c: c.spec.action_high,
    "observation_low": lambda c: c.observation_space.low,
}


class ReusedBuffer(GainAgent):
    """Returns one output array, overwritten by every ``act``."""

    name = "reused_buffer"

    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)
        self.out = np.zeros(len(self.F))

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        self.out[:] = super().act(observation, explore)
        return self.out


class Unreal(GainAgent):
    """Actions of the dtype its option names: complex, or strings of the numbers."""

    name = "unreal"

    @classmethod
    def option_schema(cls, context: AgentContext) -> dict[str, Option]:
        return {"kind": Option("complex", (str,), "the dtype", choices=("complex", "str"))}

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        action = super().act(observation, explore)
        if self.options["kind"] == "complex":
            return action + 1j
        return action.astype(str)


class UnrealBatch(GainAgent):
    """Its own ``act_batch``, of complex actions."""

    name = "unreal_batch"

    def act_batch(
        self, observations: np.ndarray, explore: bool, slots: np.ndarray | None = None
    ) -> np.ndarray:
        return np.stack([self.act(o, explore) for o in observations]) + 1j


class GlobalDraws(GainAgent):
    """Acts with noise from Python's, NumPy's and torch's global generators."""

    name = "global_draws"

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        noise = np.random.normal(0.0, 1.0, len(self.F)) + random.gauss(0.0, 1.0)  # noqa: NPY002
        noise += torch.randn(len(self.F), dtype=torch.float64).numpy()
        return np.clip(self.F @ observation + noise, self.low, self.high)


class Learner(GainAgent):
    """Learns its gain: 0 at first, 1 after ten updates; its save and load carry it."""

    name = "learner"
    trains = True

    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)
        self.gain, self.updates = 0.0, 0

    def update(self) -> dict[str, float]:
        self.updates += 1
        self.gain = float(self.updates >= 10)
        return {}

    def save(self, path: Path) -> None:
        Path(path).write_text(json.dumps({"gain": self.gain, "updates": self.updates}))

    def load(self, path: Path) -> None:
        saved = json.loads(Path(path).read_text())
        self.gain, self.updates = saved["gain"], saved["updates"]


class LoadsNothing(Learner):
    """Its ``load`` restores nothing."""

    name = "loads_nothing"

    def load(self, path: Path) -> None:
        json.loads(Path(path).read_text())


class DefaultSave(Learner):
    """Learns, with the base class's ``save`` and ``load`` (name and options only)."""

    name = "default_save"
    save = Agent.save
    load = Agent.load


class NanLoss(Learner):
    """Every update returns a NaN loss (and no count of its own)."""

    name = "nan_loss"

    def update(self) -> dict[str, float]:
        super().update()
        return {"critic": float("nan")}


class LateComplex(Learner):
    """Learns as :class:`Learner`; once its gain is learned, its exploring actions (the
    training's) are complex."""

    name = "late_complex"

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        action = super().act(observation, explore)
        return action + 1j if explore and self.updates >= 10 else action


class Abstract(Agent):
    """No ``act``."""

    name = "abstract"


def ref(cls: type) -> str:
    return f"{__name__}:{cls.__name__}"


def scenario_with(tmp_path: Path, agent: dict, best: bool = False) -> tuple[Scenario, SafetyDesign]:
    """The tiny scenario with ``lmi`` and ``agent`` (label ``plugin``), smoke budget;
    ``best``: best weights selected for ``agent`` after every training episode of 50
    steps."""
    data = yaml.safe_load(TINY.read_text())
    data["agents"] = [{"agent": "lmi"}, {**agent, "label": "plugin"}]
    if best:
        data["train"]["episode_steps"] = 50
        data["evaluation"]["best_weights"] = {
            "agents": ["plugin"],
            "every_episodes": 1,
            "score": {"position": "x", "angle": "theta", "length": 0.64},
        }
    path = tmp_path / "contract.yaml"
    path.write_text(yaml.safe_dump(data))
    scenario = load_scenario(path, "smoke")
    return scenario, scenario_design(scenario)


def run_plugin(scenario: Scenario, design: SafetyDesign, seed: int = 0) -> CellResult:
    return run_cell(scenario, design, Cell(1, scenario.file.agents[1], seed))


def built(scenario: Scenario, design: SafetyDesign) -> tuple[Agent, np.ndarray]:
    """The plug-in as a cell builds it, and three observations of its training env."""
    env = training_condition_env(scenario)
    try:
        observation, _ = env.reset(seed=0)
        entry = scenario.file.agents[1]
        agent = make_agent(entry.agent, agent_context(env, design, entry, 0, 1))
    finally:
        env.close()
    return agent, np.stack([0.01 * observation, 0.02 * observation, -0.01 * observation])


def numbers(rows: list[dict]) -> pd.DataFrame:
    """Rows in a comparable order (NaN equal to NaN)."""
    order = ["condition", "step", "kind", "episode"]
    return pd.DataFrame(rows).sort_values(order).reset_index(drop=True)


@pytest.mark.parametrize("what", sorted(WHERE))
def test_an_agent_changing_its_context_in_place_fails_and_changes_nothing(tmp_path, what):
    scenario, design = scenario_with(
        tmp_path, {"agent": ref(ChangesContext), "options": {"what": what}}
    )
    before = json.dumps(design.to_json(), sort_keys=True)
    env = training_condition_env(scenario)
    try:
        env.reset(seed=0)
        spaces = [env.action_space.high.copy(), env.observation_space.low.copy()]
        task = env.task.safety_high.copy()
    finally:
        env.close()
    with pytest.raises(ValueError, match="read-only"):
        run_plugin(scenario, design)
    assert json.dumps(design.to_json(), sort_keys=True) == before
    assert np.array_equal(scenario.plant.spec.action_high, spaces[0])
    env = training_condition_env(scenario)
    try:
        env.reset(seed=0)
        assert np.array_equal(env.action_space.high, spaces[0])
        assert np.array_equal(env.observation_space.low, spaces[1])
        assert np.array_equal(env.task.safety_high, task)
    finally:
        env.close()


def test_the_default_act_batch_copies_each_action(tmp_path):
    scenario, design = scenario_with(tmp_path, {"agent": ref(ReusedBuffer)})
    agent, observations = built(scenario, design)
    expected = np.stack([agent.act(o, False).copy() for o in observations])
    assert len(np.unique(expected, axis=0)) == 3
    assert np.array_equal(agent.act_batch(observations, explore=False), expected)


@pytest.mark.parametrize("kind", ["complex", "str"])
def test_the_default_act_batch_refuses_actions_that_are_not_real(tmp_path, kind):
    scenario, design = scenario_with(tmp_path, {"agent": ref(Unreal), "options": {"kind": kind}})
    agent, observations = built(scenario, design)
    with pytest.raises(TypeError, match="act returned an action of dtype"):
        agent.act_batch(observations, explore=False)


def test_a_cell_refuses_complex_actions_of_an_agents_own_act_batch(tmp_path):
    scenario, design = scenario_with(tmp_path, {"agent": ref(UnrealBatch)})
    with pytest.raises(TypeError, match="act_batch returned an action of dtype complex128"):
        run_plugin(scenario, design)


@pytest.mark.parametrize("kind", ["complex", "str"])
def test_actions_that_are_not_real_from_the_first_are_refused_before_any_work(tmp_path, kind):
    scenario, _ = scenario_with(tmp_path, {"agent": ref(Unreal), "options": {"kind": kind}})
    with pytest.raises(UserInputError) as caught:
        preflight(scenario)
    dtype = "complex128" if kind == "complex" else "<U"
    assert caught.value.field == "agents.1"
    assert caught.value.found.startswith(f"act returning dtype {dtype}")
    assert caught.value.expected == "real numbers (an integer or floating dtype)"


def test_a_training_action_that_turns_complex_fails_the_cell_before_the_plant_sees_it(tmp_path):
    scenario, design = scenario_with(tmp_path, {"agent": ref(LateComplex)})
    preflight(scenario)  # its first actions are real
    with pytest.raises(ActionDtypeError) as caught:
        run_plugin(scenario, design)
    assert str(caught.value).startswith(
        f"agent 'plugin' ({ref(LateComplex)}): act returned an action of dtype complex128"
    )


def test_an_agent_drawing_from_the_global_generators_repeats_with_its_seed(tmp_path):
    scenario, design = scenario_with(tmp_path, {"agent": ref(GlobalDraws)})
    runs, put_back = [], []
    for disturbance in (1, 2):
        random.seed(disturbance)
        np.random.seed(disturbance)  # noqa: NPY002
        torch.manual_seed(disturbance)
        state = np.random.get_state()[1].copy()  # noqa: NPY002
        runs.append(numbers(run_plugin(scenario, design).rows))
        put_back.append(np.array_equal(np.random.get_state()[1], state))  # noqa: NPY002
    assert runs[0].equals(runs[1])
    assert put_back == [True, True]
    other = numbers(run_plugin(scenario, design, seed=1).rows)
    assert not other["return"].equals(runs[0]["return"])


@pytest.mark.parametrize(
    ("cls", "reason"),
    [(LoadsNothing, "do not round-trip"), (DefaultSave, "default save and load")],
)
def test_best_weights_of_an_agent_whose_save_and_load_lose_them_fail_the_cell(
    tmp_path, cls, reason
):
    scenario, design = scenario_with(tmp_path, {"agent": ref(cls)}, best=True)
    with pytest.raises(RuntimeError, match=reason):
        run_plugin(scenario, design)


def test_an_update_returning_a_non_finite_figure_is_a_numerical_failure(tmp_path):
    scenario, design = scenario_with(tmp_path, {"agent": ref(NanLoss)})
    meta = run_plugin(scenario, design).meta
    assert meta["train_steps"] == 200
    assert meta["nonfinite_actions"] == {"training": 0, "evaluation": 0}
    assert meta["numerical_failures"] == 200  # one update after every training step


def test_an_abstract_agent_class_is_refused_naming_it_and_its_missing_methods(tmp_path):
    with pytest.raises(UserInputError) as caught:
        resolve_agent_class(ref(Abstract))
    assert caught.value.found == ref(Abstract)
    assert "does not implement act" in str(caught.value)
    with pytest.raises(UserInputError) as caught:
        scenario_with(tmp_path, {"agent": ref(Abstract)})
    assert caught.value.field == "agents.1.agent"
    assert ref(Abstract) in str(caught.value) and "does not implement act" in str(caught.value)
