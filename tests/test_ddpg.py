"""The DDPG core (agents/ddpg.py): learning, TD3 options, soft targets, the buffer, Adam."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from agents.ddpg import (
    DDPG,
    DDPGConfig,
    FlatAdam,
    ReferenceDDPG,
    ReplayBuffer,
    flatten_parameters,
)
from agents.phyn import PhyNetwork, mlp_network, monomial_parity, monomials, phyn_network


def bandit(config: DDPGConfig, seed: int = 0, fill: int = 2000) -> DDPG:
    """A one-step problem: s ~ U[-1, 1], reward −(a − s/2)², every transition terminal,
    so Q(s, a) = reward and the optimal policy is a = s/2."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    ddpg = DDPG(
        mlp_network(1, 1, [32, 32], "relu", "tanh"),
        lambda: mlp_network(2, 1, [32, 32], "relu", "identity"),
        1,
        1,
        config,
        rng,
    )
    s = rng.uniform(-1, 1, (fill, 1))
    a = rng.uniform(-1, 1, (fill, 1))
    ddpg.buffer.add(s, a, -((a - s / 2) ** 2)[:, 0], s, np.ones(fill, dtype=bool))
    return ddpg


def policy_error(ddpg: DDPG) -> float:
    s = np.linspace(-1, 1, 101)[:, None].astype(np.float32)
    return float(np.mean((ddpg.actions(s) - s / 2) ** 2))


def test_training_on_a_tiny_problem_fits_the_critic_and_the_policy() -> None:
    ddpg = bandit(DDPGConfig(actor_lr=1e-3, critic_lr=1e-3, buffer_capacity=2000))
    error_before = policy_error(ddpg)
    first = [ddpg.update()["critic_loss"] for _ in range(20)]
    for _ in range(1500):
        last = ddpg.update()
    assert last["critic_loss"] < 0.2 * np.mean(first)
    assert policy_error(ddpg) < 0.1 * error_before and policy_error(ddpg) < 0.005


def test_no_update_before_prefill() -> None:
    ddpg = bandit(DDPGConfig(prefill=3000, buffer_capacity=5000))
    assert ddpg.update() == {} and ddpg.critic_updates == 0


def test_td3_options_make_twin_critics_and_delay_the_actor() -> None:
    ddpg = bandit(DDPGConfig(twin_critics=True, policy_delay=2, buffer_capacity=2000))
    assert len(ddpg.critics) == 2 and len(ddpg.critic_targets) == 2
    assert not torch.equal(
        ddpg.critics[0].net.layers[0].weight, ddpg.critics[1].net.layers[0].weight
    )
    losses = [ddpg.update() for _ in range(10)]
    assert ddpg.critic_updates == 10 and ddpg.actor_updates == 5
    assert ["actor_loss" in loss for loss in losses] == [False, True] * 5

    def snapshot() -> list[torch.Tensor]:
        flats = (ddpg.actor_flat, ddpg.actor_target_flat, ddpg.critic_flat, ddpg.critic_target_flat)
        return [f.detach().clone() for f in flats]

    before = snapshot()
    ddpg.update()  # a critic-only update: the actor and the targets stay
    middle = snapshot()
    assert [torch.equal(a, b) for a, b in zip(before, middle, strict=True)] == [
        True,
        True,
        False,
        True,
    ]
    ddpg.update()  # an actor update: everything moves
    after = snapshot()
    assert not any(torch.equal(a, b) for a, b in zip(middle, after, strict=True))


def test_twin_targets_take_the_minimum() -> None:
    ddpg = bandit(DDPGConfig(twin_critics=True, target_noise=0.0, buffer_capacity=2000))
    obs = torch.rand(16, 1)
    reward, not_done = torch.zeros(16, 1), torch.ones(16, 1)
    with torch.no_grad():
        action = ddpg.actor_target(obs)
        q = torch.minimum(*(c(obs, action) for c in ddpg.critic_targets))
    torch.testing.assert_close(ddpg.targets(obs, reward, not_done), ddpg.config.gamma * q)


