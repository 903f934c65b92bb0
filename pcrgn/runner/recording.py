"""Recording an episode for its pictures: every frame the agent received, at its episode time.

The demo's animation and the report's replay page show frames against the stage and clock of
the result record, which are on the episode's clock; a frame's own `time` is simulated time
only, so the recorder also notes the episode clock at each capture.

With MOMA's arm the recorder also keeps the world's state at the start, after the grasps are
submitted and after the placement (`moments`), for the demo's pictures of the robot in its house:
it passes the agent a client that forwards every request and notes the world after those two.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from pcrgn.agents.base import Agent
from pcrgn.bench.protocol import Client
from pcrgn.bench.tasks import Task
from pcrgn.geometry.frame import Frame
from pcrgn.runner.run import EvalConfig, run_episode
from pcrgn.sim.world import World
from pcrgn.viz.robot import Moment, capture_moment

MOMENTS = {"submit_grasps": "grasps submitted", "request_place": "placement"}
"""The scored requests after which the recorder keeps the world's state, and their captions."""


@dataclass(frozen=True)
class Capture:
    """One frame the agent received, and the episode time (s) when it received it."""

    frame: Frame
    time: float


class MomentsClient:
    """A client that forwards every request to `client` and calls `note` with a caption after each
    of the `MOMENTS` requests that returns."""

    def __init__(self, client: Client, note: Callable[[str], None]):
        self._client, self._note = client, note

    def __getattr__(self, name: str) -> object:
        value = getattr(self._client, name)
        if name not in MOMENTS:
            return value

        def noted(*args: object, **kwargs: object) -> object:
            reply = value(*args, **kwargs)
            self._note(MOMENTS[name])
            return reply

        return noted


class Recorder(Agent):
    """An agent wrapped so that the episode runs as it would, with every frame kept, and with a
    `world`, the world's state at its moments."""

    name = "recorder"

    def __init__(self, agent: Agent, world: World | None = None):
        self.agent = agent
        self.captures: list[Capture] = []
        self.moments: list[Moment] = []
        """The world at the start, after the grasps and after the placement (only with a `world`)."""
        self._world = world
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
        if self._world is None:
            self.agent.run(client)
            return
        self._note("start")
        self.agent.run(MomentsClient(client, self._note))

    def _note(self, what: str) -> None:
        """Keep the world's state now, captioned with `what` and the episode time."""
        self.moments.append(capture_moment(self._world, f"{what}, t = {self._client.time():.1f} s"))

    def observe(self, frame: Frame) -> None:
        """The episode's observer: keep the frame with the episode clock's time."""
        self.captures.append(Capture(frame, self._client.time() if self._client else frame.time))


def record_episode(
    config: EvalConfig, scene_seed: int, episode_seed: int, world: World | None = None, agent: Agent | None = None
) -> tuple[dict, Recorder]:
    """Run one episode as `pcrgn eval` would and return its result record and the recording (with
    the world's moments where the run has MOMA's arm)."""
    world = world or config.build_world()
    recorder = Recorder(agent or config.build_agent(), world if config.robot == "moma" else None)
    result = run_episode(config, scene_seed, episode_seed, world, agent=recorder, observer=recorder.observe)
    return result, recorder
