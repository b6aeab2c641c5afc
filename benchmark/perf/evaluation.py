"""Evaluation speed and memory, for ``make perf``: batched against one episode at a time.

* :func:`grid_evaluation`: a ``phydrl`` trained briefly on the cart-pole under the Beta
  disturbance, then fixed; the 80×80 envelope grid (150 steps a start) under that
  disturbance evaluated one episode at a time (a :class:`PlantEnv` and ``act``) and
  batched (a :class:`PlantEnvBatch` and ``act_batch``), back to back in this process:
  ``ratio_batched_grid_to_sequential`` of the two ``evaluate`` calls (metrics included),
  the same for the rollouts alone and for the process's CPU time (steadier than wall time
  on a shared machine), the per-episode costs that batching does not share (a slot's
  reset with its Beta tables, the metrics), and whether the outcomes agree; then the
  batched grid again on the same batch, as a cell's next checkpoint runs it (its Beta
  tables from the batch's cache): its CPU time against the first's, whether its rows are
  the same, the cache's size;
  and the work every evaluation of the grid does whichever way it runs
  (:func:`shared_work`: the plant's ``doStep`` calls, the Beta draws, the actor), which
  bounds the speed-up batching can give with the same numbers (``ceiling_ratio_first``,
  and ``ceiling_ratio_again`` for a later checkpoint, whose tables come from the cache);
* :func:`batched_grid_memory`: the resident memory a child process adds to run that grid
  batched, on one slot per start (6,400 FMU instances) and on the evaluation's pool;
* :func:`a1_evaluation`: eight A1 episodes batched against one after another;
* :func:`study_estimate`: the wall time of the 5-seed, 50k-step ``cartpole_nominal``
  study on two workers before batched evaluation (random starts and the grid at the last
  checkpoint, one at a time) and now (Ω and reset starts and the grid at all 11
  checkpoints, batched), from measured parts: each learning agent's training rate and
  one checkpoint's evaluation each way (now, a cell's first checkpoint and a later one).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from agents.api import AgentContext
from agents.registry import make_agent
from benchmark.env.batched_env import PlantEnvBatch
from benchmark.env.plant_env import PlantEnv
from benchmark.env.variation_config import VariationConfig, build_variations
from benchmark.env.variations import BetaDisturbance
from benchmark.perf.training import BETA, training_throughput
from benchmark.plants.batched import FMU_BATCH_SIZE, open_plant_batch
from benchmark.plants.plant_file import load_plant_definition
from benchmark.run.episode import TrainingStats, train
from benchmark.run.evaluation import EvaluationPlan, evaluate
from benchmark.run.evaluation_oracle import evaluate_one_by_one
from benchmark.safety.design import SafetyDesign
from benchmark.safety.plant_design import design_for
from benchmark.scenario_file import EnvelopeGrid

ROOT = Path(__file__).resolve().parents[2]
GRID = EnvelopeGrid(states=("x", "theta"), size=80, steps=150)
"""``cartpole_nominal``'s envelope grid: 80 × 80 starts, 150 steps each."""
TRAIN_STEPS = 3000
"""Training steps of the phydrl whose actor is evaluated (then fixed)."""
EPISODES, EPISODE_STEPS = 10, 1000
"""``cartpole_nominal``'s random-start episodes per kind and their length."""
CHECKPOINTS, STUDY_SEEDS, STUDY_STEPS, WORKERS = 11, 5, 50_000, 2
"""The study of :func:`study_estimate`: checkpoints 0, 5k, …, 50k; seeds 0–4; two workers."""
STUDY_LEARNERS = (
    ("phydrl", "phydrl", None),
    ("drl", "drl", None),
    ("mbdrl", "mbdrl", None),
    ("drl0", "drl", {"exploration_noise": 0.0}),
)
"""``cartpole_nominal``'s learning agents: (label, agent, options)."""
ISSUE_LEARNERS = ("phydrl", "drl", "mbdrl")
"""The learning agents the study had when its target was set (beside ``lmi``); ``drl0``
came later, and the estimate is given without it (the target's study) and with it."""


