"""Faults injected into whole runs, with nothing lost: the driver killed by SIGKILL at up
to five random moments (fewer if the run completes first), and an agent that returns NaN.
Each ends in a complete table: equal to an uninterrupted run's (the kills), or counting
the NaN episodes as the agent's numerical failures (the NaN agent)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

ROOT = Path(__file__).resolve().parent.parent
TINY = Path(__file__).parent / "data" / "tiny_cartpole.yaml"


def run_command(scenario: Path, run_dir: Path) -> list[str]:
    return [
        sys.executable,
        "-m",
        "benchmark",
        "run",
        str(scenario),
        "--run-dir",
        str(run_dir),
        "--workers",
        "1",
        "--quiet",
    ]


def table(run_dir: Path) -> pd.DataFrame:
    table = pd.read_csv(run_dir / "table.csv")
    return table.drop(columns=[c for c in table if c.startswith("wall_s")])  # timings differ


def test_five_kills_of_the_driver_at_random_moments_lose_nothing(tmp_path):
    reference = tmp_path / "reference"
    done = subprocess.run(run_command(TINY, reference), cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    killed = tmp_path / "killed"
    rng = np.random.default_rng(2026)  # the moments: uniform in 0.5-6 s into each try
    kills = 0
    while kills < 5:
        proc = subprocess.Popen(
            run_command(TINY, killed), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
        )
        try:
            proc.wait(timeout=float(rng.uniform(0.5, 6.0)))
        except subprocess.TimeoutExpired:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait()
            kills += 1
            continue
        assert proc.returncode == 0, proc.stderr.read().decode()
        break  # the run finished before the next kill landed
    # a try lasts a process start plus part of a cell, so at least three kills land mid-run
    assert kills >= 3, kills
    finished = subprocess.run(run_command(TINY, killed), cwd=ROOT, capture_output=True, text=True)
    assert finished.returncode == 0, finished.stderr
    pd.testing.assert_frame_equal(table(killed), table(reference))
    for cell in (reference / "cells").glob("*.parquet"):
        pd.testing.assert_frame_equal(
            pd.read_parquet(killed / "cells" / cell.name).drop(columns="wall_s", errors="ignore"),
            pd.read_parquet(cell).drop(columns="wall_s", errors="ignore"),
        )
    assert not [p for p in killed.rglob("*") if p.name.endswith(".tmp")]


def test_an_agent_that_returns_nan_fails_numerically_never_the_plant(tmp_path):
    data = yaml.safe_load(TINY.read_text())
    data["agents"] = [{"agent": "tests.plugin_example.nan_agent:NaNAgent", "label": "nan"}]
    scenario = tmp_path / "nan_agent.yaml"
    scenario.write_text(yaml.safe_dump(data))
    run_dir = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run(
        run_command(scenario, run_dir), cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    assert "FMI status" not in out.stderr  # the plant never saw a NaN
    rows = pd.concat(pd.read_parquet(p) for p in (run_dir / "cells").glob("*.parquet"))
    nan_seed, sane_seed = rows[rows["seed"] == 1], rows[rows["seed"] == 0]
    # every NaN episode ends before its first step, the agent's failure, not the plant's
    assert len(nan_seed) > 0 and nan_seed["numerical_failure"].all()
    assert (nan_seed["length"] == 0).all() and nan_seed["violated"].all()
    assert not nan_seed["plant_failure"].any()
    # no transition: no Theorem 5.3 share and no return (not 100 % and 0)
    assert nan_seed["theorem53_share"].isna().all() and nan_seed["return"].isna().all()
    assert not sane_seed["numerical_failure"].any() and len(sane_seed) == len(nan_seed)
    assert sane_seed["theorem53_share"].notna().all()
    # counted once per episode run: the evaluations at the first and the last checkpoint
    # (the agent does not train; the checkpoint between repeats the first one's rows):
    # each on 2 conditions, 2 kinds × 2 episodes and the 4 × 4 grid
    meta = json.loads((run_dir / "cells" / "nan__seed1.json").read_text())
    evaluated = nan_seed[nan_seed["step"].isin([0, 400])]
    assert meta["numerical_failures"] == len(evaluated) == 2 * 2 * (2 * 2 + 4 * 4)
    assert meta["nonfinite_actions"] == {"training": 0, "evaluation": len(evaluated)}
    sane_meta = json.loads((run_dir / "cells" / "nan__seed0.json").read_text())
    assert sane_meta["numerical_failures"] == 0
    result = table(run_dir)
    assert (result["failed_cells"] == 0).all() and (result["seeds_finished"] == 2).all()
    assert (result["numerical_failures_mean"] == len(evaluated) / 2).all()
