"""The robot switch above the simulator (`--robot`, `EvalConfig.robot`, the results header) and the
arm's requests (MRGNC's GET/SET_ARM_JOINT_VALUE, SET_ARMBASE_JOINT_VALUE, GET/SET_EEF_POSE) in process
and over the socket."""

from __future__ import annotations

import numpy as np
import pytest

import pcrgn
from pcrgn.agents.base import Agent
from pcrgn.bench import results
from pcrgn.bench.episode import Episode
from pcrgn.bench.episode_client import EpisodeClient
from pcrgn.bench.protocol import Client
from pcrgn.bench.rules import Rules
from pcrgn.bench.tasks import make_task
from pcrgn.geometry.camera import Intrinsics
from pcrgn.mrgnc.client import Connection, RemoteClient
from pcrgn.mrgnc.loopback import loopback
from pcrgn.mrgnc.session import Session
from pcrgn.runner.run import EvalConfig, run_episode
from pcrgn.sim.robot import ReachError
from pcrgn.sim.world import World, WorldConfig
from tests.records import minimal_record
from tests.test_cli import EVAL, _fails, no_episodes  # noqa: F401 (a fixture)

CAMERA = Intrinsics.default(64, 48)
LIFT = 0.3
"""A lift height within the travel (0-0.49 m)."""
BEND = np.array([0.0, 0.3, 0.0, 0.0, 0.3, 0.0, 0.0])
"""Added to the rest joints: a reachable, collision-free configuration at house 0's start."""


@pytest.fixture(scope="module")
def moma() -> World:
    return World(WorldConfig(head_camera=CAMERA, hand_camera=CAMERA, robot_kind="moma"))


def _client(world: World) -> EpisodeClient:
    """A fresh episode (house 0, episode 0, sim clock) on `world`, as an agent's client."""
    task, target = make_task(world.load(0), 0)
    return EpisodeClient(Episode(world, task, target, Rules("mrgnc"), "sim", True))


# ----- the switch -----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "command", [EVAL, ["demo"], ["serve", "--seeds", "0"], ["scene", "show"]], ids=["eval", "demo", "serve", "scene"]
)
def test_every_command_refuses_an_unknown_robot_in_one_line(command, no_episodes, tmp_path) -> None:  # noqa: F811
    line = _fails([*command, "--out", str(tmp_path / "out.json"), "--robot", "arm"])
    assert line == "Error: Invalid value for '--robot': 'arm' is not one of free-hand, moma"


def test_the_run_config_checks_the_robot_and_its_world() -> None:
    assert EvalConfig("oracle").robot == "moma" and EvalConfig("oracle").header()["robot"] == "moma"
    with pytest.raises(ValueError, match="unknown robot 'arm'"):
        EvalConfig("oracle", robot="arm")
    with pytest.raises(ValueError, match="unknown robot 'arm'"):
        pcrgn.evaluate("oracle", seeds=[0], robot="arm")
    assert EvalConfig("oracle", robot="moma").build_world().config.robot_kind == "moma"
    with pytest.raises(ValueError, match="the world carries the free-hand robot, the run the moma"):
        run_episode(EvalConfig("oracle", robot="moma"), 0, 0, World())


def test_an_old_file_resumes_as_the_free_hand_and_not_with_the_arm(no_episodes, tmp_path) -> None:  # noqa: F811
    out = tmp_path / "old.json"
    header = EvalConfig("oracle", clock="sim", robot="free-hand").header()
    old = {key: value for key, value in header.items() if key != "robot"}
    results.save(out, old, [minimal_record(0, 0)])
    assert results.load(out, header) == [minimal_record(0, 0)]
    for robot in (["--robot", "moma"], []):  # moma is the default
        line = _fails([*EVAL, *robot, "--out", str(out)])
        assert "holds a different run (robot 'free-hand' (this run: 'moma'))" in line
    arm_run = tmp_path / "moma.json"
    results.save(arm_run, EvalConfig("oracle", clock="sim", robot="moma").header(), [minimal_record(0, 0)])
    assert "robot 'moma' (this run: 'free-hand')" in _fails([*EVAL, "--robot", "free-hand", "--out", str(arm_run)])


class _LiftOnce(Agent):
    """Raises the lift (where there is one) and stops: an episode with one arm motion."""

    name = "lift-once"

    def __init__(self, lift: bool):
        self.lift = lift

    def run(self, client: Client) -> None:
        if self.lift:
            client.set_lift(LIFT)


@pytest.mark.parametrize("robot", ["free-hand", "moma"])
def test_each_record_holds_the_penetration_and_the_arm_times(robot: str, moma: World, world: World) -> None:
    config = EvalConfig("oracle", clock="sim", robot=robot)
    record = run_episode(config, 0, 0, moma if robot == "moma" else world, agent=_LiftOnce(robot == "moma"))
    assert record["max_penetration_m"] == 0.0
    if robot == "moma":
        assert record["arm_ik_s"] == 0.0 and 0.0 < record["arm_planning_s"] < 1.0  # a joint goal needs no IK
    else:
        assert record["arm_ik_s"] is None and record["arm_planning_s"] is None
    results.validate(results.results_of(config.header(agent_provenance={}), [record]), "the record")


