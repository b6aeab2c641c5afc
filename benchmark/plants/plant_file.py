"""Plant files: the YAML that names a plant, its task and its safety design.

A plant file (``benchmark/plants/<name>/plant.yaml`` for a bundled plant, or any YAML
file a user writes) has three sections:

* ``plant``: the simulator and its interface (:class:`~benchmark.plants.interface.PlantSpec`):
  for an FMU, its path (relative to the plant file) and which variables are the state,
  the action, the disturbance inputs, the initial-state parameters and the tunable
  parameters with their ranges; for several FMUs coupled by an SSP system structure
  (``type: ssp``, :mod:`benchmark.plants.composite`), the ``.ssd`` or ``.ssp``, the master
  and its communication step, with the same names qualified as ``component.variable``;
  for a bundled simulator adapter (``type: a1``), the adapter's options.
* ``task``: set point, safety box, failure limits, reset range, episode length
  (:class:`~benchmark.plants.task.TaskSpec`).
* ``design``: the inputs of the LMI safety design (:class:`~benchmark.plants.task.DesignSpec`).

and names its ``knowledge``: the bundled plant whose physics knowledge and learning-agent
defaults apply (``knowledge: cartpole``), or ``generic`` (:mod:`benchmark.plants.bundle`);
nothing is looked up by the file's ``name``.

A user brings their own FMU by writing one such file; nothing in the harness changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import AfterValidator, Field, field_validator, model_validator

from benchmark.catalog import find_plant_file
from benchmark.config_file import (
    MAX_EPISODE_STEPS,
    Pair,
    Strict,
    read_yaml,
    validate,
    vector_by_name,
)
from benchmark.errors import UserInputError
from benchmark.plants.bundle import adapters, check_knowledge, check_units, knowledge_names
from benchmark.plants.interface import Plant, PlantSpec, plant_source
from benchmark.plants.knowledge import GENERIC
from benchmark.plants.task import DesignSpec, FixedDesignSpec, TaskSpec

Bounds = Pair


def _interval(bounds: Bounds) -> Bounds:
    low, high = bounds
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise ValueError("finite bounds [low, high] with low < high")
    return bounds


def _failure_bound(bound: float | Bounds) -> float | Bounds:
    low, high = (-bound, bound) if isinstance(bound, float | int) else bound
    if not low < high:  # NaN too
        raise ValueError("a half-width > 0 or [low, high] with low < high")
    return bound


Interval = Annotated[Bounds, AfterValidator(_interval)]
"""A state's or an action's ``[low, high]``: finite, ``low < high``."""
FailureBound = Annotated[float | Bounds, AfterValidator(_failure_bound)]
"""A failure-box entry: a half-width ``h > 0`` or ``[low, high]`` with ``low < high``."""


class PlantSection(Strict):
    type: str = Field(
        description="'fmu', 'ssp' (FMUs coupled by an SSP system structure), or the name of "
        "a bundled plant with an adapter"
    )
    fmu: str | None = Field(None, description="FMU path, relative to the plant file")
    ssd: str | None = Field(
        None, description="type ssp: the .ssd (or .ssp archive), relative to the plant file"
    )
    master: Literal["gauss_seidel", "jacobi"] | None = Field(
        None, description="type ssp: the co-simulation master (default gauss_seidel)"
    )
    communication_step: float | None = Field(
        None,
        gt=0,
        description="type ssp: seconds per communication step, a divisor of control_period "
        "(default: control_period)",
    )
    control_period: float = Field(gt=0, description="seconds per agent step")
    state: dict[str, Interval] = Field(min_length=1, description="state name -> [low, high]")
    action: dict[str, Interval] = Field(min_length=1, description="action name -> [low, high]")
    disturbance: list[str] = []
    initial_state: list[str] = []
    parameters: list[str] | dict[str, Bounds] = Field(
        [],
        description="tunable parameters: name -> [low, high], the values a scenario may set "
        "(or a list of names, without ranges)",
    )
    options: dict[str, float | int | str | bool] = {}
    internal_step: Literal["declared", "adaptive"] = Field(
        "declared",
        description="'adaptive': the FMU ends every step at the communication point although "
        "it declares a fixedInternalStepSize that does not divide the period (default: "
        "refused)",
    )

    @model_validator(mode="after")
    def _check(self) -> PlantSection:
        kinds = ("fmu", "ssp", *adapters())
        if self.type not in kinds:
            raise ValueError(f"type {self.type!r} is not one of {kinds}")
        if self.type == "fmu" and not self.fmu:
            raise ValueError("an FMU plant needs 'fmu: <path to .fmu>'")
        self._check_ssp()
        if self.initial_state and len(self.initial_state) != len(self.state):
            raise ValueError("initial_state must name one parameter per state, in state order")
        return self

    def _check_ssp(self) -> None:
        """An SSP plant names its system structure, and a communication step that divides
        the control period; the other plant types take none of these fields."""
        if self.type != "ssp":
            given = [f for f in ("ssd", "master", "communication_step") if getattr(self, f)]
            if given:
                raise ValueError(f"{', '.join(given)}: only for type 'ssp'")
            return
        if not self.ssd or self.fmu:
            raise ValueError("an SSP plant needs 'ssd: <path to .ssd or .ssp>' and no 'fmu'")
        from benchmark.plants.composite import substeps

        step = self.communication_step or self.control_period
        if substeps(self.control_period, step) is None:
            raise ValueError(
                f"communication_step {step:g} s does not divide control_period "
                f"{self.control_period:g} s (their ratio is {self.control_period / step:g})"
            )


class TaskSection(Strict):
    set_point: dict[str, float | str] = {}
    safety_box: dict[str, float] = Field(min_length=1)
    failure_box: dict[str, FailureBound] = Field(
        {},
        description="state -> half-width h (the fall limits ±h on the error), or [low, high] "
        "(one-sided with .inf, e.g. the authors' theta_dot > 15)",
    )
    reset: dict[str, Bounds] = {}
    episode_steps: int = Field(gt=0, le=MAX_EPISODE_STEPS)
    tracked_state: str | None = None
    wrap: list[str] = Field(
        [], description="angle states whose error is wrapped into [-pi, pi) (the authors' theta)"
    )


class FixedDesign(Strict):
    F: list[list[float]] = Field(description="gain, m rows of n numbers: a_phy = F s")
    P: list[list[float]] = Field(description="envelope matrix, n x n, symmetric positive definite")
    box_check: Literal["refuse", "report"] = Field(
        "refuse",
        description="refuse an envelope outside the box, or only report it (a published "
        "design whose envelope pokes out)",
    )

    @model_validator(mode="after")
    def _rectangular(self) -> FixedDesign:
        for name in ("F", "P"):
            rows = getattr(self, name)
            if not rows or not rows[0] or len({len(row) for row in rows}) != 1:
                raise ValueError(f"{name}: a matrix (rows of one length, at least one entry)")
        return self


class DesignSection(Strict):
    linear_model: str
    alpha: float | None = Field(
        None,
        gt=0,
        lt=1,
        description="decay rate; with 'fixed', the rate to check (default: the smallest "
        "that holds, reported)",
    )
    beta: float | None = Field(None, gt=0)
    box: dict[str, float] = Field(
        {}, description="design box; with 'fixed', the box Ω must lie in (default: safety box)"
    )
    solver: Literal["CLARABEL", "SCS"] = "CLARABEL"
    tolerance: float = Field(1e-6, gt=0)
    states: list[str] | None = Field(None, description="states the design acts on (default all)")
    fixed: FixedDesign | None = Field(None, description="F and P given instead of solved")
    residual_gain: float = Field(
        1.0, gt=0, description="the agents apply residual_gain * F s (the authors: 1.2)"
    )

    @model_validator(mode="after")
    def _solved_or_fixed(self) -> DesignSection:
        if self.fixed is None and (self.alpha is None or not self.box):
            raise ValueError("a solved design needs 'alpha' and 'box' (or give 'fixed')")
        if self.fixed is not None and (self.beta is not None or self.states is not None):
            raise ValueError("'beta' and 'states' are inputs of the LMI, not of a fixed design")
        return self


class PlantFile(Strict):
    version: Literal[1]
    name: str
    description: str
    knowledge: str | None = Field(
        None,
        validate_default=True,
        description="the bundled plant whose physics knowledge (network features, symmetry) "
        "and learning-agent defaults apply, or 'generic' (scaled state errors, no symmetry, "
        "the agents' own defaults); required",
    )
    plant: PlantSection
    task: TaskSection
    design: DesignSection

    @field_validator("knowledge")
    @classmethod
    def _known(cls, value: str | None) -> str:
        choices = f"one of {knowledge_names()}"
        if value is None:
            raise ValueError(
                f"a required key, {choices}: the bundled plant whose network features, "
                f"symmetry and agent defaults apply, or {GENERIC!r} for none"
            )
        if value not in knowledge_names():
            raise ValueError(choices)
        return value


@dataclass(frozen=True)
class PlantDefinition:
    """A plant file resolved into the harness's typed objects."""

    name: str
    description: str
    source: Path
    spec: PlantSpec
    task: TaskSpec
    design: DesignSpec
    set_point_parameters: dict[str, str]

    def task_for(self, parameters: dict[str, float]) -> TaskSpec:
        """The task with set-point entries that follow a parameter (e.g. the A1's
        ``vx: velocity_command``) filled in from ``parameters``."""
        if not self.set_point_parameters:
            return self.task
        set_point = self.task.set_point.copy()
        for state, param in self.set_point_parameters.items():
            set_point[self.spec.state_index(state)] = parameters[param]
        return replace(self.task, set_point=set_point)


