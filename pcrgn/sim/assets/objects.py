"""The 20 graspable YCB-like object categories as seeded unions of convex parts.

``make_object(category, seed)`` builds an ``ObjectModel`` in its canonical rest pose
(z up, statically stable, origin at the bounding-box centre).  Every part is convex, so
the mesh MuJoCo collides, the mesh rendered and the surface the grasp scorer samples
(``ObjectModel.surface_points``) are one and the same shape.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import ConvexHull

from .shapes import (
    RGBA,
    ConvexPart,
    annular_wedges,
    box,
    hull_part,
    lathe,
    loft,
    mesh_centroid,
    mesh_volume,
    prism,
    rect_section,
    ring,
    rot_y,
    rot_z,
    rounded_rect,
    sample_union_surface,
    section,
    transformed,
)

CATEGORIES = (
    "crackers_box",
    "sugar_box",
    "can",
    "mustard_bottle",
    "spam_tin",
    "banana",
    "bowl",
    "mug",
    "drill",
    "scissors",
    "strawberry",
    "apple",
    "lemon",
    "peach",
    "pear",
    "orange",
    "plum",
    "screwdriver",
    "ball",
    "toy",
)

GRASP_PART_PREFIXES = ("handle", "rim")  # parts a gripper may pinch instead of the whole body
Named = list[tuple[str, ConvexPart]]
Builder = Callable[[np.random.Generator, float], Named]


@dataclass(frozen=True, eq=False)
class ObjectModel:
    """A rigid object: convex parts in the object frame (bbox centre origin, z up)."""

    category: str
    seed: int
    parts: tuple[ConvexPart, ...]
    mass: float  # kg
    part_names: tuple[str, ...] = ()
    _surface_cache: dict = field(default_factory=dict, init=False, repr=False)

    @property
    def extents(self) -> np.ndarray:
        """(3,) axis-aligned bounding-box size in the object frame."""
        v = np.vstack([p.vertices for p in self.parts])
        return v.max(axis=0) - v.min(axis=0)

    @property
    def bottom_z(self) -> float:
        """Lowest vertex z: the object rests on the plane z = bottom_z (= -extents[2] / 2)."""
        return float(min(p.vertices[:, 2].min() for p in self.parts))

    def surface_points(self, spacing: float = 0.001) -> tuple[np.ndarray, np.ndarray]:
        """Read-only (points (N,3), outward unit normals (N,3)) on the union's surface.

        About one point per spacing^2 of area, deterministic per (category, seed, spacing)
        and cached on the model.
        """
        key = float(spacing)
        if key not in self._surface_cache:
            rng = np.random.default_rng([zlib.crc32(self.category.encode()), self.seed, round(key * 1e9)])
            pts, nrm = sample_union_surface(self.parts, key, rng)
            pts.flags.writeable = False
            nrm.flags.writeable = False
            self._surface_cache[key] = (pts, nrm)
        return self._surface_cache[key]


def part_masses(model: ObjectModel) -> np.ndarray:
    """(P,) part masses proportional to part volume, summing to ``model.mass``."""
    vol = np.array([mesh_volume(p) for p in model.parts])
    return model.mass * vol / vol.sum()


def center_of_mass(model: ObjectModel) -> np.ndarray:
    """(3,) centre of mass assuming uniform density over the (volume-weighted) parts."""
    m = part_masses(model)
    return (m[:, None] * np.array([mesh_centroid(p) for p in model.parts])).sum(0) / m.sum()


def _min_width_2d(xy: np.ndarray) -> float:
    """Smallest caliper width of a planar point set (rotating calipers on its hull)."""
    hull = ConvexHull(xy)
    return float((-(xy[hull.vertices] @ hull.equations[:, :2].T + hull.equations[:, 2])).max(axis=0).min())


def grasp_width(model: ObjectModel) -> float:
    """Narrowest horizontal width a parallel gripper can close on (whole body or handle/rim)."""
    widths = [_min_width_2d(np.vstack([p.vertices[:, :2] for p in model.parts]))]
    widths += [
        _min_width_2d(p.vertices[:, :2])
        for p, n in zip(model.parts, model.part_names)
        if n.startswith(GRASP_PART_PREFIXES)
    ]
    return min(widths)


# ----------------------------------------------------------------------------- helpers


def _j(rng: np.random.Generator, rel: float = 0.04) -> float:
    """Proportion jitter factor in [1 - rel, 1 + rel]."""
    return float(rng.uniform(1.0 - rel, 1.0 + rel))


def _col(rng: np.random.Generator, base: tuple[float, float, float], dev: float = 0.04) -> RGBA:
    """Base colour with a small per-instance jitter, opaque."""
    c = np.clip(np.asarray(base) + rng.uniform(-dev, dev, 3), 0.0, 1.0)
    return (float(c[0]), float(c[1]), float(c[2]), 1.0)


def _pick(rng: np.random.Generator, palette: list[tuple[float, float, float]]) -> RGBA:
    """A jittered colour chosen from a palette."""
    return _col(rng, palette[int(rng.integers(len(palette)))])


_PALETTE = [
    (0.8, 0.12, 0.12),
    (0.15, 0.35, 0.75),
    (0.15, 0.6, 0.25),
    (0.92, 0.78, 0.1),
    (0.93, 0.9, 0.85),
    (0.55, 0.2, 0.6),
    (0.95, 0.5, 0.1),
]
_SILVER = (0.75, 0.75, 0.78)
_BROWN = (0.4, 0.27, 0.12)
_LYING = rot_y(np.pi / 2)  # lathe axis z -> +x; the lathe's +x direction points down


def _named(prefix: str, parts: list[ConvexPart]) -> Named:
    """Name parts prefix_0, prefix_1, ... (or just prefix for a single part)."""
    if len(parts) == 1:
        return [(prefix, parts[0])]
    return [(f"{prefix}_{k}", p) for k, p in enumerate(parts)]


def _fruit(
    r: float, h: float, rgba: RGBA, theta_b: float = 0.35, theta_t: float = 0.35, rings: int = 7, segments: int = 24
) -> list[ConvexPart]:
    """Round fruit body: revolved half-ellipse with a small flat bottom (rests stably)."""
    th = np.linspace(theta_b, np.pi - theta_t, rings)
    return lathe(list(zip(r * np.sin(th), 0.5 * h * (1.0 - np.cos(th)))), rgba, segments)


def _stem(z0: float, length: float, r: float, rgba: RGBA) -> list[ConvexPart]:
    """Small vertical cylinder (fruit stalk) from z0 upward."""
    return lathe([(r, z0), (r, z0 + length)], rgba, 8)


# ----------------------------------------------------------------------------- builders


def _crackers_box(rng: np.random.Generator, s: float) -> Named:
    size = (0.16 * s * _j(rng), 0.06 * s * _j(rng), 0.21 * s * _j(rng))
    return [("box", box(size, _col(rng, (0.8, 0.12, 0.1))))]


def _sugar_box(rng: np.random.Generator, s: float) -> Named:
    size = (0.089 * s * _j(rng), 0.038 * s * _j(rng), 0.175 * s * _j(rng))
    return [("box", box(size, _col(rng, (0.95, 0.88, 0.35))))]


def _can(rng: np.random.Generator, s: float) -> Named:
    r, h = 0.033 * s * _j(rng), 0.101 * s * _j(rng)
    body = lathe([(0.93 * r, 0.0), (r, 0.005), (r, h - 0.007)], _col(rng, (0.78, 0.1, 0.1)))
    lid = lathe([(r, h - 0.007), (0.96 * r, h - 0.002), (0.9 * r, h)], _col(rng, _SILVER))
    return _named("body", body) + _named("lid", lid)


def _mustard_bottle(rng: np.random.Generator, s: float) -> Named:
    k, ecc = s * _j(rng), 0.6 * _j(rng)
    body = lathe(
        [(0.044 * k, 0.0), (0.047 * k, 0.01 * k), (0.047 * k, 0.11 * k), (0.038 * k, 0.135 * k), (0.02 * k, 0.15 * k)],
        _col(rng, (0.95, 0.8, 0.05)),
        scale_xy=(1.0, ecc),
    )
    cap = lathe(
        [(0.016 * k, 0.145 * k), (0.016 * k, 0.172 * k), (0.008 * k, 0.178 * k), (0.004 * k, 0.19 * k)],
        _col(rng, (0.85, 0.62, 0.05)),
        segments=16,
    )
    return _named("body", body) + _named("cap", cap)


def _spam_tin(rng: np.random.Generator, s: float) -> Named:
    w, d, h = 0.097 * s * _j(rng), 0.05 * s * _j(rng), 0.083 * s * _j(rng)
    body = prism(rounded_rect(w, d, 0.009), 0.0, h - 0.005, _col(rng, (0.15, 0.25, 0.6)))
    lid = prism(rounded_rect(w - 0.004, d - 0.004, 0.007), h - 0.005, h, _col(rng, _SILVER))
    return [("body", body), ("lid", lid)]


def _banana(rng: np.random.Generator, s: float) -> Named:
    radius, span = 0.12 * s * _j(rng), rng.uniform(1.35, 1.6)
    a_max, b_max = 0.018 * s * _j(rng), 0.017 * s * _j(rng)
    secs, frames = [], []
    for u in np.linspace(0.0, 1.0, 11):
        th = span * (u - 0.5)
        f = 0.3 + 0.7 * np.sin(np.pi * u) ** 0.5
        radial = np.array([np.sin(th), -np.cos(th), 0.0])
        c = radius * np.array([np.sin(th), -np.cos(th), 0.0]) + [0, 0, b_max * f]
        secs.append(section(c, radial, (0, 0, 1), a_max * f, b_max * f, 12, -np.pi / 2))
        frames.append((c, radial, np.array([np.cos(th), np.sin(th), 0.0])))
    yellow, tip = _col(rng, (0.95, 0.85, 0.2)), _col(rng, (0.3, 0.25, 0.1))
    body = loft(secs, [yellow] * 9 + [tip])
    c0, radial0, tangent0 = frames[0]
    rs = 0.0045 * s
    stem = loft(
        [
            section(c0 + 0.004 * tangent0, radial0, (0, 0, 1), rs, rs, 8),
            section(c0 - 0.018 * s * tangent0, radial0, (0, 0, 1), rs, rs, 8),
        ],
        [_col(rng, _BROWN)],
    )
    return _named("body", body) + _named("stem", stem)


def _bowl(rng: np.random.Generator, s: float) -> Named:
    r_top, height, r_foot = 0.08 * s * _j(rng), 0.055 * s * _j(rng), 0.045 * s * _j(rng)
    wall, floor, sectors = 0.005, 0.005, 16
    zs = [floor, floor + 0.45 * (height - floor), height]
    r_out = [r_foot + (r_top - r_foot) * ((z - floor) / (height - floor)) ** 0.6 for z in zs]
    col, phase = _pick(rng, _PALETTE), -np.pi / sectors
    low, high = annular_wedges([r - wall for r in r_out], r_out, zs, sectors, col, phase)
    bottom = prism(ring(r_foot, r_foot, 0.0, 2 * sectors, phase)[:, :2], 0.0, floor, col)
    return [("bottom", bottom)] + _named("wall", low) + _named("rim", high)


def _mug(rng: np.random.Generator, s: float) -> Named:
    r, h = 0.039 * s * _j(rng, 0.03), 0.082 * s * _j(rng)
    wall, floor, sectors, reach = 0.0045, 0.006, 16, 0.028 * s * _j(rng)
    col, phase = _pick(rng, _PALETTE), -np.pi / sectors
    walls = annular_wedges([r - wall] * 2, [r] * 2, [floor, h], sectors, col, phase)[0]
    bottom = prism(ring(r, r, 0.0, 2 * sectors, phase)[:, :2], 0.0, floor, col)
    z_lo, z_hi = 0.2 * h, 0.82 * h
    zc, half = 0.5 * (z_lo + z_hi), 0.5 * (z_hi - z_lo)
    secs = []
    for t in np.linspace(0.0, np.pi, 9):
        tangent = np.array([reach * np.cos(t), 0.0, -half * np.sin(t)])
        tangent /= np.linalg.norm(tangent)
        c = (r - wall / 2 + reach * np.sin(t), 0.0, zc + half * np.cos(t))
        secs.append(rect_section(c, (-tangent[2], 0.0, tangent[0]), (0, 1, 0), 0.004, 0.0065))
    handle = loft(secs, [col] * 8)
    return [("bottom", bottom)] + _named("wall", walls) + _named("handle", handle)


def _drill(rng: np.random.Generator, s: float) -> Named:
    """Power drill lying on its side: profile in xy, thickness along z."""
    k = s * _j(rng)
    rm, body, dark = 0.027 * k, _col(rng, (0.1, 0.5, 0.55)), _col(rng, (0.15, 0.15, 0.15))
    motor = lathe([(rm, -0.065 * k), (rm, 0.075 * k)], body)
    chuck = lathe([(0.019 * k, 0.07 * k), (0.0125 * k, 0.11 * k)], dark, 16)
    y_axis = (0.0, 0.05 * k, 0.0)
    yaw = -0.22 * _j(rng, 0.2)
    return [
        ("motor", transformed(motor[0], _LYING, y_axis)),
        ("chuck", transformed(chuck[0], _LYING, y_axis)),
        ("handle", box((0.042 * k, 0.1 * k, 0.036 * k), dark, (-0.012 * k, -0.012 * k, 0), yaw)),
        ("trigger", box((0.012 * k, 0.02 * k, 0.014 * k), _col(rng, (0.6, 0.1, 0.1)), (0.016 * k, 0.012 * k, 0.0))),
        ("battery", box((0.085 * k, 0.045 * k, 2 * rm), body, (-0.02 * k, -0.075 * k, 0))),
    ]


def _scissors(rng: np.random.Generator, s: float) -> Named:
    """Scissors lying flat, slightly open: steel blades, plastic finger rings."""
    k, steel, grip = s * _j(rng), _col(rng, _SILVER), _pick(rng, _PALETTE)
    blade = (
        np.array([[-0.012, -0.006], [0.02, -0.008], [0.1, -0.002], [0.105, 0.0], [0.02, 0.006], [-0.012, 0.006]]) * k
    )
    open_ = rng.uniform(0.04, 0.1)
    out: Named = []
    for side in (-1, 1):
        poly = blade @ rot_z(side * open_)[:2, :2].T
        out.append((f"blade_{(side + 1) // 2}", prism(poly, 0.0, 0.004 * k, steel)))
    out.append(("pivot", lathe([(0.005 * k, 0.0), (0.005 * k, 0.006 * k)], _col(rng, (0.3, 0.3, 0.32)), 12)[0]))
    cx, a_in, b_in, a_out, b_out = -0.06 * k, 0.016 * k, 0.008 * k, 0.022 * k, 0.014 * k
    ang = np.linspace(0.0, 2 * np.pi, 9)
    for side in (-1, 1):
        cy = side * 0.02 * k
        inner = np.column_stack([cx + a_in * np.cos(ang), cy + b_in * np.sin(ang)])
        outer = np.column_stack([cx + a_out * np.cos(ang), cy + b_out * np.sin(ang)])
        segs = [prism(np.vstack([inner[i : i + 2], outer[i : i + 2]]), 0.0, 0.008 * k, grip) for i in range(8)]
        out += _named(f"ring{(side + 1) // 2}", segs)
        shank = [
            [-0.004 * k, -0.004 * k],
            [-0.004 * k, 0.004 * k],
            [cx + 0.8 * a_out, cy - 0.005 * k],
            [cx + 0.8 * a_out, cy + 0.005 * k],
        ]
        out.append((f"shank{(side + 1) // 2}", prism(shank, 0.0, 0.006 * k, grip)))
    return out


def _strawberry(rng: np.random.Generator, s: float) -> Named:
    """Strawberry resting on its green calyx, tip up."""
    k = s * _j(rng)
    calyx = prism(ring(0.0195 * k, 0.0195 * k, 0.0, 10)[:, :2], 0.0, 0.003 * k, _col(rng, (0.2, 0.55, 0.15)))
    body = lathe(
        [(0.0175 * k, 0.003 * k), (0.017 * k, 0.015 * k), (0.012 * k, 0.033 * k), (0.002 * k, 0.046 * k)],
        _col(rng, (0.85, 0.1, 0.15)),
    )
    return [("calyx", calyx)] + _named("body", body)


def _apple(rng: np.random.Generator, s: float) -> Named:
    r, h = 0.037 * s * _j(rng), 0.07 * s * _j(rng)
    body = _fruit(r, h, _col(rng, (0.75, 0.1, 0.1)), theta_t=0.45)
    return _named("body", body) + _named("stem", _stem(h - 0.005, 0.015 * s, 0.0025, _col(rng, _BROWN)))


def _lemon(rng: np.random.Generator, s: float) -> Named:
    """Lemon lying on its side (axis along x) with pointed ends."""
    r, length, n = 0.027 * s * _j(rng), 0.068 * s * _j(rng), 16
    th = np.array([0.3, 0.75, 1.2, np.pi - 1.2, np.pi - 0.75, np.pi - 0.3])  # flat middle
    prof = (
        [(0.0035 * s, -0.004 * s)]
        + list(zip(r * np.sin(th), 0.5 * length * (1 - np.cos(th))))
        + [(0.0035 * s, length + 0.004 * s)]
    )
    parts = lathe(prof, _col(rng, (0.98, 0.88, 0.15)), n, phase=np.pi / n)
    return _named("body", [transformed(p, _LYING) for p in parts])


def _peach(rng: np.random.Generator, s: float) -> Named:
    return _named("body", _fruit(0.03 * s * _j(rng), 0.058 * s * _j(rng), _col(rng, (0.98, 0.6, 0.35))))


def _pear(rng: np.random.Generator, s: float) -> Named:
    k = s * _j(rng)
    prof = (
        np.array(
            [
                (0.012, 0.0),
                (0.026, 0.008),
                (0.033, 0.025),
                (0.031, 0.04),
                (0.022, 0.055),
                (0.016, 0.068),
                (0.013, 0.08),
                (0.007, 0.09),
            ]
        )
        * k
    )
    prof[:, 0] *= _j(rng)
    body = lathe(prof, _col(rng, (0.65, 0.75, 0.2)))
    return _named("body", body) + _named("stem", _stem(0.088 * k, 0.014 * s, 0.002, _col(rng, _BROWN)))


def _orange(rng: np.random.Generator, s: float) -> Named:
    return _named("body", _fruit(0.036 * s * _j(rng), 0.068 * s * _j(rng), _col(rng, (1.0, 0.55, 0.05))))


def _plum(rng: np.random.Generator, s: float) -> Named:
    return _named("body", _fruit(0.025 * s * _j(rng), 0.05 * s * _j(rng), _col(rng, (0.45, 0.1, 0.35))))


def _screwdriver(rng: np.random.Generator, s: float) -> Named:
    """Screwdriver lying along x on a flat of its hexagonal (anti-roll) handle."""
    k, rh = s * _j(rng), 0.016 * s * _j(rng)
    handle = lathe(
        [(0.7 * rh, 0.0), (rh, 0.008 * k), (rh, 0.08 * k), (0.75 * rh, 0.095 * k)],
        _pick(rng, _PALETTE),
        6,
        phase=np.pi / 6,
    )
    steel = _col(rng, _SILVER)
    shaft = lathe([(0.0035 * k, 0.09 * k), (0.0035 * k, 0.2 * k)], steel, 12)
    tip = rect_section((0, 0, 0.212 * k), (1, 0, 0), (0, 1, 0), 0.0006 * k, 0.003 * k)
    blade = loft([ring(0.0035 * k, 0.0035 * k, 0.2 * k, 12), tip], [steel])
    return [(n, transformed(p[0], _LYING)) for n, p in (("handle", handle), ("shaft", shaft), ("tip", blade))]


def _ball(rng: np.random.Generator, s: float) -> Named:
    r = 0.0335 * s * _j(rng, 0.02)
    return _named("body", _fruit(r, 2 * r, _col(rng, (0.8, 0.9, 0.2)), theta_b=0.3, theta_t=0.15, rings=9, segments=20))


def _toy(rng: np.random.Generator, s: float) -> Named:
    """Toy car: coloured body, cabin and roof light on four dark wheels."""
    k = s * _j(rng)
    length, width, height, wr, ww = 0.1 * k, 0.05 * k, 0.025 * k, 0.012 * k, 0.01 * k
    cols = [_col(rng, _PALETTE[i]) for i in rng.permutation(len(_PALETTE))[:3]]
    z0 = 0.9 * wr
    cabin_lo = [[x, y, z0 + height] for x in (-0.03 * k, 0.02 * k) for y in (-0.022 * k, 0.022 * k)]
    cabin_hi = [[x, y, z0 + height + 0.018 * k] for x in (-0.02 * k, 0.01 * k) for y in (-0.02 * k, 0.02 * k)]
    out: Named = [
        ("body", box((length, width, height), cols[0], (0, 0, z0 + height / 2))),
        ("cabin", hull_part(cabin_lo + cabin_hi, cols[1])),
        ("light", box((0.008 * k, 0.012 * k, 0.006 * k), cols[2], (-0.005 * k, 0, z0 + height + 0.021 * k))),
    ]
    wheel = lathe([(wr, -ww / 2), (wr, ww / 2)], _col(rng, (0.1, 0.1, 0.1)), 16)[0]
    wheel = transformed(wheel, np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]))
    for i, (x, y) in enumerate([(sx * 0.032 * k, sy * 0.022 * k) for sx in (-1, 1) for sy in (-1, 1)]):
        out.append((f"wheel_{i}", transformed(wheel, None, (x, y, wr))))
    return out


_REGISTRY: dict[str, tuple[Builder, float]] = {  # category -> (builder, nominal mass kg)
    "crackers_box": (_crackers_box, 0.411),
    "sugar_box": (_sugar_box, 0.514),
    "can": (_can, 0.349),
    "mustard_bottle": (_mustard_bottle, 0.603),
    "spam_tin": (_spam_tin, 0.370),
    "banana": (_banana, 0.066),
    "bowl": (_bowl, 0.147),
    "mug": (_mug, 0.118),
    "drill": (_drill, 0.895),
    "scissors": (_scissors, 0.082),
    "strawberry": (_strawberry, 0.018),
    "apple": (_apple, 0.12),
    "lemon": (_lemon, 0.06),
    "peach": (_peach, 0.10),
    "pear": (_pear, 0.12),
    "orange": (_orange, 0.14),
    "plum": (_plum, 0.03),
    "screwdriver": (_screwdriver, 0.098),
    "ball": (_ball, 0.058),
    "toy": (_toy, 0.10),
}
assert tuple(_REGISTRY) == CATEGORIES


def make_object(category: str, seed: int) -> ObjectModel:
    """Deterministic instance of ``category`` for ``seed`` (size, proportions, colour vary)."""
    if category not in _REGISTRY:
        raise ValueError(f"unknown object category {category!r}; known: {', '.join(CATEGORIES)}")
    builder, nominal_mass = _REGISTRY[category]
    rng = np.random.default_rng([CATEGORIES.index(category), seed])
    scale = float(rng.uniform(0.9, 1.1))
    names, parts = zip(*builder(rng, scale))
    verts = np.vstack([p.vertices for p in parts])
    centre = 0.5 * (verts.min(axis=0) + verts.max(axis=0))
    parts = tuple(transformed(p, None, -centre) for p in parts)
    return ObjectModel(category, seed, parts, nominal_mass * scale, tuple(names))
