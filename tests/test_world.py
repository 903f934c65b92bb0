"""The simulator API: resets, frames, motion, refusals that leave the world unchanged, grasps."""

from __future__ import annotations

import gc

import mujoco
import numpy as np
import pytest

from pcrgn.geometry.camera import backproject
from pcrgn.geometry.grasps import GraspSet
from pcrgn.geometry.transforms import transform_points
from pcrgn.sim.house import house
from pcrgn.sim.manipulation import CLOSE_SPEED
from pcrgn.sim.planner import UnreachableGoal, nearest_reachable
from pcrgn.sim.replies import PlacementError, SegmentationRefused
from pcrgn.sim.robot import GRIPPER_MAX_WIDTH, ReachError, RobotConfig
from pcrgn.sim.scene import build_scene
from pcrgn.sim.world import World, WorldConfig
from tests.conftest import SMALL_CAMERA


def snapshot(world: World) -> tuple:
    """What a refused request must leave unchanged."""
    return (
        world.base,
        world.head,
        world.clock.now,
        world.hand_pose().tobytes(),
        world.scene.data.qpos.tobytes(),
        world.held,
    )


def test_reset_is_deterministic_and_frames_are_identical(world: World) -> None:
    other = World(WorldConfig(head_camera=SMALL_CAMERA, hand_camera=SMALL_CAMERA))
    world.reset(0, 3, allow_segmentation=True)
    other.reset(0, 3, allow_segmentation=True)
    assert world.base == other.base
    a, b = world.sensors("head", segmentation=True), other.sensors("head", segmentation=True)
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.depth, b.depth)
    assert np.array_equal(a.segmentation, b.segmentation) and np.array_equal(a.pose, b.pose)
    world.reset(0, 4, allow_segmentation=True)
    assert world.base != other.base


@pytest.mark.parametrize("episode", range(6))
def test_start_pose_is_free_and_clear(world: World, episode: int) -> None:
    world.reset(0, episode)
    x, y, _ = world.base
    costmap = world.cost_map()
    assert costmap.is_free((x, y))
    assert costmap.clearance((x, y)) >= 0.5 + costmap.robot_radius
    assert world.clock.now == 0.0 and world.held is None


def test_objects_are_at_rest_after_settling(world: World) -> None:
    report = world.scene.settle_report
    assert report["max_displacement_m"] < 0.005
    assert report["max_rotation_deg"] < 2.0
    assert report["max_penetration_m"] < 0.002
    # Nothing creeps off later either: two more seconds of physics move nothing.
    world.reset(0, 0)
    before = np.array([world.object_position(i) for i in range(len(world.house.objects))])
    world._hand.wait(2.0)
    after = np.array([world.object_position(i) for i in range(len(world.house.objects))])
    assert np.abs(after - before).max() < 0.003


@pytest.mark.parametrize("camera", ["head", "hand"])
def test_frame_shapes_dtypes_and_pose(world: World, camera: str) -> None:
    world.reset(0, 0, allow_segmentation=True)
    frame = world.sensors(camera, segmentation=True)
    assert frame.rgb.shape == (240, 320, 3) and frame.rgb.dtype == np.uint8
    assert frame.depth.shape == (240, 320) and frame.depth.dtype == np.float32
    assert frame.segmentation.shape == (240, 320) and frame.segmentation.dtype == np.int32
    assert frame.intrinsics == SMALL_CAMERA
    assert np.allclose(frame.pose[:3, :3] @ frame.pose[:3, :3].T, np.eye(3), atol=1e-6)
    assert not np.isnan(frame.depth).any() and (frame.depth[np.isfinite(frame.depth)] > 0).all()
    for instance, (_category, name) in frame.instances.items():
        assert world.house.instances[instance - 1].name == name
    assert frame.time == pytest.approx(world.config.times.capture)


def test_full_resolution_frame_has_the_challenge_intrinsics() -> None:
    world = World()
    world.reset(1, 0)
    frame = world.sensors("hand")
    assert frame.rgb.shape == (480, 640, 3) and frame.depth.shape == (480, 640)
    assert frame.intrinsics.fx == frame.intrinsics.fy == 585.0


def test_segmentation_refused_when_not_allowed(world: World) -> None:
    world.reset(0, 0, allow_segmentation=False)
    before = snapshot(world)
    with pytest.raises(SegmentationRefused, match="not allowed"):
        world.sensors("head", segmentation=True)
    assert snapshot(world) == before
    assert world.sensors("head").segmentation is None


