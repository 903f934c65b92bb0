"""Headless offscreen rendering of one camera: RGB, metric depth and geom ids in two passes.

MuJoCo's `Renderer` draws the scene once per output (RGB, depth, segmentation). Here the
segmentation pass (flat id colours, so no lighting work) also yields the depth buffer, and a
second pass yields the shaded RGB: two draws for a full frame instead of three.
"""

from __future__ import annotations

import mujoco
import numpy as np
from mujoco import gl_context


class OffscreenRenderer:
    """Renders a model's fixed cameras at one resolution into numpy arrays."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int, max_geoms: int = 10_000):
        self._model = model
        self._width, self._height = width, height
        self._gl = gl_context.GLContext(width, height)
        self._gl.make_current()
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        # Reversed Z (far = 0) keeps depth precise far from the camera; _metric_depth undoes it.
        self._context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._scene = mujoco.MjvScene(model, maxgeom=max_geoms)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._viewport = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)
        self._ids = np.empty((height, width, 3), dtype=np.uint8)
        self._depth = np.empty((height, width), dtype=np.float32)

    def _update_scene(self, data: mujoco.MjData, camera: mujoco.MjvCamera) -> None:
        """Make this context current and fill the scene from `data` as seen by `camera`."""
        self._gl.make_current()
        mujoco.mjv_updateScene(self._model, data, self._option, None, camera, mujoco.mjtCatBit.mjCAT_ALL, self._scene)
        flags = self._scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = False

    def render(self, data: mujoco.MjData, camera_id: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rgb uint8 HxWx3, depth float32 HxW metres, geom id int32 HxW with -1 = nothing)."""
        self._camera.fixedcamid = camera_id
        self._update_scene(data, self._camera)
        flags = self._scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
        flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
        mujoco.mjr_render(self._viewport, self._scene, self._context)
        mujoco.mjr_readPixels(self._ids, self._depth, self._viewport, self._context)
        flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = False
        flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = False
        mujoco.mjr_render(self._viewport, self._scene, self._context)
        mujoco.mjr_readPixels(self._rgb, None, self._viewport, self._context)

        rgb = np.flipud(self._rgb).copy()
        depth = self._metric_depth(np.flipud(self._depth))
        return rgb, depth, self._geom_ids(np.flipud(self._ids))

    def render_view(
        self, data: mujoco.MjData, lookat: np.ndarray, distance: float, azimuth: float, elevation: float
    ) -> np.ndarray:
        """RGB (uint8 HxWx3) from a free third-person camera looking at `lookat` from `distance` (m),
        `azimuth` and `elevation` (degrees, MuJoCo's convention): pictures of the robot itself."""
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.lookat[:] = lookat
        camera.distance, camera.azimuth, camera.elevation = distance, azimuth, elevation
        self._update_scene(data, camera)
        mujoco.mjr_render(self._viewport, self._scene, self._context)
        mujoco.mjr_readPixels(self._rgb, None, self._viewport, self._context)
        return np.flipud(self._rgb).copy()

    def _metric_depth(self, buffer: np.ndarray) -> np.ndarray:
        """Undo the (reversed-Z) perspective projection: buffer values to metres along the axis."""
        extent = self._model.stat.extent
        near = np.float32(self._model.vis.map.znear * extent)
        far = np.float32(self._model.vis.map.zfar * extent)
        c = -(far + near) / (far - near)
        d = -(np.float32(2) * far * near) / (far - near)
        c, d = np.float32(-0.5) * c - np.float32(0.5), np.float32(-0.5) * d
        return (d / (buffer.astype(np.float64) + c)).astype(np.float32)

    def _geom_ids(self, colours: np.ndarray) -> np.ndarray:
        """Decode the id colours of the segmentation pass into geom ids (-1 where none)."""
        segid = (
            colours[..., 0].astype(np.int32)
            | (colours[..., 1].astype(np.int32) << 8)
            | (colours[..., 2].astype(np.int32) << 16)
        )
        lookup = np.full(self._scene.ngeom + 1, -1, dtype=np.int32)
        for geom in self._scene.geoms[: self._scene.ngeom]:
            if geom.segid >= 0 and geom.objtype == mujoco.mjtObj.mjOBJ_GEOM:
                lookup[geom.segid + 1] = geom.objid
        return lookup[np.clip(segid, 0, self._scene.ngeom)]

    def close(self) -> None:
        """Free the GL objects in this renderer's own context, then make current again whichever
        context was: MuJoCo frees a context's buffers in the current GL context, so a renderer
        dropped while another one's context is current would delete that one's buffers and
        corrupt its frames."""
        if self._gl is not None:
            with self._gl.as_current():
                self._context.free()
            self._gl.free()
            self._gl = None

    def __del__(self) -> None:
        self.close()  # a world dropped without `close` must not corrupt the other worlds' frames
