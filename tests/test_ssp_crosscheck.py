"""Our SSP master (:mod:`benchmark.plants.composite`) against masters that share none of
its code, on two bundled systems: ``cartpole_motor`` (a DC motor driving the cart-pole; the
motor's force responds directly to its inputs, a loop through the cart's velocity) and
``vehicle_steering_lag`` (the lane-keeping vehicle behind a first-order steering lag; a
chain without feedthrough).

The independent masters, and the order each uses:

* **OpenModelica's OMSimulator** (PyPI ``omsimulator``), where it is importable: its only
  PyPI release is a source distribution whose build downloads the binaries from
  build.openmodelica.org, so it installs only with that site reachable; the test is skipped
  otherwise, with that reason. Its weakly coupled system steps every FMU and then updates
  the inputs (a Jacobi scheme, by its source: not run here), so it is held to agree with
  one of our two masters.
* **FMPy's SSP master** (:func:`fmpy.ssp.simulation.simulate_ssp`), an independent
  implementation: FMI 1.0 and 2.0 components only, an ``.ssp`` archive only, a fixed step;
  Jacobi (every component steps with the values its connectors held, the connections are
  copied after all steps), connectors starting at 0, the SSD's own parameter bindings not
  applied (a ``parameter_set`` is), and system inputs reaching a component one step late
  (each connection, the one from the system's input too, is copied after the step). And
  in FMPy 0.3.32 an input connector that no connection drives is wired to the source of
  the input connector before it (``fmpy.ssp.ssd.get_connections`` keeps the last match
  when it finds none): the cart-pole's disturbance inputs would receive the motor's force.
  So the systems are run here from their FMI 2.0 builds, packed with an SSD that declares
  no undriven input (the disturbances stay at their start value 0) and adds a system
  input for the action, the action handed over one communication step early, the SSD's
  values and the start given as its parameter set, and from starts whose connected outputs
  are 0 (what its connectors start at).
* **a minimal master written here** (:func:`minimal_master`): the SSD read with lxml alone,
  the FMUs through FMPy's low-level ``FMU3Slave`` / ``FMU2Slave``, each component's outputs
  read after its step; Gauss–Seidel in a sweep order written out here, or Jacobi.

Tolerances. The same master order on the same FMU code does the same floating-point
operations in the same order: the trajectories agree to 1e-12 (they are bitwise equal
here). Our Gauss–Seidel against a Jacobi master differs by the one-communication-step
delay on the connections Gauss–Seidel evaluates fresh (the cart-pole sees the motor's
force, the vehicle the road-wheel angle, ``h`` later): an O(h) difference over a fixed
horizon. Over the first :data:`COMPARED_PERIODS` periods (the cart-pole, driven by random
voltages, is chaotic beyond), the largest difference of each state as a share of that
state's range is checked to halve (ratio 2 ± 0.5) when the communication step halves, and
to stay within ``gs_jacobi_bound`` of :data:`SYSTEMS`, a little above the share measured
at the bundled step (cart-pole with motor 0.196, on x_dot; vehicle 0.257, on the lateral
velocity: commands that jump every period, delayed by half a period, move the response
that much).
"""

from __future__ import annotations

import importlib.util
import zipfile
from dataclasses import dataclass, replace
from pathlib import Path
from types import SimpleNamespace

import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.ssp.simulation import simulate_ssp
from lxml import etree

from benchmark.plants.plant_file import load_plant_definition, open_plant

REPO = Path(__file__).resolve().parents[1]
BUILD = REPO / "fmus" / "build"
NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
SAME_ORDER_ATOL = 1e-12
"""The same master order, the same FMU code: the same operations (module docstring)."""
PERIODS = 150
COMPARED_PERIODS = 30
"""The horizon of the Gauss–Seidel against Jacobi bound (module docstring)."""


