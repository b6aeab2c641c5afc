"""First-order Taylor models (benchmark.taylor) against hand computations.

The containment properties (every operation encloses its function on random boxes) are
in tests/test_certify_plant.py; here each operation's value, gradient and remainder on
two small boxes are worked out by hand from the rules of Makino & Berz (module
docstring of benchmark.taylor), so that an enclosure that is wider than the rule, or
centred elsewhere, is caught too. ``x = 1 ± 0.5`` and ``y = 2 ± 0.25`` throughout.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmark.taylor import ROUNDING, Taylor

TOLERANCE = 1e-12
"""Above the rounding margin (``ROUNDING`` times magnitudes of a few units)."""


def _inputs(half_x: float = 0.5, half_y: float = 0.25) -> tuple[Taylor, Taylor]:
    x, y = Taylor.inputs(np.array([[1.0, 2.0]]), np.array([[half_x, half_y]]))
    return x, y


def _expect(t: Taylor, value: float, gradient: list[float], remainder: float) -> None:
    assert t.value[0] == pytest.approx(value, abs=TOLERANCE)
    assert t.gradient[0] == pytest.approx(gradient, abs=TOLERANCE)
    assert t.remainder[0] == pytest.approx(remainder, abs=TOLERANCE)
    assert t.remainder[0] >= remainder  # the rounding margin widens, never narrows


def test_inputs_are_exact_and_their_range_is_the_box():
    x, y = _inputs()
    _expect(x, 1.0, [1.0, 0.0], 0.0)
    _expect(y, 2.0, [0.0, 1.0], 0.0)
    assert x.spread[0] == 0.5 and y.radius[0] == 0.25
    assert [float(v[0]) for v in y.interval()] == [1.75, 2.25]


def test_sums_and_scalar_multiples_are_exact_in_the_linear_part():
    x, y = _inputs()
    _expect(x + 2.5 * y - 1.0, 5.0, [1.0, 2.5], 0.0)
    _expect(3.0 - x, 2.0, [-1.0, 0.0], 0.0)
    _expect(-y, -2.0, [0.0, -1.0], 0.0)
    _expect(x - y, -1.0, [1.0, -1.0], 0.0)
    _expect(y * -3.0, -6.0, [0.0, -3.0], 0.0)
    _expect(x / 4.0, 0.25, [0.25, 0.0], 0.0)
    # remainders add: x y + x y, each ± 0.125
    _expect(x * y + x * y, 4.0, [4.0, 2.0], 0.25)
    # the margin: ROUNDING times the magnitudes combined, |x₀| + ρ per operand
    assert (x + y).remainder[0] == pytest.approx(ROUNDING * (1.5 + 2.25), rel=1e-9, abs=0)
    assert (x * 4.0).remainder[0] == pytest.approx(ROUNDING * 1.5 * 4.0, rel=1e-9, abs=0)


def test_a_product_bounds_its_second_order_term_by_the_spreads():
    """``x y = 2 + 2 δx + δy + δx δy`` with ``|δx δy| ≤ 0.5 · 0.25``; then a product of
    a product, whose remainder enters by ``(|x₀| + s) r``."""
    x, y = _inputs()
    xy = x * y
    _expect(xy, 2.0, [2.0, 1.0], 0.125)
    assert [float(v[0]) for v in xy.interval()] == pytest.approx([0.625, 3.375])
    # (x y) x: value 2, gradient 1·(2, 1) + 2·(1, 0), second order: s_xy s_x + (|x₀| + s_x) r_xy
    _expect(xy * x, 2.0, [4.0, 1.0], 1.25 * 0.5 + 1.5 * 0.125)
    # both with remainders: s² + 2 (|x₀| + s) r + r², s = 1.25, r = 0.125, x₀ = 2
    _expect(xy * xy, 4.0, [8.0, 4.0], 1.25**2 + 2 * 3.25 * 0.125 + 0.125**2)


def test_a_square_is_centred_on_its_range():
    """``(x − x₀)² ∈ [0, ρ²]`` held as ``ρ²/2 ± ρ²/2``: ``x² ∈ 1.125 + 2 δx ± 0.125``;
    with a remainder, ``2 |x₀| r`` is added."""
    x, y = _inputs()
    _expect(x.square(), 1.125, [2.0, 0.0], 0.125)
    # its margin: ROUNDING ((|x₀| + ρ)² + r)
    margin = x.square().remainder[0] - 0.125
    assert margin == pytest.approx(ROUNDING * (1.5**2 + 0.125), rel=1e-2, abs=0)
    xy = x * y  # radius 1.375, remainder 0.125
    _expect(xy.square(), 4.0 + 1.375**2 / 2, [8.0, 4.0], 4.0 * 0.125 + 1.375**2 / 2)


def test_sin_and_cos_are_tangents_with_lagranges_remainder():
    """At ``x = 1 ± 0.1``: ``|f''| ≤ min(1, |f(1)| + 0.1)``, remainder ``|f''| 0.1² / 2``;
    over ``x = 1 ± 3`` the radius exceeds 1 and the form is ``0 ± 1``."""
    x, y = _inputs(half_x=0.1)
    s, c = math.sin(1.0), math.cos(1.0)
    _expect(x.sin(), s, [c, 0.0], min(1.0, s + 0.1) * 0.01 / 2)
    _expect(x.cos(), c, [-s, 0.0], min(1.0, c + 0.1) * 0.01 / 2)
    # a remainder enters by |f'(x₀)| r: sin(x y) at x y = 2 ± (0.2 + 0.25) ± 0.025
    z = (x * y).sin()
    rho = 0.45 + 0.025
    expected = abs(math.cos(2.0)) * 0.025 + min(1.0, abs(math.sin(2.0)) + rho) * rho**2 / 2
    _expect(z, math.sin(2.0), [2 * math.cos(2.0), math.cos(2.0)], expected)
    # at a peak, |cos z₀| + ρ exceeds 1 and the bound is 1: cos(x − 1) on 0 ± 0.3
    _expect((_inputs(half_x=0.3)[0] - 1.0).cos(), 1.0, [0.0, 0.0], 0.09 / 2)
    wide, _ = _inputs(half_x=3.0)
    _expect(wide.sin(), 0.0, [0.0, 0.0], 1.0)
    _expect(wide.cos(), 0.0, [0.0, 0.0], 1.0)
    assert [float(v[0]) for v in wide.cos().interval()] == [-1.0, 1.0]


def test_each_box_of_a_batch_keeps_its_own_form():
    """Two boxes at once, ``1 ± 0.1`` and ``1 ± 3``: the narrow one keeps its tangent,
    the wide one becomes ``0 ± 1``; each as when alone."""
    x = Taylor.inputs(np.array([[1.0], [1.0]]), np.array([[0.1], [3.0]]))[0]
    both = x.sin()
    alone = Taylor.inputs(np.array([[1.0]]), np.array([[0.1]]))[0].sin()
    assert both.value.dtype == both.remainder.dtype == np.float64
    assert both.value.tolist() == [alone.value[0], 0.0]
    assert both.gradient.tolist() == [alone.gradient[0].tolist(), [0.0]]
    assert both.remainder.tolist() == [alone.remainder[0], 1.0]
    assert both.interval()[1].tolist() == pytest.approx([alone.interval()[1][0], 1.0])


def test_the_rounding_margin_scales_with_the_magnitudes_combined():
    """``sin`` at ``100 ± 0.1`` adds ``ROUNDING (|sin z₀| + |cos z₀| (|z₀| + ρ) + 2 r)``
    to its Lagrange remainder ``r``: the slope times the operand's magnitude dominates."""
    x = Taylor.inputs(np.array([[100.0]]), np.array([[0.1]]))[0]
    s, c = math.sin(100.0), math.cos(100.0)
    lagrange = min(1.0, abs(s) + 0.1) * 0.01 / 2
    margin = x.sin().remainder[0] - lagrange
    expected = ROUNDING * (abs(s) + abs(c) * 100.1 + 2 * lagrange)
    assert margin == pytest.approx(expected, rel=1e-5, abs=0)
    # 1/x at 1 ± 0.5: ROUNDING (|1.25| + |−1| · 1.5 + 2 · 0.25)
    margin = Taylor.inputs(np.array([[1.0]]), np.array([[0.5]]))[0].reciprocal().remainder[0]
    assert margin - 0.25 == pytest.approx(ROUNDING * (1.25 + 1.5 + 0.5), rel=1e-2, abs=0)


