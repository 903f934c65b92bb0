"""A bounded loopback fuzz of `pcrgn serve`: malformed frames, mangled commands and hostile pickles.

One episode per connection, as the server runs them. Each connection sends a seeded mix of
messages, then ends one of the ways a broken client ends (a bad header, a cut message, silence,
a disconnect). Every hostile pickle would create a canary file if anything ran it. The run
passes when every episode is recorded, no exception other than the protocol's own escaped the
server, no canary exists, and a well-behaved agent served afterwards scores exactly as in process.
The run recorded in `studies/mrgnc_socket/mrgnc_fuzz.json` is the slow case here (`-m slow`).
"""

from __future__ import annotations

import collections
import pickle
import re
import socket
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from pcrgn.agents import make_agent
from pcrgn.geometry.camera import Intrinsics
from pcrgn.mrgnc.client import drive
from pcrgn.mrgnc.commands import DISCONNECT, GRASP_TOLERANCE_FLAG, REFUSED
from pcrgn.mrgnc.loopback import differences, loopback
from pcrgn.mrgnc.session import HANDLERS
from pcrgn.mrgnc.wire import HEADER, write_frame
from pcrgn.runner.run import EvalConfig, run_episode
from pcrgn.sim.world import World, WorldConfig

FLAGS = (
    "--rgb",
    "--depth",
    "--seg",
    "--pc",
    "--head",
    "--hand",
    "--laser",
    "--map",
    "--global",
    "--local",
    "--pickle",
    GRASP_TOLERANCE_FLAG,
)
VALUE_FLAGS = ("--trans", "--rot", "--yaw", "--pose", "--matrix", "--goal", "--frame", "--tolerance_rot")
TAG = re.compile(rb"\]\[([A-Za-z_]+)\] ")
"""The tag of a text reply, `[peer][TAG] message`."""
ENDINGS = ("close", "disconnect", "negative length", "huge length", "cut message", "cut header", "silence")
EXPECTED_FAILURES = (
    "ClientError",  # the protocol's own: framing, timeouts, disconnects
    "",  # the referee's (no exception): out-of-order or failed checks
)


class _Canary:
    """Pickles as a call of `function(*args)` (then `state` set on the result): what a hostile client sends."""

    def __init__(self, function: object, *args: object, state: object = None):
        self.function, self.args, self.state = function, args, state

    def __reduce__(self):
        return (self.function, self.args) if self.state is None else (self.function, self.args, self.state)


