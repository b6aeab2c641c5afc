"""Seeds in lockstep, measured (``make perf``): ``N`` seeds of ``drl`` trained as one
batched network against the same seeds trained one after another.

A prototype, not an executor. :class:`SeedBatchDDPG` holds the ``N`` seeds' actors,
critics and targets with a leading seed dimension on every weight (layer ``t``'s
weights ``(N, out, in)``, biases ``(N, 1, out)``, blocks of one flat tensor per role, so
that Adam and the soft target update are one operation for every seed, as they are
elementwise), and runs :meth:`agents.ddpg.DDPG.update`'s steps with batched products
(``torch.baddbmm``, ``torch.bmm``) and the same hand-written gradients. Each seed keeps
its own DDPG core's replay buffer and generator: its batch indices and its
target-smoothing noise are drawn from them in the order its own update draws them.
The plant is one :class:`~benchmark.env.batched_env.PlantEnvBatch` of ``N`` slots, each
an environment of its own seeded as the seed's alone is.

:func:`measure_lockstep` gives the throughput ratio (target ≥ 1.5× for an opt-in
executor) and how far the batched updates drift from each seed's own over the first
updates (rounding of batched products), beside how far the seeds' own training drifts
from a one-rounding change of its critic.

Only ``drl``'s networks (MLPs, one critic, an actor step every update) are batched.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch

from agents.api import AgentContext
from agents.ddpg import DDPG, FlatAdam
from agents.ddpg_agent import DDPGAgentBase
from agents.phyn import ACTIVATION_BACKWARD, ACTIVATION_FORWARD, PhyNetwork
from agents.registry import make_agent
from benchmark.env.batched_env import PlantEnvBatch
from benchmark.env.plant_env import PlantEnv
from benchmark.perf.training import BETA
from benchmark.run.episode import TrainingStats, start_episode, train
from benchmark.safety.plant_design import design_for

SEEDS = 5
"""The seeds trained at once (the 5-seed studies)."""


class SeedBatchNetwork:
    """``N`` MLPs of the same widths as one: ``(N, B, in) -> (N, B, out)``.

    Args:
        nets: one network per seed (MLPs: no augmentation, masks or known part); their
            weights are copied in.
        with_grad: give the flat parameter a gradient, whose blocks the backward writes.

    Attributes:
        flat: every layer's weights ``(N, out, in)`` then biases ``(N, 1, out)``, in
            one flat tensor.
    """

    def __init__(self, nets: Sequence[PhyNetwork], with_grad: bool) -> None:
        self.shapes = [p.shape for p in nets[0].parameters()]  # weight, bias, layer by layer
        seeds = len(nets)
        flat = self.stack(
            [torch.cat([p.detach().reshape(-1) for p in n.parameters()]) for n in nets]
        )
        self.flat = torch.nn.Parameter(flat, with_grad)
        grad = torch.zeros_like(self.flat) if with_grad else None
        self.flat.grad = grad
        offset, views = 0, []
        for shape in self.shapes:
            block = (seeds, *shape) if len(shape) == 2 else (seeds, 1, *shape)
            n = seeds * math.prod(shape)
            views.append(
                (
                    self.flat.data[offset : offset + n].view(block),
                    None if grad is None else grad[offset : offset + n].view(block),
                )
            )
            offset += n
        self.layers = [
            (*views[2 * t], *views[2 * t + 1], layer.activation)
            for t, layer in enumerate(nets[0].layers)
        ]

    def stack(self, flats: Sequence[torch.Tensor]) -> torch.Tensor:
        """Per-seed flat vectors over the parameters (a network's, or its Adam moments)
        in this network's layout: each parameter's block ``(N, *shape)`` in turn."""
        blocks, offset = [], 0
        for shape in self.shapes:
            n = math.prod(shape)
            blocks.append(torch.stack([flat[offset : offset + n] for flat in flats]).reshape(-1))
            offset += n
        return torch.cat(blocks)

    def forward_cached(self, x: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """The output ``(N, B, out)`` and the inputs and outputs of every layer."""
        cache = [x]
        for weight, _, bias, _, activation in self.layers:
            z = torch.baddbmm(bias, cache[-1], weight.transpose(1, 2))
            cache.append(ACTIVATION_FORWARD[activation](z))
        return cache[-1], cache

    def backward(
        self, cache: list[torch.Tensor], grad_y: torch.Tensor, input_only: bool = False
    ) -> torch.Tensor | None:
        """Back-propagate ``∂L/∂y`` ``(N, B, out)`` as :meth:`PhyNetwork.backward
        <agents.phyn.PhyNetwork.backward>` does: write every gradient block and return
        None, or, ``input_only`` (the critic in the actor step), return ``∂L/∂x``
        ``(N, B, in)`` alone."""
        g = grad_y
        for t in range(len(self.layers) - 1, -1, -1):
            weight, weight_grad, _, bias_grad, activation = self.layers[t]
            g = ACTIVATION_BACKWARD[activation](cache[t + 1], g)
            if not input_only:
                torch.bmm(g.transpose(1, 2), cache[t], out=weight_grad)
                torch.sum(g, 1, keepdim=True, out=bias_grad)
            if input_only or t > 0:
                g = torch.bmm(g, weight)
        return g if input_only else None

    def per_seed(self) -> torch.Tensor:
        """Every seed's parameters, ``(N, P)`` (layer by layer, weights then bias)."""
        return torch.cat(
            [part.reshape(len(part), -1) for w, _, b, _, _ in self.layers for part in (w, b)], 1
        )


class SeedBatchDDPG:
    """The DDPG cores of ``N`` seeds (module docstring), trained as one.

    Args:
        cores: one :class:`~agents.ddpg.DDPG` per seed, of the same widths and config
            (one critic, ``policy_delay`` 1); their networks, optimiser moments and
            step counts are copied in, and their buffers and generators are used.
    """

    def __init__(self, cores: Sequence[DDPG]) -> None:
        config = cores[0].config
        if config.twin_critics or config.policy_delay != 1:
            raise ValueError("the lockstep prototype batches drl's DDPG: one critic, delay 1")
        self.cores, self.config = list(cores), config
        self.actor = SeedBatchNetwork([c.actor for c in cores], with_grad=True)
        self.critic = SeedBatchNetwork([c.critics[0].net for c in cores], with_grad=True)
        self.actor_target = SeedBatchNetwork([c.actor_target for c in cores], with_grad=False)
        self.critic_target = SeedBatchNetwork(
            [c.critic_targets[0].net for c in cores], with_grad=False
        )
        self.actor_optimizer = self._adam(self.actor, [c.actor_optimizer for c in cores])
        self.critic_optimizer = self._adam(self.critic, [c.critic_optimizer for c in cores])
        batch, width = config.batch_size, cores[0].buffer.rows.shape[1]
        self._rows = np.zeros((len(cores), batch, width), dtype=np.float32)
        self._noise = np.zeros((len(cores), batch, cores[0].act_dim), dtype=np.float32)
        self._actor_loss_grad = torch.full((len(cores), batch, 1), -1.0 / batch)
        self._obs_dim = cores[0].buffer.obs_dim

    @staticmethod
    def _adam(network: SeedBatchNetwork, optimizers: Sequence[FlatAdam]) -> FlatAdam:
        """Adam on ``network``'s flat parameter, from the seeds' moments and step count
        (the same in every seed: they update in lockstep)."""
        adam = FlatAdam(network.flat, optimizers[0].lr)
        adam.load_state_dict(
            {
                **{
                    k: network.stack([o.state[k] for o in optimizers])
                    for k in ("exp_avg", "exp_avg_sq")
                },
                "step": optimizers[0].state["step"],
            }
        )
        return adam

    @torch.inference_mode()
    def actions(self, features: np.ndarray) -> np.ndarray:
        """Each seed's deterministic DRL action ``(N, m)`` (float64) for its features
        ``(N, d)``."""
        x = torch.from_numpy(np.asarray(features, dtype=np.float32)[:, None, :])
        return self.actor.forward_cached(x)[0][:, 0].numpy().astype(np.float64)

    @torch.inference_mode()
    def update(self) -> list[float]:
        """One update of every seed (no-op before ``prefill``); each seed's critic loss."""
        config, batch = self.config, self.config.batch_size
        if self.cores[0].buffer.size < config.prefill:
            return []
        # Each seed's draws from its own buffer, generator and noise table, in the order
        # its own update makes them.
        for i, core in enumerate(self.cores):
            self._rows[i] = core.buffer.sample(core.rng, batch)
            self._noise[i] = core._smoothing_noise()
            core.critic_updates += 1
        obs, action, reward, next_obs, not_done = (
            torch.from_numpy(np.ascontiguousarray(part))
            for part in self.cores[0].buffer.split(self._rows.reshape(-1, self._rows.shape[2]))
        )
        shape = (len(self.cores), batch, -1)
        obs, action, reward, next_obs, not_done = (
            part.view(shape) for part in (obs, action, reward, next_obs, not_done)
        )
        next_action = self.actor_target.forward_cached(next_obs)[0]
        next_action = (next_action + torch.from_numpy(self._noise)).clamp_(-1.0, 1.0)
        next_q = self.critic_target.forward_cached(torch.cat([next_obs, next_action], 2))[0]
        target_q = torch.addcmul(reward, not_done, next_q, value=config.gamma)

        q, cache = self.critic.forward_cached(torch.cat([obs, action], 2))
        error = q - target_q
        self.critic.backward(cache, error * (2.0 / batch))
        losses = (error.square().sum((1, 2)) / batch).tolist()
        self.critic_optimizer.step()

        policy_action, actor_cache = self.actor.forward_cached(obs)
        _, cache = self.critic.forward_cached(torch.cat([obs, policy_action], 2))
        grad_input = self.critic.backward(cache, self._actor_loss_grad, input_only=True)
        self.actor.backward(actor_cache, grad_input[:, :, self._obs_dim :].contiguous())
        self.actor_optimizer.step()
        self.actor_target.flat.lerp_(self.actor.flat, config.tau)
        self.critic_target.flat.lerp_(self.critic.flat, config.tau)
        return losses


def _agents(seeds: Sequence[int], options: dict[str, Any]) -> list[tuple[PlantEnv, Any]]:
    """One cart-pole env (reset with its seed) and ``drl`` agent per seed, as
    :func:`benchmark.perf.training.training_throughput` builds them."""
    out = []
    for seed in seeds:
        env = PlantEnv("cartpole", BETA, terminate_on_violation=True)
        env.reset(seed=seed)
        design = design_for(env.definition, env.plant)
        context = AgentContext.for_env(
            env, design, np.random.default_rng(seed), dict(options), torch_threads=1
        )
        out.append((env, make_agent("drl", context)))
    return out


class LockstepTraining:
    """``N`` seeds of ``drl`` trained in lockstep on one :class:`PlantEnvBatch`: per
    step, one batched actor forward, one batched plant step, each seed's transition
    into its own buffer, one :meth:`SeedBatchDDPG.update`; an ended slot starts its
    next episode from its own generator."""

    def __init__(self, seeds: Sequence[int], options: dict[str, Any]) -> None:
        runs = _agents(seeds, options)
        for env, _ in runs:
            env.close()  # only their contexts were needed
        self.agents: list[DDPGAgentBase] = [agent for _, agent in runs]
        self.env = PlantEnvBatch("cartpole", BETA, len(seeds), terminate_on_violation=True)
        self.observations = np.stack(
            [self.env.reset(i, seed=seed)[0] for i, seed in enumerate(seeds)]
        )
        self.batch = SeedBatchDDPG([agent.ddpg for agent in self.agents])

    def train(self, steps: int) -> None:
        """``steps`` steps of every seed."""
        agent = self.agents[0]  # the seeds share their feature, action and reward maps
        obs = self.observations
        for _ in range(steps):
            features = agent.features(obs)
            drl_action = self.batch.actions(features)
            out = self.env.step(None, agent.plant_action(obs, drl_action))
            next_obs = out.observations
            rewards = agent.training_reward(obs, next_obs)
            next_features = agent.features(next_obs)
            for i, seed_agent in enumerate(self.agents):
                seed_agent.ddpg.buffer.add_one(
                    features[i], drl_action[i], rewards[i], next_features[i], out.terminated[i]
                )
            self.batch.update()
            for i in np.flatnonzero(out.terminated | out.truncated):
                next_obs[i] = self._start(int(i))
            obs = next_obs
        self.observations = obs

    def _start(self, slot: int) -> np.ndarray:
        """Slot ``slot``'s next episode (a failed reset is followed by another)."""
        while True:
            observation, info = self.env.reset(slot)
            if info["failure"] is None:
                return observation


def _sequential(seeds: Sequence[int], options: dict[str, Any]) -> Callable[[int], None]:
    """``train(n)``: ``n`` steps of each seed's own training loop, one seed after another."""
    runs = [
        (env, agent, {"obs": env.reset(seed=seed)[0]})
        for seed, (env, agent) in zip(seeds, _agents(seeds, options), strict=True)
    ]
    stats = TrainingStats()

    def run(n: int) -> None:
        for env, agent, state in runs:
            state["obs"] = train(env, agent, state["obs"], n, stats)

    return run


def lockstep_throughput(
    steps: int = 500, repeats: int = 3, warmup: int = 300, seeds: int = SEEDS
) -> dict[str, float]:
    """Env steps/s (summed over the seeds) of ``seeds`` drl seeds in lockstep and one
    after another, best of ``repeats`` interleaved rounds of ``steps`` steps per seed,
    after ``warmup`` steps each (past the prefill), on the wall and CPU clocks."""
    torch.set_num_threads(1)
    seed_list = list(range(seeds))
    lockstep = LockstepTraining(seed_list, {})
    sequential = _sequential(seed_list, {})
    lockstep.train(warmup)
    sequential(warmup)
    best = {"lockstep": (math.inf, math.inf), "sequential": (math.inf, math.inf)}
    for _ in range(repeats):
        for name, run in (("lockstep", lockstep.train), ("sequential", sequential)):
            w0, c0 = time.perf_counter(), time.process_time()
            run(steps)
            wall, cpu = time.perf_counter() - w0, time.process_time() - c0
            best[name] = (min(best[name][0], wall), min(best[name][1], cpu))
    total = steps * seeds
    out = {
        f"{name}_{clock}steps_per_s": total / best[name][k]
        for name in best
        for k, clock in ((0, ""), (1, "cpu_"))
    }
    out["ratio_lockstep_to_sequential"] = best["sequential"][0] / best["lockstep"][0]
    out["cpu_ratio_lockstep_to_sequential"] = best["sequential"][1] / best["lockstep"][1]
    return out


NUDGE = 1e-7
"""The relative change of every critic weight of the reference copy in
:func:`lockstep_drift`: about one float32 rounding."""


def _parameters(cores: Sequence[DDPG]) -> dict[str, torch.Tensor]:
    """The seeds' actor and critic parameters, ``(N, P)`` each."""
    return {
        "actor": SeedBatchNetwork([c.actor for c in cores], with_grad=False).per_seed(),
        "critic": SeedBatchNetwork([c.critics[0].net for c in cores], with_grad=False).per_seed(),
    }


def _drift(mine: dict[str, torch.Tensor], theirs: dict[str, torch.Tensor]) -> dict[str, float]:
    """Per network, the largest parameter difference over each seed's largest parameter."""
    return {
        name: float(((mine[name] - b).abs().amax(1) / b.abs().amax(1)).max())
        for name, b in theirs.items()
    }


def lockstep_drift(updates: int = 1000, seeds: int = SEEDS, warmup: int = 300) -> dict[str, Any]:
    """How far ``updates`` batched updates drift from each seed's own, beside how far
    the seeds' own training drifts from one rounding: three copies of every seed (built
    and trained alike, so equal bit for bit) train ``warmup`` steps; then one copy's
    cores update in the batch, one alone, and one alone after every critic weight is
    scaled by ``1 + NUDGE``, ``updates`` times on the same draws. The drift is the
    largest parameter difference from the copy alone over each seed's largest
    parameter, per network (``batched``, and ``nudged``: the training's own
    sensitivity to a rounding)."""
    copies = []
    for _ in range(3):
        runs = _agents(range(seeds), {"buffer_capacity": 10_000})
        for seed, (env, agent) in enumerate(runs):
            train(env, agent, start_episode(env, TrainingStats(), seed), warmup, TrainingStats())
            env.close()
        copies.append([agent.ddpg for _, agent in runs])
    batched, alone, nudged = copies
    for core in nudged:
        core.critic_flat.data.mul_(1 + NUDGE)
    batch = SeedBatchDDPG(batched)
    for _ in range(updates):
        batch.update()
        for core in alone + nudged:
            core.update()
    own = _parameters(alone)
    return {
        "updates": updates,
        "seeds": seeds,
        "batched": _drift(
            {"actor": batch.actor.per_seed(), "critic": batch.critic.per_seed()}, own
        ),
        "nudged": _drift(_parameters(nudged), own),
    }


def measure_lockstep() -> dict[str, Any]:
    """:func:`lockstep_throughput` and :func:`lockstep_drift`."""
    return {"throughput": lockstep_throughput(), "drift": lockstep_drift()}
