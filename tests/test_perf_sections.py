"""``make perf``'s command line: ``--only`` picks sections in their run order, an
unknown name exits 2 before any measurement, naming the sections (written out here)."""

from __future__ import annotations

import pytest

from benchmark.perf.__main__ import chosen_sections

EVERY = [
    "env_step", "training", "lockstep", "a1", "a1_qp", "a1_breakdown", "a1_map",
    "a1_tick_break_even", "agents", "evaluation", "composite", "comparisons",
    "certificates", "executors", "harness",
]  # fmt: skip


def test_no_option_runs_every_section_in_order():
    assert chosen_sections([]) == EVERY


def test_only_runs_the_named_sections_in_the_run_order():
    assert chosen_sections(["--only", "harness, a1_map,env_step"]) == [
        "env_step",
        "a1_map",
        "harness",
    ]


@pytest.mark.parametrize("only", ["a1_map,nonsense", ","])
def test_an_unknown_section_exits_2_naming_every_section(only, capsys):
    with pytest.raises(SystemExit) as exited:
        chosen_sections(["--only", only])
    assert exited.value.code == 2
    message = capsys.readouterr().err
    assert f"--only: found {only!r}, expected sections among " + ", ".join(EVERY) in message
