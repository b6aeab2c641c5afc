"""DDPG, with TD3's twin critics and policy delay as options: the one learning core.

Every learning agent (``phydrl``, ``drl``, ``mbdrl``) trains its actor and critic with
:class:`DDPG`. It works on network inputs (features, float32) and DRL actions in
[-1, 1]; the agent maps observations to features and DRL actions to plant actions.

Defaults are the authors' settings (METHOD §4): Adam 3e-4 for actor and critic, batch
128, γ = 0.4, soft target updates τ = 0.005, target-policy smoothing noise N(0, 0.3)
clipped to ±0.5, one update per environment step after 128 prefill transitions, and
no exploration noise.

One update, top to bottom (:meth:`DDPG.update`)::

    sample a batch (s, a, r, s', not_done) from the replay buffer
    a' = clip(μ_target(s') + clip(N(0, σ), ±c), ±1)          (DDPG.targets)
    y  = r + γ · not_done · min_i Q_target_i(s', a')
    critic step on Σ_i mean (Q_i(s, a) − y)²
    every policy_delay critic steps:
        actor step on −mean Q_1(s, μ(s))   (gradients reach the actor only)
        targets ← targets + τ (online − targets)

:class:`ReferenceDDPG` is the same update in about 30 lines of autograd and
``torch.optim.Adam`` (CleanRL style): the one to read first, and the one the tests hold
the fast update to.

Speed: the gradients are back-propagated by hand through the networks
(:meth:`agents.phyn.PhyNetwork.backward`), not by autograd, whose bookkeeping costs
more than the arithmetic on networks this small, and the layers run over tensors read
once (:class:`agents.phyn.LayerKernel`); each network's parameters are views into one
flat tensor, so the Adam step (:class:`FlatAdam`) and the soft target update are a few
operations per network; batch indices come from the numpy generator and index one
preallocated float32 array; ``act`` runs the actor's numpy forward on one observation,
since a torch operation costs several microseconds of overhead (larger batches stay in
torch: numpy's BLAS would start threads); the target-smoothing noise is drawn for many
updates at once.
"""

from __future__ import annotations

import copy
import functools
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import torch
from torch import nn

from agents.api import Exploration
from agents.phyn import PhyNetwork, Product

NOISE_TABLE_UPDATES = 1000
"""Updates whose target-smoothing noise is drawn at once (one draw instead of three
operations per update)."""


MAX_BUFFER_CAPACITY = 10_000_000
"""The most transitions a replay buffer holds (a declared limit of the options
``buffer_capacity`` and ``model_buffer_capacity``): its memory is committed at
construction, ``capacity × (2d + m + 2) × 4`` bytes (0.9 GB for 10 features, 1 action)."""

MAX_BATCH_SIZE = 65_536
"""The most transitions per update (a declared limit of ``batch_size``): the noise of
:data:`NOISE_TABLE_UPDATES` updates is held at once, ``1000 × batch × m × 4`` bytes
(0.26 GB per action)."""


def _setting(default: Any, help: str, low: float | None = None, high: float | None = None) -> Any:
    """A :class:`DDPGConfig` field whose metadata is its agent option's help and bounds
    (:func:`agents.ddpg_agent.ddpg_options` makes the options from them)."""
    return field(default=default, metadata={"help": help, "low": low, "high": high})


@dataclass(frozen=True)
class DDPGConfig:
    """Hyperparameters of :class:`DDPG` (defaults: the authors', METHOD §4).

    Each field's metadata holds the help text and the bounds of the agent option of the
    same name; the type of the option is the field's.
    """

    gamma: float = _setting(0.4, "discount factor", low=0, high=1)
    tau: float = _setting(0.005, "soft target update rate", low=0, high=1)
    actor_lr: float = _setting(3e-4, "actor Adam learning rate", low=0)
    critic_lr: float = _setting(3e-4, "critic Adam learning rate", low=0)
    batch_size: int = _setting(128, "transitions per update", low=1, high=MAX_BATCH_SIZE)
    buffer_capacity: int = _setting(
        1_000_000, "replay buffer size (transitions)", low=1, high=MAX_BUFFER_CAPACITY
    )
    prefill: int = _setting(128, "transitions before the first update", low=1)
    target_noise: float = _setting(0.3, "target smoothing noise std", low=0)
    target_noise_clip: float = _setting(0.5, "target smoothing noise clip", low=0)
    exploration_noise: float = _setting(0.0, "std of Gaussian noise on the DRL action", low=0)
    twin_critics: bool = _setting(False, "TD3 twin critics")
    policy_delay: int = _setting(1, "critic updates per actor update", low=1)

    def exploration(self) -> Exploration:
        """How :meth:`DDPG.explored` explores: Gaussian noise of std
        ``exploration_noise`` on the DRL action."""
        return Exploration(action_noise_std=float(self.exploration_noise))


