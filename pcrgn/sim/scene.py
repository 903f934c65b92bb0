"""Build a HouseSpec into a MuJoCo model (with `mujoco.MjSpec`) and let it settle.

Building a scene is separate from starting an episode: one Scene serves every episode of its
house. Static furniture and walls are bodies without joints; each graspable object is a free
body made of its convex parts, so what is drawn, what collides and what the grasp metric
scores are the same shape.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from pcrgn.geometry.transforms import quat_from_matrix, rotation_z
from pcrgn.sim.arm.kinematics import ArmConfig
from pcrgn.sim.arm.model import ROBOT_BITS, add_arm
from pcrgn.sim.assets.objects import ObjectModel, make_object, part_masses
from pcrgn.sim.house.spec import WALL_HEIGHT, HouseSpec
from pcrgn.sim.robot import RobotConfig
from pcrgn.sim.robot_model import add_base_geoms, add_head_geoms, add_robot

TIMESTEP = 0.002
SETTLE_SECONDS = 0.6
"""Physics time given to the objects to come to rest on their surfaces after building."""

PARKED = np.array([0.0, 0.0, 20.0])
"""Where the robot waits, above the house, while the scene settles before an episode."""

FLOOR_COLOURS = {
    "kitchen": (0.82, 0.8, 0.74),
    "bedroom": (0.7, 0.62, 0.52),
    "living_room": (0.62, 0.55, 0.48),
    "parlor": (0.75, 0.72, 0.68),
}
WALL_RGBA = [0.93, 0.92, 0.88, 1.0]
ROBOT_KINDS = ("free-hand", "moma")
"""The robots a scene can carry: the floating hand, or MOMA's lift and Kinova arm."""


@dataclass
class Scene:
    """A compiled house: the MuJoCo model and data, and the maps from MuJoCo ids to the spec."""

    house: HouseSpec
    model: mujoco.MjModel
    data: mujoco.MjData
    geom_instance: np.ndarray
    """(ngeom,) int32: the segmentation instance id of each geom, 0 for floor and robot."""
    object_models: tuple[ObjectModel, ...]
    object_bodies: np.ndarray
    """Body id of each object, in HouseSpec order."""
    object_qpos: np.ndarray
    """Address in qpos of each object's free joint (position then wxyz quaternion)."""
    object_dof: np.ndarray
    """Address in qvel of each object's free joint."""
    settle_report: dict[str, float] = field(default_factory=dict)
    robot_kind: str = "free-hand"
    """Which robot the scene carries (one of ROBOT_KINDS)."""
    arm: ArmConfig | None = None
    """MOMA's arm when `robot_kind` is "moma"; None for the free hand."""

    def object_pose(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """(position, 3x3 rotation) of object `index` now."""
        body = self.object_bodies[index]
        return self.data.xpos[body].copy(), self.data.xmat[body].reshape(3, 3).copy()


def build_scene(
    house: HouseSpec,
    robot: RobotConfig,
    head_fovy: float,
    hand_fovy: float,
    max_image: tuple[int, int] = (640, 480),
    robot_kind: str = "free-hand",
) -> Scene:
    """Compile `house` with the robot (`robot_kind`, one of ROBOT_KINDS) into a model, then settle
    the objects."""
    if robot_kind not in ROBOT_KINDS:
        raise ValueError(f"robot_kind must be one of {ROBOT_KINDS}, got {robot_kind!r}")
    spec = mujoco.MjSpec()
    spec.modelname = f"house_{house.seed}"
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.visual.global_.offwidth, spec.visual.global_.offheight = max_image
    spec.visual.quality.shadowsize = 0
    spec.visual.map.znear = 0.002
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.3, 0.3, 0.3]

    body_instance: dict[str, int] = {}
    _add_floor(spec, house)
    _add_walls(spec, house, body_instance)
    _add_furniture(spec, house, body_instance)
    models = _add_objects(spec, house, body_instance)
    arm = ArmConfig() if robot_kind == "moma" else None
    if arm is None:
        add_robot(spec, robot, head_fovy, hand_fovy)
    else:
        add_moma_robot(spec, robot, arm, head_fovy, hand_fovy)
    xmin, ymin, xmax, ymax = house.bounds
    spec.worldbody.add_light(
        pos=[(xmin + xmax) / 2, (ymin + ymax) / 2, 6.0],
        dir=[0.2, 0.1, -1.0],
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        diffuse=[0.6, 0.6, 0.6],
        castshadow=False,
    )

    model = spec.compile()
    data = mujoco.MjData(model)
    geom_instance = np.zeros(model.ngeom, dtype=np.int32)
    for name, instance in body_instance.items():
        body = model.body(name).id
        geom_instance[model.geom_bodyid == body] = instance
    bodies = np.array([model.body(f"object_{i}").id for i in range(len(house.objects))], dtype=int)
    joints = [model.body_jntadr[b] for b in bodies]
    scene = Scene(
        house,
        model,
        data,
        geom_instance,
        models,
        bodies,
        np.array([model.jnt_qposadr[j] for j in joints], dtype=int),
        np.array([model.jnt_dofadr[j] for j in joints], dtype=int),
        robot_kind=robot_kind,
        arm=arm,
    )
    scene.settle_report = settle(scene)
    return scene


