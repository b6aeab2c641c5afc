"""An agent's deterministic action as a function of the state, for certification.

:func:`policy_of` reads the action map out of a built (and loaded) agent::

    u(s) = clip(scale · π(φ(s)) + G s, low, high)

* ``lmi``: no network, ``G = residual_gain · F`` (or ``F``, option ``residual_gain:
  false``), the agent's own ``gain``;
* ``phydrl`` (and ``mbdrl`` over it): ``π`` the actor (PhyN with its monomial
  augmentation, or MLP), ``G`` the residual gain (0 with ``residual: false``);
* ``drl`` (and ``mbdrl`` over it): ``π`` the MLP actor, ``G = 0``.

``φ`` is the plant's feature map (:class:`benchmark.plants.knowledge.KnowledgeSpec`:
states over their scale, angles as ``sin``, ``cos``, dropped states left out). The actor
is the network as ``agents.phyn`` computes it, ``K m(x) + trained(m(x))``, read into
float64 (:meth:`Policy.actions`); :meth:`Policy.action_bounds` bounds ``u`` over boxes
of states with the relaxations of :mod:`benchmark.safety.bounds`.

Other agents (the ``simplex`` and ``cbf_filter`` wrappers, whose action switches or is
solved online; ``sb3``; third-party classes) have no such map: :func:`policy_of` refuses
them with a :class:`~benchmark.errors.UserInputError`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agents.api import Agent
from agents.phyn import PhyNetwork, apply_activation
from benchmark.errors import UserInputError
from benchmark.plants.knowledge import KnowledgeSpec
from benchmark.safety.bounds import (
    ACTIVATION_RELAXATIONS,
    AffineBounds,
    clip_relaxation,
    cos_relaxation,
    product_bounds,
    sin_relaxation,
    square_relaxation,
)


@dataclass(frozen=True)
class Layer:
    """``act(W z + b)``: ``weight`` ``(k, w)`` (cut links zero), ``bias`` ``(k,)`` or None."""

    weight: np.ndarray
    bias: np.ndarray | None
    activation: str


@dataclass(frozen=True)
class Network:
    """A PhyN or MLP actor in float64: monomials ``terms`` of the features (index tuples,
    :func:`agents.phyn.monomials`), the trained ``layers``, the known part ``known``
    ``(m, len(terms))`` or None."""

    terms: tuple[tuple[int, ...], ...]
    layers: tuple[Layer, ...]
    known: np.ndarray | None

    @classmethod
    def of(cls, net: PhyNetwork) -> Network:
        """The float64 copy of ``net``'s effective weights (``M ⊙ W``, ``M_b ⊙ b``)."""
        layers = []
        for layer in net.layers:
            kernel = layer.kernel()
            weight = kernel.effective_weight().detach().double().numpy().copy()
            bias = kernel.effective_bias()
            layers.append(
                Layer(
                    weight,
                    None if bias is None else bias.detach().double().numpy().copy(),
                    layer.activation,
                )
            )
        known = None if net.known is None else net.known.detach().double().numpy().copy()
        return cls(tuple(net.terms), tuple(layers), known)

    def forward(self, features: np.ndarray) -> np.ndarray:
        """``π(x)`` ``(N, d) -> (N, m)``, float64."""
        m = monomials_of(features, self.terms)
        y = m
        for layer in self.layers:
            y = y @ layer.weight.T
            if layer.bias is not None:
                y = y + layer.bias
            y = apply_activation(layer.activation, y)
        return y if self.known is None else y + m @ self.known.T

    def bounds(self, features: AffineBounds) -> AffineBounds:
        """Affine bounds of ``π`` over the boxes, from those of the features."""
        m = monomial_bounds(features, self.terms)
        y = m
        for layer in self.layers:
            y = y.affine(layer.weight, layer.bias)
            y = y.relaxed(ACTIVATION_RELAXATIONS[layer.activation](*y.interval()))
        return y if self.known is None else y.plus(m.affine(self.known))


def monomials_of(x: np.ndarray, terms: tuple[tuple[int, ...], ...]) -> np.ndarray:
    """Each term's product of its factors, ``(N, d) -> (N, len(terms))``."""
    return np.stack([np.prod(x[:, list(term)], axis=1) for term in terms], axis=1)


def monomial_bounds(x: AffineBounds, terms: tuple[tuple[int, ...], ...]) -> AffineBounds:
    """Affine bounds of the monomials: a square ``x_i²`` by its own relaxation, any other
    product factor by factor (:func:`~benchmark.safety.bounds.product_bounds`)."""
    columns = []
    for term in terms:
        if len(term) == 2 and term[0] == term[1]:
            factor = x.columns([term[0]])
            columns.append(factor.relaxed(square_relaxation(*factor.interval())))
            continue
        value = x.columns([term[0]])
        for index in term[1:]:
            value = product_bounds(value, x.columns([index]))
        columns.append(value)
    out = columns[0]
    for column in columns[1:]:
        out = out.concat(column)
    return out


