"""A thin adapter from Gymnasium environments to the DDPG/TD3 learner, for tests that
check the learner against a task that no one here wrote (Gymnasium's ``Pendulum-v1``).

Two learners share one training loop (:func:`train`):

* :class:`CoreLearner`: the bare :class:`agents.ddpg.DDPG` core. The network input is
  the environment's observation as it is (float32), the DRL action ``a ∈ [-1, 1]`` is
  scaled to the environment's action box (Pendulum: ``2 a`` N·m), and the reward in the
  replay buffer is the environment's.
* :class:`AgentLearner`: the ``drl`` agent through the agent API (``act``, ``observe``,
  ``update``), built with a minimal :class:`agents.api.AgentContext` whose plant spec
  names the environment's observation and action boxes. Everything is the agent's own
  code (features: the observation divided by its bound, :func:`generic_knowledge
  <benchmark.plants.knowledge.generic_knowledge>`; plant action ``clip(scale · a)``
  with ``scale`` = the action half-range; stored DRL action; update), except the
  training reward: ``drl`` computes a CLF reward ``sᵀPs − s'ᵀPs'`` from the states of
  a safety design, which Pendulum lacks, so :class:`EnvRewardDRLAgent` overrides only
  :meth:`~agents.ddpg_agent.DDPGAgentBase.training_reward` to return the environment's
  reward of the step being observed.

The hyperparameters are rl-baselines3-zoo's for TD3 on ``Pendulum-v1``
(``hyperparams/td3.yml`` of rl_zoo3 2.9.2) over stable-baselines3's TD3 defaults
(:data:`ZOO_TD3_PENDULUM`). As in SB3, the first ``learning_starts`` steps take uniform
random actions and train nothing; then every step takes the policy's action with
Gaussian exploration noise and makes one update. Evaluation is deterministic (no
noise) on its own environment, one reset seed per episode.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any, Protocol

import gymnasium
import numpy as np
import torch

from agents.api import AgentContext
from agents.ddpg import DDPG, DDPGConfig
from agents.drl import DRLAgent
from agents.phyn import PhyNetwork, mlp_network
from benchmark.plants.interface import PlantSpec
from benchmark.plants.linear_model import LinearModel
from benchmark.plants.task import TaskSpec
from benchmark.safety.design import SafetyDesign

ENV_ID = "Pendulum-v1"
EVAL_SEEDS = tuple(range(10_000, 10_010))
"""Reset seeds of the 10 deterministic evaluation episodes (the same for every run)."""


@dataclass(frozen=True)
class TD3Settings:
    """TD3 hyperparameters in rl-baselines3-zoo's terms (SB3's names and units).

    Attributes:
        n_timesteps: environment steps of a run.
        gamma, tau, learning_rate, batch_size, buffer_size: as in SB3 (one learning
            rate for actor and critics).
        learning_starts: steps with uniform random actions and no update.
        noise_std: std of the Gaussian exploration noise on the action in [-1, 1].
        policy_delay, target_policy_noise, target_noise_clip: TD3's.
        net_arch: hidden widths of the actor and of each critic (ReLU).
    """

    n_timesteps: int
    gamma: float
    tau: float
    learning_rate: float
    batch_size: int
    buffer_size: int
    learning_starts: int
    noise_std: float
    policy_delay: int
    target_policy_noise: float
    target_noise_clip: float
    net_arch: tuple[int, ...]

    def ddpg_config(self) -> DDPGConfig:
        """The :class:`~agents.ddpg.DDPGConfig` of these settings (TD3: twin critics)."""
        return DDPGConfig(
            gamma=self.gamma,
            tau=self.tau,
            actor_lr=self.learning_rate,
            critic_lr=self.learning_rate,
            batch_size=self.batch_size,
            buffer_capacity=min(self.buffer_size, self.n_timesteps),
            prefill=self.learning_starts,
            target_noise=self.target_policy_noise,
            target_noise_clip=self.target_noise_clip,
            exploration_noise=self.noise_std,
            twin_critics=True,
            policy_delay=self.policy_delay,
        )


ZOO_TD3_PENDULUM = TD3Settings(
    # rl-baselines3-zoo hyperparams/td3.yml, Pendulum-v1 (rl_zoo3 2.9.2):
    n_timesteps=20_000,
    gamma=0.98,
    buffer_size=200_000,
    learning_starts=10_000,
    noise_std=0.1,
    learning_rate=1e-3,
    net_arch=(400, 300),
    # stable-baselines3 2.9 TD3 defaults for what the zoo leaves out:
    batch_size=256,
    tau=0.005,
    policy_delay=2,
    target_policy_noise=0.2,
    target_noise_clip=0.5,
)
"""rl-baselines3-zoo's TD3 on Pendulum-v1 (train_freq 1, gradient_steps 1)."""


