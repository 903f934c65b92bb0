"""Rendering against known geometry: a box at a known distance in front of a camera."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import pcrgn.sim  # noqa: F401  (sets MUJOCO_GL before MuJoCo renders)
from pcrgn.geometry.camera import Intrinsics, backproject, cv_pose_from_mujoco
from pcrgn.geometry.transforms import transform_points
from pcrgn.sim.render import OffscreenRenderer

BOX_CENTRE_X, BOX_HALF = 2.0, (0.1, 0.3, 0.2)


@pytest.fixture(scope="module")
def box_scene() -> tuple[mujoco.MjModel, mujoco.MjData, Intrinsics]:
    k = Intrinsics.default(320, 240)
    spec = mujoco.MjSpec()
    spec.visual.global_.offwidth, spec.visual.global_.offheight = 320, 240
    body = spec.worldbody.add_body(name="box", pos=[BOX_CENTRE_X, 0.0, 1.0])
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=list(BOX_HALF), rgba=[0.8, 0.2, 0.2, 1])
    spec.worldbody.add_camera(name="eye", pos=[0.0, 0.0, 1.0], xyaxes=[0, -1, 0, 0, 0, 1], fovy=k.fovy_deg)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data, k


def test_depth_of_a_box_face_at_a_known_distance(box_scene) -> None:
    model, data, k = box_scene
    renderer = OffscreenRenderer(model, k.width, k.height)
    rgb, depth, geom = renderer.render(data, model.camera("eye").id)
    renderer.close()
    box = geom == model.geom_bodyid.tolist().index(model.body("box").id)
    face = BOX_CENTRE_X - BOX_HALF[0]
    assert np.allclose(depth[box], face, atol=1e-3)
    # The face spans +-0.3 m sideways and +-0.2 m vertically at 1.9 m: count the pixels.
    expected_width = 2 * BOX_HALF[1] / face * k.fx
    expected_height = 2 * BOX_HALF[2] / face * k.fy
    assert box.any(axis=0).sum() == pytest.approx(expected_width, abs=2)
    assert box.any(axis=1).sum() == pytest.approx(expected_height, abs=2)
    # Back-projected into the world, the face points sit on the plane x = 1.9, inside it.
    camera = model.camera("eye").id
    pose = cv_pose_from_mujoco(data.cam_xpos[camera], data.cam_xmat[camera].reshape(3, 3))
    points = transform_points(pose, backproject(depth, k, box))
    assert np.allclose(points[:, 0], face, atol=1e-3)
    assert np.abs(points[:, 1]).max() <= BOX_HALF[1] + 0.01
    assert np.abs(points[:, 2] - 1.0).max() <= BOX_HALF[2] + 0.01
    assert rgb[box].mean(axis=0)[0] > rgb[box].mean(axis=0)[2]  # it is the red box
