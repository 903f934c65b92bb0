"""Pinhole camera model: intrinsics, depth back-projection and projection.

Conventions (chosen to match MuJoCo's renderer exactly):

* Camera frame is OpenCV's: x right, y down, z forward. Depth images hold z-depth in metres.
* A MuJoCo camera with vertical field of view ``fovy`` renders a pinhole with square pixels,
  ``fx = fy = height / (2 tan(fovy / 2))`` and principal point at the image centre
  ``(cx, cy) = (width / 2, height / 2)`` measured in *pixel-edge* coordinates (the image spans
  ``[0, width] x [0, height]``). Pixel index ``(u, v)`` therefore has its centre at
  ``(u + 0.5, v + 0.5)`` and back-projects to
  ``x = (u + 0.5 - cx) z / fx``, ``y = (v + 0.5 - cy) z / fy``.
* `project` returns coordinates in pixel-*index* units (the inverse of the above), so an integer
  result is a pixel centre and ``np.floor(uv + 0.5)`` is the pixel that contains the point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pcrgn.geometry.transforms import is_rotation, make_pose

MJ_TO_CV = np.diag([1.0, -1.0, -1.0])
MJ_TO_CV.flags.writeable = False
"""Right-multiply a MuJoCo camera rotation by this to get the OpenCV camera rotation."""


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of a ``width x height`` image (pixel-edge principal point, see module doc)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value <= 0:
                raise ValueError(f"Intrinsics.{name} must be a positive integer, got {value!r}")
        for name in ("fx", "fy"):
            value = getattr(self, name)
            if not _is_real(value) or not math.isfinite(value) or value <= 0:
                raise ValueError(f"Intrinsics.{name} must be a positive finite number, got {value!r}")
        for name in ("cx", "cy"):
            value = getattr(self, name)
            if not _is_real(value) or not math.isfinite(value):
                raise ValueError(f"Intrinsics.{name} must be a finite number, got {value!r}")

    @classmethod
    def default(cls, width: int = 640, height: int = 480, focal: float = 585.0) -> Intrinsics:
        """Square-pixel intrinsics with the principal point at the image centre ``(width/2, height/2)``.

        ``focal`` is the focal length in pixels *for a 640-pixel-wide image*; it is scaled by
        ``width / 640`` so that smaller renders (e.g. 320x240) keep the same field of view.
        """
        if not _is_real(focal) or not math.isfinite(focal) or focal <= 0:
            raise ValueError(f"focal must be a positive finite number, got {focal!r}")
        scale = width / 640.0 if _is_real(width) else 1.0  # a bad width is rejected by __post_init__
        f = float(focal) * scale
        return cls(width=width, height=height, fx=f, fy=f, cx=width / 2.0, cy=height / 2.0)

    @property
    def fovy_deg(self) -> float:
        """Vertical field of view in degrees, ``2 atan(height / (2 fy))`` (what MuJoCo cameras take)."""
        return math.degrees(2.0 * math.atan(self.height / (2.0 * self.fy)))

    def matrix(self) -> np.ndarray:
        """The 3x3 calibration matrix K (in pixel-edge coordinates)."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


def _is_real(value: object) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def _check_depth(depth: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
    depth = np.asarray(depth)
    if depth.shape != (intrinsics.height, intrinsics.width):
        raise ValueError(
            f"depth has shape {depth.shape}, expected (height, width) = "
            f"({intrinsics.height}, {intrinsics.width}) from the intrinsics"
        )
    if not np.issubdtype(depth.dtype, np.floating):
        raise ValueError(f"depth must be a float array of metres, got dtype {depth.dtype}")
    return depth


def pixel_grid_points(depth: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
    """(H, W, 3) organised point cloud in the camera frame; NaN where depth is not finite and > 0.

    Keeping the image layout lets pixel masks (segmentation) index the cloud directly.
    """
    depth = _check_depth(depth, intrinsics)
    z = depth.astype(np.float64)
    valid = np.isfinite(z) & (z > 0)
    z = np.where(valid, z, np.nan)
    u = np.arange(intrinsics.width, dtype=np.float64) + 0.5
    v = np.arange(intrinsics.height, dtype=np.float64) + 0.5
    x = ((u - intrinsics.cx) / intrinsics.fx)[None, :] * z
    y = ((v - intrinsics.cy) / intrinsics.fy)[:, None] * z
    return np.stack([x, y, z], axis=-1)


def backproject(depth: np.ndarray, intrinsics: Intrinsics, mask: np.ndarray | None = None) -> np.ndarray:
    """(N, 3) camera-frame points of the pixels with finite depth > 0 (and ``mask`` true), row-major order."""
    grid = pixel_grid_points(depth, intrinsics)
    valid = ~np.isnan(grid[..., 2])
    if mask is not None:
        mask = np.asarray(mask)
        if mask.shape != valid.shape:
            raise ValueError(f"mask has shape {mask.shape}, expected {valid.shape} (same as depth)")
        if mask.dtype != bool:
            raise ValueError(f"mask must be a boolean array, got dtype {mask.dtype}")
        valid &= mask
    return grid[valid]


def project(points_cam: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
    """(N, 2) pixel-index coordinates (u, v) of camera-frame points; NaN rows for points with z <= 0.

    The inverse of `backproject`: a point back-projected from pixel (u, v) projects to exactly (u, v).
    """
    points = np.asarray(points_cam, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"points_cam must have shape (N, 3), got {points.shape}")
    z = points[:, 2]
    in_front = z > 0
    safe_z = np.where(in_front, z, 1.0)
    u = intrinsics.fx * points[:, 0] / safe_z + intrinsics.cx - 0.5
    v = intrinsics.fy * points[:, 1] / safe_z + intrinsics.cy - 0.5
    uv = np.stack([u, v], axis=1)
    uv[~in_front] = np.nan
    return uv


def cv_pose_from_mujoco(cam_xpos: np.ndarray, cam_xmat: np.ndarray) -> np.ndarray:
    """4x4 camera-to-world pose in the OpenCV convention from MuJoCo's ``cam_xpos`` / ``cam_xmat``.

    MuJoCo cameras look along their -z with +y up; OpenCV cameras look along +z with +y down,
    so ``R_cv = R_mj @ diag(1, -1, -1)``. ``cam_xmat`` may be the flat (9,) row-major array MuJoCo stores.
    """
    position = np.asarray(cam_xpos, dtype=np.float64)
    if position.shape != (3,) or not np.all(np.isfinite(position)):
        raise ValueError(f"cam_xpos must be a finite 3-vector, got {cam_xpos!r}")
    rotation = np.asarray(cam_xmat, dtype=np.float64)
    if rotation.shape == (9,):
        rotation = rotation.reshape(3, 3)
    if not is_rotation(rotation, atol=1e-5):
        raise ValueError(f"cam_xmat must be a 3x3 (or flat 9) rotation matrix, got {cam_xmat!r}")
    return make_pose(rotation @ MJ_TO_CV, position)
