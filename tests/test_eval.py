"""The evaluator: determinism on the sim clock, failing agents, resuming, the CLI and report."""

from __future__ import annotations

import json
from typing import ClassVar

import numpy as np
import pytest
from typer.testing import CliRunner

from pcrgn import agents
from pcrgn.agents.base import Agent
from pcrgn.bench.results import aggregate
from pcrgn.cli import app
from pcrgn.runner.evaluate import evaluate
from pcrgn.runner.run import EvalConfig, run_episode
from pcrgn.sim.world import World

VOLATILE = ("compute_s", "wall_s")


class CrashingAgent(Agent):
    name = "crashing"

    def run(self, client) -> None:
        client.look(0.3, 0.3)
        raise RuntimeError("perception exploded")


@pytest.fixture()
def crashing_agent(monkeypatch):
    monkeypatch.setitem(agents.AGENTS, "crashing", CrashingAgent)


def stable(result: dict) -> dict:
    return {k: v for k, v in result.items() if k not in VOLATILE}


@pytest.mark.slow
@pytest.mark.parametrize("agent", ["oracle", "baseline"])
def test_same_seeds_give_the_same_episode_and_score_on_the_sim_clock(world: World, agent: str) -> None:
    config = EvalConfig(agent, "easy", clock="sim", robot="free-hand")
    first = run_episode(config, 0, 1, world)
    second = run_episode(config, 0, 1, World(world.config))
    assert stable(first) == stable(second)
    assert first["scene_seed"] == 0 and first["episode_seed"] == 1


def test_oracle_beats_baseline_and_scores_near_the_ceiling(world: World) -> None:
    oracle = run_episode(EvalConfig("oracle", "easy", clock="sim", robot="free-hand"), 0, 2, world)
    baseline = run_episode(EvalConfig("baseline", "easy", clock="sim", robot="free-hand"), 0, 2, world)
    assert oracle["privileged"] and not baseline["privileged"]
    assert oracle["state"] == "FINISHED" and oracle["total"] > 85
    assert oracle["total"] >= baseline["total"]
    assert oracle["tracks"]["search"] == pytest.approx(100 * (1 - oracle["t_search"] / 600))


def test_baseline_without_segmentation_cannot_recognise_the_target(world: World) -> None:
    result = run_episode(EvalConfig("baseline", "normal", clock="sim", robot="free-hand"), 0, 2, world)
    assert result["grasp"] == 0.0 and result["place"] == 0.0


def test_an_agent_that_raises_is_recorded_as_failed(world: World, crashing_agent) -> None:
    result = run_episode(EvalConfig("crashing", "easy", clock="sim", robot="free-hand"), 0, 0, world)
    assert result["state"] == "FAILED" and "perception exploded" in result["failure"]
    assert "RuntimeError" in result["error"] and result["total"] == 0.0


def test_evaluation_resumes_without_redoing_finished_episodes(tmp_path, crashing_agent) -> None:
    out = tmp_path / "results.json"
    config = EvalConfig("crashing", "easy", clock="sim", robot="free-hand")
    ran = []
    evaluate(config, [(0, 0), (0, 1)], out, on_episode=ran.append)
    assert len(ran) == 2
    ran.clear()
    result = evaluate(config, [(0, 0), (0, 1), (0, 2)], out, on_episode=ran.append)
    assert [(e["scene_seed"], e["episode_seed"]) for e in ran] == [(0, 2)]
    data = json.loads(out.read_text())
    assert data["agent"] == "crashing" and data["clock"] == "sim" and data["rules"] == "mrgnc"
    assert data["aggregate"]["n"] == 3 == len(result["episodes"])
    with pytest.raises(ValueError, match="different run"):
        evaluate(EvalConfig("crashing", "grasp", clock="sim", robot="free-hand"), [(0, 0)], out)


@pytest.mark.slow
def test_parallel_evaluation_on_ray_matches_the_serial_one(tmp_path) -> None:
    config = EvalConfig("baseline", "easy", clock="sim", robot="free-hand")
    pairs = [(0, 0), (1, 0)]
    serial = evaluate(config, pairs, tmp_path / "serial.json")
    parallel = evaluate(config, pairs, tmp_path / "ray.json", workers=2)
    key = lambda e: (e["scene_seed"], e["episode_seed"])  # noqa: E731
    assert [stable(e) for e in sorted(serial["episodes"], key=key)] == [
        stable(e) for e in sorted(parallel["episodes"], key=key)
    ]


def test_a_fresh_evaluation_replaces_the_saved_episodes(tmp_path, crashing_agent) -> None:
    out = tmp_path / "results.json"
    config = EvalConfig("crashing", "easy", clock="sim", robot="free-hand")
    evaluate(config, [(0, 0), (0, 1)], out)
    ran = []
    result = evaluate(config, [(0, 1)], out, on_episode=ran.append, fresh=True)
    assert [(e["scene_seed"], e["episode_seed"]) for e in ran] == [(0, 1)]
    assert (
        [e["episode_seed"] for e in json.loads(out.read_text())["episodes"]]
        == [1]
        == [e["episode_seed"] for e in result["episodes"]]
    )


