"""``make perf``: the speed and memory benchmarks, printed as ratios measured in one run.

Not a test: figures depend on the machine and its load, so each target is a ratio of
two measurements taken back to back in the same process.

1. Environment step: µs per ``step`` of the FMU cart-pole env (through
   ``gymnasium.make``), of a raw FMU ``doStep`` (the plant adapter), of each zoo plant's
   env and of Gymnasium's ``CartPole-v1``, the medians of alternating rounds; targets:
   FMU env / CartPole-v1 ≤ 1.0, each zoo plant's ≤ 1.2.
2. Training throughput (``benchmark.perf.training``), with the FLOPs of one update
   against the matrix-product rate at the same shapes (``training_flop_share``), and
   peak memory of a worker; seeds in lockstep against one after another
   (``benchmark.perf.lockstep``).
3. The A1's real-time factor with the full controller beside bare ``mj_step``
   (``benchmark.perf.a1``), and the safe-region map's evaluation of one agent and
   seed batched against one robot at a time (target ≥ 2×).
4. Evaluation (``benchmark.perf.evaluation``): the 80×80 envelope grid of a trained
   phydrl batched against one episode at a time (``ratio_batched_grid_to_sequential``,
   target ≥ 15), the memory of the grid batched over 6,400 FMU instances (target
   ≤ 300 MB extra), eight A1 episodes batched (target ≥ 3×), and the 5-seed
   ``cartpole_nominal`` study with the grid at every checkpoint, estimated from
   measured parts (target ≤ 12 min on 2 workers).
5. Executor scaling: an 8-cell grid with 1 and 2 local workers and on Ray (2 CPUs).
6. Harness overhead of a mid-size run: the share of wall time outside environment
   steps, agent calls and training updates; target < 10 %.
7. Certificates (``benchmark.perf.certificates``): the LMI controller of the authors'
   design certified on the linear model without disturbance; target 100 % in ≤ 10 s.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

import gymnasium as gym
import numpy as np

from benchmark.env.plant_env import PlantEnv


def _per_step_us(step, reset, n: int) -> float:
    reset()
    t0 = time.perf_counter()
    for _ in range(n):
        if step():
            reset()
    return (time.perf_counter() - t0) / n * 1e6


ZOO_PLANTS = ("vehicle_lateral", "quarter_car", "quadrotor_2d")
"""The zoo's plants, whose environment step is measured against Gymnasium's
``CartPole-v1`` like the cart-pole's (target ≤ 1.2×)."""


def _env_loop(env: gym.Env, action: np.ndarray) -> tuple:
    """(step, reset) callables of ``env`` for :func:`_per_step_us`, with ``action``."""

    def step() -> bool:
        _, _, term, trunc, _ = env.step(action)
        return term or trunc

    return step, lambda: env.reset(seed=0)


def env_step_costs(n: int = 20000, rounds: int = 7) -> dict[str, float]:
    """µs per step of the loops, each the median of ``rounds`` alternating rounds of ``n``
    steps: the FMU cart-pole environment, its raw FMU step, Gymnasium's ``CartPole-v1``,
    and each zoo plant's environment (a zero action). Each ratio to ``CartPole-v1`` is
    the median of the rounds' ratios (a round's loops run back to back, so the machine's
    drift between rounds cancels)."""
    ours = gym.make("benchmark.env:phydrl_bench/CartPole-v0")
    theirs = gym.make("CartPole-v1")
    zoo = {name: PlantEnv(name) for name in ZOO_PLANTS}
    plant = ours.unwrapped.plant
    force = np.array([0.5])
    start = np.zeros(4)
    counter = {"k": 0}

    def raw_step() -> bool:
        plant.step(force)
        counter["k"] += 1
        return counter["k"] % 500 == 0

    loops = {
        "fmu_env_us": _env_loop(ours, force),
        "gym_cartpole_us": _env_loop(theirs, 1),
        "raw_fmu_step_us": (raw_step, lambda: plant.reset(start)),
        **{
            f"{name}_env_us": _env_loop(env, np.zeros(env.action_space.shape))
            for name, env in zoo.items()
        },
    }
    times: dict[str, list[float]] = {key: [] for key in loops}
    for _ in range(rounds):
        for key, (step, reset) in loops.items():
            times[key].append(_per_step_us(step, reset, n))
    for env in (ours, theirs, *zoo.values()):
        env.close()
    gym_us = np.array(times["gym_cartpole_us"])
    result = {key: float(np.median(values)) for key, values in times.items()}
    ratios = {"ratio_fmu_env_to_gym_cartpole": "fmu_env_us"}
    ratios["ratio_raw_fmu_to_gym_cartpole"] = "raw_fmu_step_us"
    ratios.update({f"ratio_{name}_env_to_gym_cartpole": f"{name}_env_us" for name in ZOO_PLANTS})
    for ratio, key in ratios.items():
        result[ratio] = float(np.median(np.array(times[key]) / gym_us))
    return result


