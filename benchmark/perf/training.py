"""Training speed and memory, for ``make perf``: measurement functions that return dicts.

* :func:`training_throughput`: environment steps per second of our training loop (one
  DDPG update per step after the prefill) on the cart-pole FMU under the Beta
  disturbance, one torch thread;
* :func:`sb3_td3_throughput`: stable-baselines3's TD3 on the same environment with the
  same networks (128-128-128 ReLU), batch 128, ``learning_starts`` 128,
  ``train_freq`` 1, ``gradient_steps`` 1, one torch thread;
* :func:`training_peak_rss`: peak resident memory of a fresh training worker with a
  10⁶-transition replay buffer, measured in a child process;
* :func:`measure_training`: all of them, with the ratios.

Each rate is the best of ``repeats`` timed segments after an untimed warm-up (the
machine is shared; the best segment is the least disturbed), in wall-clock and in CPU
seconds.

Against the physical limit (``flops=True``): the FLOPs of one update are those of its
matrix products (:meth:`agents.ddpg.DDPG.update_products`, counted from the networks'
shapes and the batch: 2 FLOPs per multiply-add; the forwards of the target networks,
of the critic(s) and of the actor, and every backward product the hand-written
gradients compute: a layer's weight gradient and input gradient each cost its
forward's, so a backward is 2× its forward less the products a gradient does not need,
the first layer's input gradient and, in the actor step, the critic's weight
gradients; the actor part counts once per ``policy_delay`` updates). Elementwise work
(biases, activations, Adam, the soft target update: of order the parameters and the
batch times the widths, a few per cent of these FLOPs) is not counted: it is time the
products' rate does not buy. ``matmul_flops_per_s`` is this machine's rate at the same
products measured in the same run, between the training segments: ``torch.mm`` at each
shape on one thread, each product in the faster of its two layouts (``A B`` or
``(Bᵀ Aᵀ)ᵀ``). ``training_flop_share`` is the training loop's FLOP rate (one update
per step) over it, ``update_flop_share`` the updates' alone.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from agents.api import AgentContext
from agents.phyn import Product
from agents.registry import make_agent
from benchmark.env.plant_env import PlantEnv
from benchmark.run.episode import TrainingStats, train
from benchmark.safety.plant_design import design_for

BETA = {"beta_disturbance": {"scale": 2.0, "ab_range": [0.0, 11.0]}}
AUTHORS_TF_STEPS_PER_S = 188.0
"""The authors' TensorFlow Phy-DRL on a 2-core machine like ours (METHOD §7)."""
ROOT = Path(__file__).resolve().parents[1]


def _best_seconds(
    segments: dict[str, Callable[[], object]], repeats: int
) -> dict[str, tuple[float, float]]:
    """Best (wall, CPU) seconds of each segment over ``repeats`` rounds, each round
    running every segment once in turn (so that they share the machine's load)."""
    best = dict.fromkeys(segments, (math.inf, math.inf))
    for _ in range(repeats):
        for name, segment in segments.items():
            w0, c0 = time.perf_counter(), time.process_time()
            segment()
            wall, cpu = time.perf_counter() - w0, time.process_time() - c0
            best[name] = (min(best[name][0], wall), min(best[name][1], cpu))
    return best


def _rates(seconds: tuple[float, float], count: int) -> dict[str, float]:
    """``count`` events in (wall, CPU) ``seconds`` as steps/s on each clock."""
    return {"steps_per_s": count / seconds[0], "cpu_steps_per_s": count / seconds[1]}


def _matmul_segments(products: Counter[Product], calls: int) -> dict[str, Callable[[], object]]:
    """``calls`` ``torch.mm`` products at each shape of ``products``, in both layouts
    (``A B`` and its transpose ``Bᵀ Aᵀ``), into preallocated outputs; keyed
    ``mm (m, k, n)``."""
    generator = torch.Generator().manual_seed(0)
    segments = {}
    for m, k, n in {
        shape
        for rows, inner, columns in products
        for shape in ((rows, inner, columns), (columns, inner, rows))
    }:
        a = torch.randn((m, k), generator=generator)
        b = torch.randn((k, n), generator=generator)
        out = torch.empty((m, n))

        def segment(a=a, b=b, out=out) -> None:
            for _ in range(calls):
                torch.mm(a, b, out=out)

        segments[f"mm {(m, k, n)}"] = segment
    return segments


def _flop_figures(
    products: Counter[Product], delay: int, seconds: dict[str, tuple[float, float]], steps: int
) -> dict[str, Any]:
    """FLOPs of one update whose ``products`` are those of ``delay`` updates, the
    products' rate (each in its faster layout) and the training's and the updates'
    shares of it, on both clocks, from the best ``seconds`` of ``steps`` of each."""
    flops = sum(2 * m * k * n * count for (m, k, n), count in products.items()) / delay
    out: dict[str, Any] = {"update_flops": flops}
    for clock, prefix in ((0, ""), (1, "cpu_")):
        matmul_s = sum(
            count * min(seconds[f"mm {(m, k, n)}"][clock], seconds[f"mm {(n, k, m)}"][clock])
            for (m, k, n), count in products.items()
        ) / (delay * steps)
        rate = flops / matmul_s
        out[f"{prefix}matmul_flops_per_s"] = rate
        out[f"{prefix}training_flop_share"] = flops * steps / seconds["train"][clock] / rate
        out[f"{prefix}update_flop_share"] = flops * steps / seconds["update"][clock] / rate
    return out