@dataclass(frozen=True)
class Features:
    """``φ(s)``: per feature its source state, divisor and kind (``"linear"``, ``"sin"``,
    ``"cos"``), from a :class:`KnowledgeSpec`."""

    source: np.ndarray
    divisor: np.ndarray
    kinds: tuple[str, ...]

    @classmethod
    def of(cls, knowledge: KnowledgeSpec) -> Features:
        source, divisor, sines, cosines = knowledge._layout
        kinds = ["linear"] * len(source)
        for i in sines:
            kinds[i] = "sin"
        for i in cosines:
            kinds[i] = "cos"
        return cls(source, divisor, tuple(kinds))

    def values(self, states: np.ndarray) -> np.ndarray:
        """``φ(s)`` ``(N, n) -> (N, d)``, float64 (the agent's own are float32)."""
        out = states[:, self.source] / self.divisor
        for i, kind in enumerate(self.kinds):
            if kind == "sin":
                out[:, i] = np.sin(out[:, i])
            elif kind == "cos":
                out[:, i] = np.cos(out[:, i])
        return out

    def bounds(self, s: AffineBounds) -> AffineBounds:
        """Affine bounds of ``φ``: exact for the scaled states, the Taylor relaxations of
        :mod:`benchmark.safety.bounds` for ``sin`` and ``cos``."""
        n = s.centre.shape[1]
        weight = np.zeros((len(self.source), n))
        weight[np.arange(len(self.source)), self.source] = 1.0 / self.divisor
        scaled = s.affine(weight)
        low, high = scaled.interval()
        for kind, relax in (("sin", sin_relaxation), ("cos", cos_relaxation)):
            index = [i for i, k in enumerate(self.kinds) if k == kind]
            if not index:
                continue
            part = scaled.columns(index).relaxed(relax(low[:, index], high[:, index]))
            for name in ("lower_coef", "upper_coef"):
                getattr(scaled, name)[:, :, index] = getattr(part, name)
            for name in ("lower_off", "upper_off"):
                getattr(scaled, name)[:, index] = getattr(part, name)
        return scaled


@dataclass(frozen=True)
class Policy:
    """``u(s) = clip(scale · π(φ(s)) + gain · s, low, high)`` (module docstring).

    Attributes:
        agent: the agent's label.
        gain: ``G`` ``(m, n)``.
        low, high: the action bounds ``(m,)``.
        scale: ``(m,)``, unused without a network.
        network: the actor, or None (``lmi``).
        features: the feature map, or None without a network.
    """

    agent: str
    gain: np.ndarray
    low: np.ndarray
    high: np.ndarray
    scale: np.ndarray
    network: Network | None = None
    features: Features | None = None

    def actions(self, states: np.ndarray) -> np.ndarray:
        """``u(s)`` ``(N, n) -> (N, m)`` in float64."""
        v = states @ self.gain.T
        if self.network is not None and self.features is not None:
            v = v + self.scale * self.network.forward(self.features.values(states))
        return np.minimum(np.maximum(v, self.low), self.high)

    def action_bounds(self, centre: np.ndarray, half: np.ndarray) -> AffineBounds:
        """Affine bounds of ``u`` over the boxes ``[centre − half, centre + half]``
        ``(N, n)``: the network's, scaled, plus ``G s`` (exact), then the clip."""
        s = AffineBounds.of_input(centre, half)
        v = s.affine(self.gain)
        if self.network is not None and self.features is not None:
            drl = self.network.bounds(self.features.bounds(s))
            v = v.plus(drl.affine(np.diag(self.scale)))
        return v.relaxed(clip_relaxation(*v.interval(), self.low, self.high))


def certifiable(agent_class: type[Agent]) -> bool:
    """Whether :func:`policy_of` reads agents of this class (``mbdrl``'s class builds
    its variants over ``drl`` and ``phydrl``)."""
    from agents.drl import DRLAgent
    from agents.lmi import LMIAgent
    from agents.mbdrl import MBDRLAgent
    from agents.phydrl import PhyDRLAgent

    return issubclass(agent_class, LMIAgent | PhyDRLAgent | DRLAgent | MBDRLAgent)


NOT_CERTIFIABLE = (
    "an agent with a deterministic action map that certify reads: lmi (clip(F s)), "
    "phydrl, drl or mbdrl (clip(scale · actor + F s)); wrappers (simplex, cbf_filter) "
    "switch or solve online, and sb3 agents are not read"
)


def policy_of(agent: Agent, label: str) -> Policy:
    """The action map of a built agent (module docstring).

    Raises:
        UserInputError: the agent has no deterministic action map of this form.
    """
    from agents.drl import DRLAgent
    from agents.lmi import LMIAgent
    from agents.phydrl import PhyDRLAgent

    if isinstance(agent, LMIAgent):
        m = agent.gain.shape[0]
        return Policy(label, agent.gain.copy(), agent.low, agent.high, np.ones(m))
    if isinstance(agent, PhyDRLAgent | DRLAgent):
        n = agent.context.spec.n_state
        residual = isinstance(agent, PhyDRLAgent) and agent.residual
        gain = agent.gain.copy() if residual else np.zeros((agent.context.spec.n_action, n))
        return Policy(
            label,
            gain,
            agent.low,
            agent.high,
            agent.scale.copy(),
            Network.of(agent.ddpg.actor),
            Features.of(agent.knowledge),
        )
    raise UserInputError(
        agent.source(),
        field="agent",
        found=f"{label} ({type(agent).__name__})",
        expected=NOT_CERTIFIABLE,
    )
