"""Hand-made results records for tests that need a results file but no simulation."""

from __future__ import annotations


def minimal_record(scene: int, episode: int) -> dict:
    """A minimal valid episode record: a FAILED episode that found the target and scored 50."""
    return {
        "scene_seed": scene,
        "episode_seed": episode,
        "instruction": "Go to the kitchen, pick the mug and place in parlor",
        "target": {"category": "mug", "room": "kitchen", "index": 0},
        "goal_room": "parlor",
        "total": 50.0,
        "search": 30.0,
        "grasp": 20.0,
        "place": 0.0,
        "state": "FAILED",
        "failure": "the grasps scored 0",
        "t_search": 20.0,
        "t_end": 30.0,
        "spl": 0.5,
        "trajectory": [[0.0, 0.0], [1.0, 0.0]],
    }
