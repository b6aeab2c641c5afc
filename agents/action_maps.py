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
of states with the relaxations of :mod:`benchmark.safety.bounds`, widened by a bound on
the agent's own float32 rounding (:meth:`Network.float32_error`), so that they hold for
the actions the agent computes, not only for the real-valued network.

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

FLOAT32_UNIT = 2.0**-24
"""float32's unit roundoff ``u`` (round to nearest): ``|fl(x) − x| ≤ u |x|``."""
SMALLEST_FLOAT32 = 2.0**-126
"""The smallest normal float32: an absolute term for results that are subnormal."""
ACTIVATION_ULPS = {"relu": 0, "identity": 0, "tanh": 4}
"""A bound on each activation's float32 rounding, in units in the result's last place:
``relu`` and the identity are exact; ``tanh`` within 4 (glibc's ``tanhf`` and SLEEF's
``u10`` kernels, which torch's CPU ``tanh`` uses, document at most 2 and 1)."""


def gamma(k: int) -> float:
    """``γ_k = k u / (1 − k u)``: ``|fl(Σ_{i ≤ k} a_i b_i) − Σ a_i b_i| ≤ γ_k Σ |a_i b_i|``
    for a float32 dot product in any order of summation, with or without fused
    multiply-adds (Higham, *Accuracy and Stability of Numerical Algorithms*, §3.1)."""
    ku = k * FLOAT32_UNIT
    return ku / (1.0 - ku)


def magnitude(bounds: AffineBounds) -> np.ndarray:
    """``max |z|`` over each box ``(N, w)``, from the bounds' interval."""
    low, high = bounds.interval()
    return np.maximum(np.abs(low), np.abs(high))


def _dot_error(
    weight: np.ndarray, bias: np.ndarray | None, size: np.ndarray, error: np.ndarray
) -> np.ndarray:
    """A bound ``(N, k)`` on ``|fl(W z̃ + b) − (W z + b)|`` in float32, for inputs
    ``|z̃ − z| ≤ error`` with ``|z| ≤ size`` (both ``(N, w)``): the inputs' error through
    ``|W|``, plus ``γ_{w+1}`` of the terms' magnitudes (the bias is one term more)."""
    absolute = np.abs(weight).T
    terms = (size + error) @ absolute
    if bias is not None:
        terms = terms + np.abs(bias)
    return error @ absolute + gamma(weight.shape[1] + 1) * terms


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
        return self.bounds_and_float32_error(features)[0]

    def bounds_and_float32_error(self, features: AffineBounds) -> tuple[AffineBounds, np.ndarray]:
        """:meth:`bounds`, and a bound ``(N, m)`` over each box on how far the agent's
        float32 forward (``agents.phyn``: the features rounded to float32, then every
        product, sum and activation in float32) can lie from ``π`` of the exact
        features. Each step's error is the error of its inputs carried through it (the
        activations' steepest slope on the interval, widened by the error) plus its own
        rounding: :func:`gamma` for a layer's
        products and sums, ``u`` for each factor of a monomial, :data:`ACTIVATION_ULPS`
        for an activation; the magnitudes come from the bounds' intervals."""
        size = magnitude(features)
        error = FLOAT32_UNIT * size + SMALLEST_FLOAT32  # the features' cast to float32
        m = monomial_bounds(features, self.terms)
        m_error = np.stack([_monomial_error(size, error, term) for term in self.terms], axis=1)
        m_size = magnitude(m)
        y, y_error = m, m_error
        for layer in self.layers:
            y_size = magnitude(y)
            y = y.affine(layer.weight, layer.bias)
            y_error = _dot_error(layer.weight, layer.bias, y_size, y_error)
            low, high = y.interval()
            y_error = _steepest_slope(layer.activation, low - y_error, high + y_error) * y_error
            y = y.relaxed(ACTIVATION_RELAXATIONS[layer.activation](low, high))
            ulps = ACTIVATION_ULPS[layer.activation]
            if ulps:
                y_error = y_error + ulps * (2 * FLOAT32_UNIT * magnitude(y) + SMALLEST_FLOAT32)
        if self.known is None:
            return y, y_error
        # torch.addmm(y, m, Kᵀ): the trained output is one more term of each sum
        known = np.abs(self.known).T
        terms = (m_size + m_error) @ known + magnitude(y) + y_error
        total = m_error @ known + y_error + gamma(self.known.shape[1] + 1) * terms
        return y.plus(m.affine(self.known)), total


def monomials_of(x: np.ndarray, terms: tuple[tuple[int, ...], ...]) -> np.ndarray:
    """Each term's product of its factors, ``(N, d) -> (N, len(terms))``."""
    return np.stack([np.prod(x[:, list(term)], axis=1) for term in terms], axis=1)


def _steepest_slope(activation: str, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """The activation's largest slope on ``[low, high]`` (each ``(N, k)``), which carries
    an input error to its output: ``1 − tanh²`` at the point nearest 0; ``relu``'s 0
    where the interval lies at or below 0, else 1; the identity's 1."""
    if activation == "tanh":
        nearest = np.where((low <= 0) & (high >= 0), 0.0, np.minimum(np.abs(low), np.abs(high)))
        return 1.0 - np.tanh(nearest) ** 2
    if activation == "relu":
        return np.where(high <= 0, 0.0, 1.0)
    return np.ones_like(low)


def _monomial_error(size: np.ndarray, error: np.ndarray, term: tuple[int, ...]) -> np.ndarray:
    """A bound ``(N,)`` on the float32 error of one monomial ``x_{f1} ⋯ x_{fk}``, its
    factors multiplied left to right (``agents.phyn``), each ``|x̃_f − x_f| ≤ error_f``
    with ``|x_f| ≤ size_f``: ``|p̃ x̃ − p x| ≤ |p̃| e_x + |x| e_p`` plus ``u |p̃ x̃|``."""
    value, value_error = size[:, term[0]], error[:, term[0]]
    for factor in term[1:]:
        x, x_error = size[:, factor], error[:, factor]
        rounded = (value + value_error) * (x + x_error)
        value_error = (value + value_error) * x_error + x * value_error
        value_error = value_error + FLOAT32_UNIT * rounded + SMALLEST_FLOAT32
        value = value * x
    return value_error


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
            drl, error = self.network.bounds_and_float32_error(self.features.bounds(s))
            v = v.plus(drl.affine(np.diag(self.scale)))
            # the agent's own float32 forward lies within scale · error of π's
            widening = np.abs(self.scale) * error
            v = AffineBounds(
                v.lower_coef, v.lower_off - widening, v.upper_coef, v.upper_off + widening,
                v.centre, v.half,
            )  # fmt: skip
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
