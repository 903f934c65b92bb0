"""Where objects tend to be: per category, weights over room types and over support furniture.

These are the generator's ground truth. An agent must not read them: PCRGN's search priors
are estimated from the training scenes by its own script.
"""

from __future__ import annotations

FOOD = ("crackers_box", "sugar_box", "can", "mustard_bottle", "spam_tin")
FRUIT = ("banana", "strawberry", "apple", "lemon", "peach", "pear", "orange", "plum")
KITCHENWARE = ("bowl", "mug")
TOOLS = ("drill", "scissors", "screwdriver")
PLAYTHINGS = ("ball", "toy")

_ROOM_WEIGHTS = {
    FOOD: {"kitchen": 0.6, "parlor": 0.15, "living_room": 0.15, "bedroom": 0.1},
    FRUIT: {"kitchen": 0.55, "parlor": 0.2, "living_room": 0.15, "bedroom": 0.1},
    KITCHENWARE: {"kitchen": 0.5, "parlor": 0.2, "living_room": 0.2, "bedroom": 0.1},
    TOOLS: {"living_room": 0.35, "parlor": 0.3, "bedroom": 0.2, "kitchen": 0.15},
    PLAYTHINGS: {"bedroom": 0.4, "living_room": 0.35, "parlor": 0.15, "kitchen": 0.1},
}

_FURNITURE_WEIGHTS = {
    FOOD: {"bar_counter": 0.4, "table": 0.4, "shelf": 0.1, "cabinet": 0.1},
    FRUIT: {"table": 0.5, "bar_counter": 0.35, "cabinet": 0.1, "shelf": 0.05},
    KITCHENWARE: {"table": 0.45, "bar_counter": 0.35, "shelf": 0.1, "cabinet": 0.1},
    TOOLS: {"table": 0.45, "cabinet": 0.25, "shelf": 0.25, "bar_counter": 0.05},
    PLAYTHINGS: {"table": 0.3, "bed": 0.2, "sofa": 0.2, "shelf": 0.15, "cabinet": 0.15},
}


def _by_category(groups: dict[tuple[str, ...], dict[str, float]]) -> dict[str, dict[str, float]]:
    return {category: weights for group, weights in groups.items() for category in group}


ROOM_PRIOR: dict[str, dict[str, float]] = _by_category(_ROOM_WEIGHTS)
"""category -> room type -> weight."""

FURNITURE_PRIOR: dict[str, dict[str, float]] = _by_category(_FURNITURE_WEIGHTS)
"""category -> support furniture category -> weight (others get FALLBACK_WEIGHT)."""

FALLBACK_WEIGHT = 0.02
"""Weight of a support surface the category is not usually found on: rare, but it happens."""
