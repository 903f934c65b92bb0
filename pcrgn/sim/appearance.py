"""Appearance randomisation of a built scene: lights and colours, applied for a while and undone.

Used by the segmenter's data collector (train split only), so that a model does not learn one
colour per category or one lighting of the house. `randomized(scene, rng)` changes the MjModel's
light (direction, intensity, tint), the headlight, and the colour (hue, saturation, value) of
every object, furniture piece, wall and floor, then restores every changed value exactly on
exit; the benchmark never calls it, so its frames render with the house defaults. Nothing moves:
only rendering inputs change.
"""

from __future__ import annotations

import colorsys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import mujoco
import numpy as np

from pcrgn.sim.scene import Scene


def _check_range(owner: str, name: str, bounds: tuple[float, float]) -> None:
    low, high = bounds
    if not 0 <= low <= high:
        raise ValueError(f"{owner}.{name} must be (low, high) with 0 <= low <= high, got {(low, high)}")


@dataclass(frozen=True)
class ColourJitter:
    """How far one colour group (an object, a furniture piece, the walls, a floor) may move."""

    hue_sigma: float = 0.04
    """Standard deviation of a group's hue shift (hue in [0, 1))."""
    far_probability: float = 0.15
    """Chance that a group gets a hue drawn uniformly (a colour far from its default)."""
    saturation: tuple[float, float] = (0.7, 1.3)
    """Range of a group's saturation factor."""
    value: tuple[float, float] = (0.75, 1.2)
    """Range of a group's value (brightness) factor."""
    part_sigma: float = 0.02
    """Extra per-geom noise on hue, saturation and value, so the parts of a group differ a little."""

    def __post_init__(self) -> None:
        for name in ("saturation", "value"):
            _check_range("ColourJitter", name, getattr(self, name))
        if not 0 <= self.far_probability <= 1:
            raise ValueError(f"ColourJitter.far_probability must be in [0, 1], got {self.far_probability}")
        if self.hue_sigma < 0 or self.part_sigma < 0:
            raise ValueError(f"ColourJitter sigmas must be >= 0, got {self.hue_sigma}, {self.part_sigma}")


@dataclass(frozen=True)
class AppearanceConfig:
    """How far the randomisation goes; the defaults keep most colours near the house's own."""

    objects: ColourJitter = ColourJitter()
    """The graspable objects' colours."""
    surroundings: ColourJitter = ColourJitter()
    """Furniture, walls and floors."""
    light: tuple[float, float] = (0.55, 1.5)
    """Range of the factor on the directional light's diffuse intensity."""
    headlight: tuple[float, float] = (0.6, 1.4)
    """Range of the factor on the headlight's ambient and diffuse intensities."""
    tint: float = 0.08
    """Largest per-channel change of the light colours (a warm or cool cast)."""
    min_down: float = 0.35
    """The light's direction keeps at least this downward component (unit vector's -z)."""

    def __post_init__(self) -> None:
        for name in ("light", "headlight"):
            _check_range("AppearanceConfig", name, getattr(self, name))
        if not 0 < self.min_down <= 1:
            raise ValueError(f"AppearanceConfig.min_down must be in (0, 1], got {self.min_down}")


APPEARANCES: dict[str, AppearanceConfig] = {
    "wide": AppearanceConfig(),
    "mild": AppearanceConfig(objects=ColourJitter(0.008, 0.03, (0.9, 1.1), (0.85, 1.15), 0.01)),
}
"""Named randomisations for the collector. "wide" moves every colour group alike, so that no
category keeps one colour; "mild" moves the objects' colours much less (hue sigma 0.008 instead of
0.04, a far hue 3% of the time), because some categories differ mainly in colour: the ball and the
lemon are 0.04 apart in hue, the peach and the orange mostly in saturation (0.64 against 0.95)."""


