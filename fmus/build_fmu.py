"""Build a co-simulation FMU from the C sources in fmus/<model>/ and fmus/common/.

    python fmus/build_fmu.py cartpole --out fmus/build/cartpole.fmu
    python fmus/build_fmu.py cartpole --fmi 2 --out fmus/build/cartpole_fmi2.fmu

The model folder holds the model's C source and its model descriptions: modelDescription.xml
(FMI 3.0) with buildDescription.xml, and optionally modelDescription_fmi2.xml (FMI 2.0).
fmus/common/ holds the part every model shares (fmu.h: the model's side; fmu.c: the instance;
fmi3_cosimulation.c, fmi2_cosimulation.c: the FMI APIs). The source files are those the
build description names (FMI 3.0: buildDescription.xml's SourceFile; FMI 2.0: the model
description's CoSimulation/SourceFiles/File), each taken from the model folder or else from
fmus/common/. The standard FMI headers come from FMPy's copy (fmpy/c-code). The script
compiles the sources with gcc (or $CC) into binaries/<platform>/<modelIdentifier>.<ext> and
zips the model description, the binary and the sources (with the headers, so that sources/
builds on its own) into the .fmu, written atomically.
"""

from __future__ import annotations

import argparse
import os
import platform
import shlex
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

FMUS_DIR = Path(__file__).resolve().parent
COMMON_DIR = FMUS_DIR / "common"
CFLAGS = ["-std=c99", "-O2", "-shared", "-fPIC", "-fvisibility=hidden"]
WARNINGS = ["-Wall", "-Wextra", "-Wno-unused-parameter"]
MODEL_DESCRIPTIONS = {"3": "modelDescription.xml", "2": "modelDescription_fmi2.xml"}

# (platform.system(), platform.machine()) -> (FMI 3.0 platform tuple, FMI 2.0 platform folder
# or None where FMI 2.0 names none, shared library extension)
PLATFORMS = {
    ("Linux", "x86_64"): ("x86_64-linux", "linux64", ".so"),
    ("Linux", "aarch64"): ("aarch64-linux", None, ".so"),
    ("Linux", "arm64"): ("aarch64-linux", None, ".so"),
    ("Darwin", "x86_64"): ("x86_64-darwin", "darwin64", ".dylib"),
    ("Darwin", "arm64"): ("aarch64-darwin", None, ".dylib"),
}


def platform_binary(fmi: str) -> tuple[str, str]:
    """Return the platform folder (FMI ``fmi``: "3" or "2") and library extension of this
    machine."""
    key = (platform.system(), platform.machine())
    fmi3_tuple, fmi2_folder, extension = PLATFORMS.get(key, (None, None, None))
    folder = fmi3_tuple if fmi == "3" else fmi2_folder
    if folder is None:
        supported = ", ".join(
            f"{s}/{m}" for (s, m), p in PLATFORMS.items() if p[0 if fmi == "3" else 1]
        )
        sys.exit(
            f"build_fmu: FMI {fmi}.0 names no platform folder for {key[0]}/{key[1]} "
            f"(supported: {supported})"
        )
    return folder, extension


def model_identifier(model_description: Path) -> str:
    """Read CoSimulation/@modelIdentifier from a model description."""
    co_simulation = ET.parse(model_description).getroot().find("CoSimulation")
    if co_simulation is None or not co_simulation.get("modelIdentifier"):
        sys.exit(f"build_fmu: {model_description} has no CoSimulation/@modelIdentifier")
    return co_simulation.get("modelIdentifier")


def source_files(model_dir: Path, fmi: str) -> list[Path]:
    """The C sources the build description names, each from model_dir or else fmus/common/."""
    if fmi == "3":
        description = model_dir / "buildDescription.xml"
        elements = ET.parse(description).getroot().iter("SourceFile")
    else:
        description = model_dir / MODEL_DESCRIPTIONS["2"]
        elements = ET.parse(description).getroot().iterfind("CoSimulation/SourceFiles/File")
    names = [element.get("name") for element in elements]
    if not names:
        sys.exit(f"build_fmu: {description} names no source file")
    sources = []
    for name in names:
        found = [d / name for d in (model_dir, COMMON_DIR) if (d / name).is_file()]
        if not found:
            sys.exit(
                f"build_fmu: {name} (named by {description}) is in neither "
                f"{model_dir} nor {COMMON_DIR}"
            )
        sources.append(found[0])
    return sources


