"""How a learning agent's networks start: the option ``initialisation``.

:class:`~agents.phyn.PhyNLayer` draws each layer's weights and biases from
U(±1/√fan_in) (torch's ``nn.Linear`` law, ``fan_in_uniform``); :func:`glorot_uniform_`
redraws them as Keras's ``Dense`` layers start (``glorot_uniform``), the authors'
TensorFlow networks' law (issue 32: with their raw inputs, what lets pure DRL learn in
their setting, docs/results/drl_differential.md).
"""

from __future__ import annotations

import torch

from agents.phyn import PhyNetwork

INITIALISATIONS = ("fan_in_uniform", "glorot_uniform")
"""How a network's initial weights are drawn: ``fan_in_uniform`` (each layer's weights
and biases from U(±1/√fan_in), torch's ``nn.Linear``, what
:class:`~agents.phyn.PhyNLayer` draws) or ``glorot_uniform`` (weights from
U(±√(6 / (fan_in + fan_out))) and zero biases, Keras's ``Dense`` default, as the
authors' TensorFlow networks start)."""


def glorot_uniform_(network: PhyNetwork, generator: torch.Generator | None = None) -> PhyNetwork:
    """Redraw ``network``'s layer weights in place from Glorot's uniform law and zero its
    biases (:data:`INITIALISATIONS`); returns ``network``.

    A layer's ``fan_in`` is the links a row keeps (its link mask's row sum, all inputs
    for a dense layer) and ``fan_out`` its width, so that a dense layer of shape
    ``(fan_out, fan_in)`` gets Keras's ``limit = √(6 / (fan_in + fan_out))``. Cut links
    stay 0.
    """
    with torch.no_grad():
        for layer in network.layers:
            weight = layer.weight
            mask = layer.link_mask if layer.link_mask is not None else torch.ones_like(weight)
            fan_in = mask.sum(dim=1, keepdim=True).clamp(min=1)
            limit = torch.sqrt(6.0 / (fan_in + weight.shape[0]))
            uniform = torch.rand(weight.shape, generator=generator) * 2 - 1
            weight.copy_(uniform * limit * mask)
            if layer.bias is not None:
                layer.bias.zero_()
    return network