def test_a_reciprocal_is_the_tangent_shifted_by_half_its_one_signed_error():
    """``1/x`` on ``[0.5, 1.5]``: tangent ``1 − δx``, error ``δx² / x ∈ [0, 0.25 / 0.5]``
    (``ρ² / (x₀² (|x₀| − ρ))``), held centred: ``1.25 − δx ± 0.25``; on ``−x`` the sign
    turns; a range that meets 0 has no enclosure (an infinite remainder), and neither
    has a product with it, even by 0."""
    x, y = _inputs()
    _expect(x.reciprocal(), 1.25, [-1.0, 0.0], 0.25)
    # 1/y on [1.75, 2.25]: 1/2 − δy/4, error in [0, 0.25² / (4 · 1.75)]
    error = 0.0625 / (4 * 1.75)
    _expect(y.reciprocal(), 0.5 + error / 2, [0.0, -0.25], error / 2)
    _expect((-x).reciprocal(), -1.25, [1.0, 0.0], 0.25)
    _expect(2.0 / x, 2.5, [-2.0, 0.0], 0.5)
    _expect(y / x, 2.5, [-2.0, 1.25], 0.5 * 0.25 + (2.0 + 0.25) * 0.25)
    meets_zero = (x - 1.2).reciprocal()
    assert meets_zero.remainder[0] == math.inf
    assert (meets_zero * (x * 0.0)).remainder[0] == math.inf
    assert (x - 1.2).reciprocal().interval()[1][0] == math.inf


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("shift", [1.2, 0.5, 1.0])
def test_a_range_that_meets_zero_gives_the_whole_line_quietly(shift):
    """``1/z`` where ``z``'s range meets 0 (inside, at an end, centred on it) and where
    ``z`` is the constant 0: the range ``(−∞, ∞)``, with no floating-point warning (the
    certifier meets such boxes by the thousand); ``cos`` of it is ``0 ± 1``."""
    x, _ = _inputs()
    for z in (x - shift, x * 0.0):
        inverse = z.reciprocal()
        assert [float(v[0]) for v in inverse.interval()] == [-math.inf, math.inf]
        assert [float(v[0]) for v in inverse.cos().interval()] == [-1.0, 1.0]
        for unbounded in (inverse.reciprocal(), inverse * (x * 0.0)):
            assert [float(v[0]) for v in unbounded.interval()] == [-math.inf, math.inf]
