"""Scenario files: what a benchmark run trains, tests and reports (schema version 1).

A scenario (``scenarios/<name>.yaml``) names a plant (a plant's name, or a plant file
by a path relative to the scenario file, see :mod:`benchmark.plants.plant_file`), the
training condition and the test conditions (separate sets of :mod:`variations
<benchmark.env.variations>`), the agents with option overrides, the seeds, the budgets
and the evaluation protocol. ``--budget smoke`` replaces the
full budget by the scenario's ``budget.smoke`` one.

:func:`load_scenario` checks the file without solving anything: the schema
(:mod:`benchmark.scenario_file`), the plant file, the FMU, the design overrides, the
agent names, the envelope grid's states, the metrics ``report.compare`` names and every
variation against the plant's interface; it builds the variations and the grid once
(:class:`Scenario`). :func:`scenario_design` solves the scenario's safety design;
:func:`benchmark.run.checks.preflight` makes the checks that need it, the simulator or
the agents (the runner and ``validate`` do both before any work starts). A problem is a
:class:`~benchmark.errors.UserInputError` (exit code 2) that names the file and the
field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from benchmark.catalog import find_scenario_file
from benchmark.config_file import read_yaml, validate
from benchmark.env.variation_config import build_variations
from benchmark.env.variations import VariationSet
from benchmark.errors import UserInputError
from benchmark.plants.plant_file import (
    PlantDefinition,
    fixed_design_spec,
    load_plant_definition,
    open_plant,
)
from benchmark.report.metrics import METRICS
from benchmark.run.omega_starts import EmptyOmega, defines_omega, omega_start
from benchmark.safety.design import SafetyDesign
from benchmark.safety.plant_design import design_for
from benchmark.scenario_file import (
    AgentEntry,
    Budget,
    DesignOverride,
    EnvelopeGrid,
    ScenarioFile,
    TestCondition,
    TestGrid,
)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario with the budget chosen for this run, and what is built from
    it once, checked: nothing below it builds or checks them again.

    Attributes:
        file: the scenario file, as validated (recorded in the manifest).
        source: the scenario file's path.
        plant: the plant definition, with the scenario's design overrides.
        budget_name, total_steps, eval_interval, seeds, eval_episodes: the chosen budget.
        train_episode_steps: steps per training episode: ``train.episode_steps``, else
            the task's.
        eval_episode_steps: steps per random-start evaluation episode:
            ``evaluation.episode_steps``, else the task's.
        train_variations: the training condition's variations, built for training
            episodes (:attr:`train_episode_steps`).
        test_variations: each test condition's variations (in ``file.test_conditions``'
            order: the written-out ones, then the test grid's cells), built for evaluation
            episodes (:attr:`eval_episode_steps`).
        grid: the envelope grid with the chosen budget's size, or None.
    """

    file: ScenarioFile
    source: Path
    plant: PlantDefinition
    budget_name: str
    total_steps: int
    eval_interval: int
    seeds: tuple[int, ...]
    eval_episodes: int
    train_episode_steps: int
    eval_episode_steps: int
    train_variations: VariationSet
    test_variations: tuple[VariationSet, ...]
    grid: EnvelopeGrid | None

    @property
    def name(self) -> str:
        return self.file.name

    def checkpoints(self) -> list[int]:
        """Training steps at which each agent is evaluated (0 and the last included)."""
        steps = list(range(0, self.total_steps, self.eval_interval))
        return [*steps, self.total_steps] if self.total_steps not in steps else steps

    def resolved(self) -> dict[str, Any]:
        """The scenario as run: the file's content with the chosen budget applied."""
        data = self.file.model_dump(mode="json")
        data["resolved_budget"] = {
            "name": self.budget_name,
            "total_steps": self.total_steps,
            "eval_interval": self.eval_interval,
            "seeds": list(self.seeds),
            "eval_episodes": self.eval_episodes,
            "grid_size": self.grid.size if self.grid is not None else None,
        }
        return data


def scenario_design(scenario: Scenario) -> SafetyDesign:
    """The scenario's safety design: the plant file's design with the scenario's
    overrides, on a plant with the model's assumed parameters (``design.model_parameters``).
    Its errors name the scenario file and the plant file, where the design's fields are."""
    plant = open_plant(scenario.plant.spec)
    source = f"{scenario.source} (design fields it does not set: {scenario.plant.source})"
    try:
        if scenario.file.design.model_parameters:
            plant.set_parameters(scenario.file.design.model_parameters)
        return check_start_kinds(scenario, design_for(scenario.plant, plant, source))
    finally:
        plant.close()


