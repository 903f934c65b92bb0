"""The challenge's socket API: the restricted unpickler, command parsing, served episodes, and a
server that survives broken clients. Socket-driven episodes scoring exactly what in-process ones
score: tests/studies/test_mrgnc_socket.py; the fuzz run: test_mrgnc_fuzz.py."""

from __future__ import annotations

import os
import pickle
import socket
import struct
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from pcrgn.bench import results
from pcrgn.cli import app
from pcrgn.mrgnc.commands import BadCommand, parse
from pcrgn.mrgnc.loopback import loopback
from pcrgn.mrgnc.safe_pickle import RefusedPickle, loads
from pcrgn.mrgnc.wire import read_frame
from pcrgn.sim.world import World


class Marker:
    """A pickle that, if it were ever run, would create a file."""

    def __init__(self, path: Path):
        self.path = path

    def __reduce__(self):
        return (os.system, (f"touch {self.path}",))


def test_plain_data_and_numeric_arrays_round_trip_on_every_protocol() -> None:
    value = {
        "grasps": np.arange(34.0).reshape(2, 17),
        "mask": np.zeros((3, 4), bool),
        "big_endian": np.array([1, 2], ">i4"),
        "fortran": np.asfortranarray(np.ones((2, 3), np.float32)),
        "empty": np.zeros((0, 17)),
        "scalar": np.float64(2.5),
        "plain": [1, 2.5, None, True, "text", b"bytes", (1, (2,))],
    }
    for protocol in (2, 3, 4, 5):
        data = pickle.dumps(value, protocol=protocol)
        got, reference = loads(data), pickle.loads(data)
        for key, item in reference.items():
            if isinstance(item, np.ndarray):
                assert got[key].dtype == item.dtype and got[key].shape == item.shape and np.array_equal(got[key], item)
            else:
                assert got[key] == item and type(got[key]) is type(item)
    assert np.dtype("i4").byteorder == "="  # the shared dtype was not touched by the '>i4' state


def test_hostile_pickles_are_refused_and_never_run(tmp_path) -> None:
    marker = tmp_path / "ran"
    deep: list = []
    for _ in range(40):
        deep = [deep, deep]  # 2**40 paths through shared references
    hostile = [
        pickle.dumps(Marker(marker)),
        pickle.dumps(np.array([Marker(marker)], dtype=object)),
        pickle.dumps(np.array(["text"])),
        pickle.dumps({1, 2}),
        pickle.dumps(deep),
        b"\x80\x04\x95",  # truncated
        b"cos\nsystem\n(S'touch " + str(marker).encode() + b"'\ntR.",  # protocol 0 GLOBAL + REDUCE
        b"(cos\nsystem\nS'touch " + str(marker).encode() + b"'\no.",  # protocol 1 OBJ
        b"\x80\x02cnumpy\nndarray\nK\x00\x85\x81.",  # NEWOBJ on ndarray
    ]
    for data in hostile:
        with pytest.raises(RefusedPickle):
            loads(data)
    assert not marker.exists()


def test_challenge_commands_parse_as_its_client_wrote_them() -> None:
    move = parse("[CONTROL]MOVE_TO_TARGET_POSE --trans [0.72,-0.09,0.0] --rot [0.0, 0.0, 0.9592, 0.2826]")
    assert move.prefix == "[CONTROL]" and move.name == "MOVE_TO_TARGET_POSE"
    assert move.numbers("--trans", 3) == (0.72, -0.09, 0.0) and move.numbers("--rot", 4)[2] == 0.9592
    sensors = parse("REQUEST_SENSOR_INFO --rgb --depth --head --pickle")
    assert sensors.flags == {"--rgb", "--depth", "--head", "--pickle"} and sensors.pickle_reply
    assert parse("REQUEST_TO_CHECK_GSP_RESULT --frame hand").words == {"--frame": "hand"}
    for bad in ("", "--rgb", "[CONTROL]MOVE_TO_TARGET_POSE --trans [1,nan,0]", "X --a [1,two]", "X stray"):
        with pytest.raises(BadCommand):
            parse(bad)
    with pytest.raises(BadCommand, match="needs --trans with 3 numbers"):
        parse("[CONTROL]MOVE_TO_TARGET_POSE --rot [0,0,0,1]").numbers("--trans", 3)


def _serve_with(world: World, pairs, clients, timeout: float = 5.0, track: str = "easy") -> dict:
    served = loopback(clients, pairs, world, track, timeout)
    return {(e["scene_seed"], e["episode_seed"]): e for e in served}


def _frame(payload: bytes) -> bytes:
    return struct.pack("i", len(payload)) + payload


def _command(sock: socket.socket, text: str) -> str:
    """The challenge client's send(): framed command, raw text reply."""
    sock.sendall(_frame(text.encode()))
    return sock.recv(2048).decode()


