"""`GraspSet`: named, read-only views over GraspNet-1Billion's (N, 17) grasp array.

A row is `[score, width, height, depth, R (9, row major), t (3), object_id]`; R's first column
is the approach direction, its second the closing direction, its third the height axis; `t`
is the grasp point and `depth` how far past it along the approach the fingertips reach.
"""

from __future__ import annotations

import numpy as np

from pcrgn.geometry.transforms import is_rotation

GRASP_ROW = 17
DEFAULT_HEIGHT = 0.02


class GraspSet:
    """An immutable set of 6-DoF parallel-jaw grasps."""

    def __init__(self, array: np.ndarray):
        array = np.array(array, dtype=np.float64).reshape(-1, GRASP_ROW) if np.size(array) else np.zeros((0, GRASP_ROW))
        if not np.all(np.isfinite(array)):
            raise ValueError("grasp array has non-finite entries")
        self._array = array
        self._array.setflags(write=False)

    @classmethod
    def from_poses(
        cls,
        rotations: np.ndarray,
        translations: np.ndarray,
        widths: np.ndarray | float,
        depths: np.ndarray | float,
        scores: np.ndarray | float = 0.0,
        heights: np.ndarray | float = DEFAULT_HEIGHT,
        object_ids: np.ndarray | float = -1,
    ) -> GraspSet:
        """Assemble grasps from their parts; scalars broadcast over all grasps."""
        rotations = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
        n = len(rotations)
        array = np.zeros((n, GRASP_ROW))
        array[:, 0] = scores
        array[:, 1] = widths
        array[:, 2] = heights
        array[:, 3] = depths
        array[:, 4:13] = rotations.reshape(n, 9)
        array[:, 13:16] = np.asarray(translations, dtype=float).reshape(n, 3)
        array[:, 16] = object_ids
        return cls(array)

    @property
    def array(self) -> np.ndarray:
        return self._array

    def __len__(self) -> int:
        return len(self._array)

    def __getitem__(self, index) -> GraspSet:
        return GraspSet(self._array[np.atleast_1d(np.arange(len(self))[index])])

    @property
    def scores(self) -> np.ndarray:
        return self._array[:, 0]

    @property
    def widths(self) -> np.ndarray:
        return self._array[:, 1]

    @property
    def heights(self) -> np.ndarray:
        return self._array[:, 2]

    @property
    def depths(self) -> np.ndarray:
        return self._array[:, 3]

    @property
    def rotations(self) -> np.ndarray:
        return self._array[:, 4:13].reshape(-1, 3, 3)

    @property
    def translations(self) -> np.ndarray:
        return self._array[:, 13:16]

    @property
    def object_ids(self) -> np.ndarray:
        return self._array[:, 16]

    def transformed(self, pose: np.ndarray) -> GraspSet:
        """The same grasps expressed in another frame: `pose` maps this frame to that one."""
        array = self._array.copy()
        array[:, 4:13] = (pose[:3, :3] @ self.rotations).reshape(-1, 9)
        array[:, 13:16] = self.translations @ pose[:3, :3].T + pose[:3, 3]
        return GraspSet(array)

    def hand_poses(self) -> np.ndarray:
        """(N, 4, 4) gripper poses: rotation R, origin at the fingertips (t + depth * approach)."""
        poses = np.tile(np.eye(4), (len(self), 1, 1))
        poses[:, :3, :3] = self.rotations
        poses[:, :3, 3] = self.translations + self.depths[:, None] * self.rotations[:, :, 0]
        return poses

    def validate(self, max_width: float) -> None:
        """Raise ValueError unless every grasp has a proper rotation and plausible dimensions."""
        for i in range(len(self)):
            if not is_rotation(self.rotations[i], atol=1e-4):
                raise ValueError(f"grasp {i}: R is not a rotation matrix")
        if np.any(self.widths <= 0) or np.any(self.widths > max_width + 1e-9):
            raise ValueError(f"grasp widths must be in (0, {max_width}] m, got {self.widths.tolist()}")
        if np.any(self.heights <= 0):
            raise ValueError("grasp heights must be positive")
        if np.any(self.depths < 0) or np.any(self.depths > 0.1):
            raise ValueError(f"grasp depths must be in [0, 0.1] m, got {self.depths.tolist()}")