def test_depth_back_projects_onto_the_walls_it_sees(world: World) -> None:
    """Pixels labelled as a wall back-project onto that wall's face (known geometry)."""
    world.reset(0, 0, allow_segmentation=True)
    frame = world.sensors("head", segmentation=True)
    house = world.house
    checked = 0
    for index, wall in enumerate(house.walls):
        mask = frame.segmentation == house.wall_instance_id(index)
        if mask.sum() < 200:
            continue
        points = transform_points(frame.pose, backproject(frame.depth, frame.intrinsics, mask))
        (cx, cy), (sx, sy) = wall.center, wall.size
        inside = (np.abs(points[:, 0] - cx) <= sx / 2 + 0.01) & (np.abs(points[:, 1] - cy) <= sy / 2 + 0.01)
        on_face = (
            np.minimum(np.abs(np.abs(points[:, 0] - cx) - sx / 2), np.abs(np.abs(points[:, 1] - cy) - sy / 2)) < 0.01
        )
        assert (inside & on_face).mean() > 0.98
        checked += 1
    assert checked >= 1


def test_move_to_follows_the_planner_and_advances_the_clock(world: World) -> None:
    world.reset(0, 0)
    goal = world.house.doorways[0].center
    move = world.move_to(goal[0], goal[1], 0.0)
    assert world.base[:2] == pytest.approx(goal)
    assert move.length >= np.linalg.norm(move.path[0] - np.array(goal)) - 1e-9
    assert move.seconds >= move.length / world.config.times.base_speed
    assert world.clock.now == pytest.approx(move.seconds)
    costmap = world.cost_map()
    for a, b in zip(move.path[:-1], move.path[1:]):
        for s in np.linspace(0, 1, 20):
            assert costmap.is_free(a + s * (b - a))


@pytest.mark.parametrize(
    ("pose", "error", "message"),
    [
        ((np.nan, 1.0, 0.0), ValueError, "finite"),
        ((-50.0, 1.0, 0.0), UnreachableGoal, "outside the map"),
        ("furniture", UnreachableGoal, "obstacle"),
    ],
)
def test_bad_goals_are_refused_and_change_nothing(world: World, pose, error, message) -> None:
    world.reset(0, 0)
    if pose == "furniture":
        pose = (*world.house.furniture[0].position, 0.0)
    before = snapshot(world)
    with pytest.raises(error, match=message):
        world.move_to(*pose)
    assert snapshot(world) == before


@pytest.mark.parametrize(
    ("call", "error", "message"),
    [
        (lambda w: w.sensors("belly"), ValueError, "unknown camera"),
        (lambda w: w.look(5.0, 0.0), ValueError, "pan"),
        (lambda w: w.look(0.0, np.inf), ValueError, "finite"),
        (lambda w: w.move_hand(np.full((4, 4), np.nan)), ValueError, "finite"),
        (lambda w: w.move_hand(np.eye(4) * 2), ValueError, "rotation"),
        (lambda w: w.move_hand(np.eye(4)), ReachError, "reach|height|heading"),
        (lambda w: w.place(), PlacementError, "nothing is held"),
        (lambda w: w.execute_grasp(GraspSet(np.zeros((0, 17)))), ValueError, "no grasp"),
    ],
)
def test_bad_requests_are_refused_and_change_nothing(world: World, call, error, message) -> None:
    world.reset(0, 0)
    before = snapshot(world)
    with pytest.raises(error, match=message):
        call(world)
    assert snapshot(world) == before


def test_look_turns_the_head_camera(world: World) -> None:
    world.reset(0, 0)
    straight = world.sensors("head").pose
    seconds = world.look(1.0, 0.0)
    turned = world.sensors("head").pose
    assert seconds == pytest.approx(1.0 / world.config.times.head_rate, abs=0.3)
    cos = np.dot(straight[:3, 2], turned[:3, 2]) / (np.linalg.norm(straight[:3, 2]) * np.linalg.norm(turned[:3, 2]))
    horizontal = np.arccos(
        np.clip(
            np.dot(straight[:2, 2] / np.linalg.norm(straight[:2, 2]), turned[:2, 2] / np.linalg.norm(turned[:2, 2])),
            -1,
            1,
        )
    )
    assert horizontal == pytest.approx(1.0, abs=1e-3) and cos < 1.0


def _top_down_grasp(world: World, index: int) -> GraspSet:
    """A top-down grasp closing across the object's narrower horizontal side."""
    position, rotation = world.scene.object_pose(index)
    extents = world.scene.object_models[index].extents
    closing = rotation[:, 0] if extents[0] < extents[1] else rotation[:, 1]
    closing = closing - closing[2] * np.array([0.0, 0.0, 1.0])
    closing /= np.linalg.norm(closing)
    approach = np.array([0.0, 0.0, -1.0])
    R = np.stack([approach, closing, np.cross(approach, closing)], axis=1)
    point = position + np.array([0.0, 0.0, extents[2] / 2 - min(0.03, extents[2] / 2)])
    return GraspSet.from_poses(R, point, min(extents[:2].min() + 0.01, 0.1), 0.02)


