"""The checks made before a run beyond those of :func:`~benchmark.run.scenario.load_scenario`,
which need the simulator, the safety design or the agents: :func:`preflight` runs them
all once, before any work starts (the runner before any cell, ``validate`` for each
file): the design solved, the plant reset once (:func:`check_plant_starts`, which
``validate`` and ``design`` of a plant file make too), every parameter value the
scenario sets tried on the simulator
(:func:`probe_parameter_values`), every agent's options against its schema on the
context a cell will give the agent, and the shapes of its first actions
(:func:`check_agent_options`), and, where the scenario asks, that its agents can be
certified. What passes goes down as built objects; nothing below checks it again."""

from __future__ import annotations

import logging
import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from agents.api import Agent, AgentContext, global_generators_kept
from agents.registry import resolve_agent_class
from benchmark.env.plant_env import PlantEnv
from benchmark.errors import ActionDtypeError, ActionShapeError, PlantFailure, UserInputError
from benchmark.plants.plant_file import PlantDefinition, open_plant
from benchmark.run.episode import actions_checked
from benchmark.run.scenario import Scenario, scenario_design
from benchmark.run.training import agent_context, agent_name
from benchmark.safety.design import SafetyDesign

FMU_LOGGER = "benchmark.plants.fmu"
"""The logger the FMU adapters forward the FMUs' messages to (single and composite)."""


class _Collect(logging.Handler):
    """Keeps the texts of ERROR records and above, each once (an adapter's
    ``FMU <instance> [<status>] `` prefix dropped)."""

    def __init__(self) -> None:
        super().__init__(logging.ERROR)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        text = record.getMessage().split("] ", 1)[-1]
        if text not in self.messages:
            self.messages.append(text)


@contextmanager
def _fmu_errors() -> Iterator[list[str]]:
    """The error messages the FMUs log inside the block (not propagated further)."""
    logger = logging.getLogger(FMU_LOGGER)
    handler, propagate = _Collect(), logger.propagate
    logger.addHandler(handler)
    logger.propagate = False
    try:
        yield handler.messages
    finally:
        logger.removeHandler(handler)
        logger.propagate = propagate


def _parameter_sites(scenario: Scenario) -> Iterator[tuple[str, str, float | tuple[float, float]]]:
    """``(field, name, value)`` of every parameter value the scenario sets; ``value`` is a
    number or a range ``(low, high)`` drawn from."""
    file = scenario.file
    for name, value in file.design.model_parameters.items():
        yield f"design.model_parameters.{name}", name, value
    for name, value in file.train.variations.parameters.items():
        yield f"train.variations.parameters.{name}", name, value
    for i, condition in enumerate(file.test):
        for name, value in condition.variations.parameters.items():
            yield f"test.{i}.variations.parameters.{name}", name, value
    if file.test_grid is not None:
        for name, value in file.test_grid.variations.parameters.items():
            yield f"test_grid.variations.parameters.{name}", name, value
        for name, values in file.test_grid.parameters.items():
            for value in values:
                yield f"test_grid.parameters.{name}", name, value


def check_plant_starts(definition: PlantDefinition) -> None:
    """Instantiate the plant and reset it once, as a run's first episode does (to a start
    drawn from ``task.reset``; without initial-state variables, to the FMU's own), so
    that a plant that cannot start (an FMU that refuses to initialise, or that does not
    apply its initial state) is refused before any work, not counted as a plant failure
    of every episode.

    Raises:
        UserInputError: at the plant file's ``plant.fmu`` (``plant.ssd``) for a plant
            failure at the reset, with the plant's reason and the FMU's log; the plant's
            own refusal of its initial state as it is.
    """
    spec = definition.spec
    plant = open_plant(spec)
    with _fmu_errors() as messages:
        try:
            if spec.initial_state_names:
                task = definition.task_for(plant.parameters())
                drawn = np.random.default_rng(0).uniform(task.reset_low, task.reset_high)
                plant.reset(task.set_point + drawn)
            else:
                plant.reset()
            failure = None
        except PlantFailure as exc:
            failure = exc.reason
        finally:
            logged = list(messages)  # not the counts that closing the plant logs
            plant.close()
    if failure is None:
        return
    said = f"; the FMU said: {'; '.join(logged)}" if logged else ""
    raise UserInputError(
        definition.source,
        field={"fmu": "plant.fmu", "ssp": "plant.ssd"}.get(spec.kind, "plant"),
        found=str(spec.fmu_path or spec.name),
        expected=f"a plant that starts: its first reset failed ({failure}{said})",
    )


def probe_parameter_values(scenario: Scenario) -> None:
    """Try every parameter value the scenario sets on the simulator, to find one the plant
    refuses before any work starts: each value (of a range drawn from: both ends and the
    midpoint) alone on the plant's defaults, one reset each. :func:`load_scenario` checks
    the names and the plant file's declared ranges; this finds what only the simulator
    knows (the cart-pole FMU's ``integrator`` takes 0 or 1 and nothing between), which
    would otherwise fail every reset of a cell as a plant failure. A range is only
    sampled: a value it refuses elsewhere in the range fails as a plant failure when it
    is drawn.

    Raises:
        UserInputError: at the value's field of the scenario file, the plant's own
            message (the FMU's log) as what is expected.
    """
    plant = open_plant(scenario.plant.spec)
    try:
        defaults = plant.parameters()
        probed: set[tuple[str, float]] = set()
        for field, name, value in _parameter_sites(scenario):
            tried = (
                (value[0], (value[0] + value[1]) / 2, value[1])
                if isinstance(value, tuple)
                else (value,)
            )
            for probe in map(float, tried):
                if (name, probe) in probed:
                    continue
                probed.add((name, probe))
                with _fmu_errors() as messages:
                    try:
                        plant.set_parameters({name: probe})
                        plant.reset()
                    except PlantFailure as exc:
                        said = "; ".join(messages) or str(exc)
                        kind = "a range of values" if isinstance(value, tuple) else "a value"
                        raise UserInputError(
                            scenario.source,
                            field=field,
                            found=list(value) if isinstance(value, tuple) else value,
                            expected=f"{kind} the plant {scenario.plant.name} accepts (it "
                            f"refused to start with {name} = {probe:g}: {said})",
                        ) from None
                if math.isfinite(defaults[name]):
                    plant.set_parameters({name: defaults[name]})
                else:  # a parameter without a start value cannot be set back
                    plant.close()
                    plant = open_plant(scenario.plant.spec)
    finally:
        plant.close()


