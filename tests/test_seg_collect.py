"""The segmenter's data collector: views, COCO output, randomisation, resume, CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image
from pycocotools.coco import COCO
from typer.testing import CliRunner

from pcrgn.cli import app
from pcrgn.perception.learned import views as views_module
from pcrgn.perception.learned.categories import MIN_AREA, NETWORK_SCALE, category_id, coco_categories, min_area
from pcrgn.perception.learned.coco import category_image_counts, decode_mask
from pcrgn.perception.learned.collect import (
    CollectConfig,
    collect,
    iter_scene_views,
    scene_layout,
    scene_views,
    shard_path,
)
from pcrgn.perception.learned.image import downsample_rgb
from pcrgn.perception.learned.views import KINDS, plan_views
from pcrgn.sim.robot import base_pose, check_reach
from pcrgn.sim.world import World

TRAIN_SEED, VAL_SEED, VIEWS = 0, 64, 5


@pytest.fixture(scope="module")
def world():
    return World()


@pytest.fixture(scope="module")
def collected(tmp_path_factory):
    out = tmp_path_factory.mktemp("seg")
    stats = collect([TRAIN_SEED], out, CollectConfig(views=VIEWS))
    return out, stats


def test_plan_covers_every_kind_within_reach_and_is_deterministic(world):
    world.reset(VAL_SEED, 0, allow_segmentation=True)
    layout = scene_layout(world)
    plan = plan_views(layout, 40)
    assert {v.kind for v in plan} == set(KINDS)
    assert [v.index for v in plan] == list(range(40))
    for view in plan:
        assert layout.reachable[layout.costmap.world_to_cell(view.base[:2])]
        if view.hand is not None:
            check_reach(base_pose(*view.base), view.hand, layout.robot)  # raises when out of reach
    again = plan_views(scene_layout(world), 12)
    assert [v.to_json() for v in again] == [v.to_json() for v in plan[:12]]
    assert views_module.plan_view(layout, 17).to_json() == plan[17].to_json()
    # Every object is the subject of some close view once there are enough views.
    subjects = {v.target for v in plan_views(layout, 120) if v.kind in ("approach", "hand")}
    assert {f"object_{i}" for i in range(len(layout.house.objects))} <= subjects


def test_coco_file_loads_and_matches_the_segmentation(collected, world):
    out, stats = collected
    data = COCO(str(out / "annotations.json"))
    assert data.dataset["categories"] == coco_categories()
    assert sorted(data.getImgIds()) == [TRAIN_SEED * 10_000 + v for v in range(VIEWS)]
    rendered = {v.entry["id"]: v for v in iter_scene_views(TRAIN_SEED, VIEWS, True, world)}
    instances = world.house.instances
    for image_id, view in rendered.items():
        entry = data.loadImgs(image_id)[0]
        assert entry["randomized"] and entry["scene_seed"] == TRAIN_SEED and entry["camera"] in ("head", "hand")
        png = np.asarray(Image.open(out / entry["file_name"]))
        assert png.shape == (240, 320, 3) and (entry["width"], entry["height"]) == (320, 240)
        assert np.array_equal(png, view.image)  # lossless and deterministic
        annotations = data.loadAnns(data.getAnnIds(imgIds=image_id, iscrowd=None))
        expected = {i for i in np.unique(view.labels) if i > 0 and instances[i - 1].kind != "wall"}
        assert {a["instance_id"] for a in annotations} == expected
        for a in annotations:
            mask = view.labels == a["instance_id"]
            assert np.array_equal(data.annToMask(a).astype(bool), mask)
            assert np.array_equal(decode_mask(a["segmentation"]), mask)
            assert a["area"] == mask.sum() and a["iscrowd"] == int(a["area"] < MIN_AREA)
            assert a["category_id"] == category_id(instances[a["instance_id"] - 1].category)
            x, y, w, h = a["bbox"]
            rows, cols = np.nonzero(mask)
            assert (x, y, x + w - 1, y + h - 1) == (cols.min(), rows.min(), cols.max(), rows.max())
    saved = json.loads((out / "stats.json").read_text())
    assert saved["images_per_category"] == category_image_counts(data.dataset["annotations"])
    assert saved["images"] == VIEWS and stats["images"] == VIEWS


def test_resume_skips_a_finished_scene_and_refuses_other_settings(collected):
    out, _ = collected
    before = shard_path(out, TRAIN_SEED).stat().st_mtime_ns
    seen = []
    stats = collect([TRAIN_SEED], out, CollectConfig(views=VIEWS), on_scene=seen.append)
    assert seen == [] and stats["run"]["collected"] == [] and stats["images"] == VIEWS
    assert shard_path(out, TRAIN_SEED).stat().st_mtime_ns == before
    with pytest.raises(ValueError, match="collected with"):
        collect([TRAIN_SEED], out, CollectConfig(views=VIEWS + 1))


def test_appearance_is_part_of_a_shards_settings(collected, tmp_path):
    """A set randomised one way refuses scenes of another; shards from before the setting
    existed count as "wide"; an unknown name is refused up front."""
    out, _ = collected
    with pytest.raises(ValueError, match="collected with"):
        collect([TRAIN_SEED], out, CollectConfig(views=VIEWS, appearance="mild"))
    shard = json.loads(shard_path(out, TRAIN_SEED).read_text())
    assert shard["appearance"] == "wide" and CollectConfig(appearance="mild").appearance_for(VAL_SEED) is None
    legacy = tmp_path
    (legacy / "shards").mkdir()
    del shard["appearance"]
    shard_path(legacy, TRAIN_SEED).write_text(json.dumps(shard))
    assert collect([TRAIN_SEED], legacy, CollectConfig(views=VIEWS))["run"]["collected"] == []
    with pytest.raises(ValueError, match="collected with"):
        collect([TRAIN_SEED], legacy, CollectConfig(views=VIEWS, appearance="mild"))
    with pytest.raises(ValueError, match="unknown appearance 'pale'"):
        CollectConfig(appearance="pale")


def test_randomisation_changes_train_images_only_in_colour(world):
    plain = next(iter_scene_views(TRAIN_SEED, 1, False, world, indices=[2]))
    varied = next(iter_scene_views(TRAIN_SEED, 1, True, world, indices=[2]))
    assert np.array_equal(plain.labels, varied.labels)
    assert np.abs(plain.image.astype(int) - varied.image.astype(int)).mean() > 3
    mild = next(iter_scene_views(TRAIN_SEED, 1, True, world, indices=[2], appearance="mild"))
    assert np.array_equal(mild.labels, plain.labels) and not np.array_equal(mild.image, varied.image)
    assert not plain.entry["randomized"] and varied.entry["randomized"]
    assert CollectConfig().randomize_for(TRAIN_SEED) and not CollectConfig().randomize_for(VAL_SEED)


def test_val_views_render_exactly_as_the_benchmark(world):
    collected = scene_views(VAL_SEED, views=3, world=world)
    assert len(scene_views(VAL_SEED, world=world)) == 50
    benchmark = World()
    benchmark.reset(VAL_SEED, 0, allow_segmentation=False)
    for view in collected:
        pose = view.entry["pose"]
        benchmark.move_to(*pose["base"])
        benchmark.look(*pose["head"])
        if pose["hand"] is not None:
            benchmark.move_hand(np.array(pose["hand"]))
        frame = benchmark.sensors(view.entry["camera"])
        assert np.array_equal(downsample_rgb(frame.rgb, NETWORK_SCALE), view.image)


def test_full_resolution_views_are_the_frames_the_smaller_ones_are_made_from(world, tmp_path):
    small = next(iter_scene_views(VAL_SEED, 1, False, world, indices=[7]))
    full = next(iter_scene_views(VAL_SEED, 1, False, world, indices=[7], scale=1))
    assert full.image.shape == (480, 640, 3) and full.entry["width"] == 640 and full.entry["height"] == 480
    assert np.array_equal(downsample_rgb(full.image, NETWORK_SCALE), small.image)
    assert np.array_equal(full.labels[1::2, 1::2], small.labels)
    assert min_area(1) == 4 * MIN_AREA and min_area(2) == MIN_AREA
    for a in full.annotations:
        assert a["iscrowd"] == int(a["area"] < 4 * MIN_AREA)
    with pytest.raises(ValueError, match="scale must be one of"):
        CollectConfig(scale=3)
    stats = collect([VAL_SEED], tmp_path, CollectConfig(views=1, scale=1))
    assert json.loads((tmp_path / "annotations.json").read_text())["info"]["scale"] == 1 and stats["images"] == 1
    with pytest.raises(ValueError, match="collected with"):  # a set has one scale
        collect([VAL_SEED], tmp_path, CollectConfig(views=1))


def test_cli_collect_and_its_errors(tmp_path):
    runner = CliRunner()
    result = runner.invoke(app, ["seg", "collect", "--seeds", "65", "--views", "2", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    data = json.loads((tmp_path / "annotations.json").read_text())
    assert len(data["images"]) == 2 and not data["images"][0]["randomized"]
    result = runner.invoke(app, ["seg", "collect", "--seeds", "-3", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "non-negative integer" in result.output
    result = runner.invoke(app, ["seg", "collect", "--split", "val", "--seeds", "1", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "exactly one of --split or --seeds" in result.output
    result = runner.invoke(app, ["seg", "collect", "--split", "nope", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "unknown split" in result.output
