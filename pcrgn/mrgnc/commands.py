"""The challenge's command strings, parsed: `[PREFIX]NAME --flag --key [v1,v2,...] --key value`.

The names, prefixes and flags are those of the MRGNC task server; `session.HANDLERS` holds those
served and `REFUSED` those refused, with the reason (`docs/mrgnc_socket.md` lists both).
Parsing is strict: a list value must hold finite numbers, a value flag needs its value, and
any error is one line naming the command.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

PREFIXES = ("[CONTROL]", "[MOVEIT]", "[TF]", "[WEBOTS_INFO]")
DISCONNECT = "!DISCONNECT"
"""Ends the connection, as closing the socket does."""
PICKLE_FLAG = "--pickle"
"""Appended to any request: the reply is a framed pickled dict (PCRGN's extension)."""

GRASP_TOLERANCE_FLAG = "--grasp-tolerance"
"""Given to SET_EEF_POSE: the hand must reach within the grasp tolerance (2 mm, 0.02 rad) instead of
MoveIt's (PCRGN's extension: `Client.move_hand` over the socket)."""

REFUSED = {
    "SET_GRIPPER_JOINT_VALUE": "the gripper is not commanded directly: it closes when grasps are checked",
    "GET_GRIPPER_JOINT_VALUE": "the gripper is not commanded directly: it closes when grasps are checked",
    "LOOKUP_TRANSFORM": "TF is not served: every sensor reply carries its camera's pose in the map frame",
    "TRANSFORM_POSE": "TF is not served: every sensor reply carries its camera's pose in the map frame",
    "START_KEYBOARD_CONTROL": "keyboard control is not served",
    "REQUEST_LASER": "this robot has no laser scanner",
    "REQUEST_FRONT_DEPTH": "this robot has no front depth camera: request --depth --head",
    "REQUEST_CAMERA_INFO": "use REQUEST_SENSOR_INFO --rgb --pc --hand (intrinsics come under camera_hand)",
    "REQUEST_SEGMAP_HEAD": "use REQUEST_SENSOR_INFO --seg --head",
    "REQUEST_SEGMAP_HAND": "use REQUEST_SENSOR_INFO --seg --hand",
}
"""Commands of the challenge's server that are refused, with the reply's reason."""
MAX_LIST = 64
"""The most numbers a list value may hold (a 4x4 matrix is 16)."""

_TOKEN = re.compile(r"\[[^\]]*\]|\S+")


class BadCommand(ValueError):
    """A command that cannot be parsed; the message says why."""


@dataclass(frozen=True)
class Command:
    """One parsed request."""

    prefix: str
    name: str
    flags: frozenset[str] = frozenset()
    """Bare flags such as --rgb."""
    lists: dict[str, tuple[float, ...]] = field(default_factory=dict)
    """Flags with a bracketed list, such as --trans [x,y,z]."""
    words: dict[str, str] = field(default_factory=dict)
    """Flags with one word, such as --frame hand."""

    @property
    def pickle_reply(self) -> bool:
        return PICKLE_FLAG in self.flags

    def numbers(self, key: str, count: int) -> tuple[float, ...]:
        """The list value of `key`, which must hold `count` numbers."""
        values = self.lists.get(key)
        if values is None or len(values) != count:
            raise BadCommand(f"{self.name} needs {key} with {count} numbers, as [{', '.join(['v'] * count)}]")
        return values

    def number(self, key: str) -> float:
        """The one-number value of `key` (as a word or a one-item list)."""
        if key in self.lists and len(self.lists[key]) == 1:
            return self.lists[key][0]
        return _number(self.words.get(key), key, self.name)


def _number(text: str | None, key: str, name: str) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise BadCommand(f"{name} needs {key} followed by a number") from None
    if not math.isfinite(value):
        raise BadCommand(f"{name}: {key} must be finite, got {text}")
    return value


def _numbers(text: str, key: str, name: str) -> tuple[float, ...]:
    items = [item.strip() for item in text[1:-1].split(",")]
    items = [] if items == [""] else items
    if len(items) > MAX_LIST:
        raise BadCommand(f"{name}: {key} holds more than {MAX_LIST} numbers")
    return tuple(_number(item, key, name) for item in items)


def parse(text: str) -> Command:
    """The command `text` spells; BadCommand when it is malformed."""
    prefix = next((p for p in PREFIXES if text.startswith(p)), "")
    tokens = _TOKEN.findall(text[len(prefix) :])
    if not tokens or tokens[0].startswith("-"):
        raise BadCommand(f"empty command {text[:80]!r}")
    name, flags, lists, words = tokens[0], set(), {}, {}
    index = 1
    while index < len(tokens):
        key = tokens[index]
        if not key.startswith("--"):
            raise BadCommand(f"{name}: unexpected {key[:40]!r} (flags start with --)")
        value = tokens[index + 1] if index + 1 < len(tokens) else None
        if value is not None and value.startswith("["):
            lists[key] = _numbers(value, key, name)
            index += 2
        elif value is not None and not value.startswith("--"):
            words[key] = value
            index += 2
        else:
            flags.add(key)
            index += 1
    return Command(prefix, name, frozenset(flags), lists, words)
