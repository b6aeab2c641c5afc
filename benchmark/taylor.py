"""First-order Taylor models: sound affine enclosures of a function over boxes of inputs.

For a batch of ``N`` boxes of ``p`` inputs ``x = x̂ + δ``, ``|δ_j| ≤ h_j``, a quantity
``z(x)`` computed from the inputs is held as a :class:`Taylor`: a value ``z₀``, a
gradient ``g`` and a remainder ``r ≥ 0`` with::

    z(x̂ + δ) ∈ [z₀ + g·δ − r, z₀ + g·δ + r]   for every δ of the box

(value ``(N,)``, gradient ``(N, p)``, remainder ``(N,)``; the half-widths ``h`` ``(N, p)``
are shared). The inputs themselves are exact (``g`` a unit vector, ``r = 0``). Each
operation keeps the enclosure, with ``s = Σ|g_j| h_j`` the spread of the linear part and
``ρ = s + r`` the radius of the range ``[z₀ − ρ, z₀ + ρ]`` (the rules of Taylor-model
arithmetic, Makino & Berz 2003, "Taylor models and other validated functional inclusion
methods", at order 1):

* sums and scalar multiples: exact in the linear part, remainders added;
* products ``x y = x₀y₀ + x₀ g_y·δ + y₀ g_x·δ + (g_x·δ)(g_y·δ) + …``: the terms of
  second order bounded by ``s_x s_y + (|x₀| + s_x) r_y + (|y₀| + s_y) r_x + r_x r_y``;
* squares: ``(x − x₀)² ∈ [0, ρ²]``, centred;
* ``sin`` and ``cos``: the tangent at ``x₀`` with Lagrange's remainder
  ``max|f''| ρ² / 2``, ``max|f''|`` over the range bounded by ``min(1, |f(x₀)| + ρ)``
  (``|f'| ≤ 1``); a result of radius above 1 is replaced by ``0 ± 1``;
* reciprocals ``1/x`` of a range that excludes 0: the tangent at ``x₀``, the error
  ``(x − x₀)² / (x₀² x)`` having the sign of ``x`` and at most
  ``ρ² / (x₀² (|x₀| − ρ))``; a range that meets 0 gives an infinite remainder, and so
  does every result computed from it (``0 · ∞`` taken as ``∞``): no enclosure there.

Float rounding. The value, gradient and remainder are computed in float64; every
operation adds :data:`ROUNDING` times the magnitudes it combined (``|x₀| + ρ_x`` per
operand, multiplied for a product) to the remainder: a stated margin of about 90 units
in the last place for the few roundings of one operation, each at most one unit
relative to those magnitudes (``np.sin``, ``np.cos`` are within one or two).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

ROUNDING = 1e-14
"""Rounding margin of one operation, relative to the magnitudes it combined."""


@dataclass(frozen=True)
class Taylor:
    """``z(x̂ + δ) ∈ value + gradient·δ ± remainder`` over the boxes ``|δ| ≤ half``
    (module docstring). ``value`` ``(N,)``, ``gradient`` ``(N, p)``, ``remainder``
    ``(N,)``, ``half`` ``(N, p)``."""

    value: np.ndarray
    gradient: np.ndarray
    remainder: np.ndarray
    half: np.ndarray

    __array_ufunc__ = None
    """NumPy scalars and arrays defer to this class's operators."""

    @staticmethod
    def inputs(centre: np.ndarray, half: np.ndarray) -> list[Taylor]:
        """The ``p`` inputs over the boxes ``centre ± half`` (each ``(N, p)``), exact."""
        n_boxes, p = centre.shape
        zero = np.zeros(n_boxes)
        return [
            Taylor(centre[:, j].copy(), np.broadcast_to(np.eye(p)[j], (n_boxes, p)), zero, half)
            for j in range(p)
        ]

    @cached_property
    def spread(self) -> np.ndarray:
        """``Σ|g_j| h_j`` ``(N,)``: the half-width of the linear part's range."""
        return np.einsum("ij,ij->i", np.abs(self.gradient), self.half)

    @property
    def radius(self) -> np.ndarray:
        """``ρ = spread + remainder`` ``(N,)``: the half-width of the range."""
        return self.spread + self.remainder

    def interval(self) -> tuple[np.ndarray, np.ndarray]:
        """The range ``[z₀ − ρ, z₀ + ρ]`` over each box, ``(N,)`` each."""
        return self.value - self.radius, self.value + self.radius

    def _magnitude(self) -> np.ndarray:
        return np.abs(self.value) + self.radius

    def _with(
        self, value: np.ndarray, gradient: np.ndarray, remainder: np.ndarray, scale: np.ndarray
    ) -> Taylor:
        """A result, its remainder widened by the rounding margin of ``scale`` (a NaN, from
        ``0 · ∞``, is ``∞``)."""
        widened = remainder + ROUNDING * (scale + remainder)
        return Taylor(value, gradient, np.where(np.isnan(widened), np.inf, widened), self.half)

    def __add__(self, other: Taylor | float) -> Taylor:
        if isinstance(other, Taylor):
            return self._with(
                self.value + other.value,
                self.gradient + other.gradient,
                self.remainder + other.remainder,
                self._magnitude() + other._magnitude(),
            )
        return self._with(self.value + other, self.gradient, self.remainder,
                          self._magnitude() + abs(other))  # fmt: skip

    __radd__ = __add__

    def __neg__(self) -> Taylor:
        return Taylor(-self.value, -self.gradient, self.remainder, self.half)

    def __sub__(self, other: Taylor | float) -> Taylor:
        return self + (-other)

    def __rsub__(self, other: float) -> Taylor:
        return (-self) + other

    def __mul__(self, other: Taylor | float) -> Taylor:
        if not isinstance(other, Taylor):
            return self._with(
                self.value * other,
                self.gradient * other,
                self.remainder * abs(other),
                self._magnitude() * abs(other),
            )
        x0, y0 = self.value, other.value
        sx, sy = self.spread, other.spread
        rx, ry = self.remainder, other.remainder
        with np.errstate(invalid="ignore"):
            second = sx * sy + (np.abs(x0) + sx) * ry + (np.abs(y0) + sy) * rx + rx * ry
            return self._with(
                x0 * y0,
                x0[:, None] * other.gradient + y0[:, None] * self.gradient,
                second,
                self._magnitude() * other._magnitude(),
            )

    __rmul__ = __mul__

    def __truediv__(self, other: Taylor | float) -> Taylor:
        if isinstance(other, Taylor):
            return self * other.reciprocal()
        return self * (1.0 / other)

    def __rtruediv__(self, other: float) -> Taylor:
        return self.reciprocal() * other

    def square(self) -> Taylor:
        """``z²``: ``z₀² + 2 z₀ g·δ + (z − z₀)²``, the last in ``[0, ρ²]``, centred."""
        x0, rho = self.value, self.radius
        half_square = rho * rho / 2
        return self._with(
            x0 * x0 + half_square,
            2 * x0[:, None] * self.gradient,
            2 * np.abs(x0) * self.remainder + half_square,
            self._magnitude() ** 2,
        )

    def _tangent(
        self, value: np.ndarray, slope: np.ndarray, curvature: np.ndarray, limit: float | None
    ) -> Taylor:
        """``f(z)`` from ``f(z₀)``, ``f'(z₀)`` and a bound of ``|f''|`` on the range; with
        ``limit`` (``|f| ≤ limit``), where the result's radius exceeds ``limit``, the form
        ``0 ± limit``, which is narrower."""
        rho = self.radius
        with np.errstate(invalid="ignore"):
            remainder = np.abs(slope) * self.remainder + curvature * rho * rho / 2
            scale = np.abs(value) + np.abs(slope) * self._magnitude() + remainder
            out = self._with(value, slope[:, None] * self.gradient, remainder, scale)
        if limit is None:
            return out
        wide = out.radius > limit
        if not wide.any():
            return out
        return Taylor(
            np.where(wide, 0.0, out.value),
            np.where(wide[:, None], 0.0, out.gradient),
            np.where(wide, limit, out.remainder),
            self.half,
        )

    def sin(self) -> Taylor:
        """``sin z``: tangent at ``z₀``, ``|sin''| ≤ min(1, |sin z₀| + ρ)`` on the range."""
        s, c = np.sin(self.value), np.cos(self.value)
        return self._tangent(s, c, np.minimum(1.0, np.abs(s) + self.radius), 1.0)

    def cos(self) -> Taylor:
        """``cos z``: tangent at ``z₀``, ``|cos''| ≤ min(1, |cos z₀| + ρ)`` on the range."""
        s, c = np.sin(self.value), np.cos(self.value)
        return self._tangent(c, -s, np.minimum(1.0, np.abs(c) + self.radius), 1.0)

    def reciprocal(self) -> Taylor:
        """``1 / z`` (module docstring); an infinite remainder where the range meets 0."""
        x0, rho = self.value, self.radius
        gap = np.abs(x0) - rho
        safe = gap > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            inverse = np.where(safe, 1.0 / x0, 0.0)
            error = np.where(safe, rho * rho * inverse * inverse / gap, 0.0)
        slope = -inverse * inverse
        value = inverse + np.sign(x0) * error / 2
        with np.errstate(invalid="ignore"):
            remainder = np.abs(slope) * self.remainder + error / 2
            scale = np.abs(value) + np.abs(slope) * self._magnitude() + remainder
            out = self._with(value, slope[:, None] * self.gradient, remainder, scale)
        return Taylor(out.value, out.gradient, np.where(safe, out.remainder, np.inf), self.half)
