"""The evaluation protocol: deterministic rollouts of an agent under a test condition.

Three kinds of episodes (:data:`~benchmark.report.metrics.EVALUATION_KINDS`), each turned
into one row of metrics (:mod:`benchmark.report.metrics`):

* ``omega``: ``episodes`` starts drawn uniformly inside the envelope
  Ω = {e : eᵀPe ≤ 1} of the safety design, intersected with the task's reset range
  (:func:`omega_start`: rejection sampling from a generator keyed by the run seed, the
  condition and the episode index), where Theorem 5.3 promises safety;
* ``reset``: ``episodes`` starts drawn from the task's reset range by the environment;
* ``grid``: the authors' envelope test (METHOD §6): a ``size × size`` grid over two
  states spanning the safety box, the other states at the set point, ``steps``-long
  rollouts; each start's outcome is "stayed in envelope", "left envelope, stayed safe"
  or "violated".

Which random-start kinds run is the scenario's ``evaluation.start_kinds``. Every start
and every reset seed depends only on the run seed, the condition and the episode index,
so every agent and every checkpoint faces the same episodes: random-start episode ``k``
of either kind resets with :func:`episode_seed` ``(run seed, condition, k)`` (so the
``omega`` and ``reset`` episodes ``k`` meet the same disturbance draws, from different
starts), grid start ``k`` with ``(run seed, condition, episodes + k)``.

Agents act with ``explore=False``. The episodes run in one of two ways that give the
same rows:

* batched (a :class:`~benchmark.env.batched_env.PlantEnvBatch`, :func:`rollouts_batched`):
  a pool of slots, each running episodes one after another and refilled the moment one
  ends, all running slots stepped in lockstep with one ``act_batch`` call per step;
* one at a time (a :class:`~benchmark.env.plant_env.PlantEnv`, :func:`rollout`): the
  reference that ``tests/test_batched_evaluation.py`` holds the batched path to, and
  ``make perf``'s baseline.

For an agent without a network (``lmi``, or any whose ``act_batch`` is exact per row)
both give identical rows; a network agent's batched actor rounds its float32 products
differently (``agents.ddpg_agent.DDPGAgentBase.act_batch``), so its trajectories agree
within a tolerance that the tests measure. The batch interleaves episodes: a policy that
keeps per-episode state is told each episode's start (``episode_start(slot)``, an
agent's ``start_episode``) and each row's slot (``act(observations, slots=...)``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Protocol

import numpy as np

from benchmark.env.batched_env import PlantEnvBatch
from benchmark.env.plant_env import PlantEnv
from benchmark.plants.batched import batch_size_limit
from benchmark.plants.interface import PlantSpec
from benchmark.plants.task import TaskSpec
from benchmark.report.metrics import episode_metrics, episode_metrics_batch
from benchmark.run.episode import BatchPolicy, Policy, run_episode
from benchmark.safety.design import SafetyDesign

START_KINDS = ("omega", "reset")
"""The random-start kinds (module docstring), in the default order of the scenario's
``evaluation.start_kinds``."""
EpisodeStart = Callable[[int], None]
"""Called with the slot (0 one at a time) when an episode starts (an agent's
``start_episode``)."""
Rollout = tuple[np.ndarray, np.ndarray, str | None]
"""An episode: true errors ``(T+1, n)`` (start included), actions ``(T, m)``, and its
failure (None, ``"fall"``, the plant's reason or
:data:`~benchmark.errors.NONFINITE_ACTION`). A plant failure at the reset is an episode
of no step (``T = 0``, the requested start) with that failure; an episode the agent ended
with a non-finite action has the steps before it."""

METRICS_BATCH = 512
"""Episodes whose metrics a batched evaluation measures at once
(:func:`~benchmark.report.metrics.episode_metrics_batch`): their errors stacked, 2.5 MB
for 512 grid episodes of 150 steps, a few times that while measured."""
OMEGA_STREAM = 1
"""Spawn key of the generators of Ω starts, apart from the reset seeds' streams."""
OMEGA_BLOCK = 256
"""Candidates drawn at a time by :func:`omega_start`."""
OMEGA_MAX_DRAWS = 1 << 20
"""Candidates :func:`omega_start` tries before it calls Ω ∩ reset range empty."""


class EmptyOmega(ValueError):
    """Ω ∩ the reset range holds no start (none of :data:`OMEGA_MAX_DRAWS` candidates)."""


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


