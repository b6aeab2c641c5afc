"""The plant's own nonlinear one-period step as a model to certify on.

A plant that declares a bound model of its step (a
:class:`~benchmark.plants.step_bounds.StepEnclosure`: the cart-pole's RK4 map,
:mod:`benchmark.plants.cartpole.step_bounds`) is certified on it
through :class:`PlantModel`, a :class:`~benchmark.safety.certify.StepModel`:

* ``forms``: the enclosure, a first-order Taylor model
  (:mod:`benchmark.taylor`) of ``s' = f(s, u, d)`` over the box of states, the
  action's interval over it and the disturbance box, is
  ``s' ∈ f₀ + J_s (s − ŝ) + J_u (u − û) + J_d d ± r``. It is affine in ``u``, so with
  the action between its two affine bounds ``Λᵀs + λ`` the next state lies in the hull of
  ``(J_s + J_u Λᵀ) s + f₀ − J_s ŝ − J_u û + J_u λ + J_d d`` over the action's and the
  disturbance's vertices, plus the remainder box ``±r`` (widened by the rounding of
  these sums, :data:`~benchmark.taylor.ROUNDING` of their magnitudes);
* ``screen``: the enclosure's own float step, vectorised, to rank candidate states;
* ``step``: the real plant (``reset(s)`` then ``step(u, d)``), which confirms every
  counterexample.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from benchmark.plants.step_bounds import StepEnclosure
from benchmark.safety.bounds import AffineBounds
from benchmark.safety.certify import action_vertices, vertices
from benchmark.taylor import ROUNDING

RealStep = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""The real plant's step: ``(state (n,), action (m,), disturbance (k,)) -> s' (n,)``."""


@dataclass(frozen=True)
class PlantModel:
    """The plant's step: bounded by ``enclosure``, confirmed by ``real_step`` (module
    docstring); ``disturbance`` is ``d̄`` ``(k,)``."""

    enclosure: StepEnclosure
    real_step: RealStep
    disturbance: np.ndarray
    name: str = "plant"

    @property
    def description(self) -> str:
        return self.enclosure.description

    def step(self, states: np.ndarray, actions: np.ndarray, disturbances: np.ndarray) -> np.ndarray:
        """The real plant's ``s'`` ``(N, n)``, one state at a time."""
        return np.array(
            [
                np.array(self.real_step(s, u, d), dtype=np.float64)
                for s, u, d in zip(states, actions, disturbances, strict=True)
            ]
        ).reshape(states.shape)

    def screen(
        self, states: np.ndarray, actions: np.ndarray, disturbances: np.ndarray
    ) -> np.ndarray:
        return self.enclosure.step(states, actions, disturbances)

    def forms(self, actions: AffineBounds) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(M, c, r)`` (module docstring): ``(N, V, n, n)``, ``(N, V, n)``, ``(N, n)``."""
        centre, half = actions.centre, actions.half
        n_boxes, n = centre.shape
        m, k = actions.width, len(self.disturbance)
        low, high = actions.interval()
        u_hat = (low + high) / 2
        u_half = np.maximum(high - u_hat, u_hat - low)
        inputs_centre = np.concatenate([centre, u_hat, np.zeros((n_boxes, k))], axis=1)
        inputs_half = np.concatenate(
            [half, u_half, np.broadcast_to(self.disturbance, (n_boxes, k))], axis=1
        )
        enclosed = self.enclosure.enclose(inputs_centre, inputs_half)
        f0 = np.stack([e.value for e in enclosed], axis=1)  # (N, n)
        J = np.stack([e.gradient for e in enclosed], axis=1)  # (N, n, n + m + k)
        remainder = np.stack([e.remainder for e in enclosed], axis=1)
        J_s, J_u, J_d = J[:, :, :n], J[:, :, n : n + m], J[:, :, n + m :]
        coef, off = action_vertices(actions)
        M = J_s[:, None] + np.einsum("bim,bjnm->bjin", J_u, coef)
        base = f0 - np.einsum("bin,bn->bi", J_s, centre) - np.einsum("bim,bm->bi", J_u, u_hat)
        c = base[:, None] + np.einsum("bim,bjm->bji", J_u, off)  # (N, 2^m, n)
        d = np.einsum("bik,vk->bvi", J_d, vertices(k) * self.disturbance)  # (N, 2^k, n)
        # the magnitudes of the terms summed into M s + c, for s in the box
        reach = np.abs(centre) + half
        action_reach = np.einsum("bjnm,bn->bjm", np.abs(coef), reach) + np.abs(off)
        scale = (
            np.abs(f0)
            + np.einsum("bin,bn->bi", np.abs(J_s), reach + np.abs(centre))
            + np.einsum("bim,bm->bi", np.abs(J_u), action_reach.max(1) + np.abs(u_hat))
            + np.abs(J_d) @ self.disturbance
        )
        M = np.repeat(M, d.shape[1], axis=1)
        c = (c[:, :, None, :] + d[:, None]).reshape(n_boxes, -1, n)
        remainder = remainder + ROUNDING * scale
        return M, c, np.where(np.isfinite(remainder), remainder, np.inf)
