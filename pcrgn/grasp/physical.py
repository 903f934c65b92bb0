"""Which analytically good grasps also hold in physics.

The metric (graspnetAPI's convention) tests the jaw contacts on the fingertip line and ignores
the support surface. The lift study (`studies/lift_study/`) found the two causes of most
physical failures among high-scoring grasps: fingers or palm meeting the table, and contacts
only at the very fingertips that squeeze the object out. A grasp that stays force-closure a
little inside the fingers, and clears the support, lifts far more often.
"""

from __future__ import annotations

import numpy as np

from pcrgn.geometry.grasp_quality import ObjectModelPoints, force_closure_coefficient
from pcrgn.geometry.grasps import GraspSet
from pcrgn.geometry.gripper import clear_of_plane

INSET = 0.015
"""How far behind the fingertips (m) the contacts are tested again."""
INSET_MU = 1.0
"""The friction coefficient the inset contacts must hold at."""


def inset_force_closure(grasps: GraspSet, model: ObjectModelPoints, inset: float = INSET) -> np.ndarray:
    """(N,) S_fc of each grasp with its contact line moved `inset` back along the approach."""
    shifted = GraspSet.from_poses(
        grasps.rotations,
        grasps.translations - inset * grasps.rotations[:, :, 0],
        grasps.widths,
        grasps.depths,
        heights=grasps.heights,
    )
    return force_closure_coefficient(shifted, model)


DEEP = 0.03
"""Grasps at least this deep (m) hold far more often: in the first lift study (before the
fingers' speed limit) every failure of a grasp that cleared the support and held inside the
fingers was 1-2 cm deep (4 of 23; 0 of 37 at 3 cm or more), and so were the val split's
top-down mug and can that PCRGN dropped."""


def physical_tiers(grasps: GraspSet, model: ObjectModelPoints, support_height: float) -> np.ndarray:
    """(N,) preference tier, lower is better: 0 = clears the support, holds inside the fingers and
    is at least DEEP; 1 = clears the support and holds inside the fingers; 2 = clears the support
    and is DEEP; 3 = clears the support; 4 = the rest."""
    clear = clear_of_plane(grasps, support_height)
    inside = inset_force_closure(grasps, model) <= INSET_MU
    deep = grasps.depths >= DEEP - 1e-9
    return np.select([clear & inside & deep, clear & inside, clear & deep, clear], [0, 1, 2, 3], default=4)


def execution_tiers(
    grasps: GraspSet, scores: np.ndarray, model: ObjectModelPoints, support_height: float, reachable: np.ndarray
) -> np.ndarray:
    """(N,) the tier a grasp is executed by, lower is better: `physical_tiers`, plus 10 out of the
    arm's reach (`reachable` False), plus 20 predicted to score 0 (`scores` <= 0), since a lift
    earns nothing when the grasp scores 0."""
    tiers = physical_tiers(grasps, model, support_height) + 10 * ~np.asarray(reachable, dtype=bool)
    return tiers + 20 * (np.asarray(scores) <= 0)


def physical_order(
    grasps: GraspSet, scores: np.ndarray, model: ObjectModelPoints, support_height: float, reachable: np.ndarray
) -> np.ndarray:
    """Indices of `grasps`, best first, for the one grasp that is executed: by `execution_tiers`,
    then by predicted score."""
    tiers = execution_tiers(grasps, scores, model, support_height, reachable)
    return np.lexsort((-np.asarray(scores), tiers))