def add_moma_robot(spec: mujoco.MjSpec, robot: RobotConfig, arm: ArmConfig, head_fovy: float, hand_fovy: float) -> None:
    """MOMA in place of the free hand: the base and head (mocap bodies, today's geometry, touching
    only the arm: ROBOT_BITS) and the lift and arm on the base, whose gripper carries the hand
    camera and reuses the free hand's body and finger names."""
    base = spec.worldbody.add_body(name="robot_base", mocap=True)
    add_base_geoms(base, robot, contype=ROBOT_BITS, conaffinity=ROBOT_BITS)
    head = spec.worldbody.add_body(name="robot_head", mocap=True)
    add_head_geoms(head, head_fovy, contype=ROBOT_BITS, conaffinity=ROBOT_BITS)
    add_arm(spec, base, arm, hand_fovy)


def park_robot(scene: Scene) -> None:
    """Move the robot's mocap bodies out of the house so it cannot touch anything; MOMA's arm
    rides on its base, folded at rest and held there by its servos."""
    mocaps = (
        ("robot_base", "robot_head") if scene.arm is not None else ("robot_base", "robot_head", "robot_hand_target")
    )
    for name in mocaps:
        mocap = scene.model.body(name).mocapid[0]
        scene.data.mocap_pos[mocap] = PARKED
        scene.data.mocap_quat[mocap] = [1.0, 0.0, 0.0, 0.0]
    if scene.arm is not None:
        joints = [scene.model.joint(name) for name in scene.arm.joint_names]
        scene.data.qpos[[scene.model.jnt_qposadr[j.id] for j in joints]] = scene.arm.rest
        scene.data.ctrl[[scene.model.actuator(name).id for name in scene.arm.joint_names]] = scene.arm.rest
        return
    hand = scene.model.joint("robot_hand")
    address = scene.model.jnt_qposadr[hand.id]
    scene.data.qpos[address : address + 7] = [*PARKED, 1.0, 0.0, 0.0, 0.0]


def settle(scene: Scene, seconds: float = SETTLE_SECONDS) -> dict[str, float]:
    """Step physics until the objects rest; return how far they moved and turned at worst."""
    model, data = scene.model, scene.data
    park_robot(scene)
    mujoco.mj_forward(model, data)
    start = [scene.object_pose(i) for i in range(len(scene.object_bodies))]
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    moved, turned = 0.0, 0.0
    for i, (position, rotation) in enumerate(start):
        now_position, now_rotation = scene.object_pose(i)
        moved = max(moved, float(np.linalg.norm(now_position - position)))
        cos = np.clip((np.trace(rotation.T @ now_rotation) - 1.0) / 2.0, -1.0, 1.0)
        turned = max(turned, float(np.degrees(np.arccos(cos))))
    penetration = max([0.0] + [-float(c.dist) for c in data.contact[: data.ncon]])
    return {"max_displacement_m": moved, "max_rotation_deg": turned, "max_penetration_m": penetration}


def _rgba(rgb: tuple[float, float, float]) -> list[float]:
    return [*rgb, 1.0]


def _add_floor(spec: mujoco.MjSpec, house: HouseSpec) -> None:
    xmin, ymin, xmax, ymax = house.bounds
    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[(xmax - xmin) / 2 + 1, (ymax - ymin) / 2 + 1, 0.1],
        pos=[(xmin + xmax) / 2, (ymin + ymax) / 2, 0],
        rgba=[0.5, 0.5, 0.5, 1],
    )
    for room in house.rooms:
        x0, y0, x1, y1 = room.bounds
        spec.worldbody.add_geom(
            name=f"floor_{room.name}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[(x1 - x0) / 2, (y1 - y0) / 2, 0.0005],
            pos=[(x0 + x1) / 2, (y0 + y1) / 2, 0.0005],
            rgba=_rgba(FLOOR_COLOURS[room.name]),
            contype=0,
            conaffinity=0,
        )


def _add_walls(spec: mujoco.MjSpec, house: HouseSpec, body_instance: dict[str, int]) -> None:
    for index, wall in enumerate(house.walls):
        name = f"wall_{index}"
        body = spec.worldbody.add_body(name=name, pos=[*wall.center, WALL_HEIGHT / 2])
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX, size=[wall.size[0] / 2, wall.size[1] / 2, WALL_HEIGHT / 2], rgba=WALL_RGBA
        )
        body_instance[name] = house.wall_instance_id(index)


def _add_furniture(spec: mujoco.MjSpec, house: HouseSpec, body_instance: dict[str, int]) -> None:
    for index, piece in enumerate(house.furniture):
        name = f"furniture_{index}"
        body = spec.worldbody.add_body(
            name=name, pos=[*piece.position, 0.0], quat=quat_from_matrix(rotation_z(piece.yaw))
        )
        for box in piece.model.boxes:
            body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_BOX,
                pos=list(box.center),
                size=list(box.half_size),
                rgba=list(box.rgba),
                friction=[0.8, 0.01, 0.001],
            )
        body_instance[name] = house.furniture_instance_id(index)


def _add_objects(spec: mujoco.MjSpec, house: HouseSpec, body_instance: dict[str, int]) -> tuple[ObjectModel, ...]:
    models = []
    for index, placement in enumerate(house.objects):
        model = make_object(placement.category, placement.seed)
        models.append(model)
        name = f"object_{index}"
        body = spec.worldbody.add_body(
            name=name, pos=list(placement.position), quat=quat_from_matrix(rotation_z(placement.yaw))
        )
        body.add_freejoint(name=name)
        for part_index, (part, mass) in enumerate(zip(model.parts, part_masses(model))):
            mesh = f"{name}_part{part_index}"
            spec.add_mesh(name=mesh, uservert=part.vertices.ravel().tolist(), userface=part.faces.ravel().tolist())
            body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_MESH,
                meshname=mesh,
                mass=float(mass),
                rgba=list(part.rgba),
                friction=[1.0, 0.01, 0.001],
                condim=4,
            )
        body_instance[name] = house.object_instance_id(index)
    return tuple(models)
