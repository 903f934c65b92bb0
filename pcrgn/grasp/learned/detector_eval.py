"""Grasp detectors side by side on the grasp dataset's pieces (`pcrgn grasp eval`).

Each piece is what PCRGN sees before it grasps: the fused hand views (target and scene points,
per-view normals) and the head view alone. Every detector gets the same requests, as the agent
builds them (the support height from the target's lowest points), and its submission
(`choose_submission`) is scored exactly as an episode scores it under MRGNC rules: the mean of
`mean_grasp_score` on the instance's true model at its pose. Times are wall seconds per call, all
detectors in one run after a warm-up call each, so their ratios compare on a shared machine.

Each piece also records its clearance: how far the target is from the nearest observed point that
stands above the support (another object, a wall, a shelf's side). The summary repeats itself on
the pieces closer than `CLUTTER_CLEARANCE` to such a point, the cluttered background on which the
paper compares its input (FPS on the target) with GSNet's (the whole scene).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from pcrgn.geometry.grasp_quality import ObjectModelPoints, mean_grasp_score
from pcrgn.grasp.dataset import layout
from pcrgn.grasp.detector import GraspDetector, GraspRequest, choose_submission
from pcrgn.grasp.labels.driver import object_model
from pcrgn.grasp.labels.grid import LabelSettings

VIEWS = ("hand", "head")
CLUTTER_CLEARANCE = 0.10
"""m: a piece is cluttered when an observed point above its support lies this close to the target."""
ABOVE_SUPPORT = 0.01
"""m: scene points higher than this over the support height are background, not the support itself."""


def clearance(request: GraspRequest) -> float | None:
    """Metres from the target's points to the nearest scene point above the support (None: none seen)."""
    background = request.scene[request.scene[:, 2] > request.support_height + ABOVE_SUPPORT]
    if not len(background) or not len(request.target):
        return None
    return float(cKDTree(background).query(request.target)[0].min())


def piece_requests(piece: layout.Piece) -> dict[str, GraspRequest]:
    """The agent's two requests for a piece: the fused hand views (seen first from the first hand
    camera), and the head view alone."""
    cameras = piece["camera_poses"].astype(float)
    support = float(
        np.percentile(piece["head_points"][:, 2] if len(piece["head_points"]) else piece["points"][:, 2], 1)
    )
    return {
        "hand": GraspRequest(
            piece["points"].astype(float),
            piece["scene_points"].astype(float),
            support_height=support,
            normals=piece["normals"].astype(float),
            viewpoint=cameras[min(1, len(cameras) - 1)],
        ),
        "head": GraspRequest(
            piece["head_points"].astype(float),
            piece["head_scene_points"].astype(float),
            support,
            viewpoint=cameras[0],
        ),
    }


def true_model(piece: layout.Piece) -> ObjectModelPoints:
    """The instance's scoring model at its settled pose (what an episode scores grasps on)."""
    model = object_model(piece.meta["category"], piece.meta["seed"], LabelSettings())
    pose = piece["object_pose"]
    return ObjectModelPoints.posed(model.points, model.normals, pose[:3, :3], pose[:3, 3])


def evaluate_detectors(
    data: Path, detectors: dict[str, GraspDetector], scene_seeds: list[int], limit: int = 100, progress=None
) -> dict:
    """Per piece of the houses `scene_seeds` (the first `limit`) and detector: the MRGNC grasp score
    and seconds, for both views; and the summary."""
    wanted = set(scene_seeds)
    pieces = [p for p in layout.list_pieces(data) if int(p.parent.name.split("_")[1]) in wanted][:limit]
    if not pieces:
        raise ValueError(f"no finished pieces of houses {sorted(wanted)[:5]}... in {data}; run `pcrgn grasp collect`")
    warm = piece_requests(layout.load_piece(pieces[0]))["hand"]
    for detector in detectors.values():  # first calls pay one-time costs (allocations, torch's first pass)
        detector.detect(warm, np.random.default_rng(0))
    rows = []
    for i, directory in enumerate(pieces):
        piece = layout.load_piece(directory)
        model, requests = true_model(piece), piece_requests(piece)
        row = {
            "piece": str(directory.relative_to(data)),
            "category": piece.meta["category"],
            "clearance": clearance(requests["hand"]),
        }
        for name, detector in detectors.items():
            for view in VIEWS:
                started = time.perf_counter()
                grasps, scores = detector.detect(requests[view], np.random.default_rng([i]))
                seconds = time.perf_counter() - started
                score = mean_grasp_score(choose_submission(grasps, scores), model)[0] if len(grasps) else 0.0
                row[f"{name}/{view}"] = {"score": float(score), "seconds": seconds, "candidates": len(grasps)}
        rows.append(row)
        if progress is not None:
            progress(i + 1, len(pieces))
    return {
        "scene_seeds": sorted(wanted),
        "pieces": len(rows),
        "summary": summarise(rows, list(detectors)),
        "cluttered": summarise_cluttered(rows, list(detectors)),
        "rows": rows,
    }


def summarise(rows: list[dict], names: list[str]) -> dict:
    """Mean score, share of zero scores and median seconds per detector and view; time ratios to the first."""
    out = {}
    for view in VIEWS:
        cells = {name: [r[f"{name}/{view}"] for r in rows] for name in names}
        base = float(np.median([c["seconds"] for c in cells[names[0]]]))
        for name, column in cells.items():
            scores = np.array([c["score"] for c in column])
            median = float(np.median([c["seconds"] for c in column]))
            out[f"{name}/{view}"] = {
                "mean_score": float(scores.mean()),
                "zero_share": float(np.mean(scores == 0)),
                "median_seconds": median,
                f"time_ratio_to_{names[0]}": median / base if base > 0 else None,
            }
    return out


def summarise_cluttered(rows: list[dict], names: list[str]) -> dict:
    """`summarise` over the pieces closer than `CLUTTER_CLEARANCE` to background, with their count."""
    cluttered = [r for r in rows if r["clearance"] is not None and r["clearance"] < CLUTTER_CLEARANCE]
    return {
        "clearance_below": CLUTTER_CLEARANCE,
        "pieces": len(cluttered),
        "summary": summarise(cluttered, names) if cluttered else {},
    }


def save_detector_picture(data: Path, detectors: dict[str, GraspDetector], result: dict, path: Path, pieces: int = 3):
    """The paper's Figure 4 for an evaluation `result`: its `pieces` most cluttered pieces (the
    smallest clearance first), each detector's best distinct grasps on the fused hand views."""
    from pcrgn.viz.grasps import save_detector_grid

    by_clearance = sorted(result["rows"], key=lambda r: float("inf") if r["clearance"] is None else r["clearance"])
    chosen, drawn = by_clearance[:pieces], []
    grids: dict[str, list] = {name: [] for name in detectors}
    for row in chosen:
        request = piece_requests(layout.load_piece(data / row["piece"]))["hand"]
        away = "no background" if row["clearance"] is None else f"{row['clearance'] * 100:.0f} cm clear"
        drawn.append((f"{row['category']} ({away})", request.target, request.scene))
        for name, detector in detectors.items():
            grids[name].append(detector.detect(request, np.random.default_rng(0)))
    return save_detector_grid(path, drawn, {_column_title(name): cells for name, cells in grids.items()})


def _column_title(spec: str) -> str:
    """A detector spec as a column title: `name@RUN/best.pt` becomes `name@RUN`."""
    name, _, weights = spec.partition("@")
    return f"{name}@{Path(weights).parent.name}" if weights else name