@dataclass(frozen=True)
class Preflight:
    """What the checks before a run give it: the scenario's safety design, and every
    agent's options as it will run, by label (:func:`check_agent_options`)."""

    design: SafetyDesign
    agent_options: dict[str, dict[str, Any]]


def preflight(scenario: Scenario) -> Preflight:
    """Every check of a loaded scenario that needs the simulator, the design or the
    agents, once, before any work starts (module docstring): the design
    (:func:`~benchmark.run.scenario.scenario_design`), the plant's first reset
    (:func:`check_plant_starts`), the parameter values
    (:func:`probe_parameter_values`), the agents (:func:`check_agent_options`) and, with
    ``evaluation.certify``, that they can be certified.

    Raises:
        UserInputError: at the scenario file's (or the plant file's) field that fails.
    """
    from benchmark.run.certification import check_certifiable

    design = scenario_design(scenario)
    check_plant_starts(scenario.plant)
    probe_parameter_values(scenario)
    agent_options = check_agent_options(scenario, design)
    if scenario.file.evaluation.certify is not None:
        check_certifiable(scenario)
    return Preflight(design, agent_options)


def check_agent_options(scenario: Scenario, design: SafetyDesign) -> dict[str, dict[str, Any]]:
    """Check every agent's options against its schema, on the training environment a
    cell gives it, and its first actions' shapes.

    Returns:
        Every agent's options as it will run, defaults included, by label
        (:meth:`~agents.api.Agent.options_as_run`: the manifest records them, so that
        settings a scenario leaves at their default, such as the exploration noise or
        stable-baselines3's hyperparameters, are stated).

    Raises:
        UserInputError: at ``agents.<i>.<option>`` of the scenario file, or at
            ``agents.<i>`` for an agent whose actions have the wrong shape
            (:func:`check_action_shapes`); at ``train.variations`` where the training
            environment's first reset fails (at the plant file where the plant alone
            does not start, :func:`check_plant_starts`).
    """
    env = PlantEnv(
        scenario.plant,
        scenario.train_variations.copies(),
        episode_steps=scenario.train_episode_steps,
    )
    resolved: dict[str, dict[str, Any]] = {}
    try:
        observation, info = env.reset(seed=0)
        if info["failure"] is not None:
            check_plant_starts(scenario.plant)
            raise UserInputError(
                scenario.source,
                field="train.variations",
                found=info["failure"],
                expected=f"training variations that the plant {scenario.plant.name} starts "
                "under (it starts without them)",
            )
        for i, entry in enumerate(scenario.file.agents):
            cls = resolve_agent_class(entry.agent)
            context = agent_context(env, design, entry, 0, 1)
            try:
                resolved[entry.name] = cls.options_as_run(context)
                check_action_shapes(cls, context, observation, agent_name(entry))
            except UserInputError as exc:
                raise UserInputError(
                    scenario.source,
                    field=f"agents.{i}" + (f".{exc.field}" if exc.field else ""),
                    found=exc.found,
                    expected=exc.expected,
                    detail=exc.detail,
                ) from None
            except ActionShapeError as exc:
                raise UserInputError(
                    scenario.source,
                    field=f"agents.{i}",
                    found=f"{exc.method} returning shape {exc.found}",
                    expected=f"shape {exc.expected}",
                    detail=str(exc),
                ) from None
            except ActionDtypeError as exc:
                raise UserInputError(
                    scenario.source,
                    field=f"agents.{i}",
                    found=f"{exc.method} returning dtype {exc.dtype}",
                    expected="real numbers (an integer or floating dtype)",
                    detail=str(exc),
                ) from None
    finally:
        env.close()
    return resolved


def check_action_shapes(
    cls: type[Agent], context: AgentContext, observation: np.ndarray, who: str
) -> None:
    """Build the agent once (the global generators' states put back afterwards) and check
    the shapes of its first actions on ``observation`` ``(n,)``: ``act`` as training
    calls it (exploring, for an agent that trains), and ``act_batch`` as evaluation
    calls it, on two rows in two slots. A plug-in's wrong shape is then found before any
    work starts; the cells check every action again (:func:`actions_checked`). Any other
    error of the agent's is left to the cells, which meet and report it as before.

    Raises:
        ActionShapeError: an action of the wrong shape.
        ActionDtypeError: an action that is not real numbers.
        UserInputError: the agent refused its context when built.
    """
    m = context.spec.n_action
    rows = np.stack([observation, observation])
    with global_generators_kept():
        try:
            agent = cls(context)
            act = actions_checked(partial(agent.act, explore=agent.trains), who, "act", m)
            act(observation)
            for slot in (0, 1):
                agent.start_episode(slot)
            act_batch = actions_checked(
                partial(agent.act_batch, explore=False), who, "act_batch", m
            )
            act_batch(rows, slots=np.arange(2))
        except (ActionShapeError, ActionDtypeError, UserInputError):
            raise
        except Exception:  # noqa: BLE001, S110 (the cells meet and report it)
            return
