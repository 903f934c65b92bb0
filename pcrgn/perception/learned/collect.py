"""`pcrgn seg collect`: the segmenter's data set, rendered in the simulator as the robot sees it.

For each scene seed the views of `views.plan_views` are rendered at the agent's 640x480 with
ground-truth segmentation, reduced by the collection scale (`NETWORK_SCALE`, 320x240, unless
told otherwise; `image.downsample_rgb` / `downsample_labels`) to what the network sees, and
written as COCO: ``DIR/images/*.png`` and
``DIR/annotations.json`` (RLE masks, the shared category table). Train scenes (seeds 0-63) are
rendered with randomised lights and colours by default (`pcrgn.sim.appearance`, the named
randomisation `CollectConfig.appearance`); other seeds as the benchmark renders them.

`CollectConfig.robot` picks the robot the views are taken with (`WorldConfig.robot_kind`): with
"moma" the arm is in the scene (in the head camera, at the hand camera's edges; ground truth labels
it 0, as the floor) and only the hand views the arm takes are kept: a view whose motion the arm
refuses (`ReachError`) is left out, its index listed in the shard's ``refused_views``. A moma shard
records ``"robot": "moma"``; a free-hand shard records nothing (shards written before the setting
are the free hand's), so the free hand's output is what it was.

Scenes run in parallel on Ray (local by default, a cluster by address; one worker runs in this
process). Each finished scene writes ``DIR/shards/<seed>.json`` atomically after its images, so a
rerun skips it; ``annotations.json`` and ``stats.json`` are merged from every shard in DIR.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from pcrgn.parallel import job_progress, run_jobs
from pcrgn.perception.learned import coco
from pcrgn.perception.learned.categories import NETWORK_SCALE, min_area
from pcrgn.perception.learned.image import downsample_labels, downsample_rgb
from pcrgn.perception.learned.views import SceneLayout, ViewSpec, plan_view, plan_views
from pcrgn.sim.splits import SPLITS

FORMAT = 1
"""Shard format version; a shard of another version or settings is not silently reused."""
TRAIN_VIEWS = 96
"""Views per train scene: 64 scenes give 6,144 images, >= 400 per object category."""
EVAL_VIEWS = 50
"""Views per scene of any other seed (val, test)."""
_APPEARANCE_TAG = 0xC010
COLLECTION_ROBOT = "free-hand"
"""The robot of shards that record none (`CollectConfig.robot`)."""


class SegView(NamedTuple):
    """One collected frame at network resolution."""

    image: np.ndarray
    """(240, 320, 3) uint8 RGB (480x640 at scale 1)."""
    annotations: list[dict]
    """COCO annotations (RLE masks, `image_id` = entry["id"])."""
    entry: dict
    """The COCO `images` entry: id, file_name, size, scene_seed, view, camera, randomized, pose."""
    labels: np.ndarray
    """(240, 320) int32 simulator instance ids (0 = background), as the image."""


@dataclass(frozen=True)
class CollectConfig:
    """What `collect` renders per scene."""

    views: int | None = None
    """Views per scene; None: `TRAIN_VIEWS` for train seeds, `EVAL_VIEWS` for the others."""
    randomize: bool | None = None
    """Appearance randomisation; None: on for train seeds only."""
    scale: int = NETWORK_SCALE
    """Downsampling of the 640x480 frames (`categories.SCALES`)."""
    appearance: str = "wide"
    """Which randomisation of `pcrgn.sim.appearance.APPEARANCES` the randomised scenes get."""
    robot: str = COLLECTION_ROBOT
    """The robot the views are taken with (`WorldConfig.robot_kind`: "free-hand" or "moma")."""

    def __post_init__(self) -> None:
        from pcrgn.sim.appearance import APPEARANCES
        from pcrgn.sim.scene import ROBOT_KINDS

        min_area(self.scale)  # checks the scale
        if self.robot not in ROBOT_KINDS:
            raise ValueError(f"unknown robot {self.robot!r}; known: {', '.join(ROBOT_KINDS)}")
        if self.appearance not in APPEARANCES:
            raise ValueError(f"unknown appearance {self.appearance!r}; known: {', '.join(APPEARANCES)}")
        if self.views is not None and not 1 <= self.views < coco.MAX_VIEWS:
            raise ValueError(f"views per scene must be in [1, {coco.MAX_VIEWS}), got {self.views}")

    def views_for(self, seed: int) -> int:
        if self.views is not None:
            return self.views
        return TRAIN_VIEWS if seed in SPLITS["train"] else EVAL_VIEWS

    def randomize_for(self, seed: int) -> bool:
        return seed in SPLITS["train"] if self.randomize is None else bool(self.randomize)

    def appearance_for(self, seed: int) -> str | None:
        """The randomisation's name for scene `seed`, None when it renders as the benchmark does."""
        return self.appearance if self.randomize_for(seed) else None


