"""The scenario file's schema (version 1): the pydantic models a scenario file
(``scenarios/<name>.yaml``) is validated against, and the manifest's ``scenario`` is
read back through.

The models check what a file says on its own (types, ranges, unique labels, seeds and
condition names). What needs the plant, the agents' registry or the metrics
(the plant's states and parameters, the variations against the plant's interface, the
agent names, ``report.compare``) is checked where the scenario is loaded,
:func:`benchmark.run.scenario.load_scenario`.
"""

from __future__ import annotations

import itertools
import math
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationInfo, field_validator, model_validator

from benchmark.config_file import MAX_EPISODE_STEPS, MAX_GRID_SIZE, FromList, Strict
from benchmark.env.variation_config import VariationConfig
from benchmark.plants.plant_file import FixedDesign


class AgentEntry(Strict):
    agent: str = Field(description="registry name (phydrl, drl, mbdrl, lmi) or module:Class")
    label: str | None = Field(None, description="name in tables (default: the agent name)")
    options: dict[str, Any] = {}
    resources: dict[str, Annotated[float, Field(ge=0, allow_inf_nan=False)]] = Field(
        {},
        description="what each cell of this agent reserves on the Ray executor: CPU and GPU "
        "counts, memory in bytes, custom resources of the nodes (CPU replaces "
        "--ray-cpus-per-cell); the local executor runs one cell per worker regardless",
    )

    @property
    def name(self) -> str:
        return self.label or self.agent


Seed = Annotated[int, Field(ge=0)]
"""A run seed (NumPy's generators take no negative seed)."""


def _distinct_seeds(seeds: list[int] | None) -> list[int] | None:
    """``seeds``, if none is repeated (a repeated seed names the same cell twice)."""
    if seeds is not None and len(set(seeds)) != len(seeds):
        repeated = sorted({seed for seed in seeds if seeds.count(seed) > 1})
        raise ValueError(f"distinct seeds (repeated: {repeated}): a seed names one cell")
    return seeds


def _unique(names: list[str], what: str, hint: str = "") -> None:
    """A ValueError where a name of ``names`` is repeated (``what`` they are)."""
    if len(set(names)) != len(names):
        raise ValueError(f"{what} must be unique, found {names}{hint}")


class Budget(Strict):
    total_steps: int = Field(ge=0, description="training steps per agent and seed")
    eval_interval: int = Field(gt=0, description="training steps between evaluations")
    seeds: list[Seed] | None = Field(
        None, min_length=1, description="overrides the scenario's seeds"
    )
    eval_episodes: int | None = Field(None, gt=0)
    grid_size: int | None = Field(None, gt=1, le=MAX_GRID_SIZE)

    _seeds = field_validator("seeds")(_distinct_seeds)


class BudgetSection(Budget):
    smoke: Budget


class TrainCondition(Strict):
    variations: VariationConfig = VariationConfig()
    terminate_on_violation: bool = True
    episode_steps: int | None = Field(None, gt=0, le=MAX_EPISODE_STEPS)


class TestCondition(Strict):
    name: str = Field(pattern=r"^[A-Za-z0-9_.+-]+$")
    variations: VariationConfig = VariationConfig()


MAX_TEST_GRID_CELLS = 10_000
"""The most cells of a ``test_grid`` (a longer list is most likely a typo)."""


