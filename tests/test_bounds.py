"""The certifier's linear relaxations (benchmark.safety.bounds): tight, as their sources
state them.

tests/test_certify.py checks that each relaxation contains its function; here each is
held to its stated form: the lines of CROWN, DeepZ, McCormick and the chords touch their
function on the interval (Hypothesis, derandomised), and on a few intervals their slopes
and offsets are worked out by hand, so that a relaxation that is sound but looser than
its source (a wider offset, a flatter slope) is caught too.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings

from benchmark.safety import bounds
from tests.test_certify import RELAXATIONS, intervals

TOLERANCE = 1e-9
"""Above the relaxations' outward slack (``SLACK`` times magnitudes of a few units)."""
TOUCHING = ("relu", "tanh", "identity", "square", "clip")
"""The relaxations made of chords, tangents and supporting lines, each touching its
function on the interval (the Taylor ones of sin and cos are widened by a remainder)."""


@pytest.mark.parametrize("name", TOUCHING)
@settings(derandomize=True, max_examples=200, deadline=None)
@given(interval=intervals)
def test_each_line_of_a_relaxation_touches_its_function(name, interval):
    """At an end point or the midpoint (where the tangents are taken), each line meets
    the function: ``min (upper − f) ≈ 0`` and ``min (f − lower) ≈ 0``."""
    relax, function = RELAXATIONS[name]
    lo, hi = np.array([interval[0]]), np.array([interval[1]])
    a_low, b_low, a_up, b_up = relax(lo, hi)
    z = np.array([interval[0], interval[1], (interval[0] + interval[1]) / 2])
    value = function(z)
    assert np.min(a_up * z + b_up - value) <= TOLERANCE
    assert np.min(value - (a_low * z + b_low)) <= TOLERANCE


@pytest.mark.parametrize("name", list(RELAXATIONS))
def test_each_relaxation_gives_four_float_arrays_of_its_intervals_shape(name):
    """``(a_l, b_l, a_u, b_u)``, each ``(N, w)`` as the interval's ends (here ``(2, 3)``)."""
    relax, _ = RELAXATIONS[name]
    low = np.array([[-2.0, 0.1, 1.0], [-0.5, 0.0, 2.0]])
    for part in relax(low, low + 1.0):
        assert part.shape == low.shape and part.dtype == np.float64


def _lines(relaxation: bounds.Relaxation) -> list[float]:
    """``[a_l, b_l, a_u, b_u]`` of a one-interval relaxation."""
    return [float(part[0]) for part in relaxation]


def _near(expected: list[float]) -> object:
    return pytest.approx(expected, rel=1e-9, abs=TOLERANCE)


def _interval(low: float, high: float) -> tuple[np.ndarray, np.ndarray]:
    return np.array([low]), np.array([high])


@pytest.mark.parametrize(
    "low, high, lines",
    [
        (-1.0, 3.0, [1.0, 0.0, 0.75, 0.75]),  # chord 3/4 through (-1, 0); slope 1 below
        (-3.0, 1.0, [0.0, 0.0, 0.25, 0.75]),  # the other side: slope 0 below
        (0.5, 2.0, [1.0, 0.0, 1.0, 0.0]),  # active: exact
        (-2.0, -1.0, [0.0, 0.0, 0.0, 0.0]),  # dead: exact
    ],
)
def test_relu_is_crowns_relaxation(low, high, lines):
    assert _lines(bounds.relu_relaxation(*_interval(low, high))) == _near(lines)


def test_tanh_is_chord_and_tangent_where_one_signed_and_deepzs_lines_across_zero():
    t = math.tanh
    chord = t(1.5) - t(0.5)
    tangent = 1 - t(1.0) ** 2
    concave = [chord, t(0.5) - chord * 0.5, tangent, t(1.0) - tangent]
    assert _lines(bounds.tanh_relaxation(*_interval(0.5, 1.5))) == _near(concave)
    convex = [tangent, -t(1.0) + tangent, chord, -t(0.5) + chord * 0.5]
    assert _lines(bounds.tanh_relaxation(*_interval(-1.5, -0.5))) == _near(convex)
    k = 1 - t(2.0) ** 2  # the smaller slope at the end points
    across = [k, t(-1.0) + k, k, t(2.0) - 2 * k]
    assert _lines(bounds.tanh_relaxation(*_interval(-1.0, 2.0))) == _near(across)
    # ending at 0, the interval is still one-signed: chord and tangent at ∓0.5
    d = 1 - t(0.5) ** 2
    to_zero = [d, -t(0.5) + 0.5 * d, t(1.0), 0.0]
    assert _lines(bounds.tanh_relaxation(*_interval(-1.0, 0.0))) == _near(to_zero)
    from_zero = [t(1.0), 0.0, d, t(0.5) - 0.5 * d]
    assert _lines(bounds.tanh_relaxation(*_interval(0.0, 1.0))) == _near(from_zero)


