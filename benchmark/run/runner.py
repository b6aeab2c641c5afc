"""The scenario runner: every agent × seed cell of a scenario, on an executor, resumable.

``run_scenario`` checks the executor options, the run folder (writable; new, empty, or
a run folder of the same fingerprint, :mod:`benchmark.run.fingerprint`) and, once, the
scenario (:func:`~benchmark.run.checks.preflight`: the safety design solved, the
parameter values tried on the simulator, the agents' options), writes the manifest,
skips the cells that a previous run of the same command finished, runs the rest on the
chosen executor with a progress bar, stores each cell as it lands, and finally builds
the tables and plots. The cells are given only what passed the checks: the scenario's
built variations and grid, the design.

Executors:

* ``local`` (default): worker processes, one per core (or ``workers``), each running one
  cell at a time with one torch thread, so workers do not fight over the cores; a worker
  that dies fails its own cell only, and is replaced (``workers == 1`` runs the cells in
  this process);
* ``ray``: each cell is one Ray task declaring ``ray_cpus_per_cell`` CPUs (default 1) or
  its agent's ``resources``, on a local instance or the cluster ``RAY_ADDRESS`` names,
  which is checked before any work (:mod:`benchmark.run.ray_executor`).

A cell that raises (a numerical failure in an agent, an infeasible start) is recorded as
failed with its error, counted in the tables and reported; it never ends the run.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import signal
from collections.abc import Callable
from contextlib import ExitStack, suppress
from dataclasses import dataclass
from functools import partial
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess
from pathlib import Path
from typing import Any

from tqdm import tqdm

from agents.registry import resolve_agent_class
from benchmark.catalog import REPO_ROOT, RESULTS_ENV, results_dir
from benchmark.errors import UserInputError
from benchmark.run.checks import Preflight, preflight
from benchmark.run.fingerprint import Fingerprint, fingerprint_of
from benchmark.run.scenario import Scenario
from benchmark.run.training import Cell, CellResult, cell_work, run_cell_or_error
from benchmark.run_store import RunStore
from benchmark.safety.design import SafetyDesign


@dataclass(frozen=True)
class RunSummary:
    """What a run did: its store, the cells it ran, skipped (finished before) and that
    failed (key -> error)."""

    store: RunStore
    ran: list[str]
    skipped: list[str]
    failed: dict[str, str]


def safety_box(scenario: Scenario) -> dict[str, float]:
    """Half-widths of the task's safety box by state, for the bounded states."""
    task, names = scenario.plant.task, scenario.plant.spec.state_names
    return {
        n: float(task.safety_high[i])
        for i, n in enumerate(names)
        if math.isfinite(task.safety_high[i])
    }


def agent_knowledge(scenario: Scenario, agent_options: dict[str, dict[str, Any]]) -> dict[str, str]:
    """The plant knowledge (the plant file's ``knowledge``) by label of each agent that
    uses it (``uses_knowledge``, itself or an agent its checked options name, such as a
    wrapper's inner agent): what the manifest records and the tables' notes name."""
    used: dict[str, str] = {}
    for entry in scenario.file.agents:
        todo: list[Any] = [{"agent": entry.agent, "options": agent_options[entry.name]}]
        while todo and entry.name not in used:
            value = todo.pop()
            if isinstance(value, dict):
                named = value.get("agent")
                if isinstance(named, str) and resolve_agent_class(named).uses_knowledge:
                    used[entry.name] = scenario.plant.spec.knowledge
                todo += list(value.values())
            elif isinstance(value, list):
                todo += value
    return used


def agent_exploration(
    scenario: Scenario, agent_options: dict[str, dict[str, Any]]
) -> dict[str, dict[str, Any] | None]:
    """How each agent explores in training, by label (:meth:`~agents.api.Agent.exploration`
    of its checked options; None: it does not): what the manifest records and the
    tables' notes state."""
    found = {
        entry.name: resolve_agent_class(entry.agent).exploration(agent_options[entry.name])
        for entry in scenario.file.agents
    }
    return {name: None if e is None else e.as_record() for name, e in found.items()}


