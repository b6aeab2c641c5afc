"""The agent plug-in API: what an agent is given and what it must do.

An agent is a class derived from :class:`Agent`, built from an :class:`AgentContext`.
The harness calls, per training step::

    action = agent.act(observation, explore=True)      # plant action (m,)
    next_observation, ... = env.step(action)
    agent.observe(observation, action, next_observation, terminated)
    agent.update()

and, to evaluate, ``agent.start_episode(slot)`` as each episode starts and
``agent.act_batch(observations, explore=False, slots=...)`` on the episodes stepped in
lockstep, ``(N, n) -> (N, m)`` (by default a loop over ``act``, so a plug-in agent need
not write it). An agent with figures of its own (a runtime-assurance wrapper's switches)
says after each call what it did (``step_record()``) and turns an episode's records into
figures (``episode_figures``). An agent that explores in training says how, from its
options as run (``exploration``): the run's manifest records it and the tables state
it. Observations are state errors ``s − s*`` (shape
``(n,)``, float64, in ``context.spec.state_names`` order); actions are in the plant's
units and must lie inside ``context.action_space``.
An agent computes its own training reward from ``(s, a, s')``; the environment's reward
is an evaluation figure only.

The context's spec, task, design and spaces are read-only copies of the run's: an agent
that changes one of their arrays in place fails with NumPy's ``ValueError`` (it copies
what it means to change). A cell seeds Python's, NumPy's and torch's global generators
from its seed (:func:`global_generators_seeded`), so an agent drawing from them repeats
with its seed; its own draws come from ``context.rng``.

Options come from the scenario file. An agent declares them in :meth:`Agent.option_schema`
and reads the checked values from ``self.options``; an unknown option or a value of the
wrong type or range is a :class:`~benchmark.errors.UserInputError` at construction (or
before, from :meth:`Agent.checked_options`).
"""

from __future__ import annotations

import copy
import dataclasses
import json
import random
from abc import ABC, abstractmethod
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

import gymnasium
import numpy as np
import torch

from benchmark.errors import ActionDtypeError, ActionShapeError, UserInputError
from benchmark.plants.interface import PlantSpec
from benchmark.plants.task import TaskSpec
from benchmark.safety.design import SafetyDesign

if TYPE_CHECKING:
    from benchmark.env.plant_env import PlantEnv

T = TypeVar("T")

REAL_KINDS = "iuf"
"""NumPy dtype kinds of real numbers, what an action may be: signed and unsigned
integers and floats."""
GLOBAL_STREAM = 13
"""Second word of the global generators' seed ``SeedSequence([seed, 13])`` of a cell."""


def read_only(value: T) -> T:
    """A copy of ``value`` whose NumPy arrays are read-only copies, also inside its
    dataclass fields, dicts, lists, tuples and a gymnasium ``Box``'s bounds: what the
    copy holds cannot change ``value``, nor be changed in place."""
    if isinstance(value, np.ndarray):
        frozen = value.copy()
        frozen.flags.writeable = False
        return frozen
    if isinstance(value, gymnasium.spaces.Box):
        space = copy.deepcopy(value)
        for attribute in vars(space).values():
            if isinstance(attribute, np.ndarray):
                attribute.flags.writeable = False
        return space
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = dataclasses.fields(value)
        changes = {f.name: read_only(getattr(value, f.name)) for f in fields if f.init}
        return dataclasses.replace(value, **changes)
    if isinstance(value, Mapping):
        return {k: read_only(v) for k, v in value.items()}
    if type(value) in (list, tuple):
        return type(value)(read_only(v) for v in value)
    return value


