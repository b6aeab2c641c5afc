"""``mbdrl``: model-based DRL, MBPO-style (Janner et al., 2019), over ``drl`` or ``phydrl``.

The agent is its base agent (``base: drl | phydrl``: action map, reward, networks,
DDPG) plus a dynamics model used to predict states for training (METHOD §4, the paper's
Appendix K.7):

* every ``model_train_every`` real steps the predictor is fitted to the real
  transitions ``(s, u, s')`` and ``rollouts`` branched rollouts of ``horizon`` steps are
  started from real states, acting with the current actor; their transitions (reward
  from the predicted states, termination when a predicted state leaves the failure
  box) go to a model buffer (a non-finite prediction is dropped, ends its rollout and
  is counted in ``nonfinite_predictions``);
* each update draws ``model_ratio`` of its batch from the model buffer, the rest from
  the real one.

``predictor: ensemble`` is an ensemble of small MLPs predicting the normalised state
change ``Δs`` (one member drawn per predicted transition); ``predictor: linear`` uses
the design's linear model ``s' = A s + B u`` (the paper's variant: the physics model as
the predictor), which needs no fitting.

The class is the base agent's class plus this training: ``mbdrl`` builds
:class:`MBDRLOverDRL` or :class:`MBDRLOverPhyDRL` (:class:`MBDRLAgent` over
:class:`~agents.drl.DRLAgent` or :class:`~agents.phydrl.PhyDRLAgent`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import nn

from agents.api import AgentContext, Option
from agents.ddpg import MAX_BUFFER_CAPACITY, FlatAdam, ReplayBuffer, flatten_parameters
from agents.ddpg_agent import DDPGAgentBase
from agents.drl import DRLAgent
from agents.phydrl import PhyDRLAgent

BASES: dict[str, type[DDPGAgentBase]] = {"drl": DRLAgent, "phydrl": PhyDRLAgent}


class EnsembleMLP(nn.Module):
    """``E`` independent ReLU MLPs evaluated at once, ``(E, B, n_in) -> (E, B, n_out)``."""

    def __init__(
        self, members: int, n_in: int, n_out: int, hidden: list[int], generator: torch.Generator
    ) -> None:
        super().__init__()
        widths = [n_in, *hidden, n_out]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for a, b in zip(widths[:-1], widths[1:], strict=True):
            bound = 1.0 / np.sqrt(a)
            uniform = torch.rand((members, a, b), generator=generator) * 2 - 1
            self.weights.append(nn.Parameter(uniform * bound))
            self.biases.append(nn.Parameter(torch.zeros(members, 1, b)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        last = len(self.weights) - 1
        for k, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = torch.baddbmm(b, x, w)
            if k < last:
                x = torch.relu(x)
        return x


class EnsemblePredictor:
    """An ensemble of MLPs fitted to ``Δs = s' − s`` from ``(s, u)``, all in
    normalised units (inputs by the observation and action bounds, ``Δs`` by its std)."""

    def __init__(
        self,
        context: AgentContext,
        members: int,
        hidden: list[int],
        lr: float,
        generator: torch.Generator,
    ) -> None:
        n, m = context.spec.n_state, context.spec.n_action
        space, actions = context.observation_space, context.action_space
        self.rng = context.rng
        self.input_scale = np.concatenate(
            [np.maximum(np.abs(space.low), np.abs(space.high)), (actions.high - actions.low) / 2]
        )
        self.delta_scale = np.ones(n)
        self.net = EnsembleMLP(members, n + m, n, hidden, generator)
        self.flat = flatten_parameters(self.net, with_grad=True)
        self.optimizer = FlatAdam(self.flat, lr)
        self.members = members

    def _inputs(self, s: np.ndarray, u: np.ndarray) -> torch.Tensor:
        x = np.concatenate([s, u], axis=-1) / self.input_scale
        return torch.as_tensor(x, dtype=torch.float32)

    def fit(
        self, s: np.ndarray, u: np.ndarray, s_next: np.ndarray, steps: int, batch: int
    ) -> float:
        """``steps`` Adam steps, each member on its own bootstrap batch; returns the last
        mean squared error in normalised units."""
        delta = s_next - s
        self.delta_scale = np.maximum(delta.std(axis=0), 1e-6)
        x_all = self._inputs(s, u)
        y_all = torch.as_tensor(delta / self.delta_scale, dtype=torch.float32)
        loss = torch.zeros(())
        for _ in range(steps):
            index = torch.from_numpy(self.rng.integers(0, len(s), self.members * batch))
            # index_select gathers the rows x_all[index] would, in half the time.
            x = x_all.index_select(0, index).view(self.members, batch, -1)
            y = y_all.index_select(0, index).view(self.members, batch, -1)
            loss = (self.net(x) - y).square().mean()
            self.flat.grad.zero_()
            loss.backward()
            self.optimizer.step()
        return float(loss.item())

    def predict(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``s'`` for ``(B, n)`` states and ``(B, m)`` actions, one random member each."""
        with torch.no_grad():
            x = self._inputs(s, u).expand(self.members, -1, -1)
            delta = self.net(x).numpy()
        member = self.rng.integers(0, self.members, len(s))
        return s + delta[member, np.arange(len(s))] * self.delta_scale


