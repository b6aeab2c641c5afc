"""Oracle tests of the variations (benchmark/env/variations.py): the exact values a
delay line returns, fixed and random, on the actuation and the observation side, in
isolation and inside the environment; noise standard deviations at a tight statistical
bound."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from benchmark.env.plant_env import PlantEnv
from benchmark.env.variation_config import VariationConfig, build_variations
from benchmark.env.variations import (
    ActuationLatency,
    ActuatorNoise,
    ActuatorSaturation,
    BetaDisturbance,
    ObservationLatency,
    ObservationNoise,
    Push,
    VariationSet,
)
from benchmark.errors import UserInputError
from benchmark.plants.plant_file import load_plant_definition


def feed(variation, hook: str, values, seed: int = 0) -> list[float]:
    """Reset ``variation`` with a seeded generator and pass ``values`` through ``hook``;
    returns the first component of each output."""
    variation.reset(np.random.default_rng(seed))
    call = getattr(variation, hook)
    return [float(call(np.array([v, -v]))[0]) for v in values]


VALUES = [10.0, 11.0, 12.0, 13.0, 14.0, 15.0]


@pytest.mark.parametrize(
    ("cls", "hook"), [(ActuationLatency, "action"), (ObservationLatency, "observation")]
)
def test_fixed_delay_returns_the_value_of_k_steps_ago(cls, hook):
    # the line starts filled with the first value of the episode
    assert feed(cls(1, random=False), hook, VALUES) == [10, 10, 11, 12, 13, 14]
    assert feed(cls(2, random=False), hook, VALUES) == [10, 10, 10, 11, 12, 13]
    assert feed(cls(3, random=False), hook, VALUES) == [10, 10, 10, 10, 11, 12]
    # a new episode starts a new line: nothing of the last episode leaks in
    line = cls(2, random=False)
    feed(line, hook, VALUES)
    assert feed(line, hook, [20.0, 21.0, 22.0]) == [20, 20, 20]


def test_a_delayed_value_is_a_copy():
    line = ActuationLatency(1, random=False)
    line.reset(np.random.default_rng(0))
    first = np.array([1.0, 2.0])
    out = line.action(first)
    first[:] = 99.0  # the caller reuses its array
    np.testing.assert_array_equal(line.action(np.array([3.0, 4.0])), [1.0, 2.0])
    out[:] = -1.0  # nor may the caller's change of an output reach the line
    np.testing.assert_array_equal(line.action(np.array([5.0, 6.0])), [3.0, 4.0])


@pytest.mark.parametrize(
    ("cls", "hook"), [(ActuationLatency, "action"), (ObservationLatency, "observation")]
)
@pytest.mark.parametrize("steps", [1, 2, 3])
def test_random_delay_reaches_every_value_of_its_range(cls, hook, steps):
    n = 600
    values = np.arange(n, dtype=float)
    out = np.array(feed(cls(steps, random=True), hook, values, seed=5))
    delays = values - out
    later = delays[steps:]  # past the fill, the delay is exactly k − output
    assert set(np.unique(later).tolist()) == set(range(steps + 1))
    # each of the steps + 1 delays about equally often: 600 − steps draws, each delay a
    # binomial share p = 1/(k+1); 5 binomial standard deviations of slack
    counts = np.bincount(later.astype(int), minlength=steps + 1)
    p = 1.0 / (steps + 1)
    sd = np.sqrt(len(later) * p * (1 - p))
    assert np.all(np.abs(counts - len(later) * p) < 5 * sd), counts
    # before the line is full, a value older than the episode is its first value
    assert all(0 <= delays[k] <= k for k in range(steps))
    # the same seed gives the same delays
    again = np.array(feed(cls(steps, random=True), hook, values, seed=5))
    np.testing.assert_array_equal(out, again)


def test_actuation_latency_in_the_environment_applies_the_delayed_command():
    delayed = PlantEnv("cartpole", {"actuation_latency": {"steps": 2}})
    direct = PlantEnv("cartpole")
    start = {"error": np.array([0.05, 0.0, 0.05, 0.0])}
    delayed.reset(seed=0, options=start)
    direct.reset(seed=0, options=start)
    commands = [np.array([c]) for c in (4.0, -2.0, 1.0, 3.0, -5.0)]
    applied = [commands[0], commands[0], commands[0], commands[1], commands[2]]
    for command, a in zip(commands, applied, strict=True):
        np.testing.assert_array_equal(delayed.step(command)[0], direct.step(a)[0])
    delayed.close()
    direct.close()


def test_observation_latency_in_the_environment_shows_the_error_of_k_steps_ago():
    env = PlantEnv("cartpole", {"observation_latency": {"steps": 2}})
    obs, _ = env.reset(seed=0, options={"error": np.array([0.1, 0.0, 0.05, 0.0])})
    true = [env.error.copy()]
    seen = [obs.copy()]
    for force in (5.0, -3.0, 2.0, 4.0, -1.0):
        obs, *_ = env.step(np.array([force]))
        true.append(env.error.copy())
        seen.append(obs.copy())
    env.close()
    # the true error moves every step; the agent sees it two steps late (the line
    # starts filled with the first error)
    assert not np.allclose(true[1], true[0])
    expected = [true[0], true[0], true[0], true[1], true[2], true[3]]
    np.testing.assert_array_equal(np.array(seen), np.array(expected))


def test_random_observation_latency_in_the_environment_shows_one_of_the_last_errors():
    env = PlantEnv("cartpole", {"observation_latency": {"steps": 2, "random": True}})
    obs, _ = env.reset(seed=1, options={"error": np.array([0.1, 0.0, 0.05, 0.0])})
    true, delays = [env.error.copy()], []
    gain = np.array([26.0, 19.4, 76.0, 13.9])  # the LMI gain on the true error: no fall
    for k in range(60):
        force = np.clip(gain @ env.error + 3.0 * np.sin(k), -15, 15)
        obs, _, terminated, truncated, _ = env.step(np.array([force]))
        assert not (terminated or truncated)
        true.append(env.error.copy())
        t = len(true) - 1
        matches = [d for d in range(3) if np.array_equal(obs, true[max(t - d, 0)])]
        assert matches, k
        delays.append(matches[0])
    env.close()
    assert set(delays[2:]) == {0, 1, 2}


# Noise: n draws of N(0, σ²) per component. The sample standard deviation s has, for
# large n, sd(s) ≈ σ / sqrt(2 (n − 1)) (the chi distribution's spread); with n = 20,000
# that is 0.5 % of σ, so |s/σ − 1| < 2.5 % is a 5-sd bound (false alarm ≈ 6e-7 per
# component, and the draws are seeded). The sample mean has sd σ / sqrt(n) = 0.71 % of
# σ: |mean| < 3.5 % of σ is again about 5 sd.
N_DRAWS = 20_000
STD_TOLERANCE = 5 / np.sqrt(2 * (N_DRAWS - 1))
MEAN_TOLERANCE = 5 / np.sqrt(N_DRAWS)


@pytest.mark.parametrize("hook", ["observation", "action"])
def test_noise_has_the_configured_standard_deviation(hook):
    std = np.array([0.05, 0.5, 2.0])
    noise = ObservationNoise(std) if hook == "observation" else ActuatorNoise(std)
    noise.reset(np.random.default_rng(11))
    base = np.array([1.0, -2.0, 3.0])
    call = getattr(noise, hook)
    draws = np.array([call(base) for _ in range(N_DRAWS)]) - base
    np.testing.assert_array_less(np.abs(draws.std(axis=0, ddof=1) / std - 1), STD_TOLERANCE)
    np.testing.assert_array_less(np.abs(draws.mean(axis=0) / std), MEAN_TOLERANCE)
    # the components are independent draws
    corr = np.corrcoef(draws.T)[np.triu_indices(3, 1)]
    np.testing.assert_array_less(np.abs(corr), MEAN_TOLERANCE)


def test_noise_by_name_from_a_scenario_mapping():
    env = PlantEnv("cartpole")
    cfg = VariationConfig.model_validate(
        {"observation_noise": {"std": {"theta": 0.02, "x": 0.01}}, "actuator_noise": {"std": 0.3}}
    )
    variations = build_variations(cfg, env.plant_spec, 100)
    env.close()
    by_type = {type(v).__name__: v for v in variations}
    np.testing.assert_array_equal(by_type["ObservationNoise"].std, [0.01, 0.0, 0.02, 0.0])
    np.testing.assert_array_equal(by_type["ActuatorNoise"].std, [0.3])


def test_saturation_clips_to_the_limit():
    sat = ActuatorSaturation(np.array([2.0, 5.0]))
    sat.reset(np.random.default_rng(0))
    np.testing.assert_array_equal(sat.action(np.array([3.0, -7.0])), [2.0, -5.0])
    np.testing.assert_array_equal(sat.action(np.array([-1.5, 4.0])), [-1.5, 4.0])


# ---------------------------------------------------------------------------------------
# the Beta disturbance and push impulses, against their laws


def beta_variance(a: float, b: float) -> float:
    return a * b / ((a + b) ** 2 * (a + b + 1))


@pytest.mark.parametrize("ab", [(2.0, 5.0), (0.5, 0.5), (5.0, 1.5)])
def test_beta_disturbance_has_the_law_of_a_difference_of_two_betas(ab):
    # 20,000 steps × 2 inputs: each entry scale (B1 − B2), B1, B2 ~ Beta(a, b) independent,
    # so mean 0 and variance 2 scale² Var(Beta(a, b)). The sample variance's relative sd
    # is below 1 % here (n = 40,000, light tails): 5 % is a > 5-sd bound, and the
    # mean's sd is sqrt(var / n) (5 sd again).
    beta = BetaDisturbance(2.0, (0.0, 11.0), False, 2, 20_000)
    beta.prepare_reset(None, None, run_ab=ab)  # drawn once per run; fixed here
    beta.reset(np.random.default_rng(0))
    table = beta.table
    assert table.shape == (20_000, 2) and np.all(np.abs(table) <= 2.0)
    expected = 2 * 2.0**2 * beta_variance(*ab)
    assert table.var() == pytest.approx(expected, rel=0.05)
    assert abs(table.mean()) < 5 * np.sqrt(expected / table.size)
    # every row its own draw, both inputs independent
    assert len(np.unique(table[:, 0])) == 20_000
    assert abs(np.corrcoef(table.T)[0, 1]) < 5 / np.sqrt(20_000)
    out = np.array([1.0, -1.0])
    beta.disturbance(3, out)  # adds this step's row to what is there
    np.testing.assert_array_equal(out, [1.0 + table[3, 0], -1.0 + table[3, 1]])


def test_beta_parameters_are_drawn_over_their_whole_range_once_or_per_episode():
    firsts = []
    for seed in range(40):
        beta = BetaDisturbance(2.0, (0.0, 11.0), False, 2, 10)
        beta.reset(np.random.default_rng(seed))
        a, b = beta.ab
        assert 0.0 <= a <= 11.0 and 0.0 <= b <= 11.0 and a != b
        firsts.append(beta.ab)
        before = beta.ab
        beta.reset(np.random.default_rng(seed + 100))
        assert beta.ab == before  # per run
    values = np.array(firsts)
    assert values.max(axis=0).min() > 8.0 and values.min(axis=0).max() < 3.0
    beta = BetaDisturbance(2.0, (0.0, 11.0), True, 2, 10)
    beta.reset(np.random.default_rng(0))
    before = beta.ab
    beta.reset(np.random.default_rng(1))
    assert beta.ab != before  # per episode


def authors_disturbance(a: float, b: float) -> tuple[float, float]:
    """One step of the authors' law, as their code computes it (``get_unk_unk_dis``): a
    generator seeded 1 made for the call, ``−B + B`` per channel, times 2."""
    rng = np.random.default_rng(seed=1)
    uu1 = -rng.beta(a, b) + rng.beta(a, b)
    uu2 = -rng.beta(a, b) + rng.beta(a, b)
    return 2.0 * uu1, 2.0 * uu2


def test_the_authors_beta_law_draws_a_and_b_every_step_and_betas_from_seed_one():
    """The first rows of an episode's table, by hand: the table generator is seeded by two
    integers the episode's generator draws at the reset, each step draws its ``a`` then
    its ``b`` from it as ``11 U``, and its disturbance is the authors' function of them."""
    beta = BetaDisturbance(2.0, (0.0, 11.0), False, 2, 50, law="authors")
    beta.reset(np.random.default_rng(42))
    assert beta.table.shape == (50, 2) and beta.ab is None
    episode = np.random.default_rng(42)
    table_rng = np.random.default_rng(episode.integers(2**64, size=2, dtype=np.uint64))
    for k in range(5):
        a, b = 11 * table_rng.random(), 11 * table_rng.random()
        assert beta.table[k].tolist() == list(authors_disturbance(a, b))
    # the law's moments, of the authors' code simulated (issue 32): mean (+0.19, −0.064),
    # std (0.22, 0.17), correlation −0.80; 20,000 steps bound each to about ±0.01 (4 sd)
    long = BetaDisturbance(2.0, (0.0, 11.0), False, 2, 20_000, law="authors")
    long.reset(np.random.default_rng(0))
    assert long.table.mean(axis=0) == pytest.approx([0.19, -0.064], abs=0.01)
    assert long.table.std(axis=0) == pytest.approx([0.22, 0.17], abs=0.01)
    assert np.corrcoef(long.table.T)[0, 1] == pytest.approx(-0.80, abs=0.02)
    assert np.all(np.abs(long.table) <= 2.0)


