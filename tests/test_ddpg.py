"""The DDPG core (agents/ddpg.py): learning, TD3 options, soft targets, the buffer, Adam."""

from __future__ import annotations

import copy
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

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
    fused_adam_works,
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


# Regression pin: its expected value comes from the code under test; the oracle
# is tests/test_learner_oracle.py::test_td_target_by_hand.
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


@contextmanager
def fused_kernel(monkeypatch: pytest.MonkeyPatch, replacement: Any = None) -> Iterator[None]:
    """torch without ``torch._fused_adam_`` (or with ``replacement`` for it), for the
    :class:`FlatAdam` built inside."""
    with monkeypatch.context() as patch:
        if replacement is None:
            patch.delattr(torch, "_fused_adam_")
        else:
            patch.setattr(torch, "_fused_adam_", replacement)
        fused_adam_works.cache_clear()
        try:
            yield
        finally:
            fused_adam_works.cache_clear()


def flat_adam(param: torch.nn.Parameter, fused: bool, monkeypatch) -> FlatAdam:
    """A :class:`FlatAdam` on the fused kernel, or on its ``torch.optim.Adam`` fallback."""
    if fused:
        optimizer = FlatAdam(param, 1e-2)
    else:
        with fused_kernel(monkeypatch):
            optimizer = FlatAdam(param, 1e-2)
    assert (optimizer.optimizer is None) is fused
    return optimizer


@pytest.mark.parametrize("fused", [True, False], ids=["fused", "fallback"])
def test_flat_adam_equals_torch_adam(fused: bool, monkeypatch) -> None:
    torch.manual_seed(0)
    ours = torch.nn.Parameter(torch.randn(50))
    ours.grad = torch.zeros(50)
    theirs = torch.nn.Parameter(ours.detach().clone())
    optimizer, torch_adam = flat_adam(ours, fused, monkeypatch), torch.optim.Adam([theirs], lr=1e-2)
    for k in range(30):
        if k == 15:  # the state moves to a FlatAdam of the other kind (a checkpoint's path)
            state = {name: value.clone() for name, value in optimizer.state_dict().items()}
            assert state["step"] == 15
            optimizer = flat_adam(ours, not fused, monkeypatch)
            optimizer.load_state_dict(state)
        grad = torch.randn(50)
        ours.grad.copy_(grad)
        theirs.grad = grad.clone()
        optimizer.step()
        torch_adam.step()
    torch.testing.assert_close(ours.detach(), theirs.detach())
    assert optimizer.state_dict()["step"] == 30


def test_the_fused_kernel_is_used_only_where_it_works(monkeypatch) -> None:
    assert fused_adam_works()  # the torch of constraints.txt has it

    def changed_signature(*args: Any, **kwargs: Any) -> None:
        raise TypeError("_fused_adam_() got an unexpected keyword argument 'beta1'")

    def no_step(*args: Any, **kwargs: Any) -> None:
        pass

    for replacement in (None, changed_signature, no_step):
        with fused_kernel(monkeypatch, replacement):
            assert not fused_adam_works()
            assert isinstance(
                FlatAdam(torch.nn.Parameter(torch.ones(3)), 0.1).optimizer, torch.optim.Adam
            )
    assert fused_adam_works()