def cells_of(scenario: Scenario) -> list[Cell]:
    """The scenario's cells: every seed × agent, seed by seed (agents in the file's
    order within a seed), so that a run stopped part way has every agent on its first
    seeds rather than some agents on all seeds and others on none."""
    return [
        Cell(agent_index=i, agent=entry, seed=seed)
        for seed in scenario.seeds
        for i, entry in enumerate(scenario.file.agents)
    ]


def default_run_dir(scenario: Scenario, fingerprint: Fingerprint) -> Path:
    """``<results>/<scenario>/<budget>-<fingerprint>`` below :func:`results_dir`: the same
    command on the same files maps to the same folder, which lets a restarted run resume."""
    return results_dir() / scenario.name / f"{scenario.budget_name}-{fingerprint.short}"


def check_resumable(store: RunStore, fingerprint: Fingerprint, source: str) -> None:
    """Refuse a folder that is not a run folder, or was made with another fingerprint
    (its cells are of other inputs); ``source`` is the option that named the folder. The
    caller has checked that the folder can be written (:meth:`RunStore.check_writable`,
    before :meth:`RunStore.in_use` makes it).

    Raises:
        UserInputError: at ``source``, or at the folder's ``manifest.json`` naming what
            changed.
    """
    manifest = store.existing_manifest(source)
    if manifest is None:
        return
    changes = fingerprint.changes_from(manifest)
    if changes:
        raise UserInputError(
            store.root / "manifest.json",
            field="fingerprint",
            found="changed since the run was made: " + "; ".join(changes),
            expected="the scenario, plant file, FMU, harness and agents the run was made "
            "with (give another --run-dir, or delete the folder to start over)",
        )


class CellProgress:
    """The progress bar of a run, in environment steps over all its cells: the cells a
    previous run finished count as done from the start, a running cell's steps count up
    to its work (:func:`cell_work`), and a cell that lands, finished or failed, counts in
    full (an agent that does not train takes fewer steps)."""

    def __init__(self, scenario: Scenario, cells: int, finished: int, show: bool) -> None:
        self.work = cell_work(scenario)
        self.counted: dict[str, int] = {}
        self.bar = tqdm(
            total=self.work * cells,
            initial=self.work * finished,
            unit="step",
            unit_scale=True,
            desc=f"{scenario.name} ({cells - finished} cells to run, {finished} done before)",
            disable=not show,
            dynamic_ncols=True,
        )

    def step(self, key: str, steps: int) -> None:
        """Count ``steps`` more of cell ``key``."""
        add = max(0, min(steps, self.work - self.counted.get(key, 0)))
        self.counted[key] = self.counted.get(key, 0) + add
        self.bar.update(add)

    def landed(self, key: str) -> None:
        """Count the rest of cell ``key``'s work: it finished or failed."""
        self.bar.update(self.work - self.counted.pop(key, 0))

    def close(self) -> None:
        """Close the bar."""
        self.bar.close()


OnResult = Callable[[str, CellResult | None, str | None], None]
"""Called with each cell's outcome as it lands: ``(key, result, None)`` or
``(key, None, error)``."""
OnProgress = Callable[[str, int], None]
"""Called with a cell's key and the environment steps it has just done."""


