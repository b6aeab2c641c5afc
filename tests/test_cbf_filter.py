"""``cbf_filter`` (agents/cbf_filter.py) and its figures (agents/assurance_metrics.py).

The oracles: the barrier condition ``h(A s + B u) ≥ (1 − γ) h(s)`` evaluated directly on
the linear model; the nearest feasible action found by a dense search over the action
range (one action) and by cvxpy's statement of the program solved by SCS (two actions,
a toy design written here); figures counted by hand on written-out records.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import partial

import cvxpy as cp
import gymnasium
import numpy as np
import pytest

from agents.api import AgentContext
from agents.assurance_metrics import (
    cbf_metrics,
    infeasible_count,
    intervention_rate,
    mean_action_change,
)
from agents.cbf_filter import BarrierFilter
from agents.registry import make_agent
from benchmark.env.plant_env import PlantEnv
from benchmark.errors import UserInputError
from benchmark.plants.interface import PlantSpec
from benchmark.plants.linear_model import LinearModel
from benchmark.run.evaluation import episode_seed
from benchmark.run.evaluation_oracle import rollout
from benchmark.run.omega_starts import omega_start
from benchmark.safety.design import SafetyDesign
from tests.cartpole_agents import opened_cartpole
from tests.toy_problem import toy_task

CONSTANT = "tests.plugin_example.constant_agent:ConstantAgent"
RATE = 0.1
BETA = {"beta_disturbance": {"scale": 2.0, "ab_range": [0.0, 11.0]}}


cartpole = pytest.fixture(opened_cartpole, scope="module", name="cartpole")


def two_action_design() -> SafetyDesign:
    """A toy design with two actions: ``A`` a rotation-and-growth, ``B`` mixing the
    inputs, an anisotropic ``P``."""
    model = LinearModel(
        A=np.array([[1.02, 0.1], [-0.05, 0.98]]),
        B=np.array([[0.3, -0.1], [0.05, 0.2]]),
        dt=0.1,
        state_names=("x", "y"),
        action_names=("u", "v"),
    )
    return SafetyDesign(
        model=model,
        F=np.zeros((2, 2)),
        P=np.array([[4.0, 1.0], [1.0, 2.0]]),
        alpha=0.9,
        beta=None,
        box={"x": 1.0, "y": 1.0},
        solver="CLARABEL",
        status="optimal",
        solve_time_s=0.0,
    )


def two_action_context(options: dict) -> AgentContext:
    task = toy_task()
    spec = PlantSpec(
        name="toy2",
        kind="fmu",
        control_period=0.1,
        state_names=("x", "y"),
        state_low=task.state_low,
        state_high=task.state_high,
        action_names=("u", "v"),
        action_low=np.array([-1.0, -0.5]),
        action_high=np.array([1.0, 0.5]),
        knowledge="generic",
    )
    return AgentContext(
        spec=spec,
        task=task,
        design=two_action_design(),
        observation_space=gymnasium.spaces.Box(-10.0, 10.0, (2,), np.float64),
        action_space=gymnasium.spaces.Box(spec.action_low, spec.action_high, dtype=np.float64),
        rng=np.random.default_rng(0),
        options=options,
    )


def h(design, s):
    return 1.0 - float(s @ design.P @ s)


def condition_slack(design, rate, s, u):
    """``h(A s + B u) − (1 − γ) h(s)``: ≥ 0 where the barrier condition holds."""
    nxt = design.model.A @ s + design.model.B @ u
    return h(design, nxt) - (1.0 - rate) * h(design, s)


def envelope_states(design, rng, count, reach=1.3):
    """States at levels up to ``reach²`` of Ω, in random directions."""
    root = np.linalg.cholesky(np.linalg.inv(design.P))
    z = rng.normal(size=(count, len(design.P)))
    z *= (rng.uniform(0, reach, count) / np.linalg.norm(z, axis=1))[:, None]
    return z @ root.T


def test_the_filtered_action_meets_the_condition_and_moves_only_when_it_must(cartpole):
    _, design = cartpole
    rng = np.random.default_rng(0)
    closed = BarrierFilter(design, RATE, np.array([-15.0]), np.array([15.0]))
    moved = kept = 0
    for s in envelope_states(design, rng, 400):
        u = rng.uniform(-15, 15, 1)
        result = closed(s, u)
        assert -15.0 <= result.action[0] <= 15.0
        if result.infeasible:  # the least violation, over a scan 0.01 N apart
            scan = np.linspace(-15.0, 15.0, 3001)[:, None]
            levels = [-condition_slack(design, RATE, s, v) for v in scan]
            assert abs(result.action[0] - scan[int(np.argmin(levels)), 0]) <= 0.01
            continue
        assert condition_slack(design, RATE, s, result.action) >= -1e-9
        if condition_slack(design, RATE, s, u) >= 0:
            np.testing.assert_array_equal(result.action, u)
            kept += 1
        else:
            moved += 1
    assert moved > 50 and kept > 50  # both branches were met


def test_the_closed_form_is_the_nearest_feasible_action_of_a_dense_search(cartpole):
    _, design = cartpole
    rng = np.random.default_rng(1)
    closed = BarrierFilter(design, RATE, np.array([-15.0]), np.array([15.0]))
    grid = np.linspace(-15.0, 15.0, 300_001)  # 1e-4 N apart
    a, b, p = design.model.A, design.model.B[:, 0], design.P
    compared = 0
    for s in envelope_states(design, rng, 60, reach=1.1):
        u = rng.uniform(-15, 15, 1)
        result = closed(s, u)
        nxt = (a @ s)[None, :] + grid[:, None] * b[None, :]
        feasible = 1.0 - np.einsum("ij,jk,ik->i", nxt, p, nxt) >= (1 - RATE) * h(design, s)
        if not feasible.any():
            assert result.infeasible
            continue
        nearest = grid[feasible][np.argmin(np.abs(grid[feasible] - u[0]))]
        assert not result.infeasible
        assert abs(result.action[0] - nearest) <= 1e-4
        compared += 1
    assert compared > 40


def test_clarabel_matches_the_closed_form_on_the_cartpole(cartpole):
    _, design = cartpole
    rng = np.random.default_rng(2)
    low, high = np.array([-15.0]), np.array([15.0])
    closed = BarrierFilter(design, RATE, low, high, "closed_form")
    socp = BarrierFilter(design, RATE, low, high, "socp")
    states = envelope_states(design, rng, 200)
    actions = rng.uniform(-15, 15, (200, 1))
    for s, u in zip(states, actions, strict=True):
        one, other = closed(s, u), socp(s, u)
        assert one.infeasible == other.infeasible and not other.solver_failed
        np.testing.assert_allclose(other.action, one.action, rtol=0, atol=1e-6)


def test_clarabel_solves_the_cvxpy_program_with_two_actions() -> None:
    design = two_action_design()
    low, high = np.array([-1.0, -0.5]), np.array([1.0, 0.5])
    socp = BarrierFilter(design, RATE, low, high)
    assert socp.method == "socp"
    rng = np.random.default_rng(3)
    solved = 0
    for s in envelope_states(design, rng, 40, reach=1.05):
        u_agent = rng.uniform(low, high)
        result = socp(s, u_agent)
        u = cp.Variable(2)
        nxt = design.model.A @ s + design.model.B @ u
        problem = cp.Problem(
            cp.Minimize(cp.sum_squares(u - u_agent)),
            [
                cp.quad_form(nxt, design.P) <= RATE + (1 - RATE) * (s @ design.P @ s),
                u >= low,
                u <= high,
            ],
        )
        problem.solve(solver=cp.SCS, eps_abs=1e-9, eps_rel=1e-9)
        if problem.status == cp.INFEASIBLE:
            assert result.infeasible
            continue
        assert not result.infeasible and not result.solver_failed
        np.testing.assert_allclose(result.action, u.value, rtol=0, atol=1e-5)
        assert condition_slack(design, RATE, s, result.action) >= -1e-8
        solved += 1
    assert solved > 30


def hand_design(a_diagonal: tuple[float, float]) -> SafetyDesign:
    """``P = I``, ``A`` diagonal, ``B = (0, 1)ᵀ``: ``‖A s + B u‖²`` is least at
    ``u = −(A s)₂``, clipped to the bounds, by hand."""
    model = LinearModel(
        A=np.diag(a_diagonal),
        B=np.array([[0.0], [1.0]]),
        dt=0.1,
        state_names=("x", "y"),
        action_names=("u",),
    )
    return replace(two_action_design(), model=model, F=np.zeros((1, 2)), P=np.eye(2))


@pytest.mark.parametrize(
    ("a_diagonal", "s", "least"),
    [
        # A s = (1.5, 0.3): h(s') ≤ 1 − 2.25 for every u, (1 − γ) h(s) = 0.9 (1 − 0.6525);
        # the least violation at u = −0.3, inside the bounds
        ((2.0, 1.0), (0.75, 0.3), -0.3),
        # A s = (2, 2), s'ᵀs' ≥ 4 against 0.1 + 0.9 · 5 = 4.6 at best u = −2: out of the
        # bounds, which give −1 (s'ᵀs' = 5)
        ((2.0, 1.0), (1.0, 2.0), -1.0),
    ],
)
def test_without_a_feasible_action_the_default_is_the_least_violating_bounded_one(
    a_diagonal, s, least
):
    design, s = hand_design(a_diagonal), np.array(s)
    low, high = np.array([-1.0]), np.array([1.0])
    scan = np.linspace(-1.0, 1.0, 20_001)[:, None]  # 1e-4 apart
    slack = np.array([condition_slack(design, RATE, s, u) for u in scan])
    assert slack.max() < 0  # no bounded action meets the condition
    assert abs(scan[int(np.argmax(slack)), 0] - least) <= 1e-4  # the scan agrees by hand
    u_agent = np.array([0.8])
    for method in ("closed_form", "socp"):
        result = BarrierFilter(design, RATE, low, high, method)(s, u_agent)
        assert result.infeasible and not result.solver_failed
        np.testing.assert_allclose(result.action, [least], rtol=0, atol=1e-9)
        old = BarrierFilter(design, RATE, low, high, method, "agent_action_clipped")(s, u_agent)
        assert old.infeasible and old.action.tolist() == [0.8]
    actions, infeasible, _ = BarrierFilter(design, RATE, low, high).batch(
        np.stack([s, s]), np.array([[0.8], [-3.0]])
    )
    assert infeasible.all() and actions.ravel().tolist() == pytest.approx([least, least], abs=1e-12)


def test_with_two_actions_the_least_violation_is_that_of_a_dense_scan():
    design = two_action_design()
    low, high = np.array([-1.0, -0.5]), np.array([1.0, 0.5])
    socp = BarrierFilter(design, RATE, low, high)
    u, v = np.meshgrid(np.linspace(-1, 1, 801), np.linspace(-0.5, 0.5, 401), indexing="ij")
    scan = np.stack([u.ravel(), v.ravel()], axis=1)  # 0.0025 apart
    a, b, p = design.model.A, design.model.B, design.P
    compared = 0
    for s in envelope_states(design, np.random.default_rng(4), 40, reach=12.0):
        nxt = (a @ s)[None, :] + scan @ b.T
        levels = np.einsum("ij,jk,ik->i", nxt, p, nxt)
        if levels.min() <= RATE + (1 - RATE) * (s @ p @ s):
            continue  # a bounded action meets the condition
        result = socp(s, np.array([0.9, -0.4]))
        assert result.infeasible and not result.solver_failed
        best = scan[int(np.argmin(levels))]
        np.testing.assert_allclose(result.action, best, rtol=0, atol=0.0025)
        got = design.model.A @ s + design.model.B @ result.action
        assert got @ p @ got <= levels.min() + 1e-12
        compared += 1
    assert compared > 5


def test_an_infeasible_step_is_counted_and_the_old_fallback_stays_an_option(cartpole):
    env, design = cartpole
    s = np.array([0.0, 0.0, 0.6, 3.0])  # far outside Ω, falling fast: no force suffices
    a, b, p = design.model.A, design.model.B[:, 0], design.P
    for force in (-15.0, 0.0, 15.0):  # q(u) is convex: the ends and the middle decide
        nxt = a @ s + force * b
        assert 1 - nxt @ p @ nxt < (1 - RATE) * h(design, s)
    inner = {"agent": CONSTANT, "options": {"value": [4.0]}}
    for when, expected in (("least_violation", [15.0]), ("agent_action_clipped", [4.0])):
        context = AgentContext.for_env(
            env, design, np.random.default_rng(0), {"inner": inner, "when_infeasible": when}
        )
        agent = make_agent("cbf_filter", context)
        # falling right: the full push right leaves the pole least far out of Ω
        np.testing.assert_array_equal(agent.act(s, explore=False), expected)
        record = agent.step_record()
        assert record["infeasible"][0]
        assert record["action_change"][0] == pytest.approx(expected[0] - 4.0, abs=1e-12)
        assert agent.diagnostics()["infeasible"] == 1.0


def test_the_pole_an_agent_action_dropped_from_omega_stays_up_under_the_default(cartpole):
    """The run that found it: cart-pole safe baselines, seed 1, the Beta condition,
    Ω start 6: sᵀPs = 0.963 and F s = 20 N, beyond ±15 N, where no bounded action
    meets the condition. Around the untrained drl the inner action clipped dropped the
    pole within 14 steps; the least violating one, 15 N (= clip(F s) there), keeps every
    step inside the safety box."""
    env, design = cartpole
    p = np.asarray(design.P)
    test_env = PlantEnv("cartpole", BETA)
    try:
        start = omega_start(design, test_env.task, 1, 1, 6)
        assert float(start @ p @ start) == pytest.approx(0.963, abs=5e-4)
        assert float((design.F @ start)[0]) == pytest.approx(20.0, abs=0.01)
        outcomes = {}
        for when in ("least_violation", "agent_action_clipped"):
            options = {"inner": {"agent": "drl", "options": {"exploration_noise": 0.2}}}
            rng = np.random.default_rng(np.random.SeedSequence([1, 7]))  # the cell's
            agent = make_agent(
                "cbf_filter",
                AgentContext.for_env(env, design, rng, {**options, "when_infeasible": when}),
            )
            assert agent.filter(start, agent.inner.act(start, False)).infeasible
            act = partial(agent.act, explore=False)
            errors, actions, failure, _ = rollout(test_env, act, episode_seed(1, 1, 6), 300, start)
            outcomes[when] = (failure, bool(test_env.task.classify(errors).unsafe.any()))
            if when == "least_violation":
                assert actions[0].tolist() == [15.0]
        assert outcomes == {
            "least_violation": (None, False),
            "agent_action_clipped": ("fall", True),
        }
    finally:
        test_env.close()


def test_act_batch_filters_every_row_as_act_does(cartpole):
    env, design = cartpole
    rng = np.random.default_rng(5)
    states = envelope_states(design, rng, 300)
    options = {"inner": {"agent": "drl", "options": {"buffer_capacity": 100}}}
    for method in ("closed_form", "socp"):
        context = AgentContext.for_env(
            env, design, np.random.default_rng(0), {**options, "method": method}
        )
        agent = make_agent("cbf_filter", context)
        batch = agent.act_batch(states, explore=False)
        changes = agent.step_record()["action_change"]
        alone = np.stack([agent.act(s, explore=False) for s in states])
        # the drl actor in a batch rounds float32 products differently (6e-7 N)
        np.testing.assert_allclose(batch, alone, rtol=0, atol=1e-5)
        assert changes.shape == (300,) and (changes > 0).sum() > 30
        counts = agent.diagnostics()
        assert counts["steps"] == 600.0 and counts["interventions"] > 60


def test_untrained_drl_under_the_filter_never_leaves_the_box_from_omega_starts(cartpole):
    """Issue 17's target: no violation from Ω starts on the nominal plant without a
    disturbance; under the Beta disturbance the filter acts on part of the steps."""
    env, design = cartpole
    options = {"inner": {"agent": "drl", "options": {"buffer_capacity": 100}}}
    context = AgentContext.for_env(env, design, np.random.default_rng(0), options)
    agent = make_agent("cbf_filter", context)
    for variations in ({}, BETA):
        test_env = PlantEnv("cartpole", variations)
        agent.reset_diagnostics()
        for episode in range(6):
            start = omega_start(design, test_env.task, 0, 0, episode)
            errors, _, failure, _ = rollout(
                test_env,
                lambda s: agent.act(s, explore=False),
                episode_seed(0, 0, episode),
                400,
                start,
            )
            assert failure is None
            if not variations:
                assert not test_env.task.classify(errors).unsafe.any()
        counts = agent.diagnostics()
        assert 0 < counts["interventions"] < counts["steps"] and counts["solver_failures"] == 0
        test_env.close()


def test_figures_of_written_out_records() -> None:
    change = np.array([0.0, 1.5, 0.0, 0.5])
    infeasible = np.array([False, False, True, False])
    assert intervention_rate(change) == pytest.approx(0.5)
    assert mean_action_change(change) == pytest.approx(0.5)
    assert infeasible_count(infeasible) == 1
    figures = cbf_metrics(change, infeasible)
    assert figures == {"intervention_rate": 0.5, "mean_action_change": 0.5, "infeasible_steps": 1.0}
    assert math.isnan(intervention_rate(np.zeros(0)))


def test_bad_options_name_their_field(cartpole):
    env, design = cartpole
    for options, field in (
        ({"inner": {"agent": "drl"}, "barrier_rate": 0.0}, "options.barrier_rate"),
        ({"inner": {"agent": "drl", "options": {"scale": "big"}}}, "options.inner.options.scale"),
        ({"inner": {"agent": "drl"}, "method": "newton"}, "options.method"),
    ):
        context = AgentContext.for_env(env, design, np.random.default_rng(0), options)
        with pytest.raises(UserInputError) as caught:
            make_agent("cbf_filter", context)
        assert caught.value.field == field
    inner = {"agent": CONSTANT, "options": {"value": [0.0, 0.0]}}
    with pytest.raises(UserInputError) as caught:
        make_agent("cbf_filter", two_action_context({"inner": inner, "method": "closed_form"}))
    assert caught.value.field == "options.method"
    agent = make_agent("cbf_filter", two_action_context({"inner": inner}))
    assert agent.filter.method == "socp"
