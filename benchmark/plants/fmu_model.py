"""The FMU file behind an FMU plant (:class:`FMUModel`): checked, its names resolved to
value references and its archive extracted once, for every instance of it (one
:class:`~benchmark.plants.fmu.FMUPlant`, or the instances of a batch,
:mod:`benchmark.plants.batched`).

The file must be a readable FMI 2.0 or 3.0 co-simulation FMU (:func:`check_fmu_file`),
and each name of the plant spec a scalar Float64 (Real) variable of the causality its
group takes (:data:`_CAUSALITY`). Two names must not be one variable of the FMU (FMI 2.0
aliases share a value reference: :func:`_refuse_aliases`), and no range of the plant
file may reach beyond the variable's declared ``min`` and ``max`` (:func:`_refuse_wider_ranges`).

A tunable parameter's default is its ``start`` in ``modelDescription.xml``, a finite
number (:func:`_start`), and the value the FMU's binary starts from must be it: the
parameters are read back from a fresh instance in initialisation mode
(:meth:`FMUModel._read_defaults`), and a value that differs from its ``start`` by more
than :data:`START_RTOL` is refused naming both (a design would be solved for the one,
and the plant simulated with the other).

An FMU that declares a fixed internal step (FMI 3.0's ``fixedInternalStepSize``) must
be stepped at a whole number of them (:func:`check_internal_step`): else it integrates
some periods short and others long (0.03 s and 0.04 s for 1/30 s on 0.01 s), and a
linear model measured over one period is another period's. The plant file's
``internal_step: adaptive`` says that the FMU ends each step at the communication point
all the same.

The extracted folder, ``<temp dir>/phydrl-bench-fmu-<pid>-<random>``, is removed by
:meth:`FMUModel.close` (called by the plant or the batch that owns the model), or by the
next model opened after its process was killed (:func:`remove_stale_extractions`).
"""

from __future__ import annotations

import copy
import ctypes
import math
import os
import shutil
import stat
import tempfile
import zipfile
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.model_description import ModelDescription, ModelVariable

from benchmark.errors import UserInputError
from benchmark.plants.fmu_log import fmi2_callbacks, fmi3_log
from benchmark.plants.interface import PlantSpec, plant_source

EXTRACT_PREFIX = "phydrl-bench-fmu-"
"""Name prefix of the temporary folders of extracted FMUs (:func:`remove_stale_extractions`)."""


_CAUSALITY = {
    "state": {"output", "local"},
    "action": {"input"},
    "disturbance": {"input"},
    "initial_state": {"parameter", "output", "local"},
    "parameters": {"parameter"},
}
"""The causalities each plant-spec group may name; an initial-state output or local must
also be settable before initialisation (:func:`_fits`)."""

START_RTOL = 1e-6
"""Relative tolerance (with an absolute floor of the same size) of a tunable parameter's
value read back from the FMU against its ``start`` in ``modelDescription.xml``."""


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


def _number(variable: ModelVariable, attribute: str) -> float | None:
    """``variable``'s ``attribute`` (``start``, ``min`` or ``max``; ``min`` and ``max`` also
    from its declared type) as a number, NaN where it is not one; None where there is none."""
    text = getattr(variable, attribute)
    declared = variable.declaredType
    if text is None and attribute != "start" and declared is not None:
        text = getattr(declared, attribute)
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        return math.nan


def _start(variable: ModelVariable, source: str, fmu: Path) -> float | None:
    """The ``start`` of the tunable parameter ``variable``, None without one; one that is
    not a finite number is refused at ``plant.parameters``."""
    start = _number(variable, "start")
    if start is not None and not math.isfinite(start):
        raise UserInputError(
            source,
            field="plant.parameters",
            found=f'{variable.name} start="{variable.start}" in {fmu.name}',
            expected="a finite number as the start value of a tunable parameter",
        )
    return start


