"""Agents behind one interface, registered by name in one place."""

from __future__ import annotations

from collections.abc import Callable

from pcrgn.agents.base import Agent


def _oracle() -> Agent:
    from pcrgn.agents.oracle import OracleAgent

    return OracleAgent()


def _baseline() -> Agent:
    from pcrgn.agents.baseline import BaselineAgent

    return BaselineAgent()


def _pcrgn(segmenter: str | None = None) -> Agent:
    from pcrgn.agents.pcrgn_agent import PcrgnAgent

    return PcrgnAgent(segmenter=segmenter)


AGENTS: dict[str, Callable[..., Agent]] = {"oracle": _oracle, "baseline": _baseline, "pcrgn": _pcrgn}
SEGMENTER_AGENTS = frozenset({"pcrgn"})
"""The agents whose segmenter can be chosen by name (`--segmenter`)."""


def make_agent(name: str, segmenter: str | None = None) -> Agent:
    """A fresh agent by its registered name; `segmenter` picks its segmenter where it has a choice."""
    try:
        factory = AGENTS[name]
    except KeyError:
        raise ValueError(f"unknown agent {name!r}; known: {', '.join(AGENTS)}") from None
    if segmenter is None:
        return factory()
    if name not in SEGMENTER_AGENTS:
        raise ValueError(
            f"agent {name!r} has no choice of segmenter; --segmenter applies to: {', '.join(SEGMENTER_AGENTS)}"
        )
    return factory(segmenter=segmenter)
