"""The agent interface: `reset(task)`, then `run(client)` drives the episode through requests."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

from pcrgn.bench.protocol import Client
from pcrgn.bench.tasks import Task


class Agent(ABC):
    """A find-grasp-place agent. `privileged` agents may read ground truth (and are marked so)."""

    name: ClassVar[str]
    privileged: ClassVar[bool] = False

    def reset(self, task: Task) -> None:
        """Forget the previous episode and take the new task."""
        self.task = task

    @abstractmethod
    def run(self, client: Client) -> None:
        """Drive one episode to its end (or until it gives up)."""

    def provenance(self) -> dict[str, str | None]:
        """What the results file records of what this agent runs with, such as its weights' hashes:
        a run resumes a file only when they match. None of it by default."""
        return {}
