"""One cell of a benchmark: train one agent with one seed, evaluating at checkpoints.

:func:`run_cell` reads top to bottom: the evaluation plan (built once from the
scenario), the training environment (training condition) and one batch per test
condition, the agent (:class:`CellRun`), then training segments and evaluations in
turn until the budget is spent. It is a pure function of
its inputs (scenario, design, cell), so the same seeds give the same rows. Its
environments are closed when it ends, by an exception too.

An agent that does not train (``agent.trains`` is False, e.g. ``lmi``) is evaluated
once; its rows are repeated for every checkpoint, since its policy does not change.

A cell runs with Python's, NumPy's and torch's global generators seeded from its seed
(:func:`agents.api.global_generators_seeded`), so that an agent drawing from them gives
the same rows for the same seed, in any process and after any other cell. Each
``update()``'s returned figures are checked (:class:`CountedUpdates`): an update that
returned a non-finite number is one of the agent's numerical failures.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable, Mapping
from contextlib import ExitStack, closing
from dataclasses import dataclass
from functools import partial
from typing import Any, cast

import numpy as np

from agents.api import Agent, AgentContext, global_generators_seeded
from agents.registry import make_agent
from benchmark.env.batched_env import PlantEnvBatch
from benchmark.env.plant_env import PlantEnv
from benchmark.run.best_weights import (
    WeightSelection,
    loaded,
    probe_observations,
    round_trip_checked,
    saved_state,
)
from benchmark.run.episode import TrainingStats, actions_checked, start_episode, train
from benchmark.run.evaluation import (
    EvaluationPlan,
    condition_groups,
    conditions_batch,
    evaluate_conditions,
    evaluation_batch_size,
)
from benchmark.run.scenario import Scenario
from benchmark.safety.design import SafetyDesign
from benchmark.scenario_file import AgentEntry, best_label

Progress = Callable[[int], None]


@dataclass(frozen=True)
class Cell:
    """One agent × seed of a scenario."""

    agent_index: int
    agent: AgentEntry
    seed: int

    @property
    def key(self) -> str:
        return f"{self.agent.name}__seed{self.seed}"


@dataclass
class CellResult:
    """Per-episode rows, kept trajectories, the cell's summary, and the trained agent
    as the bytes its ``save`` writes (moved as data, so that a remote worker needs no
    access to the results folder)."""

    rows: list[dict]
    trajectories: list[dict]
    meta: dict
    agent_state: bytes


def agent_name(entry: AgentEntry) -> str:
    """How messages name a scenario's agent: ``agent 'noisy' (drl)``, its label and,
    where the label is another, what it is."""
    return f"agent {entry.name!r}" + (f" ({entry.agent})" if entry.name != entry.agent else "")


def agent_context(
    env: PlantEnv, design: SafetyDesign, entry: AgentEntry, seed: int, torch_threads: int
) -> AgentContext:
    """What an agent is given: the spaces and task of its training environment (after a
    reset, so that parameter-dependent set points are in place), the design, a seeded
    generator and its options from the scenario."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 7]))
    return AgentContext.for_env(env, design, rng, dict(entry.options), torch_threads)


def training_condition_env(scenario: Scenario) -> PlantEnv:
    """An environment of the training condition (its variations, episode end and
    length), not reset yet."""
    return PlantEnv(
        scenario.plant,
        scenario.train_variations.copies(),
        terminate_on_violation=scenario.file.train.terminate_on_violation,
        episode_steps=scenario.train_episode_steps,
    )


EvaluationBatch = tuple[tuple[int, ...], PlantEnvBatch]
"""Test conditions (indices) and the batch that evaluates them together."""


