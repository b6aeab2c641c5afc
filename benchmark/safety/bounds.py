"""Sound linear bounds of a policy's action over boxes of states (bound propagation).

For a batch of ``N`` boxes ``s ∈ [c − h, c + h]`` (``c``, ``h`` of shape ``(N, n)``) every
quantity ``z`` of width ``w`` computed from ``s`` is bounded by two affine functions of
``s``, valid on the whole box::

    lower_coef[b]ᵀ s + lower_off[b]  ≤  z[b]  ≤  upper_coef[b]ᵀ s + upper_off[b]

(:class:`AffineBounds`; coefficients ``(N, n, w)``, offsets ``(N, w)``). The bounds are
pushed forward through the policy's operations, each replaced by a linear relaxation on
the concrete interval ``[l, u]`` its input takes over the box (forward-mode linear
relaxation based perturbation analysis, LiRPA: Xu et al., NeurIPS 2020, "Automatic
Perturbation Analysis for Scalable Certified Robustness and Beyond"; the concrete
interval of an affine bound over a box is Hölder's inequality, ``off + coefᵀc ± |coef|ᵀh``):

* affine maps (features ``x / scale``, layers ``(M ⊙ W) z + b``, the known part ``K m``,
  ``scale · a + F s``): exact, the positive and negative parts of the weights taking
  the upper and lower bounds (interval bound propagation's rule, Gowal et al. 2018,
  applied to affine bounds);
* ReLU: CROWN's relaxation (Zhang et al., NeurIPS 2018): chord above, slope 0 or 1 below
  (whichever leaves less area);
* tanh: on a one-signed interval, where tanh is convex (``u ≤ 0``) or concave (``l ≥ 0``),
  the chord and the tangent at the midpoint (CROWN; Zhang et al. 2018); across 0, the two
  parallel lines of slope ``min(tanh'(l), tanh'(u))`` through the end points (DeepZ:
  Singh et al., NeurIPS 2018): ``tanh(z) − k z`` is nondecreasing there, since
  ``tanh' ≥ k`` on ``[l, u]``;
* sin and cos of a state: the tangent at the midpoint, widened by the Lagrange
  remainder ``max|g''| r² / 2`` on the side where ``g''`` has that sign (``r`` the
  half-width, ``g''`` bounded by the interval of ``−sin`` or ``−cos``);
* products ``x · y`` (the PhyN's monomials): the mean of the two McCormick planes above
  and of the two below (McCormick 1976); squares ``x²``: the tangent at the midpoint
  below and the chord above;
* the action clip ``min(max(v, low), high)``: exact where the interval lies in one
  piece; else chords and supporting lines of the piecewise-linear map (as CROWN's
  ReLU, of which clip is a difference of two).

Every relaxation's offset is widened outward by :data:`SLACK` (relative) to cover the
float64 rounding of the relaxation itself. The network is the trained real-valued
function (float32 weights, read exactly into float64); the agent's own float32 forward
differs from it by rounding, about 1e-6 of the action.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

SLACK = 1e-12
"""Outward widening of every relaxation's offsets, relative to ``1 + |value|``."""


