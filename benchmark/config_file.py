"""Reading YAML configuration files into pydantic models, with user-facing errors.

Every configuration file (plant files, scenario files) goes through :func:`read_yaml` and
:func:`validate`,
so a bad file always fails the same way: a :class:`~benchmark.errors.UserInputError`
that names the file, the field, what was found and what was expected.

The models are strict: an integer is an integer (not ``"3"``, ``3.0`` or ``true``), a
number is an int or a float (not ``"0.1"`` or a bool), a bool is ``true`` or ``false``;
a YAML list is accepted where a tuple is declared (:data:`FromList`). The declared limits
below bound the counts that size buffers; a file is read only up to
:data:`MAX_YAML_BYTES`.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, TypeVar, get_args

import numpy as np
import pydantic
import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

from benchmark.errors import UserInputError

M = TypeVar("M", bound=BaseModel)


MAX_YAML_BYTES = 2 * 2**20
"""The largest configuration file read (2 MiB; the largest shipped one is 7 kB), refused
before it is parsed: libyaml takes up to 6 s per MB of dense YAML (a list of 700,000
numbers in 2 MB: 13 s on the 2-core machine; PyYAML's own parser 71 s)."""

MAX_EPISODE_STEPS = 100_000
"""The most steps of an episode (``task.episode_steps``, ``train.episode_steps``,
``evaluation.episode_steps``; the longest shipped is 1,000): an evaluation batch holds
up to 512 episodes' errors and actions, each ``steps × (n + m)`` numbers, and each
episode's disturbance table, ``steps × d``."""

MAX_GRID_SIZE = 1_000
"""The most starts per axis of the envelope grid (``size²`` starts, 6,400 by default)."""

FromList = pydantic.Strict(False)
"""A tuple field marked so (``Annotated[tuple[...], FromList]``) accepts a YAML list; its
items stay strict."""

Pair = Annotated[tuple[float, float], FromList]
"""``[low, high]``: two numbers."""


class Strict(BaseModel):
    """Base of every configuration model: unknown keys are errors, types are strict
    (module docstring), values are frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


def _keys_of(model: type[BaseModel]) -> str:
    """``model``'s top-level keys, the required ones first."""
    fields = model.model_fields
    required = [name for name, f in fields.items() if f.is_required()]
    optional = [name for name, f in fields.items() if not f.is_required()]
    return ", ".join(required) + (f" (and optionally {', '.join(optional)})" if optional else "")


def _mapping_without_repeated_keys(loader: yaml.SafeLoader, node: yaml.MappingNode) -> dict:
    """A YAML mapping, refused where a key is written twice in it: YAML's loaders keep
    the last, so a repeated ``friction: [...]`` would drop the first without a word. A
    key taken in by a merge (``<<: *anchor``) may be overridden, as YAML allows."""
    seen: dict[Any, int] = {}
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":
            continue
        key = loader.construct_object(key_node, deep=True)
        if isinstance(key, list | dict):
            continue
        line = key_node.start_mark.line + 1
        if key in seen:
            raise yaml.constructor.ConstructorError(
                "while reading a mapping",
                node.start_mark,
                f"found the key {key!r} twice (lines {seen[key]} and {line}): "
                "YAML would keep the last alone",
                key_node.start_mark,
            )
        seen[key] = line
    return yaml.SafeLoader.construct_mapping(loader, node)


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader that refuses repeated keys."""


class _FastLoader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """libyaml's safe loader (where PyYAML has it) that refuses repeated keys."""


for _loader in (_Loader, _FastLoader):
    _loader.add_constructor(
        yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping_without_repeated_keys
    )


def _load(text: str) -> Any:
    """The YAML document in ``text``, parsed by libyaml where PyYAML has it (5 times as
    fast); a text it refuses is parsed again by PyYAML's own parser, whose error shows
    the line."""
    try:
        return yaml.load(text, Loader=_FastLoader)
    except yaml.YAMLError:
        return yaml.load(text, Loader=_Loader)


def read_yaml(path: Path, model: type[BaseModel] | None = None) -> dict[str, Any]:
    """Parse a UTF-8 YAML file of at most :data:`MAX_YAML_BYTES` that must hold a mapping
    (of ``model``'s keys, which the message of a file that does not names)."""
    if not path.is_file():
        raise UserInputError(path, found="no such file", expected="an existing YAML file")
    try:
        size = path.stat().st_size
        if size > MAX_YAML_BYTES:
            raise UserInputError(
                path,
                found=f"a file of {size:,} bytes",
                expected=f"a YAML file of at most {MAX_YAML_BYTES:,} bytes "
                f"({MAX_YAML_BYTES / 2**20:g} MiB, benchmark.config_file.MAX_YAML_BYTES)",
            )
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise UserInputError(
            path,
            found=f"a byte {exc.object[exc.start]:#04x} at offset {exc.start}",
            expected="UTF-8 text",
        ) from None
    except OSError as exc:
        raise UserInputError(path, found=exc.strerror, expected="a readable file") from None
    try:
        data = _load(text)
    except yaml.YAMLError as exc:
        raise UserInputError(path, expected="valid YAML", detail=str(exc)) from None
    if not isinstance(data, dict):
        keys = f" with the keys {_keys_of(model)}" if model is not None else ""
        raise UserInputError(
            path,
            found="an empty file" if data is None else f"a {type(data).__name__}",
            expected=f"a mapping at top level{keys}",
        )
    return data


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic models an annotation can hold (through Optional, list, dict, unions)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for arg in get_args(annotation) for m in _models_in(arg)]


