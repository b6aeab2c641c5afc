"""The steering-lag FMU (fmus/steering_lag), FMI 3.0 and 2.0 builds, against SciPy's
integration of ``tau d delta / dt = u - delta``, period by period, and ``fmpy validate``."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from tests.test_ssp_crosscheck import Slave

REPO = Path(__file__).resolve().parents[1]
PERIOD, TAU, START = 0.05, 0.07, 0.03


@pytest.fixture(scope="module", params=["3", "2"], ids=["fmi3", "fmi2"])
def fmu_path(request, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("fmu") / f"steering_lag_fmi{request.param}.fmu"
    build = [sys.executable, str(REPO / "fmus" / "build_fmu.py"), "steering_lag"]
    subprocess.run([*build, "--fmi", request.param, "--out", str(out)], check=True)
    return out


def test_the_fmu_validates(fmu_path):
    assert validate_fmu(str(fmu_path)) == []


def test_the_fmu_is_scipys_integration_over_300_periods(fmu_path, tmp_path):
    lag = Slave(fmu_path, tmp_path / "unzipped", "lag")
    lag.set({"time_constant": TAU, "angle0": START})
    lag.initialise()
    commands = np.random.default_rng(5).uniform(-0.1, 0.1, size=300)
    angle = START
    try:
        for k, u in enumerate(commands):
            lag.set({"command": u})
            lag.fmu.doStep(k * PERIOD, PERIOD)
            solved = solve_ivp(
                lambda t, d, u=u: (u - d) / TAU, (0.0, PERIOD), [angle], rtol=1e-12, atol=1e-14
            )
            angle = float(solved.y[0, -1])
            assert lag.get(["angle"])[0] == pytest.approx(angle, abs=1e-9)
    finally:
        lag.close()
