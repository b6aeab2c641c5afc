"""Composite plants: several co-simulation FMUs coupled by an SSP system structure, stepped
by a fixed-step master, behind :class:`~benchmark.plants.interface.Plant`.

A plant file of ``plant.type: ssp`` names the system structure (``plant.ssd``: an ``.ssd``
file, or an ``.ssp`` archive holding one and its FMUs; read and checked by
:mod:`benchmark.plants.ssd`) and, as for one FMU, the state, the action, the disturbance
inputs, the initial-state parameters and the tunable parameters, each a connector
qualified as ``component.variable`` (``cartpole.x``, ``motor.voltage``). An action or a
disturbance is an input that no connection drives.

The master. One control period is ``m = control_period / communication_step`` communication
steps of ``h`` seconds (``plant.communication_step``, a divisor of the control period;
default: the control period; a whole number of the fixed internal step of each component
that declares one, :func:`~benchmark.plants.fmu_model.check_internal_step`). The action and the
disturbances are held over the period; over a communication step every component holds
its inputs (zero-order hold).

* ``gauss_seidel`` (the default) steps the components one after another. Order: the
  connection order, i.e. the order in which the components first appear in the SSD's
  connections (each connection's start element before its end element; components that
  no connection names last, in element order), changed only where needed so that a
  component whose connected output responds directly to its inputs (direct feedthrough,
  by its FMU's ``ModelStructure``) is stepped before every component it feeds. Before its
  step over ``[t, t + h]``, a component's connected inputs take the start connectors'
  newest values: at ``t + h`` from a component already stepped in this sweep, at ``t``
  from one stepped later (a one-step delay on that connection; it only ever carries an
  output without direct feedthrough). A cycle of connections whose outputs all have direct
  feedthrough is an algebraic loop, which this master would have to iterate; it is refused
  (exit 2, naming the connections), as Jacobi accepts it.
* ``jacobi`` steps every component over ``[t, t + h]`` with every connected input at its
  start connector's value at ``t``: each connection carries a one-communication-step
  delay. Against Gauss–Seidel, the connections that Gauss–Seidel evaluates fresh (start
  component stepped earlier in its sweep) are delayed by one communication step ``h``,
  and nothing else differs; at the first step after a reset, the delayed value is the
  start connector's output as its component initialised.

For the bundled cart-pole with a motor (``benchmark/plants/cartpole_motor/``) the sweep is
motor, then cart-pole: the motor's force responds directly to its voltage and velocity,
the cart-pole's velocity does not respond directly to the force, so the velocity the
motor sees is the one at the start of the step, and the force the cart-pole holds is the
motor's force at its end.

Every component is a :class:`~benchmark.plants.fmu.FMUPlant` stepped at ``h``, so all of the
single-FMU adapter holds for each: names resolved once, every FMI status checked, a NaN
or Inf output a :class:`~benchmark.errors.PlantFailure` naming the component, recovery of a
failed instance at the next reset, a reset by snapshot (a component without initial-state
values, e.g. the motor) or by re-initialisation with the initial-state parameters (which
are set as that component's parameters), log messages to ``benchmark.plants.fmu``. After
a reset to a requested state the composite state read back must equal it within
:data:`~benchmark.plants.fmu.INITIAL_STATE_RTOL`, by the single-FMU adapter's check.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Mapping
from contextlib import ExitStack
from dataclasses import dataclass, field

import numpy as np

from benchmark.errors import PlantFailure, UserInputError
from benchmark.plants.fmu import FMUPlant
from benchmark.plants.fmu_model import check_internal_step, substeps
from benchmark.plants.interface import PlantSpec, plant_source
from benchmark.plants.knowledge import GENERIC
from benchmark.plants.ssd import Connection, SystemStructure, read_system_structure

GAUSS_SEIDEL = "gauss_seidel"
JACOBI = "jacobi"
MASTERS = (GAUSS_SEIDEL, JACOBI)


def sweep_order(structure: SystemStructure) -> list[str]:
    """The Gauss–Seidel order of the components (module docstring); an algebraic loop is a
    :class:`~benchmark.errors.UserInputError` naming its connections."""
    rank: dict[str, int] = {}
    for connection in structure.connections:
        for component, _ in (connection.start, connection.end):
            rank.setdefault(component, len(rank))
    for component in structure.components:
        rank.setdefault(component, len(rank))
    before: dict[str, dict[str, Connection]] = {c: {} for c in rank}
    for connection in structure.connections:
        (start, output), (end, _) = connection.start, connection.end
        if structure.components[start].feedthrough(output):
            before[end].setdefault(start, connection)
    order: list[str] = []
    waiting = sorted(rank, key=rank.get)
    while waiting:
        ready = [c for c in waiting if all(s in order for s in before[c])]
        if not ready:
            raise _algebraic_loop(structure, waiting, before)
        order.append(ready[0])
        waiting.remove(ready[0])
    return order


def _algebraic_loop(
    structure: SystemStructure, waiting: list[str], before: dict[str, dict[str, Connection]]
) -> UserInputError:
    """The error for a cycle among ``waiting`` (each waits for another of them)."""
    path = [waiting[0]]
    while True:
        nxt = next(s for s in before[path[-1]] if s in waiting)
        if nxt in path:
            cycle = path[path.index(nxt) :] + [nxt]
            break
        path.append(nxt)
    connections = [before[cycle[i]][cycle[i + 1]].element for i in range(len(cycle) - 1)]
    connections.reverse()
    return UserInputError(
        structure.source,
        field=connections[0],
        found="an algebraic loop under Gauss-Seidel: "
        + "; ".join(connections)
        + " (every output on it responds directly to its component's inputs)",
        expected="a loop through an output without direct feedthrough, or plant.master: "
        "jacobi (every connection then carries a one-communication-step delay)",
    )


@dataclass
class _Component:
    """One component: the variables the master reads and writes, and its plant."""

    name: str
    reads: list[str] = field(default_factory=list)
    writes: list[str] = field(default_factory=list)
    disturbances: list[str] = field(default_factory=list)
    parameters: list[str] = field(default_factory=list)
    fields: dict[str, str] = field(default_factory=dict)
    links: list[tuple[str, Connection]] = field(default_factory=list)
    plant: FMUPlant | None = None

    def add(self, names: list[str], variable: str) -> int:
        if variable not in names:
            names.append(variable)
        return names.index(variable)


class CompositePlant:
    """Several FMUs coupled by an SSP system structure, stepped at ``spec.control_period``
    by the master of ``spec.options["master"]`` (module docstring).

    The components' outputs that the master reads and their inputs that it writes are
    slices of two arrays that the components' :class:`FMUPlant` instances read into and
    write from (their state and input buffers), so a connection is one copy between them.
    """

    def __init__(self, spec: PlantSpec) -> None:
        self.spec = spec
        source = self._source = plant_source(spec)
        master = spec.options.get("master", GAUSS_SEIDEL)
        h = float(spec.options.get("communication_step", spec.control_period))
        m = substeps(spec.control_period, h)
        if master not in MASTERS or m is None:
            raise UserInputError(
                source,
                field="plant.master" if master not in MASTERS else "plant.communication_step",
                found=master if master not in MASTERS else h,
                expected=f"one of {MASTERS}"
                if master not in MASTERS
                else f"a divisor of control_period {spec.control_period:g} s",
            )
        self._jacobi = master == JACOBI
        self._substeps = m
        structure = read_system_structure(spec.fmu_path, source)
        try:
            if spec.options.get("internal_step") != "adaptive":
                for component in structure.components.values():
                    check_internal_step(
                        component.model, h, component.fmu_path, source, "plant.communication_step"
                    )
            components = self._route(structure)
            order = list(structure.components) if self._jacobi else sweep_order(structure)
            self._layout(components)
            self._open(components, structure, spec.control_period / m)
        finally:
            structure.close()
        self._components = components
        self._plants = [c.plant for c in components]
        by_name = {c.name: i for i, c in enumerate(components)}
        self._sweep = [self._calls[by_name[name]] for name in order]
        self._sweep_components = [components[by_name[name]] for name in order]
        at = [j for _, j in self._state_at]
        if at == list(range(at[0], at[0] + len(at))):
            # the state's connectors lie side by side: the state is a view of the outputs
            self._state, self._state_at = self._out[at[0] : at[0] + len(at)], []
        else:
            self._state = np.zeros(spec.n_state)
        self._initial_defaults = [c.plant.parameters()[v] for c, v in self._initial_refs]
        groups: dict[str, tuple[FMUPlant, list[str], list[int]]] = {}
        for i, (c, variable) in enumerate(self._initial_refs):
            _, variables, at = groups.setdefault(c.name, (c.plant, [], []))
            variables.append(variable)
            at.append(i)
        self._initial_groups = list(groups.values())
        self._initial_overridden = False

    def _route(self, structure: SystemStructure) -> list[_Component]:
        """Split the plant file's connectors and the connections over the components."""
        spec = self.spec
        components = {name: _Component(name) for name in structure.components}
        driven = {connection.end: connection for connection in structure.connections}

        def locate(name: str, group: str) -> tuple[_Component, str]:
            component, _, variable = name.partition(".")
            if component not in components or not variable:
                raise UserInputError(
                    self._source,
                    field=f"plant.{group}",
                    found=name,
                    expected="component.variable with a component of "
                    f"{structure.source.name}: " + ", ".join(components),
                )
            if group in ("action", "disturbance") and (component, variable) in driven:
                raise UserInputError(
                    self._source,
                    field=f"plant.{group}",
                    found=name,
                    expected="an input that no connection drives "
                    f"({driven[component, variable].element} drives it)",
                )
            c = components[component]
            c.fields[variable] = f"plant.{group}"
            return c, variable

        self._state_refs = [locate(name, "state") for name in spec.state_names]
        self._action_refs = [locate(name, "action") for name in spec.action_names]
        self._disturbance_refs = [locate(n, "disturbance") for n in spec.disturbance_names]
        self._initial_refs = [locate(n, "initial_state") for n in spec.initial_state_names]
        self._parameter_refs = {n: locate(n, "parameters") for n in spec.parameter_names}
        for c, variable in self._state_refs:
            c.add(c.reads, variable)
        for c, variable in self._action_refs:
            c.add(c.writes, variable)
        for c, variable in self._disturbance_refs:
            c.add(c.disturbances, variable)
        for c, variable in [*self._initial_refs, *self._parameter_refs.values()]:
            c.add(c.parameters, variable)
        for connection in structure.connections:
            (start, output), (end, target) = connection.start, connection.end
            components[start].add(components[start].reads, output)
            components[end].add(components[end].writes, target)
            components[end].links.append((target, connection))
        for name, component in structure.components.items():
            for variable in component.parameter_values:
                components[name].add(components[name].parameters, variable)
        return list(components.values())

    def _layout(self, components: list[_Component]) -> None:
        """The two arrays (outputs read, inputs written: each component's writes, then its
        disturbances) and every route as an index into them."""
        out_at, in_at, n_out, n_in = {}, {}, 0, 0
        for c in components:
            out_at[c.name], in_at[c.name] = n_out, n_in
            n_out += len(c.reads)
            n_in += len(c.writes) + len(c.disturbances)
        self._out, self._in = np.zeros(n_out), np.zeros(n_in)
        self._out_c = (ctypes.c_double * n_out).from_buffer(self._out)
        self._in_c = (ctypes.c_double * n_in).from_buffer(self._in)
        self._out_at, self._in_at = out_at, in_at
        self._state_at = [
            (i, out_at[c.name] + c.reads.index(v)) for i, (c, v) in enumerate(self._state_refs)
        ]
        self._action_slots = [
            (in_at[c.name] + c.writes.index(v), low, high)
            for (c, v), low, high in zip(
                self._action_refs,
                self.spec.action_low.tolist(),
                self.spec.action_high.tolist(),
                strict=True,
            )
        ]
        self._disturbance_index = [
            in_at[c.name] + len(c.writes) + c.disturbances.index(v)
            for c, v in self._disturbance_refs
        ]
        reads = {c.name: c.reads for c in components}
        self._links = [
            [
                (
                    in_at[c.name] + c.writes.index(target),
                    out_at[start] + reads[start].index(output),
                    connection.factor,
                    connection.offset,
                )
                for target, connection in c.links
                for start, output in [connection.start]
            ]
            for c in components
        ]

    def _open(self, components: list[_Component], structure: SystemStructure, h: float) -> None:
        """One :class:`FMUPlant` per component, stepped at ``h``, on its slices of the two
        arrays; the SSD's parameter values applied. A name the FMU lacks is reported at the
        plant-file field that gave it."""
        self._calls = []
        try:
            for c, links in zip(components, self._links, strict=True):
                o, i = self._out_at[c.name], self._in_at[c.name]
                n_in = len(c.writes) + len(c.disturbances)
                (state_low, state_high), (action_low, action_high) = self._bounds_of(c)
                spec = PlantSpec(
                    name=c.name,
                    kind="fmu",
                    control_period=h,
                    state_names=tuple(c.reads),
                    state_low=state_low,
                    state_high=state_high,
                    action_names=tuple(c.writes),
                    action_low=action_low,
                    action_high=action_high,
                    knowledge=GENERIC,  # a component is stepped, never learnt on
                    disturbance_names=tuple(c.disturbances),
                    parameter_names=tuple(c.parameters),
                    parameter_ranges={
                        variable: self.spec.parameter_ranges[name]
                        for name, (owner, variable) in self._parameter_refs.items()
                        if owner is c and name in self.spec.parameter_ranges
                    },
                    fmu_path=structure.components[c.name].fmu_path,
                    options={k: v for k, v in self.spec.options.items() if k == "internal_step"},
                    plant_file=self.spec.plant_file,
                )
                try:
                    c.plant = FMUPlant(
                        spec, state=self._out[o : o + len(c.reads)], inputs=self._in[i : i + n_in]
                    )
                except UserInputError as exc:
                    raise self._component_error(c, exc) from None
                c.plant.set_parameters(structure.components[c.name].parameter_values)
                self._calls.append((links, c.plant.advance))
        except BaseException:
            for c in components:
                if c.plant is not None:
                    c.plant.close()
            raise

    def _bounds_of(self, c: _Component) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
        """The state bounds of ``c``'s outputs read and the action bounds of its inputs
        written: the plant file's where one is the composite's state or action, else
        infinite (no range), so that each component's FMU checks them against its
        declared ``min`` and ``max`` as a single FMU does."""
        spec = self.spec

        def bounds(refs: list, low: np.ndarray, high: np.ndarray, names: list[str]) -> tuple:
            given = {
                v: (lo, hi)
                for (owner, v), lo, hi in zip(refs, low, high, strict=True)
                if owner is c
            }
            pairs = [given.get(v, (-np.inf, np.inf)) for v in names]
            pairs = np.array(pairs, dtype=float).reshape(len(names), 2)
            return pairs[:, 0].copy(), pairs[:, 1].copy()

        return (
            bounds(self._state_refs, spec.state_low, spec.state_high, c.reads),
            bounds(self._action_refs, spec.action_low, spec.action_high, c.writes),
        )

    def _component_error(self, c: _Component, exc: UserInputError) -> UserInputError:
        """A component's refusal at the plant file's field of its variable: one naming its
        field's variable (``plant.action.voltage``, a declared range) at the qualified
        connector (``plant.action.motor.voltage``), else at the field that named the
        variable the error starts with."""
        group, _, variable = (exc.field or "").removeprefix("plant.").partition(".")
        if variable:
            field, found = f"plant.{group}.{c.name}.{variable}", exc.found
        else:
            variable = str(exc.found).split(" ", 1)[0]
            field, found = c.fields.get(variable, exc.field), f"{c.name}.{exc.found}"
        return UserInputError(
            self._source, field=field, found=found, expected=f"{exc.expected} (component {c.name})"
        )

    def parameters(self) -> dict[str, float]:
        return {
            name: c.plant.parameters()[variable]
            for name, (c, variable) in self._parameter_refs.items()
        }

    def set_parameters(self, values: Mapping[str, float]) -> None:
        """Set tunable parameters (``component.variable``); each component checks its
        values as the single-FMU adapter does, the errors naming the qualified name."""
        unknown = [name for name in values if name not in self._parameter_refs]
        if unknown:
            raise UserInputError(
                self._source,
                field="parameters",
                found=unknown[0],
                expected="one of " + ", ".join(self.spec.parameter_names),
            )
        for name, value in values.items():
            c, variable = self._parameter_refs[name]
            try:
                c.plant.set_parameters({variable: value})
            except UserInputError as exc:
                raise UserInputError(
                    self._source, field=f"parameters.{name}", found=exc.found, expected=exc.expected
                ) from None

    def reset(self, state: np.ndarray | None = None) -> np.ndarray:
        """Reset every component, by snapshot or re-initialised (module docstring): at
        ``state`` (shape ``(n,)``, through the initial-state parameters), or at the
        components' own start (the initial-state parameters at their FMU or SSD values);
        the inputs start at 0."""
        if state is not None and not self.spec.initial_state_names:
            raise UserInputError(
                self._source,
                field="plant.initial_state",
                found="none",
                expected="initial-state parameters to start from a given state",
            )
        if state is not None or self._initial_overridden:
            values = self._initial_defaults if state is None else state.tolist()
            for plant, variables, at in self._initial_groups:
                plant.set_parameters({v: values[i] for v, i in zip(variables, at, strict=True)})
        self._initial_overridden = state is not None
        for plant in self._plants:  # a part's failed reset leaves none of the last episode's
            plant.warnings = 0
        for plant in self._plants:
            plant.reset()
        for i, j in self._state_at:
            self._state[i] = self._out_c[j]
        if state is not None:
            # the single-FMU adapter's check, on this plant's spec, state and request
            FMUPlant._check_initial_state(self, state)
        return self._state

    def step(self, action: np.ndarray, disturbance: np.ndarray | None = None) -> np.ndarray:
        """Advance one control period (``m`` communication steps); the action is clipped to
        the actuator range and held over the period, as are the disturbances."""
        inputs, outputs = self._in_c, self._out_c
        for (at, low, high), value in zip(self._action_slots, action.tolist(), strict=True):
            inputs[at] = low if value < low else high if value > high else value
        if disturbance is not None:
            for at, value in zip(self._disturbance_index, disturbance.tolist(), strict=True):
                inputs[at] = value
        for _ in range(self._substeps):
            if self._jacobi:
                for links, _ in self._calls:
                    for dst, src, factor, offset in links:
                        inputs[dst] = outputs[src] * factor + offset
                for _, advance in self._calls:
                    reason = advance()
                    if reason is not None:
                        raise PlantFailure(reason)
            else:
                for links, advance in self._sweep:
                    for dst, src, factor, offset in links:
                        inputs[dst] = outputs[src] * factor + offset
                    reason = advance()
                    if reason is not None:
                        raise PlantFailure(reason)
            if not math.isfinite(sum(outputs)):
                self._fail_non_finite()
        state = self._state
        for i, j in self._state_at:
            state[i] = outputs[j]
        return state

    @property
    def warnings(self) -> int:
        """The components' FMI calls that returned Warning since the last :meth:`reset`
        (:attr:`FMUPlant.warnings <benchmark.plants.fmu.FMUPlant.warnings>`), summed."""
        return sum(plant.warnings for plant in self._plants)

    def _fail_non_finite(self) -> None:
        """Raise the failure of the first component, in stepping order, with a non-finite
        output: in a Gauss–Seidel sweep the later ones may only have received it; under
        Jacobi none has yet."""
        order = self._components if self._jacobi else self._sweep_components
        for c in order:
            own = self._out[self._out_at[c.name] : self._out_at[c.name] + len(c.reads)]
            if not np.isfinite(own).all():
                values = dict(zip(c.reads, own.tolist(), strict=True))
                raise PlantFailure(c.plant.failed(f"non-finite output {values}"))

    def close(self) -> None:
        """Close every component (all of them, also when one fails to close)."""
        with ExitStack() as stack:
            for plant in self._plants:
                stack.callback(plant.close)
