"""Agent options: the fields of an agent's frozen config dataclass, set by name.

An agent with tuned constants takes them as one frozen config dataclass (`PcrgnConfig`), each
field declaring its valid values with `bounded`. `pcrgn eval --agent-option name=value` and
`pcrgn.evaluate(..., agent_options={...})` set fields by name: text is parsed by the field's type
(a number, an integer, true/false, or numbers separated by commas for a tuple, `0.0,0.8`); a
Python or JSON value (a results file holds a tuple as a list) is checked against that type.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

Config = TypeVar("Config")

BOOLEANS = {"true": True, "yes": True, "on": True, "1": True, "false": False, "no": False, "off": False, "0": False}
"""How `true` and `false` may be written (in any case)."""


@dataclass(frozen=True)
class Bounds:
    """The valid values of a numeric field, or of every item of a tuple field."""

    low: float
    high: float = math.inf
    """An infinite bound is never reached: the values are finite."""
    open_low: bool = False
    """Whether `low` itself is excluded (a distance that must be positive)."""
    unit: str = ""
    """Named after the range in an error: m, rad, s."""

    def __contains__(self, value: float) -> bool:
        above = value > self.low if self.open_low else value >= self.low
        below = value < self.high if math.isinf(self.high) else value <= self.high
        return above and below  # NaN is neither

    def __str__(self) -> str:
        left = "(" if self.open_low else "["
        right = ")" if math.isinf(self.high) else "]"
        return f"{left}{self.low:g}, {self.high:g}{right}" + (f" {self.unit}" if self.unit else "")


def bounded(default: object, low: float, high: float = math.inf, *, open_low: bool = False, unit: str = "") -> Any:
    """A dataclass field with its default and its `Bounds`, which `check_fields` enforces."""
    return dataclasses.field(default=default, metadata={"bounds": Bounds(low, high, open_low, unit)})


def _field_types(config_class: type) -> dict[str, object]:
    """Each field's name and its resolved type (`float`, `int`, `bool`, `tuple[float, ...]`)."""
    hints = typing.get_type_hints(config_class)
    return {item.name: hints[item.name] for item in dataclasses.fields(config_class)}


def _scalar(name: str, kind: type, value: object) -> object:
    """`value` as a `kind` (float, int or bool): text is parsed, a Python value must be of that kind."""
    if kind is bool:
        if isinstance(value, str) and value.strip().lower() in BOOLEANS:
            return BOOLEANS[value.strip().lower()]
        if isinstance(value, bool):
            return value
        raise ValueError(f"agent option {name}: {value!r} is not true or false")
    expected = "an integer" if kind is int else "a number"
    if isinstance(value, str):
        try:
            return kind(value)
        except ValueError:
            raise ValueError(f"agent option {name}: {value!r} is not {expected}") from None
    abstract = numbers.Integral if kind is int else numbers.Real
    if isinstance(value, bool) or not isinstance(value, abstract):
        raise ValueError(f"agent option {name}: {value!r} is not {expected}")
    return kind(value)


def parse_value(name: str, kind: object, value: object) -> object:
    """`value` of field `name` as its type `kind`; ValueError (one line) naming the field otherwise."""
    if typing.get_origin(kind) is not tuple:
        return _scalar(name, kind, value)
    items = value.split(",") if isinstance(value, str) else value
    if not isinstance(items, list | tuple) or not items:
        raise ValueError(f"agent option {name}: {value!r} is not one or more numbers separated by commas (0.0,0.8)")
    return tuple(_scalar(name, typing.get_args(kind)[0], item) for item in items)


def check_fields(config: object) -> None:
    """ValueError naming the first field of `config` whose value is not of its type or not within
    its bounds (every item, for a tuple); for a config's `__post_init__`."""
    types = _field_types(type(config))
    for item in dataclasses.fields(config):
        value = getattr(config, item.name)
        parse_value(item.name, types[item.name], value)
        bounds = item.metadata.get("bounds")
        for number in value if isinstance(value, tuple) else (value,):
            if bounds is not None and number not in bounds:
                raise ValueError(f"agent option {item.name} must lie in {bounds}, got {number!r}")


def configured(default: Config, options: Mapping[str, object]) -> Config:
    """`default` with the fields that `options` names set to their values (text or Python);
    ValueError (one line) for an unknown name, which lists the known ones, or a bad value."""
    types = _field_types(type(default))
    for name in options:
        if name not in types:
            raise ValueError(f"no agent option {name!r}; the options are: {', '.join(types)}")
    return dataclasses.replace(default, **{name: parse_value(name, types[name], v) for name, v in options.items()})


def recorded(config: object, names: list[str] | tuple[str, ...]) -> dict[str, object]:
    """The named fields of `config` as JSON holds them (a tuple as a list), sorted by name: what a
    results file records and compares on resume."""
    values = {name: getattr(config, name) for name in sorted(names)}
    return {name: list(value) if isinstance(value, tuple) else value for name, value in values.items()}
