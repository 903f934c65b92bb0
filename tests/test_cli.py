"""End-to-end command-line runs: the README's demo, the scene pictures, and every failure path."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from PIL import Image
from typer.testing import CliRunner

from pcrgn.bench import results
from pcrgn.cli import app
from pcrgn.cli.words import counted
from pcrgn.runner import evaluate as evaluate_module
from pcrgn.runner.run import EvalConfig
from tests.records import minimal_record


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
    gif = Image.open(tmp_path / "episode.gif")
    assert gif.info["duration"] == 250 and gif.n_frames > 5  # a quarter second a frame, in milliseconds


def test_scene_show_refuses_a_negative_seed(tmp_path) -> None:
    result = CliRunner().invoke(app, ["scene", "show", "--seed", "-1", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "non-negative integer" in result.output


# ----- failure paths: one line on stderr, exit code 2, before any work ---------------------------


def _fails(args: list[str]) -> str:
    """Run the command, expect exit code 2 and exactly one line of output; return that line."""
    result = CliRunner().invoke(app, args)
    lines = result.output.strip().splitlines()
    assert result.exit_code == 2 and len(lines) == 1, (result.exit_code, result.output, result.exception)
    return lines[0]


@pytest.fixture
def no_episodes(monkeypatch):
    """Make running an episode a test failure: the checks must come before the first one."""

    def refuse(*args):
        raise AssertionError("an episode ran before the input was checked")

    monkeypatch.setattr(evaluate_module, "_episode_in_worker", refuse)


EVAL = ["eval", "--agent", "oracle", "--clock", "sim", "--seeds", "0"]
HEADER = EvalConfig("oracle", "easy", clock="sim").header()


@pytest.mark.parametrize("workers", ["0", "-2"])
def test_eval_refuses_fewer_than_one_worker(workers: str, no_episodes, tmp_path) -> None:
    line = _fails([*EVAL, "--workers", workers, "--out", str(tmp_path / "r.json")])
    assert line == "Error: Invalid value for '--workers': Input should be greater than or equal to 1"


def test_eval_names_a_seed_that_is_not_a_number(no_episodes, tmp_path) -> None:
    line = _fails(["eval", "--agent", "oracle", "--seeds", "1,abc", "--out", str(tmp_path / "r.json")])
    assert line == "Error: Invalid value for '--seeds': 'abc' is not a seed (a non-negative integer)"


def test_eval_checks_the_output_path_before_the_first_episode(no_episodes, tmp_path) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert "is a file, not a folder" in _fails([*EVAL, "--out", str(blocker / "r.json")])
    assert "is a folder" in _fails([*EVAL, "--out", str(tmp_path)])


def test_eval_refuses_to_resume_another_runs_file(no_episodes, tmp_path) -> None:
    out = tmp_path / "r.json"
    results.save(out, HEADER | {"agent": "baseline"}, [])
    line = _fails([*EVAL, "--out", str(out)])
    assert "holds a different run (agent 'baseline' (this run: 'oracle'))" in line


def test_eval_refuses_to_finish_a_run_made_with_other_weights(no_episodes, tmp_path) -> None:
    out = tmp_path / "r.json"
    header = EvalConfig("pcrgn", "easy", clock="sim").header()
    shipped = header["agent_provenance"]
    pcrgn = ["eval", "--agent", "pcrgn", "--clock", "sim", "--seeds", "0", "--out", str(out)]
    results.save(out, header | {"agent_provenance": shipped | {"segmenter": "0123456789abcdef"}}, [])
    line = _fails(pcrgn)
    assert "holds a different run (agent_provenance" in line and "0123456789abcdef" in line
    backend = "torch" if shipped["segmenter_backend"] != "torch" else "onnxruntime"
    results.save(out, header | {"agent_provenance": shipped | {"segmenter_backend": backend}}, [])
    assert "holds a different run (agent_provenance" in _fails(pcrgn)  # same files, other backend


@pytest.mark.parametrize("text", ["[1, 2]", '{"episodes": []}', "not json"])
def test_eval_refuses_to_resume_a_file_that_is_not_results(text: str, no_episodes, tmp_path) -> None:
    out = tmp_path / "r.json"
    out.write_text(text)
    assert str(out) in _fails([*EVAL, "--out", str(out)])


def test_ctrl_c_says_how_many_episodes_are_saved_and_how_to_resume(monkeypatch, tmp_path) -> None:
    def first_then_interrupt(config, scene, episode):
        if episode > 0:
            raise KeyboardInterrupt
        return minimal_record(scene, episode)

    monkeypatch.setattr(evaluate_module, "_episode_in_worker", first_then_interrupt)
    out = tmp_path / "r.json"
    result = CliRunner().invoke(app, [*EVAL, "--episodes", "3", "--out", str(out)])
    assert result.exit_code == 130
    assert f"Interrupted: 1 episode saved in {out}; run the same command again to resume." in result.output
    assert len(results.read(out)["episodes"]) == 1


@pytest.mark.parametrize("text", ["[]", '{"agent": "pcrgn"}', "{"])
def test_report_refuses_a_file_that_is_not_results(text: str, tmp_path) -> None:
    path = tmp_path / "r.json"
    path.write_text(text)
    assert str(path) in _fails(["report", str(path), "--out", str(tmp_path / "report")])
    assert not (tmp_path / "report").exists()


def test_report_refuses_a_missing_file_and_an_unwritable_folder(tmp_path) -> None:
    assert "No such file" in _fails(["report", str(tmp_path / "missing.json"), "--out", str(tmp_path / "o")])
    good = tmp_path / "r.json"
    results.save(good, HEADER, [])
    good.with_suffix(".txt").write_text("")
    assert "is a file" in _fails(["report", str(good), "--out", str(good.with_suffix(".txt"))])


@pytest.mark.parametrize("option", ["--width", "--height"])
def test_scene_show_refuses_an_image_size_the_renderer_cannot_make(option: str, tmp_path) -> None:
    assert "4096" in _fails(["scene", "show", option, "100000", "--out", str(tmp_path)])


@pytest.mark.parametrize("command", [["demo"], ["scene", "show"], ["seg", "collect", "--seeds", "0"]])
def test_commands_check_their_folder_first(command: list[str], tmp_path) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert "is a file, not a folder" in _fails([*command, "--out", str(blocker)])


@pytest.mark.parametrize("option", ["--out", "--picture"])
def test_seg_eval_checks_its_outputs_before_rendering(option: str, tmp_path) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    line = _fails(["seg", "eval", "--seeds", "0", option, str(blocker / "x")])
    assert f"Invalid value for '{option}'" in line and "is a file, not a folder" in line


def test_scene_bench_names_a_bad_seed_and_prints_a_table(monkeypatch, tmp_path) -> None:
    assert "'x' is not a seed" in _fails(["scene", "bench", "--seeds", "0,x", "--out", str(tmp_path / "b.json")])
    frames = {"rgb_depth_s": 0.004, "rgb_depth_segmentation_s": 0.006, "stock_renderer_three_pass_s": 0.02}
    fake = {
        "machine": "test",
        "seeds": [0],
        "house_spec_s": 0.01,
        "build_and_settle_s": 0.5,
        "build_and_settle_max_s": 0.6,
        "worst_settle_displacement_m": 0.001,
        "frames": {"320x240": {**frames, "speedup_vs_stock": 3.3}},
        "physics_steps_per_s": 5000.0,
        "physics_contacts": 12,
        "reset_same_house_s": 0.05,
        "numpy_reference_s": 0.01,
    }
    monkeypatch.setattr("pcrgn.sim.benchmark.benchmark_simulator", lambda seeds, repeats: fake)
    result = CliRunner().invoke(app, ["scene", "bench", "--seeds", "0", "--out", str(tmp_path / "b.json")])
    assert result.exit_code == 0, result.output
    assert "320x240 frame: RGB + depth + masks" in result.output and "5,000" in result.output
    assert (tmp_path / "b.json").exists()


@pytest.mark.parametrize("command", [["seg", "collect", "--seeds", "0"], ["grasp", "labels", "--seeds", "0"]])
def test_other_parallel_commands_refuse_zero_workers(command: list[str], tmp_path) -> None:
    assert "--workers" in _fails([*command, "--workers", "0", "--out", str(tmp_path)])


def test_a_bare_group_still_prints_its_help() -> None:
    result = CliRunner().invoke(app, ["scene"])
    assert "show" in result.output and "bench" in result.output


@pytest.mark.parametrize(
    "args, expected",
    [
        (["grasp", "labels", "--seeds", "0"], "is a file"),
        (["grasp", "collect", "--seeds", "0"], "is a file"),
        (["grasp", "eval", "--data", ".", "--seeds", "0"], "is a folder"),
    ],
)
def test_grasp_commands_check_their_output_first(args: list[str], expected: str, tmp_path) -> None:
    """Folders' commands refuse a file, the eval's JSON refuses a folder, before any work."""
    taken = tmp_path / "taken"
    taken.touch()
    assert expected in _fails([*args, "--out", str(tmp_path if "eval" in args else taken)])


@pytest.mark.parametrize("camera", ["640by480", "8x8", "640x99999"])
def test_grasp_collect_refuses_bad_camera_sizes(camera: str, tmp_path) -> None:
    assert "--camera" in _fails(["grasp", "collect", "--seeds", "0", "--out", str(tmp_path), "--camera", camera])


def test_grasp_eval_refuses_a_picture_that_is_a_folder_before_any_work(tmp_path) -> None:
    line = _fails(["grasp", "eval", "--data", str(tmp_path), "--seeds", "0", "--picture", str(tmp_path)])
    assert "--picture" in line and "is a folder" in line


def test_grasp_eval_names_an_unknown_detector(tmp_path) -> None:
    line = _fails(["grasp", "eval", "--data", str(tmp_path), "--seeds", "0", "--detectors", "magic"])
    assert "unknown grasp detector 'magic'" in line


def test_eval_checks_the_detector_weights_before_any_episode(tmp_path) -> None:
    line = _fails(
        [
            "eval",
            "--agent",
            "pcrgn",
            "--seeds",
            "0",
            "--detector",
            f"learned@{tmp_path / 'no.pt'}",
            "--out",
            str(tmp_path / "r.json"),
        ]
    )
    assert "grasp detector weights not found" in line


# ----- what a first run meets: reruns, replays that cannot be rebuilt, the words of each message ---


def _episodes_run_as(monkeypatch, make=minimal_record) -> list[tuple[int, int]]:
    """Make each episode a quick hand-made record (`make(scene, episode)`); returns the pairs run."""
    ran = []

    def record(config, scene, episode):
        ran.append((scene, episode))
        return make(scene, episode)

    monkeypatch.setattr(evaluate_module, "_episode_in_worker", record)
    return ran


def _saved_run(path: Path, agent: str = "oracle", episodes: int = 2) -> Path:
    """A results file of `agent` (easy track, sim clock) holding episodes 0..episodes-1 of scene 0."""
    results.save(path, HEADER | {"agent": agent}, [minimal_record(0, e) for e in range(episodes)])
    return path


def test_a_rerun_with_every_episode_saved_says_so_and_runs_nothing(no_episodes, tmp_path) -> None:
    out = _saved_run(tmp_path / "r.json")
    result = CliRunner().invoke(app, [*EVAL, "--episodes", "2", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert result.output.splitlines()[0] == f"2 of 2 episodes already in {out}; nothing to run"


def test_a_rerun_runs_only_the_episodes_left(monkeypatch, tmp_path) -> None:
    out = _saved_run(tmp_path / "r.json", episodes=1)
    ran = _episodes_run_as(monkeypatch)
    result = CliRunner().invoke(app, [*EVAL, "--episodes", "2", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert result.output.splitlines()[0] == f"1 of 2 episodes already in {out}; running the 1 episode left"
    assert ran == [(0, 1)]


def test_fresh_says_what_it_replaces_and_runs_every_episode_again(monkeypatch, tmp_path) -> None:
    out = _saved_run(tmp_path / "r.json", agent="baseline")  # even another run's file
    ran = _episodes_run_as(monkeypatch)
    result = CliRunner().invoke(app, [*EVAL, "--episodes", "2", "--out", str(out), "--fresh"])
    assert result.exit_code == 0, result.output
    assert result.output.splitlines()[0] == f"--fresh: replacing {out} (2 episodes)"
    assert ran == [(0, 0), (0, 1)]
    assert results.read(out)["agent"] == "oracle"


def test_fresh_replaces_only_a_results_file(no_episodes, tmp_path) -> None:
    out = tmp_path / "notes.json"
    out.write_text("[1, 2]")
    line = _fails([*EVAL, "--out", str(out), "--fresh"])
    assert line.startswith(f"Error: Invalid value for '--out': {out} is not a PCRGN results file")
    assert out.read_text() == "[1, 2]"


def test_eval_refuses_a_seed_given_twice(no_episodes, tmp_path) -> None:
    line = _fails(["eval", "--agent", "oracle", "--seeds", "80,3,80", "--out", str(tmp_path / "r.json")])
    assert line == "Error: Invalid value for '--seeds': lists 80 more than once; give each seed once"


@pytest.mark.parametrize(
    ("command", "option", "value", "known"),
    [
        (["eval", "--agent", "oracle", "--seeds", "0"], "--track", "hard", "easy, normal, grasp, search"),
        (["eval", "--agent", "oracle", "--seeds", "0"], "--rules", "strict", "mrgnc, physical"),
        (["serve", "--seeds", "0"], "--clock", "wall", "realtime, sim"),
        (["demo"], "--clock", "wall", "realtime, sim"),
    ],
)
def test_a_bad_choice_names_its_option(command, option, value, known, no_episodes, tmp_path) -> None:
    line = _fails([*command, option, value, "--out", str(tmp_path / "out")])
    assert line == f"Error: Invalid value for '{option}': '{value}' is not one of {known}"


@pytest.mark.parametrize(
    ("option", "message"),
    [
        ("--segmenter", "unknown segmenter 'nope'; known: ground-truth, learned"),
        ("--detector", "unknown grasp detector 'nope'; known: analytic, learned"),
    ],
)
def test_an_unknown_module_names_its_option(option: str, message: str, no_episodes, tmp_path) -> None:
    line = _fails([*EVAL, option, "nope", "--out", str(tmp_path / "r.json")])
    assert line.startswith(f"Error: Invalid value for '{option}': {message}")


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux's /proc")
@pytest.mark.parametrize("out", ["/proc/r.json", "/proc/pcrgn/r.json"])
def test_an_out_under_proc_says_why_it_cannot_be_written(out: str, no_episodes) -> None:
    line = _fails([*EVAL, "--out", out])
    assert line.startswith("Error: Invalid value for '--out': cannot ")
    assert line.endswith("(the file system of /proc takes no new files: it is a virtual one, not storage)")
    assert "No such file" not in line


def test_counts_are_in_the_singular_for_one_only() -> None:
    assert [counted(n, "episode") for n in (0, 1, 2)] == ["0 episodes", "1 episode", "2 episodes"]
    assert counted(1, "label point") == "1 label point" and counted(3, "child", "children") == "3 children"


def test_the_terminal_table_wraps_a_long_failure_at_word_boundaries(monkeypatch, tmp_path) -> None:
    failure = " ".join(f"reason{k}" for k in range(40))  # 300 characters, no column holds it on one line
    _episodes_run_as(monkeypatch, lambda scene, episode: minimal_record(scene, episode) | {"failure": failure})
    result = CliRunner().invoke(app, [*EVAL, "--out", str(tmp_path / "r.json")])
    assert result.exit_code == 0, result.output
    words = set(re.split(r"[\s│┃|]+", result.output))
    assert all(word in words for word in failure.split())


class _NoServer:
    """A local server that stops at once, as after Ctrl-C."""

    server_address = ("127.0.0.1", 0)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        pass

    def serve_forever(self) -> None:
        raise KeyboardInterrupt


def _page_notes(page: Path) -> list[str]:
    data = re.search(r'<script id="report-data" type="application/json">(.*?)</script>', page.read_text(), re.S)
    return [episode["note"] for run in json.loads(data[1])["runs"] for episode in run["episodes"]]


@pytest.mark.parametrize(
    ("agent", "reason"),
    [
        ("remote", "unknown agent 'remote'"),  # a `pcrgn serve` run
        ("tiny_agent_elsewhere:TinyAgent", "cannot import 'tiny_agent_elsewhere'"),  # a plug-in run from elsewhere
    ],
)
@pytest.mark.parametrize("command", ["report", "view"])
def test_a_run_whose_agent_cannot_be_rebuilt_replays_without_frames(command, agent, reason, monkeypatch, tmp_path):
    monkeypatch.setattr("pcrgn.viz.replay.local_server", lambda folder, port: _NoServer())
    path = _saved_run(tmp_path / "R.json", agent=agent, episodes=1)
    out = tmp_path / "page"
    args = [command, str(path), "--out", str(out)] + (["--no-trajectories"] if command == "report" else [])
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    (line,) = [line for line in result.output.splitlines() if line.startswith("run ")]
    assert line.startswith(f"run {path}: agent {agent!r} cannot be rebuilt here (") and reason in line
    assert line.endswith("); its replay shows the map and path without camera frames")
    (note,) = _page_notes(out / "index.html")
    assert note.startswith(f"Not re-simulated: agent {agent!r} cannot be rebuilt here")