def _resolve(data: PlantFile, source: Path) -> PlantDefinition:
    p, t = data.plant, data.task
    names = tuple(p.state)
    fmu_path, options = None, dict(p.options)
    if p.type == "fmu":
        fmu_path = (source.parent / p.fmu).resolve()
    elif p.type == "ssp":
        fmu_path = (source.parent / p.ssd).resolve()
        options.update(
            master=p.master or "gauss_seidel",
            communication_step=p.communication_step or p.control_period,
        )
    if p.internal_step == "adaptive":
        options.update(internal_step=p.internal_step)
    _refuse_shared_variables(p, source)
    ranges = p.parameters if isinstance(p.parameters, dict) else {}
    for name, (low, high) in ranges.items():
        if not low <= high:  # NaN too
            raise UserInputError(
                source,
                field=f"plant.parameters.{name}",
                found=[low, high],
                expected="a range [low, high] with low <= high",
            )
    spec = PlantSpec(
        name=data.name,
        kind=p.type,
        control_period=p.control_period,
        state_names=names,
        state_low=np.array([b[0] for b in p.state.values()], dtype=np.float64),
        state_high=np.array([b[1] for b in p.state.values()], dtype=np.float64),
        action_names=tuple(p.action),
        action_low=np.array([b[0] for b in p.action.values()], dtype=np.float64),
        action_high=np.array([b[1] for b in p.action.values()], dtype=np.float64),
        knowledge=data.knowledge,
        disturbance_names=tuple(p.disturbance),
        initial_state_names=tuple(p.initial_state),
        parameter_names=tuple(p.parameters),
        parameter_ranges=dict(ranges),
        fmu_path=fmu_path,
        options=options,
        plant_file=source,
    )
    check_knowledge(spec)
    check_units(spec, data.design.linear_model)
    numeric = {k: v for k, v in t.set_point.items() if not isinstance(v, str)}
    linked = {k: v for k, v in t.set_point.items() if isinstance(v, str)}
    for state, param in linked.items():
        if param not in spec.parameter_names:
            raise UserInputError(
                source,
                field=f"task.set_point.{state}",
                found=param,
                expected=f"a number or a parameter of {spec.parameter_names}",
            )
    half_safety = vector_by_name(t.safety_box, names, math.inf, source, "task.safety_box")
    failure = {
        k: (-v, v) if isinstance(v, float | int) else tuple(v) for k, v in t.failure_box.items()
    }
    failure_low = vector_by_name(
        {k: v[0] for k, v in failure.items()}, names, -math.inf, source, "task.failure_box"
    )
    failure_high = vector_by_name(
        {k: v[1] for k, v in failure.items()}, names, math.inf, source, "task.failure_box"
    )
    reset_low = vector_by_name(
        {k: v[0] for k, v in t.reset.items()}, names, 0.0, source, "task.reset"
    )
    reset_high = vector_by_name(
        {k: v[1] for k, v in t.reset.items()}, names, 0.0, source, "task.reset"
    )
    if t.tracked_state is not None and t.tracked_state not in names:
        raise UserInputError(
            source, field="task.tracked_state", found=t.tracked_state, expected=f"one of {names}"
        )
    task = TaskSpec(
        set_point=vector_by_name(
            numeric | dict.fromkeys(linked, 0.0), names, 0.0, source, "task.set_point"
        ),
        safety_low=-half_safety,
        safety_high=half_safety,
        failure_low=failure_low,
        failure_high=failure_high,
        reset_low=reset_low,
        reset_high=reset_high,
        state_low=spec.state_low,
        state_high=spec.state_high,
        episode_steps=t.episode_steps,
        tracked_state=t.tracked_state,
        wrapped=tuple(_state_indices(t.wrap, names, source, "task.wrap")),
    )
    d = data.design
    for key in [*d.box, *(d.states or [])]:
        if key not in names:
            raise UserInputError(
                source, field=f"design.box.{key}", found=key, expected=f"a state of {names}"
            )
    design = DesignSpec(
        linear_model=d.linear_model,
        alpha=d.alpha,
        beta=d.beta,
        box=dict(d.box),
        solver=d.solver,
        tolerance=d.tolerance,
        states=tuple(d.states) if d.states else None,
        fixed=fixed_design_spec(d.fixed),
        residual_gain=d.residual_gain,
    )
    return PlantDefinition(
        name=data.name,
        description=data.description,
        source=source,
        spec=spec,
        task=task,
        design=design,
        set_point_parameters=linked,
    )