def _keys_at(model: type[BaseModel], location: tuple[Any, ...]) -> list[str] | None:
    """The valid keys of the mapping at ``location`` (a pydantic error's ``loc`` without
    its last part), or None where that is not a model."""
    current: list[type[BaseModel]] = [model]
    for part in location:
        if isinstance(part, int) or not current:
            continue  # a list index or a dict key: the item's model is the same
        fields = {name: f for m in current for name, f in m.model_fields.items()}
        if part not in fields:
            return None
        current = _models_in(fields[part].annotation)
    if not current:
        return None
    return sorted({name for m in current for name in m.model_fields})


def _without_prefix(err: Any) -> str:
    """Pydantic's message of a validator's own ``ValueError``, without its "Value error, "."""
    message = str(err["msg"])
    prefix = "Value error, "
    return (
        message[len(prefix) :]
        if err["type"] == "value_error" and message.startswith(prefix)
        else message
    )


SCALAR_TYPES = {"int_type": "an integer", "float_type": "a number", "bool_type": "true or false"}
"""What a strict type error (pydantic's error type) of a scalar expected, in the files'
words."""

OTHER_TYPES = {
    "string_type": "a string",
    "list_type": "a list",
    "tuple_type": "a list",
    "dict_type": "a mapping",
}
"""The same for the other types of the files."""


def _expected(err: Any) -> str:
    """What a schema error expected: for a type error, the type and why the value given
    is not one (a number in quotes, a bool, a float for an integer)."""
    value = err.get("input")
    if err["type"] in OTHER_TYPES:
        return f"{OTHER_TYPES[err['type']]}, not a {type(value).__name__}"
    if err["type"] not in SCALAR_TYPES:
        return _without_prefix(err)
    wanted = SCALAR_TYPES[err["type"]]
    if isinstance(value, str):
        exponent = re.fullmatch(r"[-+]?\d+[eE][-+]?\d+", value.strip())
        hint = (
            f" (YAML reads {value} as a string: write it with a decimal point, as "
            f"{value.lower().replace('e', '.0e', 1)})"
            if exponent and err["type"] == "float_type"
            else " (a string here: write it without quotes)"
        )
        return wanted + hint
    return f"{wanted}, not a {type(value).__name__}"