def colour_groups(scene: Scene) -> dict[str, np.ndarray]:
    """Geom ids that share one colour change: each object, each furniture piece, all walls
    together, each room's floor; robot geoms are in none (the robot looks as it does). Objects'
    groups are named after their instances (`object_groups`)."""
    model, house = scene.model, scene.house
    groups: dict[str, np.ndarray] = {}
    for instance in house.instances:
        geoms = np.flatnonzero(scene.geom_instance == instance.instance_id)
        if instance.kind == "wall":
            groups["walls"] = np.concatenate([groups.get("walls", np.zeros(0, dtype=int)), geoms])
        elif len(geoms):
            groups[instance.name] = geoms
    floors = [model.geom(name).id for name in ["floor"] + [f"floor_{room.name}" for room in house.rooms]]
    for geom in floors:
        groups[f"geom_{geom}"] = np.array([geom])
    return groups


def object_groups(scene: Scene) -> set[str]:
    """The names of `colour_groups` that are graspable objects."""
    return {instance.name for instance in scene.house.instances if instance.kind == "object"}


def randomize(scene: Scene, rng: np.random.Generator, config: AppearanceConfig | None = None) -> None:
    """Change the scene's lights and colours in place (see `randomized` to undo it)."""
    config = config or AppearanceConfig()
    model = scene.model
    rgba = model.geom_rgba
    objects = object_groups(scene)
    for name, geoms in colour_groups(scene).items():
        jitter = config.objects if name in objects else config.surroundings
        far = rng.random() < jitter.far_probability
        hue_shift = rng.random() if far else rng.normal(0.0, jitter.hue_sigma)
        saturation = rng.uniform(*jitter.saturation)
        value = rng.uniform(*jitter.value)
        for geom in geoms:
            h, s, v = colorsys.rgb_to_hsv(*rgba[geom, :3])
            noise = rng.normal(0.0, jitter.part_sigma, 3)
            h = (h + hue_shift + noise[0]) % 1.0
            # A grey (s ~ 0) only takes a hue when the colour is sent far.
            s = np.clip(max(s, 0.25 * far) * (saturation + noise[1]), 0.0, 1.0)
            v = np.clip(v * (value + noise[2]), 0.03, 1.0)
            rgba[geom, :3] = colorsys.hsv_to_rgb(h, s, v)

    for light in range(model.nlight):
        direction = rng.normal(size=3)
        direction[2] = -abs(direction[2])
        direction /= np.linalg.norm(direction)
        if -direction[2] < config.min_down:
            horizontal = np.linalg.norm(direction[:2])
            direction[:2] *= np.sqrt(1 - config.min_down**2) / max(horizontal, 1e-9)
            direction[2] = -config.min_down
        model.light_dir[light] = direction
        tint = 1.0 + rng.uniform(-config.tint, config.tint, 3)
        model.light_diffuse[light] = np.clip(model.light_diffuse[light] * rng.uniform(*config.light) * tint, 0, 1)
    headlight = model.vis.headlight
    factor, tint = rng.uniform(*config.headlight), 1.0 + rng.uniform(-config.tint, config.tint, 3)
    headlight.ambient = np.clip(np.asarray(headlight.ambient) * factor * tint, 0, 1)
    headlight.diffuse = np.clip(np.asarray(headlight.diffuse) * factor * tint, 0, 1)
    mujoco.mj_forward(model, scene.data)  # the lights' world directions follow light_dir


@contextmanager
def randomized(scene: Scene, rng: np.random.Generator, config: AppearanceConfig | None = None) -> Iterator[None]:
    """Within the block the scene renders with randomised lights and colours; on exit (also on
    an error) every changed model value is restored bit for bit."""
    model = scene.model
    saved = (
        model.geom_rgba.copy(),
        model.light_dir.copy(),
        model.light_diffuse.copy(),
        np.array(model.vis.headlight.ambient),
        np.array(model.vis.headlight.diffuse),
    )
    try:
        randomize(scene, rng, config)
        yield
    finally:
        model.geom_rgba[:] = saved[0]
        model.light_dir[:] = saved[1]
        model.light_diffuse[:] = saved[2]
        model.vis.headlight.ambient = saved[3]
        model.vis.headlight.diffuse = saved[4]
        mujoco.mj_forward(model, scene.data)