def standard_headers(fmi: str) -> list[Path]:
    """The standard headers of FMI ``fmi`` ("3" or "2"), as FMPy ships them."""
    import fmpy

    folder = Path(fmpy.__file__).parent / "c-code"
    headers = sorted(folder.glob(f"fmi{fmi}*.h"))
    if not headers:
        sys.exit(f"build_fmu: no FMI {fmi}.0 headers in {folder}")
    return headers


def compile_library(sources: list[Path], include_dirs: list[Path], library: Path) -> None:
    """Compile the C sources into one shared library; exit with the compiler output on failure."""
    compiler = shlex.split(os.environ.get("CC", "gcc"))
    includes = [f"-I{d}" for d in include_dirs]
    command = [*compiler, *CFLAGS, *WARNINGS, *includes, *map(str, sources)]
    command += ["-o", str(library), "-lm"]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        sys.exit(f"build_fmu: compilation failed:\n{shlex.join(command)}\n{result.stderr}")
    if result.stderr:
        print(result.stderr, file=sys.stderr, end="")


ARCHIVE_TIME = (1980, 1, 1, 0, 0, 0)
"""Every archive entry's time stamp (the zip format's earliest): the archive's bytes then
depend on the files' contents alone, not on when they were written, so that rebuilding
unchanged sources gives the same FMU, and a run's fingerprint (which hashes the FMU) holds."""


def add_file(archive: zipfile.ZipFile, path: Path, name: str) -> None:
    """Add ``path``'s bytes to ``archive`` as ``name``, stamped :data:`ARCHIVE_TIME`, mode 644."""
    entry = zipfile.ZipInfo(name, date_time=ARCHIVE_TIME)
    entry.compress_type = zipfile.ZIP_DEFLATED
    entry.external_attr = 0o100644 << 16
    archive.writestr(entry, path.read_bytes())


def build_fmu(model_dir: Path, out: Path, fmi: str = "3") -> Path:
    """Compile and package the model in model_dir as an FMI ``fmi`` ("3" or "2") FMU into the
    file out; return out."""
    model_description = model_dir / MODEL_DESCRIPTIONS[fmi]
    if not model_description.is_file():
        sys.exit(f"build_fmu: no {model_description} (an FMI {fmi}.0 build needs it)")
    identifier = model_identifier(model_description)
    platform_folder, extension = platform_binary(fmi)
    sources = source_files(model_dir, fmi)
    standard = standard_headers(fmi)
    headers = [*sorted(COMMON_DIR.glob("*.h")), *standard]
    extra = [model_dir / "buildDescription.xml"] if fmi == "3" else []

    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as build_dir:
        library = Path(build_dir) / f"{identifier}{extension}"
        compile_library(sources, [COMMON_DIR, standard[0].parent], library)
        fd, partial = tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp")
        os.close(fd)
        try:
            with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as fmu:
                add_file(fmu, model_description, "modelDescription.xml")
                add_file(fmu, library, f"binaries/{platform_folder}/{library.name}")
                for path in [*extra, *sources, *headers]:
                    add_file(fmu, path, f"sources/{path.name}")
            os.replace(partial, out)
        finally:
            if os.path.exists(partial):
                os.remove(partial)
    return out


def main() -> None:
    models = sorted(p.name for p in FMUS_DIR.iterdir() if (p / "modelDescription.xml").is_file())
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", choices=models, help="model folder under fmus/")
    parser.add_argument("--fmi", choices=sorted(MODEL_DESCRIPTIONS), default="3")
    parser.add_argument("--out", type=Path, required=True, help="path of the .fmu to write")
    args = parser.parse_args()
    print(build_fmu(FMUS_DIR / args.model, args.out, args.fmi))


if __name__ == "__main__":
    main()
