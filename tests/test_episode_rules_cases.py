"""docs/rules.md's episode rules, case by case, on the real World with scripted moves.

Every expected number below is worked out by hand from docs/rules.md's formulas (the comment next to
it shows the arithmetic), never read back from the code under test. Scene 0 (train split) is
used throughout so that the shared `world` fixture never rebuilds its house:

- episode 0: "Go to the kitchen, pick the mug and place in living room" (target on a table,
  centre about 0.97 m above the floor);
- episode 376: the robot starts 1.31 m (3-D) from its target, so arrival can be declared with
  no drive at all and the search time is exactly what the script spends.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest

from pcrgn.agents.base import Agent
from pcrgn.bench.episode import (
    FAILED,
    FINISHED,
    START_GSP,
    START_NAV,
    START_NAV_GOAL,
    Episode,
)
from pcrgn.bench.episode_client import EpisodeClient
from pcrgn.bench.protocol import Client, EpisodeOver
from pcrgn.bench.rules import Rules
from pcrgn.bench.tasks import Task, make_task
from pcrgn.geometry.grasp_quality import ObjectModelPoints, grasp_scores
from pcrgn.geometry.grasps import GraspSet
from pcrgn.grasp.antipodal import antipodal_grasps
from pcrgn.runner.run import EvalConfig, run_episode
from pcrgn.sim.house import house
from pcrgn.sim.navigation import closest_pose, near_point, near_rectangle
from pcrgn.sim.planner import UnreachableGoal, plan_path
from pcrgn.sim.replies import SegmentationRefused
from pcrgn.sim.world import World

SCENE = 0
MUG = 0
"""Episode seed: the mug in the kitchen, to be placed in the living room."""
NEAR_START = 376
"""Episode seed whose start pose already counts as arrived (1.31 m from the target)."""
ROOMS = ("bedroom", "living room", "parlor", "kitchen")
FAR_AWAY = GraspSet.from_poses(np.eye(3), [100.0, 100.0, 100.0], 0.05, 0.02)
"""A grasp 100 m from anything: C = 1 but S_n = 0 and S_fc = 2, so it scores 0."""

_BEST: dict[int, GraspSet] = {}


# ----- helpers ---------------------------------------------------------------------------------
def begin(world: World, episode_seed: int, clock: str = "sim", segmentation: bool = True) -> Episode:
    """A fresh mrgnc episode of scene 0 on the shared world."""
    task, target = make_task(world.load(SCENE), episode_seed)
    return Episode(world, task, target, Rules(), clock, segmentation)


def wait_until(world: World, seconds: float) -> None:
    """Let the simulated clock run to `seconds` (the robot idles)."""
    world.clock.advance(seconds - world.clock.now, "wait")


def target_model(world: World, index: int) -> ObjectModelPoints:
    """The target's scoring model in the world, as the referee sees it."""
    position, rotation = world.scene.object_pose(index)
    points, normals = world.scene.object_models[index].surface_points()
    return ObjectModelPoints.posed(points, normals, rotation, position)


def best_grasp(world: World, index: int) -> GraspSet:
    """The best of a few antipodal candidates on the (settled, unmoved) target; cached per object."""
    if index not in _BEST:
        model = target_model(world, index)
        candidates = antipodal_grasps(model.points, model.normals, 6, np.random.default_rng(0))
        scores = grasp_scores(candidates, model).score
        _BEST[index] = candidates[int(np.argmax(scores))]
    return _BEST[index]


def by_hand(term: dict) -> float:
    """the rules' per-grasp score from its logged terms: C * [14 min(S_n/500, 1) + 20 (2 - S_fc)]."""
    return float(term["collision_free"]) * (14.0 * min(term["s_n"] / 500.0, 1.0) + 20.0 * (2.0 - term["s_fc"]))


def reachable(world: World, xy: tuple[float, float]) -> bool:
    try:
        plan_path(world.cost_map(), world.base[:2], xy)
    except UnreachableGoal:
        return False
    return True