# ----- rendering --------------------------------------------------------------------------------
def scene_layout(world) -> SceneLayout:
    """The view sampler's picture of the world's current house."""
    scene = world.scene
    centres = np.array([world.object_position(i) for i in range(len(scene.house.objects))])
    return SceneLayout(scene.house, world.cost_map(), centres, world.config.robot)


def iter_scene_views(
    seed: int,
    views: int,
    randomize: bool,
    world=None,
    indices: Iterable[int] | None = None,
    scale: int = NETWORK_SCALE,
    appearance: str = "wide",
) -> Iterator[SegView]:
    """Render the views of scene `seed` (view indices 0..views-1, or `indices`), one at a time,
    downsampled by `scale`; randomised views with the named `appearance`. The world's robot takes
    them; a view it cannot take (`_capture` refused) is skipped, so fewer may come. Right after a
    view is yielded the world still stands as it was rendered."""
    from pcrgn.sim.appearance import APPEARANCES, randomized
    from pcrgn.sim.world import World

    world = world or World()
    world.reset(seed, 0, allow_segmentation=True)
    layout = scene_layout(world)
    specs = plan_views(layout, views) if indices is None else [plan_view(layout, i) for i in indices]
    for spec in specs:
        if randomize:
            rng = np.random.default_rng([seed, spec.index, _APPEARANCE_TAG])
            with randomized(world.scene, rng, APPEARANCES[appearance]):
                frame = _capture(world, spec)
        else:
            frame = _capture(world, spec)
        if frame is not None:
            yield _seg_view(world, seed, spec, frame, randomize, scale)


def scene_views(
    seed: int, randomize: bool = False, views: int | None = None, world=None, scale: int = NETWORK_SCALE
) -> list[SegView]:
    """Every view of scene `seed` in memory (nothing written): by default the collector's view
    count for that seed, as the benchmark renders it (no randomisation). For evaluation."""
    count = CollectConfig(views, scale=scale).views_for(seed)
    return list(iter_scene_views(seed, count, randomize, world, scale=scale))


def _capture(world, spec: ViewSpec):
    """The view's frame, or None when the robot refuses a motion of it (MOMA's arm: a hand pose
    its IK or planner cannot take, or a stow before the drive; nothing moved). The free hand's
    views are planned within its reach (`views.check_reach`), so it takes them all."""
    from pcrgn.sim.robot import ReachError

    try:
        world.move_to(*spec.base)
        world.look(*spec.head)
        if spec.hand is not None:
            world.move_hand(spec.hand)
    except ReachError:
        return None
    return world.sensors(spec.camera, segmentation=True)


def _seg_view(world, seed: int, spec: ViewSpec, frame, randomize: bool, scale: int) -> SegView:
    image = downsample_rgb(frame.rgb, scale)
    labels = downsample_labels(frame.segmentation, scale).astype(np.int32)
    height, width = labels.shape
    entry = coco.image_entry(seed, spec.index, width, height, spec.camera, randomize, pose=spec.to_json())
    annotations = coco.annotate(labels, world.house.instances, entry["id"], min_area(scale))
    return SegView(image, annotations, entry, labels)


# ----- collection -------------------------------------------------------------------------------
def shard_path(out: Path, seed: int) -> Path:
    return Path(out) / "shards" / f"{seed}.json"


def _shard_header(seed: int, config: CollectConfig) -> dict:
    header = {
        "format": FORMAT,
        "scene_seed": seed,
        "views": config.views_for(seed),
        "randomize": config.randomize_for(seed),
        "scale": config.scale,
        "appearance": config.appearance_for(seed),
    }
    if config.robot != COLLECTION_ROBOT:  # the free hand's shards stay as they were
        header["robot"] = config.robot
    return header


_WORLDS: dict = {}


def _world(robot: str):
    """This process's World of `robot`, built once."""
    from pcrgn.sim.world import World, WorldConfig

    if robot not in _WORLDS:
        _WORLDS[robot] = World(WorldConfig(robot_kind=robot))
    return _WORLDS[robot]


