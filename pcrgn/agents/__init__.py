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


def _pcrgn() -> Agent:
    from pcrgn.agents.pcrgn_agent import PcrgnAgent

    return PcrgnAgent()


AGENTS: dict[str, Callable[[], Agent]] = {"oracle": _oracle, "baseline": _baseline, "pcrgn": _pcrgn}


def make_agent(name: str) -> Agent:
    """A fresh agent by its registered name."""
    try:
        factory = AGENTS[name]
    except KeyError:
        raise ValueError(f"unknown agent {name!r}; known: {', '.join(AGENTS)}") from None
    return factory()
