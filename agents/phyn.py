"""Physics-knowledge-enhanced networks (PhyN, METHOD §1.3).

A PhyN layer maps an input ``x`` (shape ``(B, n)``) to ::

    y = K · m(x) + a ⊙ act((M ⊙ W) · m(x) + M_b ⊙ b)

* ``m(x)``: *input augmentation*, every monomial of ``x`` up to a given order, without
  repeats and without the constant (order 2 over n inputs: ``n + n(n+1)/2`` terms).
  The constant monomial's links are the bias ``b``.
* ``K``: the known coefficients, a fixed buffer (never trained).
* ``M``, ``M_b``: 0/1 masks that *cut links* the physics says are absent; ``W`` and
  ``b`` are trained, and a cut link's effective weight ``M ⊙ W`` is exactly zero (its
  gradient is zero, and it starts at zero).
* ``a``: *activation editing*: the activation acts only on the trained branch; rows
  that carry known values pass without it.

Cascade (:func:`phyn_network`). The first layer augments its input and computes the
known part ``K m(x)`` into knowledge rows (``a = 0``) beside its trained rows. Every
later layer ``t`` has the block weight ``[[K_p, 0], [0, M_t ⊙ W_t]]``: the block
identity ``K_p`` copies the knowledge rows unchanged, and every link from them into the
trained rows is cut. The output layer adds the knowledge rows to its trained branch, so
the network's output is exactly::

    y(x) = K m(x) + trained(x)

:class:`PhyNetwork` computes the two blocks separately (the identity blocks need no
arithmetic): the known part once from the first layer's monomials, the trained branch
through the :class:`PhyNLayer` cascade. Zeroing the trained branch leaves ``K m(x)``.
Later layers use order 1 (a linear map of the previous layer).

Symmetry edits (``input_parity``, ``output_parity``) cut links by parity under a sign
flip of the inputs; what they keep exact is stated in :func:`phyn_network`. An MLP
(:func:`mlp_network`) is the special case with order 1 and no edits.

Gradients. Training does not use autograd: :meth:`PhyNetwork.forward_cached` keeps
each layer's input and output, and :meth:`PhyNetwork.backward` applies the chain rule
layer by layer (for ``y = act(W z + b)`` with ``g = act'(·) ⊙ ∂L/∂y``:
``∂L/∂W = M ⊙ gᵀz``, ``∂L/∂b = M_b ⊙ Σ_rows g``, ``∂L/∂z = g (M ⊙ W)``), writing the
parameter gradients into each parameter's ``.grad``. On these small networks
autograd's bookkeeping costs several times the arithmetic. ``forward`` stays an
ordinary autograd function, and the tests check the two gradients agree.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence

import numpy as np
import torch
from torch import nn

ACTIVATIONS = ("relu", "tanh", "identity")
Product = tuple[int, int, int]
"""A matrix product ``(rows, inner, columns)``: ``rows × inner`` by ``inner × columns``,
``rows · inner · columns`` multiply-adds."""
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


def _identity(z: torch.Tensor) -> torch.Tensor:
    return z


def _relu_backward(y: torch.Tensor, grad_y: torch.Tensor) -> torch.Tensor:
    return torch.ops.aten.threshold_backward(grad_y, y, 0.0)


def _tanh_backward(y: torch.Tensor, grad_y: torch.Tensor) -> torch.Tensor:
    return torch.ops.aten.tanh_backward(grad_y, y)


def _identity_backward(y: torch.Tensor, grad_y: torch.Tensor) -> torch.Tensor:
    return grad_y


ACTIVATION_FORWARD: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {
    "relu": torch.relu_,
    "tanh": torch.tanh_,
    "identity": _identity,
}
"""Each activation, in place on its input."""
ACTIVATION_BACKWARD: dict[str, Callable[[torch.Tensor, torch.Tensor], torch.Tensor]] = {
    "relu": _relu_backward,
    "tanh": _tanh_backward,
    "identity": _identity_backward,
}
"""``∂L/∂z`` for ``y = act(z)`` from ``(y, ∂L/∂y)``: ``∂L/∂y ⊙ [y > 0]`` (ReLU),
``∂L/∂y ⊙ (1 − y²)`` (tanh). The ATen kernels autograd uses for these are several
times faster than the same formulas written with comparisons and products."""


def apply_activation(activation: str, z: np.ndarray) -> np.ndarray:
    """``activation`` (``relu``, ``tanh``, else the identity) of ``z`` in NumPy."""
    if activation == "relu":
        return np.maximum(z, 0.0)
    if activation == "tanh":
        return np.tanh(z)
    return z


class Augmentation(nn.Module):
    """``m(x)``: the given monomials of ``x``, ``(B, n) -> (B, len(terms))``.

    ``terms`` (index tuples, see :func:`monomials`) must be grouped by nondecreasing
    degree, as :func:`monomials` lists them.
    """

    def __init__(self, n_inputs: int, terms: Sequence[tuple[int, ...]]) -> None:
        super().__init__()
        self.terms = [tuple(t) for t in terms]
        degrees = [len(t) for t in self.terms]
        if degrees != sorted(degrees):
            raise ValueError("augmentation terms must be grouped by degree")
        self.factors: list[list[torch.Tensor] | None] = []
        for degree in sorted(set(degrees)):
            block = [t for t in self.terms if len(t) == degree]
            if block == [(i,) for i in range(n_inputs)]:
                self.factors.append(None)
                continue
            rows = np.array(block).T
            self.factors.append([torch.tensor(row.tolist(), dtype=torch.long) for row in rows])
        # The forward gathers every term's first factor at once, then multiplies in each
        # later factor r in place: the terms of degree > r are a suffix of the columns.
        self.passthrough = self.terms == [(i,) for i in range(n_inputs)]
        self.first_factors = torch.tensor([t[0] for t in self.terms], dtype=torch.long)
        self.later_factors = [
            (
                next(k for k, d in enumerate(degrees) if d > r),
                torch.tensor([t[r] for t in self.terms if len(t) > r], dtype=torch.long),
            )
            for r in range(1, max(degrees, default=1))
        ]
        self.numpy_first_factors = self.first_factors.numpy()
        self.numpy_later_factors = [(start, index.numpy()) for start, index in self.later_factors]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``m(x)``: each term the product of its factors, left to right (the products of
        :meth:`forward_numpy`); ``x`` itself when the terms are the inputs."""
        if self.passthrough:
            return x
        m = x.index_select(1, self.first_factors)
        for start, index in self.later_factors:
            m[:, start:].mul_(x.index_select(1, index))
        return m

    def backward(self, x: torch.Tensor, grad_m: torch.Tensor) -> torch.Tensor:
        """``∂L/∂x`` ``(B, n)`` from the input ``x`` and ``∂L/∂m(x)`` ``(B, len(terms))``.

        A monomial ``x_{f_1} ⋯ x_{f_k}`` sends its gradient times the product of the
        other factors to each factor ``f_r`` (repeated factors are counted once each).
        """
        grad_x = torch.zeros_like(x)
        start = 0
        for factors in self.factors:
            if factors is None:
                width = x.shape[1]
                grad_x += grad_m[:, start : start + width]
                start += width
                continue
            width = len(factors[0])
            block = grad_m[:, start : start + width]
            columns = [x.index_select(1, index) for index in factors]
            for r, index in enumerate(factors):
                partial = block
                for other, column in enumerate(columns):
                    if other != r:
                        partial = partial * column
                grad_x.index_add_(1, index, partial)
            start += width
        return grad_x

    def forward_numpy(self, x: np.ndarray) -> np.ndarray:
        """:meth:`forward` on a numpy array ``(..., n)``."""
        if self.passthrough:
            return x
        m = x[..., self.numpy_first_factors]
        for start, index in self.numpy_later_factors:
            m[..., start:] *= x[..., index]
        return m