def trained_phydrl(steps: int = TRAIN_STEPS, seed: int = 0) -> tuple[Any, SafetyDesign]:
    """A phydrl trained ``steps`` steps on the cart-pole (Beta disturbance), and the design."""
    env = PlantEnv("cartpole", BETA, terminate_on_violation=True)
    try:
        design = design_for(env.definition, env.plant)
        observation, _ = env.reset(seed=seed)
        context = AgentContext.for_env(env, design, np.random.default_rng(seed), torch_threads=1)
        agent = make_agent("phydrl", context)
        train(env, agent, observation, steps, TrainingStats())
    finally:
        env.close()
    return agent, design


def evaluation_plan(
    episodes: int, kinds, grid: EnvelopeGrid | None, steps: int = EPISODE_STEPS
) -> EvaluationPlan:
    """The plan of ``episodes`` random starts of each of ``kinds``, ``steps`` long, and
    ``grid`` (trajectories not kept)."""
    return EvaluationPlan((), tuple(kinds), episodes, steps, grid, trajectories=0)


def _timed_evaluation(evaluation, env, act, design, plan: EvaluationPlan) -> dict[str, Any]:
    """One evaluation (``evaluate``, or ``evaluate_one_by_one`` on a :class:`PlantEnv`),
    timed: ``{"wall_s", "cpu_s", "rollout_s", "rows"}``."""
    t0, c0 = time.perf_counter(), time.process_time()
    rows, _, rollout_s = evaluation(env, act, design, plan, 0, 0)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"wall_s": wall, "cpu_s": cpu, "rollout_s": rollout_s, "rows": rows}


def evaluate_both_ways(agent, design, episodes: int, kinds, grid) -> dict[str, dict[str, Any]]:
    """One evaluation one episode at a time, then batched, each on fresh environments; then
    the batched one again on the same batch (``batched_again``), as a cell's next
    checkpoint evaluates it: its Beta tables come from the batch's cache
    (:class:`~benchmark.env.beta_table_cache.BetaTableCache`), whose size it gives."""
    plan = evaluation_plan(episodes, kinds, grid)
    single = PlantEnv("cartpole", BETA, episode_steps=EPISODE_STEPS)
    try:
        one_by_one = _timed_evaluation(
            evaluate_one_by_one, single, partial(agent.act, explore=False), design, plan
        )
    finally:
        single.close()
    t0, c0 = time.perf_counter(), time.process_time()
    size = min(FMU_BATCH_SIZE, plan.episodes_per_condition)
    batch = PlantEnvBatch("cartpole", BETA, size, episode_steps=EPISODE_STEPS, one_run=True)
    try:
        # its instances are instantiated at their first resets, in the evaluation, as in a
        # cell: a reset before it would also draw the run's Beta (a, b) from another seed
        opened, opened_cpu = time.perf_counter() - t0, time.process_time() - c0
        batched = _timed_evaluation(
            evaluate, batch, partial(agent.act_batch, explore=False), design, plan
        )
        again = _timed_evaluation(
            evaluate, batch, partial(agent.act_batch, explore=False), design, plan
        )
        again["same_rows"] = _same_rows(again["rows"], batched["rows"])
        (beta,) = [v for v in batch.slots[0].variations if isinstance(v, BetaDisturbance)]
        again["cache_mb"] = beta.cache.bytes / 2**20
    finally:
        batch.close()
    batched["open_wall_s"], batched["open_cpu_s"] = opened, opened_cpu
    return {"one_by_one": one_by_one, "batched": batched, "batched_again": again}


def _same_rows(a: list[dict], b: list[dict]) -> bool:
    """Whether two evaluations' rows are the same, value for value (NaN equal to NaN)."""
    return len(a) == len(b) and all(
        x.keys() == y.keys() and all(x[k] == y[k] or (x[k] != x[k] and y[k] != y[k]) for k in x)
        for x, y in zip(a, b, strict=True)
    )


