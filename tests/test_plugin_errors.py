"""A plug-in agent that cannot be loaded is a user error that says why (exit 2).

The expected texts come from the broken modules written here: the missing name, the
exception raised at import, and the file and line of a syntax error.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from agents.registry import resolve_agent_class
from benchmark.errors import UserInputError

ROOT = Path(__file__).resolve().parent.parent

BROKEN = {
    "syntax_plugin": "class Agent(:\n    pass\n",
    "raising_plugin": "import numpy\nraise RuntimeError('licence server unreachable')\n",
    "missing_dep_plugin": "import a_package_that_is_not_installed\n",
    "empty_plugin": "X = 1\n",
}


@pytest.fixture
def plugin_dir(tmp_path, monkeypatch):
    for name, text in BROKEN.items():
        (tmp_path / f"{name}.py").write_text(text)
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


@pytest.mark.parametrize(
    ("reference", "reason"),
    [
        ("syntax_plugin:Agent", "syntax_plugin.py:1: SyntaxError"),
        ("raising_plugin:Agent", "RuntimeError: licence server unreachable"),
        ("missing_dep_plugin:Agent", "No module named 'a_package_that_is_not_installed'"),
        ("empty_plugin:MyAgent", "has no MyAgent"),
        ("no_such_module_anywhere:Agent", "No module named 'no_such_module_anywhere'"),
    ],
)
def test_the_reason_a_plugin_does_not_load_is_in_the_message(plugin_dir, reference, reason):
    with pytest.raises(UserInputError) as caught:
        resolve_agent_class(reference)
    assert reason in str(caught.value)
    assert reference.split(":")[0] in caught.value.expected


def test_validate_exits_2_with_the_file_and_line_of_a_syntax_error(plugin_dir, tmp_path):
    scenario = (ROOT / "tests" / "data" / "tiny_cartpole.yaml").read_text()
    scenario = scenario.replace("  - agent: drl\n", "  - agent: syntax_plugin:Agent\n")
    path = tmp_path / "broken_agent.yaml"
    path.write_text(scenario)
    env = {**os.environ, "PYTHONPATH": f"{plugin_dir}{os.pathsep}{ROOT}"}
    out = subprocess.run(
        [sys.executable, "-m", "benchmark", "validate", str(path)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2, out.stderr
    assert "Traceback" not in out.stderr
    message = out.stderr + out.stdout
    assert str(path) in message and "agents.1.agent" in message
    assert f"{plugin_dir / 'syntax_plugin.py'}:1: SyntaxError" in message