def test_the_authors_beta_law_is_set_by_the_schema_and_refuses_per_episode():
    spec = load_plant_definition("cartpole").spec
    config = VariationConfig.model_validate({"beta_disturbance": {"law": "authors"}})
    (beta,) = build_variations(config, spec, 100)
    assert beta.law == "authors" and beta.scale == 2.0 and beta.ab_range == (0.0, 11.0)
    (default,) = build_variations(VariationConfig.model_validate({"beta_disturbance": {}}), spec, 9)
    assert default.law == "independent"
    for bad in ({"law": "theirs"}, {"law": "authors", "per_episode": True}):
        with pytest.raises(ValueError, match="law|per_episode"):
            VariationConfig.model_validate({"beta_disturbance": bad})


def test_push_starts_at_the_poisson_rate_with_either_sign():
    # duration 1: a row is ± magnitude where a push starts; p = 1 − exp(−3 Hz / 30 Hz)
    steps = 30_000
    push = Push(np.array([1.0, 2.0]), 1, 3.0, 1 / 30, steps)
    push.reset(np.random.default_rng(0))
    table = push.table
    p = 1 - np.exp(-0.1)
    started = np.any(table != 0, axis=1)
    # binomial share: sd sqrt(p (1 − p) / n) = 0.0017; 5 sd
    assert abs(started.mean() - p) < 5 * np.sqrt(p * (1 - p) / steps)
    rows = table[started]
    assert set(map(tuple, rows)) == {(1.0, 2.0), (-1.0, -2.0)}
    assert abs((rows[:, 0] > 0).mean() - 0.5) < 5 * 0.5 / np.sqrt(len(rows))
    out = np.array([0.5, 0.5])
    k = int(np.flatnonzero(started)[0])
    push.disturbance(k + steps, out)  # the table repeats after an episode's steps
    np.testing.assert_array_equal(out, 0.5 + table[k])


