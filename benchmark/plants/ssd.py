"""SSP system structures: an ``.ssd`` file, or an ``.ssp`` archive holding one and its FMUs,
read and checked into the :class:`SystemStructure` that :mod:`benchmark.plants.composite`
co-simulates.

FMPy's :mod:`fmpy.ssp.ssd` reads the file: it validates it against SSP 1.0's XML schema
(``validate_tree``) and collects the components (name, source, type), their connectors
(name, kind), their parameter bindings (inline values and ``.ssv`` files in an archive) and
the connections (``handle_system``). Its ``read_ssd`` opens only an ``.ssp`` archive, so a
bare ``.ssd`` is parsed here and handed to the same two functions. Added here, because FMPy
does not read or check them:

* line numbers, so that every message names the SSD element (``Connection motor.force ->
  cartpole.force (line 31)``);
* the connectors' types and units (``ssc:Real unit="N"``; FMPy keeps only name and kind)
  and the connections' ``ssc:LinearTransformation`` (FMPy looks for it in the ``ssd``
  namespace, where a valid SSP 1.0 file never has it) and ``suppressUnitConversion``;
* every FMU resolved and checked as the single-FMU adapter checks it
  (:func:`benchmark.plants.fmu_model.check_fmu_file`), a missing one named;
* every declared connector and every connection's two ends resolved against the FMUs'
  model descriptions: an existing scalar Float64 (FMI 3.0) or Real (FMI 2.0) variable of the
  matching causality, the SSD's declared type and unit agreeing with the FMU's (a unit the
  SSD declares for a variable the FMU gives none is that connector's implied unit), equal
  units at both ends of a connection (the master converts none; a connector without a unit
  agrees only with another without one), one connection per input;
* every parameter binding's unit (``ssv:Real unit="mm"``, which FMPy reads) equal to the
  FMU variable's unit, as a connector's must be (the value is passed as written), and its
  value inside the variable's declared ``min`` and ``max``;
* which outputs respond directly to inputs (direct feedthrough, from the FMUs'
  ``ModelStructure``), for the master's order (:mod:`benchmark.plants.composite`).

Not supported, and refused by name rather than ignored: nested systems, signal
dictionaries, connections to the system's own connectors (name the component's connector
in the plant file instead), system-level parameter bindings, parameter mappings, and
``.ssv`` files next to a bare ``.ssd`` (inline the values or pack an ``.ssp``).
"""

from __future__ import annotations

import math
import os
import re
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from fmpy import extract
from fmpy.model_description import ModelDescription, ModelVariable
from fmpy.ssp.ssd import handle_system, ns, validate_tree
from lxml import etree

from benchmark.errors import UserInputError
from benchmark.plants.fmu_model import (
    EXTRACT_PREFIX,
    check_fmu_file,
    declared_range,
    remove_stale_extractions,
)

SSD_IN_ARCHIVE = "SystemStructure.ssd"
"""Where an ``.ssp`` archive holds its system structure (SSP 1.0, section 5)."""

FMU_TYPE = "application/x-fmu-sharedlibrary"
"""The SSD component type of an FMU (the default)."""

SSC = ns["ssc"]
_VALUE_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")
_KIND_CAUSALITY = {
    "input": "input",
    "output": "output",
    "parameter": "parameter",
    "calculatedParameter": "calculatedParameter",
}


@dataclass(frozen=True)
class Component:
    """One FMU of the system.

    Attributes:
        name: the SSD component name (the ``component`` of ``component.variable``).
        element: how messages name it, e.g. ``Component 'motor' (line 12)``.
        fmu_path: the FMU file (inside the extracted archive for an ``.ssp``).
        model: the FMU's model description.
        variables: its variables by name.
        connectors: the connector names the SSD declares for it.
        parameter_values: values of its ``ParameterBindings``, by variable name.
        implied_units: the units the SSD declares for connectors whose FMU variable has
            none, by connector name.
    """

    name: str
    element: str
    fmu_path: Path
    model: ModelDescription
    variables: dict[str, ModelVariable]
    connectors: tuple[str, ...]
    parameter_values: dict[str, float] = field(default_factory=dict)
    implied_units: dict[str, str] = field(default_factory=dict)

    def unit(self, connector: str) -> tuple | None:
        """The unit of ``connector`` (:func:`unit_of`), or the one the SSD implies for it."""
        unit = unit_of(self.model, self.variables[connector])
        implied = self.implied_units.get(connector)
        return (implied, None) if unit is None and implied is not None else unit

    def feedthrough(self, output: str) -> bool:
        """Whether ``output`` depends directly on an input (its ``ModelStructure`` entry;
        an output without a ``dependencies`` list depends on every input)."""
        for unknown in self.model.outputs:
            if unknown.variable.name == output:
                if unknown.dependencies is None:
                    return any(v.causality == "input" for v in self.variables.values())
                return any(v.causality == "input" for v in unknown.dependencies)
        return True


