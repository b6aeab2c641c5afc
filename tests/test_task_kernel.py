"""The compiled task kernel (``benchmark/plants/task_kernel.c``) against NumPy: errors with
their angles wrapped as ``np.mod(e + π, 2π) − π``, the three boxes' flags, and the settling
of a batch's rows after a plant step, bit for bit, on random values and on the edges
(boundaries, multiples of π, signed zeros, NaN and infinities)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from benchmark.plants import task_kernel
from benchmark.plants.task_kernel import ENDED_FAILED, ENDED_FALL, ENDED_UNBOUNDED, Settle

EDGES = np.array(
    [0.0, -0.0, np.pi, -np.pi, 2 * np.pi, -2 * np.pi, 3 * np.pi, np.nextafter(np.pi, 0),
     np.nextafter(-np.pi, 0), 1e300, -1e300, 5e-324, np.nan, np.inf, -np.inf, 1e16, -7.5]
)  # fmt: skip


def numpy_errors(states: np.ndarray, set_points: np.ndarray, wrapped: list[int]) -> np.ndarray:
    with np.errstate(invalid="ignore"):  # inf - inf, inf mod 2π: NaN, as the kernel gives
        error = states - set_points
        error[..., wrapped] = np.mod(error[..., wrapped] + np.pi, 2.0 * np.pi) - np.pi
    return error


def numpy_outside(errors: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """(3, ...) bool: outside each box (low, high broadcast as (3, ..., n))."""
    return ~((errors >= low) & (errors <= high)).all(axis=-1)


def assert_same_doubles(a: np.ndarray, b: np.ndarray) -> None:
    np.testing.assert_array_equal(a, b)  # NaN where NaN
    np.testing.assert_array_equal(np.signbit(a), np.signbit(b))


def test_errors_are_numpys_with_the_angles_wrapped():
    rng = np.random.default_rng(0)
    states = np.concatenate([rng.normal(0.0, 10.0, (500, 4)), rng.choice(EDGES, (500, 4))])
    set_points = np.concatenate([rng.normal(0.0, 3.0, (500, 4)), rng.choice(EDGES, (500, 4))])
    for wrapped in ([], [2], [0, 3]):
        wrap = task_kernel.wrap_mask(4, tuple(wrapped))
        expected = numpy_errors(states, set_points, wrapped)
        assert_same_doubles(task_kernel.errors_of(states, set_points, wrap), expected)
        one = set_points[7]  # one set point for every state
        assert_same_doubles(
            task_kernel.errors_of(states, one, wrap), numpy_errors(states, one, wrapped)
        )
        shaped = states.reshape(10, 100, 4)  # any leading shape
        assert_same_doubles(
            task_kernel.errors_of(shaped, one, wrap), numpy_errors(shaped, one, wrapped)
        )


def test_the_flags_are_numpys_boxes():
    rng = np.random.default_rng(1)
    low = np.array([[-1.0, -2.0, -np.inf, -0.5], [-3.0, -4.0, -np.inf, -1.0], [-5.0] * 4])
    high = -low[:, ::-1].copy()
    errors = rng.uniform(-6.0, 6.0, (2000, 4))
    errors[:40] = rng.choice(np.concatenate([low.ravel(), high.ravel(), EDGES]), (40, 4))
    flags = task_kernel.classify(errors, low, high)
    outside = numpy_outside(errors, low[:, None], high[:, None])
    for b, bit in enumerate((task_kernel.UNSAFE, task_kernel.FALLEN, task_kernel.OUT_OF_BOUNDS)):
        np.testing.assert_array_equal(flags & bit != 0, outside[b])
    own_low = low[:, None] + rng.uniform(-0.5, 0.5, (3, 2000, 4))  # each error's own boxes
    own_high = high[:, None] + rng.uniform(-0.5, 0.5, (3, 2000, 4))
    own = task_kernel.classify(errors, own_low, own_high)
    expected = numpy_outside(errors, own_low, own_high)
    np.testing.assert_array_equal(own, expected[0] * 1 + expected[1] * 2 + expected[2] * 4)
    assert task_kernel.classify(np.array([0.0, np.nan, 0.0, 0.0]), low, high) == 7


@pytest.mark.parametrize("terminate_on_violation", [False, True])
def test_settling_rows_is_the_step_in_numpy(terminate_on_violation):
    rng = np.random.default_rng(2)
    size, n, episode_steps = 12, 3, 5
    states = rng.normal(0.0, 2.0, (size, n))
    states[3, 1] = np.nan
    set_points = rng.normal(0.0, 0.5, (size, n))
    errors = rng.normal(0.0, 1.0, (size, n))
    low = np.array([[-1.0] * n, [-2.5] * n, [-4.0] * n])[:, None] + np.zeros((3, size, n))
    low[1, 5] = -np.inf  # slot 5 cannot fall
    high = -low.copy()
    steps = rng.integers(0, episode_steps, size)
    wrapped = [2]
    before = errors.copy(), steps.copy()
    settle = Settle(
        states,
        set_points,
        errors,
        (low, high),
        steps,
        task_kernel.wrap_mask(n, tuple(wrapped)),
        episode_steps,
        terminate_on_violation,
    )
    rows = np.array([9, 0, 3, 5, 7, 1, 11], dtype=np.int64)
    failed = np.array([False, False, False, False, True, False, True])
    ended = settle(len(rows), rows.ctypes.data, failed.ctypes.data)

    new = numpy_errors(states[rows], set_points[rows], wrapped)
    new[failed] = before[0][rows[failed]]  # a failed step keeps the last error
    outside = numpy_outside(new, low[:, rows], high[:, rows])
    violations = outside[0] | failed
    unbounded = outside[2] & ~failed
    ended_badly = failed | unbounded | outside[1]
    how = np.where(failed, ENDED_FAILED, np.where(unbounded, ENDED_UNBOUNDED, ENDED_FALL))
    k = len(rows)
    assert_same_doubles(errors[rows], new)
    untouched = np.setdiff1d(np.arange(size), rows)
    np.testing.assert_array_equal(errors[untouched], before[0][untouched])
    np.testing.assert_array_equal(steps[rows], before[1][rows] + 1)
    np.testing.assert_array_equal(steps[untouched], before[1][untouched])
    np.testing.assert_array_equal(settle.truncated[:k], steps[rows] >= episode_steps)
    np.testing.assert_array_equal(settle.violations[:k], violations)
    np.testing.assert_array_equal(settle.rewards[:k], 1.0 - violations)
    expected_end = ended_badly | violations if terminate_on_violation else ended_badly
    np.testing.assert_array_equal(settle.terminated[:k], expected_end)
    np.testing.assert_array_equal(settle.ended[:k], np.where(ended_badly, how, 0))
    assert ended == ended_badly.sum() and ended_badly[2] and settle.ended[2] == ENDED_UNBOUNDED
    assert settle(3, None, None) == (settle.ended[:3] != 0).sum()  # rows 0, 1, 2 and none failed
    np.testing.assert_array_equal(steps[:3], [before[1][0] + 2, before[1][1] + 2, before[1][2] + 1])


def test_an_array_not_as_the_batch_keeps_it_is_refused():
    errors = np.zeros((2, 3))
    boxes = np.zeros((3, 2, 3)), np.zeros((3, 2, 3))
    wrap = task_kernel.wrap_mask(3, ())
    with pytest.raises(ValueError, match="C-contiguous int64 array"):
        Settle(errors, errors, errors, boxes, np.zeros(2, dtype=np.int32), wrap, 5, False)


def test_a_start_is_the_error_and_its_flags():
    rng = np.random.default_rng(3)
    low = np.array([[-1.0, -2.0, -3.0], [-2.0, -3.0, -4.0], [-5.0, -5.0, -5.0]])
    high = -low
    set_point = np.array([0.5, -0.5, 3.0])
    wrap = task_kernel.wrap_mask(3, (2,))
    start = task_kernel.Start(set_point, wrap, (low, high))
    for state in [*rng.normal(0.0, 3.0, (200, 3)), rng.choice(EDGES, 3)]:
        error, flags = start(state)
        assert_same_doubles(error, numpy_errors(state, set_point, [2]))
        outside = numpy_outside(error, low, high)
        assert flags == outside[0] * 1 + outside[1] * 2 + outside[2] * 4


def test_a_task_that_started_an_episode_pickles():
    from benchmark.plants.plant_file import load_plant_definition

    task = load_plant_definition("cartpole").task
    state = np.array([0.1, -0.2, 0.05, 0.3])
    before = task.start_of(state)
    again = pickle.loads(pickle.dumps(task))  # as the runner sends it to a worker
    after = again.start_of(state)
    assert_same_doubles(after[0], before[0])
    assert after[1] == before[1]