def test_push_lasts_its_duration_and_overlapping_pushes_add():
    steps = 30_000
    rare = Push(np.array([1.0]), 3, 0.3, 1 / 30, steps)  # p = 1 − e^−0.01 ≈ 0.00995
    rare.reset(np.random.default_rng(1))
    p = 1 - np.exp(-0.01)
    share = np.mean(rare.table[:, 0] != 0)
    # a row is pushed if a push started in the last 3 steps: 1 − (1 − p)³ ≈ 0.0296;
    # rows come in runs of 3, so the share's sd is at most sqrt(3 · 0.03 / n) ≈ 0.0017
    assert abs(share - (1 - (1 - p) ** 3)) < 0.009
    frequent = Push(np.array([1.0]), 3, 30.0, 1 / 30, 3000)  # p = 1 − e^−1 ≈ 0.63
    frequent.reset(np.random.default_rng(2))
    values = set(np.unique(frequent.table[:, 0]).tolist())
    assert values <= {-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0} and {3.0, -3.0} <= values


# ---------------------------------------------------------------------------------------
# a scenario's variations mapping, object by object


def spec_of(name: str):
    return load_plant_definition(name).spec


def build(mapping: dict, plant: str = "cartpole", steps: int = 100):
    return build_variations(VariationConfig.model_validate(mapping), spec_of(plant), steps)