@dataclass(frozen=True)
class System:
    """One bundled composite plant and what the checks drive it with.

    Attributes:
        plant: the bundled plant's name.
        sweep: the Gauss–Seidel order, written out (not taken from our master).
        action_range: the commands drawn, uniform, one per control period.
        start: the initial state; its connected outputs are 0 (FMPy's connectors start
            there).
        gs_jacobi_bound: the largest |Gauss–Seidel − Jacobi| difference of a state, as
            a share of its range, allowed at the bundled communication step (module
            docstring).
    """

    plant: str
    sweep: tuple[str, ...]
    action_range: tuple[float, float]
    start: tuple[float, ...]
    gs_jacobi_bound: float

    @property
    def folder(self) -> Path:
        return REPO / "benchmark" / "plants" / self.plant

    @property
    def ssd(self) -> Path:
        return self.folder / f"{self.plant}.ssd"


SYSTEMS = {
    "cartpole_motor": System(
        plant="cartpole_motor",
        sweep=("motor", "cartpole"),
        action_range=(-15.0, 15.0),
        start=(0.1, 0.0, -0.15, 0.1),
        gs_jacobi_bound=0.25,
    ),
    "vehicle_steering_lag": System(
        plant="vehicle_steering_lag",
        sweep=("actuator", "vehicle"),
        action_range=(-0.1, 0.1),
        start=(0.3, 0.02, 0.1, -0.02, 0.0),
        gs_jacobi_bound=0.3,
    ),
}


def actions(system: System) -> np.ndarray:
    """``(PERIODS, 1)`` seeded commands, the first 0 (FMPy's input starts at 0)."""
    drawn = np.random.default_rng(31).uniform(*system.action_range, size=(PERIODS, 1))
    drawn[0] = 0.0
    return drawn


def our_master(system: System, master: str, substeps: int = 2) -> np.ndarray:
    """Our composite's states ``(PERIODS, n)`` after each control period."""
    spec = load_plant_definition(system.plant).spec
    options = {"master": master, "communication_step": spec.control_period / substeps}
    plant = open_plant(replace(spec, options=options))
    try:
        plant.reset(np.array(system.start))
        return np.array([plant.step(a).copy() for a in actions(system)])
    finally:
        plant.close()


class Slave:
    """One FMU instance through FMPy's low-level FMI 3.0 or 2.0 class, its variables set
    and read by name."""

    def __init__(self, fmu: Path, folder: Path, name: str) -> None:
        md = fmpy.read_model_description(str(fmu))
        self.fmi3 = md.fmiVersion == "3.0"
        self.refs = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = (FMU3Slave if self.fmi3 else FMU2Slave)(
            guid=md.guid,
            unzipDirectory=fmpy.extract(str(fmu), str(folder)),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate()
        if not self.fmi3:
            self.fmu.setupExperiment(startTime=0.0)

    def set(self, values: dict[str, float]) -> None:
        refs = [self.refs[name] for name in values]
        setter = self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal
        setter(refs, [float(v) for v in values.values()])

    def get(self, names: list[str]) -> list[float]:
        getter = self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal
        return list(getter([self.refs[name] for name in names]))

    def initialise(self) -> None:
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def read_ssd(path: Path) -> tuple[dict[str, tuple[Path, dict[str, float]]], list[tuple]]:
    """The SSD's components ``name -> (FMU, parameter values)`` and its connections
    ``(start component, output, end component, input)``, by lxml alone."""
    root = etree.parse(str(path)).getroot()
    components = {}
    for element in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS):
        values = {
            p.get("name"): float(p.find("ssv:Real", NS).get("value"))
            for p in element.iterfind(".//ssv:Parameter", NS)
        }
        components[element.get("name")] = ((path.parent / element.get("source")).resolve(), values)
    connections = []
    for c in root.iterfind("ssd:System/ssd:Connections/ssd:Connection", NS):
        assert c.find("ssc:LinearTransformation", NS) is None, "not implemented here"
        connections.append(
            (
                c.get("startElement"),
                c.get("startConnector"),
                c.get("endElement"),
                c.get("endConnector"),
            )
        )
    return components, connections


