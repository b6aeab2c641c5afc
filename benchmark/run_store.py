"""The results store: one folder per run, written so that nothing is ever half-written.

Layout of ``results/<scenario>/<run-id>/``::

    manifest.json          git commit, package versions, resolved scenario, seeds, command,
                           fingerprint (benchmark.run.fingerprint), executor and its CPUs,
                           agents' options, the plant knowledge of each agent that uses it
    design.json            the safety design every agent of the run shares
    cells/<key>.parquet    per-episode metrics of one agent × seed (all checkpoints)
    cells/<key>.npz        kept evaluation trajectories of that cell
    cells/<key>.agent      the trained agent, as its ``save`` wrote it (``load`` reads it)
    cells/<key>.json       the cell's summary; written last, it marks the cell finished
    failed/<key>.json      a cell that failed: its key and error (removed once it finishes)
    table.md / .tex / .csv the tables (rebuilt from the cells by `make tables`)
    plots/*.png, *.pdf     the figures

Every file is written to a temporary name in the same folder and renamed into place
(:func:`atomic_write`), so a run killed at any moment (even by ``kill -9``) leaves only
complete files; a restarted run skips the cells whose summary exists. One run at a time
uses a folder: it holds ``.run.lock`` locked (:meth:`RunStore.in_use`), and a second run
into the same folder is refused, naming the first.
"""

from __future__ import annotations

import fcntl
import io
import json
import os
import platform
import secrets
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from benchmark.errors import UserInputError
from benchmark.safety.design import SafetyDesign

PACKAGES = ("numpy", "torch", "fmpy", "mujoco", "cvxpy", "clarabel", "gymnasium", "pandas", "ray")


STORE_FOLDERS = ("cells", "failed", "plots", "videos", "certificates")
LOCK_NAME = ".run.lock"
"""The file of a run folder that the run using it holds locked (:meth:`RunStore.in_use`)."""
"""The subfolders of a run folder that its files are written to (``videos``: the GIFs)."""


def _is_temporary(path: Path) -> bool:
    """Whether ``path`` is a file named as :func:`atomic_write` names its temporaries."""
    return path.name.startswith(".") and path.name.endswith(".tmp") and path.is_file()


def _new_temporary(path: Path) -> Path:
    """A new empty file ``.<name>.<random>.tmp`` beside ``path``, with the mode the umask
    gives a new file (as ``path`` would get; ``mkstemp`` would make it 0600)."""
    while True:
        tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except FileExistsError:
            continue
        return tmp


def atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    """Call ``write(tmp)`` on a temporary path beside ``path``, then rename it over ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _new_temporary(path)
    try:
        write(tmp)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    atomic_write(path, lambda tmp: tmp.write_text(text))


def write_json(path: Path, data: Any) -> None:
    """Write ``data`` as indented, key-sorted JSON to ``path`` atomically."""
    write_text(path, json.dumps(data, indent=2, sort_keys=True, default=_json_default) + "\n")


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"cannot store {type(value).__name__} in JSON")


def git_commit(root: Path) -> str | None:
    """The checked-out commit of ``root`` (with ``+dirty`` if it has changes), or None."""
    try:
        sha = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
    return sha + ("+dirty" if dirty else "")


def package_versions() -> dict[str, str | None]:
    """Python's version and those of the packages that decide results (None: absent)."""
    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


