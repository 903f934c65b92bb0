"""The simulated clock: every robot action advances it by a documented, deterministic cost."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class MotionTimes:
    """How long the robot takes for each kind of action (the `sim` clock's constants)."""

    base_speed: float = 0.5
    """Driving along the planned path (m/s)."""
    base_turn_rate: float = 1.0
    """Turning on the spot (rad/s)."""
    head_rate: float = 1.5
    """Head pan and tilt, moved together (rad/s)."""
    hand_speed: float = 0.3
    """Hand translation along a straight line (m/s)."""
    hand_turn_rate: float = 1.5
    """Hand rotation (rad/s); the slower of translation and rotation sets a hand move's time."""
    capture: float = 0.1
    """Capturing one RGB-D frame from one camera (s)."""
    grasp_close: float = 1.0
    """Closing the gripper on an object (s)."""
    place: float = 3.0
    """Putting a held object down on a table in reach (s)."""

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not value > 0:
                raise ValueError(f"MotionTimes.{name} must be positive, got {value}")


@dataclass
class SimClock:
    """Simulated seconds since the episode began, with a log of what spent them."""

    now: float = 0.0
    log: list[tuple[str, float]] = field(default_factory=list)

    def advance(self, seconds: float, what: str) -> float:
        """Spend `seconds` (>= 0) on `what`; returns the new time."""
        if not seconds >= 0.0:
            raise ValueError(f"cannot advance the clock by {seconds} s ({what})")
        self.now += seconds
        self.log.append((what, seconds))
        return self.now