class TestGrid(Strict):
    """A product of plant-parameter values as test conditions (``test_grid``).

    Cell names join, in the order of ``parameters``, each parameter's label (``labels``,
    else its name) followed by the value as Python writes the float (``repr``): friction
    0.3 and velocity_command -1.0 with labels ``mu`` and ``v`` give ``mu0.3_v-1.0``. The
    cells run in row-major order: the first parameter varies slowest.
    """

    parameters: dict[str, Annotated[list[float], Field(min_length=1)]] = Field(
        min_length=1,
        description="the grid's axes: each parameter's values (checked against the ranges "
        "of the plant file)",
    )
    labels: dict[str, Annotated[str, Field(pattern=r"^[A-Za-z][A-Za-z0-9]*$")]] = Field(
        {}, description="short names of parameters in the cells' names (default: the name)"
    )
    variations: VariationConfig = Field(
        VariationConfig(), description="the variations of every cell beside the grid's values"
    )
    every_checkpoint: bool = Field(
        False, description="evaluate the cells at every checkpoint (false: only at the last)"
    )

    @field_validator("parameters")
    @classmethod
    def _check_axes(cls, parameters: dict[str, list[float]]) -> dict[str, list[float]]:
        for name, values in parameters.items():
            if not all(math.isfinite(v) for v in values):
                raise ValueError(f"finite numbers for parameter {name!r} (found {values})")
        parameters = {name: [float(v) + 0.0 for v in values] for name, values in parameters.items()}
        for name, values in parameters.items():
            _unique([repr(v) for v in values], f"the values of {name!r}")
        cells = math.prod(len(values) for values in parameters.values())
        if cells > MAX_TEST_GRID_CELLS:
            sizes = " x ".join(str(len(v)) for v in parameters.values())
            raise ValueError(
                f"at most {MAX_TEST_GRID_CELLS} cells, found {cells} ({sizes}): a list "
                "pasted with the wrong step?"
            )
        return parameters

    @model_validator(mode="after")
    def _check_names(self) -> TestGrid:
        unknown = [name for name in self.labels if name not in self.parameters]
        if unknown:
            raise ValueError(f"labels of grid parameters {list(self.parameters)}, found {unknown}")
        _unique([self.labels.get(n, n) for n in self.parameters], "the axes' labels")
        fixed = [name for name in self.parameters if name in self.variations.parameters]
        if fixed:
            raise ValueError(f"{fixed} both a grid axis and in variations.parameters")
        _unique([c.name for c in self.conditions()], "grid cell names", " (set 'labels')")
        return self

    def conditions(self) -> list[TestCondition]:
        """The grid's cells as test conditions, named and ordered as the class says."""
        names = list(self.parameters)
        conditions = []
        for values in itertools.product(*self.parameters.values()):
            label = "_".join(
                f"{self.labels.get(n, n)}{float(v)!r}" for n, v in zip(names, values, strict=True)
            )
            cell = dict(zip(names, values, strict=True))
            variations = self.variations.model_copy(
                update={"parameters": {**self.variations.parameters, **cell}}
            )
            conditions.append(TestCondition(name=label, variations=variations))
        return conditions


class EnvelopeGrid(Strict):
    states: Annotated[tuple[str, str], FromList] = Field(
        description="the two states spanned by the grid"
    )
    size: int = Field(80, gt=1, le=MAX_GRID_SIZE, description="starts per axis")
    steps: int = Field(
        150, gt=0, description="rollout length per start (at most the evaluation's episode)"
    )
    every_checkpoint: bool = Field(
        True, description="grid at every checkpoint (false: only at the last)"
    )

    @field_validator("states", mode="before")
    @classmethod
    def _two_states(cls, states: Any) -> Any:
        if isinstance(states, list | tuple) and (len(states) != 2 or states[0] == states[1]):
            raise ValueError("two different states: the grid spans the plane of two states")
        return states


class CertifyOption(Strict):
    model: Literal["linear", "plant"] = Field(
        "linear", description="the model certified on (benchmark certify --model)"
    )
    budget_s: float = Field(300.0, gt=0, description="seconds per cell")
    budget_boxes: int | None = Field(
        None, gt=0, description="boxes bounded per cell, at most (benchmark certify --budget-boxes)"
    )


class PoleTipScore(Strict):
    """The authors' score of one step: ``exp(-decay · d)``, ``d`` the distance (m) of the
    pole's tip from its place at the set point, the tip at ``(p + length · sin θ,
    length · cos θ)`` for the position error ``p`` and the angle error ``θ``."""

    position: str = Field(description="the state of the cart's position")
    angle: str = Field(description="the state of the pole's angle (0 upright)")
    length: float = Field(gt=0, description="pole length (m)")
    decay: float = Field(5.0, gt=0, description="1/m")


class BestWeights(Strict):
    """The authors' ``_best`` weights: every ``every_episodes`` training episodes, one
    selection episode of the last weights from a random reset under the training
    condition, scored by the mean of :class:`PoleTipScore` over its steps; the moving
    average ``m ← smoothing · m + (1 − smoothing) · score`` (``m`` from 0) selects the
    weights whenever it exceeds its best so far (from 0). The selected weights are
    evaluated at the last checkpoint beside the last ones, as ``<label>_best``."""

    agents: list[str] = Field(min_length=1, description="labels of agents that train")
    every_episodes: int = Field(20, gt=0, description="training episodes between selections")
    smoothing: float = Field(0.95, ge=0, lt=1)
    score: PoleTipScore


BEST_SUFFIX = "_best"


def best_label(label: str) -> str:
    """The label of an agent's rows evaluated with its selected best weights."""
    return label + BEST_SUFFIX