def ulp_steps(value: float, count: int = 64) -> Iterator[float]:
    """`value`, then its float neighbours outwards: to hit a distance that computes to exactly 1.5."""
    yield value
    up = down = value
    for _ in range(count):
        up, down = np.nextafter(up, np.inf), np.nextafter(down, -np.inf)
        yield float(up)
        yield float(down)


def arrival_distance(world: World, index: int, xy: tuple[float, float]) -> float:
    """the rules' arrival distance: 3-D, base origin on the floor to the target's centre."""
    return float(np.linalg.norm(np.array([xy[0], xy[1], 0.0]) - world.object_position(index)))


def spot_near_target(world: World, index: int, horizontal: float, exact: float | None = None) -> tuple[float, float]:
    """A reachable base position `horizontal` m (2-D) from the target; with `exact`, nudged by
    ulps until the 3-D arrival distance computes to exactly that value."""
    target = world.object_position(index)
    for angle in np.linspace(-np.pi, np.pi, 72, endpoint=False):
        x, y = target[0] + horizontal * np.cos(angle), target[1] + horizontal * np.sin(angle)
        if not reachable(world, (x, y)):
            continue
        if exact is None:
            return float(x), float(y)
        for nudged in ulp_steps(float(x)):
            if arrival_distance(world, index, (nudged, y)) == exact and reachable(world, (nudged, y)):
                return nudged, float(y)
    raise AssertionError("no reachable spot at that distance")


def table_rects(world: World, room: str) -> list[tuple[float, float, float, float]]:
    return [p.footprint for p in world.house.furniture if p.category == "table" and p.room == room]


def rect_distance(xy: tuple[float, float], rects: list[tuple[float, float, float, float]]) -> float:
    """the rules' placement distance: 2-D, base to the nearest of the tables' rectangles."""
    base = np.array(xy, dtype=float)
    return min(float(np.linalg.norm(np.clip(base, r[:2], r[2:]) - base)) for r in rects)


def spot_near_tables(
    world: World, room: str, distance: float, exact: bool = False, away_from: str | None = None
) -> tuple[float, float]:
    """A reachable base position `distance` m (2-D) off a side of a `room` table (and no nearer to
    any other `room` table); with `exact`, nudged by ulps until it computes to exactly that. With
    `away_from`, the spot is also at least 1.5 m from every table of that room."""
    rects = table_rects(world, room)
    avoid = table_rects(world, away_from) if away_from else []
    for x0, y0, x1, y1 in rects:
        sides = [(x, y0 - distance, 1) for x in np.linspace(x0, x1, 7)]
        sides += [(x, y1 + distance, 1) for x in np.linspace(x0, x1, 7)]
        sides += [(x0 - distance, y, 0) for y in np.linspace(y0, y1, 7)]
        sides += [(x1 + distance, y, 0) for y in np.linspace(y0, y1, 7)]
        for x, y, axis in sides:
            point = [float(x), float(y)]
            if not reachable(world, (point[0], point[1])) or (avoid and rect_distance(point, avoid) < 1.5):
                continue
            for nudged in ulp_steps(point[axis]) if exact else [point[axis]]:
                point[axis] = nudged
                d = rect_distance((point[0], point[1]), rects)
                if (d == distance if exact else abs(d - distance) < 1e-9) and reachable(world, (point[0], point[1])):
                    return point[0], point[1]
    raise AssertionError(f"no reachable spot {distance} m from a {room} table")


def drive_near_target(episode: Episode, radius: float = 1.2) -> None:
    world = episode.world
    target = world.object_position(episode.target_index)
    goal = closest_pose(world.cost_map(), world.base[:2], near_point(world.cost_map(), target, radius))
    episode.move_to(goal[0], goal[1], float(np.arctan2(target[1] - goal[1], target[0] - goal[0])))