def check_start_kinds(scenario: Scenario, design: SafetyDesign) -> SafetyDesign:
    """``design``, once ``evaluation.start_kinds`` is checked against it: ``omega`` needs
    an envelope Ω (a ``P`` that is not zero) that meets the task's reset range.

    Raises:
        UserInputError: at ``evaluation.start_kinds`` of the scenario file.
    """
    kinds = scenario.file.evaluation.start_kinds
    if "omega" not in kinds:
        return design
    if not defines_omega(design):
        raise UserInputError(
            scenario.source,
            field="evaluation.start_kinds",
            found=kinds,
            expected="a design that defines the envelope Ω (a nonzero P) for omega starts, "
            "or start_kinds without omega",
        )
    try:
        omega_start(design, scenario.plant.task, 0, 0, 0)
    except EmptyOmega as exc:
        raise UserInputError(
            scenario.source,
            field="evaluation.start_kinds",
            found=kinds,
            expected="omega starts inside Ω ∩ the reset range (task.reset of "
            f"{scenario.plant.source}), which is empty here, or start_kinds without omega",
            detail=str(exc),
        ) from None
    return design


def _plant_with_design(
    plant: PlantDefinition, override: DesignOverride, source: Path
) -> PlantDefinition:
    design = plant.design
    changes = {
        k: getattr(override, k)
        for k in type(override).model_fields
        if getattr(override, k) is not None and k != "model_parameters"
    }
    if override.fixed is not None:
        # the plant file's alpha and box are inputs of its LMI, not checks of this design
        changes = {"alpha": None, "box": {}, "beta": None, "states": None} | changes
        changes["fixed"] = fixed_design_spec(override.fixed)
    if changes.get("box"):
        for key in changes["box"]:
            if key not in plant.spec.state_names:
                raise UserInputError(
                    source,
                    field=f"design.box.{key}",
                    found=key,
                    expected=f"a state of {plant.spec.state_names}",
                )
    plant.spec.check_parameters(override.model_parameters, source, "design.model_parameters")
    return replace(plant, design=replace(design, **changes)) if changes else plant


def _check_agents(entries: list[AgentEntry], source: Path) -> None:
    from agents.registry import resolve_agent_class

    for i, entry in enumerate(entries):
        try:
            resolve_agent_class(entry.agent)
        except UserInputError as exc:
            raise UserInputError(
                source,
                field=f"agents.{i}.agent",
                found=entry.agent,
                expected=exc.expected or str(exc),
                detail=exc.detail,
            ) from None


def _check_best_weights(file: ScenarioFile, plant: PlantDefinition, source: Path) -> None:
    """``evaluation.best_weights`` scores states of the plant and selects weights of
    agents that train."""
    from agents.registry import resolve_agent_class

    best = file.evaluation.best_weights
    if best is None:
        return
    names = plant.spec.state_names
    for field in ("position", "angle"):
        state = getattr(best.score, field)
        if state not in names:
            raise UserInputError(
                source,
                field=f"evaluation.best_weights.score.{field}",
                found=state,
                expected=f"a state of {names}",
            )
    entries = {entry.name: entry for entry in file.agents}
    for label in best.agents:
        if not resolve_agent_class(entries[label].agent).trains:
            raise UserInputError(
                source,
                field="evaluation.best_weights.agents",
                found=label,
                expected="agents that train (an agent that does not has no weights to select)",
            )


def _check_compared_metrics(compare: list[str], source: Path) -> None:
    """``report.compare`` names metrics of ``table.csv`` with a direction (lower or
    higher is better)."""
    comparable = [k for k, m in METRICS.items() if m.better is not None]
    unknown = [k for k in compare if k not in comparable]
    if unknown:
        raise UserInputError(
            source,
            field="report.compare",
            found=unknown,
            expected="metrics of table.csv with a direction: " + ", ".join(comparable),
        )


def _check_grid_states(states: tuple[str, str], plant: PlantDefinition, source: Path) -> None:
    """The envelope grid's states are states of the plant that the safety box bounds
    (the grid spans the box along them)."""
    names, task = plant.spec.state_names, plant.task
    boxed = [
        name
        for name, low, high in zip(names, task.safety_low, task.safety_high, strict=True)
        if math.isfinite(low) and math.isfinite(high)
    ]
    for state in states:
        if state not in boxed:
            raise UserInputError(
                source,
                field="evaluation.envelope_grid.states",
                found=state,
                expected=f"states of {names}"
                if state not in names
                else f"states the safety box bounds (task.safety_box of {plant.source}): "
                + ", ".join(boxed),
            )


def _check_grid_steps(grid: EnvelopeGrid, episode_steps: int, source: Path) -> None:
    """A grid rollout is an evaluation episode: it is cut at the episode's end, so it
    can ask for no more steps than that."""
    if grid.steps > episode_steps:
        raise UserInputError(
            source,
            field="evaluation.envelope_grid.steps",
            found=grid.steps,
            expected=f"at most the evaluation's episode of {episode_steps} steps "
            "(evaluation.episode_steps, else the plant's task.episode_steps)",
        )