class ReplayBuffer:
    """A ring buffer of transitions in one preallocated float32 array.

    Row layout: ``[obs (d), action (m), reward, next_obs (d), not_done]``. The memory is
    committed at construction (``capacity × (2d + m + 2) × 4`` bytes).
    """

    def __init__(self, capacity: int, obs_dim: int, act_dim: int) -> None:
        self.capacity, self.obs_dim, self.act_dim = capacity, obs_dim, act_dim
        # np.full writes every page: the memory is resident now, not when the buffer fills.
        self.rows = np.full((capacity, 2 * obs_dim + act_dim + 2), 0.0, dtype=np.float32)
        self.size = 0
        self.cursor = 0
        d, m = obs_dim, act_dim
        self._slices = (
            slice(0, d),
            slice(d, d + m),
            slice(d + m, d + m + 1),
            slice(d + m + 1, 2 * d + m + 1),
            slice(2 * d + m + 1, 2 * d + m + 2),
        )

    def add(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        next_obs: np.ndarray,
        terminated: np.ndarray,
    ) -> None:
        """Append ``k`` transitions: obs ``(k, d)``, action ``(k, m)``, reward, terminated
        ``(k,)``, next_obs ``(k, d)``; the oldest rows are overwritten when full."""
        k = len(obs)
        if self.cursor + k > self.capacity:
            head = self.capacity - self.cursor
            self.add(obs[:head], action[:head], reward[:head], next_obs[:head], terminated[:head])
            self.add(obs[head:], action[head:], reward[head:], next_obs[head:], terminated[head:])
            return
        rows = self.rows[self.cursor : self.cursor + k]
        o, a, r, o2, nd = self._slices
        rows[:, o] = obs
        rows[:, a] = action
        rows[:, r] = np.reshape(reward, (k, 1))
        rows[:, o2] = next_obs
        rows[:, nd] = 1.0 - np.reshape(terminated, (k, 1))
        self.cursor = (self.cursor + k) % self.capacity
        self.size = min(self.size + k, self.capacity)

    def add_one(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: float,
        next_obs: np.ndarray,
        terminated: bool,
    ) -> None:
        """Append one transition: obs, next_obs ``(d,)``, action ``(m,)``."""
        row = self.rows[self.cursor]
        o, a, r, o2, nd = self._slices
        row[o] = obs
        row[a] = action
        row[r] = reward
        row[o2] = next_obs
        row[nd] = 0.0 if terminated else 1.0
        self.cursor = (self.cursor + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, rng: np.random.Generator, batch_size: int) -> np.ndarray:
        """``batch_size`` rows drawn uniformly with replacement, shape ``(B, width)``."""
        return self.rows[rng.integers(0, self.size, batch_size)]

    def split(self, rows: np.ndarray) -> tuple[np.ndarray, ...]:
        """Views ``(obs, action, reward, next_obs, not_done)`` of sampled rows (numpy
        arrays or torch tensors alike)."""
        return tuple(rows[:, s] for s in self._slices)


def _fused_adam_step(
    param: torch.Tensor,
    grad: torch.Tensor,
    state: dict[str, torch.Tensor],
    lr: float,
    betas: tuple[float, float],
    eps: float,
) -> None:
    """One Adam step by ``torch._fused_adam_``, the kernel of
    ``torch.optim.Adam(fused=True)`` (a private function), on ``state``'s moments; the
    step count is incremented by the caller."""
    torch._fused_adam_(
        [param],
        [grad],
        [state["exp_avg"]],
        [state["exp_avg_sq"]],
        [],
        [state["step"]],
        lr=lr,
        beta1=betas[0],
        beta2=betas[1],
        weight_decay=0.0,
        eps=eps,
        amsgrad=False,
        maximize=False,
    )


