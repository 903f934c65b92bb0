"""The lift study with the fingers commanded shut at once, as the simulator closed them before the
fingers' speed limit of 2026-12-16: the "before" column of the study's table.

    python -m studies.lift_study.fingers_at_once --scenes 0,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15 \\
        --grasps-per-object 8 --objects-per-scene 2 --out out/lift_study_fingers_at_once.json

It takes the lift study's options and runs the same scenes, objects and grasps, only the closing differs.
"""

from __future__ import annotations

import contextlib
import functools
import math
from collections.abc import Iterator

from pcrgn.sim import manipulation
from studies.lift_study import lift_study

SQUEEZE_SECONDS = 0.6
"""How long the old closing stepped physics after commanding the fingers shut."""


@contextlib.contextmanager
def fingers_shut_at_once() -> Iterator[None]:
    """Within it, `Hand.close` closes as it did before the speed limit: the fingers' targets shut at
    once (an infinite `speed`), then `SQUEEZE_SECONDS` of squeezing. The simulator has no option for
    this, so the study sets the two keywords of `Hand.close` for every call, and restores it after."""
    close = manipulation.Hand.close
    manipulation.Hand.close = functools.partialmethod(close, speed=math.inf, settle=SQUEEZE_SECONDS)
    try:
        yield
    finally:
        manipulation.Hand.close = close


def main(argv: list[str] | None = None) -> None:
    with fingers_shut_at_once():
        lift_study.main(argv)


if __name__ == "__main__":
    main()