@dataclass(frozen=True)
class Connection:
    """``end = factor · start + offset`` between an output and an input of two components.

    Attributes:
        start, end: ``(component, variable)`` of the output and of the input.
        factor, offset: the connection's linear transformation (1 and 0 without one).
        element: how messages name it, e.g. ``Connection motor.force -> cartpole.force
            (line 31)``.
    """

    start: tuple[str, str]
    end: tuple[str, str]
    factor: float
    offset: float
    element: str


@dataclass
class SystemStructure:
    """A checked SSP system: its components in element order and its connections in
    document order. :meth:`close` removes the extracted archive of an ``.ssp``."""

    source: Path
    name: str
    components: dict[str, Component]
    connections: tuple[Connection, ...]
    extracted: Path | None = None

    def close(self) -> None:
        if self.extracted is not None:
            shutil.rmtree(self.extracted, ignore_errors=True)
            self.extracted = None


def _line(element: etree._Element) -> str:
    return f"line {element.sourceline}"


def _start_lines(root: etree._Element, lines: list[str]) -> None:
    """Set each element's ``sourceline`` to the line where its start tag begins (libxml2
    gives the line where it ends, which for a tag written over several lines is not the
    one a reader looks for)."""
    for element in root.iter(etree.Element):
        tag = etree.QName(element).localname
        line = element.sourceline
        while line > 1 and re.search(rf"<(\w+:)?{tag}\b", lines[line - 1]) is None:
            line -= 1
        element.sourceline = line


def _parse(path: Path, source: str) -> tuple[etree._Element, Path, Path | None]:
    """The SSD's root element, the folder its relative sources start from, and the folder
    an ``.ssp`` was extracted to (None for an ``.ssd``)."""
    if not path.is_file():
        raise UserInputError(
            source, field="plant.ssd", found=str(path), expected="an existing .ssd or .ssp file"
        )
    extracted = None
    try:
        if path.suffix == ".ssp":
            if not zipfile.is_zipfile(path):
                raise UserInputError(
                    path, found="not a zip archive", expected="an SSP archive (.ssp)"
                )
            with zipfile.ZipFile(path) as archive:
                if SSD_IN_ARCHIVE not in archive.namelist():
                    raise UserInputError(
                        path,
                        found=", ".join(archive.namelist()) or "an empty archive",
                        expected=f"an SSP archive with {SSD_IN_ARCHIVE} at its root",
                    )
            remove_stale_extractions()
            extracted = Path(tempfile.mkdtemp(prefix=f"{EXTRACT_PREFIX}{os.getpid()}-"))
            extract(str(path), str(extracted))
            base, ssd = extracted, extracted / SSD_IN_ARCHIVE
        else:
            base, ssd = path.parent, path
        try:
            text = ssd.read_bytes()
            root = etree.fromstring(text, base_url=str(ssd))
        except etree.XMLSyntaxError as exc:
            raise UserInputError(path, expected="well-formed XML", detail=str(exc)) from None
        _start_lines(root, text.decode("utf-8", "replace").splitlines())
        try:
            validate_tree(root, "SystemStructureDescription.xsd")
        except Exception as exc:
            raise UserInputError(
                path, expected="an SSP 1.0 system structure description", detail=str(exc)
            ) from None
    except BaseException:
        if extracted is not None:
            shutil.rmtree(extracted, ignore_errors=True)
        raise
    return root, base, extracted


def _refuse_unsupported(system: etree._Element, path: Path, archive: bool) -> None:
    """Refuse, by element, what this reader does not implement (module docstring)."""
    unsupported = {
        "ssd:Elements/ssd:System": "nested systems are not supported",
        "ssd:Elements/ssd:SignalDictionaryReference": "signal dictionaries are not supported",
        "ssd:SignalDictionaries": "signal dictionaries are not supported",
        "ssd:ParameterBindings": "system-level parameter bindings are not supported: bind "
        "the values at each component",
        "ssd:Elements/ssd:Component/ssd:ParameterBindings/ssd:ParameterBinding/"
        "ssd:ParameterMapping": "parameter mappings are not supported",
    }
    for xpath, expected in unsupported.items():
        for element in system.findall(xpath, namespaces=ns):
            raise UserInputError(
                path, field=f"{etree.QName(element).localname} ({_line(element)})", found=expected
            )
    for element in system.findall("ssd:Connections/ssd:Connection", namespaces=ns):
        if element.get("startElement") is None or element.get("endElement") is None:
            raise UserInputError(
                path,
                field=f"Connection ({_line(element)})",
                found="a connection to a connector of the system itself",
                expected="connections between components (name a component's connector "
                "in the plant file for the state and the action)",
            )
    if not archive:
        for element in system.iterfind(".//ssd:ParameterBinding[@source]", namespaces=ns):
            raise UserInputError(
                path,
                field=f"ParameterBinding ({_line(element)})",
                found=f"source {element.get('source')!r}",
                expected="inline ParameterValues (a .ssv file is read from an .ssp archive)",
            )