def _worker_main(conn: Connection, scenario: Scenario, design: SafetyDesign) -> None:
    """A local worker process: run each cell it is sent until it is sent None, sending
    back ``("progress", steps)`` while a cell runs and ``("done", outcome)`` after it.
    Ctrl-C is the parent's to handle: it stops the workers."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while True:
        try:
            cell = conn.recv()
        except EOFError:  # the parent is gone
            return
        if cell is None:
            return
        outcome = run_cell_or_error(
            scenario, design, cell, lambda steps: conn.send(("progress", steps))
        )
        try:
            conn.send(("done", outcome))
        except Exception as exc:  # a result that does not pickle: the cell's failure
            error = f"its result could not be sent back: {type(exc).__name__}: {exc}"
            conn.send(("done", (cell.key, None, error)))


@dataclass(eq=False)
class _Worker:
    """A local worker process, the pipe to it, and the cell it runs (None while idle)."""

    process: BaseProcess
    conn: Connection
    cell: Cell | None = None


def _death(process: BaseProcess) -> str:
    """Why a worker process ended, in words."""
    code = process.exitcode
    if code is not None and code < 0:
        return f"killed by {signal.Signals(-code).name}"
    return f"exit code {code}"


class _WorkerPool:
    """Local worker processes (:func:`run_local`), each running one cell at a time: the
    cells still queued, the workers and what each runs; a worker that dies is replaced
    while cells are queued."""

    def __init__(
        self, scenario: Scenario, design: SafetyDesign, on_result: OnResult, progress: OnProgress
    ) -> None:
        self._context = mp.get_context("spawn")
        self._shared = (scenario, design)
        self._on_result, self._progress = on_result, progress
        self.queued: list[Cell] = []
        self.pool: list[_Worker] = []

    def run(self, cells: list[Cell], workers: int) -> None:
        """Run ``cells`` on up to ``workers`` processes, each outcome handed on as it
        lands; every worker is stopped at the end."""
        self.queued = list(reversed(cells))  # popped from the end: in order
        self.pool = [self._start() for _ in range(min(workers, len(cells)))]
        try:
            while self._running():
                self._assign()
                self._collect()
        finally:
            self._close()

    def _start(self) -> _Worker:
        ours, theirs = self._context.Pipe()
        process = self._context.Process(target=_worker_main, args=(theirs, *self._shared))
        process.start()
        theirs.close()
        return _Worker(process, ours)

    def _running(self) -> bool:
        """Whether cells are queued or running."""
        return bool(self.queued) or any(w.cell is not None for w in self.pool)

    def _assign(self) -> None:
        """Send the next queued cells to the idle workers."""
        for i, worker in enumerate(self.pool):
            if worker.cell is None and self.queued:
                try:
                    worker.conn.send(self.queued[-1])
                except OSError:  # died between cells: the next cell is not to blame
                    worker.process.join()
                    self.pool[i] = worker = self._start()
                    worker.conn.send(self.queued[-1])
                worker.cell = self.queued.pop()

    def _collect(self) -> None:
        """Wait until a busy worker sends or ends; pass on what the ready ones sent, and
        report the cell of each worker that died failed."""
        busy = [w for w in self.pool if w.cell is not None]
        ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
        dead = [
            worker
            for worker in busy
            if {worker.conn, worker.process.sentinel} & ready and not self._received(worker)
        ]
        for worker in dead:
            worker.process.join()
            worker.conn.close()
            self.pool.remove(worker)
            if self.queued:
                self.pool.append(self._start())
            error = (
                f"worker process died ({_death(worker.process)}) while running this cell; "
                "run the command again to retry"
            )
            self._on_result(worker.cell.key, None, error)

    def _received(self, worker: _Worker) -> bool:
        """Pass on what ``worker`` has sent; whether it is alive or done with its cell."""
        while worker.cell is not None:
            try:
                if not worker.conn.poll():
                    break
                kind, value = worker.conn.recv()
            except (EOFError, OSError):  # the worker died, perhaps while sending
                break
            if kind == "progress":
                self._progress(worker.cell.key, value)
            else:
                worker.cell = None
                self._on_result(*value)
        return worker.cell is None or worker.process.is_alive()

    def _close(self) -> None:
        """Stop the idle workers, and end the busy ones."""
        for worker in self.pool:
            if worker.cell is None:
                with suppress(OSError):
                    worker.conn.send(None)
        for worker in self.pool:
            worker.process.join(timeout=10 if worker.cell is None else 0)
            if worker.process.is_alive():
                worker.process.terminate()
                worker.process.join()
            worker.conn.close()


def run_local(
    scenario: Scenario,
    design: SafetyDesign,
    cells: list[Cell],
    workers: int,
    on_result: OnResult,
    progress: OnProgress,
) -> None:
    """Run cells on up to ``workers`` local worker processes; ``workers == 1`` runs them
    in this process (debuggable, but a cell that ends the process ends the run).

    Each worker runs one cell at a time, so the cell of a worker that dies (killed, out
    of memory, an agent that ends its process) is known: it alone is reported failed,
    the worker is replaced, and the other cells go on.
    """
    if workers == 1:
        for cell in cells:
            on_result(*run_cell_or_error(scenario, design, cell, partial(progress, cell.key)))
        return
    _WorkerPool(scenario, design, on_result, progress).run(cells, workers)


@dataclass(frozen=True)
class _ExecutorChoice:
    """The executor a run asked for, checked (module docstring): ``local`` on ``workers``
    processes, or ``ray``, with ``workers`` CPUs for a local instance and
    ``cpus_per_cell`` reserved by each cell."""

    name: str
    workers: int
    cpus_per_cell: float = 1.0


def _choose_executor(
    executor: str, workers: int | None, ray_cpus_per_cell: float | None
) -> _ExecutorChoice:
    """The executor ``run_scenario``'s options ask for, checked (a Ray cluster's address
    too) before any work.

    Raises:
        UserInputError: at the option that is wrong.
    """
    if executor not in ("local", "ray"):
        raise UserInputError("--executor", found=executor, expected="'local' or 'ray'")
    cpus_per_cell = 1.0
    if executor == "ray":
        from benchmark.run.ray_executor import check_ray_address, positive_cpus

        cpus_per_cell = positive_cpus(ray_cpus_per_cell)
        check_ray_address()
    elif ray_cpus_per_cell is not None:
        raise UserInputError(
            "--ray-cpus-per-cell",
            found=ray_cpus_per_cell,
            expected="--executor ray (a local worker runs one cell at a time)",
        )
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise UserInputError("--workers", found=workers, expected="a positive integer")
    return _ExecutorChoice(executor, workers, cpus_per_cell)


RunCells = Callable[[OnResult, OnProgress], None]
"""Runs a run's cells on its executor: each outcome to ``on_result`` as it lands, the
steps of running cells to ``progress``."""


def _open_executor(
    choice: _ExecutorChoice,
    scenario: Scenario,
    design: SafetyDesign,
    todo: list[Cell],
    fingerprint: Fingerprint,
    opened: ExitStack,
) -> tuple[dict[str, Any], RunCells]:
    """Start the chosen executor (a Ray session is closed by ``opened``): what the
    manifest records of it, and how the cells ``todo`` run on it."""
    if choice.name == "ray":
        from benchmark.run.ray_executor import check_cell_resources, ray_session, run_ray

        cluster = opened.enter_context(ray_session(choice.workers, choice.cpus_per_cell))
        check_cell_resources(scenario, cluster)

        def on_ray(on_result: OnResult, progress: OnProgress) -> None:
            run_ray(scenario, design, todo, on_result, fingerprint.parts, cluster)

        return cluster.to_manifest(), on_ray
    cpus = 1 if choice.workers == 1 else min(choice.workers, len(todo))
    ran_on = {"name": "local", "cpus": cpus, "in_process": choice.workers == 1}
    return ran_on, partial(run_local, scenario, design, todo, choice.workers)


def _write_run_header(
    store: RunStore,
    scenario: Scenario,
    fingerprint: Fingerprint,
    checked: Preflight,
    ran_on: dict[str, Any],
) -> None:
    """Start the run folder's files: ``manifest.json`` (the scenario as run, the
    executor, the fingerprint, the agents' options and knowledge, the safety box, the
    scenario file) and ``design.json``."""
    store.root.mkdir(parents=True, exist_ok=True)
    store.remove_interrupted_writes()
    store.write_manifest(
        scenario.resolved(),
        list(scenario.seeds),
        REPO_ROOT,
        {
            "executor": ran_on,
            "fingerprint": fingerprint.to_json(),
            "agent_options": checked.agent_options,
            "knowledge": agent_knowledge(scenario, checked.agent_options),
            "exploration": agent_exploration(scenario, checked.agent_options),
            "safety_box": safety_box(scenario),
            "source": str(scenario.source),
        },
    )
    store.write_design(checked.design)


class CellLanding:
    """Each cell's outcome as it lands: a finished cell stored (its earlier failure
    cleared), a failed one recorded and reported, and the progress bar moved on.

    Attributes:
        failed: the cells that failed, key -> error.
    """

    def __init__(self, store: RunStore, progress: CellProgress) -> None:
        self.store, self.progress = store, progress
        self.failed: dict[str, str] = {}

    def __call__(self, key: str, result: CellResult | None, error: str | None) -> None:
        if result is not None:
            self.store.write_cell(
                key, result.rows, result.trajectories, result.meta, result.agent_state
            )
            self.store.clear_failure(key)
        else:
            self.failed[key] = error or "unknown error"
            self.store.write_failure(key, self.failed[key])
            tqdm.write(f"cell {key} failed: {self.failed[key].splitlines()[0]}")
        self.progress.landed(key)


def _writable_store(
    scenario: Scenario, run_dir: Path | None, fingerprint: Fingerprint
) -> tuple[RunStore, str]:
    """The run's store (``run_dir``, or the default folder of its fingerprint), checked
    writable, and how messages name it."""
    store = RunStore(run_dir or default_run_dir(scenario, fingerprint))
    if run_dir is not None:
        source = "--run-dir"
    else:
        source = f"${RESULTS_ENV}" if os.environ.get(RESULTS_ENV) else "results folder"
    store.check_writable(source)
    return store, source


def _after_cells(store: RunStore, scenario: Scenario, build_tables: bool) -> None:
    """Once the cells have landed: the certificates the scenario asks for (of a run
    whose cells all finished), and the tables and plots."""
    certify = scenario.file.evaluation.certify
    if certify is not None and store.finished():
        from benchmark.run.certification import Budget, certify_run

        budget = Budget(certify.budget_s, certify.budget_boxes)
        certify_run(store.root, certify.model, budget, missing_only=True)
    if build_tables:
        from benchmark.report.tables import write_tables

        write_tables(store)


def run_scenario(
    scenario: Scenario,
    executor: str = "local",
    workers: int | None = None,
    run_dir: Path | None = None,
    show_progress: bool = True,
    build_tables: bool = True,
    ray_cpus_per_cell: float | None = None,
) -> RunSummary:
    """Run (or resume) every cell of ``scenario``; return what ran, was skipped or failed.
    ``ray_cpus_per_cell`` (Ray only, default 1) is what each cell reserves. Every check
    comes first (:func:`_choose_executor`, the run folder, :func:`preflight`); the cells
    are given only what passed."""
    choice = _choose_executor(executor, workers, ray_cpus_per_cell)
    fingerprint = fingerprint_of(scenario)
    store, source = _writable_store(scenario, run_dir, fingerprint)
    with store.in_use(source) as announce:
        check_resumable(store, fingerprint, source)
        checked = preflight(scenario)
        announce()  # the checks passed: this run holds the folder
        finished = store.finished()
        cells = cells_of(scenario)
        todo = [c for c in cells if c.key not in finished]
        skipped = [c.key for c in cells if c.key in finished]
        failed: dict[str, str] = {}
        if not todo:
            # nothing runs: the manifest stays that of the runs that ran the cells (their
            # executor, command and commit), not this call's, which started no worker
            store.remove_interrupted_writes()
            CellProgress(scenario, len(cells), len(skipped), show_progress).close()
        else:
            with ExitStack() as opened:
                ran_on, run_cells = _open_executor(
                    choice, scenario, checked.design, todo, fingerprint, opened
                )
                _write_run_header(store, scenario, fingerprint, checked, ran_on)
                progress = CellProgress(scenario, len(cells), len(skipped), show_progress)
                landing = CellLanding(store, progress)
                try:
                    run_cells(landing, progress.step)
                finally:
                    progress.close()
            failed = landing.failed
        _after_cells(store, scenario, build_tables)
        return RunSummary(store=store, ran=[c.key for c in todo], skipped=skipped, failed=failed)
