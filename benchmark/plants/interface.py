"""The plant interface that every simulator (FMU, MuJoCo) is adapted to.

A plant is a physical system stepped at a fixed control period. Its interface is named
by a :class:`PlantSpec`: which variables are the state, which are the action, which
inputs carry additive disturbance accelerations, which parameters set the initial
state, and which parameters a scenario may tune between episodes.

Every array is ``float64``. ``state`` has shape ``(n,)`` in the order of
``PlantSpec.state_names``; ``action`` has shape ``(m,)`` in the order of
``PlantSpec.action_names``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from benchmark.errors import UserInputError


@dataclass(frozen=True)
class PlantSpec:
    """What a plant exposes, and the finite bounds of its state and action.

    Attributes:
        name: short identifier, e.g. ``"cartpole"``.
        kind: ``"fmu"`` or ``"a1"`` (the MuJoCo quadruped adapter).
        control_period: seconds advanced by one :meth:`Plant.step`.
        state_names: output variables forming the state, shape ``(n,)``.
        state_low, state_high: finite bounds of the state, shape ``(n,)``; a state
            outside them ends the episode as a plant failure.
        action_names: input variables forming the action, shape ``(m,)``.
        action_low, action_high: actuator range, shape ``(m,)``.
        knowledge: whose physics knowledge and learning-agent defaults apply: a bundled
            plant's name (``"cartpole"``) or ``"generic"`` (plant file ``knowledge``;
            :func:`benchmark.plants.bundle.plant_knowledge`).
        disturbance_names: inputs that receive additive disturbance accelerations,
            shape ``(d,)``; may be empty.
        initial_state_names: variables that set the initial value of each state before
            initialisation (aligned with ``state_names``): parameters, or an FMU's outputs
            or locals with ``initial="exact"``; empty if the plant sets its own start.
        parameter_names: tunable parameters (set between episodes).
        parameter_ranges: the closed range ``(low, high)`` of each tunable parameter that
            declares one (plant file ``plant.parameters``, in the parameter's units);
            scenarios are checked against it (:meth:`check_parameters`).
        fmu_path: the FMU file for ``kind == "fmu"``.
        options: adapter-specific settings (e.g. the A1's gait), passed through.
        plant_file: the plant file this spec was read from (for messages), or None.
    """

    name: str
    kind: str
    control_period: float
    state_names: tuple[str, ...]
    state_low: np.ndarray
    state_high: np.ndarray
    action_names: tuple[str, ...]
    action_low: np.ndarray
    action_high: np.ndarray
    knowledge: str
    disturbance_names: tuple[str, ...] = ()
    initial_state_names: tuple[str, ...] = ()
    parameter_names: tuple[str, ...] = ()
    parameter_ranges: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    fmu_path: Path | None = None
    options: Mapping[str, object] = field(default_factory=dict)
    plant_file: Path | None = None

    @property
    def n_state(self) -> int:
        return len(self.state_names)

    @property
    def n_action(self) -> int:
        return len(self.action_names)

    def state_index(self, name: str) -> int:
        """Index of a state variable by name (raises ``KeyError`` listing the names)."""
        try:
            return self.state_names.index(name)
        except ValueError:
            raise KeyError(f"{name!r} is not a state of {self.name}: {self.state_names}") from None

    def check_parameters(
        self, values: Mapping[str, float | tuple[float, float]], source: str | Path, field: str
    ) -> None:
        """Raise a :class:`~benchmark.errors.UserInputError` at ``<field>.<name>`` of
        ``source`` for the first of ``values`` that is not a tunable parameter, or whose
        value (a number, or both bounds of a range ``(low, high)`` drawn from) lies
        outside the parameter's declared range."""
        for name, value in values.items():
            if name not in self.parameter_names:
                raise UserInputError(
                    source,
                    field=f"{field}.{name}",
                    found=name,
                    expected=f"a tunable parameter of {self.name}: "
                    + (", ".join(self.parameter_names) or "(none)"),
                )
            if name not in self.parameter_ranges:
                continue
            low, high = self.parameter_ranges[name]
            bounds = value if isinstance(value, tuple) else (value,)
            if not all(low <= float(v) <= high for v in bounds):
                raise UserInputError(
                    source,
                    field=f"{field}.{name}",
                    found=list(value) if isinstance(value, tuple) else value,
                    expected=f"{'a range inside' if isinstance(value, tuple) else 'a value in'} "
                    f"[{low:g}, {high:g}], the range of {name} "
                    f"declared in {plant_source(self)} (plant.parameters)",
                )


def plant_source(spec: PlantSpec) -> str:
    """How messages name a plant: its plant file, or ``plant <name>`` without one."""
    return str(spec.plant_file) if spec.plant_file is not None else f"plant {spec.name}"


@runtime_checkable
class Plant(Protocol):
    """A simulator stepped at ``spec.control_period``.

    ``step`` returns a view of an internal buffer that the next call overwrites: copy it
    to keep it. A failed step raises :class:`benchmark.errors.PlantFailure`.

    A plant whose simulator can flag a result that it still uses (an FMU's Warning
    status) may count those calls since the last :meth:`reset` in an integer attribute
    ``warnings``; the evaluation reports it per episode (``plant_warnings``,
    :func:`plant_warnings`). A plant without one has none.
    """

    spec: PlantSpec

    def parameters(self) -> dict[str, float]:
        """Current values of the tunable parameters."""
        ...

    def set_parameters(self, values: Mapping[str, float]) -> None:
        """Set tunable parameters; they take effect from the next :meth:`reset`."""
        ...

    def reset(self, state: np.ndarray | None = None) -> np.ndarray:
        """Start a new episode at ``state`` (shape ``(n,)``), or the plant's default."""
        ...

    def step(self, action: np.ndarray, disturbance: np.ndarray | None = None) -> np.ndarray:
        """Advance one control period with ``action`` (``(m,)``, clipped by the plant to
        its actuator range) and additive disturbance accelerations (``(d,)``); return
        the new state (``(n,)``)."""
        ...

    def close(self) -> None:
        """Release the simulator."""
        ...


def plant_warnings(plant: Plant) -> int:
    """The calls of ``plant``'s simulator since its last reset that returned a result
    flagged but used (its ``warnings``, :class:`Plant`); 0 for a plant that counts none."""
    return int(getattr(plant, "warnings", 0))