def plant_reference(plant: str, scenario_file: Path) -> str | Path:
    """What a scenario's ``plant`` names: a path (with a ``/``, or ending in ``.yaml`` or
    ``.yml``) is relative to the scenario file's folder, as ``plant.fmu`` is relative to
    the plant file (an absolute path stays as it is); a bare name is a plant's name
    (bundled, or under ``PHYDRL_BENCH_SCENARIOS``)."""
    as_path = Path(plant).expanduser()
    if as_path.suffix in (".yaml", ".yml") or len(as_path.parts) > 1:
        return (scenario_file.parent / as_path).resolve()
    return plant


def check_simulator_file(plant: PlantDefinition) -> PlantDefinition:
    """``plant``, once its FMU file is found to exist (an FMU plant).

    Raises:
        UserInputError: at ``plant.fmu`` of the plant file.
    """
    if plant.spec.kind == "fmu" and (
        plant.spec.fmu_path is None or not plant.spec.fmu_path.is_file()
    ):
        raise UserInputError(
            plant.source,
            field="plant.fmu",
            found=str(plant.spec.fmu_path),
            expected="an existing .fmu file (run `make fmus` for the bundled plants)",
        )
    return plant


def _scenario_plant(file: ScenarioFile, path: Path) -> PlantDefinition:
    """The plant definition ``plant`` names, with its FMU found and the scenario's design
    overrides applied."""
    reference = plant_reference(file.plant, path)
    if isinstance(reference, Path) and not reference.is_file():
        raise UserInputError(
            path,
            field="plant",
            found=file.plant,
            expected=f"a plant name, or a plant file by a path relative to the scenario "
            f"file ({reference} does not exist)",
        )
    try:
        plant = load_plant_definition(reference)
    except UserInputError as exc:
        if exc.source in ("plant",):
            raise UserInputError(
                path, field="plant", found=file.plant, expected=exc.expected
            ) from None
        raise
    return _plant_with_design(check_simulator_file(plant), file.design, path)


def _budget_grid(
    grid: EnvelopeGrid | None, size: int | None, plant: PlantDefinition, steps: int, path: Path
) -> EnvelopeGrid | None:
    """The envelope grid, checked against the plant and the evaluation's episode of
    ``steps`` steps, with the budget's ``size`` (None: the grid's own)."""
    if grid is None:
        return None
    _check_grid_states(grid.states, plant, path)
    _check_grid_steps(grid, steps, path)
    return grid.model_copy(update={"size": size}) if size is not None else grid


def _check_test_grid(grid: TestGrid | None, plant: PlantDefinition, path: Path) -> None:
    """Every value of the test grid's axes is a value of the plant's parameter, in its
    declared range (the check of written-out conditions, value by value)."""
    for name, values in (grid.parameters if grid else {}).items():
        for value in values:
            plant.spec.check_parameters({name: value}, path, "test_grid.parameters")


def _conditions_by_field(file: ScenarioFile) -> list[tuple[str, TestCondition]]:
    """The test conditions with the field each comes from: ``test.<i>`` or ``test_grid``."""
    written = [(f"test.{i}", t) for i, t in enumerate(file.test)]
    return written + [("test_grid", t) for t in file.test_conditions[len(file.test) :]]


def load_scenario(name_or_path: str | Path, budget: str = "full") -> Scenario:
    """Load and check a scenario; ``budget`` is ``"full"`` or ``"smoke"``."""
    if budget not in ("full", "smoke"):
        raise UserInputError("--budget", found=budget, expected="'full' or 'smoke'")
    path = find_scenario_file(name_or_path)
    file = validate(read_yaml(path, ScenarioFile), ScenarioFile, path)
    plant = _scenario_plant(file, path)
    chosen: Budget = file.budget.smoke if budget == "smoke" else file.budget
    train_steps = file.train.episode_steps or plant.task.episode_steps
    eval_steps = file.evaluation.episode_steps or plant.task.episode_steps
    train = build_variations(file.train.variations, plant.spec, train_steps, f"{path}: train")
    _check_test_grid(file.test_grid, plant, path)
    tests = [
        build_variations(t.variations, plant.spec, eval_steps, f"{path}: {where} ({t.name})")
        for where, t in _conditions_by_field(file)
    ]
    grid = _budget_grid(file.evaluation.envelope_grid, chosen.grid_size, plant, eval_steps, path)
    _check_agents(file.agents, path)
    _check_best_weights(file, plant, path)
    _check_compared_metrics(file.report.compare, path)
    return Scenario(
        file=file,
        source=path,
        plant=plant,
        budget_name=budget,
        total_steps=chosen.total_steps,
        eval_interval=chosen.eval_interval,
        seeds=tuple(chosen.seeds or file.seeds),
        eval_episodes=chosen.eval_episodes or file.evaluation.episodes,
        train_episode_steps=train_steps,
        eval_episode_steps=eval_steps,
        train_variations=VariationSet(tuple(train)),
        test_variations=tuple(VariationSet(tuple(t)) for t in tests),
        grid=grid,
    )