class RunStore:
    """One run's folder."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        self.cells = self.root / "cells"
        self.plots = self.root / "plots"
        self.failed = self.root / "failed"

    def write_manifest(
        self, resolved: dict, seeds: list[int], repo_root: Path, extra: dict
    ) -> None:
        """Write ``manifest.json``: the resolved scenario, seeds, command, git commit,
        package versions and platform, and ``extra`` (executor, fingerprint, ...)."""
        write_json(
            self.root / "manifest.json",
            {
                "scenario": resolved,
                "seeds": seeds,
                "command": sys.argv,
                "git_commit": git_commit(repo_root),
                "packages": package_versions(),
                "platform": platform.platform(),
                **extra,
            },
        )

    def manifest(self) -> dict:
        """The run's ``manifest.json``."""
        return json.loads((self.root / "manifest.json").read_text())

    def check_writable(self, source: str) -> None:
        """Raise a :class:`UserInputError` at ``source`` (the option that named the folder)
        unless this user can create the folder, or write into it where it exists. Nothing
        is left behind: the check makes and removes an empty folder."""
        existing = self.root
        while not os.path.lexists(existing) and existing != existing.parent:
            existing = existing.parent
        expected = "a folder this user can create or write"
        if not existing.is_dir():
            where = "is a file" if existing == self.root else f"is below the file {existing}"
            raise UserInputError(source, found=f"{self.root} ({where})", expected=expected)
        try:
            os.rmdir(tempfile.mkdtemp(prefix=".write-check-", dir=existing))
        except OSError as exc:
            raise UserInputError(
                source, found=f"{self.root} ({exc.strerror}: {existing})", expected=expected
            ) from None

    def existing_manifest(self, source: str) -> dict | None:
        """The manifest of the run this folder already holds, or None for a new run (no
        folder yet, or an empty one but for the store's temporary files).

        Raises:
            UserInputError: at ``source`` (the option that named the folder) if the folder
                holds other files without being a run folder, or at the manifest if that
                does not read as one.
        """
        path = self.root / "manifest.json"
        if not self.root.is_dir():
            return None
        if path.is_file():
            try:
                return json.loads(path.read_text())
            except (OSError, ValueError) as exc:
                raise UserInputError(path, found=str(exc), expected="a run's manifest") from None
        others = sorted(
            p.name for p in self.root.iterdir() if not _is_temporary(p) and p.name != LOCK_NAME
        )
        if others:
            raise UserInputError(
                source,
                found=f"{self.root}: a folder of other files ({', '.join(others[:3])}"
                f"{', ...' if len(others) > 3 else ''}) without manifest.json",
                expected="a new or empty folder, or a run folder of this scenario",
            )
        return None

    def write_design(self, design: SafetyDesign) -> None:
        """Store the safety design every agent of the run shares (``design.json``)."""
        write_json(self.root / "design.json", design.to_json())

    def design(self) -> SafetyDesign:
        """The run's safety design, as :meth:`write_design` stored it."""
        return SafetyDesign.from_json(json.loads((self.root / "design.json").read_text()))

    def write_failure(self, key: str, error: str) -> None:
        """Record that cell ``key`` failed with ``error`` (``failed/<key>.json``)."""
        write_json(self.failed / f"{key}.json", {"key": key, "error": error})

    def clear_failure(self, key: str) -> None:
        """Forget a recorded failure of cell ``key`` (it has since finished)."""
        (self.failed / f"{key}.json").unlink(missing_ok=True)

    def failures(self) -> dict[str, str]:
        """The recorded failures, cell key -> error."""
        records = [json.loads(p.read_text()) for p in sorted(self.failed.glob("*.json"))]
        return {r["key"]: r["error"] for r in records}

    @contextmanager
    def in_use(self, source: str) -> Iterator[Callable[[], None]]:
        """Hold the run folder for one run while the block runs: an exclusive lock on
        :data:`LOCK_NAME` inside it (``flock``; the system releases it when the process
        ends, however it ends). The block calls what it is given once its checks have
        passed, which writes the holder (pid, host, start) into the lock file for anyone
        refused; a run refused before that leaves the folder as it was: a folder the
        block made is removed again, and a lock file it made where no run's manifest
        is.

        Raises:
            UserInputError: at ``source`` (the option that named the folder) if another
                run holds it.
        """
        created = not self.root.exists()
        self.root.mkdir(parents=True, exist_ok=True)
        lock = self.root / LOCK_NAME
        made_lock = not lock.exists()
        handle = lock.open("a+")

        def announce() -> None:
            handle.seek(0)
            handle.truncate()
            started = time.strftime("%Y-%m-%d %H:%M:%S %Z")
            handle.write(f"pid {os.getpid()} on {socket.gethostname()} since {started}\n")
            handle.flush()

        try:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.seek(0)
                holder = handle.read().strip() or "another process"
                raise UserInputError(
                    source,
                    found=f"{self.root} in use by the run of {holder}",
                    expected="one run at a time in a run folder (wait for that run to end, "
                    "or give another --run-dir)",
                ) from None
            yield announce
        finally:
            handle.close()
            if made_lock and not (self.root / "manifest.json").exists():
                lock.unlink(missing_ok=True)
            if created and not any(self.root.iterdir()):
                self.root.rmdir()

    def remove_interrupted_writes(self) -> list[Path]:
        """Delete the temporary files (:func:`atomic_write`) a killed run left behind, in
        the folders the store writes to (not below them); returns them. Only one run may
        use a run folder at a time (:meth:`in_use`)."""
        folders = [self.root, *(self.root / name for name in STORE_FOLDERS)]
        stale = [p for f in folders if f.is_dir() for p in f.iterdir() if _is_temporary(p)]
        for path in stale:
            path.unlink(missing_ok=True)
        return stale

    def finished(self) -> set[str]:
        """Keys of the cells whose summary exists (their data files came first)."""
        return {p.stem for p in self.cells.glob("*.json")} if self.cells.is_dir() else set()

    def write_cell(
        self, key: str, rows: list[dict], trajectories: list[dict], meta: dict, agent_state: bytes
    ) -> None:
        """Store one cell: data first, summary last (the summary marks it finished)."""
        atomic_write(self.cells / f"{key}.agent", lambda tmp: tmp.write_bytes(agent_state))
        frame = pd.DataFrame(rows)
        atomic_write(self.cells / f"{key}.parquet", lambda tmp: frame.to_parquet(tmp, index=False))
        arrays: dict[str, np.ndarray] = {}
        for i, traj in enumerate(trajectories):
            prefix = f"{i}__{traj['episode']}__{traj['condition']}"
            arrays[f"{prefix}__errors"] = traj["errors"]
            arrays[f"{prefix}__actions"] = traj["actions"]

        def save_npz(tmp: Path) -> None:
            buffer = io.BytesIO()
            np.savez_compressed(buffer, **arrays)
            tmp.write_bytes(buffer.getvalue())

        atomic_write(self.cells / f"{key}.npz", save_npz)
        write_json(self.cells / f"{key}.json", meta)

    def cell_meta(self) -> list[dict]:
        """The summaries of the finished cells, by key."""
        return [json.loads(p.read_text()) for p in sorted(self.cells.glob("*.json"))]

    def episodes(self) -> pd.DataFrame:
        """Every stored episode of the run (finished cells only)."""
        frames = [pd.read_parquet(self.cells / f"{key}.parquet") for key in sorted(self.finished())]
        return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()

    def trajectories(self) -> list[dict]:
        """Kept trajectories: ``{"cell", "condition", "episode", "errors", "actions"}``, with
        ``cell`` the cell's key (``<agent>__seed<k>``), ``errors`` ``(T+1, n)`` (the true
        errors) and ``actions`` ``(T, m)``: the agent's commands as it gave them, before the
        plant's clipping to its action bounds and before the action variations (latency,
        noise)."""
        out = []
        for key in sorted(self.finished()):
            path = self.cells / f"{key}.npz"
            if not path.is_file():
                continue
            with np.load(path) as data:
                for name in data.files:
                    if not name.endswith("__errors"):
                        continue
                    _, episode, condition = name.removesuffix("__errors").split("__", 2)
                    out.append(
                        {
                            "cell": key,
                            "condition": condition,
                            "episode": int(episode),
                            "errors": data[name],
                            "actions": data[name.replace("__errors", "__actions")],
                        }
                    )
        return out