class LayerKernel:
    """The arithmetic of one :class:`PhyNLayer`, over its tensors read once.

    ``nn.Module`` attribute lookups cost about a microsecond each, several per layer
    call, as much as a small layer's arithmetic; a kernel holds plain references to the
    layer's parameters (whose objects stay the same through optimiser steps,
    ``load_state_dict`` and :func:`agents.ddpg.flatten_parameters`) and masks.
    """

    def __init__(
        self,
        weight: nn.Parameter,
        link_mask: torch.Tensor | None,
        bias: nn.Parameter | None,
        bias_mask: torch.Tensor | None,
        activation: str,
    ) -> None:
        self.weight, self.link_mask = weight, link_mask
        self.bias, self.bias_mask = bias, bias_mask
        self.activation = activation
        self._activate = ACTIVATION_FORWARD[activation]
        self._activate_backward = ACTIVATION_BACKWARD[activation]

    def effective_weight(self) -> torch.Tensor:
        """``M ⊙ W``, shape ``(n_outputs, n_inputs)``."""
        return self.weight if self.link_mask is None else self.weight * self.link_mask

    def effective_bias(self) -> torch.Tensor | None:
        """``M_b ⊙ b``, shape ``(n_outputs,)``, or None."""
        if self.bias is None or self.bias_mask is None:
            return self.bias
        return self.bias * self.bias_mask

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        """``act((M ⊙ W) z + M_b ⊙ b)``, ``(B, n) -> (B, k)``."""
        # linear(z, W, b) is addmm(b, z, Wᵀ) (z @ Wᵀ without a bias), the transpose taken
        # in C++ rather than by a Python call.
        return self._activate(
            torch.nn.functional.linear(z, self.effective_weight(), self.effective_bias())
        )

    def backward(
        self,
        z: torch.Tensor,
        y: torch.Tensor,
        grad_y: torch.Tensor,
        parameter_grads: bool,
        input_grad: bool,
    ) -> torch.Tensor | None:
        """Back-propagate ``∂L/∂y`` ``(B, k)`` through ``y = forward(z)``.

        With ``parameter_grads``, ``∂L/∂W`` and ``∂L/∂b`` (zero on cut links) are
        written into ``weight.grad`` and ``bias.grad``, which must exist. Returns
        ``∂L/∂z`` ``(B, n)`` if ``input_grad``, else None.
        """
        g = self._activate_backward(y, grad_y)
        if parameter_grads:
            weight_grad = torch.mm(g.t(), z, out=self.weight.grad)
            if self.link_mask is not None:
                weight_grad.mul_(self.link_mask)
            if self.bias is not None:
                bias_grad = torch.sum(g, 0, out=self.bias.grad)
                if self.bias_mask is not None:
                    bias_grad.mul_(self.bias_mask)
        return torch.mm(g, self.effective_weight()) if input_grad else None