def hostile_pickles(canary: Path) -> dict[str, bytes]:
    """Named pickles that would run code, build objects or exhaust memory if loaded naively."""
    import builtins
    import os
    import subprocess

    from numpy._core import multiarray, numeric

    touch = f"touch {canary}"
    grasp = pickle.dumps(np.zeros((2, 17)), protocol=4)
    deep: list = []
    for _ in range(48):
        deep = [deep, deep]
    ndarray = b"cnumpy\nndarray\n"
    return {
        "os.system": pickle.dumps(_Canary(os.system, touch)),
        "subprocess.call": pickle.dumps(_Canary(subprocess.call, ["touch", str(canary)])),
        "builtins.exec": pickle.dumps(_Canary(builtins.exec, f"open({str(canary)!r}, 'w')")),
        "builtins.eval": pickle.dumps(_Canary(builtins.eval, f"open({str(canary)!r}, 'w')")),
        "object array": pickle.dumps(np.array([_Canary(os.system, touch)], dtype=object)),
        "string array": pickle.dumps(np.array(["x" * 64])),
        "record array": pickle.dumps(np.zeros(2, dtype=[("a", "f8"), ("b", "i4")])),
        "set": pickle.dumps({1, 2, 3}),
        "shared-reference bomb": pickle.dumps(deep),
        "INST opcode": b"(S'" + touch.encode() + b"'\nios\nsystem\n.",
        "OBJ opcode": b"(cos\nsystem\nS'" + touch.encode() + b"'\no.",
        "NEWOBJ huge ndarray": b"\x80\x02" + ndarray + b"J\x00\xe4\x0bT\x85\x81.",
        "REDUCE ndarray": pickle.dumps(_Canary(np.ndarray, (10**10,))),
        "reconstruct huge": pickle.dumps(_Canary(multiarray._reconstruct, np.ndarray, (10**10,), b"b")),
        "frombuffer mismatch": pickle.dumps(_Canary(numeric._frombuffer, b"a" * 8, np.dtype("f8"), (10**10,), "C")),
        "array state mismatch": pickle.dumps(
            _Canary(multiarray._reconstruct, np.ndarray, (0,), b"b", state=(1, (10**10,), np.dtype("f8"), False, b""))
        ),
        "dtype with fields": pickle.dumps(
            _Canary(np.dtype, "f8", False, True, state=(3, "<", None, ("a",), {"a": (np.dtype("f8"), 0)}, 8, 1, 16))
        ),
        "extension code": b"\x80\x02\x82\x01.",
        "persistent id": b"Pfoo\n.",
        "truncated grasp": grasp[: len(grasp) // 2],
        "protocol 0 global": b"c__builtin__\nglobals\n)R.",
    }


def _flipped(data: bytes, rng: np.random.Generator) -> bytes:
    """`data` with a few random bytes changed."""
    mangled = bytearray(data)
    for index in rng.integers(0, len(mangled), size=int(rng.integers(1, 6))):
        mangled[index] = int(rng.integers(256))
    return bytes(mangled)


def _number(rng: np.random.Generator) -> str:
    return str(rng.choice(["nan", "inf", "-inf", "1e308", "-0", "x", "", "0.5", str(rng.normal() * 5), "1e-320"]))


def _command(rng: np.random.Generator) -> bytes:
    """A served or refused command with random flags and values, sometimes cut or garbled."""
    names = [prefix + name for prefix, name in HANDLERS] + list(REFUSED)
    parts = [str(rng.choice(names))]
    for _ in range(int(rng.integers(0, 5))):
        if rng.random() < 0.5:
            parts.append(str(rng.choice(FLAGS)))
        else:
            values = ",".join(_number(rng) for _ in range(int(rng.integers(0, 20))))
            parts += [str(rng.choice(VALUE_FLAGS)), f"[{values}]" if rng.random() < 0.8 else values]
    text = " ".join(parts)
    if rng.random() < 0.1:
        text = text[: int(rng.integers(0, len(text) + 1))]
    if rng.random() < 0.05:
        text += "\u00e9\u2603" * int(rng.integers(1, 50))
    return text.encode()


def _messages(rng: np.random.Generator, count: int, pickles: dict[str, bytes]) -> list[tuple[str, bytes]]:
    """(kind, payload) pairs for one connection."""
    grasp = pickle.dumps(np.zeros((2, 17)), protocol=4)
    out = []
    for _ in range(count):
        kind = str(rng.choice(["random bytes", "command", "hostile pickle", "mangled pickle", "grasp count"]))
        if kind == "random bytes":
            payload = rng.integers(0, 256, size=int(rng.integers(0, 2048)), dtype=np.uint8).tobytes()
        elif kind == "command":
            payload = _command(rng)
        elif kind == "hostile pickle":
            payload = pickles[str(rng.choice(list(pickles)))]
        elif kind == "mangled pickle":
            payload = _flipped(grasp, rng)
        else:
            payload = str(int(rng.integers(0, 100))).encode()
        if kind.endswith("pickle") and rng.random() < 0.8:
            out.append(("grasp count", b"1"))  # announced, so that the server unpickles it
        out.append((kind, payload))
    return out


def _drain(sock: socket.socket, tally: dict) -> None:
    """Read replies until the server closes the connection; count their bytes and text tags."""
    try:
        while chunk := sock.recv(1 << 16):
            tally["bytes received"] += len(chunk)
            tally["text replies"].update(tag.decode() for tag in TAG.findall(chunk))
    except OSError:
        pass


def _fuzz_connection(port: int, rng: np.random.Generator, count: int, pickles: dict, tally: dict) -> None:
    with socket.create_connection(("127.0.0.1", port), timeout=30) as sock:
        reader = threading.Thread(target=_drain, args=(sock, tally))
        reader.start()
        ending = str(rng.choice(ENDINGS))
        try:
            for kind, payload in _messages(rng, count, pickles):
                write_frame(sock, payload)
                tally["messages"][kind] += 1
                tally["bytes sent"] += len(payload) + HEADER.size
            ends = {
                "disconnect": HEADER.pack(len(DISCONNECT)) + DISCONNECT.encode(),
                "negative length": HEADER.pack(-1),
                "huge length": HEADER.pack(2**31 - 1),
                "cut message": HEADER.pack(64) + b"REQUEST_MAP",
                "cut header": b"\x05\x00",
            }
            if ending in ends:
                sock.sendall(ends[ending])
            if ending != "silence":
                sock.shutdown(socket.SHUT_WR)
        except OSError:  # the server ended the episode (a failed check) and closed first
            tally["closed by the server first"] += 1
        tally["endings"][ending] += 1
        reader.join()


def run_fuzz(connections: int, messages: int, seed: int, timeout: float, world: World) -> dict:
    """Fuzz `connections` episodes, then serve one well-behaved baseline episode; the figures."""
    with tempfile.TemporaryDirectory(prefix="pcrgn-fuzz-") as folder:
        return _fuzz(connections, messages, seed, timeout, world, Path(folder) / "canary")


def _fuzz(connections: int, messages: int, seed: int, timeout: float, world: World, canary: Path) -> dict:
    pickles = hostile_pickles(canary)
    tally: dict = {
        "messages": collections.Counter(),
        "endings": collections.Counter(),
        "bytes sent": 0,
        "bytes received": 0,
        "text replies": collections.Counter(),
        "closed by the server first": 0,
    }
    pairs = [(0, episode) for episode in range(connections + 1)]

    def clients(port: int) -> None:
        for index in range(connections):
            _fuzz_connection(port, np.random.default_rng([seed, index]), messages, pickles, tally)
        drive(make_agent("baseline"), port=port)

    started = time.perf_counter()
    episodes = loopback(clients, pairs, world, timeout=timeout)
    seconds = time.perf_counter() - started
    fuzzed, good = episodes[:-1], episodes[-1]
    unexpected = [e["error"] for e in fuzzed if (e["error"] or "").split(":")[0] not in EXPECTED_FAILURES]
    config = EvalConfig("baseline", "easy", clock="sim", robot=world.config.robot_kind)
    same = not differences(run_episode(config, *pairs[-1], world), good)
    reasons = collections.Counter(_reason(e["failure"]) for e in fuzzed)
    return {
        "connections": connections,
        "messages per connection": messages,
        "seed": seed,
        "timeout_s": timeout,
        "seconds": round(seconds, 1),
        "messages sent": dict(tally["messages"]),
        "hostile pickle kinds": sorted(pickles),
        "endings": dict(tally["endings"]),
        "bytes sent": tally["bytes sent"],
        "bytes received": tally["bytes received"],
        "text replies by tag": dict(tally["text replies"]),
        "closed by the server first": tally["closed by the server first"],
        "episodes recorded": len(fuzzed),
        "episode outcomes": dict(reasons),
        "unexpected server errors": unexpected,
        "canary files": len(list(canary.parent.glob("canary*"))),
        "served afterwards: baseline scores as in process": same,
        "served afterwards: total": good["total"],
    }


def _reason(failure: str | None) -> str:
    """A failure's class, without its numbers."""
    if failure is None:
        return "none"
    for key in (
        "malformed header",
        "truncated header",
        "truncated message",
        "no message before the timeout",
        DISCONNECT,
        "disconnected",
        "out of order",
        "arrival declared",
        "scored 0",
        "placement requested",
    ):
        if key in failure:
            return key
    return failure[:60]


@pytest.mark.parametrize(
    ("connections", "messages", "seed", "timeout"),
    [
        (8, 20, 1, 0.3),
        pytest.param(300, 50, 0, 0.5, marks=pytest.mark.slow, id="the recorded run"),  # about 45 s
    ],
)
def test_a_fuzz_run_finds_nothing(world: World, connections: int, messages: int, seed: int, timeout: float) -> None:
    _finds_nothing(run_fuzz(connections, messages, seed, timeout, world), connections)


def test_a_fuzz_run_on_the_arm_finds_nothing() -> None:
    """The arm's commands (joints, lift, hand pose) fuzzed where they are served, on MOMA's arm."""
    camera = Intrinsics.default(64, 48)
    moma = World(WorldConfig(head_camera=camera, hand_camera=camera, robot_kind="moma"))
    _finds_nothing(run_fuzz(4, 40, 2, 0.3, moma), 4)


def _finds_nothing(figures: dict, connections: int) -> None:
    assert figures["episodes recorded"] == connections and figures["unexpected server errors"] == []
    assert figures["canary files"] == 0 and figures["served afterwards: baseline scores as in process"]
