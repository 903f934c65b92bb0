"""Agents behind one interface, registered by name in one place.

What an agent accepts is what its factory takes: `segmenter` and `detector`, modules chosen by
name (`--segmenter`, `--detector`), and `config`, the frozen dataclass of its tuned constants,
whose default is the agent's own and whose fields `--agent-option name=value` sets
(`options.py`). A plug-in (`plugins.py`) is built without arguments, so it takes none of them.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable, Mapping

from pcrgn.agents import plugins
from pcrgn.agents.base import Agent
from pcrgn.agents.options import configured, recorded
from pcrgn.agents.pcrgn_config import DEFAULT_CONFIG, PcrgnConfig


def _oracle() -> Agent:
    from pcrgn.agents.oracle import OracleAgent

    return OracleAgent()


def _baseline(detector: str | None = None) -> Agent:
    from pcrgn.agents.baseline import BaselineAgent

    return BaselineAgent(detector=detector)


def _pcrgn(segmenter: str | None = None, detector: str | None = None, config: PcrgnConfig = DEFAULT_CONFIG) -> Agent:
    from pcrgn.agents.pcrgn_agent import PcrgnAgent

    return PcrgnAgent(segmenter=segmenter, detector=detector, config=config)


AGENTS: dict[str, Callable[..., Agent]] = {"oracle": _oracle, "baseline": _baseline, "pcrgn": _pcrgn}
COMMAND_LINE = {"segmenter": "--segmenter", "detector": "--detector", "config": "--agent-option"}
"""The factory parameters an agent may take, and the command-line option that sets each."""


def _factory(name: str) -> Callable[..., Agent]:
    """The factory of a registered name, a plug-in's entry-point name or a `module:Class` spec."""
    if name in AGENTS:
        return AGENTS[name]
    if plugins.is_plugin(name):
        return functools.partial(plugins.make_plugin, name)
    known = ", ".join([*AGENTS, *plugins.entry_point_names()])
    raise ValueError(f"unknown agent {name!r}; known: {known}, or a class as module:Class")


def _parameters(factory: Callable[..., Agent]) -> Mapping[str, inspect.Parameter]:
    return inspect.signature(factory).parameters


def accepts(name: str, parameter: str) -> bool:
    """Whether agent `name` takes `parameter` (segmenter, detector or config); ValueError for an
    unknown agent."""
    return parameter in _parameters(_factory(name))


def _refusal(name: str, parameter: str) -> ValueError:
    """The one-line error for an agent given what it does not take, naming the agents that do."""
    takers = ", ".join(agent for agent, factory in AGENTS.items() if parameter in _parameters(factory))
    what = "takes no options" if parameter == "config" else f"has no choice of {parameter}"
    return ValueError(f"agent {name!r} {what}; {COMMAND_LINE[parameter]} applies to: {takers}")


def _config(name: str, factory: Callable[..., Agent], options: Mapping[str, object]) -> object:
    """Agent `name`'s default config with `options` set; ValueError (one line) when it takes none
    or an option is unknown or bad."""
    parameters = _parameters(factory)
    if "config" not in parameters:
        raise _refusal(name, "config")
    return configured(parameters["config"].default, options)


def recorded_options(name: str, options: Mapping[str, object]) -> dict[str, object]:
    """`options` (text or values) checked against agent `name`'s config, as a results file records
    them: values of the fields' types, tuples as lists, sorted by name; {} for none."""
    if not options:
        return {}
    return recorded(_config(name, _factory(name), options), list(options))


def make_agent(
    name: str,
    segmenter: str | None = None,
    detector: str | None = None,
    options: Mapping[str, object] | None = None,
) -> Agent:
    """A fresh agent by its registered name, a plug-in's entry-point name or a `module:Class` spec
    (`plugins.py`); `segmenter` and `detector` pick its modules and `options` set fields of its
    config, where it takes them. ValueError (one line) for what it does not take."""
    factory = _factory(name)
    given = {"segmenter": segmenter, "detector": detector, "config": options or None}
    for parameter, value in given.items():
        if value is not None and parameter not in _parameters(factory):
            raise _refusal(name, parameter)
    if options:
        given["config"] = _config(name, factory, options)
    return factory(**{parameter: value for parameter, value in given.items() if value is not None})
