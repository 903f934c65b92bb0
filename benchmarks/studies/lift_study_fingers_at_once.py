"""The lift study with the fingers commanded shut at once, as the simulator closed them before
the speed limit of 2026-12-16, for the before/after comparison in BENCHMARKS.md:
`python benchmarks/studies/lift_study_fingers_at_once.py OUT.json` (the same scenes, objects and
grasps as `python -m pcrgn.grasp.lift_study --scenes 0,...,15 --grasps-per-object 8
--objects-per-scene 2`)."""

import json
import sys

from pcrgn.grasp import lift_study
from pcrgn.sim import manipulation


def close_at_once(hand: manipulation.Hand, *_args, **_kwargs) -> float:
    """The old closing: both servos' targets set to shut, then 0.6 s of squeezing."""
    for actuator in hand.actuators:
        hand.scene.data.ctrl[actuator] = 0.0
    return hand.wait(0.6)


if __name__ == "__main__":
    manipulation.Hand.close = close_at_once
    result = lift_study.lift_study(list(range(16)), grasps_per_object=8, objects_per_scene=2, seed=0)
    with open(sys.argv[1], "w") as out:
        json.dump(result, out, indent=1)
    print(lift_study.markdown(result))
