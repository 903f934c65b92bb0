"""The learned grasp detector: label mapping, decoding of a hand-made output, training on a tiny set
(the loss falls, a resumed run is exact), checked weights, and the detector behind the interface."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pcrgn.geometry.grasps import GraspSet
from pcrgn.geometry.transforms import rotation_z
from pcrgn.grasp.detector import GraspRequest
from pcrgn.grasp.labels.grid import GraspGrid, farthest_points
from pcrgn.grasp.learned import decode as decoding
from pcrgn.grasp.learned.data import GraspPieces, ObjectGrid, PieceCloud, collate, fps, input_points, prototype_views
from pcrgn.grasp.learned.grasp_weights import load_weights, save_weights
from pcrgn.grasp.learned.loss import grasp_loss
from pcrgn.grasp.learned.model import GraspNetConfig, GraspNetwork
from pcrgn.grasp.learned.runtime import LearnedGraspDetector
from pcrgn.grasp.learned.train import GraspTrainConfig, train
from pcrgn.grasp.registry import DETECTORS, make_detector
from pcrgn.weights_format import WeightsError, write_manifest
from tests.conftest import TINY_LABELS

GRID = GraspGrid()
TINY_GRID = GraspGrid(TINY_LABELS)
TINY_NET = GraspNetConfig(
    points=256, widths=(8, 16), feature=16, seeds=8, views=12, angles=2, depths=(0.02,), cylinder_points=8
)


def test_fast_fps_picks_what_the_labeller_fps_picks():
    points = np.random.default_rng(4).normal(size=(700, 3))
    assert np.array_equal(fps(points, 200), farthest_points(points, 200))
    assert len(fps(points[:5], 10)) == 5 and len(input_points(points[:5], 10)) == 10


def test_prototype_views_follow_the_pose_and_scale():
    assert np.array_equal(prototype_views(GRID, np.eye(3), np.ones(3)), np.arange(300))
    turn = rotation_z(np.pi / 2)
    mapped = prototype_views(GRID, turn, np.ones(3))
    # a world view w seen from an object turned by 90 degrees is the object's view turn^T w
    agreement = np.einsum("vj,vj->v", GRID.views @ turn, GRID.views[mapped])
    assert agreement.min() > np.cos(np.radians(12))
    # a prototype squashed in z: steep world views map near its equator
    flat = prototype_views(GRID, np.eye(3), np.array([1.0, 1.0, 0.01]))
    assert np.all(np.abs(GRID.views[flat[np.abs(GRID.views[:, 2]) > 0.5]][:, 2]) < 0.2)


def hand_cloud(rotation: np.ndarray, seeds: int = 3) -> PieceCloud:
    """A cloud whose first `seeds` points are labelled 0..seeds-1, with random scores and collisions."""
    rng = np.random.default_rng(0)
    shape = (seeds, *GRID.settings.shape)
    score = rng.uniform(0, 50, shape).astype(np.float16)
    return PieceCloud(
        points=rng.normal(size=(10, 3)).astype(np.float32),
        label_index=np.array([*range(seeds), *[-1] * (10 - seeds)]),
        rotation=rotation,
        scale=np.ones(3),
        labels=ObjectGrid(score, np.full(shape, 0.05, np.float16), np.ones(shape, bool)),
        collision=rng.random(shape) < 0.3,
        graspness=np.ones(seeds),
    )


@pytest.mark.parametrize("turn", [0.0, 0.7])
def test_label_scores_find_the_labelled_grasp(turn):
    """A grasp built as the grid's (point p, view v, angle a, depth d), turned with the object,
    scores exactly score[p, v, a, d] (0 where the scene collides); an unlabelled seed scores 0."""
    rotation = rotation_z(turn)
    cloud = hand_cloud(rotation)
    p, v, a, d = np.array([0, 1, 2, 3]), np.array([5, 120, 299, 7]), np.array([0, 5, 11, 3]), np.array([0, 3, 1, 2])
    grasps = GraspSet.from_poses(
        np.einsum("ij,njk->nik", rotation, GRID.rotations[v, a]), np.zeros((4, 3)), np.full(4, 0.05), GRID.depths[d]
    )
    decoded = decoding.Decoded(grasps, np.zeros(4), np.array([0, 1, 2, 5]), v, a, d)
    got = decoding.label_scores(decoded, cloud, GRID)
    expected = (
        cloud.labels.score[p[:3], v[:3], a[:3], d[:3]].astype(np.float32) * ~cloud.collision[p[:3], v[:3], a[:3], d[:3]]
    )
    assert np.allclose(got[:3], expected) and got[3] == 0.0


class HandMade(GraspNetwork):
    """A network whose outputs are set by hand: point 3 graspable, view 7 best, (angle 1, depth 0) best,
    scoring 0.8 at point 3 and 0.4 at the other seeds."""

    def forward(self, points):
        graspness = torch.zeros(points.shape[:2])
        graspness[:, 3] = 1.0
        return torch.zeros(*points.shape[:2], self.config.feature), graspness

    def views(self, features, seeds):
        out = torch.zeros(*seeds.shape, self.config.views)
        out[..., 7] = 1.0
        return out

    def grasps(self, points, features, seeds, frames):
        scores = torch.zeros(*seeds.shape, self.config.angles, len(self.config.depths))
        scores[..., 1, 0] = torch.where(seeds == 3, 0.8, 0.4)
        return scores, torch.full_like(scores, 0.6)


def test_decoding_a_hand_made_output_gives_the_known_grasp():
    network = HandMade(TINY_NET)
    points = np.random.default_rng(1).normal(scale=0.03, size=(256, 3)).astype(np.float32)
    decoded = decoding.decode(network, points, TINY_GRID, per_seed=1)
    best = decoded.grasps[np.array([0])]
    assert decoded.scores[0] == pytest.approx(40.0) and decoded.view[0] == 7 and decoded.angle[0] == 1
    assert np.allclose(best.rotations[0], TINY_GRID.rotations[7, 1])
    assert best.widths[0] == pytest.approx(0.06) and best.depths[0] == pytest.approx(0.02)
    assert decoded.seed[0] == 3 and np.allclose(best.translations[0], points[3])  # the one graspable point seeds first


def tiny_config(**overrides) -> GraspTrainConfig:
    base = {"steps": 12, "batch_size": 2, "eval_every": 6, "val_limit": 2, "log_every": 3, "checkpoint_every": 4}
    return GraspTrainConfig(**(base | {"model": TINY_NET} | overrides))


def test_training_on_the_tiny_set_lowers_the_loss_and_resumes_exactly(
    tiny_grasp_data, tmp_path, monkeypatch, interrupt_after_checkpoint
):
    data, *_ = tiny_grasp_data
    pieces = GraspPieces(data, seeds=[0])
    assert len(pieces) == 2 and pieces.network_grid() == {"views": 12, "angles": 2, "depths": (0.02,)}
    sample = pieces.sample(0, TINY_NET, np.random.default_rng(0), head_share=0.0)
    assert sample["points"].shape == (256, 3) and sample["crop_score"].shape == (8, 2, 1)
    assert 0 <= sample["crop_score"].min() and sample["crop_score"].max() <= 1 and sample["view_target"].max() == 1
    # the loss on one fixed batch falls over a few steps
    torch.manual_seed(0)
    network = GraspNetwork(TINY_NET)
    batch = collate([pieces.sample(i, TINY_NET, np.random.default_rng(i)) for i in range(2)])
    optimiser = torch.optim.Adam(network.parameters(), lr=3e-3)
    losses = []
    for _ in range(15):
        terms = grasp_loss(network, batch)
        optimiser.zero_grad()
        terms["total"].backward()
        optimiser.step()
        losses.append(float(terms["total"]))
    assert losses[-1] < 0.7 * losses[0]
    # a run interrupted after its step-8 checkpoint and resumed ends where an uninterrupted one does
    whole = train(data, tmp_path / "whole", tiny_config(), seeds=([0], [0]))
    interrupt_after_checkpoint(8)
    with pytest.raises(KeyboardInterrupt):
        train(data, tmp_path / "cut", tiny_config(), seeds=([0], [0]))
    monkeypatch.undo()
    resumed = train(data, tmp_path / "cut", tiny_config(), seeds=([0], [0]))
    assert resumed["steps"] == whole["steps"] == 12
    a = torch.load(tmp_path / "whole" / "checkpoint.pt", weights_only=False)["model"]
    b = torch.load(tmp_path / "cut" / "checkpoint.pt", weights_only=False)["model"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert (tmp_path / "whole" / "best.pt").exists() and (tmp_path / "whole" / "curves.png").exists()
    with pytest.raises(ValueError, match="another config"):
        train(data, tmp_path / "whole", tiny_config(lr=0.5), seeds=([0], [0]))


def test_weights_are_checked_and_the_detector_answers_through_the_interface(tmp_path, tiny_grasp_data):
    torch.manual_seed(0)
    path = tmp_path / "grasp.pt"
    save_weights(path, GraspNetwork(TINY_NET), {"step": 0})
    network, info = load_weights(path)
    assert network.config == TINY_NET and info == {"step": 0}
    write_manifest(path)
    path.write_bytes(path.read_bytes()[:-10])
    with pytest.raises(WeightsError, match="truncated or replaced"):
        load_weights(path)
    with pytest.raises(WeightsError, match="not found"):
        load_weights(tmp_path / "missing.pt")
    (tmp_path / "junk.pt").write_bytes(b"junk")
    with pytest.raises(WeightsError, match="cannot be read"):
        load_weights(tmp_path / "junk.pt")

    save_weights(tmp_path / "ok.pt", GraspNetwork(TINY_NET))
    detector = LearnedGraspDetector(tmp_path / "ok.pt")
    detector.network = HandMade(TINY_NET).eval()  # known outputs: view 7 approaches from above
    data, *_ = tiny_grasp_data
    cloud = GraspPieces(data, seeds=[0]).cloud(0, TINY_NET, np.random.default_rng(0), head=False, augment=False)
    target = cloud.points.astype(float) + np.array([2.0, 1.0, 0.8])
    grasps, scores = detector.detect(GraspRequest(target, np.zeros((0, 3))), np.random.default_rng(0))
    assert len(grasps) == len(scores) == 8 * 2 and np.all(np.diff(scores) <= 0)
    assert scores[0] == pytest.approx(40.0) and np.allclose(grasps.rotations, TINY_GRID.rotations[7, [1] * 8 + [0] * 8])
    near = np.linalg.norm(grasps.translations[:, None] - target[None], axis=2).min(axis=1)
    assert near.max() < 1e-9  # each grasp sits on a target point, back in the world frame
    # the scene filter drops grasps whose gripper would hit observed points: a slab around the target
    slab = target + np.array([0.0, 0.0, 0.01])
    blocked, _ = detector.detect(GraspRequest(target, slab), np.random.default_rng(0))
    assert len(blocked) < len(grasps)
    empty, _ = detector.detect(GraspRequest(target[:5], np.zeros((0, 3))), np.random.default_rng(0))
    assert len(empty) == 0
    assert set(DETECTORS) >= {"analytic", "learned", "learned+rerank"}
    with pytest.raises(ValueError, match="unknown grasp detector"):
        make_detector("nope")


def test_detectors_side_by_side_are_scored_as_episodes_score_them(tiny_grasp_data, tmp_path):
    """The report scores each submission on the instance's true model, as `submit_grasps` does:
    re-scoring the analytic detector's submission by hand gives the reported score."""
    from pcrgn.geometry.grasp_quality import mean_grasp_score
    from pcrgn.grasp.dataset import layout
    from pcrgn.grasp.detector import AntipodalDetector, choose_submission
    from pcrgn.grasp.learned.detector_eval import evaluate_detectors, piece_requests, true_model

    data, *_ = tiny_grasp_data
    result = evaluate_detectors(data, {"analytic": AntipodalDetector()}, [0], limit=1)
    row = result["rows"][0]
    assert result["pieces"] == 1 and set(result["summary"]) == {"analytic/hand", "analytic/head"}
    piece = layout.load_piece(data / row["piece"])
    requests = piece_requests(piece)
    request = requests["hand"]
    cameras = piece["camera_poses"]  # the head frame first, then the hand frames
    assert np.array_equal(requests["head"].viewpoint, cameras[0])
    assert np.array_equal(request.viewpoint, cameras[min(1, len(cameras) - 1)])
    grasps, scores = AntipodalDetector().detect(request, np.random.default_rng([0]))
    expected = mean_grasp_score(choose_submission(grasps, scores), true_model(piece))[0] if len(grasps) else 0.0
    assert row["analytic/hand"]["score"] == pytest.approx(expected)
    assert (
        0 <= row["analytic/head"]["score"] <= 50 and result["summary"]["analytic/hand"]["time_ratio_to_analytic"] == 1
    )
    with pytest.raises(ValueError, match="no finished pieces"):
        evaluate_detectors(data, {"analytic": AntipodalDetector()}, [99], limit=1)


