"""The seeds-in-lockstep prototype (benchmark/perf/lockstep.py): its batched update is
each seed's own update, up to the rounding of batched products."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from agents.ddpg import DDPG, DDPGConfig
from agents.phyn import mlp_network
from benchmark.perf.lockstep import SeedBatchDDPG, SeedBatchNetwork


def seed_core(seed: int) -> DDPG:
    """A small drl-like core (MLPs, one critic) with a filled buffer, from ``seed``."""
    generator = torch.Generator().manual_seed(seed)
    rng = np.random.default_rng(seed)
    config = DDPGConfig(batch_size=32, buffer_capacity=500, prefill=1, actor_lr=1e-3)
    core = DDPG(
        mlp_network(3, 1, [16, 16], "relu", "tanh", generator),
        lambda: mlp_network(4, 1, [16, 16], "relu", "identity", generator),
        3,
        1,
        config,
        rng,
    )
    s, a = rng.uniform(-1, 1, (500, 3)), rng.uniform(-1, 1, (500, 1))
    core.buffer.add(s, a, rng.normal(size=500), rng.uniform(-1, 1, (500, 3)), rng.random(500) < 0.2)
    return core


def test_the_batched_update_is_each_seeds_own_update() -> None:
    seeds = [0, 1, 2]
    alone = [seed_core(seed) for seed in seeds]
    for core in alone:  # past a first update, so that Adam's moments are copied in too
        core.update()
    batched = [seed_core(seed) for seed in seeds]
    for core in batched:
        core.update()
    batch = SeedBatchDDPG(batched)
    start = batch.actor.per_seed().clone()
    for _ in range(5):
        batch.update()
        for core in alone:
            core.update()
    assert (batch.actor.per_seed() - start).abs().max() > 1e-3  # the updates moved it
    for name, network, own in (
        ("actor", batch.actor, [core.actor for core in alone]),
        ("critic", batch.critic, [core.critics[0].net for core in alone]),
        ("actor_target", batch.actor_target, [core.actor_target for core in alone]),
        ("critic_target", batch.critic_target, [core.critic_targets[0].net for core in alone]),
    ):
        expected = SeedBatchNetwork(own, with_grad=False).per_seed()
        torch.testing.assert_close(network.per_seed(), expected, rtol=1e-5, atol=1e-6, msg=name)


def test_twin_critics_are_refused() -> None:
    core = seed_core(0)
    twin = DDPG(
        core.actor,
        lambda: mlp_network(4, 1, [16, 16], "relu", "identity"),
        3,
        1,
        DDPGConfig(twin_critics=True, policy_delay=2, buffer_capacity=10),
        np.random.default_rng(0),
    )
    with pytest.raises(ValueError, match="one critic"):
        SeedBatchDDPG([twin])
