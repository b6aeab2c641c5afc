"""The ``variations`` mapping of a scenario condition (:class:`VariationConfig`), and
its building into the variations (:func:`build_variations`), checked against the plant.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, ValidationInfo, field_validator

from benchmark.config_file import Pair, Strict, vector_by_name
from benchmark.env.road_profile import RoadConfig, RoadProfile
from benchmark.env.variations import (
    ActuationLatency,
    ActuatorNoise,
    ActuatorSaturation,
    BetaDisturbance,
    ObservationLatency,
    ObservationNoise,
    PlantParameters,
    Push,
    Variation,
)
from benchmark.errors import UserInputError
from benchmark.plants.interface import PlantSpec

Range = Pair


def _non_negative(value: float | dict[str, float], finite: bool) -> float | dict[str, float]:
    """``value`` (one number, or numbers by name) if every number is ≥ 0 (and finite if
    ``finite``), else a ValueError naming the first that is not."""
    items = value.items() if isinstance(value, dict) else [("", value)]
    for name, number in items:
        if not (number >= 0 and (math.isfinite(number) or not finite)):
            where = f" for {name!r}" if name else ""
            kind = "a finite number >= 0" if finite else "a number >= 0"
            raise ValueError(f"{kind}{where} (found {number})")
    return value


class LatencyConfig(Strict):
    steps: int = Field(ge=0, description="control periods of delay (the maximum if random)")
    random: bool = Field(False, description="draw the delay from 0..steps at every step")


class NoiseConfig(Strict):
    std: float | dict[str, float] = Field(
        description="std (>= 0), one number or by variable name (0 for the names left out)"
    )

    @field_validator("std")
    @classmethod
    def _check(cls, std: float | dict[str, float]) -> float | dict[str, float]:
        return _non_negative(std, finite=True)


class SaturationConfig(Strict):
    limit: float | dict[str, float] = Field(
        description="|action| limit (>= 0), one number or by action name (the actions left "
        "out are not limited)"
    )

    @field_validator("limit")
    @classmethod
    def _check(cls, limit: float | dict[str, float]) -> float | dict[str, float]:
        return _non_negative(limit, finite=False)


class BetaConfig(Strict):
    scale: float = 2.0
    ab_range: Range = (0.0, 11.0)
    law: Literal["independent", "authors"] = Field(
        "independent",
        description="independent: a, b once per run (or per episode), fresh Beta draws at "
        "every step (METHOD §3); authors: the authors' code's law, a, b drawn at every step "
        "and the Beta draws from a generator seeded 1 made afresh at every step",
    )
    per_episode: bool = False

    @field_validator("per_episode")
    @classmethod
    def _check_per_episode(cls, per_episode: bool, info: ValidationInfo) -> bool:
        if per_episode and info.data.get("law") == "authors":
            raise ValueError("false (or absent) with law authors: its a, b are drawn every step")
        return per_episode


class PushConfig(Strict):
    magnitude: float | dict[str, float]
    duration_steps: int = Field(1, ge=1)
    rate_hz: float = Field(gt=0)


class VariationConfig(Strict):
    """The ``variations`` mapping of a scenario condition."""

    parameters: dict[str, float | Range] = Field(
        {},
        description="plant parameters: a value, or [low, high] drawn uniformly per episode; "
        "checked against the ranges of the plant file",
    )
    actuation_latency: LatencyConfig | None = None
    observation_latency: LatencyConfig | None = None
    observation_noise: NoiseConfig | None = None
    actuator_noise: NoiseConfig | None = None
    actuator_saturation: SaturationConfig | None = None
    beta_disturbance: BetaConfig | None = None
    push: PushConfig | None = None
    iso8608_road: RoadConfig | None = None

    @field_validator("parameters")
    @classmethod
    def _check_parameters(cls, parameters: dict[str, float | Range]) -> dict[str, float | Range]:
        for name, value in parameters.items():
            bounds = value if isinstance(value, tuple) else (value,)
            if not all(math.isfinite(v) for v in bounds):
                raise ValueError(f"finite numbers for parameter {name!r} (found {value})")
            if isinstance(value, tuple) and not value[0] <= value[1]:
                raise ValueError(f"[low, high] with low <= high for parameter {name!r}")
        return parameters


def _latencies(config: VariationConfig, episode_steps: int, source: str) -> list[Variation]:
    """The actuation and observation latencies, of at most ``episode_steps`` steps."""
    for name in ("actuation_latency", "observation_latency"):
        latency = getattr(config, name)
        if latency is not None and latency.steps > episode_steps:
            raise UserInputError(
                source,
                field=f"variations.{name}.steps",
                found=latency.steps,
                expected=f"at most the episode's {episode_steps} steps (a longer delay "
                "never shows the episode's later values; its line holds steps + 1 of them)",
            )
    out: list[Variation] = []
    if config.actuation_latency and config.actuation_latency.steps > 0:
        act = config.actuation_latency
        out.append(ActuationLatency(act.steps, act.random))
    if config.observation_latency and config.observation_latency.steps > 0:
        obs = config.observation_latency
        out.append(ObservationLatency(obs.steps, obs.random))
    return out


def _limits_and_noise(config: VariationConfig, spec: PlantSpec, source: str) -> list[Variation]:
    """The actuator saturation, the actuator noise and the observation noise, by the
    plant's action and state names."""
    out: list[Variation] = []
    if config.actuator_saturation:
        limit = vector_by_name(
            config.actuator_saturation.limit,
            spec.action_names,
            math.inf,
            source,
            "variations.actuator_saturation.limit",
        )
        out.append(ActuatorSaturation(limit))
    noises = (
        ("actuator_noise", spec.action_names, ActuatorNoise),
        ("observation_noise", spec.state_names, ObservationNoise),
    )
    for name, names, noise in noises:
        setting = getattr(config, name)
        if setting:
            std = vector_by_name(setting.std, names, 0.0, source, f"variations.{name}.std")
            out.append(noise(std))
    return out


