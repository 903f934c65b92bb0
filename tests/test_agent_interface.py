"""The agent interface: both clients implement every request of `bench.protocol.Client` with its
signature, and an agent's imports (the interface, the socket client, the examples) need no MuJoCo."""

from __future__ import annotations

import inspect
import subprocess
import sys
import textwrap
from pathlib import Path

from pcrgn.bench.episode_client import EpisodeClient, EpisodePrivilegedView
from pcrgn.bench.protocol import Client, PrivilegedView
from pcrgn.mrgnc.client import RemoteClient

ROOT = Path(__file__).resolve().parents[1]


def _members(protocol: type) -> dict[str, object]:
    """The protocol's public members: its requests (functions) and its read-only data (properties)."""
    return {name: member for name, member in vars(protocol).items() if not name.startswith("_")}


def _type_of(cls: type, name: str) -> str | None:
    """What `cls` declares for the data member `name`: a property's return annotation or a class
    annotation of an attribute set in `__init__`; None when it declares neither."""
    member = inspect.getattr_static(cls, name, None)
    if isinstance(member, property):
        return inspect.signature(member.fget).return_annotation
    return inspect.get_annotations(cls).get(name)


def mismatches(protocol: type, cls: type) -> list[str]:
    """Each member of `protocol` that `cls` lacks or declares with another signature or type."""
    found = []
    for name, member in _members(protocol).items():
        if isinstance(member, property):
            want, have = inspect.signature(member.fget).return_annotation, _type_of(cls, name)
        else:
            own = inspect.getattr_static(cls, name, None)
            want, have = inspect.signature(member), inspect.signature(own) if inspect.isfunction(own) else None
        if have != want:
            found.append(f"{cls.__name__}.{name}: {have} is not {protocol.__name__}'s {want}")
    return found


def test_both_clients_implement_every_request_of_the_protocol():
    assert len(_members(Client)) == 29
    assert mismatches(Client, EpisodeClient) == []
    assert mismatches(Client, RemoteClient) == []


def test_the_episode_gives_privileged_agents_the_whole_privileged_view():
    assert mismatches(PrivilegedView, EpisodePrivilegedView) == []


def test_a_client_that_lacks_a_request_or_changes_one_is_caught():
    def move_to(self, x: float, y: float) -> None:
        """Forgets the yaw and the Move it returns."""

    members = {k: v for k, v in vars(EpisodeClient).items() if k not in ("look", "state")}
    broken = type("Broken", (), members | {"move_to": move_to})
    assert [line.split(":")[0] for line in mismatches(Client, broken)] == [
        "Broken.state",
        "Broken.move_to",
        "Broken.look",
    ]


BLOCK_MUJOCO = """
import importlib, sys

class Refuse:
    tried = []

    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] == "mujoco":
            Refuse.tried.append(name)
            raise ImportError(f"{name} is blocked")
        return None

sys.meta_path.insert(0, Refuse())
for module in sys.argv[1:]:
    importlib.import_module(module)
print("tried:", Refuse.tried, "loaded:", sorted(m for m in sys.modules if m.split(".")[0] == "mujoco"))
"""


def _import_without_mujoco(*modules: str) -> subprocess.CompletedProcess:
    """Import `modules` in a fresh interpreter (run from the repository root) where any import
    of mujoco raises ImportError and is recorded."""
    command = [sys.executable, "-c", textwrap.dedent(BLOCK_MUJOCO), *modules]
    return subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=120)


AGENT_SIDE = (
    "pcrgn.agents.base",
    "pcrgn.mrgnc.client",
    "examples.minimal_agent",
    "examples.own_perception_agent",
    "pcrgn.sim.costmap",
    "pcrgn.sim.planner",
    "pcrgn.sim.navigation",
    "pcrgn.sim.robot",
    "pcrgn.sim.replies",
)
"""What an agent run against `pcrgn serve` imports: the interface, the socket client, the example
agents, and the simulator's plain modules that agents use (the cost map, planner, navigation,
the robot's description and the requests' results)."""


def test_an_agent_imports_the_interface_the_socket_client_and_the_examples_without_mujoco():
    run = _import_without_mujoco(*AGENT_SIDE)
    assert run.returncode == 0, run.stderr[-3000:]
    assert run.stdout.strip().splitlines()[-1] == "tried: [] loaded: []"


def test_the_mujoco_block_catches_a_module_that_needs_the_simulator():
    run = _import_without_mujoco("pcrgn.sim.world")
    assert run.returncode != 0 and "mujoco is blocked" in run.stderr