class Evaluation(Strict):
    episodes: int = Field(
        10, gt=0, description="random-start episodes per start kind, condition and checkpoint"
    )
    start_kinds: list[Literal["omega", "reset"]] = Field(
        ["omega", "reset"],
        min_length=1,
        description="random starts: omega (uniform in the envelope Ω of the design, within "
        "the reset range), reset (the task's reset range); each `episodes` times",
    )
    episode_steps: int | None = Field(None, gt=0, le=MAX_EPISODE_STEPS)
    envelope_grid: EnvelopeGrid | None = None
    trajectories: int = Field(
        2, ge=0, description="episodes of the first start kind whose trajectories are kept"
    )
    certify: CertifyOption | None = Field(
        None,
        description="certify one-step invariance of Ω for each agent at the last checkpoint "
        "once its cell finished (benchmark certify)",
    )
    best_weights: BestWeights | None = Field(
        None, description="also evaluate the weights selected in training as the authors'"
    )

    @field_validator("start_kinds")
    @classmethod
    def _distinct_kinds(cls, kinds: list[str]) -> list[str]:
        if len(set(kinds)) != len(kinds):
            raise ValueError(f"each start kind once, found {kinds}")
        return kinds


class DesignOverride(Strict):
    alpha: float | None = Field(None, gt=0, lt=1)
    beta: float | None = Field(None, gt=0)
    box: dict[str, float] | None = None
    solver: Literal["CLARABEL", "SCS"] | None = None
    model_parameters: dict[str, float] = Field(
        {}, description="plant parameters assumed by the linear model (parameter mismatch)"
    )
    fixed: FixedDesign | None = Field(None, description="F and P given instead of solved")
    residual_gain: float | None = Field(None, gt=0, description="agents apply residual_gain * F s")


class ReportSection(Strict):
    reference: str | None = Field(
        None,
        description="the agent label every other agent is compared against in the tables "
        "(default: the scenario's lmi row, of several the one without options)",
    )
    compare: list[str] = Field(
        [], description="metrics of table.csv compared beside the headline ones"
    )


class ScenarioFile(Strict):
    version: Literal[1]
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$")
    description: str
    plant: str = Field(description="a plant's name, or a plant file's path relative to this file")
    design: DesignOverride = DesignOverride()
    agents: list[AgentEntry] = Field(min_length=1)
    seeds: list[Seed] = Field(min_length=1)
    budget: BudgetSection
    train: TrainCondition = TrainCondition()
    test: list[TestCondition] = Field(min_length=1)
    test_grid: TestGrid | None = Field(
        None, description="more test conditions: a product of plant-parameter values"
    )
    evaluation: Evaluation = Evaluation()
    report: ReportSection = ReportSection()

    @field_validator("agents")
    @classmethod
    def _unique_labels(cls, agents: list[AgentEntry]) -> list[AgentEntry]:
        _unique([a.name for a in agents], "agent labels", " (set 'label')")
        return agents

    _seeds = field_validator("seeds")(_distinct_seeds)

    @field_validator("report")
    @classmethod
    def _report_names(cls, report: ReportSection, info: ValidationInfo) -> ReportSection:
        labels = [a.name for a in info.data.get("agents", [])]
        if report.reference is not None and labels and report.reference not in labels:
            raise ValueError(
                f"reference: found {report.reference!r}, expected an agent label: {labels}"
            )
        return report

    @field_validator("evaluation")
    @classmethod
    def _best_weights_agents(cls, evaluation: Evaluation, info: ValidationInfo) -> Evaluation:
        labels = [a.name for a in info.data.get("agents", [])]
        best = evaluation.best_weights
        if best is None or not labels:
            return evaluation
        _unique(best.agents, "best_weights.agents")
        unknown = [a for a in best.agents if a not in labels]
        if unknown:
            raise ValueError(f"best_weights.agents: found {unknown}, expected labels of {labels}")
        taken = [best_label(a) for a in best.agents if best_label(a) in labels]
        if taken:
            raise ValueError(f"best_weights.agents: the labels {taken} of their rows are taken")
        return evaluation

    @field_validator("test")
    @classmethod
    def _unique_names(cls, test: list[TestCondition]) -> list[TestCondition]:
        _unique([t.name for t in test], "test condition names")
        return test

    @field_validator("test_grid")
    @classmethod
    def _distinct_cell_names(cls, grid: TestGrid | None, info: ValidationInfo) -> TestGrid | None:
        written = {t.name for t in info.data.get("test", [])}
        clashes = [c.name for c in grid.conditions() if c.name in written] if grid else []
        if clashes:
            raise ValueError(f"cell names apart from the test conditions', found {clashes}")
        return grid

    @property
    def test_conditions(self) -> list[TestCondition]:
        """The written-out test conditions, then the grid's cells (:class:`TestGrid`)."""
        return [*self.test, *(self.test_grid.conditions() if self.test_grid else [])]

    @property
    def grid_cells(self) -> frozenset[int]:
        """Indices in :attr:`test_conditions` of the grid's cells."""
        cells = len(self.test_grid.conditions()) if self.test_grid else 0
        return frozenset(range(len(self.test), len(self.test) + cells))