def test_broken_clients_fail_their_episode_and_the_server_goes_on(world: World, tmp_path) -> None:
    marker = tmp_path / "ran"
    replies: dict[str, object] = {}

    def clients(port: int) -> None:
        def connect() -> socket.socket:
            return socket.create_connection(("127.0.0.1", port), timeout=10)

        with connect() as sock:  # a negative length
            sock.sendall(struct.pack("i", -5))
            sock.recv(16)
        with connect() as sock:  # a huge length
            sock.sendall(struct.pack("i", 2**31 - 1))
            sock.recv(16)
        with connect() as sock:  # a message cut short
            sock.sendall(struct.pack("i", 100) + b"REQUEST")
        with connect() as sock:  # silence past the timeout
            sock.recv(16)
        with connect() as sock:  # the challenge's own client, then a hostile pickle, then gone mid-episode
            replies["instruction"] = _command(sock, "REQUEST_FOR_INST")
            replies["arm"] = _command(sock, "[MOVEIT]SET_ARM_JOINT_VALUE --pose [0.05, 4.97, 3.16]")
            replies["unknown"] = _command(sock, "REQUEST_TELEPORT")
            sock.sendall(_frame(b"1"))
            sock.sendall(_frame(pickle.dumps(Marker(marker))))
            replies["pickle"] = sock.recv(2048).decode()
            sock.sendall(_frame(b"REQUEST_MAP"))
            replies["map"] = loads(read_frame(sock, 1 << 26))
        with connect() as sock:  # a good client after all that
            replies["arrival"] = _command(sock, "REQUEST_TO_CHECK_NAV_RESULT")

    pairs = [(0, e) for e in range(6)]
    served = _serve_with(world, pairs, clients, timeout=0.5)
    failures = [served[pair]["failure"] for pair in pairs]
    assert all(served[pair]["state"] == "FAILED" for pair in pairs)
    assert "malformed header: message length -5" in failures[0] and "message length 2147483647" in failures[1]
    assert "truncated message: the connection closed after 7 of 100 bytes" in failures[2]
    assert "no message before the timeout" in failures[3]
    assert "disconnected in START_NAV" in failures[4]
    assert "arrival declared" in failures[5] and replies["arrival"].split("][")[-1].startswith("TASK_FAILED]")
    assert replies["instruction"].startswith("Go to the ")
    assert replies["arm"].endswith("FAILURE") and "SET_ARM_JOINT_VALUE needs --pose with 7 numbers" in replies["arm"]
    assert "[UNKNOWN_COMMAND]" in replies["unknown"]
    assert "[REFUSED_PICKLE] refused global posix.system" in replies["pickle"] and not marker.exists()
    assert replies["map"]["map"]["data"].dtype == np.int8 and "global_map" in replies["map"]


def test_normal_track_refuses_segmentation_over_the_socket(world: World) -> None:
    replies = {}

    def clients(port: int) -> None:
        with socket.create_connection(("127.0.0.1", port), timeout=10) as sock:
            sock.sendall(_frame(b"REQUEST_SENSOR_INFO --seg --head"))
            replies["seg"] = loads(read_frame(sock, 1 << 26))
            sock.sendall(_frame(b"REQUEST_SENSOR_INFO --rgb --depth --pc --hand"))
            replies["hand"] = loads(read_frame(sock, 1 << 26))

    _serve_with(world, [(0, 0)], clients, timeout=0.5, track="normal")
    assert replies["seg"]["error"] == "SegmentationRefused"
    hand = replies["hand"]
    assert hand["rgb_hand"]["data"].shape == (240, 320, 3) and hand["pc_full_hand"]["data"].shape[1] == 3
    assert hand["camera_hand"]["pose"].shape == (4, 4) and "seg_hand" not in hand


def test_cli_serve_refuses_a_taken_port_in_one_line(tmp_path) -> None:
    with socket.create_server(("127.0.0.1", 0)) as taken:
        port = str(taken.getsockname()[1])
        result = CliRunner().invoke(app, ["serve", "--seeds", "0", "--port", port, "--out", str(tmp_path / "r.json")])
    assert result.exit_code == 2 and "cannot listen on 127.0.0.1" in result.output


def test_served_results_resume_and_validate(world: World, tmp_path) -> None:
    out = tmp_path / "served.json"

    def declare(port: int, count: int) -> None:
        for _ in range(count):
            with socket.create_connection(("127.0.0.1", port), timeout=10) as sock:
                _command(sock, "REQUEST_TO_CHECK_NAV_RESULT")

    loopback(lambda port: declare(port, 1), [(0, 0)], world, out=out)
    served = loopback(lambda port: declare(port, 1), [(0, 0), (0, 1)], world, out=out)  # only (0, 1) is new
    data = results.read(out)
    assert data["agent"] == "remote" and [e["episode_seed"] for e in data["episodes"]] == [0, 1]
    assert [e["episode_seed"] for e in served] == [0, 1]
