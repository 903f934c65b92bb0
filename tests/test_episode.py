"""The episode state machine, its clocks and its referee checks, on a real house."""

from __future__ import annotations

import time

import numpy as np
import pytest

from pcrgn.bench.episode import (
    FAILED,
    FINISHED,
    START_GSP,
    START_NAV_GOAL,
    Episode,
)
from pcrgn.bench.protocol import EpisodeOver
from pcrgn.bench.rules import Rules
from pcrgn.bench.tasks import make_task
from pcrgn.geometry.grasp_quality import (
    ObjectModelPoints,
    grasp_scores,
    mean_grasp_score,
)
from pcrgn.geometry.grasps import GraspSet
from pcrgn.geometry.transforms import invert_pose
from pcrgn.grasp.antipodal import antipodal_grasps
from pcrgn.sim.navigation import closest_pose, near_point, near_rectangle
from pcrgn.sim.world import World


def start(world: World, clock: str = "sim", rules: str = "mrgnc", episode_seed: int = 0) -> Episode:
    world.reset(0, episode_seed)
    task, target = make_task(world.house, episode_seed)
    return Episode(world, task, target, Rules(rules), clock, segmentation=True)


def go_near_target(episode: Episode, radius: float = 1.2) -> None:
    world = episode.world
    target = world.object_position(episode.target_index)
    goal = closest_pose(world.cost_map(), world.base[:2], near_point(world.cost_map(), target, radius))
    episode.move_to(goal[0], goal[1], float(np.arctan2(target[1] - goal[1], target[0] - goal[0])))


def arrived(world: World) -> Episode:
    """A fresh episode whose arrival has been declared and accepted."""
    episode = start(world)
    go_near_target(episode)
    assert episode.declare_arrival()
    return episode


def true_model(episode: Episode) -> ObjectModelPoints:
    pose = episode.target_pose()
    points, normals = episode.world.scene.object_models[episode.target_index].surface_points()
    return ObjectModelPoints.posed(points, normals, pose[:3, :3], pose[:3, 3])


def good_grasps(episode: Episode, count: int = 1) -> GraspSet:
    model = true_model(episode)
    candidates = antipodal_grasps(model.points, model.normals, 24, np.random.default_rng(0))
    scores = grasp_scores(candidates, model).score
    return candidates[np.argsort(-scores, kind="stable")[:count]]


def go_near_goal_table(episode: Episode, radius: float = 1.2) -> None:
    world = episode.world
    costmap = world.cost_map()
    accept = np.zeros(costmap.shape, dtype=bool)
    for piece in world.house.furniture:
        if piece.category == "table" and piece.room == episode.task.goal_room:
            accept |= near_rectangle(costmap, piece.footprint, radius)
    goal = closest_pose(costmap, world.base[:2], accept)
    episode.move_to(goal[0], goal[1], 0.0)


def test_task_is_deterministic_and_well_formed(world: World) -> None:
    world.reset(0, 0)
    for episode_seed in range(5):
        task, target = make_task(world.house, episode_seed)
        assert (task, target) == make_task(world.house, episode_seed)
        obj = world.house.objects[target]
        assert obj.room == task.target_room and obj.category == task.target_category
        assert task.goal_room != task.target_room
        assert sum(o.room == obj.room and o.category == obj.category for o in world.house.objects) == 1
        assert task.instruction.startswith("Go to the ") and " and place in " in task.instruction


def test_a_full_episode_scores_every_term_from_the_clock(world: World) -> None:
    episode = start(world)
    go_near_target(episode)
    assert episode.declare_arrival()
    t_search = episode.world.clock.now
    assert episode.log.t_search == pytest.approx(t_search)
    grasps = good_grasps(episode, 3)
    expected, _ = mean_grasp_score(grasps, true_model(episode))
    assert episode.submit_grasps(grasps) == pytest.approx(expected)
    assert expected > 0 and episode.log.state == START_NAV_GOAL
    go_near_goal_table(episode)
    assert episode.request_place()
    log = episode.log
    assert log.state == FINISHED
    # T_place runs from grasp success to the request: the placement's own 3 s are not in it.
    assert log.t_place == pytest.approx(episode.world.clock.now - episode.world.config.times.place - log.t_grasp)
    # The target now stands on a table of the goal room.
    position = episode.world.object_position(episode.target_index)
    tables = [p for p in world.house.furniture if p.category == "table" and p.room == episode.task.goal_room]
    assert any(
        p.footprint[0] <= position[0] <= p.footprint[2] and p.footprint[1] <= position[1] <= p.footprint[3]
        for p in tables
    )
    with pytest.raises(EpisodeOver):
        episode.sensors("head")