@dataclass
class AgentContext:
    """Everything an agent is built from.

    Attributes:
        spec: the plant's interface (names, bounds, control period).
        task: set point, safety box, failure box, resets.
        design: the safety design: ``F`` (m, n), ``P`` (n, n), ``alpha``, ``model.A/B``.
        observation_space: finite bounds of the observation (the state error).
        action_space: the plant's actuator range.
        rng: the agent's seeded generator; every random draw of the agent comes from it.
        options: the agent's options from the scenario file.
        torch_threads: threads the agent may use for torch.
    """

    spec: PlantSpec
    task: TaskSpec
    design: SafetyDesign
    observation_space: gymnasium.spaces.Box
    action_space: gymnasium.spaces.Box
    rng: np.random.Generator
    options: dict[str, Any] = field(default_factory=dict)
    torch_threads: int = 1

    @classmethod
    def for_env(
        cls,
        env: PlantEnv,
        design: SafetyDesign,
        rng: np.random.Generator,
        options: dict[str, Any] | None = None,
        torch_threads: int = 1,
    ) -> AgentContext:
        """The context of an agent on a :class:`benchmark.env.plant_env.PlantEnv`: its plant
        spec, task and (fixed) spaces; reset the env first so that its task's set point is
        the one its parameters give. Spec, task, design and spaces are :func:`read_only`
        copies: no agent can change what the run or another agent is given."""
        return cls(
            spec=read_only(env.plant_spec),
            task=read_only(env.task),
            design=read_only(design),
            observation_space=read_only(env.observation_space),
            action_space=read_only(env.action_space),
            rng=rng,
            options=dict(options or {}),
            torch_threads=torch_threads,
        )


@dataclass(frozen=True)
class Option:
    """One agent option.

    Attributes:
        default: value used when the scenario does not set the option.
        types: accepted Python types (an ``int`` is accepted where ``float`` is; a
            ``bool`` only where ``bool`` is listed).
        help: what the option does, with units.
        choices: the accepted values, or None.
        low, high: inclusive bounds of a number (or of every item of a list), or None.
        item: the type of every item when ``types`` is ``(list,)``.
    """

    default: Any
    types: tuple[type, ...]
    help: str
    choices: tuple[Any, ...] | None = None
    low: float | None = None
    high: float | None = None
    item: type | None = None


@dataclass(frozen=True)
class Exploration:
    """How an agent explores in training, as its run's manifest records it and its
    tables state it: either Gaussian noise on the DRL action (``action_noise_std``), or a
    way of its own (``method`` and ``description``).

    Attributes:
        action_noise_std: the std σ of the Gaussian noise on the DRL action in [-1, 1]
            (0: none, though the agent could), or None for an exploration of its own.
        method: the exploration's owner, e.g. ``"SB3 TD3"``; None with noise.
        description: what it does, e.g. ``"samples of its Gaussian policy"``.
        inner: for a wrapper, the name of the agent whose exploration this is.
    """

    action_noise_std: float | None = None
    method: str | None = None
    description: str | None = None
    inner: str | None = None

    def as_record(self) -> dict[str, Any]:
        """The fields that are set, as the manifest's JSON record."""
        return {k: v for k, v in self.__dict__.items() if v is not None}


@contextmanager
def global_generators_kept() -> Iterator[None]:
    """Put the states of Python's, NumPy's and torch's global generators back on exit
    (around an agent built only to be checked: a cell's draws stay its own)."""
    states = random.getstate(), np.random.get_state()  # noqa: NPY002 (the global generator)
    with torch.random.fork_rng(devices=[]):
        try:
            yield
        finally:
            random.setstate(states[0])
            np.random.set_state(states[1])  # noqa: NPY002


@contextmanager
def global_generators_seeded(seed: int) -> Iterator[None]:
    """Python's, NumPy's and torch's global generators seeded from ``seed`` (a cell's:
    ``SeedSequence([seed, 13])``), their states put back on exit (as
    :func:`global_generators_kept`)."""
    words = np.random.SeedSequence([seed, GLOBAL_STREAM]).generate_state(2)
    with global_generators_kept():
        random.seed(int(words[0]))
        np.random.seed(words)  # noqa: NPY002 (the global generator)
        torch.manual_seed(int(words[1]))
        yield


def real_actions(actions: Any, who: str, method: str) -> np.ndarray:
    """An agent's actions as a new float64 array, where they are real numbers.

    Raises:
        ActionDtypeError: actions of another dtype (complex, strings, objects, bools).
    """
    found = np.asarray(actions)
    if found.dtype.kind not in REAL_KINDS:
        raise ActionDtypeError(who, method, str(found.dtype))
    return np.array(found, dtype=np.float64)


