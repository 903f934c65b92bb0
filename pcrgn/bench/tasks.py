"""Tasks: "Go to the {A}, pick the {B} and place in {C}", drawn from (scene seed, episode seed).

The target B is an object whose category is unique in its room A (other rooms may hold
distractors of the same category); C is another room with a table. The robot's start pose is
drawn by the simulator from the same episode seed.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from pcrgn.sim.house import HouseSpec

TASK_STREAM = 0x7A5C


@dataclass(frozen=True)
class Task:
    """What the agent is told."""

    scene_seed: int
    episode_seed: int
    target_room: str
    target_category: str
    goal_room: str

    @property
    def instruction(self) -> str:
        room, target, goal = (
            name.replace("_", " ") for name in (self.target_room, self.target_category, self.goal_room)
        )
        return f"Go to the {room}, pick the {target} and place in {goal}"


def make_task(house: HouseSpec, episode_seed: int) -> tuple[Task, int]:
    """The task of `episode_seed` in `house`, and the target's object index (server side only)."""
    rng = np.random.default_rng([house.seed, episode_seed, TASK_STREAM])
    counts = Counter((o.room, o.category) for o in house.objects)
    candidates = [i for i, o in enumerate(house.objects) if counts[(o.room, o.category)] == 1]
    if not candidates:
        raise ValueError(f"house {house.seed} has no object unique in its room")
    target = candidates[int(rng.integers(len(candidates)))]
    room = house.objects[target].room
    with_table = sorted({p.room for p in house.furniture if p.category == "table" and p.room != room})
    goal = with_table[int(rng.integers(len(with_table)))]
    return Task(house.seed, episode_seed, room, house.objects[target].category, goal), target