def _drive_next_to(world: World, index: int) -> None:
    position = world.object_position(index)
    goal = nearest_reachable(world.cost_map(), world._reachable, position[:2], 0.9)
    world.move_to(goal[0], goal[1], float(np.arctan2(position[1] - goal[1], position[0] - goal[0])))


def test_a_top_down_grasp_lifts_a_box_and_placement_puts_it_on_a_table() -> None:
    world = World(WorldConfig(head_camera=SMALL_CAMERA, hand_camera=SMALL_CAMERA))
    world.reset(0, 0)
    index = next(i for i, o in enumerate(world.house.objects) if o.category == "sugar_box")
    _drive_next_to(world, index)
    start = world.object_position(index)
    outcome = world.execute_grasp(_top_down_grasp(world, index))
    assert outcome.lifted and outcome.object_index == index, outcome
    assert world.object_position(index)[2] - start[2] > 0.1
    # Carry it to a table in another room, and put it down there.
    other = next(
        p for p in world.house.furniture if p.category == "table" and p.room != world.house.objects[index].room
    )
    goal = nearest_reachable(world.cost_map(), world._reachable, other.position, 1.2)
    world.move_to(goal[0], goal[1], 0.0)
    carried = world.object_position(index)
    assert np.linalg.norm(carried[:2] - np.array(goal)) < 1.0  # it came along
    placement = world.place()
    assert world.held is None
    assert world.house.furniture[placement.furniture_index].category == "table"
    world._hand.wait(1.0)
    resting = world.object_position(index)
    surface_height = world.house.furniture[placement.furniture_index].model.surfaces[0].height
    assert resting[2] + world.scene.object_models[index].bottom_z == pytest.approx(surface_height, abs=0.005)


def test_a_grasp_out_of_reach_is_refused_and_changes_nothing(world: World) -> None:
    world.reset(0, 0)
    far = max(
        range(len(world.house.objects)),
        key=lambda i: np.linalg.norm(world.object_position(i)[:2] - np.array(world.base[:2])),
    )
    before = snapshot(world)
    with pytest.raises(ReachError, match=r"pre-grasp|grasp|lift"):
        world.execute_grasp(_top_down_grasp(world, far))
    assert snapshot(world) == before


def test_grasp_in_free_space_lifts_nothing(world: World) -> None:
    world.reset(0, 0)
    x, y, yaw = world.base
    R = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    grasp = GraspSet.from_poses(R, [x + 0.5 * np.cos(yaw), y + 0.5 * np.sin(yaw), 0.8], 0.05, 0.02)
    outcome = world.execute_grasp(grasp)
    assert not outcome.lifted and "nothing" in outcome.reason
    assert world.held is None and world.clock.now > 0


def test_the_fingers_close_no_faster_than_a_real_gripper(world: World, monkeypatch) -> None:
    """The opening shrinks at most CLOSE_SPEED (plus servo lag), and the empty hand ends shut."""
    world.reset(0, 0)
    hand, data = world._hand, world.scene.data
    hand.open_to(GRIPPER_MAX_WIDTH)
    widths, step = [], mujoco.mj_step

    def recording_step(model, step_data) -> None:
        step(model, step_data)
        widths.append(sum(step_data.qpos[q] for q in hand.finger_qpos))

    monkeypatch.setattr(mujoco, "mj_step", recording_step)
    seconds = hand.close()
    speeds = -np.diff(widths) / world.scene.model.opt.timestep
    assert speeds.max() <= CLOSE_SPEED * 1.05
    assert seconds >= GRIPPER_MAX_WIDTH / CLOSE_SPEED
    assert sum(data.qpos[q] for q in hand.finger_qpos) < 0.002


@pytest.mark.parametrize("seed", [1, 5, 17, 42, 80, 99])
def test_every_house_settles_with_nothing_falling_or_interpenetrating(seed: int) -> None:
    scene = build_scene(house(seed), RobotConfig(), 45.0, 45.0, (320, 240))
    report = scene.settle_report
    assert report["max_displacement_m"] < 0.005 and report["max_rotation_deg"] < 2.0
    assert report["max_penetration_m"] < 0.002
    for index, placement in enumerate(scene.house.objects):
        position, _ = scene.object_pose(index)
        assert np.linalg.norm(position - np.array(placement.position)) < 0.005


def test_a_world_dropped_unclosed_leaves_the_other_worlds_frames_alone(world: World) -> None:
    """MuJoCo frees a renderer's GL buffers in whichever context is current: a world dropped while
    another's context was current used to delete that one's buffers, and its hand frames changed."""
    world.reset(0, 3, allow_segmentation=True)
    before = [world.sensors(camera).rgb.copy() for camera in ("head", "hand")]
    other = World()
    other.reset(64, 1)
    other.sensors("head"), other.sensors("hand")
    world.sensors("head")  # this world's context is current when the other one goes
    del other
    gc.collect()
    assert all(np.array_equal(world.sensors(c).rgb, b) for c, b in zip(("head", "hand"), before))