def test_the_python_api_returns_plain_json_types(monkeypatch) -> None:
    import pcrgn
    from pcrgn.runner import evaluate as evaluate_module

    def numpy_scores(config, scene, episode) -> dict:
        """An episode record whose scores are numpy floats, as computed scores may be."""
        scores = {term: np.float64(value) for term, value in (("total", 48.16), ("search", 28.16), ("grasp", 20.0))}
        return {"scene_seed": scene, "episode_seed": episode, "state": "FAILED", "place": 0.0, **scores}

    monkeypatch.setattr(evaluate_module, "_episode_in_worker", numpy_scores)
    result = pcrgn.evaluate("oracle", seeds=[0, 1], clock="sim")

    def types(value: object) -> set[type]:
        if isinstance(value, dict):
            return {dict}.union(*(types(v) for v in value.values()))
        if isinstance(value, list):
            return {list}.union(*(types(v) for v in value))
        return {type(value)}

    assert types(result) <= {dict, list, str, int, float, bool, type(None)}
    assert repr(result["aggregate"]["mean"]) == "48.16"


def test_aggregate_by_hand() -> None:
    episodes = [
        {"total": t, "state": "FINISHED", "search": 1.0, "grasp": 2.0, "place": 3.0} for t in (10.0, 20.0, 30.0)
    ]
    result = aggregate(episodes)
    assert result["mean"] == 20.0 and result["std"] == pytest.approx(10.0) and result["n"] == 3
    assert result["ci95"] == pytest.approx(1.96 * 10.0 / 3**0.5)
    assert aggregate([])["n"] == 0


@pytest.mark.slow
def test_cli_eval_and_report_end_to_end(tmp_path) -> None:
    runner = CliRunner()
    out = tmp_path / "oracle.json"
    result = runner.invoke(
        app, ["eval", "--agent", "oracle", "--seeds", "0", "--clock", "sim", "--track", "search", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(out.read_text())
    assert data["track"] == "search" and data["episodes"][0]["total"] > 80
    report = runner.invoke(app, ["report", str(out), "--out", str(tmp_path / "report")])
    assert report.exit_code == 0, report.output
    assert (tmp_path / "report" / "scores.png").exists() and (tmp_path / "report" / "time_to_find.png").exists()
    assert list((tmp_path / "report" / "trajectories").rglob("*.png"))


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--agent", "nobody", "--seeds", "0"], "unknown agent"),
        (["--agent", "oracle", "--seeds", "0", "--track", "hard"], "'hard' is not one of easy, normal, grasp, search"),
        (["--agent", "oracle"], "exactly one of --split or --seeds"),
        (["--agent", "oracle", "--split", "dev"], "unknown split"),
        (["--agent", "oracle", "--seeds", "-3"], "non-negative"),
    ],
)
def test_cli_refuses_bad_input(tmp_path, args, message) -> None:
    result = CliRunner().invoke(app, ["eval", *args, "--out", str(tmp_path / "r.json")])
    assert result.exit_code != 0
    assert message in result.output or message in str(result.exception)


def test_a_run_refused_for_its_agent_leaves_no_output_folder(tmp_path) -> None:
    out = tmp_path / "new" / "r.json"
    result = CliRunner().invoke(app, ["eval", "--agent", "nobody", "--seeds", "0", "--out", str(out)])
    assert result.exit_code == 2 and "unknown agent 'nobody'" in result.output
    assert not out.parent.exists()


@pytest.mark.parametrize("name", sorted(agents.AGENTS))
def test_every_registered_agent_runs_an_episode(world: World, name: str) -> None:
    result = run_episode(EvalConfig(name, "easy", clock="sim", robot="free-hand"), 0, 3, world)
    assert result["error"] is None, result["error"]
    assert 0.0 <= result["total"] <= 100.0
    assert result["state"] in ("FINISHED", "FAILED") or result["failure"].startswith("the agent stopped")
    assert len(result["trajectory"]) >= 1


def test_pcrgn_finds_grasps_and_places_with_ground_truth_masks(world: World) -> None:
    result = run_episode(EvalConfig("pcrgn", "easy", clock="sim", robot="free-hand"), 0, 0, world)
    assert result["state"] == "FINISHED", result["failure"]
    assert result["grasp"] > 25 and result["t_search"] < 120
    assert not result["privileged"]


class SpyDetector:
    """The learned detector (it grasps from one view), recording what it was asked and how many
    grasps it gave."""

    calls: ClassVar[list] = []

    def detect(self, request, rng):
        from pcrgn.grasp.registry import shared_detector

        grasps, scores = shared_detector("learned").detect(request, rng)
        SpyDetector.calls.append((request, len(grasps)))
        return grasps, scores


def test_the_baseline_grasps_with_a_named_detector_and_submits_its_top_ten(world: World, monkeypatch) -> None:
    from pcrgn.agents.baseline import TOP_GRASPS
    from pcrgn.grasp import registry

    monkeypatch.setitem(registry.DETECTORS, "spy-baseline", lambda weights=None: SpyDetector())
    SpyDetector.calls = []
    result = run_episode(
        EvalConfig("baseline", "easy", clock="sim", detector="spy-baseline", robot="free-hand"), 0, 2, world
    )
    assert result["detector"] == "spy-baseline" and len(SpyDetector.calls) == 1
    request, found = SpyDetector.calls[0]
    assert len(request.target) >= 30 and request.viewpoint.shape == (4, 4)
    assert len(request.scene) and np.linalg.norm(request.scene - request.target.mean(axis=0), axis=1).max() < 0.4
    assert found > TOP_GRASPS and len(result["grasp_terms"]) == TOP_GRASPS  # its first ten of more
    assert result["stage"] != "grasp" or result["grasp"] > 0
