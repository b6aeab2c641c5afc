"""The harness's C sources, compiled at first use into shared libraries.

A source ``<name>.c`` is compiled with the system's C compiler (``$CC``, else ``cc``)
into ``<cache>/phydrl-bench/<name>-<hash of the source>.so`` (``$XDG_CACHE_HOME``, else
``~/.cache``), where later processes find it; a changed source is a new file. The
compiler is the one ``make setup`` builds the FMUs with: without it (or where the build
fails) :func:`load_library` raises :class:`CompilerMissing` naming the reason.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

CFLAGS = ("-O2", "-ffp-contract=off", "-shared", "-fPIC")
"""No fused multiply-adds: the libraries' doubles are those of the same sums in NumPy."""


class CompilerMissing(OSError):
    """A C source of the harness cannot be compiled (no compiler, or the build failed)."""


def cache_dir() -> Path:
    """The folder of the compiled libraries (module docstring)."""
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "phydrl-bench"


def _build(source: Path, target: Path) -> None:
    """Compile ``source`` into the shared library ``target`` (atomically: a process that
    loads ``target`` never sees half a file)."""
    compiler = os.environ.get("CC") or "cc"
    if shutil.which(compiler) is None:
        raise CompilerMissing(f"no C compiler {compiler!r} on PATH to build {source.name}")
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, partial = tempfile.mkstemp(dir=target.parent, prefix=target.stem, suffix=".tmp")
    os.close(fd)
    try:
        command = [compiler, *CFLAGS, str(source), "-o", partial, "-lm"]
        result = subprocess.run(command, capture_output=True, text=True, check=False)
        if result.returncode != 0:
            raise CompilerMissing(f"{' '.join(command)} failed: {result.stderr.strip()}")
        os.replace(partial, target)
    finally:
        if os.path.exists(partial):
            os.unlink(partial)


def load_library(source: Path) -> ctypes.CDLL:
    """The shared library of ``source``, built at the first call for this source's
    contents (module docstring)."""
    digest = hashlib.sha256(source.read_bytes()).hexdigest()[:16]
    target = cache_dir() / f"{source.stem}-{digest}.so"
    if not target.is_file():
        _build(source, target)
    return ctypes.CDLL(str(target))
