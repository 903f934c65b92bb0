"""The house generator: `house(seed)` gives a deterministic HouseSpec (rooms, furniture, objects)."""

from pcrgn.sim.house.generate import house
from pcrgn.sim.house.spec import ROOM_TYPES, HouseSpec

__all__ = ["ROOM_TYPES", "HouseSpec", "house"]