def training_throughput(
    agent: str = "phydrl",
    steps: int = 1000,
    repeats: int = 3,
    warmup: int = 300,
    options: dict[str, Any] | None = None,
    seed: int = 0,
    flops: bool = False,
) -> dict[str, Any]:
    """Our training loop's env steps/s for ``agent`` on the cart-pole, one torch thread.

    With ``flops`` (a DDPG agent), also its updates' rate alone (``update``), the FLOPs
    of one update and the shares of the products' rate (module docstring), the segments
    interleaved: ``steps`` training steps, ``steps`` updates, and ``steps`` updates'
    worth of each product shape."""
    env = PlantEnv("cartpole", BETA, terminate_on_violation=True)
    design = design_for(env.definition, env.plant)
    context = AgentContext.for_env(
        env, design, np.random.default_rng(seed), dict(options or {}), torch_threads=1
    )
    learner = make_agent(agent, context)
    state = {"obs": env.reset(seed=seed)[0]}
    stats = TrainingStats()

    def segment(n: int) -> None:
        state["obs"] = train(env, learner, state["obs"], n, stats)

    segment(warmup)
    segments: dict[str, Callable[[], object]] = {"train": lambda: segment(steps)}
    if flops:
        critic_part, actor_part = learner.ddpg.update_products()
        delay = learner.ddpg.config.policy_delay
        products = Counter(critic_part * delay + actor_part)
        segments["update"] = lambda: [learner.update() for _ in range(steps)]
        segments.update(_matmul_segments(products, steps))
    seconds = _best_seconds(segments, repeats)
    env.close()
    result = {
        "agent": agent,
        "options": dict(options or {}),
        "parameters": learner.parameter_count(),
        "steps": steps,
        **_rates(seconds["train"], steps),
    }
    if flops:
        update = _rates(seconds["update"], steps)
        result["updates_per_s"] = update["steps_per_s"]
        result["cpu_updates_per_s"] = update["cpu_steps_per_s"]
        result.update(_flop_figures(products, delay, seconds, steps))
    return result


def sb3_td3_throughput(
    steps: int = 1000, repeats: int = 3, warmup: int = 300, seed: int = 0
) -> dict[str, Any]:
    """stable-baselines3 TD3's env steps/s on the same cart-pole env and networks."""
    from stable_baselines3 import TD3
    from stable_baselines3.common.logger import Logger

    torch.set_num_threads(1)
    env = PlantEnv("cartpole", BETA, terminate_on_violation=True)
    model = TD3(
        "MlpPolicy",
        env,
        learning_rate=3e-4,
        buffer_size=100_000,
        learning_starts=128,
        batch_size=128,
        tau=0.005,
        gamma=0.4,
        train_freq=1,
        gradient_steps=1,
        policy_kwargs={"net_arch": [128, 128, 128]},
        device="cpu",
        seed=seed,
    )
    model.set_logger(Logger(folder=None, output_formats=[]))  # learn() would make /tmp/SB3-*
    model.learn(warmup)

    seconds = _best_seconds(
        {"learn": lambda: model.learn(steps, reset_num_timesteps=False)}, repeats
    )
    env.close()
    return {"agent": "sb3_td3", "steps": steps, **_rates(seconds["learn"], steps)}


_WORKER = """
import json, resource, sys
import numpy as np
from agents.api import AgentContext
from agents.phyn import Product
from agents.registry import make_agent
from benchmark.env.plant_env import PlantEnv
from benchmark.run.episode import TrainingStats, train
from benchmark.safety.plant_design import design_for
agent, capacity, steps = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
env = PlantEnv("cartpole", {"beta_disturbance": {}}, terminate_on_violation=True)
design = design_for(env.definition, env.plant)
context = AgentContext.for_env(
    env, design, np.random.default_rng(0), {"buffer_capacity": capacity}
)
learner = make_agent(agent, context)
train(env, learner, env.reset(seed=0)[0], steps, TrainingStats())
print(json.dumps({"peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def training_peak_rss(
    agent: str = "phydrl", capacity: int = 1_000_000, steps: int = 1000
) -> dict[str, Any]:
    """Peak RSS (MB) of a child process that builds ``agent`` with a replay buffer of
    ``capacity`` transitions (allocated in full at construction) and trains ``steps``
    steps on the cart-pole."""
    result = subprocess.run(
        [sys.executable, "-c", _WORKER, agent, str(capacity), str(steps)],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        check=True,
    )
    peak = json.loads(result.stdout.strip().splitlines()[-1])["peak_rss_mb"]
    return {"agent": agent, "capacity": capacity, "steps": steps, "peak_rss_mb": peak}


def measure_training(steps: int = 1000, repeats: int = 3) -> dict[str, Any]:
    """Throughput of phydrl, drl (and drl configured as TD3) and of SB3 TD3, and the
    peak memory of a phydrl worker with a 10⁶ buffer."""
    phydrl = training_throughput("phydrl", steps, repeats, flops=True)
    drl = training_throughput("drl", steps, repeats, flops=True)
    drl_td3 = training_throughput(
        "drl", steps, repeats, options={"twin_critics": True, "policy_delay": 2}, flops=True
    )
    sb3 = sb3_td3_throughput(steps, repeats)
    memory = training_peak_rss("phydrl")
    return {
        "phydrl": phydrl,
        "drl": drl,
        "drl_td3": drl_td3,
        "sb3_td3": sb3,
        "memory": memory,
        "ratio_drl_to_sb3_td3": drl["steps_per_s"] / sb3["steps_per_s"],
        "ratio_drl_td3_to_sb3_td3": drl_td3["steps_per_s"] / sb3["steps_per_s"],
        "ratio_phydrl_to_authors_tf": phydrl["steps_per_s"] / AUTHORS_TF_STEPS_PER_S,
    }
