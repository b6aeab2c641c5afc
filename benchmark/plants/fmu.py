"""The FMU plant adapter: any FMI 2.0 or 3.0 co-simulation FMU behind :class:`Plant`.

The FMU is checked, its names resolved to value references and its archive extracted
once (:class:`FMUModel`), and instantiated once per plant; the instances of a batch
(:mod:`benchmark.plants.batched`) share one model. The extracted folder,
``<temp dir>/phydrl-bench-fmu-<pid>-<random>``, is removed by :meth:`FMUPlant.close` (or
by the batch that owns the model), or by the next plant opened after its process was
killed (:func:`remove_stale_extractions`). :meth:`FMUPlant.step` costs three calls into
the FMU's shared library (set inputs, do step, get outputs: :meth:`FMUPlant.advance`),
pre-bound to preallocated ctypes buffers, plus a finiteness check; the buffers may be
rows of a batch's arrays, so that a batch writes and reads all its instances at once.
``doStep`` is told that the state may be restored to an earlier point
(``noSetFMUStatePriorToCurrentPoint = false``), since episodes may restart from a
snapshot.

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

An FMU that declares a fixed internal step (FMI 3.0's ``fixedInternalStepSize``) must
be stepped at a whole number of them (:func:`check_internal_step`): else it integrates
some periods short and others long (0.03 s and 0.04 s for 1/30 s on 0.01 s), and a
linear model measured over one period is another period's. The plant file's
``internal_step: adaptive`` says that the FMU ends each step at the communication point
all the same.

The FMU's log messages go to the ``benchmark.plants.fmu`` logger (FMPy prints them to
stdout by default, through a progress bar), each distinct line once while a plant is
open: its repeats are counted and the count is logged when the plant closes
(:class:`_LogRepeats`; an agent that returns NaN would otherwise print one line per
episode).

Every FMI status is checked. A failed step (status Discard, Error or Fatal, or a NaN or
Inf output) raises :class:`~benchmark.errors.PlantFailure`; the next :meth:`reset`
recovers the instance (re-instantiating it if the reset itself fails).
"""

from __future__ import annotations

import copy
import ctypes
import functools
import logging
import math
import os
import shutil
import stat
import tempfile
import warnings
import zipfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Slave
from fmpy.logging import addLoggerProxy
from fmpy.model_description import ModelDescription, ModelVariable

from benchmark.errors import PlantFailure, UserInputError
from benchmark.plants.interface import PlantSpec, plant_source

_FAILED = 2  # FMI status codes >= Discard mean the call did not do its work
_STATUS = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")
_LEVEL = (logging.DEBUG, logging.WARNING, logging.WARNING, logging.ERROR, logging.CRITICAL)

EXTRACT_PREFIX = "phydrl-bench-fmu-"
"""Name prefix of the temporary folders of extracted FMUs (:func:`remove_stale_extractions`)."""

INITIAL_STATE_RTOL = 1e-6
"""Relative tolerance (with an absolute floor of the same size) of the state read back
after a reset against the requested one."""

MAX_COUNTED_LINES = 256
"""Distinct FMU log lines counted at once (:class:`_LogRepeats`); past them, lines are
logged as they come."""

logger = logging.getLogger(__name__)


class _LogRepeats:
    """Each distinct FMU log line logged once; its repeats counted, and logged as one line
    with the count at :meth:`flush` (when a plant closes)."""

    def __init__(self) -> None:
        self._counts: dict[tuple[int, str], int] = {}

    def log(self, level: int, line: str) -> None:
        key = (level, line)
        count = self._counts.get(key)
        if count is not None:
            self._counts[key] = count + 1
            return
        if len(self._counts) < MAX_COUNTED_LINES:
            self._counts[key] = 1
        logger.log(level, "%s", line)

    def flush(self) -> None:
        """Log each repeated line once more, with how often it came; start counting anew."""
        counts, self._counts = self._counts, {}
        for (level, line), count in counts.items():
            if count > 1:
                logger.log(level, "%s (%d times in all; shown once)", line, count)


_REPEATS = _LogRepeats()


def _log(instance: bytes | None, status: int, category: bytes | None, message: bytes) -> None:
    """Forward one FMU log message to :data:`logger` at the level of its status, a repeat
    counted instead (:class:`_LogRepeats`)."""
    name = (instance or b"?").decode("utf-8", "replace")
    text = (message or b"").decode("utf-8", "replace")
    level = _LEVEL[status] if 0 <= status < len(_LEVEL) else logging.ERROR
    label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
    _REPEATS.log(level, f"FMU {name} [{label}] {text}")