def test_latency_from_a_mapping():
    assert build({"actuation_latency": {"steps": 0}, "observation_latency": {"steps": 0}}) == []
    (obs,) = build({"observation_latency": {"steps": 1}})
    assert isinstance(obs, ObservationLatency)
    assert feed(obs, "observation", VALUES[:3]) == [10, 10, 11]
    (act,) = build({"actuation_latency": {"steps": 2, "random": True}})
    assert isinstance(act, ActuationLatency)
    out = np.array(feed(act, "action", np.arange(200.0), seed=1))
    assert set((np.arange(200.0) - out)[2:].tolist()) == {0.0, 1.0, 2.0}  # random


def test_saturation_and_noise_by_name_on_a_plant_with_six_actions():
    limit, act_noise, obs_noise = build(
        {
            "actuator_saturation": {"limit": {"ay": 5.0}},
            "actuator_noise": {"std": {"az": 0.5}},
            "observation_noise": {"std": {"vx": 0.1}},
        },
        plant="a1",
    )
    assert isinstance(limit, ActuatorSaturation) and isinstance(act_noise, ActuatorNoise)
    # names left out: no limit, no noise (the A1's actions: ax, ay, az, droll, dpitch, dyaw)
    np.testing.assert_array_equal(limit.limit, [np.inf, 5.0, np.inf, np.inf, np.inf, np.inf])
    np.testing.assert_array_equal(act_noise.std, [0, 0, 0.5, 0, 0, 0])
    expected = np.zeros(12)
    expected[6] = 0.1  # vx
    np.testing.assert_array_equal(obs_noise.std, expected)
    limit.reset(np.random.default_rng(0))
    np.testing.assert_array_equal(
        limit.action(np.array([100.0, -9.0, 3.0, 0.0, 0.0, -50.0])),
        [100.0, -5.0, 3.0, 0.0, 0.0, -50.0],
    )
    (one,) = build({"actuator_saturation": {"limit": 4.0}})
    np.testing.assert_array_equal(one.limit, [4.0])


