"""Parsing of quantities with units at the CLI edge (inside, everything is SI)."""

from __future__ import annotations

import math
import re

from .errors import ParameterError

_PRESSURE = {"": 1.0, "pa": 1.0, "kpa": 1e3, "mpa": 1e6, "bar": 1e5, "mbar": 1e2}
_TIME = {"": 1.0, "s": 1.0, "ms": 1e-3}
_ANGLE = {"": 1.0, "rad": 1.0, "deg": math.pi / 180.0}
KINDS = {
    "pressure": (_PRESSURE, "Pa"),
    "time": (_TIME, "s"),
    "angle": (_ANGLE, "rad"),
    "number": ({"": 1.0}, "SI units"),
}

_NUMBER = re.compile(
    r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?inf|nan)\s*([a-zA-Z]*)\s*$"
)


def parse_quantity(text: str, kind: str, name: str = "value") -> float:
    """``"150kPa"`` -> 150000.0 (kind 'pressure'); a plain number is taken in SI units."""
    units, si = KINDS[kind]
    m = _NUMBER.match(str(text))
    if not m or m.group(2).lower() not in units:
        allowed = ", ".join(u for u in units if u)
        raise ParameterError(
            f"{name} must be a number in {si} or with a unit ({allowed}), got {text!r}"
        )
    return float(m.group(1)) * units[m.group(2).lower()]


def parse_range(text: str, kind: str, name: str = "value"):
    """``"1e5:3e5:41"`` -> 41 values from 1e5 to 3e5; a single value -> that value.

    Returns a float or a list of floats.
    """
    import numpy as np

    parts = str(text).split(":")
    if len(parts) == 1:
        return parse_quantity(parts[0], kind, name)
    if len(parts) != 3:
        raise ParameterError(f"{name} must be VALUE or START:STOP:COUNT, got {text!r}")
    start = parse_quantity(parts[0], kind, name)
    stop = parse_quantity(parts[1], kind, name)
    try:
        count = int(parts[2])
    except ValueError:
        count = -1
    if count < 1:
        raise ParameterError(f"{name}: COUNT must be an integer >= 1, got {parts[2]!r}")
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise ParameterError(f"{name}: START and STOP must be finite, got {text!r}")
    return [float(v) for v in np.linspace(start, stop, count)]
