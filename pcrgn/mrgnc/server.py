"""`pcrgn serve`: the challenge's task server over TCP, one episode per client connection.

The episodes run in order. For each, the server accepts one connection and runs the episode
with `run_episode`, the agent being the connection (`SocketAgent`): so the referee, the clocks
and the record are those of `pcrgn eval`, and the results file is written (after every
episode, resumable) as `pcrgn eval` writes it. A client that breaks the framing, stalls past the
timeout or disconnects mid-episode fails that episode with the reason; the server goes on to
the next.
"""

from __future__ import annotations

import contextlib
import socket
from collections.abc import Callable
from pathlib import Path

from pcrgn.agents.base import Agent
from pcrgn.bench import results
from pcrgn.bench.protocol import Client
from pcrgn.mrgnc.commands import DISCONNECT
from pcrgn.mrgnc.session import Reply, Session
from pcrgn.mrgnc.wire import Disconnected, WireError, read_frame, write_pickle
from pcrgn.runner.run import EvalConfig, run_episode
from pcrgn.sim.world import World

AGENT_NAME = "remote"
"""What the results file records as the agent: whatever the clients ran."""
DEFAULT_TIMEOUT = 120.0
"""Seconds a client may stay silent (mid-message included) before its episode fails."""


class ClientError(RuntimeError):
    """The client broke the protocol or left mid-episode; the episode fails with this reason."""


class SocketAgent(Agent):
    """An episode's agent that is a client connection: its requests are served until the episode ends."""

    name = AGENT_NAME

    def __init__(self, connection: socket.socket, peer: object, config: EvalConfig):
        self.connection, self.peer, self.config = connection, peer, config

    def run(self, client: Client) -> None:
        session = Session(client, self.config.track, self.config.clock)
        while not session.over:
            try:
                payload = read_frame(self.connection)
            except Disconnected:
                raise ClientError(f"the client disconnected in {client.state}") from None
            except WireError as error:
                raise ClientError(str(error)) from None
            reply = session.handle(payload)
            if session.closing:
                raise ClientError(f"the client disconnected ({DISCONNECT}) in {client.state}")
            if reply is not None:
                self._send(reply)

    def _send(self, reply: Reply) -> None:
        try:
            if reply.as_pickle or (reply.plain is not None and not isinstance(reply.plain, str)):
                write_pickle(self.connection, reply.as_dict() if reply.as_pickle else reply.plain)
            else:
                text = reply.plain if reply.plain is not None else f"[{self.peer}][{reply.tag}] {reply.message}"
                self.connection.sendall(text.encode("utf-8"))
        except OSError as error:
            raise ClientError(f"the reply could not be sent ({error})") from None


def served_header(config: EvalConfig) -> dict:
    """The results header of served episodes: the clients' agents are out of sight, so the file
    records no agent provenance."""
    return config.header(agent_provenance={})


def listen(host: str, port: int) -> socket.socket:
    """A listening TCP socket; OSError (port taken, bad address) before any episode runs."""
    return socket.create_server((host, port), backlog=8)


def serve(
    listener: socket.socket,
    config: EvalConfig,
    pairs: list[tuple[int, int]],
    out: Path,
    timeout: float = DEFAULT_TIMEOUT,
    world: World | None = None,
    on_episode: Callable[[dict], None] | None = None,
) -> dict:
    """Serve the (scene seed, episode seed) pairs not yet in `out`, one connection each, in order;
    returns the final results, as `runner.evaluate.evaluate` does."""
    header = served_header(config)
    episodes = results.load(out, header)
    world = world or config.build_world()
    for scene_seed, episode_seed in results.pending(episodes, pairs):
        connection, peer = listener.accept()
        with connection:
            connection.settimeout(timeout)
            agent = SocketAgent(connection, peer, config)
            episode = run_episode(config, scene_seed, episode_seed, world, agent=agent)
            with contextlib.suppress(OSError):  # the client may have gone already
                connection.shutdown(socket.SHUT_RDWR)
        episodes.append(episode)
        results.save(out, header, episodes)
        if on_episode:
            on_episode(episode)
    results.save(out, header, episodes)
    return results.results_of(header, episodes)
