"""The scenario runner end to end: tables, determinism, resume after kill -9, tables
rebuilt from stored data alone."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from benchmark.report.tables import write_tables
from benchmark.run.runner import run_scenario
from benchmark.run.scenario import load_scenario
from benchmark.run_store import RunStore

ROOT = Path(__file__).resolve().parent.parent
TINY = Path(__file__).parent / "data" / "tiny_cartpole.yaml"
REQUIRED = [
    "scenario",
    "condition",
    "agent",
    "seeds",
    "violation_rate_reset_mean",
    "violation_rate_reset_std",
    "envelope_invariance_mean",
    "failure_rate_reset_mean",
    "steps_to_safe_omega_mean",
    "return_reset_mean",
    "train_violation_steps_mean",
    "wall_s_mean",
]


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("run") / "a"
    summary = run_scenario(load_scenario(TINY), workers=1, run_dir=root, show_progress=False)
    return summary


def _run_command(scenario: Path, run_dir: Path, workers: int) -> list[str]:
    """``python -m benchmark run`` of ``scenario`` into ``run_dir``, without progress bar."""
    return [
        sys.executable,
        "-m",
        "benchmark",
        "run",
        str(scenario),
        "--run-dir",
        str(run_dir),
        "--workers",
        str(workers),
        "--quiet",
    ]


def _table(root: Path) -> pd.DataFrame:
    table = pd.read_csv(root / "table.csv")
    return table.drop(columns=[c for c in table if c.startswith("wall_s")])  # timings differ


def test_run_writes_tables_and_plots(first_run):
    root = first_run.store.root
    assert not first_run.failed and len(first_run.ran) == 4
    table = pd.read_csv(root / "table.csv")
    for column in REQUIRED:
        assert column in table.columns
    assert set(table["agent"]) == {"lmi", "drl"} and set(table["condition"]) == {"beta", "delay"}
    assert (table["seeds"] == 2).all()
    assert table["violation_rate_reset_mean"].between(0, 1).all()
    assert table["envelope_invariance_mean"].notna().all()
    assert "\\toprule" in (root / "table.tex").read_text()
    assert "| condition | agent |" in (root / "table.md").read_text()
    for name in ("curves_beta", "envelope_lmi_beta", "trajectories_beta"):
        assert (root / "plots" / f"{name}.png").stat().st_size > 1000
        assert (root / "plots" / f"{name}.pdf").is_file()
    manifest = RunStore(root).manifest()
    assert manifest["seeds"] == [0, 1] and manifest["scenario"]["name"] == "tiny_cartpole"
    assert manifest["packages"]["torch"].startswith("2.13.0")


def test_same_seeds_give_the_same_table(first_run, tmp_path):
    again = run_scenario(
        load_scenario(TINY), workers=2, run_dir=tmp_path / "b", show_progress=False
    )
    pd.testing.assert_frame_equal(_table(first_run.store.root), _table(again.store.root))


def test_restart_skips_finished_cells(first_run):
    """A finished run called again runs nothing and keeps its manifest: the executor,
    command and commit of the call that ran its cells (the call that ran none recorded
    a local executor of 0 CPUs)."""
    manifest = (first_run.store.root / "manifest.json").read_bytes()
    again = run_scenario(
        load_scenario(TINY), workers=2, run_dir=first_run.store.root, show_progress=False
    )
    assert again.ran == [] and len(again.skipped) == 4
    assert (first_run.store.root / "manifest.json").read_bytes() == manifest
    assert RunStore(first_run.store.root).manifest()["executor"]["cpus"] >= 1


def test_a_resumed_run_removes_the_temporary_files_a_killed_run_left(first_run):
    root = first_run.store.root
    stale = root / "cells" / ".drl__seed0.parquet.abc123.tmp"  # as atomic_write names them
    stale.write_bytes(b"half a parquet file")
    kept = root / "cells" / "notes.tmp"  # not one of ours: left alone
    kept.write_text("mine")
    run_scenario(load_scenario(TINY), workers=1, run_dir=root, show_progress=False)
    assert not stale.exists() and kept.read_text() == "mine"
    kept.unlink()


def test_tables_rebuild_from_stored_data(first_run, tmp_path):
    root = first_run.store.root
    before = (root / "table.csv").read_text()
    (root / "table.csv").unlink()
    for png in (root / "plots").glob("*.png"):
        png.unlink()
    write_tables(RunStore(root))
    assert (root / "table.csv").read_text() == before
    assert any((root / "plots").glob("*.png"))


def test_kill_9_then_resume_completes_without_partial_files(tmp_path):
    run_dir = tmp_path / "killed"
    cmd = _run_command(TINY, run_dir, workers=1)
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and not list((run_dir / "cells").glob("*.json")):
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done_before = {p.stem for p in (run_dir / "cells").glob("*.json")}
    assert 1 <= len(done_before) < 4
    finished = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    assert finished.returncode == 0, finished.stderr
    assert f"{len(done_before)} already done" in finished.stdout
    assert not [p for p in run_dir.rglob("*") if p.name.endswith(".tmp")]
    assert len(list((run_dir / "cells").glob("*.json"))) == 4
    assert (run_dir / "table.csv").is_file()


def test_plugin_agent_from_outside_agents_runs_through_a_scenario(tmp_path):
    """docs/agents.md's "Plug in your own agent" example, named by module:Class."""
    data = yaml.safe_load(TINY.read_text())
    data["agents"] = [
        {
            "agent": "tests.plugin_example.my_agent:ScaledGainAgent",
            "label": "mine",
            "options": {"gain": 0.8},
        },
        {"agent": "lmi"},
    ]
    scenario_file = tmp_path / "plugin.yaml"
    scenario_file.write_text(yaml.safe_dump(data))
    run_dir = tmp_path / "run"
    cmd = _run_command(scenario_file, run_dir, workers=2)
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    table = pd.read_csv(run_dir / "table.csv")
    assert set(table["agent"]) == {"mine", "lmi"}
    mine = table[table["agent"] == "mine"].set_index("condition")["return_reset_mean"]
    lmi = table[table["agent"] == "lmi"].set_index("condition")["return_reset_mean"]
    assert not np.allclose(mine.to_numpy(), lmi.to_numpy())  # the gain option took effect
    bad = dict(
        data,
        agents=[
            {"agent": "tests.plugin_example.my_agent:ScaledGainAgent", "options": {"gain": -1.0}}
        ],
    )
    scenario_file.write_text(yaml.safe_dump(bad))
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 2 and "gain" in out.stderr


