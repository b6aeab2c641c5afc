"""Metric definitions: steps-to-safe, violation AUC, margins and episode outcomes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmark.plants.linear_model import LinearModel
from benchmark.plants.task import TaskSpec
from benchmark.report.metrics import (
    OUTCOMES,
    episode_metrics,
    safety_margins,
    steps_to_safe,
    violation_auc,
)
from benchmark.safety.design import SafetyDesign

STEPS = np.array([0, 100, 200, 300, 400])


@pytest.mark.parametrize(
    ("rates", "expected"),
    [
        ([0.0, 0.0, 0.0, 0.0, 0.0], 0.0),
        ([1.0, 0.5, 0.0, 0.0, 0.0], 200.0),
        ([1.0, 0.0, 0.2, 0.0, 0.0], 300.0),  # a relapse resets the count
        ([1.0, 0.0, 0.0, 0.0, 0.1], math.nan),  # unsafe at the last checkpoint: never
    ],
)
def test_steps_to_safe(rates, expected):
    got = steps_to_safe(STEPS, np.array(rates))
    assert (math.isnan(got) and math.isnan(expected)) or got == expected


def test_violation_auc_is_a_normalised_area():
    assert violation_auc(STEPS, np.zeros(5)) == 0.0
    assert violation_auc(STEPS, np.ones(5)) == 1.0
    assert violation_auc(STEPS, np.array([1.0, 0, 0, 0, 0])) == pytest.approx(0.125)


def test_safety_margins():
    low, high = np.array([-1.0, -np.inf]), np.array([1.0, np.inf])
    errors = np.array([[0.0, 5.0], [0.5, -9.0], [1.0, 0.0], [-2.0, 0.0]])
    np.testing.assert_allclose(safety_margins(errors, low, high), [1.0, 0.5, 0.0, -1.0])


def _design() -> SafetyDesign:
    model = LinearModel(
        A=np.eye(2), B=np.ones((2, 1)), dt=0.1, state_names=("a", "b"), action_names=("u",)
    )
    return SafetyDesign(
        model=model,
        F=np.zeros((1, 2)),
        P=np.eye(2),
        alpha=0.9,
        beta=None,
        box={"a": 1.0, "b": 1.0},
        solver="CLARABEL",
        status="optimal",
        solve_time_s=0.0,
    )


def _task() -> TaskSpec:
    box, wide = np.ones(2), np.full(2, 10.0)
    return TaskSpec(
        set_point=np.zeros(2),
        safety_low=-box,
        safety_high=box,
        failure_low=-wide,
        failure_high=wide,
        reset_low=np.zeros(2),
        reset_high=np.zeros(2),
        state_low=-wide,
        state_high=wide,
        episode_steps=10,
    )


def test_episode_outcomes():
    design, task = _design(), _task()

    def metrics(errors, failure=None):
        return episode_metrics(np.asarray(errors, dtype=float), task, failure, design, 0.1, 0)

    stayed = metrics([[0.5, 0.0], [0.4, 0.0], [0.3, 0.0]])
    assert stayed["outcome"] == OUTCOMES[0] and not stayed["violated"]
    assert stayed["theorem53_share"] == 1.0 and stayed["return"] > 0
    left = metrics([[0.5, 0.0], [0.9, 0.6], [0.3, 0.0]])  # outside Ω, inside the box
    assert left["outcome"] == OUTCOMES[1] and left["in_envelope_start"]
    violated = metrics([[0.5, 0.0], [1.2, 0.0], [0.3, 0.0]])
    assert violated["outcome"] == OUTCOMES[2] and violated["violating_steps"] == 1
    assert violated["time_to_violation_s"] == pytest.approx(0.1)
    assert violated["worst_margin"] == pytest.approx(-0.2)
    fell = metrics([[0.5, 0.0], [0.6, 0.0]], failure="fall")
    assert fell["fell"] and fell["violated"] and not fell["plant_failure"]
    broke = metrics([[0.5, 0.0]], failure="FMU cartpole: doStep returned FMI status 3")
    assert broke["plant_failure"] and broke["length"] == 0
    assert stayed["tracking_rms"] == pytest.approx(np.sqrt((0.4**2 + 0.3**2) / 2))
