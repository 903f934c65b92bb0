"""The IK study on a tiny run: every set and solver is measured, and the JSON holds the table's figures."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pcrgn.sim.arm.collision import CollisionChecker
from pcrgn.sim.arm.kinematics import ArmConfig
from studies.arm_ik.ik_study import SETS, above_table, main, sample_poses


def test_table_poses_lie_over_the_table_and_every_solve_starts_collision_free() -> None:
    config = ArmConfig()
    world, poses = sample_poses("table", 3, seed=1, config=config)
    assert len(poses) == 3 and all(above_table(pose) for pose in poses)
    assert not CollisionChecker(world.model, world.data, world.qpos_index).in_collision(config.rest)


@pytest.mark.study
def test_a_tiny_run_measures_every_set_and_solver(tmp_path, capsys) -> None:
    out = tmp_path / "ik_study.json"
    main(["--poses", "3", "--seed", "2", "--out", str(out)])
    record = json.loads(out.read_text())
    assert set(record["results"]) == set(SETS)
    for by_method in record["results"].values():
        assert set(by_method) == {"mink", "dls"}
        for figures in by_method.values():
            assert figures["poses"] == 3 and 0.0 <= figures["success_rate"] <= 1.0
            assert figures["median_ms"] <= figures["p95_ms"] and figures["median_cpu_ms"] <= figures["p95_cpu_ms"]
            assert np.isfinite(figures["mean_iterations"]) and figures["first_try_share"] <= figures["success_rate"]
            assert sum(figures["failures"].values()) == round(3 * (1 - figures["success_rate"]))
    assert "| table | dls | 3 |" in capsys.readouterr().out