def minimal_master(system: System, jacobi: bool, tmp: Path, substeps: int = 2) -> np.ndarray:
    """The states ``(PERIODS, n)`` after each control period, by this module's master."""
    spec = load_plant_definition(system.plant).spec
    h = spec.control_period / substeps
    components, connections = read_ssd(system.ssd)
    slaves = {name: Slave(fmu, tmp / name, name) for name, (fmu, _) in components.items()}
    try:
        for name, (_, values) in components.items():
            slaves[name].set(values)
        for qualified, value in zip(spec.initial_state_names, system.start, strict=True):
            component, variable = qualified.split(".")
            slaves[component].set({variable: value})
        for slave in slaves.values():
            slave.initialise()
        outputs = {(c, o): None for c, o, _, _ in connections}
        outputs |= {tuple(n.split(".")): None for n in spec.state_names}

        def read(component: str) -> None:
            names = [o for c, o in outputs if c == component]
            outputs.update(
                zip([(component, o) for o in names], slaves[component].get(names), strict=True)
            )

        for component in slaves:
            read(component)
        (action_component, action_input), t, trajectory = spec.action_names[0].split("."), 0.0, []
        for action in actions(system):
            slaves[action_component].set({action_input: action[0]})
            for _ in range(substeps):
                held = dict(outputs)  # Jacobi: every input from the values at t
                for component in system.sweep:
                    source = held if jacobi else outputs
                    inputs = {i: source[a, o] for a, o, e, i in connections if e == component}
                    slaves[component].set(inputs)
                    slaves[component].fmu.doStep(t, h)
                    read(component)
                t += h
            trajectory.append([outputs[tuple(n.split("."))] for n in spec.state_names])
    finally:
        for slave in slaves.values():
            slave.close()
    return np.array(trajectory)


def fmi2_ssp(system: System, path: Path) -> tuple[Path, str]:
    """The system as FMPy's master runs it (module docstring): an ``.ssp`` of the FMI 2.0
    builds and an SSD with a system input ``command`` wired to the action; return the
    archive and the action's system connector."""
    tree = etree.parse(str(system.ssd))
    spec = load_plant_definition(system.plant).spec
    members = {}
    for element in tree.iterfind("ssd:System/ssd:Elements/ssd:Component", NS):
        fmu = Path(element.get("source")).name.replace(".fmu", "_fmi2.fmu")
        members[f"resources/{fmu}"] = BUILD / fmu
        element.set("source", f"resources/{fmu}")
    component, connector = spec.action_names[0].split(".")
    driven = {(component, connector)} | {
        (c.get("endElement"), c.get("endConnector"))
        for c in tree.iterfind("ssd:System/ssd:Connections/ssd:Connection", NS)
    }
    for element in tree.iterfind("ssd:System/ssd:Elements/ssd:Component", NS):
        for c in element.iterfind("ssd:Connectors/ssd:Connector[@kind='input']", NS):
            if (element.get("name"), c.get("name")) not in driven:
                c.getparent().remove(c)  # the disturbances: FMPy would wire them (docstring)
    sys_element = tree.find("ssd:System", NS)
    connectors = etree.Element(f"{{{NS['ssd']}}}Connectors")
    etree.SubElement(connectors, f"{{{NS['ssd']}}}Connector", name="command", kind="input")
    sys_element.insert(0, connectors)
    etree.SubElement(
        sys_element.find("ssd:Connections", NS),
        f"{{{NS['ssd']}}}Connection",
        startConnector="command",
        endElement=component,
        endConnector=connector,
    )
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("SystemStructure.ssd", etree.tostring(tree, xml_declaration=True))
        for name, source in members.items():
            archive.write(source, name)
    return path, "command"


