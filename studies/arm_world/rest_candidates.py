"""Rest configurations of MOMA's arm compared: how far the folded arm sticks out past the base,
how high it reaches, whether the head camera sees it, and how long the moves to and from table
grasps take from it (`studies/arm_planning`'s standalone table and grasp motions).

    python -m studies.arm_world.rest_candidates --grasps 12 --out studies/arm_world/rest_candidates.json
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import mujoco
import numpy as np

from pcrgn.geometry.transforms import quat_from_matrix
from pcrgn.sim.arm.collision import CollisionChecker
from pcrgn.sim.arm.kinematics import ArmConfig
from pcrgn.sim.arm.model import HAND_BODIES, LINK_BODIES, ArmWorld, arm_world
from pcrgn.sim.arm.planning import PlannerSettings
from pcrgn.sim.render import OffscreenRenderer
from pcrgn.sim.robot import RobotConfig, head_pose
from studies.arm_planning.arm_planning import BOXES, episode_motions, plan_all

CANDIDATES = {
    "first step's rest": (0.0, 0.0, 5.38, 5.47, 0.0, 2.45, 0.0),
    "folded, hand right (chosen)": (0.0, 0.42, 5.45, 4.54, -2.26, 5.35, -2.84),
    "folded, elbow forward": (0.0, 2.712, 0.83, 1.811, 2.389, 0.863, -1.824),
    "folded, hand high": (0.0, 0.498, 5.45, 4.401, -2.095, 5.243, 1.503),
    "folded, lift 10 cm up": (0.1, 0.396, 5.439, 4.468, -2.279, 5.039, 2.391),
}
"""Named joint vectors: the first step's rest and folded ones found by a seeded random search that
minimised the footprint, with the hand ahead of the base and above 0.75 m, clear by 0.05 rad."""
HEAD_TILT = 0.45
"""The head's tilt (rad) for the view check: the head camera's usual look at a table ahead."""
FRAME = (160, 120)


def arm_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Ids of the geoms of the arm's links and the gripper."""
    bodies = [model.body(name).id for name in (*LINK_BODIES, *HAND_BODIES)]
    return np.flatnonzero(np.isin(model.geom_bodyid, bodies))


def geom_extent(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> tuple[float, float]:
    """(farthest distance from the base's vertical axis, highest z) of a box geom, or of a capsule or
    cylinder geom bounded by its capsule (m)."""
    centre, axes, size = data.geom_xpos[geom], data.geom_xmat[geom].reshape(3, 3), model.geom_size[geom]
    kind = mujoco.mjtGeom(int(model.geom_type[geom]))
    if kind in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
        points, radius = centre + np.outer([-size[1], size[1]], axes[:, 2]), size[0]
    elif kind == mujoco.mjtGeom.mjGEOM_BOX:
        corners = np.array(list(itertools.product((-1.0, 1.0), repeat=3))) * size
        points, radius = centre + corners @ axes.T, 0.0
    else:
        raise ValueError(f"geom {geom} is a {kind.name}: only boxes, capsules and cylinders are measured")
    return float(np.hypot(points[:, 0], points[:, 1]).max() + radius), float(points[:, 2].max() + radius)


def arm_extent(world: ArmWorld) -> tuple[float, float]:
    """(the arm's farthest reach from the base's axis, its top) where it is now (m)."""
    extents = np.array([geom_extent(world.model, world.data, g) for g in arm_geoms(world.model)])
    return float(extents[:, 0].max()), float(extents[:, 1].max())


def head_view_shares(world: ArmWorld, poses: dict[str, np.ndarray]) -> dict[str, tuple[float, float]]:
    """Per named joint vector, (the share of the head camera's frame the arm covers, the share of
    the frame's lower middle: the lower half, middle third), the head at pan 0, tilt HEAD_TILT."""
    head = head_pose(np.eye(4), 0.0, HEAD_TILT, RobotConfig())
    body = world.model.body("robot_head").id
    world.model.body_pos[body], world.model.body_quat[body] = head[:3, 3], quat_from_matrix(head[:3, :3])
    geoms, (width, height) = arm_geoms(world.model), FRAME
    renderer = OffscreenRenderer(world.model, width, height)
    try:
        shares = {}
        for name, q in poses.items():
            world.set_q(q)
            arm = np.isin(renderer.render(world.data, world.model.camera("head").id)[2], geoms)
            shares[name] = (float(arm.mean()), float(arm[height // 2 :, width // 3 : 2 * width // 3].mean()))
        return shares
    finally:
        renderer.close()


def candidate(name: str, q: tuple[float, ...], grasps: int, seed: int) -> dict:
    """One rest candidate's measures: its footprint, top, hand, head view and grasp motions."""
    world = arm_world(ArmConfig(rest=np.array(q)), boxes=BOXES)
    reach, top = arm_extent(world)
    frame, lower_middle = head_view_shares(world, {name: np.array(q)})[name]
    checker = CollisionChecker(world.model, world.data, world.qpos_index)
    motions, ik_failures = episode_motions(world, grasps, np.random.default_rng(seed))
    records = plan_all(world, checker, motions, PlannerSettings(), physics=False)
    moves = {}
    for kind in ("to pre-grasp", "to rest"):
        done = [r for r in records if r["kind"] == kind and r["ok"]]
        moves[kind] = {
            "motions": len([r for r in records if r["kind"] == kind]),
            "solved": len(done),
            "planned": sum(r["planned"] for r in done),
            "duration_s_median": float(np.median([r["duration"] for r in done])) if done else None,
        }
    world.set_q(np.array(q))
    return {
        "q": list(q),
        "reach_from_axis_m": reach,
        "past_base_m": reach - RobotConfig().base_radius,
        "top_m": top,
        "hand_m": world.hand_pose_world()[:3, 3].tolist(),
        "head_frame_share": frame,
        "head_lower_middle_share": lower_middle,
        "ik_failures": len(ik_failures),
        "moves": moves,
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grasps", type=int, default=12, help="table grasps per candidate")
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--only", nargs="*", default=None, help="candidate names (default: all)")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    names = args.only if args.only is not None else list(CANDIDATES)
    result = {name: candidate(name, CANDIDATES[name], args.grasps, args.seed) for name in names}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    for name, row in result.items():
        to, back = row["moves"]["to pre-grasp"], row["moves"]["to rest"]
        print(
            f"| {name} | {100 * row['past_base_m']:.1f} cm | {row['top_m']:.2f} m | {row['hand_m'][2]:.2f} m | "
            f"{100 * row['head_frame_share']:.1f}% | {to['planned']} / {back['planned']} of {to['solved']} | "
            f"{to['duration_s_median']:.2f} / {back['duration_s_median']:.2f} s |"
        )
    return result


if __name__ == "__main__":
    main()