def collect_scene(seed: int, out: Path, config: CollectConfig) -> dict:
    """Render and write scene `seed`'s images, then its shard; a summary of the shard."""
    from PIL import Image

    world = _world(config.robot)
    out = Path(out)
    (out / "images").mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    header = _shard_header(seed, config)
    images, annotations = [], []
    views = iter_scene_views(
        seed, header["views"], header["randomize"], world, scale=config.scale, appearance=config.appearance
    )
    for view in views:
        Image.fromarray(view.image).save(out / view.entry["file_name"])
        images.append(view.entry)
        annotations.extend(view.annotations)
    seconds = time.perf_counter() - start
    shard = {**header, "seconds": seconds, "images": images, "annotations": annotations}
    if config.robot != COLLECTION_ROBOT:
        taken = {entry["view"] for entry in images}
        shard["refused_views"] = [i for i in range(header["views"]) if i not in taken]
    coco.write_json(shard_path(out, seed), shard)
    return {"scene_seed": seed, "images": len(images), "seconds": seconds}


def _finished(out: Path, seed: int, config: CollectConfig) -> bool:
    """Whether scene `seed` has a shard made with these settings; ValueError when it has one
    made with others (reusing it would mix two data sets)."""
    path = shard_path(out, seed)
    if not path.exists():
        return False
    shard = _with_legacy_appearance(json.loads(path.read_text()))
    header = {**_shard_header(seed, config), "robot": config.robot}
    found = {key: shard.get(key) for key in header}
    if found != header:
        raise ValueError(f"{path} was collected with {found}, not {header}: use another --out or delete the shard")
    return True


def _with_legacy_appearance(shard: dict) -> dict:
    """Shards written before `CollectConfig.appearance` existed were randomised the "wide" way;
    a shard that records no robot is the free hand's."""
    if "appearance" not in shard:
        shard = {**shard, "appearance": "wide" if shard.get("randomize") else None}
    if "robot" not in shard:
        shard = {**shard, "robot": COLLECTION_ROBOT}
    return shard


def merge(out: Path) -> dict:
    """Merge every shard in ``out/shards`` into ``out/annotations.json``; the dataset dict."""
    out = Path(out)
    images, annotations, info = [], [], {"scenes": []}
    scales, robots = set(), set()
    for path in sorted((out / "shards").glob("*.json"), key=lambda p: int(p.stem)):
        shard = _with_legacy_appearance(json.loads(path.read_text()))
        scales.add(shard["scale"])
        robots.add(shard["robot"])
        images.extend(shard["images"])
        annotations.extend(shard["annotations"])
        info["scenes"].append({k: shard[k] for k in ("scene_seed", "views", "randomize", "appearance", "seconds")})
    if len(scales) > 1:
        raise ValueError(f"{out}/shards mixes collection scales {sorted(scales)}: one data set has one scale")
    if len(robots) > 1:
        raise ValueError(f"{out}/shards mixes robots {sorted(robots)}: one data set is taken by one robot")
    scale = scales.pop() if scales else NETWORK_SCALE
    if robots and robots != {COLLECTION_ROBOT}:
        info["robot"] = robots.pop()
    dataset = coco.coco_dataset(images, annotations, {"format": FORMAT, "scale": scale, **info})
    coco.write_json(out / "annotations.json", dataset)
    return dataset


def collect(
    seeds: list[int],
    out: Path,
    config: CollectConfig | None = None,
    workers: int = 1,
    address: str | None = None,
    on_scene: Callable[[dict], None] | None = None,
) -> dict:
    """Collect the scenes not yet done in `out`, merge all shards, write and return the stats."""
    config = config or CollectConfig()
    out = Path(out)
    seeds = list(dict.fromkeys(int(s) for s in seeds))
    pending = [seed for seed in seeds if not _finished(out, seed, config)]
    start = time.perf_counter()
    stream = run_jobs(collect_scene, [(seed, out.resolve(), config) for seed in pending], workers, address)
    with job_progress("seg collect", "{task.fields[images]} images") as progress:
        bar = progress.add_task("scenes", total=len(pending), images=0)
        images = 0
        for summary in stream:
            images += summary["images"]
            if on_scene:
                on_scene(summary)
            progress.update(bar, advance=1, images=images)
    dataset = merge(out)
    stats = {
        **coco.dataset_stats(dataset),
        "run": {"seeds": seeds, "collected": pending, "seconds": time.perf_counter() - start, "workers": workers},
    }
    coco.write_json(out / "stats.json", stats, indent=2)
    return stats