@pytest.mark.parametrize(
    ("mapping", "field"),
    [
        ({"actuator_saturation": {"limit": {"thrust": 1.0}}}, "variations.actuator_saturation"),
        ({"actuator_noise": {"std": {"thrust": 1.0}}}, "variations.actuator_noise.std.thrust"),
        ({"observation_noise": {"std": {"phi": 1.0}}}, "variations.observation_noise.std.phi"),
        ({"push": {"magnitude": {"wind": 1.0}, "rate_hz": 1.0}}, "variations.push.magnitude"),
        ({"parameters": {"mass_kart": 1.0}}, "variations.parameters"),
    ],
)
def test_an_unknown_name_is_a_user_error_naming_the_field(mapping, field):
    with pytest.raises(UserInputError) as error:
        build(mapping)
    assert error.value.source == "scenario" and error.value.field.startswith(field)


def test_a_disturbance_needs_a_plant_with_disturbance_inputs():
    spec = dataclasses.replace(spec_of("cartpole"), disturbance_names=())
    for mapping in ({"beta_disturbance": {}}, {"push": {"magnitude": 1.0, "rate_hz": 1.0}}):
        with pytest.raises(UserInputError) as error:
            build_variations(VariationConfig.model_validate(mapping), spec, 10)
        e = error.value
        assert (e.source, e.field, e.found) == ("scenario", "variations", "a disturbance")
        assert e.expected == "a plant with disturbance inputs (cartpole has none)"


