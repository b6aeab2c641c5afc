"""Bundled plants: one folder per plant under ``benchmark/plants/``, found by discovery.

A plant folder ``benchmark/plants/<name>/`` holds its plant file ``plant.yaml`` and an
``__init__.py`` that defines ``BUNDLE``, a :class:`PlantBundle`: what the harness and the
agents know about this plant beyond its plant file (its analytic linear models, its
physics knowledge for PhyN, the bound model of its nonlinear step for certification,
the learning agents' defaults on it, and, for a simulator that is not an FMU, the
adapter that opens it). Adding a plant is adding such a folder;
nothing else in the harness names a plant.

Nothing is found by a plant's name: a plant file names each choice. ``plant.type`` names
an adapter, ``design.linear_model`` a linear model, and ``knowledge`` the bundle whose
physics knowledge (network features, symmetry, the step's bound model) and agent
defaults apply (``knowledge: cartpole``), or ``generic``:
:func:`~benchmark.plants.knowledge.generic_knowledge` and the agents' own defaults. So a
copy of a bundled plant's file under another name keeps its knowledge by saying so.

The knowledge and the analytic linear models of a bundled FMU plant assume its FMU's
units (the cart-pole's ``theta`` in radians): a plant file that names them over another
FMU must declare the same units for the states, actions and parameters the two share by
name (:func:`check_units`).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from functools import cache
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from benchmark.errors import UserInputError
from benchmark.plants.interface import Plant, PlantSpec, plant_source
from benchmark.plants.knowledge import (
    GENERIC,
    KnowledgeSpec,
    generic_knowledge,
    task_asymmetry,
)
from benchmark.plants.linear_model import FINITE_DIFFERENCE, LinearModel, finite_difference_model
from benchmark.plants.step_bounds import StepEnclosure
from benchmark.plants.task import TaskSpec

PLANTS_DIR = Path(__file__).resolve().parent
PLANT_FILE = "plant.yaml"

LinearModelFactory = Callable[[Mapping[str, float], float], LinearModel]
"""``(plant parameters, dt [s]) -> LinearModel``."""
KnowledgeFactory = Callable[[PlantSpec, gymnasium.spaces.Box], KnowledgeSpec]
"""``(plant spec, observation space) -> KnowledgeSpec``."""
Adapter = Callable[[PlantSpec, np.random.Generator | None], Plant]
"""``(plant spec, generator for the plant's own draws) -> Plant``."""
BatchOpener = Callable[[list[Plant]], Any]
"""``(the adapter's plants) -> PlantBatch``: a batched plant that steps them together
(:func:`~benchmark.plants.batched.open_plant_batch`)."""
StepBoundsFactory = Callable[[PlantSpec, Mapping[str, float]], StepEnclosure]
"""``(plant spec, plant parameters) -> StepEnclosure``: the plant's one-period step in
floats and as a sound Taylor model (``benchmark certify --model plant``)."""


@dataclass(frozen=True)
class AgentDefaults:
    """The learning agents' defaults on one plant (METHOD §4); an option set in a
    scenario overrides them.

    Attributes:
        gamma: discount factor, or None for the DDPG core's default (0.4).
        reward_scale: factor on the training reward.
        phyn_actor_hidden, phyn_critic_hidden: PhyN hidden widths.
    """

    gamma: float | None = None
    reward_scale: float = 1.0
    phyn_actor_hidden: tuple[int, ...] = (128, 128)
    phyn_critic_hidden: tuple[int, ...] = (128, 128)


@dataclass(frozen=True)
class PlantBundle:
    """What a bundled plant's folder provides (see the module docstring).

    Attributes:
        name: the plant's name, as in its plant file's ``name`` and the folder's name.
        linear_models: analytic linear models by the name a plant file's
            ``design.linear_model`` gives.
        knowledge: the plant's physics knowledge for PhyN networks (what a plant file
            with ``knowledge: <name>`` gets).
        agent_defaults: the learning agents' defaults on this plant (likewise).
        step_bounds: the bound model of the plant's nonlinear step (likewise; None: the
            plant has none, and ``certify --model plant`` refuses it).
        adapter: opens the simulator of plant-file ``type: <name>`` (None: an FMU plant).
        batch: opens the batched plant of the adapter's plants (None: a loop over them).
        batch_size: the most instances that batch should hold (None: the loop's limit).
    """

    name: str
    linear_models: Mapping[str, LinearModelFactory] = field(default_factory=dict)
    knowledge: KnowledgeFactory = generic_knowledge
    agent_defaults: AgentDefaults = AgentDefaults()
    step_bounds: StepBoundsFactory | None = None
    adapter: Adapter | None = None
    batch: BatchOpener | None = None
    batch_size: int | None = None

    @property
    def plant_file(self) -> Path:
        return PLANTS_DIR / self.name / PLANT_FILE


@cache
def bundles() -> dict[str, PlantBundle]:
    """Every bundled plant by name: the folders of ``benchmark/plants/`` with a plant file."""
    found: dict[str, PlantBundle] = {}
    for folder in sorted(PLANTS_DIR.iterdir()):
        if (folder / PLANT_FILE).is_file() and (folder / "__init__.py").is_file():
            module = importlib.import_module(f"{__package__}.{folder.name}")
            bundle: PlantBundle = module.BUNDLE
            if bundle.name != folder.name:
                raise RuntimeError(f"{folder}: BUNDLE.name is {bundle.name!r}, not the folder's")
            found[bundle.name] = bundle
    return found


def knowledge_names() -> tuple[str, ...]:
    """The values a plant file's ``knowledge`` may take: every bundle's name, and
    :data:`GENERIC`."""
    return (*bundles(), GENERIC)


def _knowledge_bundle(spec: PlantSpec) -> PlantBundle | None:
    """The bundle ``spec.knowledge`` names, or None for :data:`GENERIC`."""
    if spec.knowledge == GENERIC:
        return None
    if spec.knowledge not in bundles():
        raise UserInputError(
            plant_source(spec),
            field="knowledge",
            found=spec.knowledge,
            expected=f"one of {knowledge_names()}",
        )
    return bundles()[spec.knowledge]


def check_knowledge(spec: PlantSpec) -> None:
    """Refuse a ``knowledge`` that does not fit ``spec``'s plant: one that names a state
    the plant lacks (the cart-pole's ``theta``), at the plant file's ``knowledge``."""
    bundle = _knowledge_bundle(spec)
    if bundle is None:
        return
    bounds = gymnasium.spaces.Box(spec.state_low, spec.state_high, dtype=np.float64)
    try:
        bundle.knowledge(spec, bounds)
    except KeyError as exc:
        raise UserInputError(
            plant_source(spec),
            field="knowledge",
            found=spec.knowledge,
            expected=f"knowledge that fits this plant ({exc.args[0]}), or {GENERIC!r}",
        ) from None


@cache
def _bundled_units(name: str) -> dict[tuple[str, str], tuple | None]:
    """The units of bundle ``name``'s FMU variables, by ``(plant-file group, variable)``
    for its plant file's ``state``, ``action`` and ``parameters``
    (:func:`~benchmark.plants.ssd.unit_of`); empty for a bundle that is not one FMU (an
    adapter, an SSP system) or whose FMU is not built."""
    from benchmark.config_file import read_yaml
    from benchmark.plants.fmu_model import check_fmu_file
    from benchmark.plants.ssd import unit_of

    plant_file = bundles()[name].plant_file
    plant = read_yaml(plant_file)["plant"]
    if plant["type"] != "fmu" or not (plant_file.parent / plant["fmu"]).is_file():
        return {}
    md = check_fmu_file(plant_file.parent / plant["fmu"], str(plant_file))
    by_name = {v.name: v for v in md.modelVariables}
    return {
        (group, variable): unit_of(md, by_name[variable])
        for group in ("state", "action", "parameters")
        for variable in plant.get(group, [])
        if variable in by_name
    }


def check_units(spec: PlantSpec, linear_model: str) -> None:
    """Refuse a ``knowledge`` or ``design.linear_model`` of a bundled FMU plant over an FMU
    that declares another unit than the bundle's FMU for a state, action or parameter of
    the same name (``theta`` in degrees under the cart-pole's knowledge, which assumes
    radians). A variable without a unit on either side is not compared; an FMU plant file
    whose FMU is missing is left to the FMU's own checks."""
    from benchmark.plants.fmu_model import check_fmu_file
    from benchmark.plants.ssd import same_unit, unit_of

    if spec.kind != "fmu" or spec.fmu_path is None or not spec.fmu_path.is_file():
        return
    owners = {m: b.name for b in bundles().values() for m in b.linear_models}
    named = [("knowledge", spec.knowledge), ("design.linear_model", owners.get(linear_model))]
    references = [(f, b, _bundled_units(b)) for f, b in named if b in bundles()]
    if not any(units for _, _, units in references):
        return
    source = plant_source(spec)
    md = check_fmu_file(spec.fmu_path, source)
    by_name = {v.name: v for v in md.modelVariables}
    groups = {
        "state": spec.state_names,
        "action": spec.action_names,
        "parameters": spec.parameter_names,
    }
    for field_name, bundle, units in references:
        for group, names in groups.items():
            for name in names:
                if (group, name) not in units or name not in by_name:
                    continue
                theirs, ours = units[(group, name)], unit_of(md, by_name[name])
                if theirs is None or ours is None or same_unit(theirs, ours):
                    continue
                chosen = linear_model if field_name == "design.linear_model" else bundle
                raise UserInputError(
                    source,
                    field=field_name,
                    found=f"{chosen}, which assumes {name} in {theirs[0]!r} (the unit in "
                    f"{bundle}'s FMU), over {spec.fmu_path.name}, which declares {name} "
                    f"(plant.{group}) in {ours[0]!r}",
                    expected="a bundle whose FMU declares the units of this one, or "
                    f"{GENERIC!r} knowledge and {FINITE_DIFFERENCE!r} linear model",
                )


def plant_knowledge(
    spec: PlantSpec, task: TaskSpec, observation_space: gymnasium.spaces.Box
) -> KnowledgeSpec:
    """The physics knowledge that ``spec.knowledge`` names, on ``spec``'s plant: without
    its odd symmetry where ``task`` or the spaces break it
    (:func:`~benchmark.plants.knowledge.task_asymmetry`)."""
    bundle = _knowledge_bundle(spec)
    factory = bundle.knowledge if bundle is not None else generic_knowledge
    knowledge = factory(spec, observation_space)
    broken = task_asymmetry(spec, task, observation_space) if knowledge.odd_symmetric else None
    if broken is None:
        return knowledge
    return replace(
        knowledge,
        odd_symmetric=False,
        rationale=f"{broken}, so the odd symmetry of the {spec.knowledge} knowledge does not "
        f"carry over ({knowledge.rationale})",
    )


def agent_defaults(spec: PlantSpec) -> AgentDefaults:
    """The learning agents' defaults of the bundle ``spec.knowledge`` names (the agents'
    own for :data:`GENERIC`)."""
    bundle = _knowledge_bundle(spec)
    return bundle.agent_defaults if bundle is not None else AgentDefaults()


def step_bounds_of(spec: PlantSpec) -> StepBoundsFactory:
    """The bound model of the plant's step that its ``knowledge`` bundle declares;
    refused for :data:`GENERIC` and for a bundle that declares none."""
    bundle = _knowledge_bundle(spec)
    if bundle is None or bundle.step_bounds is None:
        with_bounds = sorted(name for name, b in bundles().items() if b.step_bounds is not None)
        raise UserInputError(
            plant_source(spec),
            field="knowledge",
            found=f"{spec.knowledge} (declares no bound model of the plant's nonlinear step)",
            expected=f"a plant whose knowledge bundle declares one for --model plant "
            f"({', '.join(with_bounds)}); certify this plant with --model linear",
        )
    return bundle.step_bounds


def analytic_linear_models() -> dict[str, LinearModelFactory]:
    """Every bundled plant's analytic linear models, by name."""
    return {name: f for b in bundles().values() for name, f in b.linear_models.items()}


def adapters() -> dict[str, Adapter]:
    """The non-FMU simulator adapters, by plant-file ``type``."""
    return {name: b.adapter for name, b in bundles().items() if b.adapter is not None}


def linear_model_for(
    name: str,
    plant: Plant | None,
    params: Mapping[str, float] | None,
    dt: float,
    set_point: np.ndarray | None,
    source: str = "design",
) -> LinearModel:
    """The linear model named by ``DesignSpec.linear_model``.

    Args:
        name: an analytic model of a bundled plant (``"cartpole"``, ``"a1_com"``) or
            ``"finite_difference"``.
        plant: the plant (needed by ``"finite_difference"``, and by an analytic model when
            ``params`` is None).
        params: plant parameters for the analytic models (default ``plant.parameters()``).
        dt: seconds per step of the analytic models; the finite-difference model always
            steps one control period of the plant.
        set_point: operating state of the finite-difference model, shape ``(n,)``.
        source: the file whose ``design.linear_model`` names the model, for messages.
    """
    if name == FINITE_DIFFERENCE:
        if plant is None or set_point is None:
            raise ValueError("the finite-difference model needs a plant and a set point")
        return finite_difference_model(plant, set_point)
    analytic = analytic_linear_models()
    if name not in analytic:
        raise UserInputError(
            source,
            field="design.linear_model",
            found=name,
            expected=f"one of {(*sorted(analytic), FINITE_DIFFERENCE)}",
        )
    if params is None:
        params = plant.parameters() if plant is not None else {}
    try:
        return analytic[name](params, dt)
    except UserInputError as exc:
        raise UserInputError(
            source, field="design.linear_model", found=name, expected=exc.message()
        ) from None