@functools.cache
def fused_adam_works() -> bool:
    """Whether this torch has ``torch._fused_adam_`` with the arguments that
    :class:`FlatAdam` passes, doing an Adam step with them: a probe from zero moments,
    whose first step moves each parameter by the learning rate against its gradient."""
    if not hasattr(torch, "_fused_adam_"):
        return False
    param = torch.ones(2)
    state = {"exp_avg": torch.zeros(2), "exp_avg_sq": torch.zeros(2), "step": torch.ones(())}
    try:
        _fused_adam_step(param, torch.tensor([0.5, -2.0]), state, 0.1, (0.9, 0.999), 1e-8)
    except Exception:  # another signature, or no kernel for this device: not usable
        return False
    return bool(torch.allclose(param, torch.tensor([0.9, 1.1])))


class FlatAdam:
    """Adam (Kingma & Ba, 2015) on one flat parameter tensor (no weight decay, no amsgrad).

    Where :func:`fused_adam_works`, a step calls the fused kernel that
    ``torch.optim.Adam(fused=True)`` runs, without the optimiser's per-call Python work,
    which on these small networks costs as much as the update itself: phydrl trains on
    the cart-pole about 20% slower with ``torch.optim.Adam(fused=True)`` and a third
    slower with ``foreach=True`` (2 CPU cores, torch 2.13). Elsewhere (the kernel is
    private: another torch may lack it or change it), a step is ``torch.optim.Adam``'s,
    on the same state, so a :meth:`state_dict` of either loads into the other.

    Attributes:
        state: ``exp_avg``, ``exp_avg_sq`` (shaped as the parameter) and ``step``.
        optimizer: the ``torch.optim.Adam`` of the fallback, or None on the kernel.
    """

    def __init__(
        self,
        param: nn.Parameter,
        lr: float,
        betas: tuple[float, float] = (0.9, 0.999),
        eps: float = 1e-8,
    ) -> None:
        self.param, self.lr, self.betas, self.eps = param, lr, betas, eps
        self.state = {
            "exp_avg": torch.zeros_like(param.data),
            "exp_avg_sq": torch.zeros_like(param.data),
            "step": torch.zeros((), dtype=torch.float32),
        }
        self.optimizer: torch.optim.Adam | None = None
        if not fused_adam_works():
            self.optimizer = torch.optim.Adam([param], lr=lr, betas=betas, eps=eps)
            self.optimizer.state[param] = self.state  # the state it reads and updates

    def step(self) -> None:
        """One Adam step with the gradient in ``param.grad``."""
        if self.optimizer is not None:
            self.optimizer.step()
            return
        self.state["step"] += 1
        _fused_adam_step(
            self.param.data, self.param.grad, self.state, self.lr, self.betas, self.eps
        )

    def state_dict(self) -> dict[str, Any]:
        """The moments ``exp_avg``, ``exp_avg_sq`` and the ``step`` count (tensors)."""
        return dict(self.state)

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Copy a :meth:`state_dict` (of either kind) into this optimiser's state."""
        for name, value in self.state.items():
            value.copy_(state[name])


def flatten_parameters(module: nn.Module, with_grad: bool) -> nn.Parameter:
    """Make every parameter of ``module`` a view into one flat tensor (and, if
    ``with_grad``, every gradient a view into the flat tensor's ``.grad``); returns it."""
    params = list(module.parameters())
    flat = nn.Parameter(torch.cat([p.detach().reshape(-1) for p in params]), with_grad)
    if with_grad:
        flat.grad = torch.zeros_like(flat)
    offset = 0
    for p in params:
        n = p.numel()
        p.data = flat.data[offset : offset + n].view_as(p)
        if with_grad:
            p.grad = flat.grad[offset : offset + n].view_as(p)
        offset += n
    return flat


class Critic(nn.Module):
    """``Q(x, a) = net([x, a])``, ``(B, d), (B, m) -> (B, 1)``."""

    def __init__(self, net: PhyNetwork) -> None:
        super().__init__()
        self.net = net

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([obs, action], dim=1))