def omega_sampling_box(design: SafetyDesign, task: TaskSpec) -> tuple[np.ndarray, np.ndarray]:
    """The reset range cut to Ω's bounding box (its half-widths, ``inf`` along states Ω
    does not bound): ``(low, high)``, each ``(n,)``; Ω ∩ reset range lies inside."""
    half = np.array(list(design.half_widths().values()))
    return np.maximum(task.reset_low, -half), np.minimum(task.reset_high, half)


def omega_start(
    design: SafetyDesign, task: TaskSpec, run_seed: int, condition: int, episode: int
) -> np.ndarray:
    """The start error ``(n,)`` of ``omega`` episode ``episode``: uniform on Ω ∩ the reset
    range, by rejection from :func:`omega_sampling_box` with a generator keyed by
    ``(run_seed, condition, episode)``.

    Raises:
        EmptyOmega: no candidate of :data:`OMEGA_MAX_DRAWS` lies in Ω.
    """
    low, high = omega_sampling_box(design, task)
    if np.any(low > high):
        raise EmptyOmega("Ω and the reset range do not overlap along some state")
    key = np.random.SeedSequence([run_seed, condition, episode], spawn_key=(OMEGA_STREAM,))
    rng = np.random.default_rng(key)
    for _ in range(OMEGA_MAX_DRAWS // OMEGA_BLOCK):
        candidates = low + (high - low) * rng.random((OMEGA_BLOCK, len(low)))
        inside = design.contains(candidates)
        if inside.any():
            return candidates[int(np.argmax(inside))]
    raise EmptyOmega(f"none of {OMEGA_MAX_DRAWS} uniform draws in the reset range lies in Ω")


def defines_omega(design: SafetyDesign) -> bool:
    """Whether the design has an envelope Ω to start from (a ``P`` that is not zero)."""
    return design.P is not None and bool(np.any(np.asarray(design.P) != 0.0))


def grid_starts(env: PlantEnv | PlantEnvBatch, states: tuple[str, str], size: int) -> np.ndarray:
    """Grid starts over two states spanning the safety box, shape ``(size², n)``."""
    spec, task = env.plant_spec, env.task
    axes = []
    for name in states:
        i = spec.state_index(name)
        axes.append(np.linspace(task.safety_low[i], task.safety_high[i], size))
    a, b = np.meshgrid(*axes, indexing="ij")
    starts = np.zeros((size * size, spec.n_state))
    starts[:, spec.state_index(states[0])] = a.ravel()
    starts[:, spec.state_index(states[1])] = b.ravel()
    return starts


def evaluation_plan(
    env: PlantEnv | PlantEnvBatch,
    design: SafetyDesign,
    run_seed: int,
    condition: int,
    episodes: int,
    episode_steps: int,
    start_kinds: Sequence[str] = START_KINDS,
    grid: tuple[tuple[str, str], int, int] | None = None,
) -> list[EpisodePlan]:
    """The episodes of one evaluation, in row order: ``episodes`` of each start kind,
    then the grid (module docstring)."""
    plans = []
    for kind in start_kinds:
        for k in range(episodes):
            start = (
                omega_start(design, env.task, run_seed, condition, k) if kind == "omega" else None
            )
            plans.append(
                EpisodePlan(kind, k, episode_seed(run_seed, condition, k), start, episode_steps)
            )
    if grid is not None:
        states, size, steps = grid
        for k, start in enumerate(grid_starts(env, states, size)):
            plans.append(
                EpisodePlan(
                    "grid", k, episode_seed(run_seed, condition, episodes + k), start, steps
                )
            )
    return plans


def evaluation_batch_size(spec: PlantSpec, episodes: int) -> int:
    """Slots of the batch that evaluates ``episodes`` episodes at a time: all of them, up
    to the plant's :func:`~benchmark.plants.batched.batch_size_limit` (then slots run
    several episodes each)."""
    return max(1, min(episodes, batch_size_limit(spec)))


def rollout(
    env: PlantEnv,
    act: Policy,
    seed: int,
    steps: int,
    start_error: np.ndarray | None = None,
    records: StepRecords | None = None,
) -> Rollout:
    """One deterministic episode of at most ``steps`` steps, alone on ``env``; with
    ``records`` (one slot), the agent's step records too (in ``records.ended``)."""
    options = None if start_error is None else {"error": start_error}
    obs, info = env.reset(seed=seed, options=options)
    n, m = env.plant_spec.n_state, env.plant_spec.n_action
    if info["failure"] is not None:
        if records is not None:
            records.finish(0, 0)
        return env.error.copy()[None, :], np.empty((0, m)), info["failure"]
    errors = np.empty((steps + 1, n))
    actions = np.empty((steps, m))
    errors[0] = env.error
    slot = np.zeros(1, dtype=np.int64)

    def record(t: int, action: np.ndarray) -> None:
        errors[t + 1] = env.error
        actions[t] = action
        if records is not None:
            records.add(slot, np.array([t]))

    part = run_episode(env, act, obs, steps, on_step=record)
    if records is not None:
        records.finish(0, part.steps)
    return errors[: part.steps + 1], actions[: part.steps], part.failure


EpisodeDone = Callable[[int, Rollout], None]
"""Called with a plan's index and its episode when the episode has ended."""


class RecordingAgent(Protocol):
    """An agent with figures of its own (:meth:`agents.api.Agent.step_record`,
    :meth:`agents.api.Agent.episode_figures`)."""

    def step_record(self) -> dict[str, np.ndarray]: ...

    def episode_figures(
        self, records: Mapping[str, np.ndarray], control_period: float
    ) -> dict[str, float]: ...


class StepRecords:
    """An agent's step records of the running episode of each slot: after every action
    call :meth:`add` stores the call's entries at the rows' slots and steps; when a slot's
    episode ends, :meth:`finish` takes its ``(T,)`` arrays, which ``ended`` then holds for
    the ``done`` callback. An agent that records nothing costs one call per step."""

    def __init__(self, agent: RecordingAgent, slots: int, longest: int) -> None:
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


def rollouts_one_by_one(
    env: PlantEnv,
    act: Policy,
    plans: Sequence[EpisodePlan],
    done: EpisodeDone,
    started: EpisodeStart | None = None,
    records: StepRecords | None = None,
) -> None:
    """Run ``plans`` one after another on ``env`` (:func:`rollout`), in order, each
    started in slot 0; ``records`` holds each episode's step records as ``done`` is
    called."""
    for p, plan in enumerate(plans):
        if started is not None:
            started(0)
        done(p, rollout(env, act, plan.seed, plan.steps, plan.start, records))


def rollouts_batched(
    envs: PlantEnvBatch,
    act: BatchPolicy,
    plans: Sequence[EpisodePlan],
    done: EpisodeDone,
    started: EpisodeStart | None = None,
    records: StepRecords | None = None,
) -> None:
    """Run ``plans`` on the slots of ``envs`` in lockstep (module docstring): each slot
    takes the next plan when its episode ends (``started`` is called with the slot);
    ``done`` is called as episodes end, with the episode's step records in ``records``
    (one slot per slot of ``envs``, as long as the longest plan)."""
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
    pending = iter(range(len(plans)))

    def start(slot: int) -> bool:
        """Start the next plan that takes a step in ``slot``; False when none is left."""
        for p in pending:
            plan = plans[p]
            options = None if plan.start is None else {"error": plan.start}
            obs, info = envs.reset(slot, seed=plan.seed, options=options, steps=plan.steps)
            if info["failure"] is not None or plan.steps == 0:
                if records is not None:
                    records.finish(slot, 0)
                done(p, (envs.errors[slot][None].copy(), np.empty((0, m)), info["failure"]))
                continue
            observations[slot], errors[slot, 0] = obs, envs.errors[slot]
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
        ended = result.terminated | result.truncated
        finished = ended | (t + 1 >= limit[rows])
        if not finished.any():
            continue
        keep = ~finished  # the rows that go on, in their order, and the refilled slots
        for j in np.flatnonzero(finished).tolist():
            slot = int(rows[j])
            steps = int(taken[slot])
            failure = result.failures[j] if ended[j] else None
            episode = (errors[slot, : steps + 1].copy(), actions[slot, :steps].copy(), failure)
            if records is not None:
                records.finish(slot, steps)
            done(int(plan_of[slot]), episode)
            keep[j] = start(slot)
        rows = rows[keep]


def evaluate(
    envs: PlantEnvBatch | PlantEnv,
    act: BatchPolicy | Policy,
    design: SafetyDesign,
    run_seed: int,
    condition: int,
    episodes: int,
    episode_steps: int,
    grid: tuple[tuple[str, str], int, int] | None = None,
    keep_trajectories: int = 0,
    progress: Callable[[int], None] | None = None,
    start_kinds: Sequence[str] = START_KINDS,
    episode_start: EpisodeStart | None = None,
    agent: RecordingAgent | None = None,
) -> tuple[list[dict], list[dict], float]:
    """Evaluate under one condition.

    Args:
        envs: a :class:`PlantEnvBatch` (batched rollouts; ``act(observations,
            slots=...)`` maps ``(k, n)`` to actions ``(k, m)``, e.g. an agent's
            ``act_batch``), or a :class:`PlantEnv` (one episode at a time; ``act`` maps
            ``(n,)`` to ``(m,)``).
        episodes: random-start episodes of each kind of ``start_kinds``.
        grid: ``(states, size, steps)`` of the envelope test, or None.
        keep_trajectories: how many episodes of the first start kind to return the
            trajectories of.
        progress: called with the number of environment steps of each episode, as it
            ends.
        start_kinds: the random-start kinds, in row order (:data:`START_KINDS`).
        episode_start: called with its slot as each episode starts (an agent's
            ``start_episode``, for a policy that keeps per-episode state).
        agent: the agent whose step records (read after every ``act`` call) give each
            episode's row its figures (``episode_figures``), or None.

    Returns:
        One metrics row per episode (``kind``, ``episode``, ``start_<state>`` and the
        metrics), in plan order; the kept trajectories (``{"kind", "episode", "errors",
        "actions"}``); and the seconds spent in rollouts (metrics excluded).
    """
    spec, task = envs.plant_spec, envs.task
    tracked = spec.state_index(task.tracked_state) if task.tracked_state else None
    plans = evaluation_plan(
        envs, design, run_seed, condition, episodes, episode_steps, start_kinds, grid
    )
    kept_kind = start_kinds[0] if start_kinds else None
    rows: list[dict | None] = [None] * len(plans)
    kept: dict[int, dict] = {}
    outside = {"s": 0.0}  # time spent in ``record``, not in rollouts
    batched = isinstance(envs, PlantEnvBatch)
    longest = max((plan.steps for plan in plans), default=0)
    records = None if agent is None else StepRecords(agent, envs.size if batched else 1, longest)

    # batched, the metrics of every METRICS_BATCH episodes are measured at once
    unmeasured: list[tuple[int, np.ndarray, str | None, dict]] = []

    def head(p: int, errors: np.ndarray) -> dict:
        row = {"kind": plans[p].kind, "episode": plans[p].index}
        row.update(
            {f"start_{name}": float(errors[0, i]) for i, name in enumerate(spec.state_names)}
        )
        return row

    def measure() -> None:
        """The rows of the episodes in ``unmeasured``."""
        metrics = episode_metrics_batch(
            [errors for _, errors, _, _ in unmeasured],
            task,
            [failure for _, _, failure, _ in unmeasured],
            design,
            spec.control_period,
            tracked,
        )
        for (p, errors, _, figures), values in zip(unmeasured, metrics, strict=True):
            rows[p] = {**head(p, errors), **values, **figures}
        unmeasured.clear()

    def record(p: int, episode: Rollout) -> None:
        t0 = time.perf_counter()
        errors, actions, failure = episode
        plan = plans[p]
        figures = {}
        if records is not None and records.ended:
            figures = agent.episode_figures(records.ended, spec.control_period)
        if batched:
            unmeasured.append((p, errors, failure, figures))
            if len(unmeasured) >= METRICS_BATCH:
                measure()
        else:
            metrics = episode_metrics(errors, task, failure, design, spec.control_period, tracked)
            rows[p] = {**head(p, errors), **metrics, **figures}
        if plan.kind == kept_kind and plan.index < keep_trajectories:
            kept[p] = {
                "kind": plan.kind,
                "episode": plan.index,
                "errors": errors,
                "actions": actions,
            }
        if progress is not None:
            progress(len(actions))
        outside["s"] += time.perf_counter() - t0

    started = time.perf_counter()
    if batched:
        rollouts_batched(envs, act, plans, record, episode_start, records)
    else:
        rollouts_one_by_one(envs, act, plans, record, episode_start, records)
    rollout_s = time.perf_counter() - started - outside["s"]
    if unmeasured:
        measure()
    return list(rows), [kept[p] for p in sorted(kept)], rollout_s
