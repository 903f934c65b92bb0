"""Agents behind one interface, registered by name in one place."""

from __future__ import annotations

import functools
from collections.abc import Callable

from pcrgn.agents import plugins
from pcrgn.agents.base import Agent


def _oracle() -> Agent:
    from pcrgn.agents.oracle import OracleAgent

    return OracleAgent()


def _baseline(detector: str | None = None) -> Agent:
    from pcrgn.agents.baseline import BaselineAgent

    return BaselineAgent(detector=detector)


def _pcrgn(segmenter: str | None = None, detector: str | None = None) -> Agent:
    from pcrgn.agents.pcrgn_agent import PcrgnAgent

    return PcrgnAgent(segmenter=segmenter, detector=detector)


AGENTS: dict[str, Callable[..., Agent]] = {"oracle": _oracle, "baseline": _baseline, "pcrgn": _pcrgn}
SEGMENTER_AGENTS = frozenset({"pcrgn"})
"""The agents whose segmenter can be chosen by name (`--segmenter`)."""
DETECTOR_AGENTS = frozenset({"pcrgn", "baseline"})
"""The agents whose grasp detector can be chosen by name (`--detector`)."""


def make_agent(name: str, segmenter: str | None = None, detector: str | None = None) -> Agent:
    """A fresh agent by its registered name, a plug-in's entry-point name or a `module:Class` spec
    (`plugins.py`); `segmenter` and `detector` pick its modules where it has a choice."""
    if name in AGENTS:
        factory = AGENTS[name]
    elif plugins.is_plugin(name):
        factory = functools.partial(plugins.make_plugin, name)
    else:
        known = ", ".join([*AGENTS, *plugins.entry_point_names()])
        raise ValueError(f"unknown agent {name!r}; known: {known}, or a class as module:Class")
    choices = {"segmenter": (segmenter, SEGMENTER_AGENTS), "detector": (detector, DETECTOR_AGENTS)}
    options = {option: value for option, (value, _) in choices.items() if value is not None}
    for option in options:
        agents = choices[option][1]
        if name not in agents:
            raise ValueError(f"agent {name!r} has no choice of {option}; --{option} applies to: {', '.join(agents)}")
    return factory(**options)