def drive_near_goal_table(mover: Episode | Client, world: World, room: str, radius: float = 1.2) -> None:
    costmap = world.cost_map()
    accept = np.zeros(costmap.shape, dtype=bool)
    for rect in table_rects(world, room):
        accept |= near_rectangle(costmap, rect, radius)
    goal = closest_pose(costmap, world.base[:2], accept)
    mover.move_to(goal[0], goal[1], 0.0)


class Script(Agent):
    """A scripted agent: runs its steps in order (each gets the Client)."""

    name = "script"
    privileged = True

    def __init__(self, *steps: Callable[[Client], object]):
        self.steps = steps
        self.returned: list[object] = []

    def run(self, client: Client) -> None:
        for step in self.steps:
            self.returned.append(step(client))


def run_script(world: World, episode_seed: int, *steps: Callable[[Client], object], track: str = "easy") -> dict:
    """One run_episode on the sim clock with the scripted agent; its result record."""
    return run_episode(
        EvalConfig("script", track, clock="sim", robot="free-hand"), SCENE, episode_seed, world, agent=Script(*steps)
    )


def declare(client: Client) -> bool:
    return client.declare_arrival()


def place(client: Client) -> bool:
    return client.request_place()


# ----- the task --------------------------------------------------------------------------------
def test_instruction_wording_by_hand() -> None:
    """the rules' template, with the underscores of room and category names read as spaces."""
    task = Task(3, 7, "living_room", "mustard_bottle", "kitchen")
    assert task.instruction == "Go to the living room, pick the mustard bottle and place in kitchen"


@pytest.mark.parametrize("scene_seed", range(0, 64, 3))
def test_every_task_is_a_unique_object_of_room_a_and_another_room_c_with_a_table(scene_seed: int) -> None:
    """B is the only object of its category in room A (by label and by position); C != A has a table."""
    spec = house(scene_seed)
    assert sorted(r.name.replace("_", " ") for r in spec.rooms) == sorted(ROOMS)
    pattern = re.compile(rf"Go to the ({'|'.join(ROOMS)}), pick the ([a-z ]+) and place in ({'|'.join(ROOMS)})")
    for episode_seed in range(4):
        task, target = make_task(spec, episode_seed)
        match = pattern.fullmatch(task.instruction)
        assert match is not None, task.instruction
        room_a, object_b, room_c = match.groups()
        obj = spec.objects[target]
        assert (obj.room.replace("_", " "), obj.category.replace("_", " ")) == (room_a, object_b)
        assert spec.room(obj.room).contains(*obj.position[:2])
        same = [o for o in spec.objects if o.category == obj.category]
        assert sum(o.room == obj.room for o in same) == 1
        assert sum(spec.room(obj.room).contains(*o.position[:2]) for o in same) == 1
        assert room_c != room_a
        tables = [p for p in spec.furniture if p.category == "table" and p.room == task.goal_room]
        assert tables and all(spec.room(task.goal_room).contains(*p.position) for p in tables)


# ----- search ----------------------------------------------------------------------------------
def test_arrival_at_the_start_scores_the_full_search_term(world: World) -> None:
    """T_search = 0: search = (1 - 0/600) * 40 = 40; search track = 100. Nothing else is earned."""
    result = run_script(world, NEAR_START, declare)
    assert result["arrival_distance"] < 1.5 and result["t_search"] == 0.0
    assert result["stage"] == START_GSP and result["failure"] == "the agent stopped in START_GSP"
    assert result["search"] == 40.0 and result["total"] == 40.0
    assert result["tracks"] == {"easy": 40.0, "normal": 40.0, "grasp": 0.0, "search": 100.0}