def _fmi3_log(environment, status, category, message) -> None:
    _log(None, status, category, message)


def _fmi2_log(environment, instance, status, category, message) -> None:
    _log(instance, status, category, message)


_FMI2_LOGGER = fmi2CallbackLoggerTYPE(_fmi2_log)
"""The C pointer to :func:`_fmi2_log`, made once: it is never freed."""


@functools.cache
def _fmi2_shared_callbacks() -> fmi2CallbackFunctions:
    """The FMI 2.0 callbacks every instance of the process shares, made once and never
    freed (an FMU keeps the callbacks it was instantiated with)."""
    callbacks = fmi2CallbackFunctions()
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return callbacks


def _fmi2_callbacks() -> fmi2CallbackFunctions:
    """The shared FMI 2.0 callbacks, with FMPy's proxy (which formats the variadic
    message) registered anew to forward to :func:`_fmi2_log`. The proxy forwards every
    FMI 2.0 message of the process to the logger registered last, so it is registered
    before each instantiation (code outside may have registered its own since), and to
    a logger that is never freed: one per instance would leave the older instances
    calling a freed one."""
    callbacks = _fmi2_shared_callbacks()
    callbacks.logger = _FMI2_LOGGER  # the proxy registers only a logger other than itself
    addLoggerProxy(ctypes.byref(callbacks))
    return callbacks


_CAUSALITY = {
    "state": {"output", "local"},
    "action": {"input"},
    "disturbance": {"input"},
    "initial_state": {"parameter", "output", "local"},
    "parameters": {"parameter"},
}
"""The causalities each plant-spec group may name; an initial-state output or local must
also be settable before initialisation (:func:`_fits`)."""


def _fits(variable: ModelVariable, group: str, real_type: str) -> bool:
    """Whether ``variable`` of the FMU may be named in the plant spec's ``group``: a
    Float64 (Real) of the group's causality; for an initial state, a parameter or an output
    or local with ``initial="exact"`` (FMI: settable before initialisation)."""
    if variable.type != real_type or variable.causality not in _CAUSALITY[group]:
        return False
    exact = variable.causality == "parameter" or variable.initial == "exact"
    return group != "initial_state" or exact


def _kinds(group: str, real_type: str) -> str:
    """What ``group`` takes, in words, for messages."""
    if group == "initial_state":
        return f'a {real_type} parameter, or output or local with initial="exact",'
    return f"a {real_type} {'/'.join(sorted(_CAUSALITY[group]))}"


def substeps(period: float, step: float) -> int | None:
    """``period / step`` if it is a whole number (within 1e-9), else None."""
    ratio = period / step
    whole = round(ratio)
    return whole if whole >= 1 and abs(ratio - whole) <= 1e-9 * whole else None


def check_internal_step(
    md: ModelDescription, period: float, fmu: Path, source: str, field: str
) -> None:
    """Refuse stepping an FMU that declares a fixed internal step (FMI 3.0
    ``fixedInternalStepSize``, seconds) at ``period`` seconds that are not a whole number
    of them (module docstring); ``field`` names the period in the plant file."""
    declared = getattr(md.coSimulation, "fixedInternalStepSize", None)
    if declared is None:
        return
    try:
        step = float(declared)
    except ValueError:
        step = math.nan
    if not (math.isfinite(step) and step > 0.0):
        raise UserInputError(
            source,
            field="plant.fmu",
            found=f"fixedInternalStepSize {declared!r} in {fmu.name}",
            expected="a positive number of seconds",
        )
    if substeps(period, step) is None:
        raise UserInputError(
            source,
            field=field,
            found=f"{period:.6g} s, {period / step:.6g} internal steps of the "
            f"fixedInternalStepSize {step:.6g} s of {fmu.name}",
            expected="a whole number of the FMU's internal steps (it would integrate some "
            "periods short and others long), or plant.internal_step: adaptive for an FMU "
            "that ends every step at the communication point",
        )


