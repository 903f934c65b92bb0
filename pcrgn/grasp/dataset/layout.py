"""The grasp dataset on disk, in GraspNet-1Billion's layout and array conventions (docs/grasp_dataset.md).

```
DIR/grasp_label/<category>_<seed>.npz            object labels of the prototypes (labels/cache.py)
DIR/grasp_label/prototypes.json                  the prototypes every instance maps to
DIR/collision_label/scene_SSSS/object_OOO.npz    the scene's collisions of object OOO's grid
DIR/scenes/scene_SSSS/piece_OOO_K/               piece K of object OOO of house SSSS
    rgb/FFFF.png  depth/FFFF.png  label/FFFF.png  meta/FFFF.npz  camera_poses.npy  piece.npz
DIR/stats.json                                   pieces per category, the run's settings and timings
```
Frame 0000 is the head view, the next ones the hand views. Depth is uint16 millimetres (0: no
return), `factor_depth` 1000 as GraspNet; label holds the simulator's instance ids (objects
first from 1, then furniture, then walls; 0 background); meta holds the camera's intrinsic
matrix, its camera-to-world pose (OpenCV axes) and the instance table. `piece.npz` holds what
training reads (clouds, transferred labels, poses); it is written last, so a piece directory
without it is unfinished and is redone.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

FORMAT = 1
FACTOR_DEPTH = 1000.0
CAMERAS = ("head", "hand")


def piece_dir(root: Path, scene_seed: int, object_index: int, piece: int) -> Path:
    return Path(root) / "scenes" / f"scene_{scene_seed:04d}" / f"piece_{object_index:03d}_{piece}"


def collision_path(root: Path, scene_seed: int, object_index: int) -> Path:
    return Path(root) / "collision_label" / f"scene_{scene_seed:04d}" / f"object_{object_index:03d}.npz"


def _atomic_savez(path: Path, compressed: bool = False, **arrays) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.npz")
    (np.savez_compressed if compressed else np.savez)(tmp, **arrays)
    os.replace(tmp, path)


def depth_to_png(depth: np.ndarray) -> np.ndarray:
    """uint16 millimetres, 0 where the depth is not finite or beyond the uint16 range."""
    mm = np.where(np.isfinite(depth), np.round(depth * FACTOR_DEPTH), 0.0)
    return np.where((mm > 0) & (mm < 65535), mm, 0).astype(np.uint16)


def write_frames(directory: Path, frames, instances) -> None:
    """rgb/, depth/, label/ and meta/ of each frame, and camera_poses.npy."""
    directory = Path(directory)
    for sub in ("rgb", "depth", "label", "meta"):
        (directory / sub).mkdir(parents=True, exist_ok=True)
    table = json.dumps([[i + 1, e.category, e.name] for i, e in enumerate(instances)])
    for k, frame in enumerate(frames):
        name = f"{k:04d}"
        Image.fromarray(frame.rgb).save(directory / "rgb" / f"{name}.png")
        Image.fromarray(depth_to_png(frame.depth)).save(directory / "depth" / f"{name}.png")
        Image.fromarray(frame.segmentation.astype(np.uint16)).save(directory / "label" / f"{name}.png")
        np.savez(
            directory / "meta" / f"{name}.npz",
            camera=np.array(frame.camera),
            intrinsic_matrix=frame.intrinsics.matrix(),
            camera_pose=frame.pose,
            factor_depth=np.array(FACTOR_DEPTH),
            instances=np.array(table),
        )
    np.save(directory / "camera_poses.npy", np.array([f.pose for f in frames]))


def save_collision(path: Path, collision: np.ndarray, meta: dict) -> None:
    """A (P, V, A, D) bool collision label, bit-packed."""
    _atomic_savez(
        path,
        compressed=False,
        shape=np.array(collision.shape),
        bits=np.packbits(collision.ravel()),
        meta=np.array(json.dumps(meta, sort_keys=True)),
    )


def load_collision(path: Path) -> tuple[np.ndarray, dict]:
    with np.load(path, allow_pickle=False) as data:
        shape = tuple(int(s) for s in data["shape"])
        bits = np.unpackbits(data["bits"], count=int(np.prod(shape))).astype(bool).reshape(shape)
        return bits, json.loads(str(data["meta"]))


PIECE_ARRAYS = {
    "points": "(N, 3) float32 the fused target cloud (world), as the agent fuses it",
    "normals": "(N, 3) float32 its normals, oriented to the camera that saw each point",
    "point_frame": "(N,) int8 the frame each point comes from",
    "label_index": "(N,) int32 the prototype's label point each point took its label from (-1: none)",
    "surface_distance": "(N,) float32 distance to the (scaled) model surface (m)",
    "quality_graspness": "(N,) float32 eq. (3) of the label point (NaN: none)",
    "graspness": "(N,) float32 GSNet's graspness of the label point, object only (NaN: none)",
    "quality_graspness_scene": "(N,) float32 eq. (3) with the grasps colliding with the scene scored 0",
    "graspness_scene": "(N,) float32 GSNet's graspness with scene collisions (its definition)",
    "scene_points": "(M, 3) float32 the other points within 0.25 m of the target in the hand views",
    "head_points": "(H, 3) float32 the target's points in the head view",
    "head_label_index": "(H,) int32",
    "head_quality_graspness": "(H,) float32",
    "head_graspness_scene": "(H,) float32",
    "head_scene_points": "(G, 3) float32 the other points within 0.25 m of the target in the head view",
    "object_pose": "(4, 4) the instance's frame to the world (settled pose)",
    "scale": "(3,) instance frame -> prototype frame per-axis scale",
    "camera_poses": "(F, 4, 4) camera-to-world of each frame (OpenCV)",
    "intrinsics": "(F, 3, 3)",
    "label_quality_graspness_scene": "(P,) float32 per label point",
    "label_graspness_scene": "(P,) float32 per label point",
}


@dataclass(frozen=True)
class Piece:
    """A loaded piece: its arrays (see PIECE_ARRAYS) and its meta."""

    arrays: dict
    meta: dict

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]


def save_piece(directory: Path, arrays: dict, meta: dict) -> None:
    missing = set(PIECE_ARRAYS) - set(arrays)
    if missing:
        raise ValueError(f"piece arrays missing: {sorted(missing)}")
    _atomic_savez(Path(directory) / "piece.npz", meta=np.array(json.dumps(meta, sort_keys=True)), **arrays)


def load_piece(directory: Path) -> Piece:
    """The piece in `directory` (its piece.npz: uncompressed, a few ms to read)."""
    with np.load(Path(directory) / "piece.npz", allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files if name != "meta"}
        meta = json.loads(str(data["meta"]))
    return Piece(arrays, meta)


def piece_meta(directory: Path) -> dict | None:
    """A finished piece's meta, None when it is missing or unreadable."""
    try:
        with np.load(Path(directory) / "piece.npz", allow_pickle=False) as data:
            return json.loads(str(data["meta"]))
    except (OSError, ValueError, KeyError):
        return None


def list_pieces(root: Path) -> list[Path]:
    """Every finished piece directory under root, in order."""
    return sorted(p.parent for p in (Path(root) / "scenes").glob("scene_*/piece_*/piece.npz"))
