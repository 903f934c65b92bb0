"""Recording an episode for its pictures: every frame the agent received, at its episode time.

The demo's animation and the report's replay page show frames against the stage and clock of
the result record, which are on the episode's clock; a frame's own `time` is simulated time
only, so the recorder also notes the episode clock at each capture.
"""

from __future__ import annotations

from dataclasses import dataclass

from pcrgn.agents.base import Agent
from pcrgn.bench.protocol import Client
from pcrgn.bench.tasks import Task
from pcrgn.geometry.frame import Frame
from pcrgn.runner.run import EvalConfig, run_episode
from pcrgn.sim.world import World


@dataclass(frozen=True)
class Capture:
    """One frame the agent received, and the episode time (s) when it received it."""

    frame: Frame
    time: float


class Recorder(Agent):
    """An agent wrapped so that the episode runs as it would, with every frame kept."""

    name = "recorder"

    def __init__(self, agent: Agent):
        self.agent = agent
        self.captures: list[Capture] = []
        self._client: Client | None = None

    @property
    def privileged(self) -> bool:  # the results record the wrapped agent's privilege
        return self.agent.privileged

    @property
    def segmenter(self) -> object:
        return getattr(self.agent, "segmenter", None)

    def reset(self, task: Task) -> None:
        self.agent.reset(task)

    def run(self, client: Client) -> None:
        self._client = client
        self.agent.run(client)

    def observe(self, frame: Frame) -> None:
        """The episode's observer: keep the frame with the episode clock's time."""
        self.captures.append(Capture(frame, self._client.time() if self._client else frame.time))


def record_episode(
    config: EvalConfig, scene_seed: int, episode_seed: int, world: World | None = None, agent: Agent | None = None
) -> tuple[dict, Recorder]:
    """Run one episode as `pcrgn eval` would and return its result record and the recording."""
    recorder = Recorder(agent or config.build_agent())
    result = run_episode(config, scene_seed, episode_seed, world, agent=recorder, observer=recorder.observe)
    return result, recorder
