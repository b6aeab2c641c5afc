"""The certifier's speed (issue "Certified invariance", target: the LMI controller
100 % certified on the design's linear model within 10 s): ``benchmark certify
--disturbance 0`` of the two LMI rows of ``scenarios/perf/certify_lmi.yaml`` (the
authors' fixed design), each cell's branch-and-bound seconds and CPU seconds, its status
and certified share, beside the whole command's wall time (loading, the volume bounds,
the figure)."""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

from benchmark.catalog import SCENARIO_DIR
from benchmark.run.certification import Budget, certify_run
from benchmark.run.runner import run_scenario
from benchmark.run.scenario import load_scenario

TARGET_S = 10.0
"""Seconds of branch and bound within which the LMI controller is to be certified."""


def measure_certificates(budget_s: float = 120.0) -> dict[str, float | str | bool]:
    """Per LMI row: ``<label>_bnb_s`` (the certificate's own seconds), ``<label>_cpu_s``,
    ``<label>_status``, ``<label>_certified_share`` and ``<label>_within_target``; and
    ``certify_command_wall_s``."""
    scenario = load_scenario(SCENARIO_DIR / "perf" / "certify_lmi.yaml")
    result: dict[str, float | str | bool] = {}
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        run_scenario(scenario, workers=1, run_dir=run, show_progress=False, build_tables=False)
        for entry in scenario.file.agents:
            wall0, cpu0 = time.perf_counter(), time.process_time()
            (path,) = certify_run(
                run, budget=Budget(budget_s), disturbance=0.0, agents=[entry.name]
            )
            cpu = time.process_time() - cpu0
            result[f"{entry.name}_command_wall_s"] = time.perf_counter() - wall0
            data = json.loads(path.read_text())
            result[f"{entry.name}_bnb_s"] = data["seconds"]
            result[f"{entry.name}_command_cpu_s"] = cpu
            result[f"{entry.name}_status"] = data["status"]
            result[f"{entry.name}_certified_share"] = data["certified_share"]
            result[f"{entry.name}_within_target"] = (
                data["status"] == "certified" and data["seconds"] <= TARGET_S
            )
    return result