class Learner(Protocol):
    """What :func:`train` drives: environment actions in, environment rewards stored."""

    def act(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        """The environment action for an observation."""
        ...

    def observe(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: float,
        next_obs: np.ndarray,
        terminated: bool,
    ) -> None:
        """Store one transition (``action`` in the environment's units)."""
        ...

    def update(self) -> None:
        """One training update (a no-op before ``learning_starts`` transitions)."""
        ...


class CoreLearner:
    """The bare :class:`~agents.ddpg.DDPG` core on a Box environment.

    Args:
        settings: the TD3 hyperparameters.
        obs_dim, action_high: the observation width and the action box's upper bound
            (the box is symmetric: ``[-high, high]``).
        seed: seeds the numpy generator (batches, noises) and the torch generator
            (initial weights).
    """

    def __init__(
        self, settings: TD3Settings, obs_dim: int, action_high: np.ndarray, seed: int
    ) -> None:
        self.high = np.asarray(action_high, dtype=np.float64)
        act_dim = len(self.high)
        generator = torch.Generator().manual_seed(seed)
        hidden = list(settings.net_arch)
        actor = mlp_network(obs_dim, act_dim, hidden, "relu", "tanh", generator=generator)

        def make_critic() -> PhyNetwork:
            return mlp_network(obs_dim + act_dim, 1, hidden, "relu", "identity", generator)

        self.ddpg = DDPG(
            actor,
            make_critic,
            obs_dim,
            act_dim,
            settings.ddpg_config(),
            np.random.default_rng(seed),
        )

    def act(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        """``high · a`` for the core's DRL action ``a`` of the raw observation."""
        return self.high * self.ddpg.act(np.asarray(obs, dtype=np.float32), explore)

    def observe(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: float,
        next_obs: np.ndarray,
        terminated: bool,
    ) -> None:
        """Store ``(obs, action / high, reward, next_obs, terminated)``."""
        drl_action = np.clip(np.asarray(action, dtype=np.float64) / self.high, -1.0, 1.0)
        self.ddpg.buffer.add_one(obs, drl_action, reward, next_obs, terminated)

    def update(self) -> None:
        """One :meth:`DDPG.update <agents.ddpg.DDPG.update>`."""
        self.ddpg.update()


class EnvRewardDRLAgent(DRLAgent):
    """``drl`` trained on the environment's reward instead of its CLF reward.

    :meth:`training_reward` returns :attr:`env_reward`, which the caller sets to the
    reward of the transition it passes to :meth:`observe` next; the rest is ``drl``'s.
    """

    name = "drl_env_reward"
    env_reward: float = float("nan")

    def training_reward(self, obs: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        """The environment's reward of the step being observed."""
        return np.asarray(self.env_reward)


def box_context(
    env: gymnasium.Env, rng: np.random.Generator, options: dict[str, Any]
) -> AgentContext:
    """A minimal :class:`~agents.api.AgentContext` for a Box environment.

    The plant spec names the observation's components and the action box (no bundle:
    generic knowledge and defaults); the task puts the set point at zero with no
    safety or failure limits; the design is a placeholder (``F = 0``, ``P = 0``, ``A =
    I``, ``B = 0``), read by ``drl`` only for the CLF reward that
    :class:`EnvRewardDRLAgent` replaces.
    """
    obs_space, act_space = env.observation_space, env.action_space
    n, m = obs_space.shape[0], act_space.shape[0]
    state_names = tuple(f"obs{i}" for i in range(n))
    action_names = tuple(f"act{i}" for i in range(m))
    low, high = np.asarray(obs_space.low, np.float64), np.asarray(obs_space.high, np.float64)
    spec = PlantSpec(
        name=f"gymnasium:{env.spec.id if env.spec else 'env'}",
        kind="gymnasium",
        control_period=float(getattr(env.unwrapped, "dt", 1.0)),
        state_names=state_names,
        state_low=low,
        state_high=high,
        action_names=action_names,
        action_low=np.asarray(act_space.low, np.float64),
        action_high=np.asarray(act_space.high, np.float64),
        knowledge="generic",
    )
    unbounded = np.full(n, np.inf)
    task = TaskSpec(
        set_point=np.zeros(n),
        safety_low=-unbounded,
        safety_high=unbounded,
        failure_low=-unbounded,
        failure_high=unbounded,
        reset_low=low,
        reset_high=high,
        state_low=low,
        state_high=high,
        episode_steps=int(env.spec.max_episode_steps or 0) if env.spec else 0,
    )
    model = LinearModel(
        A=np.eye(n),
        B=np.zeros((n, m)),
        dt=spec.control_period,
        state_names=state_names,
        action_names=action_names,
    )
    design = SafetyDesign(
        model=model,
        F=np.zeros((m, n)),
        P=np.zeros((n, n)),
        alpha=1.0,
        beta=None,
        box={},
        solver="none",
        status="placeholder",
        solve_time_s=0.0,
    )
    return AgentContext(
        spec=spec,
        task=task,
        design=design,
        observation_space=gymnasium.spaces.Box(low, high, dtype=np.float64),
        action_space=gymnasium.spaces.Box(spec.action_low, spec.action_high, dtype=np.float64),
        rng=rng,
        options=options,
        torch_threads=1,
    )


class AgentLearner:
    """The ``drl`` agent's act/observe/update path (:class:`EnvRewardDRLAgent`).

    Args:
        settings: the TD3 hyperparameters, given as the agent's options (``scale``
            keeps ``drl``'s default, the action half-range).
        env: an environment of the task (for its spaces).
        seed: seeds the agent's generator (batches, noises, and the torch generator of
            its initial weights).
    """

    def __init__(self, settings: TD3Settings, env: gymnasium.Env, seed: int) -> None:
        config = settings.ddpg_config()
        options: dict[str, Any] = asdict(config)  # every DDPGConfig field is an option
        options |= {
            "actor_hidden": list(settings.net_arch),
            "critic_hidden": list(settings.net_arch),
            "actor_activation": "relu",
            "critic_activation": "relu",
            "reward_scale": 1.0,
        }
        context = box_context(env, np.random.default_rng(seed), options)
        self.agent = EnvRewardDRLAgent(context)

    def act(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        """The agent's plant action."""
        return self.agent.act(np.asarray(obs, dtype=np.float64), explore)

    def observe(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: float,
        next_obs: np.ndarray,
        terminated: bool,
    ) -> None:
        """The agent's ``observe``, with ``reward`` as its training reward."""
        self.agent.env_reward = float(reward)
        self.agent.observe(
            np.asarray(obs, dtype=np.float64), action, np.asarray(next_obs, np.float64), terminated
        )

    def update(self) -> None:
        """The agent's ``update``."""
        self.agent.update()


def evaluate(learner: Learner, env: gymnasium.Env, seeds: Iterable[int] = EVAL_SEEDS) -> np.ndarray:
    """Undiscounted returns of deterministic episodes, one per reset seed."""
    returns = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(learner.act(obs, explore=False))
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    return np.array(returns)


@dataclass(frozen=True)
class Checkpoint:
    """One evaluation during training: steps so far, the evaluation's mean return, and
    seconds since training began."""

    step: int
    mean_return: float
    wall_s: float


def train(
    learner: Learner,
    settings: TD3Settings,
    seed: int,
    checkpoints: Sequence[int],
    stop_at: float | None = None,
    env_id: str = ENV_ID,
) -> list[Checkpoint]:
    """Train ``learner`` for ``settings.n_timesteps`` steps, evaluating at ``checkpoints``.

    Args:
        learner: the learner (built with ``settings``).
        settings: for ``n_timesteps`` and ``learning_starts``.
        seed: the training environment's first reset seed and the seed of the random
            actions before ``learning_starts``.
        checkpoints: steps after which to evaluate (:func:`evaluate`).
        stop_at: stop after the first evaluation whose mean return reaches it.
        env_id: the Gymnasium environment.

    Returns:
        The evaluations made, in order.
    """
    env, eval_env = gymnasium.make(env_id), gymnasium.make(env_id)
    low, high = env.action_space.low.astype(np.float64), env.action_space.high.astype(np.float64)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    wanted, done_evals = set(checkpoints), []
    start = time.perf_counter()
    for step in range(1, settings.n_timesteps + 1):
        if step <= settings.learning_starts:
            action = rng.uniform(low, high)
        else:
            action = learner.act(obs, explore=True)
        next_obs, reward, terminated, truncated, _ = env.step(action)
        learner.observe(obs, action, float(reward), next_obs, bool(terminated))
        learner.update()
        obs = next_obs
        if terminated or truncated:
            obs, _ = env.reset()
        if step in wanted:
            mean = float(evaluate(learner, eval_env).mean())
            done_evals.append(Checkpoint(step, mean, time.perf_counter() - start))
            if stop_at is not None and mean >= stop_at:
                break
    env.close()
    eval_env.close()
    return done_evals
