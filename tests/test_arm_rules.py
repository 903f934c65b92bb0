"""The MRGNC rules with MOMA's arm: a submitted grasp counts only where the arm can take it from where
the robot stands (`Client.grasp_refusals`, the same check in process and over the socket), and the
agents submit only what it can take."""

from __future__ import annotations

import numpy as np
import pytest

from pcrgn.agents.reach import takeable
from pcrgn.bench.episode import MAX_CHECKED_GRASPS, Episode
from pcrgn.bench.episode_client import EpisodeClient
from pcrgn.bench.rules import Rules
from pcrgn.bench.tasks import make_task
from pcrgn.geometry.camera import Intrinsics
from pcrgn.geometry.grasp_quality import ObjectModelPoints, grasp_scores
from pcrgn.geometry.grasps import GraspSet
from pcrgn.geometry.transforms import transform_points
from pcrgn.grasp.antipodal import antipodal_grasps
from pcrgn.mrgnc.client import Connection, RemoteClient
from pcrgn.mrgnc.loopback import loopback
from pcrgn.sim.navigation import closest_pose, facing, near_point
from pcrgn.sim.world import World, WorldConfig

CAMERA = Intrinsics.default(64, 48)
SCENE = 64
"""A val house whose target the arm reaches from the floor beside its table."""


def _world(kind: str) -> World:
    return World(WorldConfig(head_camera=CAMERA, hand_camera=CAMERA, robot_kind=kind))


@pytest.fixture(scope="module")
def moma() -> World:
    return _world("moma")


def _at_target(world: World) -> tuple[EpisodeClient, GraspSet, np.ndarray]:
    """An episode of house SCENE with the robot driven beside its target and arrival declared, the
    oracle's antipodal candidates on the true model (best first) and their metric scores."""
    task, target = make_task(world.load(SCENE), 0)
    client = EpisodeClient(Episode(world, task, target, Rules("mrgnc"), "sim", True), privileged=True)
    pose = client.privileged.target_pose()
    costmap = client.cost_map()
    accept = near_point(costmap, pose[:3, 3], 1.4) & near_point(costmap, np.array([*pose[:2, 3], 0.0]), 0.8)
    goal = closest_pose(costmap, client.base_pose()[:2], accept)
    client.move_to(goal[0], goal[1], facing(goal, pose[:3, 3]))
    assert client.declare_arrival()
    points, normals = client.privileged.target_model.surface_points()
    points, normals = transform_points(pose, points), normals @ pose[:3, :3].T
    grasps = antipodal_grasps(points, normals, 32, np.random.default_rng(0))
    scores = grasp_scores(grasps, ObjectModelPoints(points, normals)).score
    order = np.argsort(-scores, kind="stable")
    return client, grasps[order], scores[order]


def _moved(grasps: GraspSet, offset: tuple[float, float, float]) -> GraspSet:
    """`grasps` shifted by `offset` (m), keeping their orientation and widths."""
    return GraspSet.from_poses(grasps.rotations, grasps.translations + np.array(offset), grasps.widths, grasps.depths)


def test_an_arm_refused_grasp_scores_zero_in_the_mean_and_says_why(moma) -> None:
    client, grasps, scores = _at_target(moma)
    feasible = takeable(client, grasps, np.arange(len(grasps)), 1)
    assert len(feasible) == 1 and scores[feasible[0]] > 0
    best = grasps[feasible]
    far = _moved(best, (0.0, 0.0, 1.5))  # 1.5 m above the target: out of the arm's reach
    assert client.grasp_refusals(far)[0].startswith("pre-grasp pose")
    submitted = GraspSet(np.concatenate([best.array, far.array]))
    # By hand: the metric scores the lifted copy like any other grasp (it touches nothing: 0); a grasp
    # the arm refuses counts 0 as well, so the mean is the feasible grasp's score over two.
    score = client.submit_grasps(submitted)
    assert score == pytest.approx(scores[feasible[0]] / 2)
    terms = client._episode.log.grasp_terms
    assert terms[0]["arm_refusal"] == "" and terms[1]["arm_refusal"].startswith("pre-grasp pose")


def test_a_grasp_the_metric_likes_counts_zero_when_the_arm_cannot_take_it(moma) -> None:
    client, grasps, scores = _at_target(moma)
    refusals = client.grasp_refusals(grasps[:MAX_CHECKED_GRASPS])
    refused = [k for k, reason in enumerate(refusals) if reason and scores[k] > 0]
    if not refused:
        pytest.skip("every good candidate is feasible from here")
    assert client.submit_grasps(grasps[refused[:1]]) == 0.0
    assert client.failure.startswith("the arm can take none of the grasps from here (the first: ")


def test_the_free_hand_scores_what_its_envelope_refuses() -> None:
    world = _world("free-hand")
    client, grasps, scores = _at_target(world)
    far = _moved(grasps[:1], (0.0, 0.0, 1.5))
    assert client.grasp_refusals(far)[0] != ""  # out of the envelope, and the check says so
    assert client.submit_grasps(grasps[:1]) == pytest.approx(scores[0])
    assert "arm_refusal" not in client._episode.log.grasp_terms[0]


def test_the_check_refuses_bad_input_before_anything_moves(moma) -> None:
    client, grasps, _ = _at_target(moma)
    before = moma.arm_joints()
    with pytest.raises(ValueError, match=f"at most {MAX_CHECKED_GRASPS} grasps a check"):
        client.grasp_refusals(GraspSet(np.tile(grasps.array[:1], (MAX_CHECKED_GRASPS + 1, 1))))
    broken = grasps.array[:1].copy()
    broken[0, 13] = np.nan
    with pytest.raises(ValueError):
        client.grasp_refusals(broken)
    with pytest.raises(ValueError, match="grasp frame"):
        client.grasp_refusals(grasps[:1], frame="elbow")
    np.testing.assert_array_equal(moma.arm_joints(), before)
    clock = client.time()  # a check moves nothing and costs no robot time
    client.grasp_refusals(grasps[:5])
    assert client.time() == clock
    np.testing.assert_array_equal(moma.arm_joints(), before)


def test_the_socket_serves_the_same_check(moma) -> None:
    local, grasps, _ = _at_target(moma)
    stand = local.base_pose()
    feasible = takeable(local, grasps, np.arange(len(grasps)), 2)
    checked = grasps[np.concatenate([np.arange(4), feasible])]  # refused and taken grasps alike
    expected = local.grasp_refusals(checked)
    served: dict[str, object] = {}

    def clients(port: int) -> None:
        with Connection(port=port) as connection:
            remote = RemoteClient(connection)
            served["kind"] = remote.robot_kind
            remote.move_to(*stand)
            served["refusals"] = remote.grasp_refusals(checked)

    loopback(clients, [(SCENE, 0)], moma)
    assert served == {"kind": "moma", "refusals": expected}
    assert "" in expected and any(expected)  # both answers occur, so the comparison can fail
