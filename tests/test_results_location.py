"""Where results go: ``./results`` of the current directory, ``$PHYDRL_BENCH_RESULTS``,
or ``--run-dir``; ``make bench`` passes the repository's ``results/``, ``make tables``
takes a relative ``RUN=`` from the directory make runs in.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
TINY = Path(__file__).parent / "data" / "tiny_cartpole.yaml"
NAME = "results_location_lmi"  # a name no other run of the repository uses


def benchmark(args: list[str], cwd: Path, **env: str) -> subprocess.CompletedProcess:
    environment = {k: v for k, v in os.environ.items() if k != "PHYDRL_BENCH_RESULTS"}
    return subprocess.run(
        [sys.executable, "-m", "benchmark", *args],
        cwd=cwd,
        env={**environment, **env},
        capture_output=True,
        text=True,
        timeout=300,
    )


def run_folder(out: subprocess.CompletedProcess) -> Path:
    assert out.returncode == 0, out.stderr
    line = next(x for x in out.stdout.splitlines() if x.startswith("run folder: "))
    return Path(line.removeprefix("run folder: "))


def test_results_go_below_the_current_directory_or_the_variable(tmp_path):
    data = yaml.safe_load(TINY.read_text())
    data.update(name=NAME, agents=[{"agent": "lmi"}], seeds=[0], test=data["test"][:1])
    scenario = tmp_path / f"{NAME}.yaml"
    scenario.write_text(yaml.safe_dump(data))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    args = ["run", str(scenario), "--budget", "smoke", "--workers", "1", "--quiet"]
    root = run_folder(benchmark(args, elsewhere))
    assert root.parent == elsewhere / "results" / NAME and root.name.startswith("smoke-")
    assert (root / "table.csv").is_file()
    assert not (ROOT / "results" / NAME).exists()
    relative = root.relative_to(elsewhere)
    tables = benchmark(["tables", str(relative)], elsewhere)
    assert tables.returncode == 0, tables.stderr
    assert "| condition | agent |" in tables.stdout

    shared = tmp_path / "shared"
    moved = run_folder(benchmark(args, elsewhere, PHYDRL_BENCH_RESULTS=str(shared)))
    assert moved == shared / NAME / root.name  # the same command, the same run id

    again = benchmark(args, elsewhere)
    assert "cells: 0 ran, 1 already done, 0 failed" in again.stdout  # resumed in ./results


def test_make_passes_the_repositorys_results_and_an_absolute_run(tmp_path):
    environment = {k: v for k, v in os.environ.items() if k != "PHYDRL_BENCH_RESULTS"}

    def dry_run(*args: str, **env: str) -> str:
        out = subprocess.run(
            ["make", "--no-print-directory", "-n", "-C", str(ROOT), *args],
            cwd=tmp_path,
            env={**environment, **env},
            capture_output=True,
            text=True,
        )
        assert out.returncode == 0, out.stderr
        return out.stdout.strip().splitlines()[-1]

    bench = dry_run("bench", "SCENARIO=cartpole_nominal", "BUDGET=smoke")
    assert bench.startswith(f'PHYDRL_BENCH_RESULTS="{ROOT}/results" ')
    assert " -m benchmark run cartpole_nominal --budget smoke " in bench
    own = dry_run("bench", PHYDRL_BENCH_RESULTS=str(tmp_path))
    assert own.startswith(f'PHYDRL_BENCH_RESULTS="{tmp_path}" ')
    assert dry_run("tables", "RUN=results/s/full-0").endswith(f'tables "{ROOT}/results/s/full-0"')
    assert dry_run("tables", f"RUN={tmp_path}/r").endswith(f'tables "{tmp_path}/r"')
