"""Third-person pictures of the robot with its arm, side by side with captions (`docs/images/moma_arm.png`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

from pcrgn.sim.arm.kinematics import ArmConfig
from pcrgn.sim.arm.model import ArmWorld, arm_world
from pcrgn.sim.render import OffscreenRenderer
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