def _check_fmu_file(path: Path | None, source: str):
    if path is None or not path.is_file():
        raise UserInputError(
            source,
            field="plant.fmu",
            found=str(path),
            expected="an existing .fmu file (run `make fmus` for the bundled plants)",
        )
    if not zipfile.is_zipfile(path):
        raise UserInputError(
            source, field="plant.fmu", found=str(path), expected="an FMU (a zip archive)"
        )
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as exc:
        raise UserInputError(
            source,
            field="plant.fmu",
            found=str(path),
            expected="a readable modelDescription.xml",
            detail=str(exc),
        ) from None
    if md.coSimulation is None:
        raise UserInputError(
            source,
            field="plant.fmu",
            found=f"{path.name} without CoSimulation",
            expected="a co-simulation FMU",
        )
    if md.fmiVersion not in ("2.0", "3.0"):
        raise UserInputError(
            source, field="plant.fmu", found=f"FMI {md.fmiVersion}", expected="FMI 2.0 or 3.0"
        )
    return md


def _alive(pid: int) -> bool:
    """Whether a process ``pid`` exists (this user's or another's; a zombie counts)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (OSError, OverflowError):  # e.g. another user's process: it exists
        return True
    return True


def remove_stale_extractions() -> list[Path]:
    """Remove the FMUs extracted by processes that ended without closing their plants
    (killed, e.g. by ``kill -9`` or the out-of-memory killer); return the folders removed.

    Each :class:`FMUPlant` extracts into ``<temp dir>/phydrl-bench-fmu-<pid>-<random>``.
    A folder is removed only if it is a directory (not a link) owned by this user and
    no process ``pid`` exists. A live process keeps its folders, also one that reuses a
    dead process's pid: that only delays the removal until it ends as well.
    """
    removed: list[Path] = []
    uid = os.getuid()
    try:
        entries = list(os.scandir(tempfile.gettempdir()))
    except OSError:
        return removed
    for entry in entries:
        pid = entry.name[len(EXTRACT_PREFIX) :].split("-", 1)[0]
        if not (entry.name.startswith(EXTRACT_PREFIX) and pid.isdigit()):
            continue
        try:
            info = entry.stat(follow_symlinks=False)
        except OSError:
            continue
        if stat.S_ISDIR(info.st_mode) and info.st_uid == uid and not _alive(int(pid)):
            shutil.rmtree(entry.path, ignore_errors=True)
            removed.append(Path(entry.path))
    return removed


class FMUModel:
    """One FMU file, checked, its plant-spec names resolved to value references and its
    archive extracted, once: what every instance of it shares (:class:`FMUPlant`, or the
    ``N`` instances of a :class:`~benchmark.plants.batched.FMUPlantBatch`).

    Attributes:
        spec: the plant spec the names come from.
        source: how messages name the plant (its plant file).
        fmi3: FMI 3.0 (else 2.0).
        state_refs, input_refs, initial_refs: value references of the state, of the
            inputs (actions, then disturbances) and of the initial-state variables.
        parameter_refs: value reference of each tunable parameter, by name.
        defaults: each tunable parameter's start value (NaN without one), by name.
        unzip_dir: the extracted FMU (removed by :meth:`close`).
    """

    def __init__(self, spec: PlantSpec) -> None:
        self.spec = spec
        source = self.source = plant_source(spec)
        md = _check_fmu_file(spec.fmu_path, source)
        self.fmi3 = md.fmiVersion == "3.0"
        by_name = {v.name: v for v in md.modelVariables}
        real_type = "Float64" if self.fmi3 else "Real"

        def resolve(names: tuple[str, ...], group: str) -> list[int]:
            refs = []
            for name in names:
                var = by_name.get(name)
                if var is None or not _fits(var, group, real_type):
                    fitting = sorted(n for n, v in by_name.items() if _fits(v, group, real_type))
                    initial = f", initial={var.initial!r}" if group == "initial_state" else ""
                    found = (
                        name if var is None else f"{name} ({var.causality}, {var.type}{initial})"
                    )
                    raise UserInputError(
                        source,
                        field=f"plant.{group}",
                        found=found,
                        expected=f"{_kinds(group, real_type)} of {spec.fmu_path.name}: "
                        + ", ".join(fitting),
                    )
                if var.dimensions:
                    raise UserInputError(
                        source,
                        field=f"plant.{group}",
                        found=f"{name} (an array variable)",
                        expected="scalar variables: array variables are not supported",
                    )
                refs.append(var.valueReference)
            return refs

        self.state_refs = resolve(spec.state_names, "state")
        self.input_refs = resolve(spec.action_names, "action") + resolve(
            spec.disturbance_names, "disturbance"
        )
        self.initial_refs = resolve(spec.initial_state_names, "initial_state")
        refs = resolve(spec.parameter_names, "parameters")
        self.parameter_refs = dict(zip(spec.parameter_names, refs, strict=True))
        self.defaults = {
            name: float(by_name[name].start) if by_name[name].start is not None else math.nan
            for name in spec.parameter_names
        }
        if spec.options.get("internal_step") != "adaptive":
            check_internal_step(
                md, spec.control_period, spec.fmu_path, source, "plant.control_period"
            )
        self.can_snapshot = bool(getattr(md.coSimulation, "canGetAndSetFMUstate", False))
        remove_stale_extractions()
        self.unzip_dir = Path(tempfile.mkdtemp(prefix=f"{EXTRACT_PREFIX}{os.getpid()}-"))
        try:
            extract(str(spec.fmu_path), str(self.unzip_dir))
        except BaseException:
            shutil.rmtree(self.unzip_dir, ignore_errors=True)
            raise
        self.slave_kwargs = dict(
            guid=md.guid,
            unzipDirectory=str(self.unzip_dir),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=spec.name,
        )

        self._template: FMU2Slave | FMU3Slave | None = None

    def slave(self) -> FMU2Slave | FMU3Slave:
        """A new FMPy slave for one instance (not yet instantiated).

        FMPy binds its FMI functions to the library in every slave it constructs (about
        60 signatures read by ``inspect``: milliseconds and about 90 kB a slave). The
        slaves of one model share the bindings of the first: each later one is a
        shallow copy of it with its own reference to the already loaded library (which
        its ``freeInstance`` releases), about 25 µs and 4 kB."""
        template = self._bound_template()
        slave = copy.copy(template)
        slave.dll = ctypes.CDLL(template.dll._name)
        return slave

    def _bound_template(self) -> FMU2Slave | FMU3Slave:
        """The slave whose bindings every slave shares (constructed at the first call)."""
        if self._template is None:
            cls = FMU3Slave if self.fmi3 else FMU2Slave
            self._template = cls(**self.slave_kwargs)
        return self._template

    def step_functions(self) -> tuple[int, int, int]:
        """Addresses of the three functions of a step: setting the inputs, ``doStep`` and
        getting the outputs (``fmi3SetFloat64``, ``fmi3DoStep``, ``fmi3GetFloat64``, or FMI
        2.0's ``fmi2SetReal``, ``fmi2DoStep``, ``fmi2GetReal``). They are every slave's:
        the slaves load the one library file, which the dynamic loader maps once."""
        prefix, kind = ("fmi3", "Float64") if self.fmi3 else ("fmi2", "Real")
        dll = self._bound_template().dll
        names = (f"{prefix}Set{kind}", f"{prefix}DoStep", f"{prefix}Get{kind}")
        addresses = (ctypes.cast(dll[name], ctypes.c_void_p).value for name in names)
        return tuple(addresses)

    def close(self) -> None:
        """Release the library and remove the extracted FMU (after its instances are
        freed)."""
        try:
            if self._template is not None:
                self._template.freeLibrary()
                self._template = None
        finally:
            shutil.rmtree(self.unzip_dir, ignore_errors=True)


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
            self._event, self._terminate = ctypes.c_bool(), ctypes.c_bool()
            self._early, self._last_t = ctypes.c_bool(), ctypes.c_double()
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
            flags = (self._event, self._terminate, self._early, self._last_t)
            self._do_step = (c, self._t, h, no, *map(ctypes.byref, flags))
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
                fmu.instantiate(logMessage=_fmi3_log)
            else:
                self._callbacks = _fmi2_callbacks()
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
        if not math.isfinite(sum(self._out_buf)):
            self._fail(f"non-finite state {self._state.tolist()}")

    def advance(self) -> str | None:
        """One control period from the inputs already in the input buffer (the action,
        clipped, then the disturbances), without raising: the new state is in the state
        buffer, not yet checked for finiteness. Returns None, or why the step failed
        (:meth:`failed`). :meth:`step` is this with the inputs written first; a batch
        writes every instance's inputs at once and then advances each."""
        status = self._set(*self._set_inputs)
        if status >= _FAILED:
            return self.failed(f"setting the inputs returned FMI status {status}")
        clock = self._clock
        self._t.value = clock.value * self._h
        status = self._do(*self._do_step)
        if status >= _FAILED:
            return self.failed(f"doStep at t={self._t.value:.6g} s returned FMI status {status}")
        clock.value += 1
        status = self._get(*self._get_state)
        if status >= _FAILED:
            return self.failed(f"reading the state returned FMI status {status}")
        return None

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
            _REPEATS.flush()
            if self._owns_model:
                self._model.close()