def _type_ok(value: Any, types: tuple[type, ...]) -> bool:
    if isinstance(value, bool):
        return bool in types
    if float in types and isinstance(value, int):
        return True
    return isinstance(value, types)


def _describe(option: Option) -> str:
    if option.choices is not None:
        return "one of " + ", ".join(repr(c) for c in option.choices)
    names = " or ".join(t.__name__ for t in option.types)
    if option.item is not None:
        names += f" of {option.item.__name__}"
    if option.low is not None or option.high is not None:
        low = "-inf" if option.low is None else f"{option.low:g}"
        high = "inf" if option.high is None else f"{option.high:g}"
        names += f" in [{low}, {high}]"
    return names


def check_options(
    source: str, schema: Mapping[str, Option], given: Mapping[str, Any]
) -> dict[str, Any]:
    """The options ``given`` merged over the schema's defaults, after checking each one.

    Raises:
        UserInputError: an option the schema does not name, or a value of the wrong
            type, outside the allowed values or outside its bounds.
    """
    values = {name: option.default for name, option in schema.items()}
    for key, value in given.items():
        if key not in schema:
            raise UserInputError(
                source,
                field=f"options.{key}",
                found=key,
                expected="one of the options " + ", ".join(sorted(schema)) if schema else "none",
            )
        option = schema[key]
        items = value if isinstance(value, list) and option.item is not None else [value]
        item_types = (option.item,) if option.item is not None else option.types
        ok = _type_ok(value, option.types) and all(_type_ok(v, item_types) for v in items)
        if ok and option.choices is not None:
            ok = value in option.choices
        if ok and (option.low is not None or option.high is not None):
            ok = all(
                (option.low is None or v >= option.low)
                and (option.high is None or v <= option.high)
                for v in items
            )
        if not ok:
            raise UserInputError(
                source, field=f"options.{key}", found=value, expected=_describe(option)
            )
        values[key] = value
    return values


