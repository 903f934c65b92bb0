"""Collision checks of arm configurations: does the arm at joint vector q touch the scene or itself?

The checker answers on its own copy of the model and data, so checking moves nothing in the world.
Each query copies the world's state (objects, base and head poses, finger openings), writes the
arm's 7 joints, runs MuJoCo's kinematics and collision detection, and keeps the contacts of the
arm's side: the lift's body and every body below it (links, gripper, fingers), plus a carried
object, which rides along in the hand. These count against everything else, furniture, walls,
objects, the floor and the robot's own base, mast and head (every geom that can collide at all),
and against each other beyond the pairs the model excludes (adjacent links, as the URDF's
collision matrix does).

In the copy, contact filtering (contype/conaffinity) is rewritten so that MuJoCo only looks at
pairs with an arm geom in them: objects resting on tables cost nothing.
"""

from __future__ import annotations

import copy
import functools
from collections.abc import Iterable
from dataclasses import dataclass

import mujoco
import numpy as np

HAND_SITE = "arm_hand"
"""The site at the hand frame (GraspNet's grasp frame), the body a carried object rides on."""
_ARM_BITS, _WORLD_BITS = (1, 3), (2, 0)
"""(contype, conaffinity) in the checker's copy: arm-arm and arm-world pairs collide, world-world never."""


@dataclass(frozen=True)
class Contact:
    """One contact of the arm's side: the two geoms (labels) and how deep they interpenetrate (m)."""

    arm: str
    other: str
    depth: float