@pytest.mark.parametrize(
    ("t_search", "search", "search_track"),
    [
        (90.0, 34.0, 85.0),  # (1 - 90/600) * 40 = 0.85 * 40; * 100 = 85
        (300.0, 20.0, 50.0),  # (1 - 300/600) = 0.5
        (650.0, 0.0, 0.0),  # past the 600 s budget the term is 0 (but the episode runs on)
    ],
)
def test_search_score_at_a_known_declaration_time(
    world: World, t_search: float, search: float, search_track: float
) -> None:
    """The robot idles until `t_search`, then declares: the search term by the rules' formula."""
    result = run_script(world, NEAR_START, lambda c: wait_until(world, t_search), declare, track="search")
    assert result["t_search"] == pytest.approx(t_search, abs=1e-9)
    assert result["stage"] == START_GSP  # accepted: 650 s is before the 700 s kill
    assert result["search"] == pytest.approx(search, abs=1e-9)
    assert result["total"] == pytest.approx(search_track, abs=1e-9)  # the search track's total


def test_search_time_is_the_sum_of_the_simulated_actions(world: World) -> None:
    """look: max(|0.75 - 0|, |0.35 - 0.35|) / 1.5 rad/s = 0.5 s; one capture 0.1 s; a turn on
    the spot by 1 rad at 1 rad/s = 1.0 s. T_search = 1.6 s: search = (1 - 1.6/600) * 40 =
    39.89333...; search track = (1 - 1.6/600) * 100 = 99.73333..."""

    def turn(client: Client) -> None:
        x, y, yaw = client.base_pose()
        client.move_to(x, y, yaw + 1.0)

    result = run_script(world, NEAR_START, lambda c: c.look(0.75, 0.35), lambda c: c.sensors("head"), turn, declare)
    assert result["t_search"] == pytest.approx(1.6, abs=1e-12)
    assert result["search"] == pytest.approx(40.0 - 1.6 / 15.0, abs=1e-12)  # 40 * 1.6/600 = 1.6/15
    assert result["tracks"]["search"] == pytest.approx(100.0 - 1.6 / 6.0, abs=1e-12)


@pytest.mark.parametrize(("distance", "accepted"), [(1.5, False), (1.49, True)])
def test_arrival_radius_is_strict_and_three_dimensional(world: World, distance: float, accepted: bool) -> None:
    """3-D distance exactly 1.5 m fails (needs < 1.5 m); 1.49 m passes."""
    episode = begin(world, MUG)
    z = float(world.object_position(episode.target_index)[2])
    horizontal = float(np.sqrt(distance**2 - z**2))  # the horizontal leg of the 3-D distance
    xy = spot_near_target(world, episode.target_index, horizontal, exact=distance if distance == 1.5 else None)
    episode.move_to(xy[0], xy[1], 0.0)
    assert episode.declare_arrival() is accepted
    assert episode.log.arrival_distance == pytest.approx(distance, abs=1e-12)
    if accepted:
        assert episode.log.state == START_GSP and episode.log.t_search == world.clock.now
    else:
        assert episode.log.arrival_distance == 1.5  # the set-up really hit 1.5 exactly
        assert episode.log.state == FAILED and "needs < 1.5 m" in episode.log.failure
        assert episode.log.t_search is None


def test_arrival_within_1_5_m_on_the_floor_plan_but_not_in_3d_fails(world: World) -> None:
    """2-D 1.40 m from a mug 0.97 m up: 3-D sqrt(1.40^2 + z^2) ~ 1.70 m >= 1.5 m, so it fails."""
    episode = begin(world, MUG)
    z = float(world.object_position(episode.target_index)[2])
    assert 0.9 < z < 1.0
    xy = spot_near_target(world, episode.target_index, 1.40)
    episode.move_to(xy[0], xy[1], 0.0)
    assert not episode.declare_arrival()
    assert episode.log.arrival_distance == pytest.approx(np.hypot(1.40, z), abs=1e-9)
    assert episode.log.state == FAILED


