"""`pcrgn scene show`: pictures of one house from the robot's start pose (and of MOMA's arm in it)."""

from __future__ import annotations

from pathlib import Path

from pcrgn.geometry.camera import Intrinsics
from pcrgn.sim.robot import DEFAULT_ROBOT
from pcrgn.sim.world import World, WorldConfig
from pcrgn.viz.frames import save_frame_strip
from pcrgn.viz.robot import capture_moment, save_house_picture
from pcrgn.viz.topdown import save_map


def show_scene(
    seed: int, episode_seed: int, out: Path, width: int = 640, height: int = 480, robot: str = DEFAULT_ROBOT
) -> list[Path]:
    """Build house `seed` with `robot` (WorldConfig.robot_kind), start episode `episode_seed` and write
    the map and camera views; with MOMA's arm also the robot in the house, seen from behind it."""
    out.mkdir(parents=True, exist_ok=True)
    camera = Intrinsics.default(width, height)
    world = World(WorldConfig(head_camera=camera, hand_camera=camera, robot_kind=robot))
    world.reset(seed, episode_seed, allow_segmentation=True)
    house = world.house
    paths = [
        save_map(
            out / "map.png",
            house,
            world.cost_map(),
            robot=world.base,
            title=f"house {seed}: {len(house.furniture)} furniture, {len(house.objects)} objects",
        )
    ]
    for name in ("head", "hand"):
        paths.append(save_frame_strip(out / f"{name}.png", world.sensors(name, segmentation=True)))
    if robot == "moma":
        paths.append(save_house_picture(out / "robot.png", world, [capture_moment(world, "start")]))
    return paths