def _environments(
    scenario: Scenario, plan: EvaluationPlan, opened: ExitStack
) -> tuple[PlantEnv, list[EvaluationBatch]]:
    """The training environment and one batch per group of test conditions of ``plan``
    (:func:`~benchmark.run.evaluation.condition_groups`; their episodes of one run,
    batched evaluation), each closed by ``opened`` (also those opened before one that
    fails to open)."""
    train_env = opened.enter_context(closing(training_condition_env(scenario)))
    size = evaluation_batch_size(scenario.plant.spec, plan.episodes_per_condition)
    test_envs = []
    for group in condition_groups(scenario, plan):
        batch = conditions_batch(scenario, group, size, plan.episode_steps)
        test_envs.append((group, opened.enter_context(closing(batch))))
    return train_env, test_envs


def _selection(scenario: Scenario, cell: Cell, opened: ExitStack) -> WeightSelection | None:
    """The cell's best-weights selection (``evaluation.best_weights``), if it asks for
    one, on an environment of its own under the training condition, closed by ``opened``."""
    option = scenario.file.evaluation.best_weights
    if option is None or cell.agent.name not in option.agents:
        return None
    env = opened.enter_context(closing(training_condition_env(scenario)))
    return WeightSelection(env, option, cell.seed, scenario.train_episode_steps)


def nonfinite(figures: Mapping[str, Any]) -> bool:
    """Whether any of an update's returned figures is a non-finite number (figures that
    are not numbers are not counted)."""
    for value in figures.values():
        try:
            number = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            continue
        if not np.all(np.isfinite(number)):
            return True
    return False


class CountedUpdates:
    """The cell's agent as training drives it: every attribute is the agent's, and
    ``update`` is the agent's with its returned figures checked, ``nonfinite_updates``
    counting the updates that returned a non-finite number (:func:`nonfinite`)."""

    def __init__(self, agent: Agent) -> None:
        self.agent = agent
        self.nonfinite_updates = 0

    def __getattr__(self, name: str) -> Any:
        return getattr(self.agent, name)

    def update(self) -> dict[str, float]:
        """The agent's ``update()``, counted where it returned a non-finite number."""
        figures = self.agent.update()
        self.nonfinite_updates += nonfinite(figures)
        return figures