def _data_loc(err: Any, data: Any, model: type[BaseModel]) -> tuple[Any, ...]:
    """A pydantic error's ``loc`` without the tags it inserts for the members of a union
    (``float``, ``dict[str,float]``): the parts that are keys or indices of ``data``, a
    missing key, and a key ``model`` declares there that ``data`` leaves out (a default
    that a validator refuses)."""
    out: list[Any] = []
    current = data
    for i, part in enumerate(err["loc"]):
        key = isinstance(current, dict) and part in current
        index = isinstance(current, list) and isinstance(part, int) and 0 <= part < len(current)
        last = i == len(err["loc"]) - 1
        if key or index:
            current = current[part]
        elif not (
            last and (err["type"] == "missing" or part in (_keys_at(model, tuple(out)) or []))
        ):
            continue  # a union member's tag
        out.append(part)
    return tuple(out)


def _either(first: str, second: str) -> str:
    """What two members of a union expected, as one text (``a number or a list, not a
    bool``)."""
    head, sep, tail = second.rpartition(", not a ")
    if sep and first.endswith(sep + tail):
        return f"{first[: -len(sep + tail)]} or {head}{sep}{tail}"
    return f"{first}, or {second}"


def _schema_errors(
    exc: ValidationError, model: type[BaseModel], data: Any, source: Path | str
) -> list[UserInputError]:
    """One UserInputError per schema error. An unknown key names its closest valid key;
    a required key that is missing because it was misspelt is reported once, as the
    unknown key with its "did you mean"; a value that no member of a union takes is
    reported once, with what each member expected."""
    errors = [dict(err, loc=_data_loc(err, data, model)) for err in exc.errors()]
    # a union member that took the value's type and failed deeper says more than the
    # members of another type
    containers = {e["loc"][:k] for e in errors for k in range(len(e["loc"]))}
    typed = SCALAR_TYPES.keys() | OTHER_TYPES.keys()
    errors = [e for e in errors if not (e["type"] in typed and e["loc"] in containers)]
    missing = {tuple(e["loc"]) for e in errors if e["type"] == "missing"}
    suggestion: dict[tuple[Any, ...], str] = {}
    for err in errors:
        if err["type"] == "extra_forbidden":
            loc = tuple(err["loc"])
            keys = _keys_at(model, loc[:-1]) or []
            close = difflib.get_close_matches(str(loc[-1]), keys, n=1)
            if close:
                suggestion[loc] = close[0]
    misspelt = {loc[:-1] + (key,) for loc, key in suggestion.items()} & missing
    out: list[UserInputError] = []
    for err in errors:
        loc = tuple(err["loc"])
        field = ".".join(str(part) for part in loc) or None
        if err["type"] == "missing":
            if loc not in misspelt:
                out.append(
                    UserInputError(source, field=field, found="nothing", expected="a required key")
                )
        elif err["type"] == "extra_forbidden":
            keys = _keys_at(model, loc[:-1])
            hint = f"did you mean {suggestion[loc]!r}? " if loc in suggestion else ""
            valid = f"valid keys here: {', '.join(keys)}" if keys else "no key here"
            out.append(
                UserInputError(
                    source, field=field, found=f"unknown key {loc[-1]!r}", expected=hint + valid
                )
            )
        elif out and out[-1].field == field and out[-1].found is err.get("input"):
            out[-1] = UserInputError(
                source,
                field=field,
                found=err.get("input"),
                expected=_either(str(out[-1].expected), _expected(err)),
            )
        else:
            out.append(
                UserInputError(source, field=field, found=err.get("input"), expected=_expected(err))
            )
    return out


def validate(data: dict[str, Any], model: type[M], source: Path | str) -> M:
    """Validate ``data`` against ``model``; every schema error is reported at once, the
    first as the UserInputError's fields and all of them in its message."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        errors = _schema_errors(exc, model, data, source)
        first = errors[0]
        raise UserInputError(
            source, field=first.field, found=first.found, expected=first.expected, also=errors[1:]
        ) from None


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