def _value_type(connector: etree._Element) -> tuple[str | None, str | None]:
    """The ``ssc`` type a connector declares (``Real``, ...) and its unit, or Nones."""
    for name in _VALUE_TYPES:
        typed = connector.find(f"ssc:{name}", namespaces=ns)
        if typed is not None:
            return name, typed.get("unit")
    return None, None


def _real_type(model: ModelDescription) -> str:
    return "Float64" if model.fmiVersion == "3.0" else "Real"


def unit_of(model: ModelDescription, variable: ModelVariable) -> tuple | None:
    """The unit of ``variable``: ``(name, base unit exponents with factor and offset)``, the
    second None where the FMU does not define the unit; None without a unit."""
    declared = variable.declaredType
    name = variable.unit or (declared.unit if declared is not None else None)
    if not name:
        return None
    for unit in model.unitDefinitions:
        if unit.name == name and unit.baseUnit is not None:
            b = unit.baseUnit
            return name, (b.kg, b.m, b.s, b.A, b.K, b.mol, b.cd, b.rad, b.factor, b.offset)
    return name, None


def same_unit(a: tuple | None, b: tuple | None) -> bool:
    """Whether two :func:`unit_of` units agree: by definition where both FMUs define them,
    else by name; a side without a unit agrees only with another without one."""
    if a is None or b is None:
        return a is None and b is None
    if a[1] is not None and b[1] is not None:
        return a[1] == b[1]
    return a[0] == b[0]


def _component(
    element: etree._Element, fmpy_component, base: Path, path: Path, archive: bool
) -> Component:
    name = fmpy_component.name
    label = f"Component '{name}' ({_line(element)})"
    if (fmpy_component.type or FMU_TYPE) != FMU_TYPE:
        raise UserInputError(
            path, field=label, found=f"type {fmpy_component.type}", expected=f"type {FMU_TYPE}"
        )
    if element.get("implementation", "any") not in ("any", "CoSimulation"):
        raise UserInputError(
            path,
            field=label,
            found=f"implementation {element.get('implementation')}",
            expected="a co-simulation component (implementation CoSimulation or any)",
        )
    fmu_path = (base / fmpy_component.source).resolve()
    if not fmu_path.is_file():
        where = f"a member of {path.name}" if archive else f"a file relative to {path.parent}"
        raise UserInputError(
            path,
            field=f"{label} source",
            found=fmpy_component.source,
            expected=f"an FMU, {where}" + ("" if archive else " (run `make fmus`)"),
        )
    try:
        model = check_fmu_file(fmu_path, str(path))
    except UserInputError as exc:
        raise UserInputError(
            path, field=f"{label} source", found=exc.found, expected=exc.expected, detail=exc.detail
        ) from None
    variables = {v.name: v for v in model.modelVariables}
    connectors, implied = [], {}
    for connector in element.findall("ssd:Connectors/ssd:Connector", namespaces=ns):
        connector_name, unit = _check_connector(connector, name, model, variables, path)
        connectors.append(connector_name)
        if unit is not None and unit_of(model, variables[connector_name]) is None:
            implied[connector_name] = unit
    return Component(
        name=name,
        element=label,
        fmu_path=fmu_path,
        model=model,
        variables=variables,
        connectors=tuple(connectors),
        parameter_values=_parameter_values(
            element, fmpy_component, label, (model, fmu_path), variables, path
        ),
        implied_units=implied,
    )


def _an(word: str) -> str:
    """``word`` with its indefinite article (``an input``, ``a parameter``)."""
    return f"{'an' if word[:1] in 'aeiou' else 'a'} {word}"


