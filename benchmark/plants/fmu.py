"""The FMU plant adapter: any FMI 2.0 or 3.0 co-simulation FMU behind :class:`Plant`.

The FMU is checked, its names resolved to value references and its archive extracted
once (:class:`~benchmark.plants.fmu_model.FMUModel`), and instantiated once per plant;
the instances of a batch (:mod:`benchmark.plants.batched`) share one model.
:meth:`FMUPlant.step` costs three calls into the FMU's shared library (set inputs, do
step, get outputs: :meth:`FMUPlant.advance`), pre-bound to preallocated ctypes buffers,
plus a finiteness check; the buffers may be rows of a batch's arrays, so that a batch
writes and reads all its instances at once. ``doStep`` is told that the state may be
restored to an earlier point (``noSetFMUStatePriorToCurrentPoint = false``), since
episodes may restart from a snapshot.

Episodes start by an FMI reset and re-initialisation with the requested initial state
(the ``initial_state`` variables of the plant spec, set before initialisation: parameters,
or, as the FMI standard also allows, outputs or locals with ``initial="exact"``, e.g. the
state variables themselves) and the current parameter values. An FMU without
initial-state variables that can save its state is instead restored from a snapshot
taken right after its first initialisation.

After a reset to a requested state, the state read back must equal it (within
:data:`INITIAL_STATE_RTOL`): an FMU that ignores its initial-state variables would
otherwise start every episode at its own default, silently. A mismatch is a plant-file
error naming the variables.

The FMU's log messages go to the ``benchmark.plants.fmu`` logger, each distinct line
once while a plant is open (:mod:`benchmark.plants.fmu_log`).

Every FMI status is checked. A failed step (status Discard, Error or Fatal, or a NaN or
Inf output) raises :class:`~benchmark.errors.PlantFailure`; the next :meth:`reset`
recovers the instance (re-instantiating it if the reset itself fails). So does a
``doStep`` after which the FMU asks to end the simulation (FMI 3.0's
``terminateSimulation``; FMI 2.0's ``fmi2Terminated`` status after a Discard), with a
reason that says so and when, and an FMI 3.0 ``doStep`` that returns early
(``earlyReturn``, which the harness never allows: the step was not completed). A call
that returns Warning has done its work (the FMI standard's meaning): its result is used,
the plant counts it (:attr:`FMUPlant.warnings`, since the last reset) and logs which
call warned, each distinct line once (the FMU's own message comes through its log).
"""

from __future__ import annotations

import ctypes
import logging
import math
import warnings
from collections.abc import Mapping

import numpy as np
from fmpy.fmi1 import FMICallException

from benchmark.errors import PlantFailure, UserInputError
from benchmark.plants.fmu_log import REPEATS, fmi2_callbacks, fmi3_log
from benchmark.plants.fmu_model import FMUModel
from benchmark.plants.interface import PlantSpec

_WARNING = 1  # FMI status Warning: the call did its work, with something to report
_FAILED = 2  # FMI status codes >= Discard mean the call did not do its work
_ERROR = 3  # from Error on, the standard leaves a call's out-arguments undefined
_FMI2_TERMINATED = 3  # the fmi2StatusKind of fmi2GetBooleanStatus's "slave wants to end"

INITIAL_STATE_RTOL = 1e-6
"""Relative tolerance (with an absolute floor of the same size) of the state read back
after a reset against the requested one."""


def _over(kind: type, array: np.ndarray | None):
    """A ctypes object of type ``kind``: new (zeros), or over the memory of ``array`` (a
    writable, C-contiguous array of ``kind``'s size, e.g. one row or entry of a batch's
    array, which the caller keeps alive). Made by address, not from the buffer: a ctypes
    object from a buffer costs about 500 bytes more, 6 MB over 6,400 instances' four."""
    if array is None:
        return kind()
    fits = array.nbytes == ctypes.sizeof(kind) and array.flags.c_contiguous
    if not (fits and array.flags.writeable):
        raise ValueError(
            f"a writable C-contiguous array of {ctypes.sizeof(kind)} bytes, not {array!r}"
        )
    return kind.from_address(array.ctypes.data)


