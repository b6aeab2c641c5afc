"""Where scenario and plant files live, and how a name finds its file.

Scenarios are ``scenarios/<name>.yaml`` in the repository; a bundled plant's file is
``benchmark/plants/<name>/plant.yaml``. ``PHYDRL_BENCH_SCENARIOS`` (a ``:``-separated
list of folders) adds folders of a user's own scenarios, with their plant files as
``<folder>/plants/<name>.yaml``. A name found in two folders (a user's ``cartpole``
beside the bundled one) is refused, never resolved silently to one of them: a bundled
scenario's ``plant: cartpole`` would otherwise run the user's plant. A path to an
existing file is used as it is.

Results: a run writes to ``--run-dir``, else below :func:`results_dir`.
"""

from __future__ import annotations

import os
from pathlib import Path

from benchmark.errors import UserInputError

REPO_ROOT = Path(__file__).resolve().parent.parent
SCENARIO_DIR = REPO_ROOT / "scenarios"
PLANTS_PACKAGE_DIR = REPO_ROOT / "benchmark" / "plants"
RESULTS_ENV = "PHYDRL_BENCH_RESULTS"


def results_dir() -> Path:
    """Where run folders go unless ``--run-dir`` names one: ``$PHYDRL_BENCH_RESULTS``,
    else ``results`` in the current directory (absolute)."""
    return Path(os.environ.get(RESULTS_ENV) or "results").absolute()


def scenario_dirs() -> list[Path]:
    """Folders searched for scenario files, user folders first."""
    extra = [Path(p) for p in os.environ.get("PHYDRL_BENCH_SCENARIOS", "").split(":") if p]
    return [*extra, SCENARIO_DIR]


def _find(
    name_or_path: str | Path, folders: list[Path], what: str, file_name: str | None = None
) -> Path:
    """``<folder>/<name>.yaml`` in the one folder that has it, or with ``file_name``,
    ``<folder>/<name>/<file_name>``; a :class:`UserInputError` where none or several do."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.is_file():
        if path.is_file():
            return path.resolve()
        raise UserInputError(path, found="no such file", expected=f"an existing {what} file")
    found = []
    for folder in folders:
        candidate = folder / f"{name_or_path}.yaml"
        if file_name is not None and folder == PLANTS_PACKAGE_DIR:
            candidate = folder / str(name_or_path) / file_name
        if candidate.is_file():
            found.append(candidate)
    if len(found) > 1:
        raise UserInputError(
            what,
            found=str(name_or_path),
            expected=f"a {what} name found in one folder only, or the path of its file "
            f"(both {' and '.join(str(p) for p in found)} hold it)",
        )
    if found:
        return found[0]
    known = sorted({p.stem for f in folders if f.is_dir() for p in f.glob("*.yaml")})
    if file_name is not None:
        known += sorted(p.parent.name for p in PLANTS_PACKAGE_DIR.glob(f"*/{file_name}"))
    raise UserInputError(
        what, found=str(name_or_path), expected=f"one of {', '.join(known) or '(none)'} or a path"
    )


def find_scenario_file(name_or_path: str | Path) -> Path:
    """The scenario file for a name (``"wet_road"``) or a path."""
    return _find(name_or_path, scenario_dirs(), "scenario")


def find_plant_file(name_or_path: str | Path) -> Path:
    """The plant file for a name (``"cartpole"``) or a path."""
    user_folders = [d / "plants" for d in scenario_dirs() if d != SCENARIO_DIR]
    return _find(name_or_path, [*user_folders, PLANTS_PACKAGE_DIR], "plant", "plant.yaml")


def list_scenario_files() -> list[Path]:
    """Every scenario file, user folders first: a name in two folders is listed twice
    (and naming it is refused, :func:`find_scenario_file`)."""
    return [path for folder in scenario_dirs() for path in sorted(folder.glob("*.yaml"))]
