"""Third-person pictures of the robot with its arm, side by side with captions: the bare arm
(`docs/images/moma_arm.png`) and MOMA in its house at moments of an episode (`robot.png` of
`pcrgn scene show` and `pcrgn demo` with `--robot moma`).

In a house the free camera must not look from behind a wall or a cabinet: `house_view` casts a
ray from the robot towards each candidate camera place, preferring a view from behind and to a
side (where the arm shows), and moves the camera in front of whatever is in the way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from PIL import Image

from pcrgn.sim.arm.kinematics import ArmConfig
from pcrgn.sim.arm.model import ArmWorld, arm_world
from pcrgn.sim.render import OffscreenRenderer
from pcrgn.sim.world import World
from pcrgn.viz.frames import captioned

TABLE = ((0.95, 0.0, 0.36), (0.25, 0.4, 0.36))
"""A table 0.72 m high whose near edge is 0.7 m in front of the base (centre, half-size; m)."""
REACH = (0.49, 0.05, 4.16, 4.65, -0.06, 2.07, 0.03)
"""A joint vector with the hand 0.8 m in front of the base, 0.82 m high, pointing down at the table top."""


@dataclass(frozen=True)
class View:
    """A free camera: the point it looks at (m), its distance (m), azimuth and elevation (degrees)."""

    lookat: tuple[float, float, float] = (0.45, 0.0, 0.7)
    distance: float = 2.4
    azimuth: float = 100.0
    elevation: float = -12.0


def robot_views(
    world: ArmWorld, poses: dict[str, np.ndarray], view: View = View(), size: tuple[int, int] = (640, 480)
) -> list[np.ndarray]:
    """One captioned RGB picture of `world` per named joint vector in `poses`, all from `view`;
    the world is left at the last pose."""
    renderer = OffscreenRenderer(world.model, *size)
    try:
        pictures = []
        for name, q in poses.items():
            world.set_q(q)
            rgb = renderer.render_view(world.data, np.array(view.lookat), view.distance, view.azimuth, view.elevation)
            pictures.append(captioned(rgb, name))
        return pictures
    finally:
        renderer.close()


def save_arm_picture(path: Path, config: ArmConfig = ArmConfig()) -> Path:
    """The arm at its rest configuration and reaching a table top, side by side, as a PNG at `path`."""
    world = arm_world(config, boxes=(TABLE,))
    poses = {"rest": np.asarray(config.rest), "reaching a table top (0.72 m)": np.asarray(REACH)}
    pictures = robot_views(world, poses)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.concatenate(pictures, axis=1)).save(path, optimize=True)
    return path


HOUSE_PANEL = (480, 360)
"""Width and height (px) of one panel of a house's robot picture (less where the scene's offscreen
buffer, its largest camera, is smaller)."""
LOOK_AHEAD, LOOK_HEIGHT = 0.3, 0.75
"""The camera looks at this point in front of the base (m) and this high (m): the arm's work space."""
HOUSE_DISTANCE, MIN_DISTANCE, CLEARANCE = 2.4, 0.8, 0.15
"""The camera's preferred distance from that point, the nearest it comes when something is in the
way, and how far it stays in front of what is in the way (m)."""
HOUSE_ELEVATION = -25.0
"""Degrees: the camera looks down a little, over low furniture."""
AZIMUTHS = (-45.0, -90.0, 45.0, 90.0, -135.0, 135.0, 0.0, 180.0)
"""Camera azimuths from the robot's heading (degrees), preferred first: 0 looks from straight behind,
and from a negative one the mast does not hide the arm."""
VISIBLE_GROUPS = np.array([1, 1, 1, 0, 0, 0], dtype=np.uint8)
"""The geom groups MuJoCo draws by default: only they can hide the robot."""


@dataclass(frozen=True)
class Moment:
    """The house and the robot at one moment of an episode, kept to be drawn afterwards."""

    caption: str
    base: tuple[float, float, float]
    """The base's (x, y, yaw) then."""
    qpos: np.ndarray
    mocap_pos: np.ndarray
    mocap_quat: np.ndarray
    """The MuJoCo state that places everything: joints and objects, and the mocap base and head."""


