"""ISO 8608 road profiles as a disturbance: a seeded random road of a given class, driven
over at a constant speed, fed to a plant's road-velocity input (the quarter car's
``road_velocity``).

The road. ISO 8608 gives the one-sided displacement PSD of a road class as
``G_d(n) = G_d(n0) (n / n0)^-2`` [m^3] over the spatial frequency ``n`` [cycles/m], with
``n0 = 0.1`` cycles/m and the class's geometric mean ``G_d(n0)``: 16e-6 m^3 for class A,
four times more for each class after it up to H (:data:`ISO8608_CLASSES`). The profile is
a sum of cosines with the standard's PSD and random phases (the spectral representation
of a Gaussian stationary process): spatial frequencies ``m Δn`` on the grid of an FFT of
``M`` samples spaced ``Δx = v T`` (speed ``v``, control period ``T``), ``Δn = 1 / (M Δx)``,
each of amplitude ``A_m = sqrt(2 ∫ G_d dn)`` over its bin ``[(m - 1/2) Δn, (m + 1/2) Δn]``
clipped to the band, so that the profile's variance, ``Σ A_m^2 / 2``, is the band integral
``G_d(n0) n0^2 (1 / n_low - 1 / n_high)`` exactly. The band is ``band`` (default
``[0.011, 2.83]`` cycles/m, wavelengths 90 m to 0.35 m, the range of ISO 8608's
classification as usually quoted), its top cut just below the Nyquist frequency of the
samples, ``1 / (2 Δx)``, at the FFT's last whole bin: a road velocity held over a control
period cannot carry shorter waves (at 20 m/s and 10 ms, 2.5 cycles/m). ``M`` is the
smallest power of two that covers the episode and puts the grid's first bin below the
band (``Δn ≤ n_low / 2``), so the whole band is drawn and the profile never repeats
within an episode.

The input. A step ``k`` adds the road's mean vertical velocity over the period,
``(z(x_{k+1}) - z(x_k)) / T``, to the plant's road-velocity input: integrated over the
period it gives the profile's height at every sample exactly. Each reset draws the
episode's phases, uniform on ``[0, 2π)``, from the episode's generator: a new stretch of
road of the same class each episode.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field, field_validator

from benchmark.config_file import Pair, Strict
from benchmark.env.variations import TableDisturbance

REFERENCE_FREQUENCY = 0.1
"""``n0`` [cycles/m], where ISO 8608 gives a class's displacement PSD."""

ISO8608_CLASSES = {road: 16e-6 * 4.0**i for i, road in enumerate("ABCDEFGH")}
"""``G_d(n0)`` [m^3] of each ISO 8608 road class: the geometric mean of the class's band,
16e-6 for A, each class after it four times the one before (B 64e-6, C 256e-6, D 1024e-6,
..., H 262144e-6)."""

SPEED_RANGE = (1.0, 60.0)
"""The speeds [m/s] a road may be driven at: 3.6 to 216 km/h."""


class RoadConfig(Strict):
    """The ``iso8608_road`` variation of a scenario condition."""

    road_class: Literal["A", "B", "C", "D", "E", "F", "G", "H"] = Field(
        description="the ISO 8608 road class, A (smoothest) to H"
    )
    speed: float = Field(
        ge=SPEED_RANGE[0], le=SPEED_RANGE[1], description="the vehicle's speed [m/s], constant"
    )
    band: Pair = Field(
        (0.011, 2.83),
        description="[low, high] spatial frequencies of the profile [cycles/m], 0 < low < high; "
        "the top is cut at the control period's Nyquist frequency 1 / (2 speed T)",
    )
    input: str | None = Field(
        None,
        description="the plant's road-velocity disturbance input (default: its only one)",
    )

    @field_validator("band")
    @classmethod
    def _check_band(cls, band: tuple[float, float]) -> tuple[float, float]:
        low, high = band
        if not (0 < low < high and math.isfinite(high)):
            raise ValueError(f"0 < low < high, finite (found {list(band)})")
        return band


def displacement_psd(road_class: str, n: np.ndarray) -> np.ndarray:
    """ISO 8608's ``G_d(n)`` [m^3] of ``road_class`` at spatial frequencies ``n``
    [cycles/m] (any shape)."""
    return ISO8608_CLASSES[road_class] * (np.asarray(n) / REFERENCE_FREQUENCY) ** -2.0


class RoadProfile(TableDisturbance):
    """A seeded ISO 8608 road of ``road_class`` at ``speed`` [m/s] on disturbance input
    ``index`` of ``n_inputs`` (module docstring); one profile per episode.

    Attributes:
        spacing: ``Δx = v T`` [m], the distance covered in a control period.
        samples: ``M``, the FFT's samples (a power of two).
        band: ``(n_low, n_high)`` [cycles/m], the band drawn: ``band``, its top cut below
            the Nyquist frequency at the last whole bin, ``(M/2 - 1/2) Δn``.
        frequencies, amplitudes: the cosines' spatial frequencies [cycles/m] and
            amplitudes [m], ``(N,)``.
        heights: the episode's profile at the ``episode_steps + 1`` sample points [m]
            (after a reset).
    """

    def __init__(
        self,
        config: RoadConfig,
        index: int,
        n_inputs: int,
        control_period: float,
        episode_steps: int,
    ) -> None:
        self.index, self.control_period = index, control_period
        self.shape = (episode_steps, n_inputs)
        self.spacing = config.speed * control_period
        low = config.band[0]
        samples = max(episode_steps + 1, math.ceil(2.0 / (low * self.spacing)))
        self.samples = 1 << (samples - 1).bit_length()
        step = 1.0 / (self.samples * self.spacing)
        self.band = (low, min(config.band[1], (self.samples // 2 - 0.5) * step))
        high = self.band[1]
        bins = np.arange(math.floor(low / step + 0.5), math.ceil(high / step - 0.5) + 1)
        edges_low = np.clip((bins - 0.5) * step, low, high)
        edges_high = np.clip((bins + 0.5) * step, low, high)
        # ∫ G_d(n0) n0^2 n^-2 dn over each bin, clipped to the band
        power = ISO8608_CLASSES[config.road_class] * REFERENCE_FREQUENCY**2
        power = power * (1.0 / edges_low - 1.0 / edges_high)
        keep = power > 0
        self.bins, self.frequencies = bins[keep], bins[keep] * step
        self.amplitudes = np.sqrt(2.0 * power[keep])

    @property
    def velocity_bound(self) -> float:
        """The largest road velocity [m/s] any episode can hold: the mean velocity over a
        period of a wave of frequency ``n`` and amplitude ``A`` is at most
        ``A |2 sin(π n Δx)| / T``, and the waves' bounds add."""
        slopes = np.abs(2.0 * np.sin(np.pi * self.frequencies * self.spacing)) / self.control_period
        return float(np.sum(self.amplitudes * slopes))

    def reset(self, rng: np.random.Generator) -> None:
        phases = rng.uniform(0.0, 2.0 * np.pi, self.bins.size)
        spectrum = np.zeros(self.samples // 2 + 1, dtype=np.complex128)
        spectrum[self.bins] = self.amplitudes * np.exp(1j * phases)
        # z(x_k) = Σ A_m cos(2π m k / M + φ_m), by the inverse real FFT
        self.heights = np.fft.irfft(spectrum, self.samples)[: self.shape[0] + 1] * (
            self.samples / 2.0
        )
        self.table = np.zeros(self.shape)
        self.table[:, self.index] = np.diff(self.heights) / self.control_period