@dataclass
class AffineBounds:
    """``lower_coef·s + lower_off ≤ z ≤ upper_coef·s + upper_off`` over each box.

    Attributes:
        lower_coef, upper_coef: ``(N, n, w)``.
        lower_off, upper_off: ``(N, w)``.
        centre, half: the boxes, ``(N, n)``.
    """

    lower_coef: np.ndarray
    lower_off: np.ndarray
    upper_coef: np.ndarray
    upper_off: np.ndarray
    centre: np.ndarray
    half: np.ndarray

    @classmethod
    def of_input(cls, centre: np.ndarray, half: np.ndarray) -> AffineBounds:
        """The state ``s`` itself: ``z = s``, width ``n``."""
        n_boxes, n = centre.shape
        eye = np.broadcast_to(np.eye(n), (n_boxes, n, n)).copy()
        zero = np.zeros((n_boxes, n))
        return cls(eye, zero, eye.copy(), zero.copy(), centre, half)

    @property
    def width(self) -> int:
        return self.lower_off.shape[1]

    def interval(self) -> tuple[np.ndarray, np.ndarray]:
        """The concrete bounds ``(l, u)`` of ``z`` over each box, ``(N, w)`` each."""
        c, h = self.centre[:, :, None], self.half[:, :, None]
        low = self.lower_off + (self.lower_coef * c).sum(1) - (np.abs(self.lower_coef) * h).sum(1)
        high = self.upper_off + (self.upper_coef * c).sum(1) + (np.abs(self.upper_coef) * h).sum(1)
        return low, high

    def columns(self, index: np.ndarray | list[int]) -> AffineBounds:
        """The bounds of ``z[:, index]``."""
        return AffineBounds(
            self.lower_coef[:, :, index],
            self.lower_off[:, index],
            self.upper_coef[:, :, index],
            self.upper_off[:, index],
            self.centre,
            self.half,
        )

    def affine(self, weight: np.ndarray, bias: np.ndarray | None = None) -> AffineBounds:
        """Bounds of ``weight @ z + bias`` (``weight`` ``(k, w)``, ``bias`` ``(k,)``), exact:
        a positive weight takes the lower bound into the lower one, a negative the upper."""
        positive, negative = np.maximum(weight, 0.0).T, np.minimum(weight, 0.0).T
        n_boxes, n, w = self.lower_coef.shape
        lc = self.lower_coef.reshape(-1, w)
        uc = self.upper_coef.reshape(-1, w)
        lower_coef = (lc @ positive + uc @ negative).reshape(n_boxes, n, -1)
        upper_coef = (uc @ positive + lc @ negative).reshape(n_boxes, n, -1)
        lower_off = self.lower_off @ positive + self.upper_off @ negative
        upper_off = self.upper_off @ positive + self.lower_off @ negative
        if bias is not None:
            lower_off = lower_off + bias
            upper_off = upper_off + bias
        return AffineBounds(lower_coef, lower_off, upper_coef, upper_off, self.centre, self.half)

    def relaxed(self, relaxation: Relaxation) -> AffineBounds:
        """Bounds of ``g(z)`` from a relaxation ``a_l z + b_l ≤ g(z) ≤ a_u z + b_u`` valid
        on ``z``'s interval (each ``(N, w)``), composed with ``z``'s own bounds by the
        signs of the slopes."""
        a_low, b_low, a_up, b_up = relaxation
        lower_coef, lower_off = _compose(self, a_low, b_low, lower=True)
        upper_coef, upper_off = _compose(self, a_up, b_up, lower=False)
        return AffineBounds(lower_coef, lower_off, upper_coef, upper_off, self.centre, self.half)

    def plus(self, other: AffineBounds) -> AffineBounds:
        """Bounds of ``z + z'``."""
        return AffineBounds(
            self.lower_coef + other.lower_coef,
            self.lower_off + other.lower_off,
            self.upper_coef + other.upper_coef,
            self.upper_off + other.upper_off,
            self.centre,
            self.half,
        )

    def concat(self, other: AffineBounds) -> AffineBounds:
        """Bounds of ``[z, z']`` (columns of ``self`` first)."""
        return AffineBounds(
            np.concatenate([self.lower_coef, other.lower_coef], axis=2),
            np.concatenate([self.lower_off, other.lower_off], axis=1),
            np.concatenate([self.upper_coef, other.upper_coef], axis=2),
            np.concatenate([self.upper_off, other.upper_off], axis=1),
            self.centre,
            self.half,
        )


Relaxation = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""``(a_l, b_l, a_u, b_u)``, each ``(N, w)``: ``a_l z + b_l ≤ g(z) ≤ a_u z + b_u``."""


def _compose(
    z: AffineBounds, slope: np.ndarray, offset: np.ndarray, lower: bool
) -> tuple[np.ndarray, np.ndarray]:
    positive, negative = np.maximum(slope, 0.0), np.minimum(slope, 0.0)
    first = (z.lower_coef, z.lower_off) if lower else (z.upper_coef, z.upper_off)
    second = (z.upper_coef, z.upper_off) if lower else (z.lower_coef, z.lower_off)
    coef = first[0] * positive[:, None, :] + second[0] * negative[:, None, :]
    off = first[1] * positive + second[1] * negative + offset
    return coef, off


def _widen(relaxation: Relaxation, low: np.ndarray, high: np.ndarray) -> Relaxation:
    """Offsets moved outward by :data:`SLACK` of the magnitudes involved."""
    a_low, b_low, a_up, b_up = relaxation
    scale = 1.0 + np.maximum(np.abs(low), np.abs(high))
    slack_low = SLACK * (scale * (1.0 + np.abs(a_low)) + np.abs(b_low))
    slack_up = SLACK * (scale * (1.0 + np.abs(a_up)) + np.abs(b_up))
    return a_low, b_low - slack_low, a_up, b_up + slack_up


def _through(slope: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(slope, offset)`` of the line of ``slope`` through ``(x, y)``."""
    return slope, y - slope * x


NARROW = 1e-9
"""Intervals narrower than this use a relaxation that needs no chord (no cancellation)."""