def capture_moment(world: World, caption: str) -> Moment:
    """A copy of `world`'s state now, captioned; nothing changes."""
    data = world.scene.data
    return Moment(caption, world.base, data.qpos.copy(), data.mocap_pos.copy(), data.mocap_quat.copy())


def _put(world: World, moment: Moment) -> None:
    """Put `moment`'s state into the world's MuJoCo data and recompute its kinematics."""
    model, data = world.scene.model, world.scene.data
    data.qpos[:], data.mocap_pos[:], data.mocap_quat[:] = moment.qpos, moment.mocap_pos, moment.mocap_quat
    mujoco.mj_forward(model, data)


def _robot_roots(model: mujoco.MjModel) -> set[int]:
    """The root bodies of the robot's parts (base with lift and arm, head, free hand)."""
    return {int(model.body_rootid[b]) for b in range(model.nbody) if model.body(b).name.startswith("robot")}


def clear_distance(world: World, start: np.ndarray, direction: np.ndarray) -> float:
    """How far (m) from `start` along unit `direction` nothing but the robot is in the way (inf: nothing)."""
    model, data = world.scene.model, world.scene.data
    robot, geom, travelled = _robot_roots(model), np.zeros(1, dtype=np.int32), 0.0
    for _ in range(32):  # step through the robot's own geoms
        hit = mujoco.mj_ray(model, data, start + travelled * direction, direction, VISIBLE_GROUPS, 1, -1, geom)
        if hit < 0:
            return math.inf
        travelled += hit
        if int(model.body_rootid[model.geom_bodyid[geom[0]]]) not in robot:
            return travelled
        travelled += 1e-3
    return travelled


def house_view(world: World, base: tuple[float, float, float]) -> View:
    """A camera on the robot with its base at `base` (x, y, yaw) in the world's state now: from the
    first of `AZIMUTHS` with nothing in the way at `HOUSE_DISTANCE`, else from the clearest of
    them, brought in front of what is in the way."""
    x, y, yaw = base
    lookat = (x + LOOK_AHEAD * math.cos(yaw), y + LOOK_AHEAD * math.sin(yaw), LOOK_HEIGHT)
    elevation = math.radians(HOUSE_ELEVATION)
    best = (-1.0, 0.0)
    for offset in AZIMUTHS:
        azimuth = math.degrees(yaw) + offset
        a = math.radians(azimuth)
        forward = (math.cos(elevation) * math.cos(a), math.cos(elevation) * math.sin(a), math.sin(elevation))
        clear = clear_distance(world, np.array(lookat), -np.array(forward))  # the free camera looks along `forward`
        if clear >= HOUSE_DISTANCE + CLEARANCE:
            return View(lookat, HOUSE_DISTANCE, azimuth, HOUSE_ELEVATION)
        best = max(best, (clear, azimuth))
    clear, azimuth = best
    return View(lookat, max(MIN_DISTANCE, clear - CLEARANCE), azimuth, HOUSE_ELEVATION)


def house_pictures(world: World, moments: Sequence[Moment], size: tuple[int, int] = HOUSE_PANEL) -> list[np.ndarray]:
    """One captioned RGB picture of the robot in its house per moment, each from its `house_view`;
    the world is left in the state it was in."""
    model = world.scene.model
    size = (min(size[0], model.vis.global_.offwidth), min(size[1], model.vis.global_.offheight))
    now = capture_moment(world, "now")
    renderer = OffscreenRenderer(model, *size)
    try:
        pictures = []
        for moment in moments:
            _put(world, moment)
            view = house_view(world, moment.base)
            rgb = renderer.render_view(
                world.scene.data, np.array(view.lookat), view.distance, view.azimuth, view.elevation
            )
            pictures.append(captioned(rgb, moment.caption))
        return pictures
    finally:
        renderer.close()
        _put(world, now)


def save_house_picture(path: Path, world: World, moments: Sequence[Moment]) -> Path:
    """`house_pictures` of `moments` side by side, as a PNG at `path`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.concatenate(house_pictures(world, moments), axis=1)).save(path, optimize=True)
    return path
