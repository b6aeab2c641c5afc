"""A zoo FMU (``fmus/<model>/``) built from its sources into a test's folder and driven
through FMPy's FMI 3.0 or 2.0 co-simulation API by variable name, for the tests that check
it against its header's equations."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

REPO = Path(__file__).resolve().parents[1]


def build(model: str, out: Path, *options: str) -> Path:
    """``fmus/build_fmu.py model *options --out out`` (``--fmi 2`` for FMI 2.0); ``out``."""
    command = [sys.executable, str(REPO / "fmus" / "build_fmu.py"), model, *options]
    subprocess.run([*command, "--out", str(out)], check=True, capture_output=True)
    return out


def both_builds(model: str, folder: Path) -> dict[str, Path]:
    """``model``'s FMI 3.0 and FMI 2.0 builds in ``folder``, by FMI major version."""
    return {
        "3": build(model, folder / f"{model}.fmu"),
        "2": build(model, folder / f"{model}_fmi2.fmu", "--fmi", "2"),
    }


class Slave:
    """An FMI 3.0 or 2.0 co-simulation instance of a build, with named access.

    Args:
        path: the ``.fmu``.
        unzipped: a folder to extract it into.
        state_names: the outputs :meth:`state` reads, in order.
        input_names: the inputs :meth:`period` sets (those not given to 0).
        period: seconds per :meth:`period`.
    """

    def __init__(
        self,
        path: Path,
        unzipped: Path,
        state_names: tuple[str, ...],
        input_names: tuple[str, ...],
        period: float,
    ) -> None:
        md = fmpy.read_model_description(str(path))
        self.fmi3 = md.fmiVersion == "3.0"
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.state_names, self.input_names, self.step_size = state_names, input_names, period
        kind = FMU3Slave if self.fmi3 else FMU2Slave
        self.fmu = kind(
            guid=md.guid,
            unzipDirectory=fmpy.extract(str(path), str(unzipped)),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=md.coSimulation.modelIdentifier,
        )
        self.fmu.instantiate()
        self.t = 0.0

    def set(self, values: dict[str, float]) -> None:
        refs, numbers = [self.vr[n] for n in values], list(values.values())
        (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)(refs, numbers)

    def get(self, *names: str) -> np.ndarray:
        refs = [self.vr[n] for n in names]
        return np.array((self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal)(refs))

    def start(self, values: dict[str, float]) -> None:
        """Reset, set ``values`` and initialise at time 0."""
        self.fmu.reset()
        self.set(values)
        if self.fmi3:
            self.fmu.enterInitializationMode(startTime=0.0)
        else:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def state(self) -> np.ndarray:
        return self.get(*self.state_names)

    def period(self, inputs: dict[str, float], periods: int = 1) -> np.ndarray:
        """Hold ``inputs`` (the others at 0) over ``periods`` periods; the state after."""
        self.set({name: inputs.get(name, 0.0) for name in self.input_names})
        for _ in range(periods):
            self.fmu.doStep(self.t, self.step_size)
            self.t += self.step_size
        return self.state()


def fixtures(model: str, state_names: tuple[str, ...], input_names: tuple[str, ...], period: float):
    """A test module's fixtures of ``model``: ``builds`` (its FMI 3.0 and 2.0 builds, once
    per module) and ``slave`` (a fresh :class:`Slave` of each build, freed after the test).
    Assign both at module level: ``builds, slave = fixtures(...)``."""

    @pytest.fixture(scope="module")
    def builds(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
        return both_builds(model, tmp_path_factory.mktemp(f"{model}_builds"))

    @pytest.fixture(params=["3", "2"], ids=["fmi3", "fmi2"])
    def slave(request, builds, tmp_path):
        instance = Slave(
            builds[request.param], tmp_path / "unzipped", state_names, input_names, period
        )
        yield instance
        instance.fmu.freeInstance()

    return builds, slave


def assert_valid_build(path: Path, version: str) -> None:
    """``path`` is an FMI ``version``.0 build that ``fmpy validate`` passes clean."""
    assert fmpy.read_model_description(str(path)).fmiVersion == f"{version}.0"
    assert validate_fmu(str(path)) == []
