"""A local worker that dies fails its own cell only: the cells in flight on the other
workers and the cells still queued complete, the table has them, the dead cell is
written to ``failed/`` and a rerun retries it alone.

The dying cell is ``dying__seed1`` (tests/plugin_example/dying_agent.py ends its process
at its 20th action of seed 1). With two workers and the dying agent's cells first,
``dying__seed0`` runs beside it when it dies and both ``lmi`` cells are still queued.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import yaml

ROOT = Path(__file__).resolve().parent.parent
TINY = Path(__file__).parent / "data" / "tiny_cartpole.yaml"


def test_a_dead_worker_fails_only_its_cell(tmp_path):
    data = yaml.safe_load(TINY.read_text())
    data["agents"] = [
        {"agent": "tests.plugin_example.dying_agent:DyingAgent", "label": "dying"},
        {"agent": "lmi"},
    ]
    scenario = tmp_path / "dying.yaml"
    scenario.write_text(yaml.safe_dump(data))
    run_dir = tmp_path / "run"
    cmd = [sys.executable, "-m", "benchmark", "run", str(scenario), "--run-dir", str(run_dir)]
    cmd += ["--workers", "2", "--quiet"]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 1, out.stderr
    assert "cells: 4 ran, 0 already done, 1 failed" in out.stdout
    assert "FAILED dying__seed1: worker process died (exit code 1)" in out.stderr
    finished = sorted(p.stem for p in (run_dir / "cells").glob("*.json"))
    assert finished == ["dying__seed0", "lmi__seed0", "lmi__seed1"]
    failures = [json.loads(p.read_text()) for p in (run_dir / "failed").glob("*.json")]
    assert [f["key"] for f in failures] == ["dying__seed1"]
    assert "exit code 1" in failures[0]["error"]
    table = pd.read_csv(run_dir / "table.csv")
    seeds = table.groupby("agent")["seeds"].max().to_dict()
    assert seeds == {"dying": 1, "lmi": 2}
    again = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert again.returncode == 1, again.stderr
    assert "cells: 1 ran, 3 already done, 1 failed" in again.stdout  # retried, alone
