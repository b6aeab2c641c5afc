"""The learner against a task that no one here wrote: Gymnasium's ``Pendulum-v1``.

The DDPG core configured as TD3 with rl-baselines3-zoo's Pendulum-v1 hyperparameters
(:data:`tests.gymnasium_adapter.ZOO_TD3_PENDULUM`: γ 0.98, Adam 1e-3, batch 256,
400-300 ReLU, τ 0.005, policy delay 2, target smoothing 0.2 clipped 0.5, exploration
noise 0.1, 10 000 uniform random steps before the first update, then one update per
step) must reach a mean return of at least −250 over 10 deterministic episodes within
20 000 steps, as stable-baselines3's TD3 does with the same settings (seed 0, these
evaluation episodes: −132 at 15 000 steps, −113 at 20 000). One test trains the bare
core, the other the ``drl`` agent through the agent API (its features, action scaling,
stored DRL action and update), with the training reward replaced by the environment's
(:class:`tests.gymnasium_adapter.EnvRewardDRLAgent`).

Each run is seeded (reset seeds, numpy and torch generators) and stops at the first
evaluation (every 500 steps from 11 000) that reaches −250: seed 0 does at 14 500 steps
(core, −156) and 13 500 (``drl``, −237); trained on, seeds 0, 1 and 2 are at −146 to
−132 by 15 000 steps and about −110 by 20 000, on either path. A broken learner trains
all 20 000 steps and fails: checked by hand (monkeypatched in a scratch process) with
γ = 0, the ``not_done`` mask inverted (on Pendulum, which never terminates, the same as
γ = 0), the actor's gradient sign flipped, no target updates (τ = 0) and the reward's
sign flipped: none got a mean return above −1100. A TD3 detail that does not break
learning (the max of the twin critics instead of the min) still passes: the target
formula and the terminal mask are held to hand-computed numbers in
``tests/test_learner_oracle.py``.
"""

from __future__ import annotations

from collections.abc import Iterator

import gymnasium
import pytest
import torch

from tests.gymnasium_adapter import (
    ENV_ID,
    ZOO_TD3_PENDULUM,
    AgentLearner,
    CoreLearner,
    Learner,
    train,
)

THRESHOLD = -250.0
"""Mean return over the 10 deterministic evaluation episodes that a run must reach."""
SEED = 0
CHECKPOINTS = tuple(range(11_000, 20_001, 500))
"""Steps after which a run is evaluated (the first 10 000 take random actions)."""


@pytest.fixture(autouse=True)
def one_torch_thread() -> Iterator[None]:
    """One torch thread (the agent sets it too; two threads are slower on these
    networks), restored afterwards."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def reaches_threshold(learner: Learner) -> None:
    """Train ``learner`` with the zoo settings and check that it reaches the threshold."""
    evaluations = train(learner, ZOO_TD3_PENDULUM, SEED, CHECKPOINTS, stop_at=THRESHOLD)
    curve = ", ".join(f"{e.step}: {e.mean_return:.0f}" for e in evaluations)
    assert evaluations[-1].mean_return >= THRESHOLD, f"mean returns by step: {curve}"


@pytest.mark.slow
def test_td3_core_learns_gymnasium_pendulum() -> None:
    env = gymnasium.make(ENV_ID)
    learner = CoreLearner(
        ZOO_TD3_PENDULUM, env.observation_space.shape[0], env.action_space.high, SEED
    )
    env.close()
    reaches_threshold(learner)


@pytest.mark.slow
def test_drl_agent_learns_gymnasium_pendulum() -> None:
    env = gymnasium.make(ENV_ID)
    learner = AgentLearner(ZOO_TD3_PENDULUM, env, SEED)
    env.close()
    reaches_threshold(learner)