class CollisionChecker:
    """Collision queries of the arm at joint vectors, against the state of `data` at query time.

    `qpos_index` holds the qpos addresses of the lift and joints 1-6. `ignore` names geoms, or
    bodies whose geoms, that never count (the grasp's target while the fingers close on it).
    `carried` names a free body held in the hand: it keeps its pose relative to the hand frame
    at construction, counts as part of the arm, and its contacts with the gripper and the link it
    sits on (the grip itself: a long object held can rest against the wrist) do not count."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        qpos_index: np.ndarray,
        ignore: Iterable[str] = (),
        carried: str | None = None,
    ) -> None:
        self.source = data
        self.qpos_index = np.asarray(qpos_index, dtype=int)
        if self.qpos_index.shape != (7,):
            raise ValueError(f"qpos_index must hold 7 qpos addresses (lift, joints 1-6), got {qpos_index}")
        self.model = copy.deepcopy(model)
        self.data = mujoco.MjData(self.model)
        self.joints = np.array([_joint_at(model, int(a)) for a in self.qpos_index])
        self.hand_site = model.site(HAND_SITE).id
        arm_bodies = _subtree(model, int(model.jnt_bodyid[self.joints[0]]))
        hand_body = int(model.site_bodyid[self.hand_site])
        gripper_bodies = _subtree(model, int(model.body_parentid[hand_body]))  # link 6 and the hand on it
        self.carried_body = _body_id(model, carried) if carried is not None else -1
        self.carried_qpos = _free_joint_qpos(model, self.carried_body) if carried is not None else -1
        collidable = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
        carried_geoms = model.geom_bodyid == self.carried_body
        on_arm = (np.isin(model.geom_bodyid, list(arm_bodies)) & collidable) | carried_geoms
        world = collidable & ~on_arm
        ignored = _named_geoms(model, ignore)
        self.arm_geoms = np.flatnonzero(on_arm & ~ignored)
        for geoms, (contype, conaffinity) in ((on_arm, _ARM_BITS), (world, _WORLD_BITS), (ignored, (0, 0))):
            self.model.geom_contype[geoms], self.model.geom_conaffinity[geoms] = contype, conaffinity
        self._is_arm = on_arm
        self._is_gripper = np.isin(model.geom_bodyid, list(gripper_bodies))
        self.carried_in_hand = np.eye(4)
        if carried is not None:
            self._pose(data.qpos[self.qpos_index], carry=False)
            hand = _site_pose(self.data, self.hand_site)
            self.carried_in_hand = np.linalg.inv(hand) @ _body_pose(self.data, self.carried_body)

    def in_collision(self, q: np.ndarray) -> bool:
        """Whether the arm at `q` penetrates anything or itself (the planner's validity check, so
        the common case, no contact at all, returns before any contact is read)."""
        self._collide(q)
        return self.data.ncon > 0 and bool(np.any(self._counted()[2] < 0.0))

    def max_penetration(self, q: np.ndarray) -> float:
        """The deepest counted contact at `q` (m), 0 when the arm touches nothing."""
        self._collide(q)
        dist = self._counted()[2]
        return float(max(0.0, -dist.min())) if len(dist) else 0.0

    def contacts(self, q: np.ndarray) -> list[Contact]:
        """The counted contacts at `q`, deepest first, each as (arm geom, other geom, depth)."""
        self._collide(q)
        pairs = []
        for g1, g2, dist in zip(*self._counted()):
            arm, other = (g1, g2) if self._is_arm[g1] else (g2, g1)
            pairs.append(Contact(_geom_label(self.model, arm), _geom_label(self.model, other), float(-dist)))
        return sorted(pairs, key=lambda c: -c.depth)

    @functools.cached_property
    def lever_arms(self) -> np.ndarray:
        """(7,) upper bounds on how far any point of the arm's side moves per unit of each joint
        (m per m for the lift, m per rad for joints 1-6), whatever the configuration: the chain of
        distances from each geom's bounding sphere up through the joint anchors, which are fixed
        within each link, plus the travel of any slide joint (fingers) on the way. Computed once."""
        self._pose(self.source.qpos[self.qpos_index])
        arms = np.zeros(7)
        for k, joint in enumerate(self.joints):
            if self.model.jnt_type[joint] == mujoco.mjtJoint.mjJNT_SLIDE:
                arms[k] = 1.0
                continue
            for geom in self.arm_geoms:
                arms[k] = max(arms[k], self._reach_from(joint, geom))
        return arms

    def _reach_from(self, joint: int, geom: int) -> float:
        """How far a point of `geom` can be from the anchor of `joint` (0 when not below it)."""
        model, data = self.model, self.data
        body = int(self.model.geom_bodyid[geom])
        if body == self.carried_body:
            body = int(model.site_bodyid[self.hand_site])
        point, reach = data.geom_xpos[geom], float(model.geom_rbound[geom])
        while body != 0:
            for j in range(model.body_jntadr[body], model.body_jntadr[body] + model.body_jntnum[body]):
                reach += float(np.linalg.norm(data.xanchor[j] - point))
                point = data.xanchor[j]
                if j == joint:
                    return reach
                if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
                    reach += float(np.ptp(model.jnt_range[j]))
            body = int(model.body_parentid[body])
        return 0.0

    def _collide(self, q: np.ndarray) -> None:
        """Put the arm at `q` in the checker's data and find its contacts."""
        self._pose(q)
        mujoco.mj_collision(self.model, self.data)

    def _counted(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(geom1, geom2, dist) of the contacts found that count: every pair MuJoCo reports in the
        checker's copy holds an arm geom; the grip (carried object against the gripper or link 6) is dropped."""
        contacts = self.data.contact[: self.data.ncon]
        g1, g2, dist = contacts.geom1.copy(), contacts.geom2.copy(), contacts.dist.copy()
        if self.carried_body >= 0:
            carried1, carried2 = (
                self.model.geom_bodyid[g1] == self.carried_body,
                self.model.geom_bodyid[g2] == self.carried_body,
            )
            keep = ~((carried1 & self._is_gripper[g2]) | (carried2 & self._is_gripper[g1]))
            g1, g2, dist = g1[keep], g2[keep], dist[keep]
        return g1, g2, dist

    def _pose(self, q: np.ndarray, carry: bool = True) -> None:
        """Copy the world's state into the checker's data, put the arm at `q` and the carried
        object in the hand, and run the kinematics."""
        source, data = self.source, self.data
        data.qpos[:] = source.qpos
        if self.model.nmocap:
            data.mocap_pos[:], data.mocap_quat[:] = source.mocap_pos, source.mocap_quat
        data.qpos[self.qpos_index] = q
        mujoco.mj_kinematics(self.model, data)
        if carry and self.carried_body >= 0:
            pose = _site_pose(data, self.hand_site) @ self.carried_in_hand
            quat = np.zeros(4)
            mujoco.mju_mat2Quat(quat, pose[:3, :3].ravel())
            data.qpos[self.carried_qpos : self.carried_qpos + 7] = [*pose[:3, 3], *quat]
            mujoco.mj_kinematics(self.model, data)


def _subtree(model: mujoco.MjModel, root: int) -> set[int]:
    """`root` and every body below it (MuJoCo numbers a body after its parent)."""
    below = {root}
    for body in range(root + 1, model.nbody):
        if model.body_parentid[body] in below:
            below.add(body)
    return below


def _named_geoms(model: mujoco.MjModel, names: Iterable[str]) -> np.ndarray:
    """(ngeom,) bool: the geoms named in `names`, or belonging to a body named there."""
    chosen = np.zeros(model.ngeom, dtype=bool)
    for name in names:
        geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        if geom >= 0:
            chosen[geom] = True
        else:
            chosen |= model.geom_bodyid == _body_id(model, name)
    return chosen


def _body_id(model: mujoco.MjModel, name: str) -> int:
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    if body < 0:
        raise ValueError(f"no body named {name!r} in the model")
    return body


def _joint_at(model: mujoco.MjModel, address: int) -> int:
    joints = np.flatnonzero(model.jnt_qposadr == address)
    if len(joints) != 1 or int(model.jnt_type[joints[0]]) not in (
        mujoco.mjtJoint.mjJNT_SLIDE,
        mujoco.mjtJoint.mjJNT_HINGE,
    ):
        raise ValueError(f"qpos address {address} is not the address of one slide or hinge joint")
    return int(joints[0])


def _free_joint_qpos(model: mujoco.MjModel, body: int) -> int:
    joint = model.body_jntadr[body]
    if model.body_jntnum[body] != 1 or model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_FREE:
        raise ValueError(f"carried body {model.body(body).name!r} must have one free joint")
    return int(model.jnt_qposadr[joint])


def _body_pose(data: mujoco.MjData, body: int) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = data.xmat[body].reshape(3, 3), data.xpos[body]
    return pose


def _site_pose(data: mujoco.MjData, site: int) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = data.site_xmat[site].reshape(3, 3), data.site_xpos[site]
    return pose


def _geom_label(model: mujoco.MjModel, geom: int) -> str:
    """A geom's name, or its body's name and its index in the model when it has none."""
    name = model.geom(geom).name
    return name or f"{model.body(int(model.geom_bodyid[geom])).name}#{geom}"
