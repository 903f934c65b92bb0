"""MOMA's arm in camera frames: ground truth labels it 0 (never an object or furniture), and the
segmenter collector takes only the hand views the arm takes, recording the robot in its shards."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from typer.testing import CliRunner

from pcrgn.cli import app
from pcrgn.perception.learned.collect import CollectConfig, collect, shard_path
from pcrgn.sim.render import OffscreenRenderer
from pcrgn.sim.world import World, WorldConfig

SEED = 64
"""A val house whose view 1 (a hand view) the arm refuses and view 0 (a head view) it takes."""
FREE_HAND_SHARD_KEYS = ["format", "scene_seed", "views", "randomize", "scale", "appearance", "seconds", "images"]


@pytest.fixture(scope="module")
def moma():
    world = World(WorldConfig(robot_kind="moma"))
    world.reset(SEED, 0, allow_segmentation=True)
    return world


def _robot_geoms(model) -> np.ndarray:
    names = [model.body(int(b)).name for b in model.geom_bodyid]
    return np.array([n.startswith(("robot_", "arm_")) for n in names] + [False])


def test_ground_truth_labels_the_arm_as_the_robot(moma):
    """Every geom of the arm, lift and hand has instance 0; in a head frame looking down at the
    folded arm and a hand frame with the arm reaching, the robot's pixels read 0."""
    model = moma.scene.model
    robot = _robot_geoms(model)
    assert robot[:-1].sum() >= 12 and not moma.scene.geom_instance[robot[:-1]].any()
    assert {model.body(int(b)).name for b in model.geom_bodyid[robot[:-1]]} >= {"arm_link_1", "arm_link_6"}
    renderer = OffscreenRenderer(model, 640, 480)
    try:
        moma.look(0.0, 1.2)
        _, _, ids = renderer.render(moma.scene.data, model.camera("head").id)
        frame = moma.sensors("head", segmentation=True)
        on_robot = robot[ids]
        assert on_robot.sum() > 50_000  # the folded arm fills a good part of the frame
        assert not frame.segmentation[on_robot].any()
        assert frame.segmentation[~on_robot].any()  # the house around it keeps its ids
    finally:
        renderer.close()


def test_moma_collection_keeps_the_views_the_arm_takes_and_records_the_robot(tmp_path):
    moma_out, hand_out = tmp_path / "moma", tmp_path / "hand"
    stats = collect([SEED], moma_out, CollectConfig(views=2, robot="moma"))
    shard = json.loads(shard_path(moma_out, SEED).read_text())
    assert shard["robot"] == "moma" and shard["refused_views"] == [1] and stats["images"] == 1
    assert [e["view"] for e in shard["images"]] == [0]
    assert json.loads((moma_out / "annotations.json").read_text())["info"]["robot"] == "moma"
    # resumed with the same robot: skipped; with the other: refused, naming the robot
    assert collect([SEED], moma_out, CollectConfig(views=2, robot="moma"))["run"]["collected"] == []
    with pytest.raises(ValueError, match="'robot': 'moma'"):
        collect([SEED], moma_out, CollectConfig(views=2))
    # the free hand takes both views and its shard is as before the setting: no robot recorded
    collect([SEED], hand_out, CollectConfig(views=2))
    free = json.loads(shard_path(hand_out, SEED).read_text())
    assert list(free) == [*FREE_HAND_SHARD_KEYS, "annotations"] and len(free["images"]) == 2
    assert "robot" not in json.loads((hand_out / "annotations.json").read_text())["info"]
    with pytest.raises(ValueError, match="'robot': 'free-hand'"):
        collect([SEED], hand_out, CollectConfig(views=2, robot="moma"))
    # the arm's view 0 is the free hand's view 0 (a head view, the arm folded out of sight)
    assert free["images"][0]["pose"] == shard["images"][0]["pose"]
    # one data set is taken by one robot
    (moma_out / "shards" / "65.json").write_text(json.dumps({**free, "scene_seed": 65}))
    with pytest.raises(ValueError, match="mixes robots"):
        collect([SEED], moma_out, CollectConfig(views=2, robot="moma"))
    with pytest.raises(ValueError, match="unknown robot 'kuka'"):
        CollectConfig(robot="kuka")


def test_cli_collect_robot_option(tmp_path):
    runner = CliRunner()
    args = ["seg", "collect", "--seeds", str(SEED), "--views", "1", "--out", str(tmp_path)]
    result = runner.invoke(app, [*args, "--robot", "moma"])
    assert result.exit_code == 0, result.output
    assert json.loads(shard_path(tmp_path, SEED).read_text())["robot"] == "moma"
    result = runner.invoke(app, args)
    assert result.exit_code == 2 and "use another --out" in result.output
    result = runner.invoke(app, [*args, "--robot", "kuka"])
    assert result.exit_code == 2 and "kuka" in result.output


def test_the_map_never_takes_the_robots_body_from_a_head_frame(moma):
    """A detection laid over the folded arm (its pixels, as the learned segmenter takes it for a
    drill) is dropped before fusion; one over the house is fused; hand frames are not filtered."""
    from pcrgn.perception.clouds import masked_cloud
    from pcrgn.perception.pipeline import ROBOT_BODY_RADIUS, Perception, robot_body_share
    from pcrgn.perception.segmenter import Detection, GroundTruthSegmenter

    model = moma.scene.model
    renderer = OffscreenRenderer(model, 640, 480)
    try:
        moma.look(0.0, 1.2)
        _, _, ids = renderer.render(moma.scene.data, model.camera("head").id)
    finally:
        renderer.close()
    frame = moma.sensors("head", segmentation=True)
    on_robot = _robot_geoms(model)[ids]
    assert robot_body_share(frame, masked_cloud(frame, on_robot)) == 1.0
    house = frame.segmentation > 0
    detections = [Detection("drill", on_robot), Detection("table", house)]
    fused = Perception(GroundTruthSegmenter(), robot_radius=ROBOT_BODY_RADIUS).observe(frame, 0.0, detections)
    assert [o.category for o in fused] == ["table"]
    unfiltered = Perception(GroundTruthSegmenter()).observe(frame, 0.0, detections)  # the free hand's: no filter
    assert sorted(o.category for o in unfiltered) == ["drill", "table"]
    assert robot_body_share(replace(frame, camera="hand"), masked_cloud(frame, on_robot)) == 0.0