def test_a_dead_local_worker_fails_its_cells_and_a_rerun_completes(tmp_path):
    import psutil

    run_dir = tmp_path / "dead_worker"
    cmd = _run_command(TINY, run_dir, workers=2)
    proc = subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    killed = None
    deadline = time.time() + 120
    while killed is None and time.time() < deadline and proc.poll() is None:
        for child in psutil.Process(proc.pid).children(recursive=True):
            try:
                if any("spawn_main" in part for part in child.cmdline()):
                    child.kill()
                    killed = child.pid
                    break
            except psutil.NoSuchProcess:
                continue
        time.sleep(0.2)
    out, err = proc.communicate(timeout=300)
    assert killed is not None
    assert proc.returncode == 1 and "worker process died" in err
    again = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    assert len(list((run_dir / "cells").glob("*.json"))) == 4
    assert not list((run_dir / "failed").glob("*.json"))


def test_a_conditions_rows_and_the_training_do_not_depend_on_the_other_conditions(tmp_path):
    """The tiny scenario run with its two test conditions and with ``beta`` alone: the
    same ``beta`` episodes at every checkpoint and the same training (curve, violations,
    final agent), bit for bit, since the evaluation draws from generators keyed by (run
    seed, condition index, episode) and never from the training's. This is what lets one
    scenario hold both halves of a figure that train alike (``scenarios/a1_fig4.yaml``)
    with each half's trainings, and the numbers of the conditions that keep their
    index (a condition further down draws other starts)."""
    data = yaml.safe_load(TINY.read_text())
    data["agents"] = [{"agent": "drl"}]
    both, alone = dict(data), dict(data, test=[data["test"][0]])
    stores = []
    for name, scenario in (("both", both), ("alone", alone)):
        path = tmp_path / f"{name}.yaml"
        path.write_text(yaml.safe_dump(scenario))
        summary = run_scenario(
            load_scenario(path, "smoke"), workers=1, run_dir=tmp_path / name,
            show_progress=False, build_tables=False,
        )  # fmt: skip
        stores.append(summary.store.root / "cells")
    rows = [pd.read_parquet(cells / "drl__seed0.parquet") for cells in stores]
    beta = [r[r["condition"] == "beta"].drop(columns=["wall_s"], errors="ignore") for r in rows]
    assert set(rows[0]["condition"]) == {"beta", "delay"} and len(beta[0]) > 0
    pd.testing.assert_frame_equal(beta[0].reset_index(drop=True), beta[1].reset_index(drop=True))
    meta = [json.loads((cells / "drl__seed0.json").read_text()) for cells in stores]
    for key in ("train_curve", "train_violation_steps", "train_episodes", "parameters"):
        assert meta[0][key] == meta[1][key], key
    agents = [(cells / "drl__seed0.agent").read_bytes() for cells in stores]
    assert agents[0] == agents[1]