def fmpy_master(system: System, tmp: Path) -> np.ndarray:
    """The states ``(PERIODS, n)`` after each control period, by FMPy's ``simulate_ssp``
    at the bundled communication step (two per period)."""
    spec = load_plant_definition(system.plant).spec
    h = spec.control_period / 2
    ssp, command = fmi2_ssp(system, tmp / "system.ssp")
    components, _ = read_ssd(system.ssd)
    values = [
        SimpleNamespace(name=f"{name}.{p}", value=v)
        for name, (_, bound) in components.items()
        for p, v in bound.items()
    ]
    values += [
        SimpleNamespace(name=n, value=v)
        for n, v in zip(spec.initial_state_names, system.start, strict=True)
    ]
    commands = actions(system)[:, 0]

    def early(t: float) -> float:
        """The command of the step after the one starting at ``t`` (it arrives a step
        late); past the last period, the last."""
        return float(commands[min(int(round(t / h)) + 1, 2 * PERIODS - 1) // 2])

    rows = simulate_ssp(
        str(ssp),
        stop_time=(2 * PERIODS - 0.5) * h,
        step_size=h,
        parameter_set=SimpleNamespace(parameters=values),
        input={command: early},
    )
    assert len(rows) == 2 * PERIODS
    return np.stack([rows[name][1::2] for name in spec.state_names], axis=1)


@pytest.mark.parametrize("name", SYSTEMS)
@pytest.mark.parametrize("master", ["gauss_seidel", "jacobi"])
def test_our_master_is_the_minimal_master_of_the_same_order(name, master, tmp_path):
    system = SYSTEMS[name]
    ours = our_master(system, master)
    theirs = minimal_master(system, jacobi=master == "jacobi", tmp=tmp_path)
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=SAME_ORDER_ATOL)
    assert np.ptp(ours, axis=0).min() > 1e-3, "the trajectory should move every state"


@pytest.mark.parametrize("name", SYSTEMS)
def test_our_jacobi_master_is_fmpys_ssp_master(name, tmp_path):
    system = SYSTEMS[name]
    np.testing.assert_allclose(
        our_master(system, "jacobi"), fmpy_master(system, tmp_path), rtol=0, atol=SAME_ORDER_ATOL
    )


def relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    """The largest difference of a state over the first :data:`COMPARED_PERIODS` periods,
    as a share of that state's range in ``a``."""
    a, b = a[:COMPARED_PERIODS], b[:COMPARED_PERIODS]
    return float((np.abs(a - b).max(axis=0) / np.ptp(a, axis=0)).max())


@pytest.mark.parametrize("name", SYSTEMS)
def test_gauss_seidel_differs_from_fmpys_jacobi_master_by_first_order_in_the_step(name, tmp_path):
    system = SYSTEMS[name]
    at_h = relative_difference(our_master(system, "gauss_seidel"), fmpy_master(system, tmp_path))
    at_half = relative_difference(
        our_master(system, "gauss_seidel", substeps=4), our_master(system, "jacobi", substeps=4)
    )
    assert 0.01 < at_h <= system.gs_jacobi_bound
    assert at_h / at_half == pytest.approx(2.0, abs=0.5)


def omsimulator_master(system: System, tmp: Path) -> np.ndarray:
    """The states ``(PERIODS, n)`` after each control period, by OMSimulator's scripting
    API on the FMI 2.0 archive of :func:`fmi2_ssp`, at the bundled communication step."""
    from OMSimulator import OMSimulator

    spec = load_plant_definition(system.plant).spec
    h = spec.control_period / 2
    ssp, command = fmi2_ssp(system, tmp / "system.ssp")
    oms = OMSimulator()
    oms.setTempDirectory(str(tmp / "oms"))
    model, status = oms.importFile(str(ssp))
    assert status == oms.status_ok
    root = f"{model}.{system.plant}"
    oms.setResultFile(model, "")
    oms.setFixedStepSize(root, h)
    oms.setStopTime(model, PERIODS * spec.control_period)
    oms.instantiate(model)
    for qualified, value in zip(spec.initial_state_names, system.start, strict=True):
        oms.setReal(f"{root}.{qualified}", value)
    oms.initialize(model)
    trajectory = []
    for k, action in enumerate(actions(system)):
        oms.setReal(f"{root}.{command}", float(action[0]))
        oms.stepUntil(model, (k + 1) * spec.control_period)
        trajectory.append([oms.getReal(f"{root}.{n}")[0] for n in spec.state_names])
    oms.terminate(model)
    oms.delete(model)
    return np.array(trajectory)


@pytest.mark.skipif(
    importlib.util.find_spec("OMSimulator") is None,
    reason="OMSimulator is not installed: PyPI has only source distributions of omsimulator "
    "(32 releases), whose build downloads the binaries from build.openmodelica.org",
)
@pytest.mark.parametrize("name", SYSTEMS)
def test_omsimulator_agrees_with_one_of_our_masters(name, tmp_path):
    system = SYSTEMS[name]
    theirs = omsimulator_master(system, tmp_path)
    worst = {m: np.abs(our_master(system, m) - theirs).max() for m in ("gauss_seidel", "jacobi")}
    assert min(worst.values()) <= 1e-9, worst
