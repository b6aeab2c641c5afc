"""Finding an agent class by name.

A scenario names an agent in one of three ways:

* a built-in name: ``phydrl``, ``drl``, ``mbdrl``, ``lmi``; the wrappers ``simplex`` and
  ``cbf_filter`` around another agent; ``sb3``, a stable-baselines3 algorithm (the
  ``sb3`` extra);
* a third-party class as ``package.module:Class`` (the module must be importable);
* a name that an installed package registers in the entry-point group
  ``phydrl_bench.agents`` (``[project.entry-points."phydrl_bench.agents"]
  my_agent = "my_package.my_module:MyAgent"`` in its ``pyproject.toml``).
"""

from __future__ import annotations

import importlib
from importlib.metadata import entry_points

from agents.api import Agent, AgentContext
from benchmark.errors import UserInputError

ENTRY_POINT_GROUP = "phydrl_bench.agents"

BUILT_IN = {
    "phydrl": "agents.phydrl:PhyDRLAgent",
    "drl": "agents.drl:DRLAgent",
    "mbdrl": "agents.mbdrl:MBDRLAgent",
    "lmi": "agents.lmi:LMIAgent",
    "simplex": "agents.simplex:SimplexAgent",
    "cbf_filter": "agents.cbf_filter:CBFFilterAgent",
    "sb3": "agents.sb3_agent:SB3Agent",
}


def _entry_points() -> dict[str, str]:
    return {ep.name: ep.value for ep in entry_points(group=ENTRY_POINT_GROUP)}


def known_agents() -> list[str]:
    """Built-in names, then the names registered by installed packages."""
    return list(BUILT_IN) + sorted(set(_entry_points()) - set(BUILT_IN))


def _expected() -> str:
    return "one of " + ", ".join(known_agents()) + ", or package.module:Class"


def _import_failure(exc: BaseException, module_name: str) -> str:
    """Why ``module_name`` did not import, with the file and line of a syntax error."""
    if isinstance(exc, SyntaxError):
        return f"{exc.filename}:{exc.lineno}: SyntaxError: {exc.msg}"
    return f"cannot import {module_name}: {type(exc).__name__}: {exc}"


def _import(reference: str, name: str) -> type:
    module_name, _, class_name = reference.partition(":")
    if not module_name or not class_name:
        raise UserInputError("agents", field="agent", found=name, expected=_expected())
    expected = f"an importable module {module_name} defining {class_name}"
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # any error raised while importing a plug-in is its author's
        raise UserInputError(
            "agents",
            field="agent",
            found=name,
            expected=expected,
            detail=_import_failure(exc, module_name),
        ) from None
    try:
        return getattr(module, class_name)
    except AttributeError:
        raise UserInputError(
            "agents",
            field="agent",
            found=name,
            expected=expected,
            detail=f"module {module_name} ({module.__file__}) has no {class_name}",
        ) from None


def resolve_agent_class(name_or_ref: str) -> type[Agent]:
    """The agent class behind a built-in name, ``module:Class`` or an entry-point name.

    Raises:
        UserInputError: the name is unknown, the module or class cannot be found, or
            the class does not derive from :class:`agents.api.Agent` or is abstract (does
            not implement ``act``, or an abstract method of its own).
    """
    if name_or_ref in BUILT_IN:
        cls = _import(BUILT_IN[name_or_ref], name_or_ref)
    elif ":" in name_or_ref:
        cls = _import(name_or_ref, name_or_ref)
    else:
        registered = _entry_points()
        if name_or_ref not in registered:
            raise UserInputError("agents", field="agent", found=name_or_ref, expected=_expected())
        cls = _import(registered[name_or_ref], name_or_ref)
    if not (isinstance(cls, type) and issubclass(cls, Agent)):
        raise UserInputError(
            "agents",
            field="agent",
            found=name_or_ref,
            expected="a subclass of agents.api.Agent",
        )
    missing = _unimplemented(cls)
    if missing:
        raise UserInputError(
            "agents",
            field="agent",
            found=name_or_ref,
            expected="a subclass of agents.api.Agent that implements its abstract methods",
            detail=f"{cls.__module__}.{cls.__qualname__} does not implement {', '.join(missing)}",
        )
    return cls


def _unimplemented(cls: type[Agent]) -> list[str]:
    """The abstract methods that keep ``cls`` from being built: all of them, or where its
    own ``__new__`` builds a concrete subclass (``mbdrl`` does), those of the API."""
    missing = set(cls.__abstractmethods__)
    if cls.__new__ is not Agent.__new__:
        missing &= Agent.__abstractmethods__
    return sorted(missing)


def make_agent(name_or_ref: str, context: AgentContext) -> Agent:
    """Build the agent named ``name_or_ref`` from ``context`` (options checked)."""
    return resolve_agent_class(name_or_ref)(context)
