"""The import structure of ``benchmark`` and ``agents``.

(a) Every module imports on its own, in a fresh process (no module works only because
another one happened to be imported first), and ``import benchmark.errors`` stays
light: it loads none of the heavy third-party packages. To keep this to seconds, each
process is forked from a driver that has already imported the third-party packages
(their import is most of the time) but no project module.

(b) The static import graph, read from the source with :mod:`ast` (imports inside
functions and under ``if TYPE_CHECKING:`` included), has no cycle between modules and
none between packages. Package nodes: each subpackage of ``benchmark`` (``benchmark.plants``,
``benchmark.run``, ...), the ``agents`` package, and each module directly in ``benchmark/``;
``__main__`` modules are entry points that nothing imports and are left out of the
package graph. (``benchmark.plants.bundle`` finds the plant folders with ``importlib``
at run time: that is not a static import and is not in the graph.)
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("benchmark", "agents")
HEAVY = ("gymnasium", "pydantic", "torch", "numpy", "scipy", "pandas", "cvxpy", "mujoco", "fmpy")


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    """Every module of the two packages by dotted name."""
    return {
        _module_name(p): p
        for package in PACKAGES
        for p in sorted((ROOT / package).rglob("*.py"))
        if "__pycache__" not in p.parts
    }


MODULES = modules()


PRELOADED = (*HEAVY, "yaml", "tqdm", "matplotlib", "PIL")
"""Third-party packages the import driver loads before it forks (their import time is
most of a module's, and none of them imports a project module)."""

DRIVER = r"""
import contextlib, importlib, io, json, os, sys, traceback
for package in sys.argv[2:]:
    importlib.import_module(package)
preloaded = [m for m in sys.modules if m.split(".")[0] in ("benchmark", "agents")]
if preloaded:
    sys.exit(f"a third-party import loaded project modules: {preloaded}")
failures = {}
for name in json.loads(sys.argv[1]):
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # a child in which no project module has been imported yet
        os.close(read)
        sys.argv = [name, "--help"]  # an entry point (__main__) prints its help and exits
        code = 0
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                importlib.import_module(name)
        except SystemExit as exc:
            code = 0 if exc.code in (0, None) else 1
        except BaseException:
            os.write(write, traceback.format_exc().encode()[-4000:])
            code = 1
        os._exit(code)
    os.close(write)
    with os.fdopen(read, "rb") as pipe:
        message = pipe.read().decode(errors="replace").strip()
    _, status = os.waitpid(pid, 0)
    if status != 0:
        failures[name] = message.splitlines()[-1] if message else f"wait status {status}"
print(json.dumps(failures))
"""


def test_every_module_imports_on_its_own() -> None:
    """Each module is imported in a fresh child process (forked from a driver that has
    loaded only the third-party packages), so no module relies on another project
    module having been imported before it."""
    names = sorted(MODULES)
    out = subprocess.run(
        [sys.executable, "-c", DRIVER, json.dumps(names), *PRELOADED],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    failures = json.loads(out.stdout.strip().splitlines()[-1])
    assert not failures, failures


def test_importing_the_errors_loads_no_heavy_package() -> None:
    code = (
        "import json, sys\n"
        "import benchmark.errors\n"
        f"print(json.dumps(sorted(m for m in {HEAVY!r} if m in sys.modules)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    )
    assert json.loads(out.stdout) == []


def _imported(tree: ast.AST, module: str, is_package: bool) -> set[str]:
    """Dotted names this module's source imports (absolute, relative ones resolved)."""
    out: set[str] = set()
    package = module if is_package else module.rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                target = f"{base}.{node.module}" if node.module else base
            else:
                target = node.module or ""
            out.add(target)
            # ``from package import module`` imports the module
            out.update(f"{target}.{alias.name}" for alias in node.names)
    return out


def module_graph() -> dict[str, set[str]]:
    """Module -> the project modules it imports (a submodule import also runs its
    packages' ``__init__``, which is not an edge: importing ``a.b`` is an edge to ``a.b``)."""
    graph = {}
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        targets = _imported(tree, name, path.name == "__init__.py")
        graph[name] = {t for t in targets if t in MODULES and t != name}
    return graph


def package_of(module: str) -> str:
    """The package-graph node of a module: ``benchmark.<sub>`` for a subpackage's
    modules, the module itself for one directly in ``benchmark/``, ``agents`` for the
    agents."""
    parts = module.split(".")
    if parts[0] == "agents":
        return "agents"
    if len(parts) >= 2 and (ROOT / parts[0] / parts[1]).is_dir():
        return ".".join(parts[:2])
    return module


def package_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """The module graph contracted to package nodes (:func:`package_of`), entry points
    (``__main__``) left out."""
    out: dict[str, set[str]] = {}
    for module, targets in graph.items():
        if module.endswith("__main__"):
            continue
        node = package_of(module)
        out.setdefault(node, set())
        out[node].update(package_of(t) for t in targets if package_of(t) != node)
    return out


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle of ``graph`` as a list of nodes (first == last), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt) :], nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_find_cycle_finds_a_cycle() -> None:
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


@pytest.mark.parametrize("level", ["module", "package"])
def test_no_import_cycle(level: str) -> None:
    graph = module_graph()
    if level == "package":
        graph = package_graph(graph)
    cycle = find_cycle(graph)
    if cycle:
        print(f"{level} import cycle: {' -> '.join(cycle)}")
    assert cycle is None, " -> ".join(cycle)
