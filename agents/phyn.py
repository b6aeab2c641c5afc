"""Physics-knowledge-enhanced networks (PhyN, METHOD §1.3).

A PhyN layer maps an input ``x`` (shape ``(B, n)``) to ::

    y = K · m(x) + a ⊙ act((M ⊙ W) · m(x) + M_b ⊙ b)

* ``m(x)``: *input augmentation*, every monomial of ``x`` up to a given order, without
  repeats and without the constant (order 2 over n inputs: ``n + n(n+1)/2`` terms).
  The constant monomial's links are the bias ``b``.
* ``K``: the known coefficients, a fixed buffer (never trained).
* ``M``, ``M_b``: 0/1 masks that *cut links* the physics says are absent; ``W`` and
  ``b`` are trained, and a cut link's effective weight ``M ⊙ W`` is exactly zero.
* ``a``: *activation editing*, a 0/1 vector: the activation acts only on the trained
  branch, and rows with ``a = 0`` carry known values unchanged.

A network (:func:`phyn_network`) cascades such layers. The first layer augments its
input to the requested order and computes the known part ``K₁ m(x)`` into reserved
*knowledge rows*; every later layer copies those rows unchanged (its ``K`` is the block
identity ``K_p`` on them), cuts every link from them into its trained rows, and the
output layer adds them to its trained branch. So the network's output is exactly::

    y(x) = K₁ m(x) + (trained branch of x)

and zeroing the trained branch leaves ``K₁ m(x)``. Later layers use order 1 (a linear
map of the previous layer), as the authors' networks do.

Symmetry edits (``input_parity``, ``output_parity``) cut links by parity under a sign
flip of the inputs; what they keep sound is stated in :func:`phyn_network`. An MLP
(:func:`mlp_network`) is the special case with order 1 and no edits.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

ACTIVATIONS = ("relu", "tanh", "identity")
ODD_ACTIVATIONS = ("tanh", "identity")
"""Activations with ``act(−z) = −act(z)``: the only ones an odd network may use."""


def monomials(n_inputs: int, order: int) -> list[tuple[int, ...]]:
    """Monomials of ``n_inputs`` variables of degree 1..``order``, each as the sorted
    tuple of its variables' indices (``(0, 2)`` is ``x₀x₂``), by degree then
    lexicographically."""
    return [
        term
        for degree in range(1, order + 1)
        for term in itertools.combinations_with_replacement(range(n_inputs), degree)
    ]


def augmentation_width(n_inputs: int, order: int) -> int:
    """Number of monomials of degree 1..order (order 2: ``n + n(n+1)/2``)."""
    return len(monomials(n_inputs, order))


def monomial_parity(terms: Sequence[tuple[int, ...]], parity: np.ndarray) -> np.ndarray:
    """Parity (+1 even, −1 odd) of each monomial, given each input's parity, shape ``(k,)``."""
    return np.array([np.prod([parity[i] for i in term]) for term in terms], dtype=np.int64)


def _apply(activation: str, z: torch.Tensor) -> torch.Tensor:
    if activation == "relu":
        return torch.relu(z)
    if activation == "tanh":
        return torch.tanh(z)
    return z


class Augmentation(nn.Module):
    """``m(x)``: the given monomials of ``x``, ``(B, n) -> (B, len(terms))``.

    ``terms`` must be grouped by nondecreasing degree (as :func:`monomials` lists them).
    """

    def __init__(self, n_inputs: int, terms: Sequence[tuple[int, ...]]) -> None:
        super().__init__()
        degrees = [len(t) for t in terms]
        if degrees != sorted(degrees):
            raise ValueError("augmentation terms must be grouped by degree")
        self.terms = [tuple(t) for t in terms]
        self.identity = self.terms == [(i,) for i in range(n_inputs)]
        self.indices: list[torch.Tensor] = []
        for degree in sorted(set(degrees)):
            block = [t for t in self.terms if len(t) == degree]
            self.indices.append(torch.tensor(block, dtype=torch.long).T.contiguous())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.identity:
            return x
        parts = []
        for index in self.indices:
            product = x.index_select(1, index[0])
            for row in index[1:]:
                product = product * x.index_select(1, row)
            parts.append(product)
        return parts[0] if len(parts) == 1 else torch.cat(parts, dim=1)


