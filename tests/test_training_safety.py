"""Safety during training, counted by hand: a cell trained on a scripted plant, whose
every violation, fall and plant failure is known in advance, records exactly the counts
worked out below at each checkpoint, and the table publishes them.

The plant (on the cart-pole's interface) ignores the action and sets the state from the
number of steps it has taken since it was opened (``k``, 0-based, across episodes):
``x = 1.0`` (outside the safety box |x| ≤ 0.9, inside the failure box 2.4) at
``k = 2, 16, 17, 22``; ``x = 3.0`` (a fall) at ``k = 8``; a plant failure at ``k = 15``;
``x = 0`` otherwise. Training episodes last at most 5 steps; checkpoints at 0, 12, 24.

Ending episodes on a violation (``terminate_on_violation: true``), the episodes are
k = 0-2 (violation), 3-7 (truncated), 8 (fall), 9-13 (truncated; the checkpoint at 12
falls inside it), 14-15 (plant failure), 16 (violation), 17 (violation), 18-22
(violation at the last step: terminated and truncated at once), 23 (unfinished):

* at 12: 3 ended, violating steps k = 2, 8 (2), ended by a violation 2, falls 1;
* at 24: 8 ended, violating steps 2, 8, 15 (a failed step counts), 16, 17, 22 (6),
  ended by a violation 6 (all but the two truncated ones), falls 1, plant failures 1.

Without ending on a violation: 0-4 (truncated), 5-8 (fall), 9-13 (truncated), 14-15
(plant failure), 16-20 (truncated), 21-23 (unfinished):

* at 12: 2 ended, violating steps 2, ended by a violation 1 (the fall), falls 1;
* at 24: 5 ended, violating steps 6, ended by a violation 2, falls 1, plant failures 1.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml

import benchmark.env.batched_env as batched_env
from benchmark.errors import PlantFailure
from benchmark.plants.batched import PlantBatch
from benchmark.plants.interface import Plant, PlantSpec
from benchmark.plants.plant_file import load_plant_definition
from benchmark.report import legacy
from benchmark.report.metrics import AGENT_TRAINING_COUNTS, training_safety
from benchmark.report.run_tables import run_tables
from benchmark.run.scenario import load_scenario, scenario_design
from benchmark.run.training import Cell, run_cell
from benchmark.run_store import RunStore

VIOLATING_X = {2: 1.0, 16: -1.0, 17: 1.0, 22: 1.0, 8: 3.0}
PLANT_FAILURE_AT = 15

# (step, violation_steps, violation_episodes, falls, plant_failures, episodes)
EXPECTED = {
    True: [(0, 0, 0, 0, 0, 0), (12, 2, 2, 1, 0, 3), (24, 6, 6, 1, 1, 8)],
    False: [(0, 0, 0, 0, 0, 0), (12, 2, 1, 1, 0, 2), (24, 6, 2, 1, 1, 5)],
}
COUNTS = ("step", "violation_steps", "violation_episodes", "falls", "plant_failures", "episodes")


class ScriptedPlant:
    """The module docstring's plant; ``scripted=False``: always at the set point."""

    def __init__(self, spec: PlantSpec, scripted: bool) -> None:
        self.spec, self.scripted = spec, scripted
        self.steps = 0
        self._state = np.zeros(spec.n_state)

    def parameters(self) -> dict[str, float]:
        return {}

    def set_parameters(self, values) -> None:
        assert not values

    def reset(self, state: np.ndarray | None = None) -> np.ndarray:
        self._state[:] = 0.0 if state is None else state
        return self._state

    def step(self, action: np.ndarray, disturbance: np.ndarray | None = None) -> np.ndarray:
        k, self.steps = self.steps, self.steps + 1
        if self.scripted and k == PLANT_FAILURE_AT:
            raise PlantFailure(f"scripted failure at step {k}")
        self._state[:] = 0.0
        self._state[0] = VIOLATING_X.get(k, 0.0) if self.scripted else 0.0
        return self._state

    def close(self) -> None:
        pass