def test_beta_and_push_from_a_mapping():
    beta, push = build(
        {
            "beta_disturbance": {"scale": 3.0, "ab_range": [1.0, 2.0], "per_episode": True},
            "push": {"magnitude": {"dist_theta_acc": 4.0}, "duration_steps": 2, "rate_hz": 6.0},
        },
        steps=50,
    )
    assert isinstance(beta, BetaDisturbance) and isinstance(push, Push)
    assert (beta.scale, beta.ab_range, beta.per_episode, beta.shape) == (
        3.0,
        (1.0, 2.0),
        True,
        (50, 2),
    )
    np.testing.assert_array_equal(push.magnitude, [0.0, 4.0])
    assert push.duration == 2 and push.steps == 50
    assert push.p == pytest.approx(1 - np.exp(-6.0 / 30.0), rel=1e-12)
    push.reset(np.random.default_rng(0))
    assert push.table.shape == (50, 2) and np.all(push.table[:, 0] == 0)


def test_a_delay_line_keeps_floats_when_the_first_value_is_an_integer():
    line = ActuationLatency(1, random=False)
    line.reset(np.random.default_rng(0))
    line.action(np.array([1]))
    line.action(np.array([2.5]))
    assert line.action(np.array([3.5]))[0] == 2.5


@pytest.mark.parametrize(
    ("mapping", "message"),
    [
        ({"observation_noise": {"std": -0.1}}, "a finite number >= 0 (found -0.1)"),
        (
            {"observation_noise": {"std": {"x": 0.1, "theta": -2.0}}},
            "a finite number >= 0 for 'theta' (found -2.0)",
        ),
        ({"actuator_noise": {"std": float("inf")}}, "a finite number >= 0 (found inf)"),
        ({"actuator_noise": {"std": float("nan")}}, "a finite number >= 0 (found nan)"),
        ({"actuator_saturation": {"limit": -1.0}}, "a number >= 0 (found -1.0)"),
        (
            {"actuator_saturation": {"limit": {"force": -3.0}}},
            "a number >= 0 for 'force' (found -3.0)",
        ),
    ],
)
def test_noise_and_saturation_values_are_checked_by_the_schema(mapping, message):
    import pydantic

    with pytest.raises(pydantic.ValidationError) as error:
        VariationConfig.model_validate(mapping)
    assert message in str(error.value)


def test_zero_noise_and_unbounded_saturation_are_accepted():
    config = VariationConfig.model_validate(
        {
            "observation_noise": {"std": 0.0},
            "actuator_noise": {"std": {"force": 0.0}},
            "actuator_saturation": {"limit": float("inf")},
        }
    )
    assert config.observation_noise.std == 0.0 and config.actuator_saturation.limit == math.inf


def test_each_environment_runs_on_its_own_copies_of_a_built_variation_set():
    """A scenario's built variations are prototypes: the Beta disturbance's ``(a, b)``,
    drawn once per run, is drawn in each copy, never in the prototype or another copy,
    so cells run one after another in one process start alike."""
    built = VariationSet(tuple(build({"beta_disturbance": {}}, steps=50)))
    first, second = built.copies(), built.copies()
    first[0].reset(np.random.default_rng(0))
    assert first[0].ab is not None
    assert second[0].ab is None and built.prototypes[0].ab is None
    second[0].reset(np.random.default_rng(0))
    assert second[0].ab == first[0].ab
    np.testing.assert_array_equal(second[0].table, first[0].table)
