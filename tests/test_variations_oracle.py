"""Oracle tests of the variations (benchmark/env/variations.py): the exact values a
delay line returns, fixed and random, on the actuation and the observation side, in
isolation and inside the environment; noise standard deviations at a tight statistical
bound."""

from __future__ import annotations

import numpy as np
import pytest

from benchmark.env.plant_env import PlantEnv
from benchmark.env.variations import (
    ActuationLatency,
    ActuatorNoise,
    ActuatorSaturation,
    ObservationLatency,
    ObservationNoise,
    VariationConfig,
    build_variations,
)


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
