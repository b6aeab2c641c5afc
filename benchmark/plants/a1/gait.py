"""Trot gait scheduler: which legs are in stance, and how far each swing has gone.

Legs are in the order ``("FR", "FL", "RR", "RL")``. The diagonal pairs FR+RL and
FL+RR are half a cycle apart. Each leg is in stance for the first ``duty`` of its own
cycle and swings for the rest; with the defaults (2 Hz, duty 0.6) a leg stands 0.3 s and
swings 0.2 s, and all four feet are down for 0.05 s twice a cycle.
"""

from __future__ import annotations

from dataclasses import dataclass

TROT_OFFSETS = (0.0, 0.5, 0.5, 0.0)


@dataclass(frozen=True)
class TrotGait:
    """A periodic trot.

    Attributes:
        frequency: gait cycles per second, Hz.
        duty: fraction of a cycle a leg spends in stance.
    """

    frequency: float = 2.0
    duty: float = 0.6

    @property
    def stance_duration(self) -> float:
        """Seconds a foot stays on the ground per cycle."""
        return self.duty / self.frequency

    @property
    def swing_duration(self) -> float:
        """Seconds a foot spends in the air per cycle."""
        return (1.0 - self.duty) / self.frequency

    def leg_phase(self, leg: int, time: float) -> tuple[bool, float]:
        """``(in_stance, progress)`` of ``leg`` at ``time`` (s); progress in ``[0, 1)``
        through the current stance or swing."""
        phase = (time * self.frequency + TROT_OFFSETS[leg]) % 1.0
        if phase < self.duty:
            return True, phase / self.duty
        return False, (phase - self.duty) / (1.0 - self.duty)
