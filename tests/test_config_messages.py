"""Schema errors of configuration files: every error at once, unknown keys with their
closest valid name, nested typos with the valid keys, bad encodings as user errors.

The expected texts follow from the scenario schema (benchmark/run/scenario.py) by hand:
``seeds`` is a required top-level key, ``episodes`` a key of ``evaluation``, ``options``
and ``label`` keys of an agent entry.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from benchmark import config_file
from benchmark.config_file import read_yaml, validate
from benchmark.errors import UserInputError
from benchmark.scenario_file import ScenarioFile

TINY = Path(__file__).resolve().parent / "data" / "tiny_cartpole.yaml"


def tiny() -> dict:
    return yaml.safe_load(TINY.read_text())


def test_a_misspelt_required_key_is_named_with_its_correction():
    data = tiny()
    data["seeeds"] = data.pop("seeds")
    with pytest.raises(UserInputError) as caught:
        validate(data, ScenarioFile, "s.yaml")
    err = caught.value
    assert err.field == "seeeds"
    assert err.found == "unknown key 'seeeds'"
    assert err.expected.startswith("did you mean 'seeds'?")
    assert err.also == []  # the missing 'seeds' is the same mistake, not a second one
    assert "found 'nothing'" not in str(err)


def test_every_schema_error_is_reported_at_once():
    data = tiny()
    data["evaluation"]["episodez"] = data["evaluation"].pop("episodes")
    data["agents"][0]["optionz"] = {}
    data["seeds"] = "zero"
    with pytest.raises(UserInputError) as caught:
        validate(data, ScenarioFile, "s.yaml")
    errors = [caught.value, *caught.value.also]
    fields = sorted(e.field for e in errors)
    assert fields == ["agents.0.optionz", "evaluation.episodez", "seeds"]
    nested = next(e for e in errors if e.field == "agents.0.optionz")
    assert "did you mean 'options'?" in nested.expected
    assert "label" in nested.expected and "Extra inputs" not in str(caught.value)
    assert str(caught.value).count("\n  and ") == 2


def test_a_nested_unknown_key_without_a_close_match_lists_the_valid_keys():
    data = tiny()
    data["evaluation"]["zzz"] = 1
    with pytest.raises(UserInputError) as caught:
        validate(data, ScenarioFile, "s.yaml")
    assert caught.value.field == "evaluation.zzz"
    assert "did you mean" not in caught.value.expected
    assert "episodes" in caught.value.expected and "envelope_grid" in caught.value.expected


def test_a_file_that_is_not_utf8_is_a_user_error(tmp_path):
    path = tmp_path / "latin1.yaml"
    path.write_bytes("name: caf\xe9\n".encode("latin-1"))
    with pytest.raises(UserInputError, match="UTF-8") as caught:
        read_yaml(path)
    assert "0xe9" in str(caught.value) and str(path) in str(caught.value)


def test_a_validator_message_is_given_without_pydantics_prefix():
    data = tiny()
    data["agents"].append(dict(data["agents"][0]))  # two agents labelled "lmi"
    with pytest.raises(UserInputError) as caught:
        validate(data, ScenarioFile, "s.yaml")
    assert caught.value.expected.startswith("agent labels must be unique")


def test_every_shipped_file_reads_as_pyyamls_own_parser_reads_it():
    """The files are parsed by libyaml (benchmark.config_file._load): each shipped YAML
    gives the same data as yaml.safe_load, so a fingerprint's plant-file part is the same."""
    root = TINY.parents[2]
    files = [
        *root.glob("scenarios/**/*.yaml"),
        *root.glob("benchmark/plants/*/plant.yaml"),
        *root.glob("tests/data/*.yaml"),
    ]
    assert len(files) > 20
    for path in files:
        assert read_yaml(path) == yaml.safe_load(path.read_text()), path


def test_a_key_written_twice_is_refused_not_overwritten(tmp_path):
    """YAML's loaders keep the last of two equal keys: a grid axis or a whole section
    written twice would drop the first silently. Both parsers refuse it, naming the key
    and its lines; a key a merge (``<<``) brings in may still be overridden."""
    path = tmp_path / "twice.yaml"
    path.write_text("test_grid:\n  parameters:\n    mu: [0.3, 0.4]\n    mu: [0.5]\n")
    with pytest.raises(UserInputError) as caught:
        read_yaml(path)
    assert str(path) in str(caught.value)
    assert "found the key 'mu' twice (lines 3 and 4)" in str(caught.value)
    with pytest.raises(yaml.YAMLError, match="twice"):
        yaml.load(path.read_text(), Loader=config_file._Loader)
    merged = tmp_path / "merged.yaml"
    merged.write_text("base: &b {x: 1, y: 2}\nover:\n  <<: *b\n  x: 3\n")
    assert read_yaml(merged) == {"base": {"x": 1, "y": 2}, "over": {"x": 3, "y": 2}}