def _check_connector(
    connector: etree._Element,
    component: str,
    model: ModelDescription,
    variables: dict[str, ModelVariable],
    path: Path,
) -> tuple[str, str | None]:
    """A declared connector: an FMU variable of the kind's causality, of type Real, with
    the declared unit (if the FMU gives one); return its name and the declared unit."""
    name, kind = connector.get("name"), connector.get("kind")
    label = f"Connector '{name}' of Component '{component}' ({_line(connector)})"
    variable = variables.get(name)
    causality = _KIND_CAUSALITY.get(kind)
    declared, unit = _value_type(connector)
    real = _real_type(model)

    def fits(v: ModelVariable) -> bool:
        """What this connector could name instead and pass every check here."""
        fmu_unit = unit_of(model, v)
        return (
            v.causality == causality
            and v.type == real
            and not v.dimensions
            and (unit is None or fmu_unit is None or fmu_unit[0] == unit)
        )

    if variable is None or causality is None or variable.causality != causality:
        fitting = sorted(n for n, v in variables.items() if fits(v))
        raise UserInputError(
            path,
            field=label,
            found=name
            if variable is None
            else f"kind {kind}, but {name} is {_an(variable.causality)} of the FMU",
            expected=f"{_an(causality)} of {model.modelName}"
            + (f" with unit {unit!r}" if unit else "")
            + ": "
            + (", ".join(fitting) or "(none)")
            if causality
            else f"kind one of {', '.join(_KIND_CAUSALITY)}",
        )
    if (declared not in (None, "Real")) or variable.type != real or variable.dimensions:
        raise UserInputError(
            path,
            field=label,
            found=f"type {declared or '(not declared)'} on a {variable.type}"
            + (" array" if variable.dimensions else " variable"),
            expected=f"a scalar Real connector on a {real} variable (the master exchanges "
            "64-bit floating-point values only)",
        )
    fmu_unit = unit_of(model, variable)
    if unit is not None and fmu_unit is not None and fmu_unit[0] != unit:
        raise UserInputError(
            path,
            field=label,
            found=f"unit {unit!r}",
            expected=f"the unit of {model.modelName}'s {name}: {fmu_unit[0]!r}",
        )
    return name, unit


def _parameter_values(
    element: etree._Element,
    fmpy_component,
    label: str,
    fmu: tuple[ModelDescription, Path],
    variables: dict[str, ModelVariable],
    path: Path,
) -> dict[str, float]:
    """The Real values of a component's parameter bindings (``fmu``: its FMU's model
    description and file), by FMU variable name; a value's unit must be the FMU
    variable's (a unit on a variable without one is taken as given, as for a
    connector), and the value inside the variable's declared ``[min, max]`` (the FMU
    would clamp or refuse it)."""
    model, fmu_path = fmu
    values: dict[str, float] = {}
    bindings = element.findall("ssd:ParameterBindings/ssd:ParameterBinding", namespaces=ns)
    for binding, parsed in zip(bindings, fmpy_component.parameterBindings, strict=True):
        where = f"ParameterBinding of {label.split(' (')[0]} ({_line(binding)})"
        prefix = parsed.prefix or ""
        for parameter_set in parsed.parameterValues:
            for parameter in parameter_set.parameters:
                name = parameter.name
                variable = variables.get(name.removeprefix(prefix))
                if (
                    not name.startswith(prefix)
                    or variable is None
                    or variable.causality != "parameter"
                    or parameter.type != "Real"
                ):
                    fitting = sorted(n for n, v in variables.items() if v.causality == "parameter")
                    raise UserInputError(
                        path,
                        field=where,
                        found=f"{parameter.type} parameter {name!r}",
                        expected=f"a Real value of a parameter of {model.modelName}"
                        + (f" (prefixed {prefix!r})" if prefix else "")
                        + ": "
                        + ", ".join(fitting),
                    )
                fmu_unit = unit_of(model, variable)
                if parameter.unit and fmu_unit is not None and fmu_unit[0] != parameter.unit:
                    raise UserInputError(
                        path,
                        field=where,
                        found=f"{name} = {parameter.value} in unit {parameter.unit!r}",
                        expected=f"the unit of {model.modelName}'s {variable.name}: "
                        f"{fmu_unit[0]!r} (a bound value is passed to the FMU as written, "
                        "not converted)",
                    )
                value = float(parameter.value)
                if not math.isfinite(value):
                    raise UserInputError(
                        path,
                        field=where,
                        found=f"{name} = {parameter.value}",
                        expected="a finite number",
                    )
                low, high = declared_range(variable, fmu_path, str(path), where)
                if not low <= value <= high:
                    raise UserInputError(
                        path,
                        field=where,
                        found=f"{name} = {parameter.value}, beyond {variable.name}'s declared "
                        f"min {low:g} and max {high:g} in {fmu_path.name}",
                        expected="a value inside the FMU's [min, max] (the FMU would clamp or "
                        "refuse it)",
                    )
                values[variable.name] = value
    return values


