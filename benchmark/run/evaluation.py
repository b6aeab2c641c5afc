"""The evaluation protocol: deterministic rollouts of an agent under a test condition.

Three kinds of episodes (:data:`~benchmark.report.metrics.EVALUATION_KINDS`), each turned
into one row of metrics (:mod:`benchmark.report.metrics`):

* ``omega``: ``episodes`` starts drawn uniformly inside the envelope
  Ω = {e : eᵀPe ≤ 1} of the safety design, intersected with the task's reset range
  (:func:`~benchmark.run.omega_starts.omega_start`), where Theorem 5.3 promises safety;
* ``reset``: ``episodes`` starts drawn from the task's reset range by the environment;
* ``grid``: the authors' envelope test (METHOD §6): a ``size × size`` grid over two
  states spanning the safety box, the other states at the set point, ``steps``-long
  rollouts; each start's outcome is "stayed in envelope", "left envelope, stayed safe"
  or "violated".

What one evaluation runs is an :class:`EvaluationPlan`, built once from the validated
scenario (:meth:`EvaluationPlan.from_scenario`). Every start and every reset seed
depends only on the run seed, the condition and the episode index, so every agent and
every checkpoint faces the same episodes: random-start episode ``k`` of either kind
resets with :func:`episode_seed` ``(run seed, condition, k)`` (so the ``omega`` and
``reset`` episodes ``k`` meet the same disturbance draws, from different starts), grid
start ``k`` with ``(run seed, condition, episodes + k)``.

Agents act with ``explore=False``, batched (:func:`rollouts_batched`): a pool of slots
of a :class:`~benchmark.env.batched_env.PlantEnvBatch`, each running episodes one after
another and refilled the moment one ends, all running slots stepped in lockstep with one
``act_batch`` call per step. The batch interleaves episodes: a policy that keeps
per-episode state is told each episode's start (an agent's ``start_episode(slot)``) and
each row's slot (``act(observations, slots=...)``). The same episodes one at a time on a
:class:`~benchmark.env.plant_env.PlantEnv` are the test oracle and ``make perf``'s
baseline (:mod:`benchmark.run.evaluation_oracle`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Protocol

import numpy as np

from benchmark.env.batched_env import PlantEnvBatch
from benchmark.env.variations import BetaDisturbance
from benchmark.plants.batched import batch_size_limit, has_own_batch
from benchmark.plants.interface import PlantSpec, plant_warnings
from benchmark.plants.task import TaskSpec
from benchmark.report.metrics import episode_metrics_batch
from benchmark.run.episode import BatchPolicy
from benchmark.run.omega_starts import omega_start
from benchmark.run.scenario import Scenario
from benchmark.safety.design import SafetyDesign
from benchmark.scenario_file import EnvelopeGrid, TestCondition

START_KINDS = ("omega", "reset")
"""The random-start kinds (module docstring), in the default order of the scenario's
``evaluation.start_kinds``."""
EpisodeStart = Callable[[int], None]
"""Called with the slot when an episode starts (an agent's ``start_episode``)."""
Rollout = tuple[np.ndarray, np.ndarray, str | None, int]
"""An episode: true errors ``(T+1, n)`` (start included), actions ``(T, m)``, its
failure (None, ``"fall"``, the plant's reason or
:data:`~benchmark.errors.NONFINITE_ACTION`) and the plant's warnings over it (calls whose
result its simulator flagged but used, :func:`~benchmark.plants.interface.plant_warnings`).
A plant failure at the reset is an episode of no step (``T = 0``, the requested start)
with that failure; an episode the agent ended with a non-finite action has the steps
before it."""
EpisodeDone = Callable[[int, Rollout], None]
"""Called with an episode's index in its evaluation and the episode, when it has ended."""
SlotGroups = tuple[Sequence[int], Sequence[Sequence[int]]]
"""Slots that run the plans of their group only: each slot's group, and each group's
plan indices (e.g. one condition's slots and episodes of a batch over several)."""

METRICS_BATCH = 512
"""Episodes whose metrics an evaluation measures at once
(:func:`~benchmark.report.metrics.episode_metrics_batch`): their errors stacked, 2.5 MB
for 512 grid episodes of 150 steps, a few times that while measured."""


@dataclass(frozen=True)
class EvaluationPlan:
    """What an evaluation under each test condition runs (module docstring).

    Attributes:
        conditions: the test conditions, in the scenario's order (condition ``c`` keys
            its episodes' seeds with ``c``).
        start_kinds: the random-start kinds, in row order (:data:`START_KINDS`).
        episodes: random-start episodes of each kind.
        episode_steps: the most steps of a random-start episode.
        grid: the envelope grid, its ``size`` the one the budget chose, or None.
        trajectories: episodes of the first start kind whose trajectories are kept.
        last_only: indices of the conditions evaluated at the last checkpoint only (a
            test grid's cells, unless it asks for every checkpoint).
        skipped: indices of the conditions this checkpoint does not evaluate.
    """

    conditions: tuple[TestCondition, ...]
    start_kinds: tuple[str, ...]
    episodes: int
    episode_steps: int
    grid: EnvelopeGrid | None
    trajectories: int
    last_only: frozenset[int] = frozenset()
    skipped: frozenset[int] = frozenset()

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> EvaluationPlan:
        """The plan of a validated scenario, with its chosen budget."""
        file = scenario.file
        test_grid = file.test_grid
        return cls(
            conditions=tuple(file.test_conditions),
            start_kinds=tuple(file.evaluation.start_kinds),
            episodes=scenario.eval_episodes,
            episode_steps=scenario.eval_episode_steps,
            grid=scenario.grid,
            trajectories=file.evaluation.trajectories,
            last_only=file.grid_cells
            if test_grid and not test_grid.every_checkpoint
            else frozenset(),
        )

    def at_checkpoint(self, last: bool) -> EvaluationPlan:
        """The plan at a checkpoint: the grid at the last one, or at every one if it
        says so; the conditions of :attr:`last_only` skipped before the last one;
        trajectories kept at the last one only."""
        grid = self.grid if self.grid is not None and (last or self.grid.every_checkpoint) else None
        return replace(
            self,
            grid=grid,
            trajectories=self.trajectories if last else 0,
            skipped=frozenset() if last else self.last_only,
        )

    @property
    def episodes_per_condition(self) -> int:
        """Episodes of one condition's evaluation with the grid."""
        grid = 0 if self.grid is None else self.grid.size**2
        return len(self.start_kinds) * self.episodes + grid

    @property
    def steps_per_condition(self) -> tuple[int, int]:
        """Environment steps of one condition's evaluation at most: the random starts',
        and the grid's (0 without one)."""
        grid = 0 if self.grid is None else self.grid.size**2 * self.grid.steps
        return len(self.start_kinds) * self.episodes * self.episode_steps, grid


@dataclass(frozen=True)
class EpisodePlan:
    """One evaluation episode to run.

    Attributes:
        kind: ``"omega"``, ``"reset"`` or ``"grid"``.
        index: the episode's index within its kind.
        seed: its reset seed (:func:`episode_seed`).
        start: the start error ``(n,)``, or None for the environment's own reset draw.
        steps: the most steps it takes.
    """

    kind: str
    index: int
    seed: int
    start: np.ndarray | None
    steps: int


@lru_cache(maxsize=16_384)
def episode_seed(run_seed: int, condition: int, episode: int) -> int:
    """The reset seed of one evaluation episode, independent of agent and checkpoint (the
    last 16,384 kept: every checkpoint asks for the same ones)."""
    return int(np.random.SeedSequence([run_seed, condition, episode]).generate_state(1)[0])


def grid_starts(spec: PlantSpec, task: TaskSpec, grid: EnvelopeGrid) -> np.ndarray:
    """The grid's starts over its two states spanning the safety box, ``(size², n)``."""
    axes = []
    for name in grid.states:
        i = spec.state_index(name)
        axes.append(np.linspace(task.safety_low[i], task.safety_high[i], grid.size))
    a, b = np.meshgrid(*axes, indexing="ij")
    starts = np.zeros((grid.size * grid.size, spec.n_state))
    starts[:, spec.state_index(grid.states[0])] = a.ravel()
    starts[:, spec.state_index(grid.states[1])] = b.ravel()
    return starts


def episode_plans(
    spec: PlantSpec,
    task: TaskSpec,
    design: SafetyDesign,
    plan: EvaluationPlan,
    run_seed: int,
    condition: int,
) -> list[EpisodePlan]:
    """The episodes of one evaluation, in row order: ``plan.episodes`` of each start kind,
    then the grid (module docstring)."""
    episodes = []
    for kind in plan.start_kinds:
        for k in range(plan.episodes):
            start = omega_start(design, task, run_seed, condition, k) if kind == "omega" else None
            seed = episode_seed(run_seed, condition, k)
            episodes.append(EpisodePlan(kind, k, seed, start, plan.episode_steps))
    if plan.grid is not None:
        for k, start in enumerate(grid_starts(spec, task, plan.grid)):
            seed = episode_seed(run_seed, condition, plan.episodes + k)
            episodes.append(EpisodePlan("grid", k, seed, start, plan.grid.steps))
    return episodes


def evaluation_batch_size(spec: PlantSpec, episodes: int) -> int:
    """Slots of the batch that evaluates ``episodes`` episodes at a time: all of them, up
    to the plant's :func:`~benchmark.plants.batched.batch_size_limit` (then slots run
    several episodes each)."""
    return max(1, min(episodes, batch_size_limit(spec)))


def condition_groups(scenario: Scenario, plan: EvaluationPlan) -> list[tuple[int, ...]]:
    """The test conditions (indices) that one batch evaluates together: for a plant with
    a batch of its own (:func:`~benchmark.plants.batched.has_own_batch`: the A1's, whose
    vectorised tick pays from many robots), a test grid's cells, as many at a time as the
    batch holds (each with :attr:`EvaluationPlan.episodes_per_condition` slots), unless
    a cell draws once per run (a Beta disturbance); every other condition alone."""
    spec = scenario.plant.spec
    cells = sorted(plan.last_only)
    drawn_per_run = any(
        isinstance(v, BetaDisturbance)
        for c in cells
        for v in scenario.test_variations[c].prototypes
    )
    if not has_own_batch(spec) or drawn_per_run:
        cells = []
    per_batch = max(1, batch_size_limit(spec) // max(1, plan.episodes_per_condition))
    alone = [(c,) for c in range(len(plan.conditions)) if c not in cells]
    grouped = [tuple(cells[i : i + per_batch]) for i in range(0, len(cells), per_batch)]
    return sorted(alone + grouped)


def conditions_batch(
    scenario: Scenario, conditions: Sequence[int], slots: int, episode_steps: int
) -> PlantEnvBatch:
    """The batch that evaluates ``conditions`` together (:func:`evaluate_conditions`):
    ``slots`` slots per condition, in order, each with its condition's variations."""
    per_slot = [scenario.test_variations[c].copies() for c in conditions for _ in range(slots)]
    return PlantEnvBatch(
        scenario.plant,
        size=len(per_slot),
        episode_steps=episode_steps,
        one_run=True,
        slot_variations=per_slot,
    )


class EvaluatedAgent(Protocol):
    """An agent told each episode's start and read for figures of its own
    (:meth:`agents.api.Agent.start_episode`, :meth:`agents.api.Agent.step_record`,
    :meth:`agents.api.Agent.episode_figures`)."""

    def start_episode(self, slot: int = 0) -> None: ...

    def step_record(self) -> dict[str, np.ndarray]: ...

    def episode_figures(
        self, records: Mapping[str, np.ndarray], control_period: float
    ) -> dict[str, float]: ...


class StepRecords:
    """An agent's step records of the running episode of each slot: after every action
    call :meth:`add` stores the call's entries at the rows' slots and steps; when a slot's
    episode ends, :meth:`finish` takes its ``(T,)`` arrays, which ``ended`` then holds for
    the ``done`` callback. An agent that records nothing costs one call per step."""

    def __init__(self, agent: EvaluatedAgent, slots: int, longest: int) -> None:
        self.agent = agent
        self.shape = (slots, longest)
        self.buffers: dict[str, np.ndarray] = {}
        self.ended: dict[str, np.ndarray] = {}

    def add(self, rows: np.ndarray, steps: np.ndarray) -> None:
        """Store the last call's record: its row ``j`` at slot ``rows[j]``, step
        ``steps[j]``."""
        for name, value in self.agent.step_record().items():
            buffer = self.buffers.get(name)
            if buffer is None:
                buffer = self.buffers[name] = np.zeros(self.shape, dtype=np.asarray(value).dtype)
            buffer[rows, steps] = value

    def finish(self, slot: int, steps: int) -> None:
        """Set ``ended`` to the records of ``slot``'s episode of ``steps`` steps."""
        self.ended = {name: b[slot, :steps].copy() for name, b in self.buffers.items()}

    def figures(self, control_period: float) -> dict[str, float]:
        """The agent's figures of the episode that just ended (none where it recorded
        nothing)."""
        return self.agent.episode_figures(self.ended, control_period) if self.ended else {}


class EpisodeRows:
    """The rows of one evaluation, gathered as its episodes end (:meth:`done`): each
    episode's row of metrics (measured :data:`METRICS_BATCH` episodes at a time) and
    agent figures, the kept trajectories, the progress calls, and the seconds spent here
    rather than in rollouts.

    Args:
        spec, task: the plant's spec and the evaluation's task.
        design: the safety design the metrics measure against.
        episodes: the episodes, in row order.
        plan: the plan they are of (its trajectories to keep: of its first start kind).
        records: the agent's step records, or None.
        progress: called with the steps of each episode as it ends, or None.
    """

    def __init__(
        self,
        spec: PlantSpec,
        task: TaskSpec,
        design: SafetyDesign,
        episodes: Sequence[EpisodePlan],
        plan: EvaluationPlan,
        records: StepRecords | None = None,
        progress: Callable[[int], None] | None = None,
    ) -> None:
        self.spec, self.task, self.design = spec, task, design
        self.start_columns = [f"start_{name}" for name in spec.state_names]
        self.tracked = spec.state_index(task.tracked_state) if task.tracked_state else None
        self.episodes = episodes
        self.kept_kind = plan.start_kinds[0] if plan.start_kinds else None
        self.trajectories = plan.trajectories
        self.records, self.progress = records, progress
        self.rows: list[dict | None] = [None] * len(episodes)
        self.kept: dict[int, dict] = {}
        self.unmeasured: list[tuple[int, np.ndarray, str | None, dict]] = []
        self.seconds = 0.0

    def head(self, p: int, errors: np.ndarray) -> dict:
        """The row's first entries: its kind, its index and its start."""
        row = {"kind": self.episodes[p].kind, "episode": self.episodes[p].index}
        row.update(zip(self.start_columns, errors[0].tolist(), strict=True))
        return row

    def done(self, p: int, episode: Rollout) -> None:
        """Episode ``p`` ended (an :data:`EpisodeDone`)."""
        t0 = time.perf_counter()
        errors, actions, failure, warnings = episode
        figures = {} if self.records is None else self.records.figures(self.spec.control_period)
        self.measured(p, errors, failure, {"plant_warnings": warnings, **figures})
        plan = self.episodes[p]
        if plan.kind == self.kept_kind and plan.index < self.trajectories:
            self.kept[p] = {
                "kind": plan.kind,
                "episode": plan.index,
                "errors": errors,
                "actions": actions,
            }
        if self.progress is not None:
            self.progress(len(actions))
        self.seconds += time.perf_counter() - t0

    def measured(self, p: int, errors: np.ndarray, failure: str | None, figures: dict) -> None:
        """Queue episode ``p`` for its metrics, measured with the next
        :data:`METRICS_BATCH` (:meth:`measure`)."""
        self.unmeasured.append((p, errors, failure, figures))
        if len(self.unmeasured) >= METRICS_BATCH:
            self.measure()

    def measure(self) -> None:
        """The rows of the queued episodes."""
        metrics = episode_metrics_batch(
            [errors for _, errors, _, _ in self.unmeasured],
            self.task,
            [failure for _, _, failure, _ in self.unmeasured],
            self.design,
            self.spec.control_period,
            self.tracked,
        )
        for (p, errors, _, figures), values in zip(self.unmeasured, metrics, strict=True):
            self.rows[p] = {**self.head(p, errors), **values, **figures}
        self.unmeasured.clear()

    def finish(self) -> tuple[list[dict], list[dict]]:
        """Every row, in row order, and the kept trajectories."""
        if self.unmeasured:
            self.measure()
        return list(self.rows), [self.kept[p] for p in sorted(self.kept)]


def rollouts_batched(
    envs: PlantEnvBatch,
    act: BatchPolicy,
    plans: Sequence[EpisodePlan],
    done: EpisodeDone,
    started: EpisodeStart | None = None,
    records: StepRecords | None = None,
    groups: SlotGroups | None = None,
) -> None:
    """Run ``plans`` on the slots of ``envs`` in lockstep (module docstring): each slot
    takes the next plan of its group when its episode ends (``started`` is called with
    the slot); ``done`` is called as episodes end, with the episode's step records in
    ``records`` (one slot per slot of ``envs``, as long as the longest plan).
    ``groups``: each slot's group and each group's plans (:data:`SlotGroups`); None: one
    group of every slot and plan."""
    if not plans:
        return
    size, n, m = envs.size, envs.plant_spec.n_state, envs.plant_spec.n_action
    longest = max(plan.steps for plan in plans)
    errors = np.empty((size, longest + 1, n))
    actions = np.empty((size, longest, m))
    observations = np.zeros((size, n))
    plan_of = np.zeros(size, dtype=np.int64)
    limit = np.zeros(size, dtype=np.int64)
    taken = np.zeros(size, dtype=np.int64)
    if groups is None:
        groups = ([0] * size, [range(len(plans))])
    queues = [iter(group) for group in groups[1]]
    pending = [queues[group] for group in groups[0]]

    def ended(p: int, slot: int, steps: int, failure: str | None) -> None:
        """Plan ``p``'s episode in ``slot`` ended, ``steps`` steps in, with ``failure``."""
        if records is not None:
            records.finish(slot, steps)
        warned = plant_warnings(envs.plants.plants[slot])
        done(p, (errors[slot, : steps + 1].copy(), actions[slot, :steps].copy(), failure, warned))

    def start(slot: int) -> bool:
        """Start the next plan that takes a step in ``slot``; False when none is left."""
        for p in pending[slot]:
            plan = plans[p]
            options = None if plan.start is None else {"error": plan.start}
            obs, info = envs.reset(slot, seed=plan.seed, options=options, steps=plan.steps)
            errors[slot, 0] = envs.errors[slot]
            if info["failure"] is not None or plan.steps == 0:
                ended(p, slot, 0, info["failure"])
                continue
            observations[slot] = obs
            plan_of[slot], limit[slot], taken[slot] = p, plan.steps, 0
            if started is not None:
                started(slot)
            return True
        return False

    running = [slot for slot in range(size) if start(slot)]
    rows = np.array(running, dtype=np.int64)
    while len(rows):
        commanded = np.asarray(act(observations[rows], slots=rows), dtype=np.float64)
        t = taken[rows]
        if records is not None:
            records.add(rows, t)
        result = envs.step(rows, commanded)
        errors[rows, t + 1] = envs.errors[rows]
        actions[rows, t] = commanded
        taken[rows] = t + 1 - result.refused  # a refused non-finite action is no step
        observations[rows] = result.observations
        stopped = result.terminated | result.truncated
        finished = stopped | (t + 1 >= limit[rows])
        if not finished.any():
            continue
        keep = ~finished  # the rows that go on, in their order, and the refilled slots
        for j in np.flatnonzero(finished).tolist():
            slot = int(rows[j])
            failure = result.failures[j] if stopped[j] else None
            ended(int(plan_of[slot]), slot, int(taken[slot]), failure)
            keep[j] = start(slot)
        rows = rows[keep]


def evaluate(
    envs: PlantEnvBatch,
    act: BatchPolicy,
    design: SafetyDesign,
    plan: EvaluationPlan,
    run_seed: int,
    condition: int,
    progress: Callable[[int], None] | None = None,
    agent: EvaluatedAgent | None = None,
) -> tuple[list[dict], list[dict], float]:
    """Evaluate under condition ``condition`` of the plan, batched (module docstring).

    Args:
        envs: the condition's batch (its episodes of one run).
        act: ``act(observations, slots=...)``, ``(k, n)`` to actions ``(k, m)`` (e.g. an
            agent's ``act_batch``).
        plan: what to run (:meth:`EvaluationPlan.at_checkpoint` of the cell's plan).
        run_seed, condition: what the episodes' seeds and starts are keyed by.
        progress: called with the number of environment steps of each episode, as it
            ends.
        agent: the agent told each episode's start and slot (``start_episode``), whose
            step records (read after every ``act`` call) give each episode's row its
            figures (``episode_figures``), or None.

    Returns:
        One metrics row per episode (``kind``, ``episode``, ``start_<state>`` and the
        metrics), in plan order; the kept trajectories (``{"kind", "episode", "errors",
        "actions"}``); and the seconds spent in rollouts (metrics excluded).
    """
    ((rows, kept),), rollout_s = evaluate_conditions(
        envs, act, design, plan, run_seed, (condition,), progress, agent
    )
    return rows, kept, rollout_s


def evaluate_conditions(
    envs: PlantEnvBatch,
    act: BatchPolicy,
    design: SafetyDesign,
    plan: EvaluationPlan,
    run_seed: int,
    conditions: Sequence[int],
    progress: Callable[[int], None] | None = None,
    agent: EvaluatedAgent | None = None,
) -> tuple[list[tuple[list[dict], list[dict]]], float]:
    """:func:`evaluate` under several conditions at once, on one batch whose slots are
    theirs in equal shares, in order (slots ``j * s .. (j + 1) * s - 1`` of
    ``s = envs.size / len(conditions)`` run condition ``conditions[j]``'s episodes, with
    its variations): each condition's rows and kept trajectories, as :func:`evaluate`
    gives them, and the seconds spent in rollouts (metrics excluded)."""
    share, left = divmod(envs.size, len(conditions))
    if left or not share:
        raise ValueError(f"{envs.size} slots for {len(conditions)} conditions")
    spec, task = envs.plant_spec, envs.task
    episodes = [episode_plans(spec, task, design, plan, run_seed, c) for c in conditions]
    flat = [(j, k) for j, group in enumerate(episodes) for k in range(len(group))]
    longest = max((e.steps for group in episodes for e in group), default=0)
    records = None if agent is None else StepRecords(agent, envs.size, longest)
    rows = [EpisodeRows(spec, task, design, e, plan, records, progress) for e in episodes]

    def done(p: int, episode: Rollout) -> None:
        j, k = flat[p]
        rows[j].done(k, episode)

    first = [0]
    for group in episodes:
        first.append(first[-1] + len(group))
    groups = (
        [slot // share for slot in range(envs.size)],
        [range(a, b) for a, b in zip(first, first[1:], strict=False)],
    )
    plans = [e for group in episodes for e in group]
    started = None if agent is None else agent.start_episode
    t0 = time.perf_counter()
    rollouts_batched(envs, act, plans, done, started, records, groups)
    rollout_s = time.perf_counter() - t0 - sum(r.seconds for r in rows)
    return [r.finish() for r in rows], rollout_s
