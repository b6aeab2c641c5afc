"""``simplex`` (agents/simplex.py) and the switching figures (agents/assurance_metrics.py).

The oracles: the switching rule worked out by hand on constructed states (the predicted
level ``(A s + B u)ᵀ P (A s + B u)`` solved for the state at which it equals ``c``), a
constant inner agent whose proposals are known, the fallback ``clip(residual_F s)``
written out, and the figures counted by hand on written-out step records.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from agents.api import AgentContext
from agents.assurance_metrics import (
    fallback_share,
    simplex_metrics,
    switch_count,
    switch_rate,
    time_to_first_switch_s,
)
from agents.registry import make_agent
from benchmark.env.plant_env import PlantEnv
from benchmark.errors import UserInputError
from benchmark.run.checks import check_agent_options
from benchmark.run.episode import TrainingStats, start_episode, train
from benchmark.run.evaluation import episode_seed
from benchmark.run.evaluation_oracle import rollout
from benchmark.run.omega_starts import omega_start
from benchmark.run.scenario import load_scenario, scenario_design
from tests.cartpole_agents import opened_cartpole

CONSTANT = "tests.plugin_example.constant_agent:ConstantAgent"
U0 = 0.5
"""The constant inner agent's force (N): ``(B u0)ᵀ P (B u0) = 1.5e-4``, so a state well
inside Ω stays predicted inside ``Ω_c`` under it."""
TINY = Path(__file__).parent / "data" / "tiny_cartpole.yaml"
BETA = {"beta_disturbance": {"scale": 2.0, "ab_range": [0.0, 11.0]}}


cartpole = pytest.fixture(opened_cartpole, scope="module", name="cartpole")


def simplex(cartpole, inner=None, seed=0, **options):
    env, design = cartpole
    inner = inner or {"agent": CONSTANT, "options": {"value": [U0]}}
    context = AgentContext.for_env(
        env, design, np.random.default_rng(seed), {"inner": inner, **options}
    )
    return make_agent("simplex", context)


def level(design, s):
    return float(s @ design.P @ s)


def at_level(design, direction, value):
    """``direction`` scaled to ``sᵀPs = value``."""
    d = np.asarray(direction, dtype=np.float64)
    return d * math.sqrt(value / level(design, d))


def predicted_threshold(design, direction, u, c):
    """The ``t > 0`` with ``(A t d + B u)ᵀ P (A t d + B u) = c``, solved by hand."""
    a, b, p = design.model.A, design.model.B, design.P
    ad, bu = a @ direction, b @ u
    a2, a1, a0 = ad @ p @ ad, ad @ p @ bu, bu @ p @ bu
    return (-a1 + math.sqrt(a1 * a1 - a2 * (a0 - c))) / a2


def fallback_action(design, s):
    return np.clip(design.residual_F @ s, -15.0, 15.0)


def test_switches_exactly_when_the_predicted_next_state_leaves_the_level_set(cartpole):
    _, design = cartpole
    agent = simplex(cartpole, level=0.8)
    direction = np.array([0.3, -0.2, 1.0, 0.5])
    t = predicted_threshold(design, direction, np.array([U0]), 0.8)
    below, above = (1 - 1e-9) * t * direction, (1 + 1e-9) * t * direction
    a, b, p = design.model.A, design.model.B, design.P
    assert (a @ below + b @ [U0]) @ p @ (a @ below + b @ [U0]) < 0.8
    assert (a @ above + b @ [U0]) @ p @ (a @ above + b @ [U0]) > 0.8
    np.testing.assert_array_equal(agent.act(below, explore=False), [U0])
    assert not agent.step_record()["fallback"][0]
    agent.start_episode()
    np.testing.assert_allclose(agent.act(above, explore=False), fallback_action(design, above))
    assert agent.step_record()["fallback"][0]
    counts = agent.diagnostics()
    assert (counts["steps"], counts["fallback_steps"], counts["switches"]) == (2.0, 1.0, 1.0)


def test_switches_back_after_k_steps_in_a_row_inside_the_return_level(cartpole):
    _, design = cartpole
    k = 3
    agent = simplex(cartpole, level=0.9, return_level=0.5, return_steps=k)
    direction = np.array([0.0, 0.0, 1.0, 0.0])
    far = at_level(design, direction, 0.99)  # predicted beyond 0.9 under u0: switch
    inside = at_level(design, direction, 0.25)  # in Ω_r; predicted 0.33 under u0
    between = at_level(design, direction, 0.7)  # in Ω_c but not in Ω_r
    states = [far, inside, inside, between, inside, inside, inside, inside]
    # by hand: switch at 0; 1, 2 inside (count 1, 2); 3 outside Ω_r (count 0);
    # 4, 5 inside (1, 2); 6 inside (3 = k): back on the inner agent, whose prediction
    # is inside Ω_c; 7 on the inner agent.
    expected = [True, True, True, True, True, True, False, False]
    flags = []
    for s in states:
        action = agent.act(s, explore=False)
        on = bool(agent.step_record()["fallback"][0])
        flags.append(on)
        np.testing.assert_allclose(action, fallback_action(design, s) if on else [U0])
    assert flags == expected
    assert agent.diagnostics()["switches"] == 1.0


def test_training_acts_continue_one_episode_and_count_in_training(cartpole):
    """Training acts (``explore=True``) continue one episode through an observed
    transition and through acts without one: the switch holds until ``k`` steps inside
    ``Ω_r``, as in evaluation; they count in :meth:`training_counts`; the inner agent is
    asked with ``explore=True``, the fallback always with ``explore=False``."""
    _, design = cartpole
    agent = simplex(
        cartpole,
        level=0.9,
        return_level=0.5,
        return_steps=3,
        fallback={"agent": CONSTANT, "options": {"value": [-U0]}},
    )
    direction = np.array([0.0, 0.0, 1.0, 0.0])
    far = at_level(design, direction, 0.99)  # predicted beyond 0.9 under u0: switch
    inside = at_level(design, direction, 0.25)  # in Ω_r; predicted 0.33 under u0
    flags = []
    action = agent.act(far, explore=True)
    flags.append(bool(agent.step_record()["fallback"][0]))
    agent.observe(far, action, inside, False)  # the transition the next act continues
    for _ in range(4):  # then acts without an observed transition between them
        agent.act(inside, explore=True)
        flags.append(bool(agent.step_record()["fallback"][0]))
    assert flags == [True, True, True, False, False]  # back on the inner at the 3rd inside
    assert agent.training_counts() == {"fallback_steps": 3.0, "switches": 1.0}
    assert agent.inner.explored == [True, True, True]
    assert agent.fallback.explored == [False, False, False]


def test_a_return_into_an_unsafe_proposal_stays_on_the_fallback(cartpole):
    _, design = cartpole
    agent = simplex(cartpole, level=0.3, return_level=0.3, return_steps=1)
    direction = np.array([0.0, 0.0, 1.0, 0.0])
    start = at_level(design, direction, 0.99)
    inside = at_level(design, direction, 0.29)  # in Ω_r, but predicted 0.38 > c under u0
    agent.act(start, explore=False)
    agent.act(inside, explore=False)
    assert agent.step_record()["fallback"][0]  # the inner agent never acts here
    assert agent.diagnostics()["switches"] == 1.0  # one stretch on the fallback


def test_figures_of_written_out_records() -> None:
    fallback = np.array([False, True, True, False, False, True, False, True, True, True])
    assert switch_count(fallback) == 3
    assert switch_rate(fallback) == pytest.approx(0.3)
    assert fallback_share(fallback) == pytest.approx(0.6)
    assert time_to_first_switch_s(fallback, 0.05) == pytest.approx(0.05)
    assert switch_count(np.array([True, True])) == 1  # the episode starts on the inner agent
    never = simplex_metrics(np.zeros(4, dtype=bool), 0.05)
    assert never["switches"] == 0 and math.isnan(never["time_to_first_switch_s"])
    assert math.isnan(switch_rate(np.zeros(0, dtype=bool)))


def test_act_batch_runs_each_slot_as_its_own_episode(cartpole):
    _, design = cartpole
    rng = np.random.default_rng(4)
    episodes = [[at_level(design, rng.normal(size=4), rng.uniform(0.1, 1.0)) for _ in range(12)]]
    episodes.append(
        [at_level(design, rng.normal(size=4), rng.uniform(0.1, 1.0)) for _ in range(12)]
    )
    options = {"level": 0.6, "return_level": 0.5, "return_steps": 2}
    alone = []
    for states in episodes:
        agent = simplex(cartpole, **options)
        alone.append([agent.act(s, explore=False) for s in states])
    batched = simplex(cartpole, **options)
    got = [[], []]
    for t in range(12):
        rows = np.stack([episodes[0][t], episodes[1][t]])
        actions = batched.act_batch(rows, explore=False, slots=np.array([0, 1]))
        got[0].append(actions[0])
        got[1].append(actions[1])
    np.testing.assert_allclose(np.array(got[0]), np.array(alone[0]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.array(got[1]), np.array(alone[1]), rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="slot"):
        batched.act_batch(np.stack(episodes[0][:2]), explore=False)


def test_a_wrapper_around_simplex_passes_the_slots_and_episode_starts_on(cartpole):
    env, design = cartpole
    rng = np.random.default_rng(6)
    states = [[at_level(design, rng.normal(size=4), rng.uniform(0.1, 1.0)) for _ in range(10)]]
    states.append([at_level(design, rng.normal(size=4), rng.uniform(0.1, 1.0)) for _ in range(10)])
    inner = {"agent": CONSTANT, "options": {"value": [U0]}}
    options = {"level": 0.6, "return_level": 0.5, "return_steps": 2, "inner": inner}
    spec = {"inner": {"agent": "simplex", "options": options}}

    def filtered():
        context = AgentContext.for_env(env, design, np.random.default_rng(0), spec)
        return make_agent("cbf_filter", context)

    alone = []
    for episode in states:
        agent = filtered()
        alone.append(np.stack([agent.act(s, explore=False) for s in episode]))
    batched = filtered()
    far = at_level(design, [0.0, 0.0, 1.0, 0.0], 0.99)
    batched.act_batch(far[None], explore=False)  # an earlier episode in slot 0 switches
    assert batched.inner.step_record()["fallback"][0]
    batched.start_episode(0)
    batched.start_episode(1)
    slots = np.array([0, 1])
    got = np.stack(
        [batched.act_batch(np.stack(rows), False, slots) for rows in zip(*states, strict=True)]
    )
    np.testing.assert_allclose(got[:, 0], alone[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(got[:, 1], alone[1], rtol=0, atol=1e-12)


def test_a_training_episode_starts_after_a_termination_or_a_restart(cartpole):
    _, design = cartpole
    agent = simplex(cartpole, return_steps=50)
    far = at_level(design, [0.0, 0.0, 1.0, 0.0], 0.99)
    inside = at_level(design, [0.0, 0.0, 1.0, 0.0], 0.25)
    agent.act(far, explore=True)
    assert agent.step_record()["fallback"][0]
    agent.observe(far, fallback_action(design, far), inside, terminated=False)
    agent.act(far, explore=False)  # an evaluation step between two training steps
    agent.act(inside, explore=True)  # continues: still on the fallback
    assert agent.step_record()["fallback"][0]
    agent.observe(inside, fallback_action(design, inside), inside, terminated=True)
    agent.act(inside, explore=True)  # the next episode starts on the inner agent
    assert not agent.step_record()["fallback"][0]
    agent.act(far, explore=True)
    agent.observe(far, fallback_action(design, far), 0.5 * inside, terminated=False)
    agent.act(inside, explore=True)  # not where the transition ended: a restart
    assert not agent.step_record()["fallback"][0]


def test_the_inner_agent_learns_the_action_applied(cartpole):
    _, design = cartpole
    agent = simplex(cartpole, inner={"agent": "drl", "options": {"buffer_capacity": 100}})
    far = at_level(design, [0.3, 0.0, 1.0, 0.0], 0.99)
    action = agent.act(far, explore=True)
    assert agent.step_record()["fallback"][0]
    agent.observe(far, action, 0.9 * far, terminated=False)
    buffer = agent.inner.ddpg.buffer
    stored = buffer.rows[0, buffer._slices[1]]
    np.testing.assert_allclose(
        stored, np.clip(fallback_action(design, far) / 15.0, -1, 1), atol=1e-6
    )


def test_untrained_and_trained_drl_under_simplex_never_leave_the_box_from_omega_starts(
    cartpole,
):
    """Issue 17's target on cartpole_nominal's test condition (the Beta disturbance):
    no violation from Ω starts (the harness's Ω sampler) before and after training."""
    _, design = cartpole
    agent = simplex(cartpole, inner={"agent": "drl", "options": {"buffer_capacity": 2000}})
    train_env = PlantEnv("cartpole", BETA, terminate_on_violation=True)
    test_env = PlantEnv("cartpole", BETA)
    stats = TrainingStats()
    observation = start_episode(train_env, stats, seed=0)
    for checkpoint in range(2):
        if checkpoint:
            observation = train(train_env, agent, observation, 600, stats)
        for episode in range(6):
            start = omega_start(design, test_env.task, 0, 0, episode)
            agent.start_episode()
            errors, _, failure, _ = rollout(
                test_env,
                lambda s: agent.act(s, explore=False),
                episode_seed(0, 0, episode),
                400,
                start,
            )
            assert failure is None
            assert not test_env.task.classify(errors).unsafe.any()
    assert agent.diagnostics()["total_switches"] > 0  # the fallback did act
    train_env.close()
    test_env.close()


def test_save_and_load_carry_the_inner_agent(cartpole, tmp_path):
    inner = {"agent": "drl", "options": {"buffer_capacity": 100}}
    first, second = simplex(cartpole, inner, seed=0), simplex(cartpole, inner, seed=1)
    s = np.array([0.05, -0.1, 0.02, 0.1])
    assert not np.array_equal(first.inner.act(s, False), second.inner.act(s, False))
    first.save(tmp_path / "agent")
    second.load(tmp_path / "agent")
    np.testing.assert_array_equal(first.inner.act(s, False), second.inner.act(s, False))
    with pytest.raises(UserInputError):
        simplex(cartpole, inner, level=0.5).load(tmp_path / "agent")  # other options


@pytest.mark.parametrize(
    ("options", "field"),
    [
        ({"inner": {"agent": "drl", "options": {"gamma": 2.0}}}, "options.inner.options.gamma"),
        ({"inner": {"agent": "no_such_agent"}}, "options.inner.agent"),
        ({"inner": {"agnet": "drl"}}, "options.inner"),
        ({}, "options.inner"),
        (
            {"inner": {"agent": "drl"}, "fallback": {"agent": "drl"}},
            "options.fallback.agent",
        ),
        ({"inner": {"agent": "drl"}, "level": 0.5, "return_level": 0.6}, "options.return_level"),
    ],
)
def test_bad_options_name_their_field(cartpole, options, field):
    env, design = cartpole
    context = AgentContext.for_env(env, design, np.random.default_rng(0), options)
    with pytest.raises(UserInputError) as caught:
        make_agent("simplex", context)
    assert caught.value.field == field


def test_a_bad_inner_option_stops_a_run_naming_the_scenario_field(tmp_path):
    data = yaml.safe_load(TINY.read_text())
    inner = {"agent": "drl", "options": {"tau": 5}}
    data["agents"] = [{"agent": "lmi"}, {"agent": "simplex", "options": {"inner": inner}}]
    path = tmp_path / "simplex.yaml"
    path.write_text(yaml.safe_dump(data))
    scenario = load_scenario(path)
    with pytest.raises(UserInputError) as caught:
        check_agent_options(scenario, scenario_design(scenario))
    assert caught.value.field == "agents.1.options.inner.options.tau"
    assert caught.value.source == str(scenario.source)
