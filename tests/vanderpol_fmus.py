"""Van der Pol FMUs written the ways third-party FMUs are (``tests/fmi3_vanderpol/``): the
C model compiled with gcc into FMI 3.0 co-simulation FMUs, one per variant, and plant
files over them.

Variants (``vanderpol.c``'s compile flags): ``correct`` (start parameters applied, RK4
substeps that divide every step), ``ignores_x1_start`` (``x1_start`` stored, never
applied), ``fixed_step`` (``fixedInternalStepSize = 0.01``, steps of 0.01 s whatever the
communication step), ``state_start`` (no start parameters: the states themselves,
``initial="exact"``, are set before initialisation).

The linearisation at the origin, for the expected values: ``x0' = x1``, ``x1' = mu (1 −
x0²) x1 − x0 + u`` has the Jacobian ``[[0, 1], [−1, mu]]`` and input column ``[0, 1]``;
one period ``h`` with the input held is ``expm([[J, b], [0, 0]] h)`` (:func:`exact_map`).
"""

from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import yaml
from scipy.linalg import expm

SOURCE = Path(__file__).resolve().parent / "fmi3_vanderpol" / "vanderpol.c"
HEADERS = Path(fmpy.__file__).parent / "c-code"  # FMPy's copy of the standard headers
IDENTIFIER = "VanDerPol"
TOKEN = "{8d6f0f43-0c35-4c8e-9d0e-3b9c1f2a7e55}"
MU = 1.0
FIXED_STEP = 0.01  # s, the fixed_step variant's internal step

VARIANTS: dict[str, list[str]] = {
    "correct": [],
    "ignores_x1_start": ["-DIGNORE_X1_START"],
    "fixed_step": [f"-DFIXED_STEP={FIXED_STEP!r}"],
    "state_start": ["-DSTATE_START"],
}


def model_description(variant: str) -> str:
    """The FMI 3.0 model description of ``variant``."""
    fixed = f' fixedInternalStepSize="{FIXED_STEP!r}"' if variant == "fixed_step" else ""
    if variant == "state_start":
        states = (
            '<Float64 name="x0" valueReference="1" causality="output" variability="continuous"'
            ' initial="exact" start="2"/>\n'
            '<Float64 name="x1" valueReference="2" causality="output" variability="continuous"'
            ' initial="exact" start="0"/>\n'
        )
        starts, unknowns = "", ""
    else:
        states = (
            '<Float64 name="x0" valueReference="1" causality="output" variability="continuous"'
            ' initial="calculated"/>\n'
            '<Float64 name="x1" valueReference="2" causality="output" variability="continuous"'
            ' initial="calculated"/>\n'
        )
        starts = (
            '<Float64 name="x0_start" valueReference="5" causality="parameter"'
            ' variability="fixed" start="2"/>\n'
            '<Float64 name="x1_start" valueReference="6" causality="parameter"'
            ' variability="fixed" start="0"/>\n'
        )
        unknowns = (
            '<InitialUnknown valueReference="1" dependencies="5"/>\n'
            '<InitialUnknown valueReference="2" dependencies="6"/>\n'
        )
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<fmiModelDescription fmiVersion="3.0" modelName="VanDerPol" instantiationToken="{TOKEN}"'
        f' description="Van der Pol oscillator with a force input ({variant})">\n'
        f'<CoSimulation modelIdentifier="{IDENTIFIER}"'
        f' canHandleVariableCommunicationStepSize="true"{fixed}/>\n'
        "<ModelVariables>\n"
        '<Float64 name="time" valueReference="0" causality="independent"'
        ' variability="continuous"/>\n'
        f"{states}"
        '<Float64 name="u" valueReference="3" causality="input" variability="continuous"'
        ' start="0"/>\n'
        f'<Float64 name="mu" valueReference="4" causality="parameter" variability="fixed"'
        f' start="{MU!r}"/>\n'
        f"{starts}"
        "</ModelVariables>\n"
        "<ModelStructure>\n"
        '<Output valueReference="1"/>\n<Output valueReference="2"/>\n'
        f"{unknowns}"
        "</ModelStructure>\n"
        "</fmiModelDescription>\n"
    )


def build(variant: str, folder: Path) -> Path:
    """Compile and zip ``variant`` into ``folder/<variant>.fmu``."""
    build_dir = folder / variant
    library = build_dir / "binaries" / fmpy.platform_tuple / (IDENTIFIER + ".so")
    library.parent.mkdir(parents=True)
    command = ["gcc", "-std=c99", "-O2", "-shared", "-fPIC", "-Wall", "-Wextra"]
    command += ["-Wno-unused-parameter", f"-I{HEADERS}", *VARIANTS[variant]]
    command += [str(SOURCE), "-o", str(library), "-lm"]
    result = subprocess.run(command, capture_output=True, text=True)
    assert result.returncode == 0 and not result.stderr, result.stderr
    path = folder / f"{variant}.fmu"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as fmu:
        fmu.writestr("modelDescription.xml", model_description(variant))
        fmu.write(library, library.relative_to(build_dir).as_posix())
    return path


def build_all(folder: Path) -> dict[str, Path]:
    """Every variant, by name."""
    return {variant: build(variant, folder) for variant in VARIANTS}


def plant_data(fmu: Path, control_period: float = 0.05) -> dict:
    """A plant file (as a mapping) over a Van der Pol FMU with start parameters, stabilised
    at the origin by a finite-difference design."""
    return {
        "version": 1,
        "name": "vanderpol",
        "description": "Van der Pol oscillator with a force input",
        "knowledge": "generic",
        "plant": {
            "type": "fmu",
            "fmu": str(fmu),
            "control_period": control_period,
            "state": {"x0": [-10.0, 10.0], "x1": [-10.0, 10.0]},
            "action": {"u": [-20.0, 20.0]},
            "initial_state": ["x0_start", "x1_start"],
            "parameters": {"mu": [0.0, 3.0]},
        },
        "task": {
            "safety_box": {"x0": 2.0, "x1": 3.0},
            "reset": {"x0": [-0.5, 0.5], "x1": [-0.5, 0.5]},
            "episode_steps": 100,
        },
        "design": {
            "linear_model": "finite_difference",
            "alpha": 0.9,
            "box": {"x0": 2.0, "x1": 3.0},
        },
    }


def write_plant(folder: Path, data: dict, name: str = "plant.yaml") -> Path:
    path = folder / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def exact_map(h: float, mu: float = MU) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of one period ``h`` of the linearisation at the origin (module docstring)."""
    generator = np.zeros((3, 3))
    generator[:2, :2] = [[0.0, 1.0], [-1.0, mu]]
    generator[1, 2] = 1.0
    step = expm(generator * h)
    return step[:2, :2], step[:2, 2:]
