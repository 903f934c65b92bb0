"""The MRGNC scoring rules (docs/rules.md), as pure functions of what happened in an episode.

Search: `(1 - T_search/600) * alpha` when arrival is declared within 1.5 m (3-D, base origin
on the floor to the target's centre); alpha 40 (easy, normal) or 100 (search track).
Grasp: the mean per-grasp score over at most 10 submitted grasps (0..50), see
`pcrgn.geometry.grasp_quality`. Place: `(1 - T_place/600) * 10` within 1.5 m (2-D) of a table
of the goal room, T_place from grasp success to the request. A time term never goes below 0.
"""

from __future__ import annotations

from dataclasses import dataclass

RULES_VERSION = "mrgnc-2023+pcrgn-3"
"""The scoring's version, recorded in every results file: the challenge's rules (MRGNC 2023,
docs/rules.md) and this project's revision of their metric and rules, the third (2026-12-16:
the physical rules' fingers close at a bounded speed; docs/history.md, "Rules and metric").
Bump the revision with any change that scores the same episode differently: a run resumes a
file only under the rules it was started with."""

TRACKS = ("easy", "normal", "grasp", "search")
RULES = ("mrgnc", "physical")
CLOCKS = ("realtime", "sim")

SEGMENTATION_BY_TRACK = {"easy": True, "grasp": True, "normal": False, "search": False}
"""Whether ground-truth segmentation is allowed by default: MRGNC's easy channel scored the easy
and grasp tracks, its normal channel the normal and search tracks."""


@dataclass(frozen=True)
class Rules:
    """The rule set of an episode."""

    name: str = "mrgnc"
    """'mrgnc': the challenge's analytic rules. 'physical': the first submitted grasp must also
    lift the object in the simulator, and placement puts the held object down for real."""
    time_budget: float = 600.0
    """Seconds; the time terms reach 0 here."""
    kill_time: float = 700.0
    """Seconds; any request after this ends the episode."""
    search_radius: float = 1.5
    """Arrival: 3-D distance from the base origin to the target centre (m)."""
    place_radius: float = 1.5
    """Placement: 2-D distance from the base to a goal-room table's rectangle (m)."""
    max_grasps: int = 10
    """Only the first this many submitted grasps count."""
    search_alpha: float = 40.0
    place_alpha: float = 10.0

    def __post_init__(self) -> None:
        if self.name not in RULES:
            raise ValueError(f"unknown rules {self.name!r}; known: {', '.join(RULES)}")
        if not 0 < self.time_budget < self.kill_time:
            raise ValueError(f"need 0 < time_budget < kill_time, got {self.time_budget}, {self.kill_time}")

    @property
    def physical(self) -> bool:
        return self.name == "physical"


def time_fraction(seconds: float, budget: float) -> float:
    """`1 - seconds/budget`, clamped to [0, 1]."""
    return min(1.0, max(0.0, 1.0 - seconds / budget))


def search_score(t_search: float | None, rules: Rules, alpha: float | None = None) -> float:
    """The search term: 0 when arrival failed (`t_search` None)."""
    if t_search is None:
        return 0.0
    return time_fraction(t_search, rules.time_budget) * (rules.search_alpha if alpha is None else alpha)


def place_score(t_place: float | None, rules: Rules) -> float:
    """The placement term: 0 when placement failed (`t_place` None)."""
    if t_place is None:
        return 0.0
    return time_fraction(t_place, rules.time_budget) * rules.place_alpha


def track_scores(t_search: float | None, grasp: float, t_place: float | None, rules: Rules) -> dict[str, float]:
    """Every track's total from one episode's outcome."""
    search, place = search_score(t_search, rules), place_score(t_place, rules)
    three = search + grasp + place
    return {
        "easy": three,
        "normal": three,
        "grasp": 2.0 * grasp,
        "search": search_score(t_search, rules, alpha=100.0),
    }


def check_choice(value: str, known: tuple[str, ...], what: str) -> str:
    if value not in known:
        raise ValueError(f"unknown {what} {value!r}; known: {', '.join(known)}")
    return value