def test_target_networks_move_by_tau() -> None:
    ddpg = bandit(DDPGConfig(tau=0.1, buffer_capacity=2000))
    with torch.no_grad():  # make online and target differ
        ddpg.actor_target_flat.add_(0.3)
        ddpg.critic_target_flat.sub_(0.2)
    actor_target = ddpg.actor_target_flat.detach().clone()
    critic_target = ddpg.critic_target_flat.detach().clone()
    ddpg.update()
    expected_actor = actor_target + 0.1 * (ddpg.actor_flat.detach() - actor_target)
    expected_critic = critic_target + 0.1 * (ddpg.critic_flat.detach() - critic_target)
    torch.testing.assert_close(ddpg.actor_target_flat.detach(), expected_actor)
    torch.testing.assert_close(ddpg.critic_target_flat.detach(), expected_critic)


def test_the_same_seed_gives_the_same_training() -> None:
    runs = []
    for _ in range(2):
        ddpg = bandit(DDPGConfig(exploration_noise=0.3, buffer_capacity=2000), seed=3)
        losses = [ddpg.update()["critic_loss"] for _ in range(30)]
        runs.append((losses, ddpg.act(np.array([0.2]), explore=True)))
    assert runs[0][0] == runs[1][0]
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


def test_flat_parameters_share_storage_and_gradients() -> None:
    torch.manual_seed(0)
    net = mlp_network(3, 2, [8], "tanh", "identity")
    reference = copy.deepcopy(net)
    flat = flatten_parameters(net, with_grad=True)
    x = torch.randn(16, 3)
    net(x).square().sum().backward()
    reference(x).square().sum().backward()
    grads = torch.cat([p.grad.reshape(-1) for p in reference.parameters()])
    torch.testing.assert_close(flat.grad, grads)
    with torch.no_grad():
        flat.zero_()
    assert all(torch.all(p == 0) for p in net.parameters())


def test_flat_adam_equals_torch_adam() -> None:
    torch.manual_seed(0)
    ours = torch.nn.Parameter(torch.randn(50))
    ours.grad = torch.zeros(50)
    theirs = torch.nn.Parameter(ours.detach().clone())
    flat_adam, torch_adam = FlatAdam(ours, 1e-2), torch.optim.Adam([theirs], lr=1e-2)
    for _ in range(30):
        grad = torch.randn(50)
        ours.grad.copy_(grad)
        theirs.grad = grad.clone()
        flat_adam.step()
        torch_adam.step()
    torch.testing.assert_close(ours.detach(), theirs.detach())


def test_replay_buffer_is_a_ring() -> None:
    buffer = ReplayBuffer(5, obs_dim=2, act_dim=1)
    obs = np.arange(14, dtype=float).reshape(7, 2)
    buffer.add(obs[:3], np.zeros((3, 1)), np.arange(3), obs[:3] + 1, np.zeros(3, dtype=bool))
    buffer.add(obs[3:], np.zeros((4, 1)), np.arange(3, 7), obs[3:] + 1, np.ones(4, dtype=bool))
    assert buffer.size == 5 and buffer.cursor == 2
    o, _, r, o2, not_done = buffer.split(buffer.rows)
    assert r[:, 0].tolist() == [5, 6, 2, 3, 4]
    np.testing.assert_array_equal(o2, o + 1)
    assert not_done[:, 0].tolist() == [0, 0, 1, 0, 0]
    assert buffer.rows.dtype == np.float32
    rows = buffer.sample(np.random.default_rng(0), 1000)
    assert set(buffer.split(rows)[2][:, 0].tolist()) == {2, 3, 4, 5, 6}


def test_adding_one_transition_at_a_time_fills_the_same_ring() -> None:
    rng = np.random.default_rng(3)
    obs, action = rng.normal(size=(7, 2)), rng.normal(size=(7, 1))
    reward, next_obs, done = rng.normal(size=7), rng.normal(size=(7, 2)), rng.random(7) > 0.5
    batch, single = ReplayBuffer(5, obs_dim=2, act_dim=1), ReplayBuffer(5, obs_dim=2, act_dim=1)
    batch.add(obs, action, reward, next_obs, done)
    for k in range(7):
        single.add_one(obs[k], action[k], float(reward[k]), next_obs[k], bool(done[k]))
    assert (single.size, single.cursor) == (batch.size, batch.cursor) == (5, 2)
    np.testing.assert_array_equal(single.rows, batch.rows)


def test_buffer_memory_is_float32() -> None:
    buffer = ReplayBuffer(1_000_000, obs_dim=5, act_dim=1)
    assert buffer.rows.nbytes == 1_000_000 * (2 * 5 + 1 + 2) * 4


