"""End-to-end command-line runs: the README's demo and the scene pictures."""

from __future__ import annotations

from typer.testing import CliRunner

from pcrgn.cli import app


def test_scene_show_writes_the_map_and_both_camera_views(tmp_path) -> None:
    result = CliRunner().invoke(
        app, ["scene", "show", "--seed", "3", "--out", str(tmp_path), "--width", "320", "--height", "240"]
    )
    assert result.exit_code == 0, result.output
    for name in ("map.png", "head.png", "hand.png"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_demo_runs_a_full_episode_and_writes_its_pictures(tmp_path) -> None:
    result = CliRunner().invoke(app, ["demo", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "Go to the kitchen, pick the strawberry and place in parlor" in result.output
    assert "(FINISHED)" in result.output
    for name in ("map.png", "head_view.png", "hand_view.png", "grasps.png", "episode.gif"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_scene_show_refuses_a_negative_seed(tmp_path) -> None:
    result = CliRunner().invoke(app, ["scene", "show", "--seed", "-1", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "non-negative integer" in result.output