class PhyNLayer(nn.Module):
    """The trained branch of one layer: ``act((M ⊙ W) z + M_b ⊙ b)``, ``(B, n) -> (B, k)``.

    Args:
        n_inputs, n_outputs: widths of ``z`` and of the output.
        activation: one of :data:`ACTIVATIONS`.
        link_mask: ``M``, shape ``(n_outputs, n_inputs)``, True where a link is kept.
        bias_mask: ``M_b``, shape ``(n_outputs,)``, True where a row has a bias.
        generator: torch generator for the initial weights.

    Initial weights are uniform in ``±1/sqrt(fan-in)`` over the kept links; a cut
    link's weight starts at zero and its effective weight ``M ⊙ W`` is zero always.
    """

    def __init__(
        self,
        n_inputs: int,
        n_outputs: int,
        activation: str,
        link_mask: np.ndarray,
        bias_mask: np.ndarray,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__()
        if activation not in ACTIVATIONS:
            raise ValueError(f"activation {activation!r} is not one of {ACTIVATIONS}")
        link_mask = np.asarray(link_mask, dtype=bool)
        bias_mask = np.asarray(bias_mask, dtype=bool)
        if link_mask.shape != (n_outputs, n_inputs) or bias_mask.shape != (n_outputs,):
            raise ValueError("mask shapes do not match the layer")
        self.activation = activation
        fan_in = np.maximum(link_mask.sum(axis=1, keepdims=True), 1)
        bound = torch.as_tensor(1.0 / np.sqrt(fan_in), dtype=torch.float32)
        mask = torch.as_tensor(link_mask.copy(), dtype=torch.float32)
        uniform = torch.rand(mask.shape, generator=generator) * 2 - 1
        self.weight = nn.Parameter(uniform * bound * mask)
        self.register_buffer("link_mask", None if link_mask.all() else mask)
        b_mask = torch.as_tensor(bias_mask, dtype=torch.float32)
        uniform = torch.rand(n_outputs, generator=generator) * 2 - 1
        has_bias = bool(bias_mask.any())
        self.bias = nn.Parameter(uniform * bound[:, 0] * b_mask) if has_bias else None
        self.register_buffer("bias_mask", None if bias_mask.all() or not has_bias else b_mask)

    def kernel(self) -> LayerKernel:
        """The layer's arithmetic over its current tensors (see :class:`LayerKernel`)."""
        return LayerKernel(self.weight, self.link_mask, self.bias, self.bias_mask, self.activation)

    def effective_weight(self) -> torch.Tensor:
        """``M ⊙ W``, shape ``(n_outputs, n_inputs)``."""
        return self.kernel().effective_weight()

    def trained_parameter_count(self) -> int:
        """Weights and biases on links that are not cut."""
        links = self.weight.numel() if self.link_mask is None else int(self.link_mask.sum())
        if self.bias is None:
            return links
        return links + (self.bias.numel() if self.bias_mask is None else int(self.bias_mask.sum()))

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        return self.kernel().forward(z)


class PhyNetwork(nn.Module):
    """``y(x) = K m(x) + trained(m(x))``, ``(B, n_inputs) -> (B, n_outputs)``.

    ``m`` is the first layer's augmentation, ``K`` the known part (a buffer), and
    ``trained`` the cascade of :class:`PhyNLayer` (see the module docstring for why this
    is the cascade with the block matrices ``K_p``).
    """

    def __init__(
        self, augment: Augmentation, known: np.ndarray | None, layers: Sequence[PhyNLayer]
    ) -> None:
        super().__init__()
        self.augment = augment
        self.layers = nn.ModuleList(layers)
        has_known = known is not None and bool(np.any(known != 0))
        self.register_buffer(
            "known", torch.as_tensor(known, dtype=torch.float32) if has_known else None
        )
        self._plan: tuple[list[LayerKernel], torch.Tensor | None] | None = None

    def _apply(
        self, fn: Callable[[torch.Tensor], torch.Tensor], recurse: bool = True
    ) -> PhyNetwork:
        # Conversions (.double(), .to()) replace the buffers the plan holds.
        self._plan = None
        return super()._apply(fn, recurse)

    def plan(self) -> tuple[list[LayerKernel], torch.Tensor | None]:
        """The layers' kernels and the known part ``K`` (or None), read once and kept
        until a dtype or device conversion (see :class:`LayerKernel`)."""
        if self._plan is None:
            self._plan = ([layer.kernel() for layer in self.layers], self.known)
        return self._plan

    @property
    def terms(self) -> list[tuple[int, ...]]:
        """The monomials the first layer computes (:func:`monomials` order, without
        those whose every link is cut)."""
        return self.augment.terms

    @property
    def output_activation(self) -> str:
        return self.layers[-1].activation

    def trained_parameter_count(self) -> int:
        return sum(layer.trained_parameter_count() for layer in self.layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.forward_cached(x)[0]

    def forward_cached(self, x: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """:meth:`forward` ``(B, n_inputs) -> (B, n_outputs)``, and what
        :meth:`backward` needs: ``[x, m(x), layer 1 output, …, trained output]``."""
        kernels, known = self.plan()
        m = self.augment.forward(x)
        cache = [x, m]
        for kernel in kernels:
            cache.append(kernel.forward(cache[-1]))
        y = cache[-1]
        return (y if known is None else torch.addmm(y, m, known.t())), cache

    def backward(
        self,
        cache: list[torch.Tensor],
        grad_y: torch.Tensor,
        parameter_grads: bool = True,
        input_grad: bool = False,
    ) -> torch.Tensor | None:
        """Back-propagate ``∂L/∂y`` ``(B, n_outputs)`` through the forward that made
        ``cache`` (:meth:`forward_cached`).

        With ``parameter_grads``, every parameter's gradient is written (not added)
        into its ``.grad``. Returns ``∂L/∂x`` ``(B, n_inputs)`` if ``input_grad``.
        """
        kernels, known = self.plan()
        x, inputs, outputs = cache[0], cache[1:-1], cache[2:]
        g = grad_y
        for t in range(len(kernels) - 1, -1, -1):
            g = kernels[t].backward(inputs[t], outputs[t], g, parameter_grads, input_grad or t > 0)
        if not input_grad:
            return None
        if known is not None:
            g = torch.addmm(g, grad_y, known)
        return self.augment.backward(x, g)

    def forward_products(self, batch: int) -> list[Product]:
        """The matrix products of :meth:`forward_cached` on ``batch`` rows, one
        ``(rows, inner, columns)`` each: every layer's, then the known part's."""
        products = [(batch, layer.weight.shape[1], layer.weight.shape[0]) for layer in self.layers]
        if self.known is not None:
            products.append((batch, self.known.shape[1], self.known.shape[0]))
        return products

    def backward_products(
        self, batch: int, parameter_grads: bool = True, input_grad: bool = False
    ) -> list[Product]:
        """The matrix products of :meth:`backward` with these arguments on ``batch`` rows:
        per layer from the last, the weight gradient ``gᵀz`` (with ``parameter_grads``)
        and the input gradient ``g (M ⊙ W)`` (for every layer but the first unless
        ``input_grad``), then the known part's input gradient."""
        products: list[Product] = []
        for t in range(len(self.layers) - 1, -1, -1):
            n_outputs, n_inputs = self.layers[t].weight.shape
            if parameter_grads:
                products.append((n_outputs, batch, n_inputs))
            if input_grad or t > 0:
                products.append((batch, n_outputs, n_inputs))
        if input_grad and self.known is not None:
            products.append((batch, self.known.shape[0], self.known.shape[1]))
        return products

    def numpy_forward(self) -> Callable[[np.ndarray], np.ndarray]:
        """:meth:`forward` as a numpy function of ``(..., n_inputs)`` float32 arrays.

        It reads the parameters through numpy views of their storage, so it follows
        in-place updates (optimiser steps, ``load_state_dict``) and must be made again
        if a parameter's storage is replaced. Acting on one observation this way avoids
        torch's per-operation overhead.
        """
        known = None if self.known is None else self.known.numpy().T
        layers = []
        for layer in self.layers:
            mask = None if layer.link_mask is None else layer.link_mask.numpy()
            bias = None if layer.bias is None else layer.bias.detach().numpy()
            bias_mask = None if layer.bias_mask is None else layer.bias_mask.numpy()
            layers.append((layer.weight.detach().numpy(), mask, bias, bias_mask, layer.activation))

        def forward(x: np.ndarray) -> np.ndarray:
            m = self.augment.forward_numpy(x)
            y = m
            for weight, mask, bias, bias_mask, activation in layers:
                y = y @ (weight if mask is None else weight * mask).T
                if bias is not None:
                    y = y + (bias if bias_mask is None else bias * bias_mask)
                y = apply_activation(activation, y)
            return y if known is None else y + m @ known

        return forward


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
    link_mask: np.ndarray | None = None,
    generator: torch.Generator | None = None,
) -> PhyNetwork:
    """A PhyN: first layer augmented to ``order``, then ``hidden`` widths, then the output.

    Args:
        n_inputs, n_outputs: widths of the input and the output.
        hidden: widths of the hidden layers.
        order: augmentation order of the first layer (1: no augmentation).
        activation: hidden activation; ``output_activation``: the output layer's.
        input_parity: ``(n_inputs,)`` of ±1, each input's sign under the plant's
            symmetry (see below), or None for no symmetry edits.
        output_parity: +1 for an even function of the inputs, −1 for an odd one.
        known: ``K``, shape ``(n_outputs, augmentation_width(n_inputs, order))``, the
            known part over the first layer's monomials, or None.
        link_mask: the first layer's ``M`` over all its monomials, shape
            ``(first width, augmentation_width(n_inputs, order))``, True where a link
            is kept (combined with the symmetry cuts), or None.
        generator: torch generator for the initial weights.

    Symmetry edits, and why they are exact:

    * even output (+1): the first layer keeps only even monomials, so every first-layer
      row is an even function of the input, and any function of even functions is even:
      later layers, biases and activations are unrestricted. Nothing is lost: an even
      function of ``z`` is a function of the degree-2 monomials ``z zᵀ`` (they fix ``z``
      up to sign).
    * odd output (−1): every layer keeps only odd monomials of odd rows, has no bias
      (the constant is even) and uses an odd activation (:data:`ODD_ACTIVATIONS`); a
      composition of odd maps is odd. ReLU or a bias would break it, so they are refused.
      Width still buys any odd function: sums of ``tanh(w·z)`` without bias are dense in
      the odd continuous functions (every odd Taylor coefficient of tanh is nonzero).
    * ``known`` must respect the parity: its nonzero columns must be monomials of the
      output's parity.

    A monomial whose every link is cut and that has no known coefficient is not
    computed (its links would carry zero anyway).
    """
    terms = monomials(n_inputs, order)
    widths = [*hidden, n_outputs]
    links = np.ones((widths[0], len(terms)), dtype=bool)
    if link_mask is not None:
        links &= np.asarray(link_mask, dtype=bool)
    odd = output_parity == -1
    if output_parity is not None:
        if input_parity is None:
            raise ValueError("output_parity needs input_parity")
        links &= monomial_parity(terms, np.asarray(input_parity)) == output_parity
        if odd and not {activation, output_activation} <= set(ODD_ACTIVATIONS):
            raise ValueError(f"an odd network needs activations in {ODD_ACTIVATIONS}")
    used = links.any(axis=0)
    if known is not None:
        known = np.asarray(known, dtype=float)
        if known.shape != (n_outputs, len(terms)):
            raise ValueError(f"known has shape {known.shape}, expected {(n_outputs, len(terms))}")
        if output_parity is not None:
            parity = monomial_parity(terms, np.asarray(input_parity))
            if np.any(known[:, parity != output_parity] != 0):
                raise ValueError("known coefficients on monomials of the wrong parity")
        used |= (known != 0).any(axis=0)
        known = known[:, used]
    layers = []
    in_width, layer_links = int(used.sum()), links[:, used]
    for t, width in enumerate(widths):
        last = t == len(widths) - 1
        layers.append(
            PhyNLayer(
                in_width,
                width,
                output_activation if last else activation,
                link_mask=layer_links,
                bias_mask=np.full(width, not odd),
                generator=generator,
            )
        )
        in_width = width
        if not last:
            layer_links = np.ones((widths[t + 1], width), dtype=bool)
    augment = Augmentation(n_inputs, [term for term, u in zip(terms, used, strict=True) if u])
    return PhyNetwork(augment, known, layers)


def mlp_network(
    n_inputs: int,
    n_outputs: int,
    hidden: Sequence[int],
    activation: str,
    output_activation: str,
    generator: torch.Generator | None = None,
) -> PhyNetwork:
    """A plain MLP (dense layers with biases): a PhyN with order 1 and no edits."""
    return phyn_network(
        n_inputs, n_outputs, hidden, 1, activation, output_activation, generator=generator
    )
