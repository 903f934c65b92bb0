"""The challenge's framing: a 4-byte native-int length, then the payload.

Agents send every message framed: a UTF-8 command, or a pickle (grasp poses). The server
answers a command with raw UTF-8 text or with a framed pickle, as the challenge's did; a
request that ends in `--pickle` is always answered with a framed pickle (what `client.py`
uses, since raw text has no length). Every read is bounded: a length outside 0..limit, a
connection that closes mid-message or stalls past the socket's timeout raise `WireError`.
"""

from __future__ import annotations

import pickle
import socket
import struct

HEADER = struct.Struct("i")
"""struct.pack("i", n), as the challenge's client and server wrote it."""
MAX_MESSAGE = 1 << 20
"""The largest message a client may send (bytes): commands and grasp pickles are far smaller."""
MAX_REPLY = 1 << 30
"""The largest reply a client accepts (bytes): frames of 4096x4096 cameras fit."""
PICKLE_PROTOCOL = 4
"""Replies are pickled with protocol 4, which the challenge's Python 3.8 clients read."""


class WireError(ConnectionError):
    """The peer broke the framing: a bad length, a truncated message, a stall or a closed socket."""


class Disconnected(WireError):
    """The peer closed the connection between messages."""


def recv_exact(sock: socket.socket, size: int, what: str = "message", start: bytes = b"") -> bytes:
    """Exactly `size` bytes (the first of them `start`, already read); WireError when the peer
    closes or stalls first."""
    data = bytearray(start)
    while len(data) < size:
        try:
            chunk = sock.recv(min(size - len(data), 1 << 20))
        except TimeoutError:
            raise WireError(f"truncated {what}: {len(data)} of {size} bytes before the timeout") from None
        if not chunk:
            raise WireError(f"truncated {what}: the connection closed after {len(data)} of {size} bytes")
        data += chunk
    return bytes(data)


def read_frame(sock: socket.socket, limit: int = MAX_MESSAGE) -> bytes:
    """One framed message; Disconnected when the peer closed cleanly before it began."""
    try:
        first = sock.recv(HEADER.size)
    except TimeoutError:
        raise WireError("no message before the timeout") from None
    if not first:
        raise Disconnected("the peer closed the connection")
    header = recv_exact(sock, HEADER.size, "header", first)
    (size,) = HEADER.unpack(header)
    if not 0 <= size <= limit:
        raise WireError(f"malformed header: message length {size} outside 0..{limit}")
    return recv_exact(sock, size)


def write_frame(sock: socket.socket, payload: bytes) -> None:
    sock.sendall(HEADER.pack(len(payload)) + payload)


def write_pickle(sock: socket.socket, value: object) -> None:
    write_frame(sock, pickle.dumps(value, protocol=PICKLE_PROTOCOL))
