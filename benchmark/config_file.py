"""Reading YAML configuration files into pydantic models, with user-facing errors.

Every configuration file (plant files, scenario files) goes through :func:`load_model`,
so a bad file always fails the same way: a :class:`~benchmark.errors.UserInputError`
that names the file, the field, what was found and what was expected.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

from benchmark.errors import UserInputError

M = TypeVar("M", bound=BaseModel)


class Strict(BaseModel):
    """Base of every configuration model: unknown keys are errors, values are frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True)


def read_yaml(path: Path) -> dict[str, Any]:
    """Parse a YAML file that must hold a mapping."""
    if not path.is_file():
        raise UserInputError(path, found="no such file", expected="an existing YAML file")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise UserInputError(path, expected="valid YAML", detail=str(exc)) from None
    if not isinstance(data, dict):
        raise UserInputError(path, found=type(data).__name__, expected="a mapping at top level")
    return data


def validate(data: dict[str, Any], model: type[M], source: Path | str) -> M:
    """Validate ``data`` against ``model``; the first error becomes a UserInputError."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        field = ".".join(str(part) for part in err["loc"]) or None
        found = err.get("input")
        if err["type"] == "missing":
            found = "nothing"
        elif err["type"] == "extra_forbidden":
            found = f"unknown key {err['loc'][-1]!r}"
        expected = err["msg"]
        if err["type"] == "extra_forbidden":
            parent = model
            for part in err["loc"][:-1]:
                fields = getattr(parent, "model_fields", {})
                ann = fields[part].annotation if part in fields else None
                parent = ann if isinstance(ann, type) and issubclass(ann, BaseModel) else None
                if parent is None:
                    break
            if parent is not None:
                expected = "one of " + ", ".join(sorted(parent.model_fields))
        raise UserInputError(source, field=field, found=found, expected=expected) from None


def load_model(path: Path, model: type[M]) -> M:
    """Read and validate one YAML file."""
    return validate(read_yaml(path), model, path)


def vector_by_name(
    values: float | Mapping[str, float],
    names: tuple[str, ...],
    default: float,
    source: Path | str,
    field: str,
) -> np.ndarray:
    """A value per name, shape ``(len(names),)``: one number for all, or a mapping by
    name (names it leaves out get ``default``); an unknown name is a UserInputError."""
    if isinstance(values, float | int):
        return np.full(len(names), float(values))
    out = np.full(len(names), default, dtype=np.float64)
    for key, value in values.items():
        if key not in names:
            raise UserInputError(
                source, field=f"{field}.{key}", found=key, expected=f"one of {names}"
            )
        out[names.index(key)] = value
    return out