def test_sin_and_cos_are_midpoint_tangents_widened_by_lagranges_remainder():
    """On ``[−0.5, 0.5]``: ``sin z = z + sin''(ξ) z²/2`` with ``|sin''| ≤ sin 0.5``, and
    ``cos z = 1 + cos''(ξ) z²/2`` with ``cos'' ∈ [−1, −cos 0.5]``; radius² / 2 = 1/8."""
    s = math.sin(0.5)
    sin_lines = [1.0, -s / 8, 1.0, s / 8]
    assert _lines(bounds.sin_relaxation(*_interval(-0.5, 0.5))) == _near(sin_lines)
    cos_lines = [0.0, 1.0 - 1 / 8, 0.0, 1.0]
    assert _lines(bounds.cos_relaxation(*_interval(-0.5, 0.5))) == _near(cos_lines)
    # cos on [2, 3], tangent at 2.5: cos'' = −cos ∈ [−cos 2, −cos 3], both above 0
    slope, base = -math.sin(2.5), math.cos(2.5) + 2.5 * math.sin(2.5)
    cos_far = [slope, base, slope, base - math.cos(3.0) / 8]
    assert _lines(bounds.cos_relaxation(*_interval(2.0, 3.0))) == _near(cos_far)
    # off centre: the tangent at 1 of sin on [0.5, 1.5] (no peak), sin'' ∈ −[sin 0.5, sin 1.5]
    c1, s1 = math.cos(1.0), math.sin(1.0)
    off = [c1, s1 - c1 - math.sin(1.5) / 8, c1, s1 - c1]
    assert _lines(bounds.sin_relaxation(*_interval(0.5, 1.5))) == _near(off)


@pytest.mark.parametrize(
    "low, high, expected",
    [
        (0.0, 2.0, (0.0, 1.0)),  # a peak inside
        (-2.0, 0.0, (-1.0, 0.0)),  # a trough inside
        (4.0, 8.0, (-1.0, 1.0)),  # 3π/2 and 5π/2 inside
        (0.2, 1.2, (math.sin(0.2), math.sin(1.2))),  # monotone: the end points
        (2.0, 3.0, (math.sin(3.0), math.sin(2.0))),
        (-8.0, -7.0, (-1.0, math.sin(-7.0))),  # the trough at −π/2 − 2π
        (8.0, 9.0, (math.sin(9.0), math.sin(8.0))),  # past the peak at 5π/2
        (4.9, 5.5, (math.sin(4.9), math.sin(5.5))),  # past the trough at 3π/2
    ],
)
def test_sin_interval_is_the_exact_range(low, high, expected):
    got = bounds.sin_interval(*_interval(low, high))
    assert (float(got[0][0]), float(got[1][0])) == pytest.approx(expected)
    dense = np.sin(np.linspace(low, high, 100_001))
    assert (dense.min(), dense.max()) == pytest.approx(expected, abs=1e-8)


def test_the_offsets_are_widened_by_the_stated_slack():
    """``z²`` on ``[1, 3]``: the exact lines ``4 z − 4`` and ``4 z − 3``, their offsets
    moved out by ``SLACK (s (1 + |a|) + |b|)`` with ``s = 1 + max(|l|, |u|) = 4``."""
    _, b_low, _, b_up = _lines(bounds.square_relaxation(*_interval(1.0, 3.0)))
    assert -4.0 - b_low == pytest.approx(bounds.SLACK * (4 * 5 + 4), rel=1e-3, abs=0)
    assert b_up + 3.0 == pytest.approx(bounds.SLACK * (4 * 5 + 3), rel=1e-3, abs=0)


def test_square_is_the_midpoint_tangent_below_and_the_chord_above():
    assert _lines(bounds.square_relaxation(*_interval(1.0, 3.0))) == _near([4.0, -4.0, 4.0, -3.0])


@pytest.mark.parametrize(
    "low, high",
    [
        (-2.0, -1.0),  # ends on a bound: below
        (1.5, 2.0),  # above
        (-1.0, 1.5),  # inside, both ends on the bounds
        (-1.0, -1.0 + 5e-10),  # inside, narrower than NARROW
        (1.5 - 5e-10, 1.5),
        (-1.0 - 2e-10, -1.0 + 5e-10),  # across a bound, narrower than NARROW
        (1.5 - 2e-10, 1.5 + 5e-10),
        (-2.0, 1.5),  # across one bound, ending on the other
        (-1.0, 2.0),
    ],
)
def test_clip_holds_and_touches_where_the_interval_meets_its_bounds(low, high):
    """Intervals that end on a clip bound or are narrower than ``NARROW``, where the
    pieces meet: the relaxation contains the clip at the end points and the midpoint
    (within the slack's 1e-11) and touches it."""
    relax, function = RELAXATIONS["clip"]
    a_low, b_low, a_up, b_up = (part[0] for part in relax(*_interval(low, high)))
    z = np.array([low, high, (low + high) / 2])
    value = function(z)
    assert np.all(a_low * z + b_low <= value) and np.all(value <= a_up * z + b_up)
    assert np.min(a_up * z + b_up - value) <= 1e-11
    assert np.min(value - (a_low * z + b_low)) <= 1e-11


