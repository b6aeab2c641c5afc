"""The Ray executor: each cell of a scenario is one Ray task declaring ``num_cpus=1``.

``make bench SCENARIO=... EXECUTOR=ray`` starts a local Ray instance (one CPU per core, or
``--workers``) unless ``RAY_ADDRESS`` names an existing cluster, which it then joins; the
manifest records the cluster's CPUs. Results come back
to the driver, which stores them in the same results folder, with the same manifest and
tables, as the local executor; resume works the same way (finished cells are skipped
before any task is submitted).

Ray itself sets ``OMP_NUM_THREADS`` to a task's CPUs (1) and the agents set one torch
thread. (A ``runtime_env`` for the same purpose made every cell run 1.7× slower on two
cores, so there is none.)

A task whose worker process dies (killed, out of memory, node lost) is retried by Ray up
to ``max_retries`` times; after that the cell is counted as failed. An exception inside a
cell is not a worker death: it comes back as data and is reported like any failed cell.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from benchmark.errors import UserInputError
from benchmark.run.scenario import Scenario
from benchmark.run.training import Cell, CellOutcome, CellResult, run_cell_or_error
from benchmark.safety.design import SafetyDesign

MAX_RETRIES = 2


def _ray_cell(scenario: Scenario, design: SafetyDesign, cell: Cell) -> CellOutcome:
    """The Ray task: one cell, without progress (a cell's work is counted as it lands)."""
    return run_cell_or_error(scenario, design, cell, None)


def _import_ray() -> Any:
    try:
        import ray
    except ImportError as exc:
        raise UserInputError(
            "--executor",
            found="ray",
            expected="Ray installed: pip install 'phydrl-bench[ray]'",
            detail=str(exc),
        ) from None
    return ray


@contextmanager
def ray_session(num_cpus: int) -> Iterator[dict[str, Any]]:
    """Join the Ray cluster at ``RAY_ADDRESS``, or start a local instance of ``num_cpus``
    CPUs (stopped at the end), unless Ray is running already; yield what the manifest
    records of it: ``{"name": "ray", "address", "cpus", "nodes"}``."""
    ray = _import_ray()
    address = os.environ.get("RAY_ADDRESS") or None
    started_here = not ray.is_initialized()
    if started_here:
        ray.init(
            address=address,
            num_cpus=None if address else num_cpus,
            include_dashboard=False,
            log_to_driver=False,
        )
    try:
        yield {
            "name": "ray",
            "address": address or "local instance",
            "cpus": int(ray.cluster_resources().get("CPU", 0)),
            "nodes": sum(1 for node in ray.nodes() if node.get("Alive")),
        }
    finally:
        if started_here:
            ray.shutdown()


def run_ray(
    scenario: Scenario,
    design: SafetyDesign,
    cells: list[Cell],
    on_result: Callable[[str, CellResult | None, str | None], None],
    max_retries: int = MAX_RETRIES,
) -> None:
    """Run ``cells`` as Ray tasks in the running :func:`ray_session`, each outcome handed
    to ``on_result`` as it lands."""
    ray = _import_ray()
    from ray.exceptions import RayError

    task = ray.remote(num_cpus=1, max_retries=max_retries, retry_exceptions=False)(_ray_cell)
    pending = {task.remote(scenario, design, cell): cell for cell in cells}
    while pending:
        done, _ = ray.wait(list(pending), num_returns=1)
        for ref in done:
            cell = pending.pop(ref)
            try:
                key, result, error = ray.get(ref)
            except RayError as exc:
                key, result = cell.key, None
                error = f"worker lost after {max_retries} retries: {type(exc).__name__}: {exc}"
            on_result(key, result, error)