def test_clearance_is_the_gap_to_the_nearest_point_above_the_support():
    """The corners of a 2 cm target cube on a table at height 0: table points are not background; a
    wall point 7 cm beyond the cube's face is, at its distance to the nearest corner (7, 1 and
    0.5 cm along the axes); without one there is no clearance (None)."""
    from pcrgn.grasp.detector import GraspRequest
    from pcrgn.grasp.learned.detector_eval import clearance

    target = np.array([[x, y, z] for x in (0.0, 0.02) for y in (0.0, 0.02) for z in (0.0, 0.02)])
    table = np.array([[0.1, 0.0, 0.0], [0.03, 0.01, 0.005]])
    wall = np.array([[0.09, 0.01, 0.015]])
    assert clearance(GraspRequest(target, table, support_height=0.0)) is None
    gap = clearance(GraspRequest(target, np.r_[table, wall], support_height=0.0))
    assert gap == pytest.approx(np.linalg.norm([0.07, 0.01, 0.005]))


@pytest.mark.slow
def test_cluttered_summary_keeps_the_pieces_near_background(tiny_grasp_data, tmp_path):
    """Of pieces 5 cm, 20 cm and nothing away from background, only the first is cluttered; the
    picture of the most cluttered pieces is drawn for every detector."""
    from pcrgn.grasp.detector import AntipodalDetector
    from pcrgn.grasp.learned.detector_eval import (
        _column_title,
        evaluate_detectors,
        save_detector_picture,
        summarise_cluttered,
    )

    def row(gap, score):
        cell = {"score": score, "seconds": 0.1, "candidates": 3}
        return {"clearance": gap, "net/hand": cell, "net/head": cell}

    summary = summarise_cluttered([row(0.05, 40.0), row(0.2, 10.0), row(None, 0.0)], ["net"])
    assert summary["pieces"] == 1 and summary["summary"]["net/hand"]["mean_score"] == 40.0
    assert summarise_cluttered([row(None, 0.0)], ["net"]) == {"clearance_below": 0.1, "pieces": 0, "summary": {}}
    assert _column_title("learned@runs/plain_target/best.pt") == "learned@plain_target"
    assert _column_title("analytic") == "analytic"
    data, *_ = tiny_grasp_data
    detectors = {"analytic": AntipodalDetector()}
    result = evaluate_detectors(data, detectors, [0], limit=2)
    path = save_detector_picture(data, detectors, result, tmp_path / "grid.png", pieces=2)
    assert path.stat().st_size > 10_000


