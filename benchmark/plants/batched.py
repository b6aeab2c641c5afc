"""Batched plants: ``N`` instances of one plant in one process, stepped in lockstep.

A :class:`PlantBatch` holds ``N`` :class:`~benchmark.plants.interface.Plant` objects of
one plant spec. Each instance is a full plant: it is reset, and its parameters are set,
one at a time (through :attr:`PlantBatch.plants`, e.g. by one
:class:`~benchmark.env.plant_env.PlantEnv` per instance). :meth:`PlantBatch.step`
advances the instances named by ``rows`` at once, with actions ``(k, m)`` and
disturbances ``(k, d)``, into :attr:`PlantBatch.states` ``(N, n)``; the other instances
(episodes that have ended, or slots that wait for a start) do not step.

A plant failure is one instance's: :meth:`PlantBatch.step` returns the failed rows with
their reasons (the texts of :class:`~benchmark.errors.PlantFailure`) and steps every
other instance as usual; a failed instance's row of :attr:`PlantBatch.states` is not
meaningful until its next reset, which recovers it as a single plant's reset does.

Two kinds (:func:`open_plant_batch` picks one):

* :class:`FMUPlantBatch`: ``N`` instances of an FMU on one extracted, resolved
  :class:`~benchmark.plants.fmu_model.FMUModel`, each reading and writing its row of the
  batch's state and input arrays (and its step counter and instance address, entries of
  two more). A step writes the clipped actions, makes the three FMI calls and checks the
  state's finiteness for every instance in one call of a compiled loop
  (:mod:`benchmark.plants.fmu_loop`): no per-instance Python.
* :class:`PlantBatch` itself, over any other plants (a plant type added later): a
  loop over the instances' own ``step``. A bundled plant may bring a batch of its own
  (its bundle's ``batch``; the A1's steps its robots' controller ticks at once,
  :mod:`benchmark.plants.a1.plant_batch`). It gives every plant the
  batched interface; what it saves is the agent's and the loop's per-step work, not the
  simulator's.
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from benchmark.errors import PlantFailure
from benchmark.plants.fmu_loop import (
    EARLY_RETURN,
    NO_INSTANCE,
    NONFINITE,
    STAGES,
    TERMINATE,
    WARNED,
    FMUBatchArrays,
    compiled_loop,
)
from benchmark.plants.interface import Plant, PlantSpec

if TYPE_CHECKING:
    from benchmark.plants.bundle import PlantBundle

FMU_BATCH_SIZE = 512
"""The most FMU instances a batch opens: an instance costs about 100 kB in this process
(FMPy's bindings of the FMI functions, the instance itself), so an evaluation of more
episodes reuses the instances (a pool over starts; ``make perf`` reports the memory)."""
Rows = np.ndarray | None
"""The instances a step advances: ``(k,)`` distinct indices, or None: all, in order."""
LOOPED_BATCH_SIZE = 8
"""The most instances of a plant without a batched simulator (:class:`PlantBatch` over
its own plants): batching then saves only the agent's and the loop's work, which eight
instances already share."""


class PlantBatch:
    """``N`` plants of one spec, stepped together (module docstring).

    Attributes:
        spec: the plants' spec.
        plants: the ``N`` instances; reset and set parameters through them.
        states: the state of each instance after its last step, ``(N, n)``.
        actions: ``(N, m)``, a buffer of the batch's own for a caller's actions: a step of
            every instance may pass it, filled, as its ``actions``.
    """

    def __init__(self, plants: Sequence[Plant]) -> None:
        if not plants:
            raise ValueError("a batch of no plants")
        self.plants = list(plants)
        self.spec: PlantSpec = self.plants[0].spec
        self.states = np.zeros((len(self.plants), self.spec.n_state))
        self.actions = np.zeros((len(self.plants), self.spec.n_action))

    @property
    def size(self) -> int:
        """``N``, the number of instances."""
        return len(self.plants)

    def step(
        self, rows: Rows, actions: np.ndarray, disturbances: np.ndarray | None = None
    ) -> dict[int, str]:
        """Advance the instances ``rows`` (``(k,)`` distinct indices) one control period.

        Args:
            rows: which instances step; None: all, in order.
            actions: ``(k, m)``, row ``j`` for instance ``rows[j]`` (each clipped by the
                plant to its actuator range).
            disturbances: ``(k, d)`` additive disturbance accelerations, or None (the
                inputs keep their values, zero after a reset).

        Returns:
            The instances whose step failed, with the reason (as :class:`PlantFailure`'s);
            :attr:`states` holds the new state of every other one.
        """
        failures: dict[int, str] = {}
        for j, i in enumerate(range(self.size) if rows is None else rows.tolist()):
            disturbance = None if disturbances is None else disturbances[j]
            try:
                self.states[i] = self.plants[i].step(actions[j], disturbance)
            except PlantFailure as failure:
                failures[i] = failure.reason
        return failures

    def close(self) -> None:
        """Close every instance (all of them, also when one fails to close)."""
        errors = []
        for plant in self.plants:
            try:
                plant.close()
            except Exception as exc:  # the others are still closed; the first is raised
                errors.append(exc)
        if errors:
            raise errors[0]


class FMUPlantBatch(PlantBatch):
    """``N`` instances of an FMU on one :class:`~benchmark.plants.fmu_model.FMUModel`, their
    states and inputs rows of two arrays (module docstring)."""

    def __init__(self, spec: PlantSpec, size: int) -> None:
        from benchmark.plants.fmu import FMUPlant
        from benchmark.plants.fmu_model import FMUModel

        self._loop = compiled_loop()  # first: no model extracted where it cannot be built
        self._model = FMUModel(spec)
        self.inputs = np.zeros((size, spec.n_action + len(spec.disturbance_names)))
        states = np.zeros((size, spec.n_state))
        self._clock = np.zeros(size, dtype=np.int64)
        self._handles = np.zeros(size, dtype=np.uintp)
        plants: list[FMUPlant] = []
        try:
            for i in range(size):
                cells = self._clock[i : i + 1], self._handles[i : i + 1]
                plants.append(FMUPlant(spec, self._model, states[i], self.inputs[i], *cells))
        except BaseException:
            self._model.close()
            raise
        super().__init__(plants)
        self.states = states
        self._fmu_plants = plants
        self._codes = np.zeros(size, dtype=np.int32)
        self._action_bounds = np.array([spec.action_low, spec.action_high], dtype=np.float64)
        self._loop_arrays: FMUBatchArrays | None = None
        self._loop_reference: object = None
        self._actions_at = self.actions.ctypes.data

    def _arrays(self) -> object:
        """A reference to the loop's arrays (:class:`~benchmark.plants.fmu_loop.FMUBatchArrays`,
        passed by ``ctypes.byref``), fixed for the batch's life: made at the first step (the
        model's functions are then loaded)."""
        if self._loop_arrays is None:
            model = self._model
            in_vr = np.asarray(model.input_refs, dtype=np.uint32)
            out_vr = np.asarray(model.state_refs, dtype=np.uint32)
            self._refs = in_vr, out_vr  # kept alive with the batch
            low, high = self._action_bounds
            arrays = FMUBatchArrays(
                self._handles.ctypes.data,
                self._clock.ctypes.data,
                float(self.spec.control_period),
                *model.step_functions(),
                in_vr.ctypes.data,
                len(in_vr),
                self.spec.n_action,
                self.inputs.ctypes.data,
                low.ctypes.data,
                high.ctypes.data,
                out_vr.ctypes.data,
                len(out_vr),
                self.states.ctypes.data,
                self._codes.ctypes.data,
                int(model.fmi3),
            )
            self._loop_arrays, self._loop_reference = arrays, ctypes.byref(arrays)
        return self._loop_reference

    def step(
        self, rows: Rows, actions: np.ndarray, disturbances: np.ndarray | None = None
    ) -> dict[int, str]:
        """:meth:`PlantBatch.step`, in one call of the compiled loop
        (:mod:`benchmark.plants.fmu_loop`); :attr:`actions` itself is passed without a
        conversion."""
        if rows is None:
            k, at = self.size, None
        else:
            rows = np.ascontiguousarray(rows, dtype=np.int64)
            k, at = len(rows), rows.ctypes.data
            if k and not (rows.min() >= 0 and rows.max() < self.size):
                raise IndexError(f"rows {rows.tolist()} of a batch of {self.size}")
        if actions is not self.actions or rows is not None:  # else (N, m) by construction
            actions = np.ascontiguousarray(actions, dtype=np.float64)
            _check_shape("actions", actions, (k, self.spec.n_action))
        if disturbances is not None:
            disturbances = np.ascontiguousarray(disturbances, dtype=np.float64)
            _check_shape("disturbances", disturbances, (k, len(self.spec.disturbance_names)))
        pushed = None if disturbances is None else disturbances.ctypes.data
        acting = self._actions_at if actions is self.actions else actions.ctypes.data
        if not self._loop(self._arrays(), k, at, acting, pushed):
            return {}
        failures: dict[int, str] = {}
        codes = self._codes[:k]
        for j in np.flatnonzero(codes).tolist():
            i = j if rows is None else int(rows[j])
            plant, code = self._fmu_plants[i], int(codes[j])
            for call, name in STAGES.items():
                if code >> (WARNED + call - 1) & 1:
                    plant.warned(name)
            stage, status = code >> 8 & 0xFF, code & 0xFF
            if stage == 0:
                continue
            if stage in (2, TERMINATE, EARLY_RETURN):
                stops = stage == TERMINATE, stage == EARLY_RETURN
                failures[i] = plant.do_step_failed(status, *stops)
                continue
            if stage == NO_INSTANCE:
                what = "stepped without an FMU instance"
            elif stage == NONFINITE:
                what = f"non-finite state {self.states[i].tolist()}"
            else:
                what = f"{STAGES[stage]} returned FMI status {status}"
            failures[i] = plant.failed(what)
        return failures

    def close(self) -> None:
        """Free every instance, then remove the extracted FMU."""
        try:
            super().close()
        finally:
            self._model.close()


def _check_shape(name: str, array: np.ndarray, shape: tuple[int, int]) -> None:
    """``array`` has ``shape`` (the compiled loop reads exactly that much of it)."""
    if array.shape != shape:
        raise ValueError(f"{name} of shape {shape}, not {array.shape}")


def batch_size_limit(spec: PlantSpec) -> int:
    """The most instances :func:`open_plant_batch` should open for ``spec``'s plant:
    :data:`FMU_BATCH_SIZE` for an FMU, its bundle's ``batch_size`` for a plant with a
    batch of its own (the A1's), :data:`LOOPED_BATCH_SIZE` otherwise."""
    if spec.kind == "fmu":
        return FMU_BATCH_SIZE
    bundle = _adapter_bundle(spec)
    return LOOPED_BATCH_SIZE if bundle is None or bundle.batch_size is None else bundle.batch_size


def has_own_batch(spec: PlantSpec) -> bool:
    """Whether ``spec``'s plant brings a batch of its own (its bundle's ``batch``: the
    A1's), which steps many instances faster together than one by one."""
    bundle = _adapter_bundle(spec) if spec.kind != "fmu" else None
    return bundle is not None and bundle.batch is not None


def _adapter_bundle(spec: PlantSpec) -> PlantBundle | None:
    """The bundle whose adapter opens ``spec``'s plant, if one does."""
    from benchmark.plants.bundle import bundles

    return bundles().get(spec.kind)


def open_plant_batch(spec: PlantSpec, size: int) -> PlantBatch:
    """``size`` instances of the plant behind ``spec``: an :class:`FMUPlantBatch` for an
    FMU, else a :class:`PlantBatch` over ``size`` plants opened by
    :func:`~benchmark.plants.plant_file.open_plant` (all closed if one fails to open)."""
    if size < 1:
        raise ValueError(f"a batch of at least one instance, not {size}")
    if spec.kind == "fmu":
        return FMUPlantBatch(spec, size)
    from benchmark.plants.plant_file import open_plant

    plants: list[Plant] = []
    try:
        for _ in range(size):
            plants.append(open_plant(spec))
    except BaseException:
        for plant in plants:
            plant.close()
        raise
    bundle = _adapter_bundle(spec)
    return PlantBatch(plants) if bundle is None or bundle.batch is None else bundle.batch(plants)