# ----- grasp -----------------------------------------------------------------------------------
def test_grasp_terms_follow_spec_formula_and_the_grasp_track_doubles_the_mean(world: World) -> None:
    """Best grasp s and a far one (0): grasp = (s + 0)/2; grasp track = 2 * grasp = s."""
    _, target = make_task(world.load(SCENE), NEAR_START)
    grasps = lambda c: c.submit_grasps(GraspSet(np.vstack([best_grasp(world, target).array, FAR_AWAY.array])))  # noqa: E731
    result = run_script(world, NEAR_START, declare, grasps, track="grasp")
    terms = result["grasp_terms"]
    assert len(terms) == 2 and by_hand(terms[1]) == 0.0
    s = by_hand(terms[0])
    assert 0.0 < s <= 50.0
    assert [t["score"] for t in terms] == pytest.approx([s, 0.0])
    assert result["grasp"] == pytest.approx(s / 2)
    assert result["stage"] == START_NAV_GOAL
    assert result["total"] == pytest.approx(s) == result["tracks"]["grasp"]
    assert result["tracks"]["easy"] == pytest.approx(40.0 + s / 2)  # search at T = 0, no place


def test_only_the_first_ten_grasps_count(world: World) -> None:
    """Ten zero grasps then a good 11th: the 11th is dropped, mean (10 * 0)/10 = 0, so FAILED."""
    episode = begin(world, NEAR_START)
    assert episode.declare_arrival()
    grasps = GraspSet(np.vstack([FAR_AWAY.array] * 10 + [best_grasp(world, episode.target_index).array]))
    assert episode.submit_grasps(grasps) == 0.0
    assert len(episode.log.grasp_terms) == 10
    assert episode.log.state == FAILED and "scored 0" in episode.log.failure
    assert episode.log.t_search == 0.0  # the search score earned is kept


def test_a_good_tenth_grasp_counts_for_a_tenth(world: World) -> None:
    """Nine zero grasps then the best one s: mean (9 * 0 + s)/10 = s/10 > 0, so the grasp succeeds."""
    episode = begin(world, NEAR_START)
    assert episode.declare_arrival()
    grasps = GraspSet(np.vstack([FAR_AWAY.array] * 9 + [best_grasp(world, episode.target_index).array]))
    score = episode.submit_grasps(grasps)
    s = by_hand(episode.log.grasp_terms[9])
    assert s > 0 and score == pytest.approx(s / 10)
    assert episode.log.state == START_NAV_GOAL and episode.log.t_grasp == world.clock.now


def test_a_colliding_force_closure_grasp_scores_zero_and_fails(world: World) -> None:
    """A 0.09 m grasp from above, its point 5 cm over the mug's centre and 2 cm toward -x (the cup's
    axis is about 14 mm that way, the handle on +x): one jaw closes on the cup's outer wall, the
    other starts inside the opposite wall and meets its inner face, so it is force-closure (S_fc < 2)
    with normal-aligned points (S_n > 0) and without the collision would score
    14 * S_n/500 + 20 * (2 - S_fc) > 0; but that finger is in the wall, C = 0, score 0: FAILED.

    Until issue 7 the grasp here was 0.10 m wide, 4 cm over the mug's centre itself. Its -x jaw's contact
    was the handle's inner face 0.1 mm inside the jaw's start; with the tangent-plane contacts the face
    crosses the line 0.3 mm beyond the start, so that jaw starts inside the handle, meets nothing before
    the centre, and the grasp is no longer force-closure, so it no longer tests what this test is for."""
    episode = begin(world, MUG)
    drive_near_target(episode)
    assert episode.declare_arrival()
    approach, closing = np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0])
    rotation = np.stack([approach, closing, np.cross(approach, closing)], axis=1)
    centre = world.object_position(episode.target_index)
    grasp = GraspSet.from_poses(rotation, centre + [-0.02, 0.0, 0.05], 0.09, 0.02)
    assert episode.submit_grasps(grasp) == 0.0
    (term,) = episode.log.grasp_terms
    assert not term["collision_free"] and term["s_fc"] < 2.0 and term["s_n"] > 0
    assert term["score"] == 0.0
    assert episode.log.state == FAILED and episode.log.stage == START_GSP
    assert episode.log.t_search is not None and episode.log.grasp == 0.0


def test_submitting_no_grasp_scores_zero_and_fails(world: World) -> None:
    episode = begin(world, NEAR_START)
    assert episode.declare_arrival()
    assert episode.submit_grasps(np.zeros((0, 17))) == 0.0
    assert episode.log.state == FAILED and episode.log.grasp_terms == []


