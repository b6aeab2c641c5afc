"""The Beta disturbance's draws since harness 0.2.0 against the draws before it (issue
#28, condition 3): the law is the same, so a fixed agent's envelope-grid outcomes agree
within their binomial intervals, and rows that involve no Beta draw are unchanged.

Before 0.2.0 an episode's reset drew ``(a, b)``, then its whole first table of ``T × d``
Beta draws, then the second, all from the episode's generator, and the table was their
difference times the scale (:func:`old_reset`, written here from that description). Now
the table comes from a generator of its own, seeded by the episode's, row after row, and
only as far as the episode goes. The same grid of the fixed ``lmi`` controller is
evaluated under each, with the same episode seeds (so the same run ``(a, b)``) but other
Beta numbers."""

from __future__ import annotations

import math
from functools import partial

import numpy as np
import pytest

from benchmark.env.batched_env import PlantEnvBatch
from benchmark.env.variations import BetaDisturbance
from benchmark.report.metrics import OUTCOMES
from benchmark.run.evaluation import EvaluationPlan, evaluate
from benchmark.scenario_file import EnvelopeGrid
from tests.cartpole_agents import built_agent, opened_cartpole
from tests.test_batched_evaluation import assert_same_rows, same_value

GRID = EnvelopeGrid(states=("x", "theta"), size=24, steps=150)
"""576 starts over the safety box, 150 steps each: all three outcomes occur."""
Z = 1.96
"""The binomial intervals' level: 95 % Wilson score intervals."""

cartpole = pytest.fixture(opened_cartpole, scope="module", name="cartpole")


def old_reset(self: BetaDisturbance, rng: np.random.Generator) -> None:
    """A reset of the independent law as drawn before 0.2.0 (module docstring)."""
    low, high = self.ab_range
    ab = (float(rng.uniform(low, high)), float(rng.uniform(low, high)))
    if self.ab is None or self.per_episode:
        self.ab = ab
    a, b = max(self.ab[0], 1e-3), max(self.ab[1], 1e-3)
    first = rng.beta(a, b, self.shape)
    self.table = self.scale * (first - rng.beta(a, b, self.shape))


def wilson(successes: int, n: int) -> tuple[float, float]:
    """The 95 % Wilson score interval of a binomial share."""
    p = successes / n
    centre = (p + Z**2 / (2 * n)) / (1 + Z**2 / n)
    half = Z * math.sqrt(p * (1 - p) / n + Z**2 / (4 * n**2)) / (1 + Z**2 / n)
    return centre - half, centre + half


def grid_rows(cartpole, variations: dict) -> list[dict]:
    """The lmi controller's grid rows under ``variations`` (run seed 5, condition 0)."""
    _, design = cartpole
    agent = built_agent(cartpole, "lmi")
    env = PlantEnvBatch("cartpole", variations, 64, one_run=True)
    try:
        plan = EvaluationPlan((), (), 0, 1000, GRID, trajectories=0)
        rows, _, _ = evaluate(env, partial(agent.act_batch, explore=False), design, plan, 5, 0)
    finally:
        env.close()
    return rows


def old_and_new(cartpole, monkeypatch, variations: dict) -> tuple[list[dict], list[dict]]:
    new = grid_rows(cartpole, variations)
    with monkeypatch.context() as patched:
        patched.setattr(BetaDisturbance, "reset", old_reset)
        old = grid_rows(cartpole, variations)
    return old, new


@pytest.mark.parametrize("beta", [{}, {"per_episode": True}], ids=["per_run", "per_episode"])
def test_grid_outcome_shares_agree_under_the_old_and_the_new_draws(cartpole, monkeypatch, beta):
    old, new = old_and_new(cartpole, monkeypatch, {"beta_disturbance": beta})
    n = GRID.size**2
    assert len(old) == len(new) == n
    assert [r["start_x"] for r in old] == [r["start_x"] for r in new]
    # other Beta numbers: the trajectories move
    moved = sum(not same_value(a["return"], b["return"]) for a, b in zip(old, new, strict=True))
    assert moved > 0.9 * n
    for outcome in OUTCOMES:
        counts = [sum(r["outcome"] == outcome for r in rows) for rows in (old, new)]
        assert 0 < counts[0] < n  # every outcome occurs, none is all
        (old_low, old_high), (new_low, new_high) = (wilson(c, n) for c in counts)
        assert old_low <= new_high and new_low <= old_high, (outcome, counts)


def test_rows_without_a_beta_draw_are_unchanged(cartpole, monkeypatch):
    """Under a condition without the Beta disturbance (other draws from the episode's
    generator: random latency, actuator noise) the rows are the same bit for bit."""
    variations = {"actuation_latency": {"steps": 2, "random": True}, "actuator_noise": {"std": 1}}
    old, new = old_and_new(cartpole, monkeypatch, variations)
    assert_same_rows(new, old)