class CellRun:
    """A cell between its checkpoints (the steps of :func:`run_cell`): its training
    environment, its agent (built on that environment after its first reset), the
    training counts and the rows gathered so far.

    Args:
        scenario, design, cell: what :func:`run_cell` runs.
        train_env: the training environment, not reset yet.
        progress: called with the environment steps done, or None.
        torch_threads: the agent's torch threads.
        selection: the cell's best-weights selection, or None.
    """

    def __init__(
        self,
        scenario: Scenario,
        design: SafetyDesign,
        cell: Cell,
        train_env: PlantEnv,
        progress: Progress | None,
        torch_threads: int,
        selection: WeightSelection | None = None,
    ) -> None:
        self.design, self.cell, self.train_env, self.progress = design, cell, train_env, progress
        self.stats = TrainingStats()
        self.observation = start_episode(train_env, self.stats, seed=cell.seed)
        self.context = agent_context(train_env, design, cell.agent, cell.seed, torch_threads)
        self.agent = make_agent(cell.agent.agent, self.context)
        self.learner = CountedUpdates(self.agent)
        self.who, self.n_action = agent_name(cell.agent), scenario.plant.spec.n_action
        self.act_batch = self.evaluated(self.agent)
        self.selection = selection
        self.trained = 0
        self.rows: list[dict] = []
        self.trajectories: list[dict] = []
        self.train_curve: list[dict] = []  # cumulative training counts at each checkpoint
        self.first_rows: list[dict] | None = None  # an agent that does not train: its rows
        self.train_wall = self.rollout_wall = 0.0
        self.eval_nonfinite = 0  # evaluation episodes ended by a non-finite action (run)

    def evaluated(self, agent: Agent) -> Callable:
        """``agent``'s ``act_batch`` without exploration, its shapes checked and its
        actions real numbers, as float64 (:func:`~benchmark.run.episode.actions_checked`)."""
        return actions_checked(
            partial(agent.act_batch, explore=False), self.who, "act_batch", self.n_action
        )

    def _episode_ended(self, steps: int) -> None:
        """After a training episode ended, ``steps`` into the current segment."""
        self.selection.episode_ended(
            self.agent, self.act_batch, self.trained + steps, self.stats.episodes
        )

    def train_to(self, checkpoint: int) -> None:
        """Train up to ``checkpoint`` steps (an agent that trains), and record its counts."""
        agent, stats = self.agent, self.stats
        if not agent.trains:
            return
        if checkpoint > self.trained:
            t0 = time.perf_counter()
            self.observation = train(
                self.train_env,
                cast(Agent, self.learner),
                self.observation,
                checkpoint - self.trained,
                stats,
                self.progress,
                self.who,
                None if self.selection is None else self._episode_ended,
            )
            self.train_wall += time.perf_counter() - t0
        self.trained = checkpoint
        self.train_curve.append(
            {
                "step": checkpoint,
                "violation_steps": stats.violations,
                "violation_episodes": stats.violation_episodes,
                "falls": stats.falls,
                "plant_failures": stats.plant_failures,
                "episodes": stats.episodes,
                "plant_warnings": stats.warnings_so_far(self.train_env),
                **agent.training_counts(),
            }
        )

    def repeated(self, checkpoint: int, last: bool) -> bool:
        """Whether the rows at ``checkpoint`` are the first evaluation's again: for an
        agent that does not train, whose policy does not change, before the last
        checkpoint (the grid's rows too, if any); they are then added."""
        if self.agent.trains or self.first_rows is None or last:
            return False
        self.rows.extend({**r, "step": checkpoint} for r in self.first_rows)
        return True

    def evaluate(
        self,
        test_envs: list[EvaluationBatch],
        plan: EvaluationPlan,
        checkpoint: int,
        best: bool = False,
    ) -> None:
        """Evaluate under every test condition of ``plan`` (the checkpoint's) on its batch;
        ``best``: the selected weights (:meth:`best_agent`), rows labelled ``<label>_best``,
        trajectories not kept."""
        agent = self.best_agent() if best else self.agent
        act_batch = self.evaluated(agent) if best else self.act_batch
        label = {"agent": best_label(self.cell.agent.name)} if best else {}
        found = {}
        for group, envs in test_envs:
            if set(group) <= plan.skipped:
                continue
            results, rollout_s = evaluate_conditions(
                envs, act_batch, self.design, plan, self.cell.seed, group, self.progress, agent
            )
            self.rollout_wall += rollout_s
            found.update(zip(group, results, strict=True))
        for index in sorted(found):
            name = plan.conditions[index].name
            rows, kept = found[index]
            for r in rows:
                r.update(condition=name, step=checkpoint, **label)
                self.eval_nonfinite += r["numerical_failure"]
            self.rows.extend(rows)
            if not best:
                self.trajectories.extend({**t, "condition": name} for t in kept)
        if not self.agent.trains and self.first_rows is None:
            self.first_rows = list(self.rows)

    def best_agent(self) -> Agent:
        """A new agent of the cell with the selected weights (the last weights where no
        selection episode was due), its ``save`` and ``load`` checked first to carry the
        last weights (:func:`~benchmark.run.best_weights.round_trip_checked`)."""
        fresh = round_trip_checked(
            self.agent,
            make_agent(self.cell.agent.agent, self.context),
            self.evaluated,
            probe_observations(self.selection, self.observation),
            self.who,
        )
        state = self.selection.state
        return fresh if state is None else loaded(fresh, state)

    def result(self, train_steps: int, wall_s: float) -> CellResult:
        """The cell's rows, trajectories, summary and saved agent."""
        agent, cell, stats = self.agent, self.cell, self.stats
        agent_state = saved_state(agent)
        for r in self.rows:
            r.setdefault("agent", cell.agent.name)
            r["seed"] = cell.seed
        # the updates that returned a non-finite figure, or the agent's own count of its
        # non-finite losses where larger; its other counts (model predictions); and the
        # episodes it ended with a non-finite action
        own = {k: v for k, v in stats.losses.items() if k.startswith("nonfinite")}
        nonfinite_losses = max(self.learner.nonfinite_updates, own.pop("nonfinite_losses", 0))
        nonfinite_losses += sum(own.values())
        meta = {
            "key": cell.key,
            "agent": cell.agent.name,
            "agent_ref": cell.agent.agent,
            "seed": cell.seed,
            "status": "done",
            "wall_s": wall_s,
            "train_wall_s": self.train_wall,
            "rollout_wall_s": self.rollout_wall,
            "train_steps": train_steps if agent.trains else 0,
            "parameters": int(agent.parameter_count()),
            "train_episodes": stats.episodes,
            "train_violation_steps": stats.violations,
            "train_plant_failures": stats.plant_failures,
            "train_falls": stats.falls,
            "train_violation_episodes": stats.violation_episodes,
            "train_plant_warnings": stats.warnings_so_far(self.train_env),
            "train_curve": self.train_curve,
            "numerical_failures": int(nonfinite_losses)
            + stats.nonfinite_actions
            + self.eval_nonfinite,
            "nonfinite_actions": {
                "training": stats.nonfinite_actions,
                "evaluation": self.eval_nonfinite,
            },
        }
        if self.selection is not None:
            meta["best_weights"] = self.selection.record()
        return CellResult(self.rows, self.trajectories, meta, agent_state)