# ----- place -----------------------------------------------------------------------------------
def test_place_time_runs_from_grasp_success_to_the_request(world: World) -> None:
    """Arrival at T = 0 (40), grasp success at t_g; drive to the goal table; idle until
    t_g + 120 s; request: T_place = 120 s, place = (1 - 120/600) * 10 = 8.0."""
    episode = begin(world, NEAR_START)
    assert episode.declare_arrival()
    assert episode.submit_grasps(best_grasp(world, episode.target_index)) > 0
    t_grasp = episode.log.t_grasp
    drive_near_goal_table(episode, world, episode.task.goal_room)
    wait_until(world, t_grasp + 120.0)
    assert episode.request_place() and episode.log.state == FINISHED
    assert episode.log.t_place == pytest.approx(120.0, abs=1e-9)


def test_place_score_follows_its_time_and_finishes(world: World) -> None:
    """Whatever T_place is, the record's place term is (1 - T_place/600) * 10 and easy = 40 + grasp
    + place, for a place requested well inside the budget."""

    task, target = make_task(world.load(SCENE), NEAR_START)
    grasp = lambda c: c.submit_grasps(best_grasp(world, target))  # noqa: E731
    drive = lambda c: drive_near_goal_table(c, world, task.goal_room)  # noqa: E731
    result = run_script(world, NEAR_START, declare, grasp, drive, place)
    assert result["state"] == FINISHED and 0 < result["t_place"] < 600
    assert result["place"] == pytest.approx((1 - result["t_place"] / 600) * 10)
    assert result["total"] == pytest.approx(40.0 + result["grasp"] + result["place"])


@pytest.mark.parametrize(("distance", "accepted"), [(1.5, False), (1.45, True)])
def test_place_radius_is_strict_and_two_dimensional(world: World, distance: float, accepted: bool) -> None:
    """2-D 1.5 m from the goal-room table's rectangle fails; 1.45 m passes, though the 3-D
    distance to the table top (about 0.75 m up) would be sqrt(1.45^2 + 0.75^2) ~ 1.63 m."""
    episode = begin(world, MUG)
    drive_near_target(episode)
    assert episode.declare_arrival()
    grasp = episode.submit_grasps(best_grasp(world, episode.target_index))
    assert grasp > 0
    xy = spot_near_tables(world, episode.task.goal_room, distance, exact=distance == 1.5)
    episode.move_to(xy[0], xy[1], 0.0)
    assert episode.request_place() is accepted
    assert episode.log.place_distance == pytest.approx(distance, abs=1e-12)
    if accepted:
        assert episode.log.state == FINISHED
    else:
        assert episode.log.place_distance == 1.5  # the set-up really hit 1.5 exactly
        assert episode.log.state == FAILED and "needs < 1.5 m" in episode.log.failure
        assert episode.log.t_place is None
        assert episode.log.t_search is not None and episode.log.grasp == grasp  # both kept


def test_a_table_in_another_room_does_not_count(world: World) -> None:
    """1.0 m from the bedroom's table (the goal is the living room, > 1.5 m away): FAILED."""
    episode = begin(world, MUG)
    assert episode.task.goal_room == "living_room"
    drive_near_target(episode)
    assert episode.declare_arrival() and episode.submit_grasps(best_grasp(world, episode.target_index)) > 0
    xy = spot_near_tables(world, "bedroom", 1.0, away_from="living_room")
    assert rect_distance(xy, table_rects(world, "living_room")) >= 1.5
    episode.move_to(xy[0], xy[1], 0.0)
    assert not episode.request_place()
    assert episode.log.state == FAILED and "living_room table" in episode.log.failure