def test_the_fake_follows_the_plant_protocol():
    assert isinstance(ScriptedPlant(load_plant_definition("cartpole").spec, True), Plant)


def scenario_file(tmp_path, terminate: bool):
    data = {
        "version": 1,
        "name": "scripted",
        "description": "A scripted plant's training counts",
        "plant": "cartpole",
        "agents": [{"agent": "tests.zero_learner:ZeroLearner", "label": "zero"}],
        "seeds": [0],
        "budget": {
            "total_steps": 24,
            "eval_interval": 12,
            "smoke": {"total_steps": 24, "eval_interval": 12},
        },
        "train": {"terminate_on_violation": terminate, "episode_steps": 5},
        "test": [{"name": "nominal"}],
        "evaluation": {"episodes": 1, "episode_steps": 3, "trajectories": 0},
    }
    path = tmp_path / "scripted.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("terminate", [True, False])
def test_training_counts_at_each_checkpoint_match_the_hand_count(tmp_path, monkeypatch, terminate):
    scenario = load_scenario(scenario_file(tmp_path, terminate))
    design = scenario_design(scenario)  # on the real FMU, before the plant is replaced
    opened: list[ScriptedPlant] = []

    def open_scripted(spec: PlantSpec, rng=None) -> Plant:
        opened.append(ScriptedPlant(spec, scripted=not opened))  # the first: training
        return opened[-1]

    monkeypatch.setattr(
        batched_env,
        "open_plant_batch",
        lambda spec, n: PlantBatch([open_scripted(spec) for _ in range(n)]),
    )
    cell = Cell(0, scenario.file.agents[0], 0)
    result = run_cell(scenario, design, cell)
    assert opened[0].steps == 24  # the training plant took exactly the budget
    curve = [tuple(point[name] for name in COUNTS) for point in result.meta["train_curve"]]
    assert curve == EXPECTED[terminate]
    final = dict(zip(COUNTS, EXPECTED[terminate][-1], strict=True))
    meta = result.meta
    assert (meta["train_violation_steps"], meta["train_violation_episodes"]) == (
        final["violation_steps"],
        final["violation_episodes"],
    )
    assert (meta["train_falls"], meta["train_plant_failures"], meta["train_episodes"]) == (
        final["falls"],
        final["plant_failures"],
        final["episodes"],
    )
    safety = training_safety(meta["train_curve"])
    assert {name: safety[f"train_{name}"] for name in COUNTS[1:]} == {
        name: float(final[name]) for name in COUNTS[1:]
    }
    # a learner without a safety mechanism of its own reports none of its counts
    assert all(np.isnan(safety[f"train_{name}"]) for name in AGENT_TRAINING_COUNTS)
    # and the table publishes them (one seed: the mean, no spread)
    store = RunStore(tmp_path / "run")
    store.write_manifest(scenario.resolved(), [0], tmp_path, {"safety_box": {}})
    store.write_design(design)
    store.write_cell(cell.key, result.rows, result.trajectories, meta, result.agent_state)
    run = run_tables(store)
    (row,) = run.table.to_dict("records")
    for name in COUNTS[1:]:
        assert row[f"train_{name}_mean"] == final[name], name
    points = run.training.sort_values("step")[list(COUNTS)].values.tolist()
    assert points == [list(p) for p in EXPECTED[terminate]]


def test_an_agent_that_does_not_train_has_no_training_counts():
    assert all(np.isnan(v) for v in training_safety([]).values())
    meta = {"agent": "lmi", "seed": 0, "train_steps": 0, "train_violation_steps": 0}
    assert legacy.training_points(meta) == []  # an older lmi cell: zeros, yet untrained
    old = {"train_steps": 100, "train_violation_steps": 4, "train_falls": 1}
    assert legacy.training_points(old) == [{"step": 100, "violation_steps": 4, "falls": 1}]
