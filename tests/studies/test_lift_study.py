"""The lift study on a tiny run: keys, counts, rates, its script repeating the run exactly; and the
old closing of its "fingers at once" run, confined to that run."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pcrgn.sim.manipulation import CLOSE_SPEED, SETTLE_SECONDS, Hand
from pcrgn.sim.world import World
from studies.lift_study.fingers_at_once import SQUEEZE_SECONDS, fingers_shut_at_once
from studies.lift_study.lift_study import BANDS, PHYSICAL_PICK, _choose, band_of, lift_study, main, markdown


def _strip(records: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "seconds"} for r in records]


def test_band_of_edges() -> None:
    assert band_of(0.0) == "0-10" and band_of(10.0) == "10-20" and band_of(50.0) == "40-50"
    assert len(BANDS) == 5


def test_objects_of_categories_not_yet_studied_come_first() -> None:
    categories = ["apple", "ball", "apple", "can", "ball"]
    for seed in range(5):
        chosen = _choose(categories, 2, {"apple"}, np.random.default_rng(seed))
        assert sorted(categories[i] for i in chosen) == ["ball", "can"]
        assert len(set(_choose(categories, 5, set(), np.random.default_rng(seed)))) == 5
    every = _choose(categories, 3, {"apple", "ball", "can"}, np.random.default_rng(0))
    assert every == [int(i) for i in np.random.default_rng(0).permutation(5)][:3]  # all studied: random order


@pytest.mark.study
def test_tiny_run_counts_rates_and_the_script_repeats_it(world: World, tmp_path) -> None:
    first = lift_study([0], grasps_per_object=2, objects_per_scene=1, seed=3, n_seeds=8, filters=("none",), world=world)
    records, a = first["records"], first["aggregate"]
    assert set(first) == {"config", "skipped_objects", "records", "aggregate"}
    assert {
        "overall",
        "by_band",
        "by_band_clear",
        "by_group",
        "by_depth",
        "best_per_filter",
        "high_score_failures",
    } <= set(a)
    assert 0 < len(records) <= 4  # two band picks, the best, the physical pick
    assert sum("band" in r["roles"] for r in records) <= 2
    for r in records:
        assert {
            "category",
            "score",
            "s_fc",
            "s_n",
            "depth",
            "width",
            "approach_from_vertical_deg",
            "clear_of_plane",
            "reach_refused",
            "lifted",
            "right_object",
            "rise",
            "reason",
        } <= set(r)
        assert 0.0 <= r["score"] <= 50.0 and 0.0 <= r["approach_from_vertical_deg"] <= 180.0
    overall = a["overall"]
    assert overall["n"] + overall["refused"] == len(records)
    for table in ("by_band", "by_band_clear", "by_group", "by_depth"):
        assert sum(v["n"] + v["refused"] for v in a[table].values()) == len(records)
        for v in a[table].values():
            assert v["rate"] is None or 0.0 <= v["rate"] <= 1.0
            assert 0 <= v["lifted"] <= v["n"]
    assert set(a["best_per_filter"]) == {"none"}
    picks = [r for r in records if PHYSICAL_PICK in r["roles"]]
    assert len(picks) <= 1 and a["physical_pick"]["all"]["n"] + a["physical_pick"]["all"]["refused"] == len(picks)
    assert all(r["score"] > 0 and r["reachable"] for r in picks)
    assert "### By score band" in markdown(first)
    out = tmp_path / "lift_study.json"
    main(
        ["--scenes", "0", "--grasps-per-object", "2", "--objects-per-scene", "1", "--seed", "3", "--n-seeds", "8"]
        + ["--filters", "none", "--out", str(out)]
    )
    again = json.loads(out.read_text())
    assert again["config"] == first["config"] and _strip(again["records"]) == _strip(records)


def test_fingers_shut_at_once_only_within_the_study(world: World) -> None:
    world.reset(0, 0)
    hand = Hand(world.scene)
    timestep = world.scene.model.opt.timestep
    with fingers_shut_at_once():
        hand.open_to(0.08)
        seconds = hand.close()
    assert seconds == pytest.approx(math.ceil(SQUEEZE_SECONDS / timestep) * timestep)
    hand.open_to(0.08)
    assert hand.close() == pytest.approx(0.08 / CLOSE_SPEED + SETTLE_SECONDS, abs=timestep)  # the speed limit again
    world.reset(0, 0)