def harness_overhead() -> dict[str, float]:
    """Wall time of the one-worker mid-size run ``scenarios/perf/overhead.yaml`` against
    the time spent in training steps and evaluation rollouts (environment + agent): the
    rest is the harness (design, checks, metrics, storage, tables, plots)."""
    from benchmark.catalog import SCENARIO_DIR
    from benchmark.run.runner import run_scenario
    from benchmark.run.scenario import load_scenario

    scenario = load_scenario(SCENARIO_DIR / "perf" / "overhead.yaml")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        summary = run_scenario(scenario, workers=1, run_dir=Path(tmp) / "run", show_progress=False)
        total = time.perf_counter() - t0
        metas = summary.store.cell_meta()
    inner = sum(m["train_wall_s"] + m["rollout_wall_s"] for m in metas)
    return {"run_wall_s": total, "steps_and_rollouts_s": inner, "overhead_share": 1 - inner / total}


def _cpu_times() -> list[int]:
    """The machine's aggregate CPU times from ``/proc/stat`` (jiffies; empty if absent)."""
    try:
        return [int(v) for v in Path("/proc/stat").read_text().split("\n")[0].split()[1:]]
    except OSError:
        return []


def _steal_share(before: list[int], after: list[int]) -> float:
    """Share of CPU time the hypervisor took from this VM between two readings."""
    if len(before) < 8 or len(after) < 8:
        return float("nan")
    delta = [b - a for a, b in zip(before, after, strict=True)]
    return delta[7] / max(1, sum(delta[:8]))


def executor_scaling() -> dict[str, float]:
    """Wall time of the 8-cell grid ``scenarios/perf/grid8.yaml`` with 1 and 2 local
    workers and on a local Ray instance with 2 CPUs (target: 2 workers ≥ 1.7× faster).

    The machine's speed drifts between runs minutes apart, so each run also reports
    ``cells_per_wall``, the summed wall time of its cells over its own wall time: the
    speed-up over running the same cells one after the other, measured within the run;
    and ``cpu_steal_share``, the CPU time the hypervisor took meanwhile."""
    from benchmark.catalog import SCENARIO_DIR
    from benchmark.run.runner import run_scenario
    from benchmark.run.scenario import load_scenario

    scenario = load_scenario(SCENARIO_DIR / "perf" / "grid8.yaml", "smoke")
    walls = {}
    for label, executor, workers in (
        ("local_1", "local", 1),
        ("local_2", "local", 2),
        ("ray_2", "ray", 2),
    ):
        with tempfile.TemporaryDirectory() as tmp:
            cpu0 = _cpu_times()
            t0 = time.perf_counter()
            summary = run_scenario(
                scenario,
                executor=executor,
                workers=workers,
                run_dir=Path(tmp) / "run",
                show_progress=False,
                build_tables=False,
            )
            walls[f"{label}_wall_s"] = wall = time.perf_counter() - t0
            cells = sum(m["wall_s"] for m in summary.store.cell_meta())
            walls[f"{label}_cells_per_wall"] = cells / wall
            walls[f"{label}_cpu_steal_share"] = _steal_share(cpu0, _cpu_times())
    walls["speedup_local_2_over_1"] = walls["local_1_wall_s"] / walls["local_2_wall_s"]
    walls["speedup_ray_2_over_local_1"] = walls["local_1_wall_s"] / walls["ray_2_wall_s"]
    walls["ray_start_and_stop_s"] = _ray_start_and_stop()
    walls["speedup_ray_2_over_local_1_without_ray_start"] = walls["local_1_wall_s"] / (
        walls["ray_2_wall_s"] - walls["ray_start_and_stop_s"]
    )
    return walls


