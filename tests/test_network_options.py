"""The learning agents' options ``initialisation`` and ``input_scaling``
(agents/ddpg_agent.py, agents/initialisation.py): Keras's Glorot law by its formula, the raw
features by hand, and the certificate's action map seeing what the agent sees."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from agents.action_maps import policy_of
from agents.api import AgentContext
from agents.initialisation import glorot_uniform_
from agents.phyn import mlp_network, phyn_network
from agents.registry import make_agent
from benchmark.env.plant_env import PlantEnv
from benchmark.safety.plant_design import design_for

GLOROT = {"initialisation": "glorot_uniform", "input_scaling": False, "buffer_capacity": 5000}


@pytest.fixture(scope="module")
def cartpole():
    env = PlantEnv("cartpole", {})
    yield env, design_for(env.definition, env.plant)
    env.close()


def agent(cartpole, name: str, options: dict):
    env, design = cartpole
    return make_agent(name, AgentContext.for_env(env, design, np.random.default_rng(0), options))


def test_glorot_uniform_draws_within_keras_limits_with_zero_biases() -> None:
    net = mlp_network(5, 1, [128, 128, 128], "relu", "tanh")
    glorot_uniform_(net, torch.Generator().manual_seed(3))
    # Keras: limit = sqrt(6 / (fan_in + fan_out)), by hand for 5-128, 128-128, 128-1
    limits = [math.sqrt(6 / 133), math.sqrt(6 / 256), math.sqrt(6 / 256), math.sqrt(6 / 129)]
    assert [round(v, 6) for v in limits] == [0.212398, 0.153093, 0.153093, 0.215666]
    for layer, limit in zip(net.layers, limits, strict=True):
        w = layer.weight.detach().numpy()
        assert np.abs(w).max() <= limit
        assert not layer.bias.detach().numpy().any()
        if w.size >= 16384:  # U(-l, l) has std l/√3: within 2 % on 16k draws
            assert w.std() == pytest.approx(limit / math.sqrt(3), rel=0.02)
            assert np.abs(w).max() > 0.99 * limit


def test_glorot_uniform_keeps_cut_links_cut_and_counts_the_kept_ones() -> None:
    mask = np.ones((8, 40), dtype=bool)
    mask[:4, 10:] = False  # half the rows keep 10 of 40 links
    net = phyn_network(40, 1, [8], 1, "relu", "identity", link_mask=mask)
    glorot_uniform_(net, torch.Generator().manual_seed(0))
    w = np.abs(net.layers[0].weight.detach().numpy())
    assert not w[:4, 10:].any()
    cut, full = math.sqrt(6 / (10 + 8)), math.sqrt(6 / (40 + 8))  # 0.577, 0.354
    assert w[:4].max() <= cut and w[4:].max() <= full
    # 40 kept draws of U(-0.577, 0.577): all below 0.354 has probability 0.613^40 < 1e-8
    assert w[:4].max() > full


def test_raw_inputs_are_the_states_with_sin_and_cos_of_the_angle(cartpole) -> None:
    s = np.array([0.3, -1.2, 0.5, 2.0])
    raw = agent(cartpole, "drl", GLOROT).knowledge.features(s)
    np.testing.assert_allclose(raw, [0.3, -1.2, math.sin(0.5), math.cos(0.5), 2.0], rtol=1e-7)
    scaled = agent(cartpole, "drl", {"buffer_capacity": 5000}).knowledge.features(s)
    np.testing.assert_allclose(scaled, [0.3 / 5, -1.2 / 20, math.sin(0.5), math.cos(0.5), 2 / 40])


@pytest.mark.parametrize("name", ["drl", "phydrl"])
def test_the_options_reach_every_network_and_the_certificates_action_map(cartpole, name):
    built = agent(cartpole, name, GLOROT)
    ddpg = built.ddpg
    networks = [ddpg.actor, ddpg.actor_target, *(c.net for c in ddpg.critics + ddpg.critic_targets)]
    assert all(not layer.bias.detach().any() for net in networks for layer in net.layers
               if layer.bias is not None)  # fmt: skip
    states = np.random.default_rng(1).uniform(-0.5, 0.5, (64, 4))
    policy = policy_of(built, f"{name}__seed0")
    # the action map of `benchmark certify` on the raw features, against the agent itself
    np.testing.assert_allclose(
        policy.actions(states), built.act_batch(states, explore=False), atol=1e-5
    )