def test_a_place_after_600_s_from_the_grasp_scores_zero_but_finishes(world: World) -> None:
    """Grasp success at t_g < 50 s, request at 690 s: T_place > 600 s, place = 0; still FINISHED."""
    episode = begin(world, NEAR_START)
    assert episode.declare_arrival() and episode.submit_grasps(best_grasp(world, episode.target_index)) > 0
    drive_near_goal_table(episode, world, episode.task.goal_room)
    assert episode.log.t_grasp < 50.0 and world.clock.now < 690.0
    wait_until(world, 690.0)
    assert episode.request_place() and episode.log.state == FINISHED
    assert episode.log.t_place > 600.0


# ----- the state machine -------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("steps", "stage", "kept"),
    [
        # request_place in START_NAV: nothing earned.
        (("place",), START_NAV, 0.0),
        # submit_grasps in START_NAV: nothing earned.
        (("grasp",), START_NAV, 0.0),
        # a second declaration in START_GSP: the search term (T = 0: 40) is kept.
        (("declare", "declare"), START_GSP, 40.0),
        # request_place in START_GSP (no grasp yet): 40 kept.
        (("declare", "place"), START_GSP, 40.0),
        # a second grasp submission in START_NAV_GOAL: 40 + grasp kept (grasp added below).
        (("declare", "grasp", "grasp"), START_NAV_GOAL, 40.0),
        # declaring again after the grasp: 40 + grasp kept.
        (("declare", "grasp", "declare"), START_NAV_GOAL, 40.0),
    ],
)
def test_a_request_out_of_order_fails_and_keeps_the_score(
    world: World, steps: tuple[str, ...], stage: str, kept: float
) -> None:
    """The out-of-order request returns a refusal, ends in FAILED; the next request is refused."""
    _, target = make_task(world.load(SCENE), NEAR_START)
    actions: dict[str, Callable[[Client], object]] = {
        "declare": declare,
        "grasp": lambda c: c.submit_grasps(best_grasp(world, target)),
        "place": place,
    }
    after = lambda c: c.look(0.2, 0.35)  # noqa: E731  (must raise EpisodeOver: never reached)
    agent = Script(*(actions[s] for s in steps), after)
    result = run_episode(
        EvalConfig("script", "easy", clock="sim", robot="free-hand"), SCENE, NEAR_START, world, agent=agent
    )
    assert result["state"] == FAILED and "out of order" in result["failure"]
    assert result["stage"] == stage and result["error"] is None
    assert len(agent.returned) == len(steps)  # the look after the failure raised EpisodeOver
    assert agent.returned[-1] in (False, 0.0)
    assert result["place"] == 0.0
    assert result["total"] == pytest.approx(kept + result["grasp"])
    if "grasp" in steps[1:]:
        assert result["grasp"] > 0  # a grasp earned before the failure is kept


# ----- time: budget, kill, clocks ----------------------------------------------------------------
def test_requests_are_served_until_700_s_then_the_episode_is_killed(world: World) -> None:
    episode = begin(world, NEAR_START)
    wait_until(world, 699.9)
    episode.look(0.0, 0.35)  # served: 699.9 s <= 700 s
    assert episode.log.state == START_NAV
    wait_until(world, 700.1)
    with pytest.raises(EpisodeOver, match="killed at 700 s"):
        episode.declare_arrival()
    assert episode.log.state == FAILED and episode.log.t_search is None
    with pytest.raises(EpisodeOver, match="over"):
        episode.sensors("head")


def test_the_kill_keeps_the_score_earned(world: World) -> None:
    """Declared at 650 s (search 0, clamped), grasp s, then a request at 700.5 s is killed:
    easy = 0 + s + 0 = s; grasp track = 2 s; search track = 0."""
    _, target = make_task(world.load(SCENE), NEAR_START)
    result = run_script(
        world,
        NEAR_START,
        lambda c: wait_until(world, 650.0),
        declare,
        lambda c: c.submit_grasps(best_grasp(world, target)),
        lambda c: wait_until(world, 700.5),
        place,
    )
    s = result["grasp"]
    assert s > 0 and result["state"] == FAILED and "killed at 700 s" in result["failure"]
    assert result["stage"] == START_NAV_GOAL and result["t_search"] == pytest.approx(650.0, abs=1e-9)
    assert result["tracks"] == pytest.approx({"easy": s, "normal": s, "grasp": 2 * s, "search": 0.0})


