"""Which of PCRGN's own grasp candidates lift? The lift study for the grasps PCRGN actually ranks.

Each episode is run with PCRGN under physical rules up to and past its grasp; then the top
candidates of its own physical order (`physical.physical_order` on its observed cloud) are each
executed again in MuJoCo, from a reset scene with the base where PCRGN stood. Each try records
the candidate's execution tier on the observed cloud, its `physical_tiers` on the true model,
its predicted and true scores, and whether it lifted: how often the first choice lifts, and how
often a later one would have.
`python -m studies.physical_rules.pick_study --pairs 64:0,65:0 --top 8 --out out/pick_study.json`
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from pcrgn.agents.pcrgn_agent import PcrgnAgent
from pcrgn.geometry.grasp_quality import ObjectModelPoints, grasp_scores
from pcrgn.grasp.detector import observed_surface
from pcrgn.grasp.physical import execution_tiers, physical_order, physical_tiers
from pcrgn.runner.run import EvalConfig, run_episode
from pcrgn.sim.robot import ReachError, base_pose, grasps_within_reach
from pcrgn.sim.world import World


class _RecordingAgent(PcrgnAgent):
    """PCRGN, remembering where its base stood when it grasped."""

    def grasp(self, target) -> float:
        self.grasp_base = self.client.base_pose()
        return super().grasp(target)


def study_episode(world: World, scene_seed: int, episode_seed: int, top: int) -> dict | None:
    """PCRGN's episode and its top `top` candidates executed one by one; None if it never grasped."""
    agent = _RecordingAgent()
    config = EvalConfig(agent="pcrgn", track="easy", rules="physical", clock="sim", robot=world.config.robot_kind)
    record = run_episode(config, scene_seed, episode_seed, world=world, agent=agent)
    if getattr(agent, "last_grasps", None) is None or len(agent.last_grasps[1]) == 0:
        return None
    request, grasps, scores = agent.last_grasps
    x, y, yaw = agent.grasp_base
    reachable = grasps_within_reach(grasps.hand_poses(), base_pose(x, y, yaw), world.config.robot)
    observed = observed_surface(request)
    order = physical_order(grasps, scores, observed, request.support_height, reachable)[:top]
    tiers = execution_tiers(grasps[order], scores[order], observed, request.support_height, reachable[order])
    target = record["target"]["index"]
    world.reset(scene_seed, episode_seed)
    position, rotation = world.scene.object_pose(target)
    true = ObjectModelPoints.posed(*world.scene.object_models[target].surface_points(), rotation, position)
    true_tiers = physical_tiers(grasps[order], true, float(true.points[:, 2].min()))
    true_scores = grasp_scores(grasps[order], true).score
    tries = []
    for rank, k in enumerate(order):
        world.reset(scene_seed, episode_seed)
        world.move_to(x, y, yaw)
        try:
            outcome = world.execute_grasp(grasps[int(k)])
            lifted, reason = bool(outcome.lifted and outcome.object_index == target), outcome.reason
        except (ReachError, ValueError) as error:
            lifted, reason = False, f"refused: {error}"
        approach = grasps.rotations[int(k), :, 0]
        tries.append(
            {
                "rank": rank,
                "tier": int(tiers[rank]),
                "true_tier": int(true_tiers[rank]),
                "predicted": float(scores[k]),
                "true_score": float(true_scores[rank]),
                "depth": float(grasps.depths[k]),
                "width": float(grasps.widths[k]),
                "approach_from_vertical_deg": float(np.degrees(np.arccos(np.clip(-approach[2], -1.0, 1.0)))),
                "lifted": lifted,
                "scores": lifted and bool(true_scores[rank] > 0),
                "reason": reason,
            }
        )
    return {
        "scene_seed": scene_seed,
        "episode_seed": episode_seed,
        "category": record["target"]["category"],
        "episode_lift": record["lift"],
        "episode_grasp_score": record["grasp_terms"][0]["score"] if record["grasp_terms"] else None,
        "episode_total": record["total"],
        "tries": tries,
    }


def summarise(records: list[dict]) -> dict:
    """How often the first try lifts and scores, how often any of the tries does, and by rank."""
    ranks = max((len(r["tries"]) for r in records), default=0)
    by_rank = []
    for rank in range(ranks):
        at = [r["tries"][rank]["scores"] for r in records if len(r["tries"]) > rank]
        by_rank.append({"rank": rank, "n": len(at), "lift_and_score": int(sum(at))})
    return {
        "episodes": len(records),
        "first_lifts_and_scores": int(sum(r["tries"][0]["scores"] for r in records if r["tries"])),
        "some_try_lifts_and_scores": int(sum(any(t["scores"] for t in r["tries"]) for r in records)),
        "by_rank": by_rank,
    }


def pick_study(pairs: list[tuple[int, int]], top: int, world: World | None = None) -> dict:
    """`study_episode` for each (scene, episode) pair, with the summary; a line printed per episode."""
    world = world or World()
    records = []
    for scene_seed, episode_seed in pairs:
        record = study_episode(world, scene_seed, episode_seed, top)
        if record is not None:
            records.append(record)
            first = record["tries"][0]
            print(
                f"{scene_seed}:{episode_seed} {record['category']}: first try lifts {first['lifted']}, "
                f"{sum(t['scores'] for t in record['tries'])} of {len(record['tries'])} lift and score",
                flush=True,
            )
    return {
        "config": {"pairs": [list(p) for p in pairs], "top": top},
        "records": records,
        "summary": summarise(records),
    }


def _pairs(text: str) -> list[tuple[int, int]]:
    try:
        return [(int(a), int(b)) for a, b in (item.split(":") for item in text.split(","))]
    except ValueError:
        raise SystemExit(f"--pairs wants SCENE:EPISODE,..., got {text!r}") from None


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", default="64:0,65:0", help="SCENE:EPISODE,... (choose on train or val houses)")
    parser.add_argument("--top", type=int, default=8, help="candidates executed per episode")
    parser.add_argument("--out", type=Path, default=Path("out/pick_study.json"))
    args = parser.parse_args(argv)
    if args.top < 1:
        raise SystemExit("--top must be at least 1")
    result = pick_study(_pairs(args.pairs), args.top)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    print(json.dumps(result["summary"], indent=1))


if __name__ == "__main__":
    main()