ROLES = ("state", "action", "disturbance", "initial_state", "parameters")
"""The plant section's groups of FMU (or adapter) variables, each variable in one of them."""


def _refuse_shared_variables(p: PlantSection, source: Path) -> None:
    """Refuse a variable named in two of the plant section's :data:`ROLES`, or twice in one
    (a disturbance that is the action: the harness writes both, and the second write
    silently cancels the action), at the field of its second mention. An initial-state
    variable may be its state variable itself (``initial_state: [x0, x1]`` for the states
    ``x0, x1``), the one overlap allowed."""
    role_of: dict[str, str] = {}
    for role in ROLES:
        for name in getattr(p, role):
            first = role_of.get(name)
            if first is not None and not (first == "state" and role == "initial_state"):
                where = "twice" if first == role else f"also in plant.{first}"
                raise UserInputError(
                    source,
                    field=f"plant.{role}",
                    found=f"{name} ({where})",
                    expected="each variable in one role only, once (state, action, "
                    "disturbance, initial_state, parameters; an initial_state may be its "
                    "state variable itself): the harness would set both, and one value would "
                    "silently replace the other",
                )
            role_of[name] = role


def _state_indices(
    chosen: list[str], names: tuple[str, ...], source: Path, field: str
) -> list[int]:
    """The indices of the states ``chosen`` names; an unknown name is exit 2 at ``field``."""
    for name in chosen:
        if name not in names:
            raise UserInputError(source, field=field, found=name, expected=f"a state of {names}")
    return [names.index(name) for name in chosen]