def _connection(
    element: etree._Element, fmpy_connection, components: dict[str, Component], path: Path
) -> Connection:
    start = (fmpy_connection.startElement, fmpy_connection.startConnector)
    end = (fmpy_connection.endElement, fmpy_connection.endConnector)
    label = f"Connection {'.'.join(start)} -> {'.'.join(end)} ({_line(element)})"
    ends = {}
    for (component, connector), side, causality in (
        (start, "start", "output"),
        (end, "end", "input"),
    ):
        if component not in components:
            raise UserInputError(
                path,
                field=label,
                found=f"{side}Element {component!r}",
                expected="a component of the system: " + ", ".join(components),
            )
        c = components[component]
        variable = c.variables[connector] if connector in c.connectors else None
        if variable is None or variable.causality != causality:
            fitting = [n for n in c.connectors if c.variables[n].causality == causality]
            raise UserInputError(
                path,
                field=label,
                found=f"{side}Connector {connector!r}"
                + ("" if variable is None else f" (a {variable.causality})"),
                expected=f"an {causality} connector of {c.element}: "
                + (", ".join(fitting) or "(none declared)"),
            )
        ends[side] = c.unit(connector)
    factor, offset = 1.0, 0.0
    transformations = [t for t in element if etree.QName(t).namespace == SSC]
    for transformation in transformations:
        if etree.QName(transformation).localname != "LinearTransformation":
            raise UserInputError(
                path,
                field=label,
                found=etree.QName(transformation).localname,
                expected="no transformation, or a LinearTransformation (Real connectors only)",
            )
        factor = float(transformation.get("factor", 1.0))
        offset = float(transformation.get("offset", 0.0))
    suppressed = element.get("suppressUnitConversion", "false") in ("true", "1")
    if not (suppressed and transformations) and not same_unit(ends["start"], ends["end"]):
        names = [u[0] if u else "none" for u in (ends["start"], ends["end"])]
        unitless = [".".join(e) for e, u in ((start, ends["start"]), (end, ends["end"])) if not u]
        implied = (
            f"; a unit that an FMU leaves out is implied only where the SSD declares it on "
            f"the connector (<ssc:Real unit=...> in the Connector of {', '.join(unitless)})"
            if unitless
            else ""
        )
        raise UserInputError(
            path,
            field=label,
            found=f"units {names[0]!r} and {names[1]!r}",
            expected="the same unit at both ends (the master converts no units; a "
            'LinearTransformation with suppressUnitConversion="true" takes them as given'
            f"){implied}",
        )
    return Connection(start=start, end=end, factor=factor, offset=offset, element=label)


def read_system_structure(path: Path, source: str) -> SystemStructure:
    """Read and check the ``.ssd`` or ``.ssp`` at ``path``, named by the plant file
    ``source``; errors name ``path`` and the SSD element. Close the result when done."""
    root, base, extracted = _parse(path, source)
    try:
        system = root.find("ssd:System", namespaces=ns)
        _refuse_unsupported(system, path, archive=extracted is not None)
        try:
            parsed = handle_system(system, filename=str(path))
        except Exception as exc:  # an .ssv that FMPy cannot read or validate
            raise UserInputError(
                path, expected="readable parameter files (.ssv)", detail=str(exc)
            ) from None
        elements = system.findall("ssd:Elements/ssd:Component", namespaces=ns)
        components: dict[str, Component] = {}
        for element, fmpy_component in zip(elements, parsed.elements, strict=True):
            components[fmpy_component.name] = _component(
                element, fmpy_component, base, path, archive=extracted is not None
            )
        connection_elements = system.findall("ssd:Connections/ssd:Connection", namespaces=ns)
        connections = tuple(
            _connection(element, c, components, path)
            for element, c in zip(connection_elements, parsed.connections, strict=True)
        )
        driven: dict[tuple[str, str], Connection] = {}
        for connection in connections:
            if connection.end in driven:
                raise UserInputError(
                    path,
                    field=connection.element,
                    found=f"a second connection into {'.'.join(connection.end)}",
                    expected=f"one connection per input ({driven[connection.end].element} "
                    "drives it already)",
                )
            driven[connection.end] = connection
    except BaseException:
        if extracted is not None:
            shutil.rmtree(extracted, ignore_errors=True)
        raise
    return SystemStructure(
        source=path,
        name=root.get("name"),
        components=components,
        connections=connections,
        extracted=extracted,
    )