def _ray_start_and_stop() -> float:
    """Seconds to start and stop a local 2-CPU Ray instance, the Ray executor's fixed cost."""
    import ray

    t0 = time.perf_counter()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    ray.shutdown()
    return time.perf_counter() - t0


def _optional(module: str, function: str) -> dict | str:
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        return f"not available: {exc}"
    return getattr(mod, function)()


SECTIONS: dict[str, tuple[str, str]] = {
    "training": ("benchmark.perf.training", "measure_training"),
    "lockstep": ("benchmark.perf.lockstep", "measure_lockstep"),
    "a1": ("benchmark.perf.a1", "measure_a1"),
    "a1_qp": ("benchmark.perf.a1", "measure_a1_qp"),
    "a1_breakdown": ("benchmark.perf.a1", "a1_evaluation_breakdown"),
    "a1_map": ("benchmark.perf.a1", "a1_map_evaluation"),
    "a1_tick_break_even": ("benchmark.perf.a1", "a1_tick_break_even"),
    "agents": ("benchmark.perf.agents", "measure_agents"),
    "evaluation": ("benchmark.perf.evaluation", "measure_evaluation"),
    "composite": ("benchmark.perf.composite", "measure_composite"),
    "comparisons": ("benchmark.perf.comparisons", "measure_comparisons"),
    "certificates": ("benchmark.perf.certificates", "measure_certificates"),
}
"""The sections after the environment step, in their order: name -> (module, function)."""
ORDER = ("env_step", *SECTIONS, "executors", "harness")
"""Every section's name, in the order of a whole run."""


def chosen_sections(argv: list[str]) -> list[str]:
    """The sections that ``argv`` asks for (``--only a1_map,env_step``: those, in
    :data:`ORDER`; none: all). An unknown name exits 2 naming it and the names."""
    parser = argparse.ArgumentParser(
        prog="python -m benchmark.perf",
        description="The speed and memory benchmarks (make perf), as ratios measured in one run.",
    )
    parser.add_argument(
        "--only",
        metavar="SECTION[,SECTION...]",
        help="run these sections only (default: all, about 36 minutes): " + ", ".join(ORDER),
    )
    args = parser.parse_args(argv)
    if args.only is None:
        return list(ORDER)
    asked = [name.strip() for name in args.only.split(",")]
    unknown = [name for name in asked if name not in ORDER]
    if unknown or not any(asked):
        parser.error(f"--only: found {args.only!r}, expected sections among " + ", ".join(ORDER))
    return [name for name in ORDER if name in asked]


def main(argv: list[str] | None = None) -> int:
    sections = chosen_sections(sys.argv[1:] if argv is None else argv)
    own = {
        "env_step": ("environment step (µs, best of 3)", env_step_costs),
        "executors": ("executor scaling (8-cell grid)", executor_scaling),
        "harness": ("harness overhead (mid-size run, 1 worker)", harness_overhead),
    }
    for name in sections:
        if name in own:
            heading, measure = own[name]
        else:
            heading, measure = name, partial(_optional, *SECTIONS[name])
        print(f"== {heading} ==", flush=True)
        print(json.dumps(measure(), indent=2, default=str), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