@pytest.mark.parametrize(
    "low, high, lines",
    [
        (-3.0, -2.0, [0.0, -1.0, 0.0, -1.0]),  # below: the lower bound
        (2.0, 3.0, [0.0, 1.5, 0.0, 1.5]),  # above: the upper bound
        (-0.5, 1.0, [1.0, 0.0, 1.0, 0.0]),  # inside: the identity
        (-2.0, 1.0, [1.0, 0.0, 2 / 3, 1 / 3]),  # across -1: chord above, v below
        (-1.8, -0.5, [0.0, -1.0, 0.5 / 1.3, -1.0 + 1.8 * 0.5 / 1.3]),  # -1 below
        (0.0, 3.0, [0.5, 0.0, 1.0, 0.0]),  # across 1.5: chord below, v above
        (1.0, 2.5, [0.5 / 1.5, 1.0 - 0.5 / 1.5, 0.0, 1.5]),  # 1.5 above
        (-3.0, 4.0, [0.5, -0.5, 2.5 / 4.5, -1.0 + 3.0 * 2.5 / 4.5]),  # across both
        (-1.0, -1.0 + 5e-10, [1.0, 0.0, 1.0, 0.0]),  # inside, narrow, on a bound
        (1.5 - 5e-10, 1.5, [1.0, 0.0, 1.0, 0.0]),
    ],
)
def test_clip_is_exact_on_one_piece_and_chords_across(low, high, lines):
    relaxation = bounds.clip_relaxation(*_interval(low, high), np.array([-1.0]), np.array([1.5]))
    assert _lines(relaxation) == _near(lines)


def test_clip_across_a_bound_on_an_interval_exactly_narrow():
    """``clip(v, 0, 1)`` on ``[−NARROW/2, NARROW/2]`` (a width of exactly ``NARROW``): no
    chord, the constant ``clip(high)`` above, which holds at ``high``."""
    half = bounds.NARROW / 2
    low, high = np.array([-half]), np.array([half])
    a_low, b_low, a_up, b_up = bounds.clip_relaxation(low, high, np.zeros(1), np.ones(1))
    assert a_up[0] * half + b_up[0] >= half and a_low[0] * -half + b_low[0] <= 0.0


def test_clip_across_both_bounds_on_other_bounds():
    """``clip(v, −2, 1)`` on ``[−3, 2]``: below, the line through ``(−2, −2)`` and
    ``(2, 1)``; above, the line through ``(−3, −2)`` and ``(1, 1)``."""
    relaxation = bounds.clip_relaxation(*_interval(-3.0, 2.0), np.array([-2.0]), np.array([1.0]))
    assert _lines(relaxation) == _near([0.75, -0.5, 0.75, 0.25])


def _box() -> bounds.AffineBounds:
    """``s ∈ [−0.5, 1.5] × [0.5, 1.5]``."""
    return bounds.AffineBounds.of_input(np.array([[0.5, 1.0]]), np.array([[1.0, 0.5]]))


def _two_boxes() -> bounds.AffineBounds:
    """Two boxes at once: ``[−0.5, 1.5] × [0.5, 2.5]`` and ``[1, 3] × [−2, 0]``."""
    return bounds.AffineBounds.of_input(np.array([[0.5, 1.5], [2.0, -1.0]]), np.ones((2, 2)))


def test_affine_maps_are_exact_and_their_interval_is_hoelders():
    z = _box().affine(np.array([[1.0, -2.0], [0.5, 0.0]]), np.array([0.5, -1.0]))
    low, high = z.interval()
    # 1·s₀ − 2 s₁ + 0.5 = −1 ± (1 + 1);  0.5 s₀ − 1 = −0.75 ± 0.5
    assert low[0] == pytest.approx([-3.0, -1.25]) and high[0] == pytest.approx([1.0, -0.25])
    assert z.lower_coef[0] == pytest.approx(np.array([[1.0, 0.5], [-2.0, 0.0]]))
    assert z.upper_off[0] == pytest.approx([0.5, -1.0])
    both = z.columns([1]).concat(z.columns([0])).plus(z.columns([1, 1]))
    assert both.interval()[0][0] == pytest.approx([-2.5, -4.25])
    assert both.interval()[1][0] == pytest.approx([-0.5, 0.75])
    # a negative weight takes the lower offset into the upper bound: −(s₀ − 2 s₁ + 0.5)
    negated = z.affine(np.array([[-1.0, 0.0]]))
    assert negated.lower_off[0] == pytest.approx([-0.5])
    assert negated.upper_off[0] == pytest.approx([-0.5])
    assert [v[0, 0] for v in negated.interval()] == pytest.approx([-1.0, 3.0])


