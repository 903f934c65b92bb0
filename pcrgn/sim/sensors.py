"""RGB-D frames from the head and hand cameras, rendered headless with MuJoCo.

Depth is z-depth in metres (float32, inf where nothing is seen within range); the pose is
camera-to-world in the OpenCV convention (x right, y down, z forward), as GraspNet and the
back-projection in `pcrgn.geometry.camera` use. Segmentation holds instance ids of the house's
instance table (int32, 0 = floor and robot), given only when the episode allows it.
"""

from __future__ import annotations

import mujoco
import numpy as np

from pcrgn.geometry.camera import Intrinsics, cv_pose_from_mujoco
from pcrgn.sim.render import OffscreenRenderer
from pcrgn.sim.robot import check_camera

MAX_DEPTH = 4.0
"""Depth beyond this (metres) reads as inf: the working range of Kinect-class RGB-D cameras,
so far objects are seen in colour but cannot be located from depth."""


class CameraRig:
    """Renders frames of a model's named cameras at fixed intrinsics, reusing GL contexts."""

    def __init__(self, model: mujoco.MjModel, intrinsics: dict[str, Intrinsics], geom_instance: np.ndarray):
        self._model = model
        self._intrinsics = intrinsics
        self._geom_instance = np.concatenate([geom_instance, [0]]).astype(np.int32)
        self._renderers: dict[tuple[int, int], OffscreenRenderer] = {}
        for camera, k in intrinsics.items():
            model.cam_fovy[model.camera(camera).id] = k.fovy_deg

    def intrinsics(self, camera: str) -> Intrinsics:
        check_camera(camera)
        return self._intrinsics[camera]

    def _renderer(self, k: Intrinsics) -> OffscreenRenderer:
        key = (k.width, k.height)
        if key not in self._renderers:
            self._renderers[key] = OffscreenRenderer(self._model, k.width, k.height)
        return self._renderers[key]

    def capture(
        self, data: mujoco.MjData, camera: str, segmentation: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
        """(rgb, depth, pose, segmentation or None) of `camera` in the current state."""
        k = self.intrinsics(camera)
        renderer = self._renderer(k)
        camera_id = self._model.camera(camera).id

        rgb, depth, geom = renderer.render(data, camera_id)
        depth[(depth <= 0) | (depth > MAX_DEPTH)] = np.inf
        instance = self._geom_instance[geom] if segmentation else None
        pose = cv_pose_from_mujoco(data.cam_xpos[camera_id], data.cam_xmat[camera_id].reshape(3, 3))
        return rgb, depth, pose, instance

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()