def _disturbances(
    config: VariationConfig, spec: PlantSpec, episode_steps: int, source: str
) -> list[Variation]:
    """The Beta disturbance, the pushes and the ISO 8608 road, on a plant with
    disturbance inputs."""
    if (config.beta_disturbance or config.push or config.iso8608_road) and not (
        spec.disturbance_names
    ):
        raise UserInputError(
            source,
            field="variations",
            found="a disturbance",
            expected=f"a plant with disturbance inputs ({spec.name} has none)",
        )
    inputs = spec.disturbance_names
    out: list[Variation] = []
    if config.beta_disturbance:
        b = config.beta_disturbance
        out.append(
            BetaDisturbance(
                b.scale, b.ab_range, b.per_episode, len(inputs), episode_steps, law=b.law
            )
        )
    if config.push:
        push = config.push
        magnitude = vector_by_name(push.magnitude, inputs, 0.0, source, "variations.push.magnitude")
        out.append(
            Push(magnitude, push.duration_steps, push.rate_hz, spec.control_period, episode_steps)
        )
    if config.iso8608_road:
        road = config.iso8608_road
        if road.input is None and len(inputs) == 1:
            index = 0
        elif road.input in inputs:
            index = inputs.index(road.input)
        else:
            raise UserInputError(
                source,
                field="variations.iso8608_road.input",
                found=road.input or f"none, on a plant with {len(inputs)} disturbance inputs",
                expected="the plant's road-velocity input, one of " + ", ".join(inputs),
            )
        out.append(RoadProfile(road, index, len(inputs), spec.control_period, episode_steps))
    return out


def build_variations(
    config: VariationConfig, spec: PlantSpec, episode_steps: int, source: str = "scenario"
) -> list[Variation]:
    """The variations a condition asks for, checked against the plant's interface and
    against ``episode_steps`` (a latency of at most that many steps), in the order the
    loop applies them: the plant parameters, the latencies, the saturation and noise,
    the disturbances."""
    params: dict[str, float | Range] = dict(config.parameters)
    spec.check_parameters(params, source, "variations.parameters")
    return [
        *([PlantParameters(params)] if params else []),
        *_latencies(config, episode_steps, source),
        *_limits_and_noise(config, spec, source),
        *_disturbances(config, spec, episode_steps, source),
    ]
