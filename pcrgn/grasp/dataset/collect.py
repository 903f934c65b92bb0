"""`pcrgn grasp collect`: pieces of every target in the houses, with labels, in GraspNet's layout.

A piece is one approach to one object as PCRGN makes it (`capture.py`): an episode's start pose
the robot drives from, the pose it stops at (ARRIVAL_MARGIN or PHYSICAL_MARGIN inside the search
radius, as the agent under each rule set) and the views it takes there; the pieces of an object
take the most different stopping poses the house gives (`plan_approaches`). Its clouds get the object labels of the
instance's prototype by pose (`transfer.py`), and the object's grid gets the scene's collisions,
once per (house, object) since the house is static.

Scenes run in parallel on Ray (local by default, a cluster by address; one worker runs in this
process). A piece is finished when its piece.npz exists (written last, atomically) with this run's
header; a rerun redoes only the others. Missing or stale prototype labels are made on the way
(`labels.driver.labels_for`), so `pcrgn grasp labels` first is faster but not required.

`CollectConfig.robot` picks the robot the pieces are taken with (`WorldConfig.robot_kind`): with
"moma" the hand views are those MOMA's arm takes (`capture_piece` skips the refused ones) and a
piece's meta records ``"robot": "moma"``; a free-hand piece records nothing (pieces written before
the setting are the free hand's), so the free hand's pieces are what they were. A piece of another
robot is never resumed.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from pcrgn.geometry.pointcloud import voxel_downsample
from pcrgn.grasp.dataset import layout
from pcrgn.grasp.dataset.capture import Approach, capture_piece, plan_approaches
from pcrgn.grasp.dataset.transfer import LabelledModel, scene_collision, scene_model, transfer
from pcrgn.grasp.labels import cache
from pcrgn.grasp.labels.driver import PROTOTYPES_FILE, labels_for, object_model
from pcrgn.grasp.labels.grid import GraspGrid, LabelSettings
from pcrgn.grasp.labels.score import min_max
from pcrgn.grasp.labels.sharing import (
    PER_CATEGORY,
    Instance,
    assign,
    choose_prototypes,
    instances_of,
    load_prototypes,
    save_prototypes,
)
from pcrgn.parallel import job_progress, run_jobs
from pcrgn.sim.splits import split_seeds

PIECES_PER_OBJECT = 4
COLLECTION_ROBOT = "free-hand"
"""The robot of pieces that record none (`CollectConfig.robot`)."""
"""The train houses hold 52-93 instances per category, so 4 pieces each give >= 208 per category."""


@dataclass(frozen=True)
class CollectConfig:
    """What `collect` makes per scene."""

    pieces_per_object: int = PIECES_PER_OBJECT
    """Pieces (approaches, episode seeds 0..K-1) per target object."""
    categories: tuple[str, ...] | None = None
    """Only targets of these categories (None: all)."""
    objects_per_scene: int | None = None
    """At most this many targets per house, in house order (None: all)."""
    camera: tuple[int, int] = (640, 480)
    """Head and hand camera size (the agent's 640x480; the focal length scales with it)."""
    target_voxel: float = 0.002
    """Voxel (m) each view's target cloud is thinned to (with its normals)."""
    scene_voxel: float = 0.005
    """Voxel (m) the scene clouds are thinned to."""
    settings: LabelSettings = field(default_factory=LabelSettings)
    """The object labels' settings."""
    per_category: int = PER_CATEGORY
    """Prototypes per category, when DIR/grasp_label has no prototypes.json yet."""
    min_pieces_per_category: int | None = None
    """Visit a category's targets only in the first houses (in seed order) whose targets plan this
    many of its pieces; later houses skip it (None: every house, every category)."""
    robot: str = COLLECTION_ROBOT
    """The robot the pieces are taken with (`WorldConfig.robot_kind`: "free-hand" or "moma")."""

    def __post_init__(self) -> None:
        from pcrgn.sim.scene import ROBOT_KINDS

        if self.robot not in ROBOT_KINDS:
            raise ValueError(f"unknown robot {self.robot!r}; known: {', '.join(ROBOT_KINDS)}")
        if self.pieces_per_object < 1:
            raise ValueError(f"pieces_per_object must be at least 1, got {self.pieces_per_object}")
        if self.min_pieces_per_category is not None and self.min_pieces_per_category < 1:
            raise ValueError(f"min_pieces_per_category must be at least 1, got {self.min_pieces_per_category}")
        if self.objects_per_scene is not None and self.objects_per_scene < 1:
            raise ValueError(f"objects_per_scene must be at least 1, got {self.objects_per_scene}")
        if self.categories is not None:
            from pcrgn.sim.assets.objects import CATEGORIES

            unknown = sorted(set(self.categories) - set(CATEGORIES))
            if unknown:
                raise ValueError(f"unknown categories {unknown}; known: {', '.join(CATEGORIES)}")

    def header(self) -> dict:
        header = {
            "format": layout.FORMAT,
            "camera": list(self.camera),
            "target_voxel": self.target_voxel,
            "scene_voxel": self.scene_voxel,
        }
        if self.robot != COLLECTION_ROBOT:  # the free hand's pieces stay as they were
            header["robot"] = self.robot
        return header


def labels_dir(out: Path) -> Path:
    return Path(out) / "grasp_label"


def prototypes_for(out: Path, per_category: int = PER_CATEGORY) -> dict[str, list[Instance]]:
    """DIR/grasp_label/prototypes.json, made from the train houses when absent."""
    path = labels_dir(out) / PROTOTYPES_FILE
    if not path.exists():
        seeds = split_seeds("train")
        instances = instances_of(seeds)
        source = {"scene_seeds": seeds, "per_category": per_category, "instances": len(instances)}
        save_prototypes(path, choose_prototypes(instances, per_category), source)
    return load_prototypes(path)


# ----- one scene ----------------------------------------------------------------------------------
_WORLD: dict = {}
_MODELS: dict = {}


def _world(camera: tuple[int, int], robot: str = COLLECTION_ROBOT):
    from pcrgn.geometry.camera import Intrinsics
    from pcrgn.sim.world import World, WorldConfig

    key = (camera, robot)
    if key not in _WORLD:
        intrinsics = Intrinsics.default(*camera)
        _WORLD.clear()
        _WORLD[key] = World(WorldConfig(head_camera=intrinsics, hand_camera=intrinsics, robot_kind=robot))
    return _WORLD[key]


def _labelled(category: str, seed: int, out: Path, settings: LabelSettings) -> tuple[LabelledModel, str]:
    """The prototype's labels (made if missing or stale) with its model, cached in this worker."""
    model = object_model(category, seed, settings)
    key = cache.label_key(category, seed, model.points, model.normals, settings)["key"]
    if (category, seed, key) not in _MODELS:
        labels_for(category, seed, labels_dir(out), settings)
        labels = cache.load(cache.label_path(labels_dir(out), category, seed))
        _MODELS.clear() if len(_MODELS) > 8 else None
        _MODELS[(category, seed, key)] = LabelledModel(labels, model.points, GraspGrid(settings))
    return _MODELS[(category, seed, key)], key


def _thin(points: np.ndarray, voxel: float) -> np.ndarray:
    return voxel_downsample(points, voxel).astype(np.float32) if len(points) else np.zeros((0, 3), np.float32)


def _per_point(values: np.ndarray, index: np.ndarray) -> np.ndarray:
    out = np.full(len(index), np.nan, dtype=np.float32)
    out[index >= 0] = values[index[index >= 0]]
    return out


def collect_scene(seed: int, out: Path, config: CollectConfig) -> dict:
    """Every piece of house `seed` not yet finished in `out`; a summary."""
    out = Path(out)
    start = time.perf_counter()
    world = _world(tuple(config.camera), config.robot)
    world.reset(seed, 0, allow_segmentation=True)
    house = world.house
    prototypes = load_prototypes(labels_dir(out) / PROTOTYPES_FILE)
    targets = [i for i, o in enumerate(house.objects) if config.categories is None or o.category in config.categories]
    targets = targets[: config.objects_per_scene] if config.objects_per_scene else targets
    written, skipped, unreachable, repeated = [], 0, 0, 0
    for index in targets:
        placed = house.objects[index]
        instance = Instance(placed.category, int(placed.seed), tuple(world.scene.object_models[index].extents))
        assignment = assign(instance, prototypes)
        model, key = _labelled(placed.category, assignment.prototype, out, config.settings)
        header = {**config.header(), "label_key": key}
        metas = (_finished_meta(out, seed, index, k, header) for k in range(config.pieces_per_object))
        finished = {k: meta for k, meta in enumerate(metas) if meta is not None}
        todo = [k for k in range(config.pieces_per_object) if k not in finished]
        if not todo:
            skipped += config.pieces_per_object
            continue
        position, rotation = world.scene.object_pose(index)
        collision = _collision(out, seed, index, model, assignment, rotation, position, key, world)
        q_scene = min_max((model.labels.score * ~collision).reshape(len(collision), -1).mean(axis=1))
        g_scene = model.labels.graspness(config.settings.fc_threshold, collision)
        g_object = model.labels.graspness(config.settings.fc_threshold)
        plan = plan_approaches(world, index, config.pieces_per_object)
        for k in todo:
            if k < len(plan) and any(same_approach(plan[k], meta) for meta in finished.values()):
                repeated += 1
                continue
            capture = capture_piece(world, index, plan[k]) if k < len(plan) else None
            if capture is None or len(capture.target) == 0:
                unreachable += 1
                continue
            views = []
            for f in np.unique(capture.target_frame):
                sel = capture.target_frame == f
                p, n = voxel_downsample(capture.target[sel], config.target_voxel, capture.normals[sel])
                views.append((p, n, np.full(len(p), f, dtype=np.int8)))
            points, normals, frame = (np.concatenate(v) for v in zip(*views))
            moved = transfer(points, rotation, position, assignment, model)
            head_points = _thin(capture.head_target, config.target_voxel)
            head = transfer(head_points, rotation, position, assignment, model)
            pose = np.eye(4)
            pose[:3, :3], pose[:3, 3] = rotation, position
            arrays = {
                "points": points.astype(np.float32),
                "normals": normals.astype(np.float32),
                "point_frame": frame,
                "label_index": moved.index,
                "surface_distance": moved.surface_distance.astype(np.float32),
                "quality_graspness": _per_point(model.labels.quality_graspness, moved.index),
                "graspness": _per_point(g_object, moved.index),
                "quality_graspness_scene": _per_point(q_scene, moved.index),
                "graspness_scene": _per_point(g_scene, moved.index),
                "scene_points": _thin(capture.scene, config.scene_voxel),
                "head_points": head_points,
                "head_label_index": head.index,
                "head_quality_graspness": _per_point(model.labels.quality_graspness, head.index),
                "head_graspness_scene": _per_point(g_scene, head.index),
                "head_scene_points": _thin(capture.head_scene, config.scene_voxel),
                "object_pose": pose,
                "scale": np.asarray(assignment.scale),
                "camera_poses": np.array([f.pose for f in capture.frames]),
                "intrinsics": np.array([f.intrinsics.matrix() for f in capture.frames]),
                "label_quality_graspness_scene": q_scene.astype(np.float32),
                "label_graspness_scene": g_scene.astype(np.float32),
            }
            meta = {
                **header,
                "scene_seed": seed,
                "object_index": index,
                "piece": k,
                "episode_seed": plan[k].episode_seed,
                "hand_turn_offset": plan[k].turn_offset,
                "category": placed.category,
                "seed": int(placed.seed),
                "prototype": assignment.prototype,
                "exact_labels": assignment.exact,
                "label_file": str(cache.label_path(Path("grasp_label"), placed.category, assignment.prototype)),
                "collision_file": str(layout.collision_path(Path("."), seed, index)),
                "cameras": [f.camera for f in capture.frames],
                "base": list(capture.base),
                "margin": capture.margin,
                "labelled_fraction": float(np.mean(moved.index >= 0)),
            }
            directory = layout.piece_dir(out, seed, index, k)
            layout.write_frames(directory, capture.frames, house.instances)
            layout.save_piece(directory, arrays, meta)
            written.append(placed.category)
    return {
        "scene_seed": seed,
        "pieces": len(written),
        "categories": written,
        "skipped": skipped,
        "unreachable": unreachable,
        "repeated": repeated,
        "seconds": time.perf_counter() - start,
    }


def same_approach(approach: Approach, meta: dict) -> bool:
    """Whether a finished piece (its `meta`) was taken from `approach`'s stopping pose (within 1 cm
    and 0.01 rad) with the same hand-view turn: the same views. A plan for more pieces per object
    can put an earlier plan's pose at another index (`plan_approaches` picks from more starts)."""
    x, y, yaw = meta["base"]
    turn = np.angle(np.exp(1j * (approach.pose[2] - yaw)))
    return (
        np.hypot(approach.pose[0] - x, approach.pose[1] - y) < 0.01
        and abs(turn) < 0.01
        and abs(approach.turn_offset - meta["hand_turn_offset"]) < 1e-9
    )


def _finished_meta(out: Path, seed: int, index: int, piece: int, header: dict) -> dict | None:
    """The piece's meta when it is finished with this header, None when it is not finished;
    ValueError when it exists with another header."""
    meta = layout.piece_meta(layout.piece_dir(out, seed, index, piece))
    if meta is None:
        return None
    meta = {"robot": COLLECTION_ROBOT, **meta}  # a piece that records no robot is the free hand's
    header = {**header, "robot": header.get("robot", COLLECTION_ROBOT)}
    found = {k: meta.get(k) for k in header}
    if found != header:
        raise ValueError(
            f"{layout.piece_dir(out, seed, index, piece)} was made with {found}, not {header}: "
            "use another --out, or delete it (labels or settings changed)"
        )
    return meta


def _collision(out, seed, index, model, assignment, rotation, position, key, world) -> np.ndarray:
    """The object's scene collision labels, from their file when made for these labels."""
    path = layout.collision_path(out, seed, index)
    if path.exists():
        bits, meta = layout.load_collision(path)
        if meta.get("label_key") == key and bits.shape == model.labels.score.shape:
            return bits
    collision = scene_collision(model, assignment, rotation, position, scene_model(world, index))
    layout.save_collision(
        path, collision, {"label_key": key, "prototype": assignment.prototype, "scale": list(assignment.scale)}
    )
    return collision


# ----- many scenes --------------------------------------------------------------------------------
def quota_plan(seeds: list[int], config: CollectConfig) -> dict[int, tuple[str, ...]]:
    """Per house, the categories whose targets it collects under `min_pieces_per_category`.

    Walking the houses in the given order, a category stays in while the pieces planned for it so
    far (its targets in earlier houses times `pieces_per_object`) are fewer than the quota, so each
    category visits just the houses it needs. Planned, not finished: an unreachable approach
    (about 5% of them) is not replaced, so ask a little over the count wanted.
    """
    from pcrgn.sim.assets.objects import CATEGORIES
    from pcrgn.sim.house import house

    quota = config.min_pieces_per_category
    wanted = config.categories or CATEGORIES
    planned = dict.fromkeys(wanted, 0)
    plan = {}
    for seed in seeds:
        open_now = tuple(c for c in wanted if quota is None or planned[c] < quota)
        found = [o.category for o in house(int(seed)).objects if o.category in open_now]
        for category in found[: config.objects_per_scene] if config.objects_per_scene else found:
            planned[category] += config.pieces_per_object
        plan[seed] = open_now
    return plan


def dataset_stats(out: Path, sample: int = 20) -> dict:
    """Pieces per category over every finished piece, and the load time of a sample of them."""
    pieces = layout.list_pieces(out)
    per_category: dict[str, int] = {}
    labelled = []
    for directory in pieces:
        meta = layout.piece_meta(directory)
        per_category[meta["category"]] = per_category.get(meta["category"], 0) + 1
        labelled.append(meta["labelled_fraction"])
    times = []
    for directory in pieces[:: max(1, len(pieces) // sample)][:sample]:
        t = time.perf_counter()
        layout.load_piece(directory)
        times.append(time.perf_counter() - t)
    return {
        "pieces": len(pieces),
        "pieces_per_category": dict(sorted(per_category.items())),
        "min_pieces_per_category": min(per_category.values()) if per_category else 0,
        "mean_labelled_fraction": float(np.mean(labelled)) if labelled else 0.0,
        "load_seconds": {"median": float(np.median(times)), "max": float(np.max(times))} if times else None,
    }


def collect(
    seeds: list[int],
    out: Path,
    config: CollectConfig | None = None,
    workers: int = 1,
    address: str | None = None,
    on_scene: Callable[[dict], None] | None = None,
) -> dict:
    """Collect the pieces of `seeds` not yet finished in `out`; write and return the stats."""
    config = config or CollectConfig()
    out = Path(out)
    seeds = list(dict.fromkeys(int(s) for s in seeds))
    start = time.perf_counter()
    prototypes_for(out, config.per_category)
    if config.min_pieces_per_category is not None:
        plan = quota_plan(seeds, config)
        seeds = [seed for seed in seeds if plan[seed]]
        jobs = [(seed, out.resolve(), replace(config, categories=plan[seed])) for seed in seeds]
    else:
        jobs = [(seed, out.resolve(), config) for seed in seeds]
    stream = run_jobs(collect_scene, jobs, workers, address)
    summaries = []
    with job_progress(
        "grasp collect",
        "{task.fields[pieces]} pieces, {task.fields[skipped]} done before, {task.fields[missed]} unreachable, "
        "{task.fields[repeated]} repeating a finished piece's views",
    ) as progress:
        bar = progress.add_task("scenes", total=len(seeds), pieces=0, skipped=0, missed=0, repeated=0)
        for summary in stream:
            summaries.append(summary)
            if on_scene:
                on_scene(summary)
            progress.update(
                bar,
                advance=1,
                pieces=sum(s["pieces"] for s in summaries),
                skipped=sum(s["skipped"] for s in summaries),
                missed=sum(s["unreachable"] for s in summaries),
                repeated=sum(s["repeated"] for s in summaries),
            )
    stats = {
        **dataset_stats(out),
        "run": {
            "seeds": seeds,
            "config": {**asdict(config), "settings": config.settings.to_json()},
            "scenes": summaries,
            "seconds": time.perf_counter() - start,
            "workers": workers,
        },
    }
    (out / "stats.json").write_text(json.dumps(stats, indent=2, default=str))
    return stats