def fixed_design_spec(fixed: FixedDesign | None) -> FixedDesignSpec | None:
    """The typed form of a ``design.fixed`` section (its shapes are checked against the
    linear model by :func:`benchmark.safety.fixed_design.fixed_design`)."""
    if fixed is None:
        return None
    return FixedDesignSpec(
        F=np.array(fixed.F, dtype=np.float64),
        P=np.array(fixed.P, dtype=np.float64),
        box_check=fixed.box_check,
    )


def parse_plant_definition(data: dict, source: Path) -> PlantDefinition:
    """Validate a plant-file mapping (read from ``source``) and resolve it."""
    return _resolve(validate(data, PlantFile, source), source)


def load_plant_definition(name_or_path: str | Path) -> PlantDefinition:
    """Load a plant file by name (``"cartpole"``) or by path."""
    path = find_plant_file(name_or_path)
    return parse_plant_definition(read_yaml(path, PlantFile), path)


def open_plant(spec: PlantSpec, rng: np.random.Generator | None = None) -> Plant:
    """Instantiate the simulator behind ``spec`` (extracting an FMU once); ``rng`` feeds
    an adapter's own draws (the A1's start perturbations)."""
    if spec.kind == "fmu":
        from benchmark.plants.fmu import FMUPlant

        return FMUPlant(spec)
    if spec.kind == "ssp":
        from benchmark.plants.composite import CompositePlant

        return CompositePlant(spec)
    kinds = adapters()
    if spec.kind not in kinds:
        raise UserInputError(
            plant_source(spec),
            field="plant.type",
            found=spec.kind,
            expected=f"one of {('fmu', *kinds)}",
        )
    return kinds[spec.kind](spec, rng)