class PhyNLayer(nn.Module):
    """``y = K m(x) + a ⊙ act((M ⊙ W) m(x) + M_b ⊙ b)``.

    Args:
        n_inputs: width of ``x``.
        terms: the monomials ``m`` (see :func:`monomials`).
        n_outputs: width of ``y``.
        activation: one of :data:`ACTIVATIONS`.
        link_mask: ``M``, shape ``(n_outputs, len(terms))``, True where a link is kept.
        bias_mask: ``M_b``, shape ``(n_outputs,)``, True where a row has a bias.
        known: ``K``, shape ``(n_outputs, len(terms))``, or None for zero.
        trained_rows: ``a``, shape ``(n_outputs,)``, True where the trained branch is
            added.

    Monomials with no kept link and no known coefficient are not computed at all.
    """

    def __init__(
        self,
        n_inputs: int,
        terms: Sequence[tuple[int, ...]],
        n_outputs: int,
        activation: str,
        link_mask: np.ndarray,
        bias_mask: np.ndarray,
        known: np.ndarray | None,
        trained_rows: np.ndarray,
    ) -> None:
        super().__init__()
        if activation not in ACTIVATIONS:
            raise ValueError(f"activation {activation!r} is not one of {ACTIVATIONS}")
        link_mask = np.asarray(link_mask, dtype=bool) & np.asarray(trained_rows, bool)[:, None]
        bias_mask = np.asarray(bias_mask, dtype=bool) & np.asarray(trained_rows, bool)
        known = np.zeros(link_mask.shape) if known is None else np.asarray(known, dtype=float)
        used = link_mask.any(axis=0) | (known != 0).any(axis=0)
        self.activation = activation
        self.augment = Augmentation(n_inputs, [t for t, u in zip(terms, used, strict=True) if u])
        link_mask, known = link_mask[:, used], known[:, used]

        fan_in = np.maximum(link_mask.sum(axis=1, keepdims=True), 1)
        bound = torch.as_tensor(1.0 / np.sqrt(fan_in), dtype=torch.float32)
        mask = torch.as_tensor(link_mask, dtype=torch.float32)
        self.weight = nn.Parameter((torch.rand(mask.shape) * 2 - 1) * bound * mask)
        self.register_buffer("link_mask", None if link_mask.all() else mask)
        if bias_mask.any():
            b_mask = torch.as_tensor(bias_mask, dtype=torch.float32)
            self.bias = nn.Parameter((torch.rand(n_outputs) * 2 - 1) * bound[:, 0] * b_mask)
            self.register_buffer("bias_mask", None if bias_mask.all() else b_mask)
        else:
            self.bias = None
            self.bias_mask = None
        has_known = bool((known != 0).any())
        self.register_buffer("known", torch.as_tensor(known, dtype=torch.float32) if has_known else None)
        rows = np.asarray(trained_rows, dtype=bool)
        self.register_buffer(
            "trained_rows", None if rows.all() else torch.as_tensor(rows, dtype=torch.float32)
        )

    def effective_weight(self) -> torch.Tensor:
        """``M ⊙ W``, shape ``(n_outputs, len(kept terms))``."""
        return self.weight if self.link_mask is None else self.weight * self.link_mask

    def effective_bias(self) -> torch.Tensor | None:
        """``M_b ⊙ b``, shape ``(n_outputs,)``, or None."""
        if self.bias is None or self.bias_mask is None:
            return self.bias
        return self.bias * self.bias_mask

    def trained_parameter_count(self) -> int:
        """Weights and biases on links that are not cut."""
        links = self.weight.numel() if self.link_mask is None else int(self.link_mask.sum())
        if self.bias is None:
            return links
        return links + (self.bias.numel() if self.bias_mask is None else int(self.bias_mask.sum()))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        m = self.augment(x)
        y = _apply(self.activation, F.linear(m, self.effective_weight(), self.effective_bias()))
        if self.trained_rows is not None:
            y = y * self.trained_rows
        if self.known is not None:
            y = y + F.linear(m, self.known)
        return y


