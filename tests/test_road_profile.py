"""The ISO 8608 road (:mod:`benchmark.env.road_profile`) against the standard's formula
worked by hand: the profile's variance and its PSD per octave band, the held road
velocity's variance; its seeding and the independence of its episodes; and its refusal of
a road class that does not exist or a speed out of range (exit 2 naming the field).

By hand: ``G_d(n) = G_d(n0) (n / n0)^-2``, so the power in ``[a, b]`` is
``∫ G_d dn = G_d(n0) n0^2 (1/a - 1/b)``. Class C, ``G_d(n0) = 256e-6`` m^3, at 20 m/s and
10 ms: samples every 0.2 m, the FFT's 1024 samples span 204.8 m, and the band's top is
cut at its last whole bin below Nyquist, 511.5 / 204.8 = 2.49756 cycles/m.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from scipy.integrate import quad
from scipy.signal import welch

from benchmark.catalog import SCENARIO_DIR
from benchmark.cli import main
from benchmark.env.road_profile import RoadConfig, RoadProfile
from benchmark.env.variation_config import VariationConfig, build_variations
from benchmark.plants.plant_file import load_plant_definition
from benchmark.run.certification import declared_disturbance
from benchmark.run.scenario import load_scenario

G_C = 256e-6  # m^3, class C at n0 = 0.1 cycles/m
N_LOW, N_HIGH = 0.011, 511.5 / 204.8  # cycles/m
PERIOD, SPEED, STEPS = 0.01, 20.0, 1000
SCENARIO = SCENARIO_DIR / "suspension_iso_road.yaml"


def band_power(a: float, b: float, g: float = G_C) -> float:
    """∫_a^b G_d(n0) (n / n0)^-2 dn [m^2], by hand."""
    return g * 0.1**2 * (1.0 / a - 1.0 / b)


def road(road_class: str = "C", speed: float = SPEED) -> RoadProfile:
    config = RoadConfig(road_class=road_class, speed=speed)
    return RoadProfile(config, index=0, n_inputs=1, control_period=PERIOD, episode_steps=STEPS)


@pytest.fixture(scope="module")
def episodes() -> tuple[np.ndarray, np.ndarray]:
    """Heights ``(E, STEPS + 1)`` and road velocities ``(E, STEPS)`` of 600 episodes of
    one generator."""
    profile, rng = road(), np.random.default_rng(8608)
    heights, velocities = [], []
    for _ in range(600):
        profile.reset(rng)
        heights.append(profile.heights.copy())
        velocities.append(profile.table[:, 0].copy())
    return np.array(heights), np.array(velocities)


def test_the_band_and_the_amplitudes_hold_the_standards_power():
    profile = road()
    assert profile.band == pytest.approx((N_LOW, N_HIGH), rel=1e-12)
    assert profile.frequencies.min() <= N_LOW + 1 / 204.8 and profile.frequencies.max() < N_HIGH
    assert np.sum(profile.amplitudes**2) / 2 == pytest.approx(band_power(N_LOW, N_HIGH), rel=1e-12)


def test_the_profiles_variance_is_the_band_integral(episodes):
    heights, _ = episodes
    expected = band_power(N_LOW, N_HIGH)  # 2.317e-4 m^2: a 15 mm rms road
    assert heights.var() == pytest.approx(expected, rel=0.05)


@pytest.mark.parametrize("octave", [0.0625, 0.125, 0.25, 0.5, 1.0])
def test_the_profiles_psd_is_the_standards_in_every_octave(episodes, octave):
    heights, _ = episodes
    n, psd = welch(heights, fs=1.0 / (SPEED * PERIOD), nperseg=512, axis=-1)
    mean = psd.mean(axis=0)
    inside = (n >= octave) & (n < 2 * octave)
    measured = mean[inside].sum() * (n[1] - n[0])
    assert measured == pytest.approx(band_power(octave, 2 * octave), rel=0.15)


def test_the_held_road_velocity_has_the_variance_of_the_standards_road(episodes):
    """The mean velocity over a period of a wave of frequency n and amplitude A has
    amplitude A |2 sin(π n v T)| / T, so its variance is
    ∫ G_d(n) (2 sin(π n v T) / T)^2 dn over the band."""
    _, velocities = episodes

    def density(n: float) -> float:
        return G_C * (n / 0.1) ** -2 * (2 * np.sin(np.pi * n * SPEED * PERIOD) / PERIOD) ** 2

    expected, _ = quad(density, N_LOW, N_HIGH, limit=200)
    assert velocities.var() == pytest.approx(expected, rel=0.05)
    # below the white road's 4 π^2 G_d(n0) n0^2 v^2 (n_high - n_low): the period's mean
    white = 4 * np.pi**2 * G_C * 0.1**2 * SPEED**2 * (N_HIGH - N_LOW)
    assert 0.5 * white < expected < white


def test_the_classes_scale_the_power_by_four():
    variances = [np.sum(road(c).amplitudes ** 2) / 2 for c in "ABCDEFGH"]
    np.testing.assert_allclose(np.diff(np.log(variances) / np.log(4.0)), 1.0, rtol=1e-12)
    assert variances[0] == pytest.approx(band_power(N_LOW, N_HIGH, 16e-6), rel=1e-12)


def test_a_seed_gives_its_road_and_another_seed_another():
    a, b, c = road(), road(), road()
    a.reset(np.random.default_rng(3))
    b.reset(np.random.default_rng(3))
    c.reset(np.random.default_rng(4))
    np.testing.assert_array_equal(a.table, b.table)
    assert np.abs(a.table - c.table).max() > 0.1


def test_successive_episodes_are_independent(episodes):
    """Heights at the same point of consecutive episodes: correlation about 0 (its
    standard error over 599 pairs of nearly independent profiles is about 0.04 at a
    point; averaged over the points, less)."""
    heights, _ = episodes
    centred = heights - heights.mean(axis=0)
    correlation = (centred[:-1] * centred[1:]).mean() / centred.var()
    assert abs(correlation) < 0.05


def test_the_road_feeds_the_quarter_cars_road_velocity():
    spec = load_plant_definition("quarter_car").spec
    config = VariationConfig.model_validate({"iso8608_road": {"road_class": "B", "speed": 20.0}})
    (profile,) = build_variations(config, spec, episode_steps=STEPS)
    profile.reset(np.random.default_rng(0))
    out = np.zeros(1)
    profile.disturbance(5, out)
    assert out[0] == profile.table[5, 0] == (profile.heights[6] - profile.heights[5]) / PERIOD


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("road_class", "I", "'A', 'B', 'C', 'D', 'E', 'F', 'G' or 'H'"),
        ("speed", 0.5, "greater than or equal to 1"),
        ("speed", 75.0, "less than or equal to 60"),
        ("input", "force", "road_velocity"),
    ],
)
def test_a_bad_road_exits_2_naming_the_field(field, value, expected, tmp_path, capsys):
    data = yaml.safe_load(SCENARIO.read_text())
    data["test"][1]["variations"]["iso8608_road"][field] = value
    path = tmp_path / "road.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"iso8608_road.{field}" in err and expected in err, err


def test_the_velocity_bound_holds_every_episode_and_is_the_scenarios_declared_one(episodes):
    _, velocities = episodes
    assert np.abs(velocities).max() <= road().velocity_bound
    declared = declared_disturbance(load_scenario(SCENARIO))
    # the roughest condition: class D at 20 m/s (class C at 30 m/s holds a quarter of D's
    # power per unit band, over a narrower band of faster waves)
    d_bound = road("D").velocity_bound
    assert declared == pytest.approx([max(d_bound, road("C", 30.0).velocity_bound)], rel=1e-12)
    assert d_bound == pytest.approx(2 * road("C").velocity_bound, rel=1e-12)