def _float_buffer(size: int, array: np.ndarray | None) -> ctypes.Array:
    """A ctypes ``double[size]``: new, or over the memory of ``array`` (a float64 array of
    shape ``(size,)``, :func:`_over`)."""
    if array is not None and (array.dtype != np.float64 or array.shape != (size,)):
        raise ValueError(f"a C-contiguous float64 array of shape ({size},), not {array.shape}")
    return _over(ctypes.c_double * size, array)


def _cell(kind: type, array: np.ndarray | None):
    """A ctypes ``kind`` (``c_int64`` or ``c_void_p``) set to 0: new, or over the memory of
    ``array`` (one entry of that size, :func:`_over`)."""
    if array is not None and array.shape != (1,):
        raise ValueError(f"a one-entry array, not {array!r}")
    cell = _over(kind, array)
    cell.value = 0
    return cell


class FMUPlant:
    """A co-simulation FMU stepped at ``spec.control_period``.

    Args:
        spec: the plant spec.
        model: the shared, extracted FMU (:class:`FMUModel`); None: this plant extracts
            its own and removes it at :meth:`close`.
        state, inputs: arrays ``(n,)`` and ``(m + d,)`` that hold the state read from the
            FMU and the inputs written to it (actions, then disturbances), e.g. rows of a
            batch's arrays; None: buffers of its own.
        clock, handle: one-entry arrays (``int64`` and ``uintp``) that hold the steps
            taken since the reset and the address of the FMU instance (0 while there is
            none), e.g. entries of a batch's arrays, which its compiled loop
            (:mod:`benchmark.plants.fmu_loop`) steps the instance through; None: cells of
            its own.

    Attributes:
        warnings: the FMI calls that returned Warning since the last :meth:`reset` began
            (its own calls included), counted by :meth:`warned`.
    """

    def __init__(
        self,
        spec: PlantSpec,
        model: FMUModel | None = None,
        state: np.ndarray | None = None,
        inputs: np.ndarray | None = None,
        clock: np.ndarray | None = None,
        handle: np.ndarray | None = None,
    ) -> None:
        self.spec = spec
        self._owns_model = model is None
        model = FMUModel(spec) if model is None else model
        self._model = model
        self._source = model.source
        self._fmi3 = model.fmi3
        self._param_ref = model.parameter_refs
        self._defaults = model.defaults
        self._overrides: dict[str, float] = {}

        n, n_in = len(model.state_refs), len(model.input_refs)
        self._n_action = len(spec.action_names)
        self._out_vr = (ctypes.c_uint32 * n)(*model.state_refs)
        self._in_vr = (ctypes.c_uint32 * n_in)(*model.input_refs)
        self._init_vr = (ctypes.c_uint32 * len(model.initial_refs))(*model.initial_refs)
        self._out_buf = _float_buffer(n, state)
        self._in_buf = _float_buffer(n_in, inputs)
        self._init_buf = (ctypes.c_double * len(model.initial_refs))()
        self._state = np.ctypeslib.as_array(self._out_buf)
        self._inputs = np.ctypeslib.as_array(self._in_buf)
        self._action_low, self._action_high = spec.action_low.tolist(), spec.action_high.tolist()
        self._init = np.ctypeslib.as_array(self._init_buf)
        self._h = float(spec.control_period)
        self._clock = _cell(ctypes.c_int64, clock)
        self._handle = _cell(ctypes.c_void_p, handle)
        self._memory = (state, inputs, clock, handle)  # what the four buffers above are over
        self._unzip_dir = model.unzip_dir
        self._fmu = None
        self._can_snapshot = model.can_snapshot
        self._snapshot = None
        self._instantiated = False
        self._failed = False
        self.warnings = 0
        # doStep's terminateSimulation and earlyReturn (FMI 3.0; never set for FMI 2.0),
        # and both read at once: nonzero where either is set
        self._stops = (ctypes.c_bool * 2)()
        self._stop = ctypes.c_uint16.from_buffer(self._stops)

    def _load(self) -> None:
        """Load the FMU's library and bind the functions of the step and reset paths."""
        self._fmu = self._model.slave()
        dll = self._fmu.dll
        # dll[name] makes function objects of our own: FMPy keeps (and types) its own
        names = ("SetReal", "GetReal", "DoStep", "Reset", "EnterInitializationMode")
        names += ("ExitInitializationMode", "SetupExperiment")
        prefix = "fmi3" if self._fmi3 else "fmi2"
        if self._fmi3:
            names = ("SetFloat64", "GetFloat64", *names[2:6])
        calls = [dll[prefix + name] for name in names]
        self._set, self._get, self._do, self._reset, self._enter_init, self._exit_init = calls[:6]
        self._setup = calls[6] if len(calls) > 6 else None
        if self._fmi3:
            self._event, self._last_t = ctypes.c_bool(), ctypes.c_double()
        # All three take only ctypes objects, bound once per instance in _bind_calls, so
        # a call converts no arguments; the communication point is a c_double updated
        # in place.
        for f in calls:
            f.argtypes = None
            f.restype = ctypes.c_int

    def _bind_calls(self) -> None:
        """Argument tuples of the hot-path calls for the current instance."""
        c = ctypes.c_void_p(self._fmu.component)

        def args(refs, buf) -> tuple:
            n = ctypes.c_size_t(len(buf))
            return (c, refs, n, buf, n) if self._fmi3 else (c, refs, n, buf)

        self._set_inputs = args(self._in_vr, self._in_buf)
        self._get_state = args(self._out_vr, self._out_buf)
        self._set_initial = args(self._init_vr, self._init_buf)
        self._t = ctypes.c_double(0.0)
        h = ctypes.c_double(self._h)
        zero, no = ctypes.c_double(0.0), (ctypes.c_bool if self._fmi3 else ctypes.c_int)(0)
        self._instance = (c,)
        self._handle.value = self._fmu.component
        if self._fmi3:
            event, last_t = ctypes.byref(self._event), ctypes.byref(self._last_t)
            stops = ctypes.byref(self._stops, 0), ctypes.byref(self._stops, 1)
            self._do_step = (c, self._t, h, no, event, *stops, last_t)
            self._enter_init_args = (c, no, zero, zero, no, zero)
        else:
            self._do_step = (c, self._t, h, no)
            self._setup_args = (c, no, zero, zero, no, zero)
        self._param_call = None

    def _parameter_call(self) -> tuple:
        """Arguments of the call that sets the overridden parameters (built on change)."""
        if self._param_call is None:
            refs = [self._param_ref[n] for n in self._overrides]
            vr = (ctypes.c_uint32 * len(refs))(*refs)
            values = (ctypes.c_double * len(refs))(*self._overrides.values())
            n = ctypes.c_size_t(len(refs))
            c = self._instance[0]
            self._param_call = (c, vr, n, values, n) if self._fmi3 else (c, vr, n, values)
        return self._param_call

    def parameters(self) -> dict[str, float]:
        return {
            name: self._overrides.get(name, default) for name, default in self._defaults.items()
        }

    def set_parameters(self, values: Mapping[str, float]) -> None:
        for name, value in values.items():
            if name not in self._param_ref:
                raise UserInputError(
                    self._source,
                    field="parameters",
                    found=name,
                    expected="one of " + ", ".join(self.spec.parameter_names),
                )
            if not math.isfinite(float(value)):
                raise UserInputError(
                    self._source,
                    field=f"parameters.{name}",
                    found=value,
                    expected="a finite number",
                )
            self._overrides[name] = float(value)
        self._param_call = None
        self._drop_snapshot()

    def _drop_snapshot(self) -> None:
        if self._snapshot is not None and self._instantiated:
            self._fmu.freeFMUState(self._snapshot)
        self._snapshot = None

    def _initialise(self, state: np.ndarray | None) -> None:
        if self._fmu is None:
            self._load()
        fmu = self._fmu
        if not self._instantiated:
            if self._fmi3:
                fmu.instantiate(logMessage=fmi3_log)
            else:
                self._callbacks = fmi2_callbacks()
                fmu.instantiate(callbacks=self._callbacks)
            self._instantiated = True
            self._bind_calls()
        else:
            self._check(self._reset(*self._instance), "reset")
        if not self._fmi3:
            self._check(self._setup(*self._setup_args), "setupExperiment")
        if self._overrides:
            self._check(self._set(*self._parameter_call()), "setting the parameters")
        if state is not None:
            self._init[:] = state
            self._check(self._set(*self._set_initial), "setting the initial state")
        enter = self._enter_init_args if self._fmi3 else self._instance
        self._check(self._enter_init(*enter), "enterInitializationMode")
        self._check(self._exit_init(*self._instance), "exitInitializationMode")

    def _check(self, status: int, what: str) -> None:
        if status >= _FAILED:
            raise PlantFailure(f"FMU {self.spec.name}: {what} returned FMI status {status}")
        if status == _WARNING:
            self.warned(what)

    def _fail(self, what: str) -> None:
        """A failed call: mark the instance for re-initialisation and raise."""
        raise PlantFailure(self.failed(what))

    def reset(self, state: np.ndarray | None = None) -> np.ndarray:
        if state is not None and not self.spec.initial_state_names:
            raise UserInputError(
                self._source,
                field="plant.initial_state",
                found="none",
                expected="initial-state variables to start from a given state",
            )
        self.warnings = 0
        try:
            if state is None and self._snapshot is not None and not self._failed:
                self._fmu.setFMUState(self._snapshot)
            else:
                self._initialise(state)
                if state is None and self._can_snapshot and self._snapshot is None:
                    self._snapshot = self._fmu.getFMUState()
        except Exception:
            self._reinstantiate()
            try:
                self._initialise(state)
            except Exception as exc:
                self._failed = True
                raise PlantFailure(f"FMU {self.spec.name}: cannot initialise: {exc}") from exc
        self._failed = False
        self._k = 0
        self._inputs[:] = 0.0
        self._read_state()
        if state is not None:
            self._check_initial_state(state)
        return self._state

    def _check_initial_state(self, state: np.ndarray) -> None:
        """The state read back after a reset equals the one asked for (module docstring)."""
        requested, read = np.asarray(state, dtype=np.float64).tolist(), self._state.tolist()
        rtol = INITIAL_STATE_RTOL
        pairs = zip(read, requested, strict=True)
        if all(abs(got - want) <= rtol * (1.0 + abs(want)) for got, want in pairs):
            return  # (in floats: for a few states a tenth of the cost of array operations)
        wrong = [
            f"{name} = {got:.6g} after asking {want:.6g} through {param}"
            for name, param, got, want in zip(
                self.spec.state_names,
                self.spec.initial_state_names,
                read,
                requested,
                strict=True,
            )
            if not abs(got - want) <= rtol * (1.0 + abs(want))
        ]
        raise UserInputError(
            self._source,
            field="plant.initial_state",
            found="; ".join(wrong),
            expected="initial-state variables that the FMU applies at initialisation",
        )

    @property
    def _k(self) -> int:
        """Steps taken since the reset (the clock cell's value)."""
        return self._clock.value

    @_k.setter
    def _k(self, steps: int) -> None:
        self._clock.value = steps

    def _reinstantiate(self) -> None:
        """Free a broken instance (FMPy unloads the library with it); the next
        initialisation loads a fresh one."""
        self._snapshot = None
        if self._instantiated:
            self._instantiated = False
            self._handle.value = None
            try:
                self._fmu.freeInstance()
            except Exception as exc:  # the instance is discarded either way; say so
                warnings.warn(
                    f"FMU {self.spec.name}: freeing a failed instance: {exc}", stacklevel=2
                )
        self._fmu = None

    def _read_state(self) -> None:
        self._check(self._get(*self._get_state), "reading the state")
        if not math.isfinite(sum(self._state.tolist())):  # the same sum, a list's: faster
            self._fail(f"non-finite state {self._state.tolist()}")

    def advance(self) -> str | None:
        """One control period from the inputs already in the input buffer (the action,
        clipped, then the disturbances), without raising: the new state is in the state
        buffer, not yet checked for finiteness. Returns None, or why the step failed
        (:meth:`failed`). :meth:`step` is this with the inputs written first; a batch's
        compiled loop (:mod:`benchmark.plants.fmu_loop`) makes the same calls. A call that
        returns Warning is counted (:meth:`warned`); a ``doStep`` that fails, asks to
        terminate or returns early is :meth:`do_step_failed`."""
        status = self._set(*self._set_inputs)
        if status:
            if status >= _FAILED:
                return self.failed(f"setting the inputs returned FMI status {status}")
            self.warned("setting the inputs")
        clock = self._clock
        self._t.value = clock.value * self._h
        status = self._do(*self._do_step)
        if status or self._stop.value:
            if status >= _FAILED or self._stop.value:
                return self.do_step_failed(status, *self._stops)
            self.warned("doStep")
        clock.value += 1
        status = self._get(*self._get_state)
        if status:
            if status >= _FAILED:
                return self.failed(f"reading the state returned FMI status {status}")
            self.warned("reading the state")
        return None

    def do_step_failed(self, status: int, terminate: bool = False, early: bool = False) -> str:
        """Mark the instance failed (:meth:`failed`) and return why its ``doStep`` from the
        clock's time failed: its status was Discard or worse, or (FMI 3.0) it set
        ``terminateSimulation`` or ``earlyReturn``, which count only below status Error
        (the standard leaves them undefined there). An FMI 2.0 Discard is a request to
        terminate where the FMU's ``fmi2Terminated`` status says so."""
        self._stop.value = 0  # for an FMU that does not set them at every step
        t = f"t={self._clock.value * self._h:.6g} s"
        asks_to_end = terminate or (
            status == _FAILED and not self._fmi3 and self._fmi2_terminated()
        )
        if status < _ERROR and asks_to_end:
            what = f"asked to terminate the simulation in doStep at {t} (FMI status {status})"
        elif status >= _FAILED:
            what = f"doStep at {t} returned FMI status {status}"
        else:
            what = f"doStep at {t} returned early (earlyReturn, which the harness does not allow)"
            what += ": the step was not completed"
        return self.failed(what)

    def _fmi2_terminated(self) -> bool:
        """Whether an FMI 2.0 instance whose ``doStep`` returned Discard asks to end the
        simulation (``fmi2GetBooleanStatus(fmi2Terminated)``); False where it cannot say
        (the step's failure is reported either way)."""
        try:
            return self._fmu.getBooleanStatus(_FMI2_TERMINATED)
        except FMICallException:
            return False

    def warned(self, what: str) -> None:
        """Count a call that returned Warning (:attr:`warnings`; its result is used) and log
        which call it was, each distinct line once (:data:`~benchmark.plants.fmu_log.REPEATS`
        counts the repeats and logs the count at :meth:`close`)."""
        self.warnings += 1
        line = f"FMU {self.spec.name}: {what} returned FMI status 1 (Warning); its result is used"
        REPEATS.log(logging.WARNING, line)

    def failed(self, what: str) -> str:
        """Mark the instance failed (the next :meth:`reset` re-initialises it) and return
        the failure's reason, ``"FMU <name>: <what>"``."""
        self._failed = True
        return f"FMU {self.spec.name}: {what}"

    def step(self, action: np.ndarray, disturbance: np.ndarray | None = None) -> np.ndarray:
        """Advance one control period; the action is clipped to the actuator range."""
        buf, low, high = self._in_buf, self._action_low, self._action_high
        for i, value in enumerate(action.tolist()):
            buf[i] = low[i] if value < low[i] else high[i] if value > high[i] else value
        if disturbance is not None:
            self._inputs[self._n_action :] = disturbance
        reason = self.advance()
        if reason is None and not math.isfinite(sum(self._out_buf)):
            reason = self.failed(f"non-finite state {self._state.tolist()}")
        if reason is not None:
            raise PlantFailure(reason)
        return self._state

    def close(self) -> None:
        """Terminate (unless the instance failed), free it and remove the extracted FMU
        (if it is this plant's own); log the counts of repeated FMU log lines."""
        try:
            if self._instantiated:
                self._drop_snapshot()
                self._instantiated = False
                self._handle.value = None
                try:
                    if not self._failed:
                        self._fmu.terminate()
                finally:
                    self._fmu.freeInstance()
        finally:
            REPEATS.flush()
            if self._owns_model:
                self._model.close()
