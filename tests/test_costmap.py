"""Occupancy grid: rasterisation, coordinates, inflation and validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from pcrgn.sim.costmap import CostMap, Footprint, build_costmap

RES = 0.05


def test_single_box_rasterised_at_the_right_cells() -> None:
    # Box x in [1.0, 1.3], y in [2.0, 2.2]: centres 1.025..1.275 (cols 20..25), 2.025..2.175 (rows 40..43).
    cm = build_costmap((0, 0, 4, 4), [Footprint((1.15, 2.1), (0.3, 0.2))], robot_radius=0.0)
    assert cm.shape == (80, 80)
    expected = np.zeros((80, 80), dtype=bool)
    expected[40:44, 20:26] = True
    np.testing.assert_array_equal(cm.occupied, expected)
    np.testing.assert_array_equal(cm.inflated, expected)


def test_world_cell_round_trip() -> None:
    cm = build_costmap((-2.0, 1.0, 3.0, 4.0), [], resolution=0.04)
    rows, cols = np.mgrid[0 : cm.shape[0], 0 : cm.shape[1]]
    xs, ys = cm.cell_to_world(rows.ravel(), cols.ravel())
    back_rows, back_cols = cm.world_to_cell(np.stack([xs, ys], axis=1))
    np.testing.assert_array_equal(back_rows, rows.ravel())
    np.testing.assert_array_equal(back_cols, cols.ravel())
    assert cm.cell_to_world(0, 0) == pytest.approx((-1.98, 1.02))
    assert cm.world_to_cell((-2.0, 1.0)) == (0, 0)
    assert cm.world_to_cell((-1.9601, 1.0399)) == (0, 0)
    assert cm.world_to_cell((-1.96, 1.04)) == (1, 1)


def test_rotated_rectangle() -> None:
    yaw = math.radians(30)
    fp = Footprint((2.0, 2.0), (1.2, 0.4), yaw)
    cm = build_costmap((0, 0, 4, 4), [fp], robot_radius=0.0)
    rows, cols = np.nonzero(np.ones(cm.shape, dtype=bool))
    xs, ys = cm.cell_to_world(rows, cols)
    dx, dy = xs - 2.0, ys - 2.0
    lx = math.cos(yaw) * dx + math.sin(yaw) * dy
    ly = -math.sin(yaw) * dx + math.cos(yaw) * dy
    expected = ((np.abs(lx) <= 0.6) & (np.abs(ly) <= 0.2)).reshape(cm.shape)
    np.testing.assert_array_equal(cm.occupied, expected)
    assert cm.occupied.sum() == pytest.approx(1.2 * 0.4 / RES**2, rel=0.05)
    # The far corner along the long axis is covered; the same point rotated the other way is not.
    assert not cm.is_free((2.0 + 0.55 * math.cos(yaw), 2.0 + 0.55 * math.sin(yaw)))
    assert cm.is_free((2.0 + 0.55 * math.cos(yaw), 2.0 - 0.55 * math.sin(yaw)))


@pytest.mark.parametrize("radius", [0.1, 0.3, 0.45])
def test_inflation_radius_is_exact(radius: float) -> None:
    # One occupied cell centred at (2.025, 2.025), far from the map rim.
    cm = build_costmap((0, 0, 4, 4), [Footprint((2.025, 2.025), (0.01, 0.01))], robot_radius=radius)
    assert cm.occupied.sum() == 1
    rows, cols = np.mgrid[0 : cm.shape[0], 0 : cm.shape[1]]
    xs, ys = cm.cell_to_world(rows, cols)
    dist = np.hypot(xs - 2.025, ys - 2.025)
    near = dist < 1.5  # away from the map rim, which is inflated too
    assert cm.inflated[dist <= radius - 0.01].all()
    assert not cm.inflated[near & (dist >= radius + 0.06)].any()
    np.testing.assert_array_equal(cm.inflated[near], dist[near] <= radius + 1e-9)
    # Points (not just cell centres) 0.06 beyond the radius are always free.
    for angle in np.linspace(0, 2 * np.pi, 17):
        assert cm.is_free((2.025 + (radius + 0.06) * math.cos(angle), 2.025 + (radius + 0.06) * math.sin(angle)))
    # Along the axis the point r - 0.01 away falls in the cell exactly r away, which is inflated.
    assert not cm.is_free((2.025 + radius - 0.01, 2.025))


@pytest.mark.parametrize("yaw_deg", [0.0, 30.0, 45.0, 60.0, 90.0, 135.0])
@pytest.mark.parametrize("thickness", [0.1, 0.05, 0.02])
def test_thin_wall_never_leaks_diagonally(yaw_deg: float, thickness: float) -> None:
    yaw = math.radians(yaw_deg)
    cm = build_costmap((0, 0, 6, 6), [Footprint((3.0, 3.0), (12.0, thickness), yaw)], robot_radius=0.0)
    # Even 8-connected moves (the strictest test) cannot cross: the wall is a 4-connected barrier.
    labels, count = ndimage.label(~cm.occupied, structure=np.ones((3, 3)))
    assert count == 2, "the wall must split the free space in two 8-connected halves"
    # Points on opposite sides of the wall land in different components.
    normal = np.array([-math.sin(yaw), math.cos(yaw)])
    a = cm.world_to_cell(np.array([3.0, 3.0]) + 1.0 * normal)
    b = cm.world_to_cell(np.array([3.0, 3.0]) - 1.0 * normal)
    assert labels[a] and labels[b] and labels[a] != labels[b]


def test_bounds_and_outside_are_not_free() -> None:
    cm = build_costmap((0, 0, 4, 3), [], robot_radius=0.3)
    for xy in [(-0.01, 1.0), (4.0, 1.0), (2.0, 3.0), (2.0, -5.0)]:
        assert not cm.in_bounds(xy) and not cm.is_free(xy)
    assert cm.in_bounds((0.0, 0.0)) and cm.in_bounds((3.99, 2.99))
    # The robot disc must stay inside the house, so the rim of the map is inflated too.
    assert not cm.is_free((0.2, 1.5)) and not cm.is_free((3.8, 1.5))
    assert cm.is_free((0.35, 1.5)) and cm.is_free((2.0, 1.5))


def test_clearance() -> None:
    cm = build_costmap((0, 0, 4, 4), [Footprint((1.0, 2.0), (0.1, 4.0))], robot_radius=0.2)
    # Occupied columns have centres 0.975 and 1.025.
    assert cm.clearance((1.0, 2.0)) == 0.0
    assert cm.clearance((2.025, 2.0)) == pytest.approx(1.0)
    assert cm.clearance((0.125, 1.0)) == pytest.approx(0.85)
    assert cm.clearance((-1.0, 1.0)) == 0.0
    assert build_costmap((0, 0, 1, 1), []).clearance((0.5, 0.5)) == math.inf


@pytest.mark.parametrize(
    "call,message",
    [
        (lambda: build_costmap((0, 0, 4, 4), [], resolution=0.1), "resolution"),
        (lambda: build_costmap((0, 0, 4, 4), [], resolution=0.0), "resolution"),
        (lambda: build_costmap((0, 0, 4, 4), [], resolution=float("nan")), "resolution"),
        (lambda: build_costmap((0, 0, float("inf"), 4), []), "bounds"),
        (lambda: build_costmap((4, 0, 0, 4), []), "xmax > xmin"),
        (lambda: build_costmap((0, 0, 4), []), "bounds"),
        (lambda: build_costmap((0, 0, 4, 4), [], robot_radius=-0.1), "robot_radius"),
        (lambda: build_costmap((0, 0, 4, 4), [((1, 1), (1, 1))]), "Footprint"),
        (lambda: Footprint((1.0, 1.0), (0.0, 1.0)), "size"),
        (lambda: Footprint((1.0, float("nan")), (1.0, 1.0)), "center"),
        (lambda: Footprint((1.0, 1.0), (1.0, 1.0), float("inf")), "yaw"),
        (lambda: build_costmap((0, 0, 4, 4), []).is_free((float("nan"), 1.0)), "finite"),
        (lambda: CostMap(np.zeros((2, 2), bool), np.zeros((2, 3), bool), 0.05, (0, 0), 0.3), "shapes"),
    ],
)
def test_validation(call, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        call()
