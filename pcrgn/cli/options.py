"""Parsers of the options several commands share: choices, the robot, seeds, splits, episode pairs,
camera sizes and agent options."""

from __future__ import annotations

from collections.abc import Callable

import typer

from pcrgn.cli.errors import bad
from pcrgn.sim.house.generate import validate_seed
from pcrgn.sim.robot import DEFAULT_ROBOT


def one_of(known: tuple[str, ...]) -> Callable[[str], str]:
    """An option callback refusing a value outside `known` (Typer names the option in the error)."""

    def check(value: str) -> str:
        if value not in known:
            raise typer.BadParameter(f"{value!r} is not one of {', '.join(known)}")
        return value

    return check


def checked(check: Callable[[str], str]) -> Callable[[str | None], str | None]:
    """An option callback running a registry's `check` (which raises ValueError), so that Typer names
    the option in the error; an option left out (None) passes."""

    def callback(value: str | None) -> str | None:
        if value is None:
            return None
        try:
            return check(value)
        except ValueError as error:
            raise typer.BadParameter(str(error)) from None

    return callback


ROBOT_HELP = (
    "moma (MOMA's lift and Kinova arm, moved through IK and planned motions) | free-hand (the floating "
    "hand of the earlier figures)."
)


def check_robot(value: str) -> str:
    """The `--robot` callback: one of the simulator's robot kinds (imported here, so that only the
    commands that run the simulator load it)."""
    from pcrgn.sim.scene import ROBOT_KINDS

    return one_of(ROBOT_KINDS)(value)


def robot_option(default: str = DEFAULT_ROBOT) -> typer.models.OptionInfo:
    """The `--robot` option of the commands that build a World (the collectors default to the free
    hand, the robot the shipped data sets were taken with)."""
    return typer.Option(default, callback=check_robot, help=ROBOT_HELP)


def parse_seeds(text: str, option: str = "--seeds") -> list[int]:
    """Comma-separated non-negative integers; at least one, each once (a repeat would quietly run once)."""
    seeds = []
    for item in (s.strip() for s in text.split(",")):
        if not item:
            continue
        try:
            seeds.append(validate_seed(int(item)))
        except ValueError:
            raise bad(option, f"{item!r} is not a seed (a non-negative integer)") from None
    if not seeds:
        raise bad(option, "lists no seed")
    repeated = sorted({seed for seed in seeds if seeds.count(seed) > 1})
    if repeated:
        raise bad(option, f"lists {', '.join(map(str, repeated))} more than once; give each seed once")
    return seeds


def scene_seeds(split: str | None, seeds: str | None) -> list[int]:
    """The scene seeds of exactly one of --split or --seeds; BadParameter otherwise."""
    from pcrgn.sim.splits import split_seeds

    if (split is None) == (seeds is None):
        raise typer.BadParameter("give exactly one of --split or --seeds")
    if seeds is not None:
        return parse_seeds(seeds)
    try:
        return split_seeds(split)
    except ValueError as error:
        raise bad("--split", str(error)) from None


def episode_pairs(split: str | None, seeds: str | None, episodes: int) -> list[tuple[int, int]]:
    """Every (scene seed, episode seed) of the run."""
    return [(scene, episode) for scene in scene_seeds(split, seeds) for episode in range(episodes)]


def parse_camera_size(text: str, option: str = "--camera") -> tuple[int, int]:
    """WxH with both sides in 16..4096 px; BadParameter otherwise."""
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise bad(option, f"{text!r} is not a size WxH such as 640x480") from None
    if not (16 <= width <= 4096 and 16 <= height <= 4096):
        raise bad(option, f"{text} is outside 16x16..4096x4096")
    return width, height


def parse_camera_inputs(text: str) -> dict[str, list[tuple[int, int]]]:
    """CAMERA=WxH[+WxH],... as {camera: [(height, width), ...]}; BadParameter otherwise."""
    inputs = {}
    for item in text.split(","):
        camera, _, sizes = item.partition("=")
        if camera.strip() not in ("head", "hand") or not sizes:
            raise bad("--camera-inputs", f"{item!r} is not CAMERA=WxH[+WxH] with CAMERA head or hand")
        inputs[camera.strip()] = [parse_camera_size(size, "--camera-inputs")[::-1] for size in sizes.split("+")]
    return inputs


AGENT_OPTION_HELP = (
    "NAME=VALUE: set a field of the agent's config (repeatable), e.g. place_tries=4 or room_pans=0.0,0.8; "
    "PCRGN's are the fields of pcrgn.agents.pcrgn_config.PcrgnConfig."
)


def agent_options(agent: str, texts: list[str] | None) -> dict[str, object]:
    """`--agent-option NAME=VALUE` (repeatable) checked against the agent's config, as the results
    file records them; BadParameter naming the option otherwise."""
    from pcrgn.agents import accepts, recorded_options

    options: dict[str, str] = {}
    for text in texts or []:
        name, equals, value = (part.strip() for part in text.partition("="))
        if not equals or not name:
            raise bad("--agent-option", f"{text!r} is not NAME=VALUE (e.g. place_tries=4)")
        if name in options:
            raise bad("--agent-option", f"{name} is given twice")
        options[name] = value
    if not options:
        return {}
    try:
        accepts(agent, "config")  # an unknown agent is --agent's error
    except ValueError as error:
        raise bad("--agent", str(error)) from None
    try:
        return recorded_options(agent, options)
    except ValueError as error:
        raise bad("--agent-option", str(error)) from None