def run_cell(
    scenario: Scenario,
    design: SafetyDesign,
    cell: Cell,
    progress: Progress | None = None,
    torch_threads: int = 1,
) -> CellResult:
    """Train ``cell.agent`` with ``cell.seed`` and evaluate it at every checkpoint."""
    started = time.perf_counter()
    plan = EvaluationPlan.from_scenario(scenario)
    checkpoints = scenario.checkpoints()
    # every environment opened is closed, also when the cell fails (FMU folders, instances)
    with global_generators_seeded(cell.seed), ExitStack() as opened:
        train_env, test_envs = _environments(scenario, plan, opened)
        selection = _selection(scenario, cell, opened)
        run = CellRun(scenario, design, cell, train_env, progress, torch_threads, selection)
        for index, checkpoint in enumerate(checkpoints):
            last = index == len(checkpoints) - 1
            run.train_to(checkpoint)
            if not run.repeated(checkpoint, last):
                run.evaluate(test_envs, plan.at_checkpoint(last), checkpoint)
        if selection is not None:
            run.evaluate(test_envs, plan.at_checkpoint(True), checkpoints[-1], best=True)
    return run.result(checkpoints[-1], time.perf_counter() - started)


CellOutcome = tuple[str, CellResult | None, str | None]
"""``(cell key, result, None)``, or ``(cell key, None, error with traceback)``."""


def run_cell_or_error(
    scenario: Scenario, design: SafetyDesign, cell: Cell, progress: Progress | None
) -> CellOutcome:
    """:func:`run_cell` with one torch thread, as every executor runs a cell: an
    exception comes back as data (reported and counted, not lost)."""
    try:
        return cell.key, run_cell(scenario, design, cell, progress=progress, torch_threads=1), None
    except Exception as exc:
        return cell.key, None, f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}"


def cell_work(scenario: Scenario) -> int:
    """Environment steps one cell takes (training and evaluation), for progress bars."""
    plan = EvaluationPlan.from_scenario(scenario)
    random_starts, grid = plan.steps_per_condition
    checkpoints = len(scenario.checkpoints())
    grids = checkpoints if plan.grid is not None and plan.grid.every_checkpoint else 1
    every = len(plan.conditions) - len(plan.last_only)
    return (
        scenario.total_steps
        + every * (checkpoints * random_starts + grids * grid)
        + len(plan.last_only) * (random_starts + grid)
    )
