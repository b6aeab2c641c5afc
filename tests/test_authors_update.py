"""One DDPG update of ours against the authors' own code (HP-CAO/phy_rl at c10355e).

``tests/data/authors_update.npz`` holds numbers only, computed once with their
TensorFlow code by ``scripts/authors_diff.py testdata``: their initial networks
(128-128-128 in their runs, 16-16-16 here to keep the file small; Keras glorot_uniform
weights, zero biases), one replay batch ``(obs, action, reward, next_obs, done)`` of
128 rows, one draw of target-smoothing noise N(0, 0.3) (unclipped), and their networks
after one ``DDPGAgent.optimize`` (critic step, actor step, soft target update), with
float32 network inputs (theirs are float16) and their Keras Adam (ε = 1e-7).

Keras's Adam adds ε to √v before the bias correction, and their critic's gradient is
that of the squared errors' sum over the batch (a non-scalar loss), 128 times ours:
at the first step their ε counts on our side as ε / √(1 − β₂) for the actor and that
over 128 for the critic (``eps`` in the file). With those, one update of
:class:`agents.ddpg.DDPG` gives their networks to float32 tolerance.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from agents.ddpg import DDPG, DDPGConfig
from agents.phyn import mlp_network

DATA = Path(__file__).parent / "data" / "authors_update.npz"
LAYERS = 4
BATCH = 128


@pytest.fixture(scope="module")
def data() -> dict[str, np.ndarray]:
    with np.load(DATA) as f:
        return {k: f[k] for k in f.files}


def keras_network(data: dict, prefix: str, n_out: int, output_activation: str):
    """Our MLP holding the Keras weights ``{prefix}_w{k}`` (in, out), ``{prefix}_b{k}``."""
    hidden = [data[f"{prefix}_b{k}"].shape[0] for k in range(LAYERS - 1)]
    n_in = data[f"{prefix}_w0"].shape[0]
    net = mlp_network(n_in, n_out, hidden, "relu", output_activation)
    state = {}
    for k in range(LAYERS):
        state[f"layers.{k}.weight"] = torch.from_numpy(data[f"{prefix}_w{k}"].T.copy())
        state[f"layers.{k}.bias"] = torch.from_numpy(data[f"{prefix}_b{k}"].copy())
    net.load_state_dict(state)
    return net


def our_ddpg(data: dict, eps: tuple[float, float] | None) -> DDPG:
    """Our DDPG with their initial weights, their smoothing noise and a full buffer;
    ``eps`` (actor, critic) replaces our Adam ε."""
    ddpg = DDPG(
        keras_network(data, "init_actor", 1, "tanh"),
        lambda: keras_network(data, "init_critic", 1, "identity"),
        5,
        1,
        DDPGConfig(batch_size=BATCH, buffer_capacity=BATCH, prefill=1),
        np.random.default_rng(0),
    )
    if eps is not None:
        for optimizer, value in zip(
            (ddpg.actor_optimizer, ddpg.critic_optimizer), eps, strict=True
        ):
            optimizer.eps = float(value)
            if optimizer.optimizer is not None:
                optimizer.optimizer.param_groups[0]["eps"] = float(value)
    noise = np.clip(data["noise"], -0.5, 0.5).astype(np.float32)
    ddpg._smoothing_noise = lambda: noise
    ddpg.buffer.size = BATCH  # the rows are given: no prefill to wait for
    return ddpg


def batch_rows(data: dict) -> np.ndarray:
    """Their batch as our replay rows ``[obs, action, reward, next_obs, not_done]``."""
    parts = [data["obs"], data["action"], data["reward"], data["next_obs"], 1.0 - data["done"]]
    return np.concatenate(parts, axis=1).astype(np.float32)


def one_update(data: dict, eps: tuple[float, float] | None) -> DDPG:
    """:func:`our_ddpg` after one update on their batch."""
    ddpg = our_ddpg(data, eps)
    ddpg.update(batch_rows(data))
    return ddpg


def weights(net) -> list[np.ndarray]:
    state = net.state_dict()
    return [
        state[f"layers.{k}.{kind}"].numpy().T for k in range(LAYERS) for kind in ("weight", "bias")
    ]


def theirs(data: dict, prefix: str) -> list[np.ndarray]:
    return [data[f"{prefix}_{kind}{k}"] for k in range(LAYERS) for kind in ("w", "b")]


def max_difference(ours: list[np.ndarray], expected: list[np.ndarray]) -> float:
    return max(float(np.max(np.abs(a - b))) for a, b in zip(ours, expected, strict=True))


def test_the_eps_mapping_is_keras_first_step(data):
    # Keras's ε, taken to our side (ε / √(1 − β₂) for the actor, and over the batch
    # size for the critic, whose gradient is the sum's), computed here independently.
    assert data["eps"][0] == pytest.approx(1e-7 / np.sqrt(1e-3), rel=1e-12)
    assert data["eps"][1] == pytest.approx(1e-7 / np.sqrt(1e-3) / BATCH, rel=1e-12)


@pytest.mark.parametrize(
    ("ours_of", "prefix"),
    [
        (lambda d: d.critics[0].net, "critic"),
        (lambda d: d.actor, "actor"),
        (lambda d: d.critic_targets[0].net, "critic_target"),
        (lambda d: d.actor_target, "actor_target"),
    ],
)
def test_one_update_equals_theirs_to_float32(data, ours_of, prefix):
    ddpg = one_update(data, tuple(data["eps"]))
    expected = theirs(data, prefix)
    initial = theirs(data, "init_" + prefix.removesuffix("_target"))
    moved = max_difference(expected, initial)
    assert moved > 1e-6  # the update moved their weights (by lr = 3e-4, or τ of it)
    assert max_difference(weights(ours_of(ddpg)), expected) <= 1e-7


def test_critic_loss_equals_theirs_and_a_hand_computation(data):
    # Their loss: the mean over the batch of (Q(s, a) - y)^2 with the initial networks,
    # y = r + 0.4 (1 - done) Q(s', clip(mu(s') + clip(noise, +-0.5), +-1)).
    actor = keras_network(data, "init_actor", 1, "tanh")
    critic = keras_network(data, "init_critic", 1, "identity")
    with torch.no_grad():
        obs, action = torch.from_numpy(data["obs"]), torch.from_numpy(data["action"])
        next_obs = torch.from_numpy(data["next_obs"])
        noise = torch.from_numpy(data["noise"]).clamp(-0.5, 0.5)
        next_action = (actor(next_obs) + noise).clamp(-1.0, 1.0)
        not_done = 1.0 - torch.from_numpy(data["done"])
        y = torch.from_numpy(data["reward"]) + 0.4 * not_done * critic(
            torch.cat([next_obs, next_action], 1)
        )
        loss = float((critic(torch.cat([obs, action], 1)) - y).square().mean())
    assert loss == pytest.approx(float(data["critic_loss"]), rel=1e-5)
    losses = our_ddpg(data, None).update(batch_rows(data))
    assert losses["critic_loss"] == pytest.approx(loss, rel=1e-5)


def test_our_default_eps_moves_small_gradient_weights_more(data):
    # With our ε = 1e-8, weights whose gradient is small take a nearly full step of the
    # learning rate where theirs take a fraction of it: the one difference left.
    ddpg = one_update(data, None)
    ours_step = max_difference(weights(ddpg.actor), theirs(data, "init_actor"))
    difference = max_difference(weights(ddpg.actor), theirs(data, "actor"))
    assert ours_step == pytest.approx(3e-4, rel=1e-3)
    assert difference > 1e-6
