"""Agents from outside the package: `module:Class` specs and the `pcrgn.agents` entry-point group.

A spec names a class by import path (`my_pkg.my_module:MyAgent`); an installed package can
also register a name in its metadata (`[project.entry-points."pcrgn.agents"] mine =
"my_pkg.my_module:MyAgent"`). Either way the class must subclass `Agent` and take no
arguments. The results file records the spec or name, so a Ray worker, which runs its
episodes from that string alone, builds the same agent.
"""

from __future__ import annotations

import importlib
import os
import sys
from importlib.metadata import entry_points

from pcrgn.agents.base import Agent

ENTRY_POINT_GROUP = "pcrgn.agents"


def is_spec(name: str) -> bool:
    """Whether `name` is a `module:Class` import path rather than a registered name."""
    return ":" in name


def entry_point_names() -> list[str]:
    """The agent names installed packages register, sorted."""
    return sorted({point.name for point in entry_points(group=ENTRY_POINT_GROUP)})


def _import_spec(spec: str) -> object:
    """The object a `module:attribute.path` spec names; ValueError (one line) when it cannot be imported."""
    module_name, _, attribute = spec.partition(":")
    if not module_name or not attribute:
        raise ValueError(f"agent {spec!r} is not of the form module:Class (e.g. my_pkg.my_module:MyAgent)")
    # As `python -m` and servers such as uvicorn do, a module in the working directory can be
    # named; Ray adds the driver's working directory to its workers' path as well.
    if os.getcwd() not in sys.path:
        sys.path.append(os.getcwd())
    try:
        target = importlib.import_module(module_name)
    except Exception as error:  # an import error or anything the module raises on import
        reason = f"{type(error).__name__}: {error}"
        raise ValueError(f"cannot import {module_name!r} for agent {spec!r} ({reason})") from None
    for part in attribute.split("."):
        try:
            target = getattr(target, part)
        except AttributeError:
            raise ValueError(f"agent {spec!r}: {target.__name__!r} has no attribute {part!r}") from None
    return target


def _load_entry_point(name: str) -> object:
    points = [point for point in entry_points(group=ENTRY_POINT_GROUP) if point.name == name]
    try:
        return points[0].load()
    except Exception as error:
        raise ValueError(f"cannot load agent {name!r} ({points[0].value}: {type(error).__name__}: {error})") from None


def is_plugin(name: str) -> bool:
    """Whether `name` is a spec or an installed package's agent name."""
    return is_spec(name) or name in entry_point_names()


def agent_class(name: str) -> type[Agent]:
    """The Agent subclass a spec or an entry-point name gives; ValueError (one line) when it cannot
    be loaded or is not an agent."""
    target = _import_spec(name) if is_spec(name) else _load_entry_point(name)
    if not (isinstance(target, type) and issubclass(target, Agent)):
        raise ValueError(f"agent {name!r} is {target!r}, not a subclass of pcrgn.agents.base.Agent")
    return target


def make_plugin(name: str) -> Agent:
    """A fresh plug-in agent, constructed without arguments."""
    cls = agent_class(name)
    try:
        return cls()
    except Exception as error:
        raise ValueError(f"cannot construct agent {name!r} ({type(error).__name__}: {error})") from None


def spec_of(cls: type) -> str:
    """The `module:Class` spec of a class, for passing it by name (to Ray workers, into results)."""
    if not (isinstance(cls, type) and issubclass(cls, Agent)):
        raise ValueError(f"{cls!r} is not a subclass of pcrgn.agents.base.Agent")
    if "<locals>" in cls.__qualname__:
        raise ValueError(f"agent class {cls.__qualname__} is defined inside a function; define it at module level")
    return f"{cls.__module__}:{cls.__qualname__}"
