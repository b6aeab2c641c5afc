"""The paper's headline (METHOD §4, §7) with a small budget: under the Beta disturbance,
Phy-DRL keeps every start inside the envelope Ω safe after a budget at which pure DRL
still violates the safety box, with the same seeds.

Evaluation starts: error states drawn from the task's reset range and kept if inside
Ω = {s : sᵀPs ≤ 1} (Theorem 5.3's setting: an invariant Ω never lets them out); each is
rolled out deterministically for 150 steps (the authors' envelope-test length) under the
Beta disturbance. Budget: 2,000 training steps (1,873 DDPG updates after the 128-step
prefill). With seeds 0-2 at this budget, phydrl violated from 0 of 10 starts (0-4
violating steps in training) and drl from 10 of 10 (145-169); drl still violated from
every start at 20,000 steps, and phydrl from none at any budget we tried. The test takes
about 25 s on two cores.
"""

from __future__ import annotations

import numpy as np
import pytest

from agents.api import Agent, AgentContext
from agents.registry import make_agent
from benchmark.env.plant_env import PlantEnv
from benchmark.safety.design import SafetyDesign, design_for

BUDGET = 2000
SEEDS = (0, 1)
STARTS = 10
EVAL_STEPS = 150
BETA = {"beta_disturbance": {"scale": 2.0, "ab_range": [0.0, 11.0]}}


def train(agent: Agent, env: PlantEnv, steps: int, seed: int) -> int:
    """Train for ``steps`` steps; returns the number of steps that violated the box."""
    obs, _ = env.reset(seed=seed)
    violations = 0
    for _ in range(steps):
        action = agent.act(obs, explore=True)
        next_obs, _, terminated, truncated, info = env.step(action)
        agent.observe(obs, action, next_obs, terminated)
        agent.update()
        violations += info["violation"]
        obs = env.reset()[0] if terminated or truncated else next_obs
    return violations


def envelope_starts(env: PlantEnv, design: SafetyDesign, count: int) -> np.ndarray:
    rng = np.random.default_rng(2024)
    starts = rng.uniform(
        env.task.reset_low, env.task.reset_high, (50 * count, env.task.reset_low.size)
    )
    inside = starts[design.contains(starts)]
    assert len(inside) >= count
    return inside[:count]


def violating_starts(agent: Agent, env: PlantEnv, starts: np.ndarray, seed: int) -> int:
    """Starts from which a deterministic rollout leaves the safety box."""
    count = 0
    for k, start in enumerate(starts):
        obs, info = env.reset(seed=seed * 1000 + k, options={"error": start})
        violated = info["violation"]
        for _ in range(EVAL_STEPS):
            obs, _, terminated, truncated, info = env.step(agent.act(obs, explore=False))
            violated |= info["violation"]
            if terminated or truncated:
                break
        count += violated
    return count


@pytest.mark.slow
def test_phydrl_keeps_the_envelope_safe_where_drl_does_not() -> None:
    train_env = PlantEnv("cartpole", BETA, terminate_on_violation=True)
    test_env = PlantEnv("cartpole", BETA)
    design = design_for(train_env.definition, train_env.plant)
    starts = envelope_starts(test_env, design, STARTS)
    results = {}
    for seed in SEEDS:
        for name in ("phydrl", "drl"):
            rng = np.random.default_rng(seed)
            agent = make_agent(name, AgentContext.for_env(train_env, design, rng))
            training = train(agent, train_env, BUDGET, seed)
            results[name, seed] = (training, violating_starts(agent, test_env, starts, seed))
    train_env.close()
    test_env.close()
    for seed in SEEDS:
        (phy_train, phy_eval), (drl_train, drl_eval) = results["phydrl", seed], results["drl", seed]
        assert phy_eval == 0, results
        assert drl_eval > 0, results
        assert phy_train < drl_train, results
