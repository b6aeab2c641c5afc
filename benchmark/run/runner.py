"""The scenario runner: every agent × seed cell of a scenario, on an executor, resumable.

``run_scenario`` checks the scenario, solves the safety design once, writes the
manifest, skips the cells that a previous run of the same command finished, runs the
rest on the chosen executor with a progress bar, stores each cell as it lands, and
finally builds the tables and plots.

Executors:

* ``local`` (default): a process pool, one worker per core (or ``workers``), each with
  one torch thread, so workers do not fight over the cores;
* ``ray``: each cell is one Ray task declaring ``num_cpus=1``
  (:mod:`benchmark.run.ray_executor`).

A cell that raises (a numerical failure in an agent, an infeasible start) is recorded as
failed with its error, counted in the tables and reported; it never ends the run.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import queue
import threading
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from benchmark.catalog import REPO_ROOT, RESULTS_DIR
from benchmark.errors import UserInputError
from benchmark.report.results import RunStore
from benchmark.run.checks import check_agent_options
from benchmark.run.fingerprint import Fingerprint, fingerprint_of
from benchmark.run.scenario import Scenario, scenario_design
from benchmark.run.training import Cell, CellOutcome, CellResult, cell_work, run_cell_or_error
from benchmark.safety.design import SafetyDesign


@dataclass(frozen=True)
class RunSummary:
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


def cells_of(scenario: Scenario) -> list[Cell]:
    return [
        Cell(agent_index=i, agent=entry, seed=seed)
        for i, entry in enumerate(scenario.file.agents)
        for seed in scenario.seeds
    ]


def default_run_dir(scenario: Scenario, fingerprint: Fingerprint) -> Path:
    """``results/<scenario>/<budget>-<fingerprint>``: the same command on the same files
    maps to the same folder, which is what lets a restarted run resume."""
    return RESULTS_DIR / scenario.name / f"{scenario.budget_name}-{fingerprint.short}"


def check_resumable(store: RunStore, fingerprint: Fingerprint, source: str) -> None:
    """Refuse a folder that cannot be written, is not a run folder, or was made with
    another fingerprint (its cells are of other inputs); ``source`` is the option that
    named the folder.

    Raises:
        UserInputError: at ``source``, or at the folder's ``manifest.json`` naming what
            changed.
    """
    store.check_writable(source)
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


_worker_progress = None  # the progress queue of a local worker process


def _init_worker(progress_queue) -> None:
    """Local worker start-up: keep the queue that progress goes back through."""
    global _worker_progress
    _worker_progress = progress_queue


def _cell_task(scenario: Scenario, design: SafetyDesign, cell: Cell) -> CellOutcome:
    """Local worker entry point."""
    return run_cell_or_error(scenario, design, cell, _worker_progress.put)


def run_local(
    scenario: Scenario,
    design: SafetyDesign,
    cells: list[Cell],
    workers: int,
    on_result: Callable[[str, CellResult | None, str | None], None],
    progress: Callable[[int], None],
) -> None:
    """Run cells on a local process pool (``workers == 1`` runs in this process)."""
    if workers == 1:
        for cell in cells:
            on_result(*run_cell_or_error(scenario, design, cell, progress))
        return
    ctx = mp.get_context("spawn")
    progress_queue = ctx.Queue()
    stop = threading.Event()

    def drain() -> None:
        while not stop.is_set():
            try:
                progress(progress_queue.get(timeout=0.2))
            except queue.Empty:
                continue

    drainer = threading.Thread(target=drain, daemon=True)
    drainer.start()
    try:
        with ProcessPoolExecutor(
            max_workers=workers,
            mp_context=ctx,
            initializer=_init_worker,
            initargs=(progress_queue,),
        ) as pool:
            futures = {pool.submit(_cell_task, scenario, design, c): c for c in cells}
            pending = set(futures)
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    try:
                        on_result(*future.result())
                    except BrokenProcessPool as exc:  # a worker died (killed, out of memory)
                        error = f"worker process died: {exc}; run the command again to retry"
                        on_result(futures[future].key, None, error)
    finally:
        stop.set()
        drainer.join()
        progress_queue.close()


def run_scenario(
    scenario: Scenario,
    executor: str = "local",
    workers: int | None = None,
    run_dir: Path | None = None,
    show_progress: bool = True,
    build_tables: bool = True,
) -> RunSummary:
    """Run (or resume) every cell of ``scenario``; return what ran, was skipped or failed."""
    if executor not in ("local", "ray"):
        raise UserInputError("--executor", found=executor, expected="'local' or 'ray'")
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise UserInputError("--workers", found=workers, expected="a positive integer")
    fingerprint = fingerprint_of(scenario)
    store = RunStore(run_dir or default_run_dir(scenario, fingerprint))
    check_resumable(store, fingerprint, "--run-dir" if run_dir else "results folder")
    design = scenario_design(scenario)
    check_agent_options(scenario, design)
    store.root.mkdir(parents=True, exist_ok=True)
    store.remove_interrupted_writes()
    store.write_manifest(
        scenario.resolved(),
        list(scenario.seeds),
        REPO_ROOT,
        {
            "executor": executor,
            "workers": workers,
            "fingerprint": fingerprint.to_json(),
            "safety_box": safety_box(scenario),
            "source": str(scenario.source),
        },
    )
    store.write_design(design)
    finished = store.finished()
    cells = cells_of(scenario)
    todo = [c for c in cells if c.key not in finished]
    skipped = [c.key for c in cells if c.key in finished]
    failed: dict[str, str] = {}
    bar = tqdm(
        total=cell_work(scenario) * len(todo),
        unit="step",
        unit_scale=True,
        desc=f"{scenario.name} ({len(todo)} cells, {len(skipped)} done before)",
        disable=not show_progress,
        dynamic_ncols=True,
    )

    def on_result(key: str, result: CellResult | None, error: str | None) -> None:
        if result is not None:
            store.write_cell(key, result.rows, result.trajectories, result.meta, result.agent_state)
            store.clear_failure(key)
        else:
            failed[key] = error or "unknown error"
            store.write_failure(key, failed[key])
            tqdm.write(f"cell {key} failed: {failed[key].splitlines()[0]}")

    try:
        if executor == "ray":
            from benchmark.run.ray_executor import run_ray

            run_ray(scenario, design, todo, on_result, bar.update)
        else:
            run_local(
                scenario, design, todo, min(workers, max(1, len(todo))), on_result, bar.update
            )
    finally:
        bar.close()
    if build_tables:
        from benchmark.report.tables import write_tables

        write_tables(store)
    return RunSummary(store=store, ran=[c.key for c in todo], skipped=skipped, failed=failed)