def _refuse_aliases(variables: dict[str, list[ModelVariable]], source: str, fmu: Path) -> None:
    """Refuse two names of the plant spec that are one variable of the FMU (one value
    reference of one type, as FMI 2.0 aliases are), naming both: the harness would write
    both, and one write would silently replace the other. ``variables``: each group's
    variables, in :data:`_CAUSALITY`'s order. An initial-state variable may be its state's."""
    first: dict[tuple[str, int], tuple[str, str]] = {}
    for group, group_variables in variables.items():
        for variable in group_variables:
            key = (variable.type, variable.valueReference)
            name, role = first.setdefault(key, (variable.name, group))
            if name != variable.name and not (role == "state" and group == "initial_state"):
                raise UserInputError(
                    source,
                    field=f"plant.{group}",
                    found=f"{variable.name} (value reference {variable.valueReference} in "
                    f"{fmu.name}, as {name} of plant.{role})",
                    expected="variables that are distinct in the FMU, not aliases of one another",
                )


def declared_range(
    variable: ModelVariable, fmu: Path, source: str, field: str
) -> tuple[float, float]:
    """``variable``'s declared ``[min, max]`` (its own or its declared type's; ``-inf`` and
    ``inf`` where it declares none). An attribute that is not a number is refused at
    ``field`` of ``source``."""
    declared = [_number(variable, "min"), _number(variable, "max")]
    if any(d is not None and math.isnan(d) for d in declared):
        raise UserInputError(
            source,
            field=field,
            found=f"{variable.name} min={variable.min!r} max={variable.max!r} in {fmu.name}",
            expected="numbers as the declared min and max",
        )
    low, high = declared
    return (-math.inf if low is None else low), (math.inf if high is None else high)


def _refuse_wider_ranges(
    variables: dict[str, list[ModelVariable]], spec: PlantSpec, source: str
) -> None:
    """Refuse a range of the plant spec (a state's or an action's finite bounds, a tunable
    parameter's range) that reaches beyond its variable's declared ``min`` or ``max``: the
    FMU would clamp or refuse the values outside them (an action of 15 N applied as 5 N).
    Infinite state and action bounds are no range (an SSP component's connected ones)."""
    fmu = spec.fmu_path.name
    ranges = {
        "state": zip(spec.state_low.tolist(), spec.state_high.tolist(), strict=True),
        "action": zip(spec.action_low.tolist(), spec.action_high.tolist(), strict=True),
        "parameters": (spec.parameter_ranges.get(n) for n in spec.parameter_names),
    }
    for group, bounds in ranges.items():
        for variable, given in zip(variables[group], bounds, strict=True):
            if given is None:
                continue
            low, high = given
            field = f"plant.{group}.{variable.name}"
            fmu_low, fmu_high = declared_range(variable, spec.fmu_path, source, field)
            below = low < fmu_low and (group == "parameters" or math.isfinite(low))
            above = high > fmu_high and (group == "parameters" or math.isfinite(high))
            if below or above:
                raise UserInputError(
                    source,
                    field=field,
                    found=f"[{low:g}, {high:g}], beyond {variable.name}'s declared min "
                    f"{fmu_low:g} and max {fmu_high:g} in {fmu}",
                    expected="a range inside the FMU's [min, max] (the FMU would clamp or "
                    "refuse the values outside it)",
                )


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