class PhyNetwork(nn.Module):
    """A cascade of :class:`PhyNLayer`; ``(B, n_inputs) -> (B, n_outputs)``."""

    def __init__(self, layers: Sequence[PhyNLayer]) -> None:
        super().__init__()
        self.layers = nn.ModuleList(layers)

    @property
    def output_activation(self) -> str:
        return self.layers[-1].activation

    def trained_parameter_count(self) -> int:
        return sum(layer.trained_parameter_count() for layer in self.layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for layer in self.layers:
            x = layer(x)
        return x


def phyn_network(
    n_inputs: int,
    n_outputs: int,
    hidden: Sequence[int],
    order: int,
    activation: str,
    output_activation: str,
    input_parity: np.ndarray | None = None,
    output_parity: int | None = None,
    known: np.ndarray | None = None,
) -> PhyNetwork:
    """A PhyN: first layer augmented to ``order``, then ``hidden`` widths, then the output.

    Args:
        n_inputs, n_outputs: widths of the input and the output.
        hidden: widths of the hidden layers' trained rows.
        order: augmentation order of the first layer (1: no augmentation).
        activation: hidden activation; ``output_activation``: the output layer's.
        input_parity: ``(n_inputs,)`` of ±1, each input's sign under the plant's
            symmetry (see below), or None for no symmetry edits.
        output_parity: +1 for an even function of the inputs, −1 for an odd one.
        known: ``K₁``, shape ``(n_outputs, augmentation_width(n_inputs, order))``, the
            known part over the first layer's monomials, or None.

    Symmetry edits, and why they are exact:

    * even output (+1): the first layer keeps only even monomials, so every first-layer
      row is an even function of the input, and any function of even functions is even:
      later layers, biases and activations are unrestricted. Nothing is lost: an even
      function of ``z`` is a function of the degree-2 monomials ``z zᵀ`` (they fix ``z``
      up to sign).
    * odd output (−1): every layer keeps only odd monomials of odd rows, has no bias
      (the constant is even) and uses an odd activation (:data:`ODD_ACTIVATIONS`); a
      composition of odd maps is odd. ReLU or a bias would break it, so they are refused.
    * ``known`` must respect the parity: its nonzero columns must be monomials of the
      output's parity.
    """
    terms = monomials(n_inputs, order)
    first_links = np.ones(len(terms), dtype=bool)
    odd = output_parity == -1
    if output_parity is not None:
        if input_parity is None:
            raise ValueError("output_parity needs input_parity")
        first_links = monomial_parity(terms, np.asarray(input_parity)) == output_parity
        if odd and not {activation, output_activation} <= set(ODD_ACTIVATIONS):
            raise ValueError(f"an odd network needs activations in {ODD_ACTIVATIONS}")
    has_known = known is not None and bool(np.any(known != 0))
    if has_known:
        known = np.asarray(known, dtype=float)
        if known.shape != (n_outputs, len(terms)):
            raise ValueError(f"known has shape {known.shape}, expected {(n_outputs, len(terms))}")
        if output_parity is not None and np.any(known[:, ~first_links] != 0):
            raise ValueError("known coefficients on monomials of the wrong parity")
    k = n_outputs if has_known else 0
    widths = [*hidden, n_outputs]
    layers = []
    in_width = n_inputs
    for t, width in enumerate(widths):
        last = t == len(widths) - 1
        layer_terms = terms if t == 0 else monomials(in_width, 1)
        out_width = width if last else k + width
        trained_rows = np.ones(out_width, dtype=bool)
        if not last:
            trained_rows[:k] = False
        links = np.zeros((out_width, len(layer_terms)), dtype=bool)
        layer_known = np.zeros((out_width, len(layer_terms)))
        if t == 0:
            links[:] = first_links
            if has_known:
                layer_known[:k] = known
        else:
            links[:, k:] = True
            layer_known[:k, :k] = np.eye(k)
        layers.append(
            PhyNLayer(
                in_width,
                layer_terms,
                out_width,
                output_activation if last else activation,
                link_mask=links,
                bias_mask=np.full(out_width, not odd),
                known=layer_known if has_known else None,
                trained_rows=trained_rows,
            )
        )
        in_width = out_width
    return PhyNetwork(layers)


def mlp_network(
    n_inputs: int, n_outputs: int, hidden: Sequence[int], activation: str, output_activation: str
) -> PhyNetwork:
    """A plain MLP (dense layers with biases): a PhyN with order 1 and no edits."""
    return phyn_network(n_inputs, n_outputs, hidden, 1, activation, output_activation)