def test_nonfinite_losses_are_counted() -> None:
    ddpg = bandit(DDPGConfig(buffer_capacity=2000))
    assert ddpg.update()["nonfinite_losses"] == 0.0
    ddpg.buffer.rows[:, 2] = np.nan  # rewards
    assert ddpg.update()["nonfinite_losses"] == 1.0


def reference_pair(network: str, twin: bool) -> tuple[DDPG, ReferenceDDPG]:
    """A float64 DDPG and a :class:`ReferenceDDPG` over copies of its initial networks
    (fresh Adam states in both), γ and τ far from their defaults."""
    config = DDPGConfig(
        gamma=0.9,
        tau=0.05,
        actor_lr=1e-2,
        critic_lr=2e-2,
        batch_size=32,
        buffer_capacity=10,
        prefill=1,
        twin_critics=twin,
        policy_delay=2 if twin else 1,
    )
    d, m = 3, 1
    generator = torch.Generator().manual_seed(7)
    if network == "mlp":
        actor = mlp_network(d, m, [16, 16], "relu", "tanh", generator)

        def make_critic() -> PhyNetwork:
            return mlp_network(d + m, 1, [16, 16], "relu", "identity", generator).double()

    else:  # odd actor, even critic with a known part (every PhyN edit)
        parity, critic_parity = np.array([-1, 1, -1]), np.array([-1, 1, -1, -1])
        terms = monomials(d + m, 2)
        even = monomial_parity(terms, critic_parity) == 1
        known = np.where(even, np.random.default_rng(1).normal(size=len(terms)), 0.0)[None]
        actor = phyn_network(d, m, [16], 2, "tanh", "tanh", parity, -1, generator=generator)

        def make_critic() -> PhyNetwork:
            net = phyn_network(d + m, 1, [16], 2, "relu", "identity", critic_parity, 1, known)
            return net.double()

    ddpg = DDPG(actor.double(), make_critic, d, m, config, np.random.default_rng(0))
    ddpg.buffer.add_one(np.zeros(d), np.zeros(m), 0.0, np.zeros(d), False)  # past prefill
    reference = ReferenceDDPG(
        copy.deepcopy(ddpg.actor), [copy.deepcopy(c) for c in ddpg.critics], config
    )
    return ddpg, reference


@pytest.mark.parametrize("network", ["mlp", "phyn"])
@pytest.mark.parametrize("twin", [False, True], ids=["ddpg", "td3"])
def test_the_fast_update_equals_the_autograd_reference(network: str, twin: bool) -> None:
    ddpg, reference = reference_pair(network, twin)
    noises = []
    draw = ddpg._smoothing_noise
    ddpg._smoothing_noise = lambda: noises.append(draw()) or noises[-1]
    rng = np.random.default_rng(2)
    d, m, batch = 3, 1, 32
    for _ in range(6):
        rows = np.concatenate(
            [
                rng.uniform(-1, 1, (batch, d + m)),  # s, a
                rng.normal(size=(batch, 1)),  # r
                rng.uniform(-1, 1, (batch, d)),  # s'
                (rng.random((batch, 1)) < 0.5).astype(float),  # not_done: half are ends
            ],
            axis=1,
        )
        ddpg.update(rows)
        parts = [torch.from_numpy(part.copy()) for part in ddpg.buffer.split(rows)]
        reference.update(*parts, noise=torch.from_numpy(noises[-1][:batch]))
    assert ddpg.actor_updates == (3 if twin else 6) and reference.critic_updates == 6
    assert np.abs(noises[0]).max() > 0.1  # the smoothing noise is on
    initial, _ = reference_pair(network, twin)
    for moved, start in (
        (ddpg.actor_flat, initial.actor_flat),
        (ddpg.critic_flat, initial.critic_flat),
    ):
        assert (moved - start).abs().max() > 1e-2  # the updates moved the networks
    pairs = [
        (ddpg.actor, reference.actor),
        (ddpg.critics, reference.critics),
        (ddpg.actor_target, reference.actor_target),
        (ddpg.critic_targets, reference.critic_targets),
    ]
    for fast, slow in pairs:
        for a, b in zip(fast.parameters(), slow.parameters(), strict=True):
            torch.testing.assert_close(a, b, rtol=1e-10, atol=1e-12)