def test_training_on_the_torch_adam_fallback_is_the_same(monkeypatch) -> None:
    config = DDPGConfig(buffer_capacity=2000, twin_critics=True)
    fused = bandit(config, seed=4)
    with fused_kernel(monkeypatch):
        fallback = bandit(config, seed=4)
    initial = bandit(config, seed=4)
    assert fused.actor_optimizer.optimizer is None
    assert isinstance(fallback.critic_optimizer.optimizer, torch.optim.Adam)
    for _ in range(50):
        fused.update()
        fallback.update()
    for flat in ("actor_flat", "critic_flat", "actor_target_flat", "critic_target_flat"):
        a, b = getattr(fused, flat), getattr(fallback, flat)
        assert (a - getattr(initial, flat)).abs().max() > 1e-3  # training moved them
        torch.testing.assert_close(a, b, rtol=1e-6, atol=1e-7)
    for name in ("actor_optimizer", "critic_optimizer"):
        ours, theirs = getattr(fused, name).state_dict(), getattr(fallback, name).state_dict()
        assert ours["step"] == theirs["step"] == 50
        torch.testing.assert_close(ours["exp_avg"], theirs["exp_avg"], rtol=1e-4, atol=1e-7)
        torch.testing.assert_close(ours["exp_avg_sq"], theirs["exp_avg_sq"], rtol=1e-4, atol=1e-9)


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


def _recorded_products(run: Callable[[], object]) -> Counter:
    """The ``(rows, inner, columns)`` of every ``mm`` and ``addmm`` that ``run`` calls,
    as the profiler records their operands' shapes."""
    with torch.profiler.profile(record_shapes=True) as profile:
        run()
    products: Counter = Counter()
    for event in profile.events():
        if event.name in ("aten::mm", "aten::addmm"):
            # addmm(bias, a, b, beta, alpha); mm(a, b) or mm(a, b, out)
            first = 1 if event.name == "aten::addmm" else 0
            (rows, inner), (_, columns) = event.input_shapes[first : first + 2]
            products[(rows, inner, columns)] += 1
    return products


@pytest.mark.parametrize("network", ["mlp", "phyn"])
@pytest.mark.parametrize("twin", [False, True], ids=["ddpg", "td3"])
def test_the_update_products_are_the_products_the_update_runs(network: str, twin: bool) -> None:
    ddpg, _ = reference_pair(network, twin)
    rows = np.random.default_rng(3).uniform(-1, 1, (ddpg.config.batch_size, 2 * 3 + 1 + 2))
    critic_part, actor_part = ddpg.update_products()
    delay = ddpg.config.policy_delay
    recorded = _recorded_products(lambda: [ddpg.update(rows) for _ in range(delay)])
    assert recorded == Counter(critic_part * delay + actor_part)


def test_the_update_products_count_each_gradient_the_update_needs() -> None:
    # A 3-16-16-1 actor and a 4-16-16-1 critic on 32 rows: a forward is 320 (actor) and
    # 336 (critic) multiply-adds per row; a backward with weight gradients adds the
    # forward's again, and the input gradients of every layer but the first (256 + 16).
    ddpg, _ = reference_pair("mlp", twin=False)
    critic_part, actor_part = ddpg.update_products()
    critic_macs = 320 + 336 + 336 + (336 + 272)  # targets, critic forward and backward
    actor_macs = 320 + 336 + 336 + (320 + 272)  # actor, critic, critic's input grad, actor
    assert sum(m * k * n for m, k, n in critic_part) == 32 * critic_macs
    assert sum(m * k * n for m, k, n in actor_part) == 32 * actor_macs


def test_a_loaded_learner_keeps_its_target_smoothing_noise() -> None:
    # 30 updates into a table of 1,000, a loaded copy draws the same noise for update 31;
    # a state saved before the table was kept draws a fresh one, never zeros
    config = DDPGConfig(buffer_capacity=2000, target_noise=0.2, target_noise_clip=0.5)
    trained = bandit(config, seed=1)
    for _ in range(30):
        trained.update()
    state = trained.state_dict()
    loaded = bandit(config, seed=2)
    loaded.load_state_dict(state)
    expected = trained._smoothing_noise()
    assert np.abs(expected).max() > 0
    np.testing.assert_array_equal(loaded._smoothing_noise(), expected)
    older = bandit(config, seed=2)
    older.load_state_dict({k: v for k, v in state.items() if k != "smoothing_noise"})
    noise = older._smoothing_noise()
    assert np.abs(noise).max() > 0 and np.abs(noise).max() <= 0.5