def check_fmu_file(path: Path | None, source: str) -> ModelDescription:
    """The model description of the FMU at ``path``, once it is an existing, readable FMI
    2.0 or 3.0 co-simulation FMU (else a :class:`~benchmark.errors.UserInputError` at
    ``plant.fmu`` of ``source``)."""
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

    Each :class:`FMUModel` extracts into ``<temp dir>/phydrl-bench-fmu-<pid>-<random>``.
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
    archive extracted, once: what every instance of it shares (one
    :class:`~benchmark.plants.fmu.FMUPlant`, or the ``N`` instances of a
    :class:`~benchmark.plants.batched.FMUPlantBatch`).

    Attributes:
        spec: the plant spec the names come from.
        source: how messages name the plant (its plant file).
        fmi3: FMI 3.0 (else 2.0).
        state_refs, input_refs, initial_refs: value references of the state, of the
            inputs (actions, then disturbances) and of the initial-state variables.
        parameter_refs: value reference of each tunable parameter, by name.
        defaults: each tunable parameter's value in a fresh instance, by name: its
            ``start`` (module docstring), or the FMU's own value where it declares none.
        unzip_dir: the extracted FMU (removed by :meth:`close`).
    """

    def __init__(self, spec: PlantSpec) -> None:
        self.spec = spec
        source = self.source = plant_source(spec)
        md = check_fmu_file(spec.fmu_path, source)
        self.fmi3 = md.fmiVersion == "3.0"
        by_name = {v.name: v for v in md.modelVariables}
        real_type = "Float64" if self.fmi3 else "Real"

        def resolve(names: tuple[str, ...], group: str) -> list[ModelVariable]:
            found_variables = []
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
                found_variables.append(var)
            return found_variables

        variables = {
            "state": resolve(spec.state_names, "state"),
            "action": resolve(spec.action_names, "action"),
            "disturbance": resolve(spec.disturbance_names, "disturbance"),
            "initial_state": resolve(spec.initial_state_names, "initial_state"),
            "parameters": resolve(spec.parameter_names, "parameters"),
        }
        _refuse_aliases(variables, source, spec.fmu_path)
        _refuse_wider_ranges(variables, spec, source)
        refs = {group: [v.valueReference for v in vs] for group, vs in variables.items()}
        self.state_refs = refs["state"]
        self.input_refs = refs["action"] + refs["disturbance"]
        self.initial_refs = refs["initial_state"]
        self.parameter_refs = dict(zip(spec.parameter_names, refs["parameters"], strict=True))
        starts = {v.name: _start(v, source, spec.fmu_path) for v in variables["parameters"]}
        if spec.options.get("internal_step") != "adaptive":
            check_internal_step(
                md, spec.control_period, spec.fmu_path, source, "plant.control_period"
            )
        self.can_snapshot = bool(getattr(md.coSimulation, "canGetAndSetFMUstate", False))
        remove_stale_extractions()
        self.unzip_dir = Path(tempfile.mkdtemp(prefix=f"{EXTRACT_PREFIX}{os.getpid()}-"))
        self._template: FMU2Slave | FMU3Slave | None = None
        self.slave_kwargs = dict(
            guid=md.guid,
            unzipDirectory=str(self.unzip_dir),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=spec.name,
        )
        try:
            extract(str(spec.fmu_path), str(self.unzip_dir))
            self.defaults = self._read_defaults(starts)
        except BaseException:
            self.close()
            raise

    def _read_defaults(self, starts: dict[str, float | None]) -> dict[str, float]:
        """The tunable parameters' values in a fresh instance in initialisation mode,
        before anything is set (the values the FMU's binary starts from), by name; each
        must equal its ``start`` (``starts``, None where the FMU declares none) within
        :data:`START_RTOL`, else a plant-file error naming both values."""
        if not starts:
            return {}
        refs = list(self.parameter_refs.values())
        fmu = self.spec.fmu_path.name
        slave = None
        try:
            slave = self.slave()
            if self.fmi3:
                slave.instantiate(logMessage=fmi3_log)
            else:
                callbacks = fmi2_callbacks()
                slave.instantiate(callbacks=callbacks)
        except Exception as exc:
            if slave is not None:
                slave.freeLibrary()
            raise UserInputError(
                self.source,
                field="plant.fmu",
                found=f"{fmu}: {exc}",
                expected="an FMU whose library loads and instantiates here (its parameters "
                "are read back from it)",
            ) from None
        try:
            if self.fmi3:
                slave.enterInitializationMode()
                values = slave.getFloat64(refs)
            else:
                slave.setupExperiment(startTime=0.0)
                slave.enterInitializationMode()
                values = slave.getReal(refs)
        except Exception as exc:
            raise UserInputError(
                self.source,
                field="plant.fmu",
                found=f"{fmu}: {exc}",
                expected="an FMU whose parameters can be read in initialisation mode",
            ) from None
        finally:
            slave.freeInstance()
        read = dict(zip(starts, values, strict=True))
        wrong = [
            f"{name}: {got:.10g} in the FMU, start={start:.10g} in modelDescription.xml"
            for name, got in read.items()
            if (start := starts[name]) is not None
            and not abs(got - start) <= START_RTOL * (1.0 + abs(start))
        ]
        if wrong:
            raise UserInputError(
                self.source,
                field="plant.parameters",
                found="; ".join(wrong) + f" ({fmu})",
                expected="the start values that the FMU's binary uses (a design would be "
                "solved for the one and the plant simulated with the other)",
            )
        return read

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