def relu_relaxation(low: np.ndarray, high: np.ndarray) -> Relaxation:
    """CROWN's ReLU relaxation (Zhang et al. 2018) on ``[low, high]``."""
    active, dead = low >= 0.0, high <= 0.0
    crossing = ~(active | dead)
    span = np.where(crossing, high - low, 1.0)
    a_up = np.where(active, 1.0, np.where(crossing, high / span, 0.0))
    b_up = np.where(crossing, -low * high / span, 0.0)
    a_low = np.where(active, 1.0, np.where(crossing & (high >= -low), 1.0, 0.0))
    b_low = np.zeros_like(low)
    return _widen((a_low, b_low, a_up, b_up), low, high)


def tanh_relaxation(low: np.ndarray, high: np.ndarray) -> Relaxation:
    """tanh on ``[low, high]``: chord and midpoint tangent where tanh is convex
    (``high ≤ 0``) or concave (``low ≥ 0``) (CROWN, Zhang et al. 2018); the parallel lines
    of DeepZ (Singh et al. 2018) across 0 and on narrow intervals."""
    t_low, t_high = np.tanh(low), np.tanh(high)
    mid = (low + high) / 2
    t_mid = np.tanh(mid)
    d_mid = 1.0 - t_mid**2
    wide = high - low > NARROW
    chord = np.where(wide, (t_high - t_low) / np.where(wide, high - low, 1.0), d_mid)
    k = np.minimum(1.0 - t_low**2, 1.0 - t_high**2)
    a_par_l, b_par_l = _through(k, low, t_low)
    b_par_u = t_high - k * high
    convex = (high <= 0.0) & wide
    concave = (low >= 0.0) & wide
    _, b_chord = _through(chord, low, t_low)
    _, b_tangent = _through(d_mid, mid, t_mid)
    a_low = np.where(convex, d_mid, np.where(concave, chord, k))
    b_low = np.where(convex, b_tangent, np.where(concave, b_chord, b_par_l))
    a_up = np.where(convex, chord, np.where(concave, d_mid, k))
    b_up = np.where(convex, b_chord, np.where(concave, b_tangent, b_par_u))
    return _widen((a_low, b_low, a_up, b_up), low, high)


def identity_relaxation(low: np.ndarray, high: np.ndarray) -> Relaxation:
    """The identity: exact."""
    one, zero = np.ones_like(low), np.zeros_like(low)
    return one, zero, one.copy(), zero.copy()


ACTIVATION_RELAXATIONS: dict[str, Callable[[np.ndarray, np.ndarray], Relaxation]] = {
    "relu": relu_relaxation,
    "tanh": tanh_relaxation,
    "identity": identity_relaxation,
}