def _per_episode_costs(design: SafetyDesign, episodes: int = 400) -> dict[str, float]:
    """Seconds per episode of what every grid episode pays whichever way it runs: the
    reset (the plant's, and the Beta tables' draws for the grid's episode length, as at a
    cell's first checkpoint) and the metrics."""
    from benchmark.report.metrics import episode_metrics

    env = PlantEnv("cartpole", BETA, episode_steps=GRID.steps)
    try:
        t0 = time.perf_counter()
        for k in range(episodes):
            env.reset(seed=k, options={"error": np.zeros(4)})
        reset_s = (time.perf_counter() - t0) / episodes
        errors = np.zeros((GRID.steps + 1, 4))
        t0 = time.perf_counter()
        for _ in range(episodes):
            episode_metrics(errors, env.task, None, design, env.plant_spec.control_period, 0)
        metrics_s = (time.perf_counter() - t0) / episodes
    finally:
        env.close()
    return {"reset_s": reset_s, "metrics_s": metrics_s}


def shared_work(agent, steps: int, slots: int = FMU_BATCH_SIZE) -> dict[str, float]:
    """Seconds of the work that the grid's evaluation does whichever way it runs, so that
    batching cannot share it and the numbers stay the same only if it is done: the FMU's
    ``doStep`` calls for ``steps`` instance steps (``slots`` instances through the
    batch's compiled loop), the Beta tables of the grid's starts (a cell's first
    checkpoint; later ones take them from the cache) and the actor on the grid's
    observations, ``slots`` rows a call. Their sum bounds the batched grid's time from
    below, and so its speed-up over one episode at a time from above."""
    size, episode = GRID.size, GRID.steps
    spec = load_plant_definition("cartpole").spec
    plants = open_plant_batch(spec, slots)
    try:
        start = np.array([0.0, 0.0, 0.05, 0.0])
        rows = np.arange(slots)
        actions = np.zeros((slots, spec.n_action))
        pushes = np.zeros((slots, len(spec.disturbance_names)))
        calls, physics = -(-steps // slots), 0.0
        for k in range(calls):
            if k % episode == 0:  # episodes of the grid's length, from near upright
                for plant in plants.plants:
                    plant.reset(start)
            t0 = time.perf_counter()
            plants.step(rows, actions, pushes)
            physics += time.perf_counter() - t0
        physics *= steps / (calls * slots)
    finally:
        plants.close()
    (beta,) = build_variations(VariationConfig.model_validate(BETA), spec, EPISODE_STEPS)
    beta.prepare_reset(episode, None)
    generators = [np.random.default_rng(seed) for seed in range(size**2)]
    t0 = time.perf_counter()
    for rng in generators:
        beta.reset(rng)
    draws = time.perf_counter() - t0
    observations = np.random.default_rng(0).uniform(-0.1, 0.1, (slots, spec.n_state))
    t0 = time.perf_counter()
    for _ in range(calls):
        agent.act_batch(observations, explore=False)
    actor = (time.perf_counter() - t0) * steps / (calls * slots)
    return {"physics_s": physics, "beta_draws_s": draws, "actor_s": actor}


def grid_evaluation(agent=None, design: SafetyDesign | None = None) -> dict[str, Any]:
    """The 80×80 grid of a trained phydrl, batched against one at a time (module docstring)."""
    if agent is None or design is None:
        agent, design = trained_phydrl()
    runs = evaluate_both_ways(agent, design, 0, (), GRID)
    one, batched, again = runs["one_by_one"], runs["batched"], runs["batched_again"]
    steps = sum(r["length"] for r in one["rows"])
    same = sum(
        a["outcome"] == b["outcome"] for a, b in zip(one["rows"], batched["rows"], strict=True)
    )
    costs = _per_episode_costs(design)
    shared = shared_work(agent, steps)
    floor_first = sum(shared.values())
    floor_again = shared["physics_s"] + shared["actor_s"]
    starts = GRID.size**2
    return {
        "starts": starts,
        "steps": steps,
        "slots": min(FMU_BATCH_SIZE, starts),
        "one_by_one_wall_s": one["wall_s"],
        "batched_wall_s": batched["wall_s"],
        "batched_open_s": batched["open_wall_s"],
        "one_by_one_us_per_step": one["wall_s"] / steps * 1e6,
        "batched_us_per_step": batched["wall_s"] / steps * 1e6,
        "ratio_batched_grid_to_sequential": one["wall_s"] / batched["wall_s"],
        "ratio_rollouts_only": one["rollout_s"] / batched["rollout_s"],
        "one_by_one_cpu_s": one["cpu_s"],
        "batched_cpu_s": batched["cpu_s"],
        "ratio_cpu": one["cpu_s"] / batched["cpu_s"],
        "batched_again_wall_s": again["wall_s"],
        "batched_again_cpu_s": again["cpu_s"],
        "ratio_batched_again_to_first_cpu": again["cpu_s"] / batched["cpu_s"],
        "batched_again_same_rows": again["same_rows"],
        "ratio_batched_again_to_sequential": one["wall_s"] / again["wall_s"],
        "shared_work_s": shared,
        "ceiling_ratio_first": one["wall_s"] / floor_first,
        "ceiling_ratio_again": one["wall_s"] / floor_again,
        "beta_table_cache_mb": again["cache_mb"],
        "per_episode_reset_ms": costs["reset_s"] * 1e3,
        "per_episode_metrics_ms": costs["metrics_s"] * 1e3,
        "share_of_batched_in_per_episode_costs": starts
        * (costs["reset_s"] + costs["metrics_s"])
        / batched["wall_s"],
        "same_outcome_share": same / starts,
        "_parts": runs,
    }


_MEMORY_CHILD = """
import json, sys
import numpy as np
from benchmark.env.batched_env import PlantEnvBatch
from benchmark.env.plant_env import PlantEnv
from benchmark.run.evaluation import EvaluationPlan, evaluate
from benchmark.safety.plant_design import design_for
from benchmark.scenario_file import EnvelopeGrid

def rss_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 2**20

slots = int(sys.argv[1])
probe = PlantEnv("cartpole")
design = design_for(probe.definition, probe.plant)
probe.close()
gain = np.asarray(design.F)
act = lambda obs, slots: np.clip(obs @ gain.T, -15.0, 15.0)
before = rss_mb()
batch = PlantEnvBatch("cartpole", {"beta_disturbance": {}}, slots, episode_steps=1000, one_run=True)
opened = rss_mb()
highest = [opened]

def sample(steps):
    highest[0] = max(highest[0], rss_mb())

grid = EnvelopeGrid(states=("x", "theta"), size=80, steps=150)
plan = EvaluationPlan((), (), 0, 1000, grid, trajectories=0)
rows, _, _ = evaluate(batch, act, design, plan, 0, 0, progress=sample)
print(json.dumps({"slots": slots, "rows": len(rows), "opened_extra_mb": opened - before,
                  "extra_rss_mb": max(highest[0], rss_mb()) - before}))
"""


def batched_grid_memory(slots: tuple[int, ...] = (6400, FMU_BATCH_SIZE)) -> dict[str, Any]:
    """Extra resident memory (MB) of the 80×80 grid batched on ``slots`` slots, each in a
    fresh child process: once the batch is opened, and the most through the grid (read
    as each episode ends; the rows included), over the process's memory before the
    batch; target for 6,400 FMU instances: ≤ 300 MB."""
    out: dict[str, Any] = {}
    for n in slots:
        result = subprocess.run(
            [sys.executable, "-c", _MEMORY_CHILD, str(n)],
            cwd=ROOT,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
            capture_output=True,
            text=True,
            check=True,
        )
        out[f"slots_{n}"] = json.loads(result.stdout.strip().splitlines()[-1])
    return out


def _study_minutes(
    train_s: dict[str, float],
    before_random: float,
    before_grid: float,
    now_random: float,
    now_grid: float,
    now_random_again: float,
    now_grid_again: float,
    opening: float,
    concurrency: float = 1.0,
) -> dict[str, Any]:
    """The study's wall time on :data:`WORKERS` workers, before, now and now one episode
    at a time, from each learning agent's training seconds and one checkpoint's
    evaluation seconds each way (:func:`study_estimate`); now, the checkpoints after a
    cell's first cost what a second evaluation on the same batch does (``_again``).
    ``concurrency``: a worker's speed beside the others against alone
    (:func:`concurrency_factor`); every cell takes ``1 / concurrency`` times as long."""
    before_cell = {n: t + CHECKPOINTS * before_random + before_grid for n, t in train_s.items()}
    first, again = now_random + now_grid, now_random_again + now_grid_again
    now_cell = {n: t + opening + first + (CHECKPOINTS - 1) * again for n, t in train_s.items()}
    before_cell["lmi"] = 2 * before_random + before_grid
    now_cell["lmi"] = opening + first + again

    def wall(cells: dict[str, float]) -> float:
        work = STUDY_SEEDS * sum(cells.values())
        return max(work / WORKERS, max(cells.values())) / concurrency

    unbatched_cell = {
        n: t + CHECKPOINTS * (2 * before_random + before_grid) for n, t in train_s.items()
    }
    unbatched_cell["lmi"] = 2 * (2 * before_random + before_grid)
    before, now, unbatched = wall(before_cell), wall(now_cell), wall(unbatched_cell)
    training = wall({**train_s, "lmi": 0.0})
    return {
        "checkpoint_random_starts_before_s": before_random,
        "checkpoint_omega_and_reset_starts_now_s": now_random,
        "grid_before_s": before_grid,
        "grid_now_s": now_grid,
        "checkpoint_omega_and_reset_starts_now_again_s": now_random_again,
        "grid_now_again_s": now_grid_again,
        "cell_before_s": before_cell,
        "cell_now_s": now_cell,
        "study_before_min": before / 60,
        "study_now_min": now / 60,
        "study_now_training_only_min": training / 60,
        "study_now_one_at_a_time_min": unbatched / 60,
        "ratio_study_now_to_before": now / before,
    }


_TRAINING_CHILD = """
import json
from benchmark.perf.training import training_throughput
print(json.dumps(training_throughput("phydrl", steps=1000, repeats=1)["steps_per_s"]))
"""


def concurrency_factor(workers: int = WORKERS) -> float:
    """A worker's training speed while ``workers`` train at once, against one training
    alone: phydrl's steps/s in child processes, one alone and then ``workers`` started
    together (they share caches and memory bandwidth). In the whole study run on this
    machine the cells trained 15–18 % slower than the single-process rates; this factor
    measured 0.95 there, so it explains a part of that, not all."""

    def rates(count: int) -> list[float]:
        children = [
            subprocess.Popen(
                [sys.executable, "-c", _TRAINING_CHILD],
                cwd=ROOT,
                env={**os.environ, "PYTHONPATH": str(ROOT)},
                stdout=subprocess.PIPE,
                text=True,
            )
            for _ in range(count)
        ]
        out = [child.communicate()[0] for child in children]
        if any(child.returncode for child in children):
            raise RuntimeError(f"a training child failed: {out}")
        return [float(text.strip().splitlines()[-1]) for text in out]

    alone = rates(1)[0]
    return float(np.mean(rates(workers))) / alone


def study_estimate(agent=None, design: SafetyDesign | None = None, grid=None) -> dict[str, Any]:
    """The 5-seed ``cartpole_nominal`` study on two workers, before and now, from measured
    parts (module docstring), and now's protocol run one episode at a time
    (``study_now_one_at_a_time_min``). Every learning agent's evaluation is costed as the
    trained phydrl's (drl's episodes end sooner, so it is an upper bound); ``lmi`` is
    evaluated at the first and last checkpoints (its rows repeat in between).

    The top-level figures are from wall times; ``cpu`` repeats them from this process's
    CPU times, what the study takes on two cores of its own (the wall times of a shared
    machine count the other processes' load). ``study_now_training_only_min`` is the
    training's part alone, which batched evaluation does not change. The top level and
    ``cpu`` count the learners of :data:`ISSUE_LEARNERS`; ``wall_with_drl0`` and
    ``cpu_with_drl0`` the scenario's learners as it is now (:data:`STUDY_LEARNERS`)."""
    if agent is None or design is None:
        agent, design = trained_phydrl()
    grid = grid or grid_evaluation(agent, design)
    random_runs = evaluate_both_ways(agent, design, EPISODES, ("reset",), None)
    kinds_runs = evaluate_both_ways(agent, design, EPISODES, ("omega", "reset"), None)
    parts = grid["_parts"]  # the pool is opened once a cell and kept across checkpoints
    rates = {
        label: training_throughput(name, steps=1000, repeats=3, options=options)
        for label, name, options in STUDY_LEARNERS
    }
    concurrency = concurrency_factor()
    out: dict[str, Any] = {
        "training_steps_per_s": {n: r["steps_per_s"] for n, r in rates.items()},
        "training_cpu_steps_per_s": {n: r["cpu_steps_per_s"] for n, r in rates.items()},
        "concurrency_factor": concurrency,
    }
    for label, time_key, rate_key in (
        ("wall", "wall_s", "steps_per_s"),
        ("cpu", "cpu_s", "cpu_steps_per_s"),
        ("wall_with_drl0", "wall_s", "steps_per_s"),
        ("cpu_with_drl0", "cpu_s", "cpu_steps_per_s"),
    ):
        learners = rates if label.endswith("drl0") else {k: rates[k] for k in ISSUE_LEARNERS}
        minutes = _study_minutes(
            {n: STUDY_STEPS / r[rate_key] for n, r in learners.items()},
            random_runs["one_by_one"][time_key],
            parts["one_by_one"][time_key],
            kinds_runs["batched"][time_key],
            parts["batched"][time_key],
            kinds_runs["batched_again"][time_key],
            parts["batched_again"][time_key],
            parts["batched"]["open_" + time_key],
            concurrency,
        )
        if label == "wall":
            out.update(minutes)
        else:
            out[label] = minutes
    out["target_now_min"] = 12.0
    return out


def snow_lmi(env: PlantEnv, design: SafetyDesign) -> Any:
    """``lmi`` on ``env`` (reset with seed 0 first), as the A1 measurements run it."""
    env.reset(seed=0)
    return make_agent("lmi", AgentContext.for_env(env, design, np.random.default_rng(0)))


def snow_condition() -> tuple[Any, Any, SafetyDesign]:
    """``snow_road``'s plant, first test condition's variations and design: the A1
    evaluation that :func:`a1_evaluation` and
    :func:`~benchmark.perf.a1.a1_evaluation_breakdown` measure."""
    from benchmark.run.scenario import load_scenario, scenario_design

    scenario = load_scenario("snow_road", "smoke")
    return scenario.plant, scenario.file.test[0].variations, scenario_design(scenario)


def a1_evaluation(robots: int = 8, steps: int = 200) -> dict[str, Any]:
    """``robots`` A1 episodes of ``lmi`` (``snow_road``'s first test condition, ``steps``
    steps), batched (``robots`` slots, the batch that
    :func:`~benchmark.plants.batched.open_plant_batch` opens for the A1) against one
    after another; target: ≥ 3× faster."""
    plant, variations, design = snow_condition()
    plan = evaluation_plan(robots // 2, ("omega", "reset"), None, steps)
    single = PlantEnv(plant, variations, episode_steps=steps)
    try:
        lmi = snow_lmi(single, design)
        act = partial(lmi.act, explore=False)
        one = _timed_evaluation(evaluate_one_by_one, single, act, design, plan)
    finally:
        single.close()
    batch = PlantEnvBatch(plant, variations, robots, episode_steps=steps, one_run=True)
    try:
        act = partial(lmi.act_batch, explore=False)
        batched = _timed_evaluation(evaluate, batch, act, design, plan)
        kind = type(batch.plants).__name__
    finally:
        batch.close()
    return {
        "robots": robots,
        "steps": sum(r["length"] for r in one["rows"]),
        "batch": kind,
        "one_by_one_wall_s": one["wall_s"],
        "batched_wall_s": batched["wall_s"],
        "ratio_batched_a1_to_sequential": one["wall_s"] / batched["wall_s"],
        "one_by_one_cpu_s": one["cpu_s"],
        "batched_cpu_s": batched["cpu_s"],
        "ratio_cpu": one["cpu_s"] / batched["cpu_s"],
        "same_lengths": [r["length"] for r in one["rows"]]
        == [r["length"] for r in batched["rows"]],
    }


def measure_evaluation() -> dict[str, Any]:
    """All of the above, sharing one trained agent and one grid measurement."""
    agent, design = trained_phydrl()
    grid = grid_evaluation(agent, design)
    study = study_estimate(agent, design, grid)
    grid.pop("_parts")
    return {
        "grid": grid,
        "memory": batched_grid_memory(),
        "study": study,
        "a1": a1_evaluation(),
    }