class Agent(ABC):
    """Base class of every agent.

    Subclasses set ``name`` (used in messages) and ``trains``, declare their options in
    :meth:`option_schema` and implement :meth:`act`. Agents that learn also implement
    :meth:`observe`, :meth:`update`, :meth:`save`, :meth:`load` and
    :meth:`parameter_count`; the defaults here suit an agent without learned state. An
    agent whose features or defaults come from the plant's knowledge (the plant file's
    ``knowledge``: :func:`benchmark.plants.bundle.plant_knowledge`, ``agent_defaults``)
    sets ``uses_knowledge``: the run's manifest and tables then name the knowledge it had.
    """

    name: ClassVar[str | None] = None
    trains: ClassVar[bool] = True
    uses_knowledge: ClassVar[bool] = False

    def __init__(self, context: AgentContext) -> None:
        self.context = context
        self.options = self.checked_options(context)

    @classmethod
    def source(cls) -> str:
        """How messages name this agent: ``"agent <name>"``."""
        return f"agent {cls.name or cls.__name__}"

    @classmethod
    def option_schema(cls, context: AgentContext) -> dict[str, Option]:
        """The options this agent accepts on ``context``'s plant (name -> Option)."""
        return {}

    @classmethod
    def checked_options(cls, context: AgentContext) -> dict[str, Any]:
        """``context.options`` over the schema's defaults, checked without building the
        agent (a harness can call it before a run). An agent whose options constrain
        each other extends it.

        Raises:
            UserInputError: an unknown option or a bad value.
        """
        return check_options(cls.source(), cls.option_schema(context), context.options)

    @classmethod
    def options_as_run(cls, context: AgentContext) -> dict[str, Any]:
        """The options as a run's manifest records them: :meth:`checked_options`, and
        where the agent's library fills in defaults of its own (stable-baselines3's
        hyperparameters), the values it resolved. The default: the checked options."""
        return cls.checked_options(context)

    @classmethod
    def exploration(cls, options: Mapping[str, Any]) -> Exploration | None:
        """How the agent explores in training with ``options`` (:meth:`options_as_run`'s),
        for the manifest and the tables; None for an agent that does not (the default)."""
        return None

    @abstractmethod
    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        """The plant action (m,) for an observation (n,), inside ``action_space``."""

    def act_batch(
        self, observations: np.ndarray, explore: bool, slots: np.ndarray | None = None
    ) -> np.ndarray:
        """Plant actions ``(N, m)`` for observations ``(N, n)``, row ``i`` the action for
        row ``i`` (many episodes stepped in lockstep). ``slots`` ``(N,)``: in batched
        evaluation, the slot whose episode each row continues (see :meth:`start_episode`),
        for an agent whose action depends on its episode so far; None elsewhere. This
        default calls :meth:`act` on each row in order, so it makes the same draws as
        ``N`` calls, and copies each action (an ``act`` may reuse its output array);
        an agent that can act on the batch at once overrides it.

        Raises:
            ActionShapeError: an action of ``act`` not of shape ``(m,)``.
            ActionDtypeError: an action of ``act`` not of real numbers (:func:`real_actions`).
        """
        shape, who = (self.context.spec.n_action,), self.source()
        actions = []
        for observation in observations:
            action = np.asarray(self.act(observation, explore))
            if action.shape != shape:
                raise ActionShapeError(who, "act", action.shape, shape)
            actions.append(real_actions(action, who, "act"))
        if not actions:
            return np.empty((0, *shape))
        return np.stack(actions)

    def start_episode(self, slot: int = 0) -> None:  # noqa: B027 (a no-op default)
        """An evaluation episode starts in ``slot`` (0 one episode at a time; the slot of a
        batch, whose rows :meth:`act_batch` then gets with their ``slots``). An agent whose
        action depends on its episode so far (a switching state) starts that slot's
        afresh; the default keeps nothing."""

    def step_record(self) -> dict[str, np.ndarray]:
        """What the last :meth:`act` or :meth:`act_batch` call did, for the agent's own
        evaluation figures (:meth:`episode_figures`): name -> array ``(N,)``, one entry
        per row of the call (one after :meth:`act`). The evaluation reads it after every
        call and stacks each episode's entries; the default records nothing."""
        return {}

    def episode_figures(
        self, records: Mapping[str, np.ndarray], control_period: float
    ) -> dict[str, float]:
        """The agent's own figures of one evaluation episode, from its
        :meth:`step_record` entries stacked over the episode's steps (name -> ``(T,)``)
        and the control period (s). They join the episode's row; the tables show those
        that :data:`benchmark.report.metrics.AGENT_METRICS` declares. The default has
        none."""
        return {}

    def training_counts(self) -> dict[str, float]:
        """What the agent's own safety mechanism did over its training acts so far
        (``explore=True``), as cumulative counts: name -> count. The cell records them
        at every checkpoint beside its violation counts; the tables show those that
        :data:`benchmark.report.metrics.TRAINING_COUNTS` declares (a simplex's
        ``fallback_steps`` and ``switches``, a CBF filter's ``interventions`` and
        ``infeasible_steps``). The default has none."""
        return {}

    def observe(  # noqa: B027 (a no-op default: agents that do not learn keep nothing)
        self,
        observation: np.ndarray,
        action: np.ndarray,
        next_observation: np.ndarray,
        terminated: bool,
    ) -> None:
        """Record a real transition; ``action`` is what :meth:`act` returned."""

    def update(self) -> dict[str, float]:
        """One training update; returns its losses (empty when nothing was trained)."""
        return {}

    def save(self, path: Path) -> None:
        """Write the agent's learned state to ``path`` (here: its name and options)."""
        Path(path).write_text(json.dumps({"agent": self.source(), "options": self.options}))

    def load(self, path: Path) -> None:
        """Read a state written by :meth:`save` of the same agent class."""
        saved = json.loads(Path(path).read_text())
        if saved.get("agent") != self.source():
            raise UserInputError(
                str(path), field="agent", found=saved.get("agent"), expected=self.source()
            )

    def parameter_count(self) -> int:
        """Number of trained parameters (0 for an agent that does not learn)."""
        return 0