# ----- the arm's requests in process ------------------------------------------------------------
def test_bad_joint_vectors_and_lift_heights_are_refused_and_change_nothing(moma: World) -> None:
    client = _client(moma)
    joints, now = client.arm_joints(), client.time()
    past_a_limit = joints + np.array([0.0, 0.0, 10.0, 0.0, 0.0, 0.0, 0.0])
    for request, value, message in (
        (client.set_arm_joints, past_a_limit, "arm_joint_2 .* outside"),
        (client.set_arm_joints, np.zeros(6), "7 joint values"),
        (client.set_arm_joints, np.full(7, np.nan), "non-finite"),
        (client.set_lift, 0.6, r"arm_lift 0.6000 m outside \[0.0000, 0.4900\]"),
        (client.set_lift, float("nan"), "lift height must be finite"),
        (client.set_eef_pose, np.diag([1.0, 1.0, -1.0, 1.0]), "rotation"),
    ):
        with pytest.raises(ValueError, match=message):
            request(value)
    assert np.array_equal(client.arm_joints(), joints) and client.time() == now and client.state == "START_NAV"


def test_the_lift_moves_alone_and_a_reachable_hand_pose_is_reached(moma: World) -> None:
    client = _client(moma)
    rest = client.arm_joints()
    assert client.set_lift(LIFT) > 0
    assert np.array_equal(client.arm_joints(), np.r_[LIFT, rest[1:]])
    client.set_arm_joints(client.arm_joints() + BEND)
    target = client.eef_pose()
    client.stow_hand()
    assert np.linalg.norm(client.eef_pose()[:3, 3] - target[:3, 3]) > 0.05
    before = client.time()
    seconds = client.set_eef_pose(target)
    reached = client.eef_pose()
    assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) <= 0.01 and client.time() == pytest.approx(before + seconds)
    assert np.array_equal(reached, moma.hand_pose())


def test_the_free_hand_has_no_joints_but_reports_its_pose(world: World) -> None:
    client = _client(world)
    for request, args in ((client.arm_joints, ()), (client.set_arm_joints, (np.zeros(7),)), (client.set_lift, (0.2,))):
        with pytest.raises(ValueError, match="the free hand has no joints"):
            request(*args)
    assert np.array_equal(client.eef_pose(), world.hand_pose())


# ----- over the socket ----------------------------------------------------------------------------
def _refusal(request, *args) -> str:
    """What `request(*args)` raises: "ReachError" (the arm's refusals) or "ValueError" (bad input)."""
    with pytest.raises(ValueError) as error:
        request(*args)
    return "ReachError" if isinstance(error.value, ReachError) else type(error.value).__name__


def _arm_script(client: Client) -> list:
    """The five requests, refusals included: what they return, or the refusal's type."""
    refusals = [_refusal(client.set_lift, 0.6), _refusal(client.set_lift, np.nan), _refusal(client.set_arm_joints, [0])]
    seen = [client.arm_joints(), *refusals, client.set_lift(LIFT), client.set_arm_joints(client.arm_joints() + BEND)]
    target = client.eef_pose()
    seen += [target, client.stow_hand(), client.set_eef_pose(target)]
    return [*seen, client.eef_pose(), client.arm_joints(), client.time()]


def test_the_arm_requests_over_the_socket_answer_as_in_process(moma: World) -> None:
    local = _arm_script(_client(moma))
    served: list = []

    def clients(port: int) -> None:
        with Connection(port=port) as connection:
            served.extend(_arm_script(RemoteClient(connection)))

    loopback(clients, [(0, 0)], moma)
    assert local[1:4] == ["ReachError", "ValueError", "ValueError"]
    assert len(served) == len(local)
    for mine, theirs in zip(local, served):
        assert np.array_equal(mine, theirs), (mine, theirs)


def test_challenge_clients_get_text_and_pickled_replies(moma: World) -> None:
    session = Session(_client(moma), "easy", "sim")
    refused = session.handle(b"[MOVEIT]SET_ARMBASE_JOINT_VALUE --pose [0.6]")
    assert refused.plain.startswith("[SET_ARMBASE_JOINT_VALUE] (MotionRefused: goal outside joint limits")
    assert refused.plain.endswith("FAILURE")
    assert session.handle(b"[MOVEIT]SET_ARMBASE_JOINT_VALUE --pose 0.2").plain == "[SET_ARMBASE_JOINT_VALUE] SUCCESS"
    bent = session.client.arm_joints() + BEND
    six = "[MOVEIT]SET_ARM_JOINT_VALUE --pose [" + ",".join(repr(float(v)) for v in bent[1:]) + "]"
    assert session.handle(six.encode()).plain == "[SET_ARM_JOINT_VALUE] SUCCESS"  # the challenge's six: the lift stays
    assert np.array_equal(session.handle(b"[MOVEIT]GET_ARM_JOINT_VALUE").plain, bent)
    pose = session.handle(b"[MOVEIT]GET_EEF_POSE").plain
    assert pose.shape == (7,) and np.isclose(np.linalg.norm(pose[3:]), 1.0)
    bad = session.handle(b"[MOVEIT]SET_ARM_JOINT_VALUE --pose [1,2,nan]")
    assert bad.tag == "BAD_COMMAND" and "finite" in bad.message and not session.over