def test_the_time_budget_is_600_s_as_the_agent_sees_it(world: World) -> None:
    episode = begin(world, NEAR_START)
    client = EpisodeClient(episode)
    wait_until(world, 150.0)
    assert client.time() == pytest.approx(150.0) and client.time_left() == pytest.approx(450.0)


def test_sim_clock_totals_are_exactly_reproducible_and_ignore_compute(world: World) -> None:
    """The same scripted episode twice, the second with 0.1 s of extra 'thinking' per step: on
    the sim clock every time and total is bit-for-bit equal, T_search = 0.5 + 0.1 = 0.6 s by
    hand; on the realtime clock the thinking is added to T_search."""
    task, target = make_task(world.load(SCENE), NEAR_START)

    def script(think: float) -> list[Callable[[Client], object]]:
        def thinking(step: Callable[[Client], object]) -> Callable[[Client], object]:
            return lambda c: (time.sleep(think), step(c))[1]

        return [
            thinking(lambda c: c.look(0.75, 0.35)),  # 0.75 / 1.5 = 0.5 s
            thinking(lambda c: c.sensors("head")),  # 0.1 s
            thinking(declare),
            thinking(lambda c: c.submit_grasps(best_grasp(world, target))),
            thinking(lambda c: drive_near_goal_table(c, world, task.goal_room)),
            thinking(place),
        ]

    runs = [
        run_episode(
            EvalConfig("script", "easy", clock="sim", robot="free-hand"),
            SCENE,
            NEAR_START,
            world,
            agent=Script(*script(t)),
        )
        for t in (0.0, 0.1)
    ]
    for key in ("total", "tracks", "search", "grasp", "place", "t_search", "t_place", "t_end", "state"):
        assert runs[0][key] == runs[1][key], key
    assert runs[0]["state"] == FINISHED
    assert runs[0]["t_search"] == pytest.approx(0.6, abs=1e-12)
    assert runs[0]["search"] == pytest.approx((1 - 0.6 / 600) * 40, abs=1e-12)  # 39.96

    realtime = run_episode(
        EvalConfig("script", "easy", clock="realtime", robot="free-hand"),
        SCENE,
        NEAR_START,
        world,
        agent=Script(*script(0.1)),
    )
    assert realtime["t_search"] >= 0.6 + 3 * 0.1  # three steps of 0.1 s thinking before declaring
    assert realtime["search"] < runs[0]["search"]


# ----- segmentation ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("track", "override", "allowed"),
    [
        ("easy", None, True),  # docs/rules.md: easy allows ground-truth segmentation
        ("normal", None, False),  # docs/rules.md: normal has none
        ("easy", False, False),  # an explicit override wins
    ],
)
def test_segmentation_is_refused_where_the_track_does_not_allow_it(
    world: World, track: str, override: bool | None, allowed: bool
) -> None:
    """A refused segmentation request raises to the agent and changes nothing (no time spent)."""
    seen: dict[str, object] = {}

    def probe(client: Client) -> None:
        seen["allowed"] = client.segmentation_allowed
        before = client.time()
        try:
            seen["mask"] = client.sensors("head", segmentation=True).segmentation
        except SegmentationRefused:
            seen["refused"] = True
            assert client.time() == before  # no capture happened
        plain = client.sensors("head")
        seen["plain"] = plain.segmentation

    config = EvalConfig("script", track, clock="sim", segmentation=override, robot="free-hand")
    result = run_episode(config, SCENE, NEAR_START, world, agent=Script(probe, declare))
    assert seen["allowed"] is allowed
    assert seen.get("refused", False) is not allowed
    assert (seen.get("mask") is not None) is allowed
    assert seen["plain"] is None
    assert result["stage"] == START_GSP and result["error"] is None  # the refusal did not end it