def test_scene_input_samples_target_and_scene_at_one_density(tiny_grasp_data):
    """GSNet's input (the ablation): a 5 x 5 cm target patch at 1 mm among 20 x 20 cm of scene at
    5 mm: at one density the target is about 100 of 1,700 cells, so it gets a small share of the
    points; the paper's input gives it all of them. Scene points carry no label."""
    from dataclasses import replace

    from pcrgn.grasp.learned.data import network_input

    grid = np.stack(np.meshgrid(np.arange(50), np.arange(50), indexing="ij"), axis=-1).reshape(-1, 2) * 0.001
    target = np.c_[grid, np.zeros(len(grid))]
    cells = np.stack(np.meshgrid(np.arange(40), np.arange(40), indexing="ij"), axis=-1).reshape(-1, 2) * 0.005
    scene = np.c_[cells - 0.1, np.full(len(cells), -0.01)]
    scene_net = replace(TINY_NET, input="scene")
    share = np.mean(network_input(target, scene, scene_net, np.random.default_rng(0)) < len(target))
    assert 0.02 < share < 0.12
    dense = np.c_[np.repeat(cells, 25, axis=0) * 1.0 - 0.1, np.full(25 * len(cells), -0.01)]
    dense[:, :2] += np.tile(np.stack(np.meshgrid(*[np.arange(5) * 0.001] * 2), -1).reshape(-1, 2), (len(cells), 1))
    dense_share = np.mean(network_input(target, dense, scene_net, np.random.default_rng(0)) < len(target))
    assert 0.02 < dense_share < 0.12  # the scene at 1 mm, as an episode's camera sees it: thinned alike
    assert np.all(network_input(target, scene, TINY_NET, np.random.default_rng(0)) < len(target))
    data, *_ = tiny_grasp_data
    cloud = GraspPieces(data, seeds=[0]).cloud(0, scene_net, np.random.default_rng(0), head=False, augment=False)
    assert (cloud.label_index == -1).any() and (cloud.label_index >= 0).any()
    with pytest.raises(ValueError, match="unknown network input"):
        replace(TINY_NET, input="everything")


def test_detector_specs_name_a_detector_and_optionally_its_weights(tmp_path):
    from pcrgn.grasp.registry import check_detector, parse_detector

    save_weights(tmp_path / "run.pt", GraspNetwork(TINY_NET))
    assert parse_detector("learned") == ("learned", None)
    assert parse_detector(f"learned+rerank@{tmp_path / 'run.pt'}") == ("learned+rerank", tmp_path / "run.pt")
    detector = make_detector(f"learned+rerank@{tmp_path / 'run.pt'}")
    assert detector.rerank and detector.network.config == TINY_NET
    with pytest.raises(ValueError, match="no weights"):
        check_detector("analytic@x.pt")
    with pytest.raises(WeightsError, match="not found"):
        make_detector(f"learned@{tmp_path / 'missing.pt'}")
