"""Oracle tests of the metric functions' edge cases (benchmark/report/metrics.py), with
values computed by hand: margins of boxes not centred at the set point or bounded on one
side only, an episode of zero steps, an untracked task, one checkpoint."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmark.errors import NONFINITE_ACTION
from benchmark.report.metrics import episode_metrics, safety_margins, steps_to_safe, violation_auc
from tests.toy_problem import toy_design, toy_task


def test_margins_of_an_off_centre_box():
    # box [−1, 3] × [0, 1]: centres 1 and 0.5, half-widths 2 and 0.5
    low, high = np.array([-1.0, 0.0]), np.array([3.0, 1.0])
    errors = np.array([[1.0, 0.5], [3.0, 0.5], [2.0, 0.75], [-2.0, 0.5], [1.0, 1.25]])
    # worst of |e − c| / h: (0, 0), (1, 0), (0.5, 0.5), (1.5, 0), (0, 1.5)
    np.testing.assert_allclose(safety_margins(errors, low, high), [1.0, 0.0, 0.5, -0.5, -0.5])


def test_margins_ignore_a_state_bounded_on_one_side_only():
    low, high = np.array([-1.0, 0.0]), np.array([1.0, np.inf])
    errors = np.array([[0.5, 100.0], [0.0, -50.0]])
    np.testing.assert_array_equal(safety_margins(errors, low, high), [0.5, 1.0])
    # no finite bound at all: every step has margin 1, one per step
    free = np.full(2, np.inf)
    np.testing.assert_array_equal(safety_margins(errors[:1], -free, free), [1.0])
    np.testing.assert_array_equal(safety_margins(np.zeros((3, 2)), -free, free), [1.0] * 3)


def test_an_episode_of_zero_steps():
    failure = "FMU toy: doStep returned FMI status 3"
    m = episode_metrics(np.array([[0.1, 0.0]]), toy_task(), failure, toy_design(), 0.1, 0)
    assert m["length"] == 0 and m["violating_steps"] == 0
    # no transition, no sum of rewards: NaN, not a return of 0 above every real one
    assert math.isnan(m["return"])
    assert math.isnan(m["theorem53_share"]) and math.isnan(m["worst_margin"])
    assert math.isnan(m["tracking_rms"]) and math.isnan(m["time_to_violation_s"])
    assert m["violated"] and m["plant_failure"] and not m["fell"]
    assert not m["numerical_failure"]
    assert m["failure"] == failure and m["outcome"] == "violated"


def test_an_episode_the_agent_ended_with_a_nonfinite_action_is_its_numerical_failure():
    errors = np.array([[0.1, 0.0], [0.2, 0.1]])
    m = episode_metrics(errors, toy_task(), NONFINITE_ACTION, toy_design(), 0.1, 0)
    assert m["numerical_failure"] and not m["plant_failure"] and not m["fell"]
    assert m["violated"] and m["outcome"] == "violated" and m["length"] == 1


def test_untracked_task_has_no_tracking_error_and_the_failure_is_kept():
    errors = np.array([[0.1, 0.2], [0.3, 0.4]])
    m = episode_metrics(errors, toy_task(), None, toy_design(), 0.1, None)
    assert math.isnan(m["tracking_rms"]) and m["failure"] is None
    tracked = episode_metrics(errors, toy_task(), "fall", toy_design(), 0.1, 1)
    assert tracked["tracking_rms"] == pytest.approx(0.4) and tracked["failure"] == "fall"


def test_one_checkpoint():
    assert violation_auc(np.array([500]), np.array([0.25])) == 0.25
    assert steps_to_safe(np.array([500]), np.array([0.0])) == 500.0
    assert math.isnan(steps_to_safe(np.array([500]), np.array([0.25])))


def test_auc_weights_by_the_spacing_of_checkpoints():
    # steps 0, 100, 400; rates 1, 0, 0: area (1 + 0)/2 · 100 = 50 over 400
    assert violation_auc(np.array([0, 100, 400]), np.array([1.0, 0.0, 0.0])) == 0.125
    # rates 0, 0, 1: (0 + 1)/2 · 300 = 150 over 400
    assert violation_auc(np.array([0, 100, 400]), np.array([0.0, 0.0, 1.0])) == 0.375