def test_concat_and_plus_keep_each_box_of_a_batch():
    """Over two boxes, ``[s₁, s₀] + [s₀, s₀]`` keeps each box's bounds apart:
    ``[s₁ + s₀, 2 s₀]`` ranges over ``[0, 4] × [−1, 3]`` and ``[−1, 3] × [2, 6]``."""
    s = _two_boxes()
    out = s.columns([1]).concat(s.columns([0])).plus(s.columns([0, 0]))
    assert out.lower_coef.shape == out.upper_coef.shape == (2, 2, 2)
    assert out.lower_off.shape == out.upper_off.shape == (2, 2)
    low, high = out.interval()
    assert low.tolist() == [[0.0, -1.0], [-1.0, 2.0]]
    assert high.tolist() == [[4.0, 3.0], [3.0, 6.0]]


def test_a_negative_weight_takes_the_upper_relaxation_into_the_lower_bound():
    """``−2 relu(s₀)`` on ``s₀ ∈ [−0.5, 1.5]``: relu between ``s₀`` and the chord
    ``0.75 s₀ + 0.375``, so ``−1.5 s₀ − 0.75 ≤ −2 relu(s₀) ≤ −2 s₀``."""
    s0 = _box().columns([0])
    relu = s0.relaxed(bounds.relu_relaxation(*s0.interval()))
    out = relu.affine(np.array([[-2.0]]))
    assert out.lower_coef[0, :, 0] == pytest.approx([-1.5, 0.0])
    assert out.lower_off[0] == pytest.approx([-0.75])
    assert out.upper_coef[0, :, 0] == pytest.approx([-2.0, 0.0])
    assert out.upper_off[0] == pytest.approx([0.0], abs=TOLERANCE)
    # the relaxation's slope sign: a decreasing g takes z's upper bound into its lower
    flipped = relu.relaxed((-np.ones((1, 1)), np.zeros((1, 1)), -np.ones((1, 1)), np.ones((1, 1))))
    assert flipped.lower_coef[0, :, 0] == pytest.approx([-0.75, 0.0])
    assert flipped.lower_off[0] == pytest.approx([-0.375])
    assert flipped.upper_coef[0, :, 0] == pytest.approx([-1.0, 0.0])
    assert flipped.upper_off[0] == pytest.approx([1.0])
    # and an increasing g keeps each bound on its side
    kept = relu.relaxed((np.ones((1, 1)), np.zeros((1, 1)), np.ones((1, 1)), np.zeros((1, 1))))
    assert kept.lower_coef[0, :, 0] == pytest.approx([1.0, 0.0])
    assert kept.upper_coef[0, :, 0] == pytest.approx([0.75, 0.0])
    assert kept.upper_off[0] == pytest.approx([0.375])


def test_product_bounds_are_the_mean_mccormick_planes():
    """On ``x ∈ [−0.5, 1.5]``, ``y ∈ [0.5, 2.5]`` (midpoints 0.5, 1.5):
    ``1.5 x + 0.5 y − (lx ly + ux uy)/2 ≤ x y ≤ 1.5 x + 0.5 y − (lx uy + ux ly)/2``, the
    offsets widened by ``4 SLACK (1 + max|x| max|y|)``; on the second box
    ``x ∈ [1, 3]``, ``y ∈ [−2, 0]`` (midpoints 2, −1) likewise."""
    box = _two_boxes()
    xy = bounds.product_bounds(box.columns([0]), box.columns([1]))
    assert xy.lower_coef[:, :, 0].tolist() == xy.upper_coef[:, :, 0].tolist()
    assert xy.lower_coef[:, :, 0].tolist() == [[1.5, 0.5], [-1.0, 2.0]]
    exact_low = [-(-0.25 + 3.75) / 2, -(-2.0 + 0.0) / 2]
    exact_up = [-(-1.25 + 0.75) / 2, -(0.0 - 6.0) / 2]
    slack = 4 * bounds.SLACK * (1 + np.array([1.5 * 2.5, 3.0 * 2.0]))
    assert exact_low - xy.lower_off[:, 0] == pytest.approx(slack, rel=1e-3, abs=0)
    assert xy.upper_off[:, 0] - exact_up == pytest.approx(slack, rel=1e-3, abs=0)
