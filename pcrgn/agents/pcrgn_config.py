"""PCRGN's tuned constants, in one frozen config: `pcrgn eval --agent-option name=value` sets a field.

The defaults are the values PCRGN's results in BENCHMARKS.md were run with; those of where it
looks and stops come from `search.viewpoints`, which the data collectors share. Each field's bounds
are what the robot and the rules allow (the head's pan and tilt range, the search radius, the
clock), so that a bad value fails before any episode with its field and range named.
"""

from __future__ import annotations

from dataclasses import dataclass

from pcrgn.agents.options import bounded, check_fields
from pcrgn.bench.rules import Rules
from pcrgn.search import viewpoints
from pcrgn.sim.robot import RobotConfig

_ROBOT, _RULES = RobotConfig(), Rules()
_PAN, _TILT = _ROBOT.pan_limit, _ROBOT.tilt_range


@dataclass(frozen=True)
class PcrgnConfig:
    """Where PCRGN looks, where it stops, and how it confirms what it saw from afar."""

    room_pans: tuple[float, ...] = bounded(viewpoints.ROOM_PANS, -_PAN, _PAN, unit="rad")
    """Head pans of a look around a room, in order."""
    furniture_pans: tuple[float, ...] = bounded(viewpoints.FURNITURE_PANS, -_PAN, _PAN, unit="rad")
    """Head pans of a look at furniture that the search drove to."""
    room_tilt: float = bounded(viewpoints.ROOM_TILT, *_TILT, unit="rad")
    """Head tilt of a look around a room (positive looks down)."""
    furniture_tilt: float = bounded(viewpoints.FURNITURE_TILT, *_TILT, unit="rad")
    """Head tilt of a look at furniture."""
    arrival_margin: float = bounded(viewpoints.ARRIVAL_MARGIN, 0.0, _RULES.search_radius, unit="m")
    """How far inside the search radius the robot stops when approaching the target."""
    physical_margin: float = bounded(viewpoints.PHYSICAL_MARGIN, 0.0, _RULES.search_radius, unit="m")
    """Under physical rules, how far inside the search radius it stops, when it can (the arm must reach)."""
    arm_stand_clearance: float = bounded(0.4, 0.0, _RULES.search_radius, unit="m")
    """With the arm under physical rules, it stops this far from furniture and walls when it can: the
    folded arm reaches 0.35 m in front of the base centre, and beneath a table top it cannot rise."""
    search_reserve: float = bounded(60.0, 0.0, _RULES.kill_time, unit="s")
    """Time left on the clock at which the search stops and the best candidate seen is taken."""
    place_distance: float = bounded(1.1, 0.0, _RULES.place_radius, open_low=True, unit="m")
    """How close (2-D) to the goal table the robot stops to place; the rule allows 1.5."""
    place_tries: int = bounded(8, 1)
    """Tables tried or rooms entered at most while placing."""
    place_room_entries: int = bounded(3, 0, 4)
    """Of those, drives into the goal room at most; each picks a less open spot than the last (`_enter`)."""
    confirm_distance: float = bounded(0.15, 0.0, open_low=True, unit="m")
    """A close look confirms an object of the map when a detection of its category comes this near its cloud..."""
    confirm_score: float = bounded(0.2, 0.0, 1.0)
    """...at a score of at least this, below the map's own bar (the segmenter's 0.3): from close up, the
    true targets of val episodes scored 0.29-0.86 and the false ones 0-0.18."""
    hidden: float = bounded(0.2, 0.0, 1.0)
    """A close look that sees under this fraction of the object's map points where they fall in its frame
    (the rest lie behind something nearer) cannot tell: the far views' sighting stands."""
    sighting_radius: float = bounded(0.4, 0.0, open_low=True, unit="m")
    """The hand views' detections of the target's category this close to where they look are compared..."""
    same_sighting: float = bounded(0.08, 0.0, open_low=True, unit="m")
    """...those whose centroids lie this close together are one object..."""
    recentre: float = bounded(0.1, 0.0, unit="m")
    """...and the grasp moves to another one only if it lies this far from the first."""
    arm_views: int = bounded(3, 0, len(viewpoints.HAND_VIEWS))
    """With the arm, when fewer hand views than this could be taken, it takes them again from a second
    stand around the target and fuses both (the arm cannot reach round to the far side)..."""
    second_stand_turn: float = bounded(1.0, 0.0, 3.1416, unit="rad")
    """...at least this far round the target from the first stand, as seen from the target."""
    cluster: bool = True
    """Fuse only each detection's dominant cluster into the object map (`Perception`)."""
    seed: int = bounded(0, 0)
    """Seeds the grasp detector's sampling, with the scene and episode seeds."""

    def __post_init__(self) -> None:
        check_fields(self)


DEFAULT_CONFIG = PcrgnConfig()
"""The shipped configuration."""