class DDPG:
    """Actor, critic(s), their targets, the replay buffer and the update.

    Args:
        actor: ``(B, d) -> (B, m)`` in [-1, 1] (a PhyN or MLP: :meth:`act` uses its
            numpy forward).
        make_critic: builds a fresh critic network ``(B, d + m) -> (B, 1)`` of ``[x, a]``.
        obs_dim, act_dim: ``d`` and ``m``.
        config: hyperparameters.
        rng: the agent's generator (batch indices, noises).
    """

    def __init__(
        self,
        actor: PhyNetwork,
        make_critic: Callable[[], PhyNetwork],
        obs_dim: int,
        act_dim: int,
        config: DDPGConfig,
        rng: np.random.Generator,
    ) -> None:
        self.config, self.rng = config, rng
        self.actor = actor
        self.critics = nn.ModuleList(
            [Critic(make_critic()) for _ in range(2 if config.twin_critics else 1)]
        )
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_targets = copy.deepcopy(self.critics).requires_grad_(False)
        self.actor_flat = flatten_parameters(self.actor, with_grad=True)
        self.critic_flat = flatten_parameters(self.critics, with_grad=True)
        self.actor_target_flat = flatten_parameters(self.actor_target, with_grad=False)
        self.critic_target_flat = flatten_parameters(self.critic_targets, with_grad=False)
        self.actor_optimizer = FlatAdam(self.actor_flat, config.actor_lr)
        self.critic_optimizer = FlatAdam(self.critic_flat, config.critic_lr)
        # The critics' networks in plain lists: indexing or slicing an nn.ModuleList and
        # reading a sub-module attribute cost microseconds per update.
        self._critic_nets = [critic.net for critic in self.critics]
        self._critic_target_nets = [critic.net for critic in self.critic_targets]
        self.buffer = ReplayBuffer(config.buffer_capacity, obs_dim, act_dim)
        self.act_dim = act_dim
        self._actor_numpy = self.actor.numpy_forward()
        self._actor_loss_grad = torch.full(
            (config.batch_size, 1), -1.0 / config.batch_size, dtype=self.actor_flat.dtype
        )
        self._noise = np.zeros((NOISE_TABLE_UPDATES, config.batch_size, act_dim), np.float32)
        self.critic_updates = 0
        self.actor_updates = 0
        self.nonfinite_losses = 0

    def act(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        """DRL action ``(m,)`` in [-1, 1] for network input ``obs`` ``(d,)``."""
        action = self._actor_numpy(np.asarray(obs, dtype=np.float32)).astype(np.float64)
        return self.explored(action, explore)

    def explored(self, action: np.ndarray, explore: bool) -> np.ndarray:
        """DRL actions ``(..., m)`` plus Gaussian noise of std ``exploration_noise``
        (drawn in their order), clipped to [-1, 1], when exploring; else unchanged."""
        sigma = self.config.exploration_noise
        if not (explore and sigma > 0):
            return action
        noisy = action + sigma * self.rng.standard_normal(action.shape)
        return np.minimum(np.maximum(noisy, -1.0), 1.0)  # np.clip's, in less time

    def _smoothing_noise(self) -> np.ndarray:
        """Target-policy smoothing noise ``clip(N(0, σ), ±c)`` for one update, ``(B, m)``,
        drawn for :data:`NOISE_TABLE_UPDATES` updates at a time."""
        k = self.critic_updates % NOISE_TABLE_UPDATES
        if k == 0:
            self._draw_noise_table()
        return self._noise[k]

    def _draw_noise_table(self) -> None:
        """The next :data:`NOISE_TABLE_UPDATES` updates' smoothing noise, from the rng."""
        clip = self.config.target_noise_clip
        noise = self.config.target_noise * self.rng.standard_normal(self._noise.shape)
        self._noise[:] = np.clip(noise, -clip, clip)

    def actions(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic DRL actions for a batch of inputs ``(B, d) -> (B, m)``."""
        return self._actor_numpy(np.asarray(obs, dtype=np.float32))

    def targets(
        self, obs_next: torch.Tensor, reward: torch.Tensor, not_done: torch.Tensor
    ) -> torch.Tensor:
        """TD targets ``r + γ · not_done · min_i Q_target_i(s', a')``, ``(B, 1)``."""
        with torch.no_grad():
            noise = torch.from_numpy(self._smoothing_noise()[: len(reward)])
            next_action = (self.actor_target.forward(obs_next) + noise).clamp_(-1.0, 1.0)
            # Sub-modules are called through .forward: no hooks are used, and __call__
            # costs microseconds per call.
            critic_input = torch.cat([obs_next, next_action], dim=1)
            first, *others = self._critic_target_nets
            next_q = first.forward(critic_input)
            for critic in others:
                next_q = torch.minimum(next_q, critic.forward(critic_input))
            return torch.addcmul(reward, not_done, next_q, value=self.config.gamma)

    @torch.inference_mode()
    def update(self, rows: np.ndarray | None = None) -> dict[str, float]:
        """One critic update (and an actor update every ``policy_delay``) on ``rows``
        (default: a batch from the buffer); no-op before ``prefill`` transitions.

        Gradients are back-propagated by hand (:meth:`PhyNetwork.backward`), with the
        losses' gradients written out below. Returns the losses and
        ``nonfinite_losses``, the count so far of updates whose critic loss was NaN or
        infinite."""
        config = self.config
        if self.buffer.size < config.prefill:
            return {}
        if rows is None:
            rows = self.buffer.sample(self.rng, config.batch_size)
        # Contiguous copies: torch would copy strided views inside every indexing op.
        obs, action, reward, next_obs, not_done = (
            torch.from_numpy(np.ascontiguousarray(part)) for part in self.buffer.split(rows)
        )
        batch = len(rows)
        target_q = self.targets(next_obs, reward, not_done)

        # Critic loss Σ_i mean (Q_i − y)²; its gradient in Q_i is 2 (Q_i − y) / B.
        critic_input = torch.cat([obs, action], dim=1)
        critic_loss = 0.0
        for critic in self._critic_nets:
            q, cache = critic.forward_cached(critic_input)
            error = q - target_q
            critic.backward(cache, error * (2.0 / batch))
            flat_error = error.view(-1)  # error[:, 0], without the indexing's overhead
            critic_loss += float(torch.dot(flat_error, flat_error)) / batch
        self.critic_optimizer.step()
        self.critic_updates += 1
        self.nonfinite_losses += not math.isfinite(critic_loss)
        losses = {"critic_loss": critic_loss, "nonfinite_losses": float(self.nonfinite_losses)}

        if self.critic_updates % config.policy_delay == 0:
            # Actor loss −mean Q_1(s, μ(s)): its gradient −1/B per row goes back through
            # the critic to its action input (the critic's parameters stay), then
            # through the actor.
            policy_action, actor_cache = self.actor.forward_cached(obs)
            critic = self._critic_nets[0]
            q, cache = critic.forward_cached(torch.cat([obs, policy_action], dim=1))
            grad = self._actor_loss_grad
            if batch != len(grad):
                grad = torch.full((batch, 1), -1.0 / batch, dtype=grad.dtype)
            grad_input = critic.backward(cache, grad, parameter_grads=False, input_grad=True)
            self.actor.backward(actor_cache, grad_input[:, obs.shape[1] :])
            self.actor_optimizer.step()
            self.actor_updates += 1
            self.actor_target_flat.lerp_(self.actor_flat, config.tau)
            self.critic_target_flat.lerp_(self.critic_flat, config.tau)
            losses["actor_loss"] = -float(q.mean())
        return losses

    def update_products(self) -> tuple[list[Product], list[Product]]:
        """The matrix products of :meth:`update` on a full batch: those of its critic
        part, run every update (the targets' forwards, each critic's forward and
        backward), and those of its actor part, run every ``policy_delay`` updates (the
        actor's forward, the first critic's forward and its input gradient, the actor's
        backward)."""
        batch = self.config.batch_size
        critic_part = self.actor_target.forward_products(batch)
        for net in self._critic_target_nets:
            critic_part += net.forward_products(batch)
        for net in self._critic_nets:
            critic_part += net.forward_products(batch) + net.backward_products(batch)
        critic = self._critic_nets[0]
        actor_part = [
            *self.actor.forward_products(batch),
            *critic.forward_products(batch),
            *critic.backward_products(batch, parameter_grads=False, input_grad=True),
            *self.actor.backward_products(batch),
        ]
        return critic_part, actor_part

    def state_dict(self) -> dict[str, Any]:
        """Networks, targets, optimiser states and counters (not the replay buffer)."""
        return {
            "config": asdict(self.config),
            "actor": self.actor.state_dict(),
            "critics": self.critics.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critic_targets": self.critic_targets.state_dict(),
            "actor_optimizer": self.actor_optimizer.state_dict(),
            "critic_optimizer": self.critic_optimizer.state_dict(),
            "critic_updates": self.critic_updates,
            "actor_updates": self.actor_updates,
            "smoothing_noise": torch.from_numpy(self._noise.copy()),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` wrote (same architecture and config), the
        target-smoothing noise table of the updates under way included (a state from
        before it was saved draws a fresh table, so that an update after the load is
        never left without its noise)."""
        self.actor.load_state_dict(state["actor"])
        self.critics.load_state_dict(state["critics"])
        self.actor_target.load_state_dict(state["actor_target"])
        self.critic_targets.load_state_dict(state["critic_targets"])
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        self.critic_updates = int(state["critic_updates"])
        self.actor_updates = int(state["actor_updates"])
        if "smoothing_noise" in state:
            self._noise[:] = np.asarray(state["smoothing_noise"])
        else:
            self._draw_noise_table()


class ReferenceDDPG:
    """:meth:`DDPG.update` written with autograd and ``torch.optim.Adam``, CleanRL style.

    The same update as :class:`DDPG`'s (same losses, order of steps, TD3 options), to
    read and to check the hand-written gradients against; slower on small networks.

    Args:
        actor: ``(B, d) -> (B, m)`` in [-1, 1].
        critics: one critic ``Q(x, a)``, or two for twin critics (:class:`Critic`).
        config: hyperparameters (the buffer and noise settings are the caller's).
    """

    def __init__(self, actor: nn.Module, critics: list[nn.Module], config: DDPGConfig) -> None:
        self.config, self.actor, self.critics = config, actor, nn.ModuleList(critics)
        self.actor_target = copy.deepcopy(actor).requires_grad_(False)
        self.critic_targets = copy.deepcopy(self.critics).requires_grad_(False)
        self.actor_optimizer = torch.optim.Adam(actor.parameters(), lr=config.actor_lr)
        self.critic_optimizer = torch.optim.Adam(self.critics.parameters(), lr=config.critic_lr)
        self.critic_updates = 0

    def update(
        self,
        obs: torch.Tensor,
        action: torch.Tensor,
        reward: torch.Tensor,
        next_obs: torch.Tensor,
        not_done: torch.Tensor,
        noise: torch.Tensor,
    ) -> None:
        """One update on a batch (``reward`` and ``not_done`` ``(B, 1)``), with the
        target-smoothing noise ``clip(N(0, σ), ±c)`` ``(B, m)`` drawn by the caller."""
        gamma, tau = self.config.gamma, self.config.tau
        with torch.no_grad():
            next_action = (self.actor_target(next_obs) + noise).clamp(-1.0, 1.0)
            next_q = torch.stack([q(next_obs, next_action) for q in self.critic_targets])
            target_q = reward + gamma * not_done * next_q.min(dim=0).values
        critic_loss = sum((q(obs, action) - target_q).square().mean() for q in self.critics)
        self.critic_optimizer.zero_grad()
        critic_loss.backward()
        self.critic_optimizer.step()
        self.critic_updates += 1

        if self.critic_updates % self.config.policy_delay == 0:
            actor_loss = -self.critics[0](obs, self.actor(obs)).mean()
            self.actor_optimizer.zero_grad()
            actor_loss.backward()
            self.actor_optimizer.step()
            with torch.no_grad():
                for online, target in (
                    (self.actor, self.actor_target),
                    (self.critics, self.critic_targets),
                ):
                    for p, p_target in zip(online.parameters(), target.parameters(), strict=True):
                        p_target.lerp_(p, tau)
