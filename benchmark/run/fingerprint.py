"""A run's fingerprint: a hash of everything that decides its results, part by part.

A run folder holds the cells of one fingerprint. Its parts:

* ``scenario``: the resolved scenario (the file's content with the chosen budget
  applied), without its ``description``, which decides nothing;
* ``plant_file``: the plant file's content, as parsed (comments do not count);
* ``fmu``: the FMU's bytes (an FMU plant), or for an SSP plant the system structure and
  every component FMU's bytes; ``None`` for another simulator;
* ``harness_version``: ``benchmark.__version__``;
* ``harness_sources``: the harness's files that decide numbers: every ``.py``, ``.xml``
  and ``.c`` (the FMU batch's compiled stepping loop) file of the ``benchmark`` package
  (plant files are the part above) except those that only find files, check inputs,
  orchestrate, store, present or measure (:data:`NOT_NUMERIC`). Not the git commit: it
  changes with every unrelated commit, and misses uncommitted edits;
* ``agents``: by label, each agent's ``version`` class attribute (a str or int) where
  its class declares one, else its source: the file of the module that defines the class
  and the files of the modules it imports, directly or through each other, absolutely or
  relatively: those of the ``agents`` package, and those of every other module outside
  the standard library, site-packages and ``benchmark`` (a plug-in's own helper modules);
  for a wrapper (a class with ``agent_specs``), also every file of the ``agents``
  package and the sources of the agents its options name (:func:`_wrapped_agent_files`).

The default run folder's name ends in the short hash of all parts, so the same command
on the same files maps to the same folder; a run into a folder made with other parts is
refused, naming what changed (:meth:`Fingerprint.changes_from`).
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.util
import inspect
import json
import site
import sysconfig
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import agents
import benchmark
from agents.registry import resolve_agent_class
from benchmark.config_file import read_yaml
from benchmark.errors import UserInputError
from benchmark.run.scenario import Scenario

BENCHMARK_DIR = Path(benchmark.__file__).resolve().parent
AGENTS_DIR = Path(agents.__file__).resolve().parent
SOURCE_SUFFIXES = (".py", ".xml", ".c")
NOT_NUMERIC = (
    "__main__.py",
    "cli.py",
    "catalog.py",
    "errors.py",
    "perf",
    "report/aggregation.py",
    "report/certificates.py",
    "report/comparison_statistics.py",
    "report/comparison_tables.py",
    "report/comparisons.py",
    "report/formats.py",
    "report/latex.py",
    "report/legacy.py",
    "report/manifest.py",
    "report/markdown.py",
    "report/notes.py",
    "run_store.py",
    "report/run_tables.py",
    "report/selection.py",
    "report/tables.py",
    "report/plots.py",
    "report/results_page.py",
    "report/safe_region.py",
    "report/seeds_to_decide.py",
    "run/checks.py",
    "run/fingerprint.py",
    "run/ray_executor.py",
    "run/runner.py",
    "run/video.py",
)
"""Files and folders of ``benchmark/`` left out of ``harness_sources``: a change to them
cannot change a cell's numbers (tables and plots are rebuilt from the stored cells)."""


PART_NAMES = {"plant_file": "plant file", "fmu": "FMU", "harness_sources": "harness sources"}


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _hash_json(value: Any) -> str:
    return _sha256(json.dumps(value, sort_keys=True).encode())


def _hash_files(files: list[Path]) -> str:
    """The hash of the files' contents, each named by its path below the repository (or
    by its name, outside it), so that a moved checkout keeps its fingerprints."""
    root = BENCHMARK_DIR.parent
    return _hash_json(
        {
            (p.relative_to(root) if p.is_relative_to(root) else Path(p.name)).as_posix(): (
                _sha256(p.read_bytes())
            )
            for p in files
        }
    )


def harness_source_files() -> list[Path]:
    """The files of ``harness_sources``, sorted."""
    files = []
    for path in sorted(BENCHMARK_DIR.rglob("*")):
        relative = path.relative_to(BENCHMARK_DIR).as_posix()
        left_out = any(relative == n or relative.startswith(n + "/") for n in NOT_NUMERIC)
        if path.is_file() and path.suffix in SOURCE_SUFFIXES and not left_out:
            files.append(path)
    return files


@functools.cache
def _installed_dirs() -> tuple[Path, ...]:
    """The folders of the standard library and of installed packages (site-packages)."""
    paths = sysconfig.get_paths()
    dirs = {paths[key] for key in ("stdlib", "platstdlib", "purelib", "platlib")}
    dirs |= {*site.getsitepackages(), site.getusersitepackages()}
    return tuple(Path(d).resolve() for d in dirs)