def sin_interval(low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The exact range of ``sin`` over ``[low, high]``: the end points, and ±1 where a
    peak ``π/2 + 2πk`` or trough ``−π/2 + 2πk`` lies inside."""
    lo = np.minimum(np.sin(low), np.sin(high))
    hi = np.maximum(np.sin(low), np.sin(high))
    peak = np.floor((high - np.pi / 2) / (2 * np.pi)) >= np.ceil((low - np.pi / 2) / (2 * np.pi))
    trough = np.floor((high + np.pi / 2) / (2 * np.pi)) >= np.ceil((low + np.pi / 2) / (2 * np.pi))
    return np.where(trough, -1.0, lo), np.where(peak, 1.0, hi)


def _taylor_relaxation(
    value: np.ndarray,
    slope: np.ndarray,
    second_low: np.ndarray,
    second_high: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
) -> Relaxation:
    """``g`` on ``[low, high]`` from its value and slope at the midpoint and the range
    ``[second_low, second_high]`` of ``g''`` there: ``g(z) = T(z) + g''(ξ)(z − m)²/2``
    (Lagrange), so ``T + min(g'', 0) r²/2 ≤ g ≤ T + max(g'', 0) r²/2``."""
    mid = (low + high) / 2
    radius = (high - low) / 2
    _, base = _through(slope, mid, value)
    remainder = radius**2 / 2
    lower = base + np.minimum(second_low, 0.0) * remainder
    upper = base + np.maximum(second_high, 0.0) * remainder
    return _widen((slope, lower, slope.copy(), upper), low, high)


def sin_relaxation(low: np.ndarray, high: np.ndarray) -> Relaxation:
    """sin on ``[low, high]``: midpoint tangent with the Lagrange remainder
    (``sin'' = −sin``)."""
    mid = (low + high) / 2
    s_low, s_high = sin_interval(low, high)
    return _taylor_relaxation(np.sin(mid), np.cos(mid), -s_high, -s_low, low, high)


def cos_relaxation(low: np.ndarray, high: np.ndarray) -> Relaxation:
    """cos on ``[low, high]``: midpoint tangent with the Lagrange remainder
    (``cos'' = −cos``, ``cos z = sin(z + π/2)``)."""
    mid = (low + high) / 2
    c_low, c_high = sin_interval(low + np.pi / 2, high + np.pi / 2)
    return _taylor_relaxation(np.cos(mid), -np.sin(mid), -c_high, -c_low, low, high)


def product_bounds(x: AffineBounds, y: AffineBounds) -> AffineBounds:
    """Bounds of ``x ⊙ y`` (same width): the mean of the two McCormick planes below and
    of the two above (McCormick 1976). On ``[lx, ux] × [ly, uy]`` with midpoints
    ``mx, my``: ``mx y + my x − (lx ly + ux uy)/2 ≤ x y ≤ mx y + my x − (lx uy + ux ly)/2``."""
    lx, ux = x.interval()
    ly, uy = y.interval()
    mx, my = (lx + ux) / 2, (ly + uy) / 2
    from_x = x.relaxed((my, np.zeros_like(my), my, np.zeros_like(my)))
    from_y = y.relaxed((mx, np.zeros_like(mx), mx, np.zeros_like(mx)))
    scale = 1.0 + np.maximum(np.abs(lx), np.abs(ux)) * np.maximum(np.abs(ly), np.abs(uy))
    slack = SLACK * 4 * scale
    low_off = -(lx * ly + ux * uy) / 2 - slack
    up_off = -(lx * uy + ux * ly) / 2 + slack
    out = from_x.plus(from_y)
    out.lower_off = out.lower_off + low_off
    out.upper_off = out.upper_off + up_off
    return out


def square_relaxation(low: np.ndarray, high: np.ndarray) -> Relaxation:
    """``z²`` on ``[low, high]``: tangent at the midpoint below, chord above."""
    mid = (low + high) / 2
    return _widen((2 * mid, -(mid**2), low + high, -low * high), low, high)


def clip_relaxation(
    low: np.ndarray, high: np.ndarray, bound_low: np.ndarray, bound_high: np.ndarray
) -> Relaxation:
    """``clip(v, bound_low, bound_high)`` for ``v ∈ [low, high]``.

    One piece (below, inside, above the bounds): exact. Across the lower bound only
    (convex piece): the chord above, ``v`` or ``bound_low`` below; across the upper only
    (concave): the chord below, ``v`` or ``bound_high`` above (each the choice that
    leaves less area, as CROWN's ReLU; on an interval narrower than :data:`NARROW`, the
    constant ``clip(high)`` above or ``clip(low)`` below instead of the chord). Across
    both: the line through ``(low, bound_low)`` and ``(bound_high, bound_high)`` above
    and the line through ``(bound_low, bound_low)`` and ``(high, bound_high)`` below."""
    lo_b = np.broadcast_to(bound_low, low.shape)
    hi_b = np.broadcast_to(bound_high, low.shape)
    below, above = high <= lo_b, low >= hi_b
    inside = (low >= lo_b) & (high <= hi_b)
    cross_low = (low < lo_b) & (high > lo_b) & (high <= hi_b)
    cross_high = (low >= lo_b) & (low < hi_b) & (high > hi_b)
    both = (low < lo_b) & (high > hi_b)
    safe = lambda d: np.where(d > NARROW, d, 1.0)  # noqa: E731  (masked where unused)
    zero = np.zeros_like(low)
    a_low, b_low = zero.copy(), zero.copy()
    a_up, b_up = zero.copy(), zero.copy()

    def put(mask: np.ndarray, al: np.ndarray, bl: np.ndarray, au: np.ndarray, bu: np.ndarray):
        for target, value in ((a_low, al), (b_low, bl), (a_up, au), (b_up, bu)):
            target[mask] = np.broadcast_to(value, low.shape)[mask]

    put(below, zero, lo_b, zero, lo_b)
    put(above, zero, hi_b, zero, hi_b)
    put(inside, 1.0, zero, 1.0, zero)
    narrow = high - low <= NARROW  # no chord: the constant clip(high) above, clip(low) below
    chord = np.where(narrow, 0.0, (high - lo_b) / safe(high - low))
    ident_low = high - lo_b >= lo_b - low
    put(cross_low, np.where(ident_low, 1.0, 0.0), np.where(ident_low, 0.0, lo_b),
        chord, np.where(narrow, high, lo_b - chord * low))  # fmt: skip
    chord = np.where(narrow, 0.0, (hi_b - low) / safe(high - low))
    ident_up = hi_b - low >= high - hi_b
    put(cross_high, chord, np.where(narrow, low, low - chord * low),
        np.where(ident_up, 1.0, 0.0), np.where(ident_up, 0.0, hi_b))  # fmt: skip
    slope_up = (hi_b - lo_b) / safe(hi_b - low)
    slope_low = (hi_b - lo_b) / safe(high - lo_b)
    put(both, slope_low, lo_b - slope_low * lo_b, slope_up, lo_b - slope_up * low)
    return _widen((a_low, b_low, a_up, b_up), low, high)
