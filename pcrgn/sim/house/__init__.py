"""The house generator: `house(seed)` gives a deterministic HouseSpec (rooms, furniture, objects)."""

from pcrgn.sim.house.generate import house
from pcrgn.sim.house.spec import HouseSpec, ROOM_TYPES

__all__ = ["house", "HouseSpec", "ROOM_TYPES"]