def _followed(path: Path) -> bool:
    """Whether an imported module's file is part of an agent's source: a file of the
    ``agents`` package, or of any module outside the standard library, site-packages
    and ``benchmark`` (whose files are ``harness_sources``)."""
    if path.is_relative_to(AGENTS_DIR):
        return True
    return not any(path.is_relative_to(d) for d in (BENCHMARK_DIR, *_installed_dirs()))


def _module_files(base: Path) -> list[Path]:
    """The file of the module at ``base`` (a path without suffix): ``base.py``, or a
    package's ``base/__init__.py``."""
    return [p for p in (base.with_suffix(".py"), base / "__init__.py") if p.is_file()]


def _roots(top: str) -> list[Path]:
    """Where the top-level module ``top`` lives, found as an import finds it (nothing
    is imported): a package's folders, or a module's file without its suffix."""
    try:
        spec = importlib.util.find_spec(top)
    except (ImportError, ValueError):  # a module without a spec, such as __main__
        return []
    if spec is None:
        return []
    if spec.submodule_search_locations:
        return [Path(d) for d in spec.submodule_search_locations]
    return [Path(spec.origin).with_suffix("")] if spec.origin else []


def _modules_imported(path: Path) -> list[Path]:
    """The files of the modules that the Python file ``path`` imports, absolutely or
    relatively (``import a.b``, ``from a import b``, ``from .b import c``), where
    :func:`_followed`."""
    found: list[Path] = []
    for node in ast.walk(ast.parse(path.read_bytes(), filename=str(path))):
        if isinstance(node, ast.Import):
            names = [alias.name.split(".") for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            module = node.module.split(".") if node.module else []
            names = [module, *([*module, alias.name] for alias in node.names)]
        else:
            continue
        if isinstance(node, ast.ImportFrom) and node.level > 0:
            package = path.parents[node.level - 1]
            bases = [package.joinpath(*parts) for parts in names]
        else:
            bases = [
                root.joinpath(*parts[1:]) for parts in names if parts for root in _roots(parts[0])
            ]
        found += [f.resolve() for base in bases for f in _module_files(base)]
    return [f for f in found if _followed(f)]


def agent_source_files(cls: type) -> list[Path]:
    """The file defining ``cls`` and the files of the modules it imports, transitively,
    that are :func:`_followed` (the ``agents`` package's, a plug-in's own), sorted.

    Raises:
        TypeError: ``cls`` is not defined in a Python file.
    """
    start = inspect.getsourcefile(cls)
    if start is None:
        raise TypeError(f"{cls.__qualname__} is not defined in a Python file")
    seen: set[Path] = set()
    todo = [Path(start).resolve()]
    while todo:
        path = todo.pop()
        if path not in seen:
            seen.add(path)
            todo += _modules_imported(path)
    return sorted(seen)


def _wrapped_agent_files(options: Any) -> list[Path]:
    """The files that decide a wrapper agent's inner agents (``simplex``, ``cbf_filter``),
    which its options choose rather than its imports: every file of the ``agents``
    package (a default inner agent, such as simplex's ``lmi`` fallback, is named nowhere
    in the scenario) and the sources of any agent named in the options, a plug-in
    included, at any depth."""
    files = list(Path(agents.__file__).parent.glob("*.py"))
    todo = [options]
    while todo:
        value = todo.pop()
        if isinstance(value, dict):
            if isinstance(value.get("agent"), str):
                files += agent_source_files(resolve_agent_class(value["agent"]))
            todo += list(value.values())
        elif isinstance(value, list):
            todo += value
    return files


def _agent_part(cls: type, scenario: Scenario, index: int) -> str:
    version = getattr(cls, "version", None)
    if isinstance(version, str | int) and not isinstance(version, bool):
        return f"version {version}"
    try:
        files = agent_source_files(cls)
        if getattr(cls, "agent_specs", None):
            files = sorted(
                set(files) | set(_wrapped_agent_files(scenario.file.agents[index].options))
            )
    except (TypeError, OSError) as exc:
        raise UserInputError(
            scenario.source,
            field=f"agents.{index}.agent",
            found=scenario.file.agents[index].agent,
            expected="a class defined in a Python file, or with a `version` class attribute",
            detail=str(exc),
        ) from None
    return _hash_files(files)


def _flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    """``{"a.b.0": leaf}`` for the leaves of nested dicts and lists."""
    if isinstance(value, dict):
        items = value.items()
    elif isinstance(value, list):
        items = enumerate(value)
    else:
        return {prefix: value}
    out: dict[str, Any] = {}
    for key, item in items:
        out |= _flatten(item, f"{prefix}.{key}" if prefix else str(key))
    return out or {prefix: value}


def scenario_part(scenario: Scenario) -> dict[str, Any]:
    """The resolved scenario as the ``scenario`` part hashes it (no ``description``, and
    no ``evaluation.certify``: certificates are made from the finished cells and change
    none of them, so asking for them neither invalidates nor forks a run)."""
    part = {k: v for k, v in scenario.resolved().items() if k != "description"}
    part["evaluation"] = {k: v for k, v in part["evaluation"].items() if k != "certify"}
    return part


@dataclass(frozen=True)
class Fingerprint:
    """The hashed parts of a run (see the module docstring) and the scenario they hash."""

    parts: dict[str, Any]
    scenario: dict[str, Any]

    @property
    def digest(self) -> str:
        """The hash of all parts (hex)."""
        return _hash_json(self.parts)

    @property
    def short(self) -> str:
        """The first 10 hex digits of :attr:`digest`: the default run folder's suffix."""
        return self.digest[:10]

    def to_json(self) -> dict[str, Any]:
        """What the manifest stores under ``fingerprint``."""
        return {"digest": self.digest, "parts": self.parts}

    def changes_from(self, manifest: dict[str, Any]) -> list[str]:
        """What differs between this fingerprint and the one in a stored ``manifest``
        (empty if none): the parts, and for the scenario its changed fields."""
        stored = manifest.get("fingerprint")
        if not isinstance(stored, dict) or "parts" not in stored:
            return ["the run was made by an older harness whose fingerprint does not say what"]
        old, new = _flatten(stored["parts"]), _flatten(self.parts)
        changed = sorted(k for k in old.keys() | new.keys() if old.get(k) != new.get(k))
        out = []
        for key in changed:
            if key == "scenario":
                before = _flatten(manifest.get("scenario", {}))
                after = _flatten(self.scenario)
                fields = [
                    f"{f} ({before.get(f, 'absent')!r} -> {after.get(f, 'absent')!r})"
                    for f in sorted(before.keys() | after.keys())
                    if before.get(f) != after.get(f) and f != "description"
                ]
                more = [f"and {len(fields) - 8} more"] if len(fields) > 8 else []
                out.append("scenario fields " + ", ".join(fields[:8] + more or ["(not stored)"]))
            elif key.startswith("agents."):
                if key in old and key in new:  # an added or removed agent is a scenario field
                    out.append(f"agent {key.removeprefix('agents.')!r} source")
            elif key == "harness_version":
                out.append(f"harness version ({old.get(key)} -> {new.get(key)})")
            else:
                out.append(PART_NAMES.get(key, key))
        return out


def _simulator_hash(kind: str, path: Path | None) -> str | None:
    """The hash of the simulator's files: the FMU's bytes; for an SSP plant the ``.ssd``
    (or ``.ssp`` archive) and every component FMU it names, so that a rebuilt component
    is a change; None for another simulator."""
    if path is None:
        return None
    if kind != "ssp":
        return _sha256(path.read_bytes())
    from benchmark.plants.ssd import read_system_structure

    system = read_system_structure(path, str(path))
    try:
        files = {"ssd": _sha256(path.read_bytes())} | {
            name: _sha256(component.fmu_path.read_bytes())
            for name, component in system.components.items()
        }
    finally:
        system.close()
    return _hash_json(files)


def fingerprint_of(scenario: Scenario) -> Fingerprint:
    """The fingerprint of a run of ``scenario`` with the files as they are now."""
    plant = scenario.plant
    fmu = plant.spec.fmu_path
    agents = {
        entry.name: _agent_part(resolve_agent_class(entry.agent), scenario, i)
        for i, entry in enumerate(scenario.file.agents)
    }
    resolved = scenario_part(scenario)
    parts = {
        "scenario": _hash_json(resolved),
        "plant_file": _hash_json(read_yaml(plant.source)),
        "fmu": _simulator_hash(plant.spec.kind, fmu),
        "harness_version": benchmark.__version__,
        "harness_sources": _hash_files(harness_source_files()),
        "agents": agents,
    }
    return Fingerprint(parts=parts, scenario=resolved)