class LinearPredictor:
    """The design's linear model ``s' = A s + B u``."""

    def __init__(self, context: AgentContext) -> None:
        self.a, self.b = context.design.model.A, context.design.model.B

    def fit(
        self, s: np.ndarray, u: np.ndarray, s_next: np.ndarray, steps: int, batch: int
    ) -> float:
        """Nothing to fit; returns the model's mean squared one-step error."""
        return float(np.mean((self.predict(s, u) - s_next) ** 2))

    def predict(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        return s @ self.a.T + u @ self.b.T


class MBDRLAgent(DDPGAgentBase):
    """A ``drl`` or ``phydrl`` agent trained on real and predicted transitions.

    ``MBDRLAgent(context)`` builds :class:`MBDRLOverDRL` or :class:`MBDRLOverPhyDRL`, as
    the option ``base`` says: this class adds the model-based training, the base agent's
    class (next in the method resolution order) the action map, reward and networks.
    """

    name = "mbdrl"

    def __new__(cls, context: AgentContext) -> MBDRLAgent:
        return super().__new__(_variant(context) if cls is MBDRLAgent else cls)

    @classmethod
    def option_schema(cls, context: AgentContext) -> dict[str, Option]:
        return {
            **_base(context).option_schema(context),
            "base": Option("phydrl", (str,), "agent trained with the model", tuple(BASES)),
            "predictor": Option("ensemble", (str,), "dynamics model", ("ensemble", "linear")),
            "ensemble_size": Option(5, (int,), "members of the ensemble", low=1),
            "model_hidden": Option([64, 64], (list,), "ensemble hidden widths", low=1, item=int),
            "model_lr": Option(1e-3, (float,), "ensemble Adam learning rate", low=0),
            "model_train_every": Option(250, (int,), "real steps between model rounds", low=1),
            "model_train_steps": Option(100, (int,), "gradient steps per fit", low=0),
            "model_batch_size": Option(256, (int,), "transitions per member and step", low=1),
            "rollouts": Option(1000, (int,), "rollouts started per model round", low=1),
            "horizon": Option(1, (int,), "steps per model rollout", low=1),
            "model_ratio": Option(
                0.5, (float,), "share of each batch from the model", low=0, high=1
            ),
            "model_buffer_capacity": Option(
                100_000,
                (int,),
                "model buffer size (transitions)",
                low=1,
                high=MAX_BUFFER_CAPACITY,
            ),
        }

    @classmethod
    def checked_options(cls, context: AgentContext) -> dict[str, Any]:
        """The options, with the checks of the base agent's class."""
        if cls is MBDRLAgent:
            return _variant(context).checked_options(context)
        return super().checked_options(context)

    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)
        o, n, m = self.options, context.spec.n_state, context.spec.n_action
        capacity = o["buffer_capacity"]
        # Real transitions for the predictor, memory committed now (as the replay buffer).
        self.real_states = np.full((capacity, n), 0.0, dtype=np.float32)
        self.real_actions = np.full((capacity, m), 0.0, dtype=np.float32)
        self.real_next = np.full((capacity, n), 0.0, dtype=np.float32)
        self.real_count = 0
        self.model_buffer = ReplayBuffer(o["model_buffer_capacity"], self.knowledge.n_features, m)
        if o["predictor"] == "linear":
            self.predictor: EnsemblePredictor | LinearPredictor = LinearPredictor(context)
        else:
            generator = torch.Generator().manual_seed(int(context.rng.integers(2**62)))
            self.predictor = EnsemblePredictor(
                context, o["ensemble_size"], o["model_hidden"], o["model_lr"], generator
            )
        self.model_loss = float("nan")
        self.nonfinite_predictions = 0

    def observe(
        self,
        observation: np.ndarray,
        action: np.ndarray,
        next_observation: np.ndarray,
        terminated: bool,
    ) -> None:
        super().observe(observation, action, next_observation, terminated)
        k = self.real_count % len(self.real_states)
        self.real_states[k] = observation
        self.real_actions[k] = action
        self.real_next[k] = next_observation
        self.real_count += 1
        if self.real_count % self.options["model_train_every"] == 0:
            self.model_round()

    def _real(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        size = min(self.real_count, len(self.real_states))
        return self.real_states[:size], self.real_actions[:size], self.real_next[:size]

    def model_round(self) -> None:
        """Fit the predictor to the real transitions, then add model rollouts."""
        o = self.options
        s, u, s_next = (x.astype(np.float64) for x in self._real())
        self.model_loss = self.predictor.fit(
            s, u, s_next, o["model_train_steps"], o["model_batch_size"]
        )
        start = self.context.rng.integers(0, len(s), o["rollouts"])
        self.rollout(s[start], o["horizon"])

    def rollout(self, states: np.ndarray, horizon: int) -> None:
        """Model rollouts of ``horizon`` steps from error states ``(B, n)`` with the
        current deterministic actor; transitions go to the model buffer."""
        task = self.context.task
        for _ in range(horizon):
            features = self.knowledge.features(states)
            with torch.no_grad():
                drl = self.ddpg.actor(torch.from_numpy(features)).numpy().astype(np.float64)
            s_next = self.predictor.predict(states, self.plant_action(states, drl))
            finite = np.all(np.isfinite(s_next), axis=1)
            self.nonfinite_predictions += int(np.sum(~finite))
            s, drl, features, s_next = states[finite], drl[finite], features[finite], s_next[finite]
            failed = task.classify(s_next).fallen
            self.model_buffer.add(
                features,
                drl,
                self.training_reward(s, s_next),
                self.knowledge.features(s_next),
                failed,
            )
            states = s_next[~failed]
            if len(states) == 0:
                return

    def update(self) -> dict[str, float]:
        config = self.ddpg.config
        if self.ddpg.buffer.size < config.prefill:
            return {}
        n_model = round(self.options["model_ratio"] * config.batch_size)
        if self.model_buffer.size == 0 or n_model == 0:
            return self.ddpg.update()
        rng = self.context.rng
        rows = np.concatenate(
            [
                self.ddpg.buffer.sample(rng, config.batch_size - n_model),
                self.model_buffer.sample(rng, n_model),
            ]
        )
        losses = self.ddpg.update(rows)
        losses["model_loss"] = self.model_loss
        losses["nonfinite_predictions"] = float(self.nonfinite_predictions)
        return losses


class MBDRLOverDRL(MBDRLAgent, DRLAgent):
    """``mbdrl`` with ``base: drl``."""


class MBDRLOverPhyDRL(MBDRLAgent, PhyDRLAgent):
    """``mbdrl`` with ``base: phydrl``."""


VARIANTS: dict[str, type[MBDRLAgent]] = {"drl": MBDRLOverDRL, "phydrl": MBDRLOverPhyDRL}


def _base(context: AgentContext) -> type[DDPGAgentBase]:
    """The base agent's class that ``context``'s options name (``phydrl`` if none, or a
    bad name: the option check reports it)."""
    return BASES.get(context.options.get("base"), PhyDRLAgent)


def _variant(context: AgentContext) -> type[MBDRLAgent]:
    """The :class:`MBDRLAgent` subclass over that base agent (:data:`VARIANTS`)."""
    return VARIANTS.get(context.options.get("base"), MBDRLOverPhyDRL)