def test_a_request_out_of_order_fails_the_episode(world: World) -> None:
    episode = start(world)
    assert episode.submit_grasps(good_grasps(episode)) == 0.0
    assert episode.log.state == FAILED and "out of order" in episode.log.failure
    with pytest.raises(EpisodeOver, match="over"):
        episode.declare_arrival()


def test_arrival_too_far_fails_and_keeps_nothing(world: World) -> None:
    episode = start(world)
    target = world.object_position(episode.target_index)
    far = closest_pose(world.cost_map(), world.base[:2], ~near_point(world.cost_map(), target, 3.0))
    episode.move_to(far[0], far[1], 0.0)
    assert not episode.declare_arrival()
    assert episode.log.state == FAILED and "needs < 1.5 m" in episode.log.failure
    assert episode.log.arrival_distance >= 1.5 and episode.log.t_search is None


def test_placement_too_far_fails_but_keeps_search_and_grasp(world: World) -> None:
    episode = arrived(world)
    grasp = episode.submit_grasps(good_grasps(episode))
    costmap = world.cost_map()
    accept = np.ones(costmap.shape, dtype=bool)
    for piece in world.house.furniture:
        if piece.category == "table" and piece.room == episode.task.goal_room:
            accept &= ~near_rectangle(costmap, piece.footprint, 2.0)
    goal = closest_pose(costmap, world.base[:2], accept)
    episode.move_to(goal[0], goal[1], 0.0)
    assert not episode.request_place()
    assert episode.log.state == FAILED and "table" in episode.log.failure
    assert episode.log.t_search is not None and episode.log.grasp == grasp > 0


@pytest.mark.slow
def test_only_the_first_ten_grasps_count_and_a_weak_one_lowers_the_mean(world: World) -> None:
    episode = arrived(world)
    good = good_grasps(episode, 10)
    expected, _ = mean_grasp_score(good, true_model(episode))
    far = GraspSet.from_poses(np.eye(3), [100.0, 100.0, 100.0], 0.05, 0.02)
    assert episode.submit_grasps(GraspSet(np.vstack([good.array, far.array, far.array]))) == pytest.approx(expected)

    episode = arrived(world)
    best = good_grasps(episode, 1)
    single, _ = mean_grasp_score(best, true_model(episode))
    assert episode.submit_grasps(GraspSet(np.vstack([best.array, far.array]))) == pytest.approx(single / 2)


def test_grasps_in_a_camera_frame_score_as_in_the_world(world: World) -> None:
    episode = arrived(world)
    grasps = good_grasps(episode, 2)
    expected, _ = mean_grasp_score(grasps, true_model(episode))
    in_head = grasps.transformed(invert_pose(world.camera_pose("head")))
    assert episode.submit_grasps(in_head, frame="head") == pytest.approx(expected)


def test_a_zero_score_grasp_fails_the_episode(world: World) -> None:
    episode = arrived(world)
    assert episode.submit_grasps(GraspSet.from_poses(np.eye(3), [100.0, 0.0, 0.0], 0.05, 0.02)) == 0.0
    assert episode.log.state == FAILED and "scored 0" in episode.log.failure
    assert episode.log.stage == START_GSP


def test_requests_after_the_kill_time_end_the_episode(world: World) -> None:
    episode = start(world)
    world.clock.advance(701.0, "stall")
    with pytest.raises(EpisodeOver, match="killed at 700 s"):
        episode.look(0.0, 0.0)
    assert episode.log.state == FAILED


def test_the_realtime_clock_adds_compute_time_and_the_sim_clock_does_not(world: World) -> None:
    for clock in ("sim", "realtime"):
        episode = start(world, clock=clock)
        episode.look(0.5, 0.3)
        time.sleep(0.2)
        episode.look(0.0, 0.3)
        simulated = world.clock.now
        if clock == "sim":
            assert episode.now() == simulated
        else:
            assert episode.now() >= simulated + 0.2


def test_bad_grasp_frame_is_refused(world: World) -> None:
    episode = arrived(world)
    with pytest.raises(ValueError, match="known: world, head, hand"):
        episode.submit_grasps(good_grasps(episode), frame="elbow")
    assert episode.log.state == START_GSP  # a malformed request changes nothing


def test_shortest_search_path_is_no_longer_than_the_oracle_drive(world: World) -> None:
    episode = start(world)
    assert episode.shortest_path >= 0.0
    go_near_target(episode, radius=1.49)
    assert episode.log.path_length >= episode.shortest_path - 0.15
