"""Certified one-step invariance of the envelope Ω = {s : sᵀPs ≤ 1}, by branch and bound.

The property: for every state ``s ∈ Ω`` and every disturbance ``d`` in its box
``|d_i| ≤ d̄_i``, the next state ``s' = f(s, u(s), d)`` lies in Ω, where ``u`` is the
agent's deterministic action (:mod:`agents.action_maps`) and ``f`` the design's
linear model ``s' = A s + B u + E d``; ``E`` is the plant's own one-period response to
each disturbance input about the set point (central differences,
:func:`benchmark.run.certification.disturbance_map`). Any :class:`StepModel` can be
certified on: the plant's own nonlinear step is one
(:class:`benchmark.safety.plant_model.PlantModel`, the cart-pole's RK4 map).

Branch and bound (:func:`certify`). The boxes start as Ω's bounding box
``|s_i| ≤ sqrt((P⁻¹)_ii)``. A box is dropped when it misses Ω
(``cᵀPc − 2 Σ|Pc|_i h_i > 1`` bounds ``sᵀPs`` from below on the box of centre ``c``,
half-widths ``h``). Otherwise the action is bounded by two affine functions of ``s``
over the box, and the model turns them into quadratic forms ``‖M_v s + c_v‖²_P``, one
per vertex ``v`` of the choices left (each action at its lower or upper bound, each
disturbance at ±d̄): ``s'ᵀPs'`` is convex in those, so its maximum is at a vertex; a
nonlinear model adds a remainder box ``s' + r``, ``|r_i| ≤ r̄_i``, taken in by the
triangle inequality ``‖y + r‖_P ≤ ‖y‖_P + max_corner ‖r̄ ⊙ σ‖_P``
(:func:`with_remainder`). Each form's maximum over ``box ∩ Ω`` is bounded
(:func:`level_bound`) by the smaller of

* its maximum over the box's corners (the maximum of a convex function over the box);
* for every ``μ ≥ 0``, ``max_box [q(s) − μ(sᵀPs − 1)]`` (a Lagrangian relaxation of
  ``s ∈ Ω``, the S-procedure, Yakubovich 1971), bounded as
  ``g(c) + Σ|∇g(c)_i| h_i + min(Σ⁺|G_ij| h_i h_j, (σ² − μ)⁺ max_corner δᵀPδ)`` with
  ``G = MᵀPM − μP`` and ``σ²`` the largest eigenvalue of ``MᵀPM`` relative to ``P``;
  the bound is piecewise linear and convex in ``μ`` on each branch, so it is minimised
  exactly at its break points.

The box is ``certified`` when that bound is at most ``1``; ``falsified`` when a concrete
state of ``box ∩ Ω`` (its centre, and the points of the segments from it to the corners
where they leave Ω), screened through the model's equations with each disturbance
vertex, gives ``s'ᵀPs' > 1`` and the worst of them, stepped through the real model
(``StepModel.step``), confirms it; else it is split in two across its widest side (relative to Ω's
extent) until ``max_depth`` splits, and is ``undecided`` beyond. Boxes are processed
breadth first; a time budget that runs out leaves the rest ``undecided`` and the
certificate ``partial``.

Volume shares (:func:`omega_volume`). Each final box's volume inside Ω is bounded below
and above by splitting it geometrically: a sub-box whose corners all lie in Ω is inside
(Ω is convex), one the lower bound above puts outside is outside, the rest count only
in the upper bound. With ``V = vol(Ω) = π^{n/2} / Γ(n/2 + 1) / sqrt(det P)`` exact, the
certified share lies in ``[max(lo_c, V − hi_f − hi_u), min(hi_c, V − lo_f − lo_u)] / V``
and likewise the others; ``certified_share`` is the lower end (every certified box is
proven, including those of a partial certificate). ``falsified_share`` is the volume of
the boxes that hold a counterexample, not the measure of the states that leave.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from benchmark.safety.bounds import AffineBounds


class Policy(Protocol):
    """A deterministic action map ``u(s)`` with sound affine bounds over boxes (the
    agents' own: :class:`agents.action_maps.Policy`)."""

    def actions(self, states: np.ndarray) -> np.ndarray:
        """``u(s)``, ``(N, n) -> (N, m)``."""
        ...

    def action_bounds(self, centre: np.ndarray, half: np.ndarray) -> AffineBounds:
        """Affine lower and upper bounds of ``u`` over the boxes ``centre ± half``."""
        ...


CERTIFIED, FALSIFIED, UNDECIDED = "certified", "falsified", "undecided"
STATUSES = (CERTIFIED, FALSIFIED, UNDECIDED)
MAX_DEPTH = 64
"""Splits of one box at most (16 per side for 4 states) before it is left undecided."""
FALSIFIED_DEPTH = 16
"""Splits of a box that holds a counterexample, to locate the states that leave Ω (4 per
side for 4 states: boxes of 1/16 of Ω's extent); its parts may be certified."""
BATCH = 2048
"""Boxes bounded at once."""
MAX_COUNTEREXAMPLES = 20
"""Counterexamples kept in a certificate (the worst ones); all are counted."""
VOLUME_LEVELS = 2
"""Geometric splits (into 2ⁿ) of a box that meets Ω's boundary, for its volume bounds."""
VOLUME_CHUNK = 4096
"""Boxes split at once for their volume bounds."""


class StepModel(Protocol):
    """A one-step model ``s' = f(s, u, d)`` and its bound over boxes."""

    name: str
    disturbance: np.ndarray
    """``d̄`` ``(k,)``: the disturbance box ``|d_i| ≤ d̄_i``."""

    @property
    def description(self) -> str:
        """What the model is, for the certificate."""
        ...

    def step(self, states: np.ndarray, actions: np.ndarray, disturbances: np.ndarray) -> np.ndarray:
        """The real model's ``s'`` ``(N, n)`` of states ``(N, n)``, actions ``(N, m)``,
        disturbances ``(N, k)``: what confirms a counterexample."""

    def screen(
        self, states: np.ndarray, actions: np.ndarray, disturbances: np.ndarray
    ) -> np.ndarray:
        """``s'`` as :meth:`step`, vectorised, from the model's equations: what ranks the
        candidate counterexamples."""

    def forms(self, actions: AffineBounds) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(M, c, r̄)``, ``(N, V, n, n)``, ``(N, V, n)`` and ``(N, n)``: for every ``s`` of
        box ``b``, every action within ``actions``' bounds and disturbance in its box,
        ``s' = y + r`` with ``y`` in the convex hull of ``{M[b, v] s + c[b, v]}`` and
        ``|r| ≤ r̄[b]``."""


def vertices(k: int) -> np.ndarray:
    """The ``2^k`` sign vectors ``(2^k, k)``."""
    return np.array(list(itertools.product((-1.0, 1.0), repeat=k))).reshape(-1, k)


@dataclass(frozen=True)
class LinearModel:
    """``s' = A s + B u + E d``, ``|d| ≤ disturbance``."""

    A: np.ndarray
    B: np.ndarray
    E: np.ndarray
    disturbance: np.ndarray
    name: str = "linear"

    @property
    def description(self) -> str:
        return "the design's linear model s' = A s + B u + E d"

    def step(self, states: np.ndarray, actions: np.ndarray, disturbances: np.ndarray) -> np.ndarray:
        return states @ self.A.T + actions @ self.B.T + disturbances @ self.E.T

    def screen(
        self, states: np.ndarray, actions: np.ndarray, disturbances: np.ndarray
    ) -> np.ndarray:
        return self.step(states, actions, disturbances)

    def forms(self, actions: AffineBounds) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per action vertex ``j`` (each action at its affine lower or upper bound) and
        disturbance vertex: ``M = A + B Λ_jᵀ``, ``c = B λ_j + E d``; no remainder."""
        coef, off = action_vertices(actions)
        M = self.A[None, None] + np.einsum("im,bjnm->bjin", self.B, coef)
        c = off @ self.B.T  # (N, 2^m, n)
        d = vertices(len(self.disturbance)) * self.disturbance @ self.E.T  # (2^k, n)
        n_boxes, n = len(c), self.A.shape[0]
        M = np.repeat(M, len(d), axis=1)
        c = (c[:, :, None, :] + d[None, None]).reshape(n_boxes, -1, n)
        return M, c, np.zeros((n_boxes, n))


def action_vertices(actions: AffineBounds) -> tuple[np.ndarray, np.ndarray]:
    """``(Λ, λ)`` ``(N, 2^m, n, m)`` and ``(N, 2^m, m)``: the ``2^m`` affine maps that take
    each action at its lower or upper affine bound."""
    choices = vertices(actions.width) > 0  # (2^m, m): True takes the upper bound
    coef = np.where(
        choices[None, :, None, :],
        actions.upper_coef[:, None, :, :],
        actions.lower_coef[:, None, :, :],
    )
    off = np.where(choices[None], actions.upper_off[:, None], actions.lower_off[:, None])
    return coef, off


def level_bound(
    M: np.ndarray, c: np.ndarray, centre: np.ndarray, half: np.ndarray, P: np.ndarray
) -> np.ndarray:
    """An upper bound ``(N,)`` of ``max_v max_{s ∈ box ∩ Ω} ‖M_v s + c_v‖²_P`` (module
    docstring: the corners' maximum, and the S-procedure bound minimised over ``μ``)."""
    n_boxes, n_forms, n = c.shape
    signs = vertices(n)
    corners = centre[:, None, :] + signs[None] * half[:, None, :]  # (N, K, n)
    y = corners[:, None] @ np.swapaxes(M, -1, -2) + c[:, :, None, :]  # (N, V, K, n)
    corner_max = ((y @ P) * y).sum(-1).max(axis=2)
    PM = P @ M
    Q = np.swapaxes(M, -1, -2) @ PM
    y0 = (M @ centre[:, None, :, None])[..., 0] + c
    g0 = ((y0 @ P) * y0).sum(-1)
    grad_q = 2 * (y0[..., None, :] @ PM)[..., 0, :]
    pc = centre @ P
    r0 = (pc * centre).sum(1) - 1.0
    inv_root = np.linalg.inv(np.linalg.cholesky(P))
    whitened = inv_root @ Q @ inv_root.T
    sigma2 = np.linalg.eigvalsh((whitened + np.swapaxes(whitened, -1, -2)) / 2)[..., -1]
    delta = signs[None] * half[:, None, :]
    rho2 = levels(delta, P).max(axis=1)
    iu = np.triu_indices(n)
    with np.errstate(divide="ignore", invalid="ignore"):
        from_grad = grad_q / (2 * pc[:, None, :])
        from_quad = Q[:, :, iu[0], iu[1]] / P[iu]
    candidates = np.concatenate(
        [np.zeros((n_boxes, n_forms, 1)), sigma2[..., None], from_grad, from_quad], axis=2
    )
    candidates = np.where(np.isfinite(candidates) & (candidates > 0), candidates, 0.0)
    mu = candidates[..., None]  # (N, V, C, 1)
    gradient = grad_q[:, :, None, :] - 2 * mu * pc[:, None, None, :]
    linear = (np.abs(gradient) * half[:, None, None, :]).sum(-1)
    G = Q[:, :, None] - mu[..., None] * P
    hh = half[:, :, None] * half[:, None, :]
    diagonal = np.eye(n, dtype=bool)
    entrywise = np.where(diagonal, np.maximum(G, 0.0), np.abs(G)) * hh[:, None, None]
    quad = np.minimum(
        entrywise.sum((-1, -2)),
        np.maximum(sigma2[..., None] - mu[..., 0], 0.0) * rho2[:, None, None],
    )
    lagrangian = (g0[..., None] - mu[..., 0] * r0[:, None, None] + linear + quad).min(axis=2)
    return np.minimum(corner_max, lagrangian).max(axis=1)


def with_remainder(bound: np.ndarray, remainder: np.ndarray, P: np.ndarray) -> np.ndarray:
    """``(sqrt(bound) + ρ)²`` ``(N,)``, ``ρ = max_σ ‖r̄ ⊙ σ‖_P`` over the corners of each
    remainder box ``r̄`` ``(N, n)`` (the triangle inequality); ``bound`` where ``r̄ = 0``,
    infinite where it is not finite."""
    rho = np.sqrt(levels(vertices(remainder.shape[1])[None] * remainder[:, None, :], P).max(1))
    widened = np.where(rho > 0, (np.sqrt(np.maximum(bound, 0.0)) + rho) ** 2, bound)
    return np.where(np.isfinite(rho), widened, np.inf)


def level_lower(centre: np.ndarray, half: np.ndarray, P: np.ndarray) -> np.ndarray:
    """A lower bound ``(N,)`` of ``min sᵀPs`` over each box: ``cᵀPc − 2 Σ|Pc|_i h_i``."""
    pc = centre @ P
    return (pc * centre).sum(1) - 2 * (np.abs(pc) * half).sum(1)


def level_upper(centre: np.ndarray, half: np.ndarray, P: np.ndarray) -> np.ndarray:
    """``max sᵀPs`` over each box ``(N,)``: the largest over its corners ``c + σ ⊙ h``
    (convex), each ``cᵀPc + 2 σᵀ(h ⊙ Pc) + Σ_ij σ_i σ_j h_i h_j P_ij``, as two matrix
    products over the sign vectors ``σ`` (the corners' own levels to rounding)."""
    n = centre.shape[1]
    signs = vertices(n)
    pairs = (signs[:, :, None] * signs[:, None, :]).reshape(len(signs), n * n)
    pc = centre @ P
    spread = (half[:, :, None] * half[:, None, :] * P).reshape(len(centre), n * n)
    corners = 2 * (half * pc) @ signs.T + spread @ pairs.T
    return (pc * centre).sum(1) + corners.max(axis=1)


def levels(states: np.ndarray, P: np.ndarray) -> np.ndarray:
    """``sᵀPs`` ``(...)`` of states ``(..., n)``."""
    return ((states @ P) * states).sum(-1)


def omega_volume(
    centre: np.ndarray, half: np.ndarray, P: np.ndarray, depth: int = VOLUME_LEVELS
) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds ``(N,)`` of each box's volume inside Ω (module docstring)."""
    n = centre.shape[1]
    if len(centre) > VOLUME_CHUNK:
        parts = [
            omega_volume(centre[k : k + VOLUME_CHUNK], half[k : k + VOLUME_CHUNK], P, depth)
            for k in range(0, len(centre), VOLUME_CHUNK)
        ]
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
    volume = np.prod(2 * half, axis=1)
    inside = level_upper(centre, half, P) <= 1.0
    outside = level_lower(centre, half, P) > 1.0
    low = np.where(inside, volume, 0.0)
    high = np.where(outside, 0.0, volume)
    edge = np.flatnonzero(~inside & ~outside)
    if depth == 0 or not len(edge):
        return low, high
    signs = vertices(n)
    sub_half = np.repeat(half[edge] / 2, len(signs), axis=0)
    sub_centre = (centre[edge][:, None, :] + signs[None] * half[edge][:, None, :] / 2).reshape(
        -1, n
    )
    sub_low, sub_high = omega_volume(sub_centre, sub_half, P, depth - 1)
    low[edge] = sub_low.reshape(len(edge), -1).sum(1)
    high[edge] = sub_high.reshape(len(edge), -1).sum(1)
    return low, high


def omega_volume_exact(P: np.ndarray) -> float:
    """``vol(Ω)``: the unit ball's volume ``π^{n/2} / Γ(n/2 + 1)`` over ``sqrt(det P)``."""
    n = len(P)
    return math.pi ** (n / 2) / math.gamma(n / 2 + 1) / math.sqrt(float(np.linalg.det(P)))


@dataclass
class Counterexample:
    """A state of Ω whose next state leaves it."""

    state: np.ndarray
    action: np.ndarray
    disturbance: np.ndarray
    next_state: np.ndarray
    level: float

    def to_json(self) -> dict[str, Any]:
        return {
            "state": self.state.tolist(),
            "action": self.action.tolist(),
            "disturbance": self.disturbance.tolist(),
            "next_state": self.next_state.tolist(),
            "next_level": self.level,
        }


@dataclass
class Result:
    """What :func:`certify` found.

    Attributes:
        boxes: final boxes by status: ``(centre, half)`` arrays ``(k, n)``.
        counterexamples: the worst counterexamples found (at most
            :data:`MAX_COUNTEREXAMPLES`), by decreasing ``s'ᵀPs'``, including those of
            boxes that a budget running out left undecided before they were split to
            ``falsified_depth``.
        counterexample_count: the final falsified boxes (one counterexample each).
        explored: boxes bounded.
        partial: the time budget ran out before every box was decided or split to
            ``max_depth``.
        seconds: wall time.
        nonfinite_boxes: boxes left undecided because the action's bounds (or the
            model's forms) over them were not finite: a numerical failure, counted.
    """

    boxes: dict[str, tuple[np.ndarray, np.ndarray]]
    counterexamples: list[Counterexample]
    counterexample_count: int
    explored: int
    partial: bool
    seconds: float
    nonfinite_boxes: int = 0
    shares: dict[str, dict[str, float]] = field(default_factory=dict)

    @property
    def status(self) -> str:
        """``falsified`` with a counterexample; else ``partial`` if the budget ran out;
        ``certified`` where every box is; else ``undecided``."""
        if self.counterexample_count or self.counterexamples:
            return FALSIFIED
        if self.partial:
            return "partial"
        return CERTIFIED if not len(self.boxes[UNDECIDED][0]) else UNDECIDED


def _falsify(
    policy: Policy, model: StepModel, P: np.ndarray, centre: np.ndarray, half: np.ndarray
) -> tuple[np.ndarray, list[Counterexample]]:
    """Which boxes hold a concrete state of Ω that leaves it (bool ``(N,)``), with the
    worst such state of each (module docstring: the candidates)."""
    n_boxes, n = centre.shape
    base = np.where(
        (levels(centre, P) <= 1.0)[:, None],
        centre,
        np.clip(0.0, centre - half, centre + half),
    )
    corners = centre[:, None, :] + vertices(n)[None] * half[:, None, :]
    direction = corners - base[:, None, :]
    # the largest t in [0, 1] with base + t·direction in Ω: a quadratic in t
    a = levels(direction, P)
    b = 2 * (direction @ (base @ P)[:, :, None])[..., 0]
    c = levels(base, P)[:, None] - 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (-b + np.sqrt(np.maximum(b * b - 4 * a * c, 0.0))) / (2 * a)
    t = np.clip(np.where(np.isfinite(t), t, 0.0), 0.0, 1.0)
    points = np.concatenate([base[:, None, :], base[:, None, :] + t[..., None] * direction], 1)
    states = points.reshape(-1, n)
    usable = (levels(states, P) <= 1.0) & (levels(base, P) <= 1.0).repeat(points.shape[1])
    actions = policy.actions(states)
    disturbances = vertices(len(model.disturbance)) * model.disturbance
    worst = np.full(len(states), -np.inf)
    worst_d = np.zeros((len(states), len(model.disturbance)))
    for d in disturbances:
        nxt = model.screen(states, actions, np.broadcast_to(d, (len(states), len(d))))
        level = np.where(usable, levels(nxt, P), -np.inf)
        better = level > worst
        worst = np.where(better, level, worst)
        worst_d[better] = d
    per_box = worst.reshape(n_boxes, -1)
    screened = np.flatnonzero(per_box.max(axis=1) > 1.0)
    k = screened * points.shape[1] + np.argmax(per_box[screened], axis=1)
    confirmed = model.step(states[k], actions[k], worst_d[k])
    confirmed_level = levels(confirmed, P)
    falsified = np.zeros(n_boxes, dtype=bool)
    falsified[screened] = confirmed_level > 1.0
    found = [
        Counterexample(states[j].copy(), actions[j].copy(), worst_d[j].copy(), nxt, float(level))
        for j, nxt, level in zip(k, confirmed, confirmed_level, strict=True)
        if level > 1.0
    ]
    return falsified, found


def certify(
    policy: Policy,
    model: StepModel,
    P: np.ndarray,
    budget_s: float = 300.0,
    max_depth: int = MAX_DEPTH,
    falsified_depth: int = FALSIFIED_DEPTH,
    clock: Callable[[], float] = time.perf_counter,
    max_boxes: int | None = None,
) -> Result:
    """Branch and bound over Ω's bounding box (module docstring), until ``budget_s``
    seconds have passed or, with ``max_boxes``, that many boxes have been bounded: a box
    budget ends the search at the same box on any machine and load, so the certificate
    is the same."""
    if not np.isfinite(P).all():
        raise ValueError(f"P has non-finite entries, so no envelope Ω to certify: {P.tolist()}")
    started = clock()
    extent = np.sqrt(np.diag(np.linalg.inv(P)))
    n = len(P)
    pending = [(np.zeros((1, n)), extent[None].copy(), np.zeros(1, dtype=int))]
    final: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {s: [] for s in STATUSES}
    found: list[Counterexample] = []
    explored = nonfinite = 0
    partial = False
    while pending:
        centre, half, depth = pending.pop(0)
        if clock() - started > budget_s or (max_boxes is not None and explored >= max_boxes):
            partial = True
            final[UNDECIDED].append((centre, half))
            continue
        if len(centre) > BATCH:
            pending.insert(0, (centre[BATCH:], half[BATCH:], depth[BATCH:]))
            centre, half, depth = centre[:BATCH], half[:BATCH], depth[:BATCH]
        meets = level_lower(centre, half, P) <= 1.0
        centre, half, depth = centre[meets], half[meets], depth[meets]
        if not len(centre):
            continue
        explored += len(centre)
        M, c, remainder = model.forms(policy.action_bounds(centre, half))
        # a box whose forms are not finite (a diverged network's NaN or inf weights) is
        # left undecided and counted: splitting it cannot make its bound finite
        finite = np.isfinite(M.reshape(len(M), -1)).all(1) & np.isfinite(c.reshape(len(c), -1)).all(
            1
        )
        finite &= ~np.isnan(remainder).any(1)
        if not finite.all():
            nonfinite += int((~finite).sum())
            final[UNDECIDED].append((centre[~finite], half[~finite]))
            centre, half, depth = centre[finite], half[finite], depth[finite]
            M, c, remainder = M[finite], c[finite], remainder[finite]
            if not len(centre):
                continue
        with np.errstate(invalid="ignore", over="ignore"):
            bound = with_remainder(level_bound(M, c, centre, half, P), remainder, P)
        certified = bound <= 1.0
        final[CERTIFIED].append((centre[certified], half[certified]))
        rest = ~certified
        falsified = np.zeros(len(centre), dtype=bool)
        if rest.any():
            hit, examples = _falsify(policy, model, P, centre[rest], half[rest])
            falsified[np.flatnonzero(rest)[hit]] = True
            found.extend(examples)
            found = sorted(found, key=lambda e: -e.level)[:MAX_COUNTEREXAMPLES]
        resolved = falsified & (depth >= falsified_depth)
        final[FALSIFIED].append((centre[resolved], half[resolved]))
        open_ = rest & ~falsified
        deep = open_ & (depth >= max_depth)
        final[UNDECIDED].append((centre[deep], half[deep]))
        split = (open_ & ~deep) | (falsified & ~resolved)
        if split.any():
            c, h, k = centre[split], half[split], depth[split]
            axis = np.argmax(h / extent, axis=1)
            h = h.copy()
            h[np.arange(len(h)), axis] /= 2
            step = np.zeros_like(h)
            step[np.arange(len(h)), axis] = h[np.arange(len(h)), axis]
            pending.append((np.concatenate([c - step, c + step]), np.tile(h, (2, 1)),
                            np.tile(k + 1, 2)))  # fmt: skip
    boxes = {
        s: (
            np.concatenate([c for c, _ in final[s]] or [np.zeros((0, n))]),
            np.concatenate([h for _, h in final[s]] or [np.zeros((0, n))]),
        )
        for s in STATUSES
    }
    count = len(boxes[FALSIFIED][0])
    result = Result(boxes, found, count, explored, partial, clock() - started, nonfinite)
    result.shares = volume_shares(boxes, P)
    return result


def volume_shares(
    boxes: dict[str, tuple[np.ndarray, np.ndarray]], P: np.ndarray
) -> dict[str, dict[str, float]]:
    """Each status's share of Ω's volume: ``{"low", "high"}`` (module docstring)."""
    total = omega_volume_exact(P)
    bounds = {}
    for status, (centre, half) in boxes.items():
        if len(centre):
            low, high = omega_volume(centre, half, P)
            bounds[status] = (float(low.sum()), float(high.sum()))
        else:
            bounds[status] = (0.0, 0.0)
    shares = {}
    for status in STATUSES:
        others = [s for s in STATUSES if s != status]
        low = max(bounds[status][0], total - sum(bounds[s][1] for s in others))
        high = min(bounds[status][1], total - sum(bounds[s][0] for s in others))
        shares[status] = {"low": max(low, 0.0) / total, "high": min(high, total) / total}
    return shares
