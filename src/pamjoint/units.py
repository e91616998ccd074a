"""Quantities with units at the command line's edge (inside, everything is SI).

A plain number for a pressure must be at least 1000 Pa: ``1.5`` is refused with a hint
(``1.5bar``? ``1.5kPa``?), ``1.5Pa`` written out is taken.

``"150kPa"``, ``"1.5 bar"``, ``"100ms"``, ``"10deg"``, ``"20mm"``, ``"0.3rad/s"`` are read with
pint and converted to the SI unit the option or field expects; a plain number is taken in
that unit. The number itself must be written plainly (no ``1_0``, no ``0x10``).
"""

from __future__ import annotations

import functools
import math
import re

from .errors import ParameterError

__all__ = ["convert", "parse_choices", "parse_quantity", "parse_range", "unit_typed"]

BARE_PRESSURE_MIN = 1000.0  # Pa: a plain number below this is surely meant in bar or kPa

# a plain number, then (optionally) a unit that starts with a letter, degree, % or micro
_NUMBER = re.compile(
    r"\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|[+-]?inf(?:inity)?|nan)"
    r"\s*((?:[^\W\d_]|[°%µ]).*?)?\s*",
    re.IGNORECASE,
)

_EXAMPLES = {
    "Pa": "150kPa, 1.5bar",
    "s": "100ms",
    "rad": "10deg",
    "rad/s": "30deg/s",
    "m": "20mm",
    "Hz": "1kHz",
    "s/rad": "-3.4s/rad",
    "N m": "0.5N*m",
}


@functools.lru_cache(maxsize=1)
def _registry():
    """pint's registry, built from its definition files (0.15 s). No disk cache: pint's
    ``:auto:`` cache in ~/.cache/pint is shared by every environment and names the files
    it was built from, so removing one virtual environment broke unit parsing in all the
    others ("No such file or directory: .../pint/default_en.txt/constants_en.txt")."""
    import pint

    return pint.UnitRegistry(cache_folder=None)


def _label(unit: str) -> str:
    return unit if unit else "a plain number"


def parse_quantity(text, unit: str, name: str = "value") -> float:
    """The value of ``text`` in ``unit`` (SI): ``parse_quantity("150kPa", "Pa")`` is
    150000.0. A plain number is taken in ``unit``; ``unit == ""`` takes plain numbers only."""
    if isinstance(text, int | float) and not isinstance(text, bool):
        return float(text)
    m = _NUMBER.fullmatch(str(text))
    example = _EXAMPLES.get(unit, "")
    hint = f" or with a unit (e.g. {example})" if example else (" or with a unit" if unit else "")
    if not m:
        raise ParameterError(f"{name} must be a number in {_label(unit)}{hint}, got {str(text)!r}")
    value, unit_text = float(m.group(1)), m.group(2) or ""
    if not unit_text:
        if unit == "Pa" and 0.0 < value < BARE_PRESSURE_MIN:  # a negative one: its range says
            t = m.group(1)
            raise ParameterError(
                f"{name}: {t} alone is {value:g} Pa; did you mean {t}bar or {t}kPa? A pressure "
                f"without a unit must be >= {BARE_PRESSURE_MIN:g} Pa (write {t}Pa to mean "
                f"pascals), got {str(text)!r}"
            )
        return value
    if not unit:
        raise ParameterError(f"{name} is a plain number (no unit), got {str(text)!r}")
    import pint

    ureg = _registry()
    try:
        q = ureg.Quantity(value, unit_text)
    except (
        pint.errors.UndefinedUnitError,
        pint.errors.DefinitionSyntaxError,
        AttributeError,
        TypeError,
        ValueError,
        AssertionError,
    ):
        raise ParameterError(
            f"{name}: unknown unit {unit_text!r} in {str(text)!r} (expected {unit}{hint})"
        ) from None
    try:
        value = float(q.to(unit).magnitude)
    except pint.errors.DimensionalityError:
        value = None
    # pint counts an angle as no dimension: 10% converts to 0.1 rad; the units must be of
    # the same kind down to their roots (radian and a pure number are not)
    if value is None or ureg.get_root_units(q.units)[1] != ureg.get_root_units(unit)[1]:
        raise ParameterError(
            f"{name} must be in {unit} or a unit of the same kind, got {str(text)!r}"
        )
    return value


def unit_typed(text) -> str:
    """The unit written in ``text`` (``"250kPa"`` -> ``"kPa"``), "" for a plain number."""
    m = _NUMBER.fullmatch(str(text))
    return (m.group(2) or "").strip() if m else ""


def convert(value: float, unit: str, to: str) -> float:
    """``value`` in ``unit`` (SI) expressed in ``to`` (any unit pint reads): what a figure
    is printed in when the user gave its quantity in ``to``."""
    if not to or to == unit or not unit:
        return value
    return float(_registry().Quantity(value, unit).to(to).magnitude)


def parse_range(text, unit: str, name: str = "value"):
    """``"1e5:3e5:41"`` -> 41 values from 1e5 to 3e5; ``"a,b,c"`` -> those values; a single
    value -> that value. Returns a float or a list of floats."""
    import numpy as np

    s = str(text)
    if "," in s:
        return [parse_quantity(p, unit, name) for p in s.split(",")]
    parts = s.split(":")
    if len(parts) == 1:
        return parse_quantity(parts[0], unit, name)
    if len(parts) != 3:
        raise ParameterError(f"{name} must be VALUE, V1,V2,... or START:STOP:COUNT, got {s!r}")
    start = parse_quantity(parts[0], unit, name)
    stop = parse_quantity(parts[1], unit, name)
    if not re.fullmatch(r"\s*\d+\s*", parts[2]) or not 1 <= int(parts[2]) <= 100_000:
        raise ParameterError(f"{name}: COUNT must be an integer from 1 to 100000, got {parts[2]!r}")
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise ParameterError(f"{name}: START and STOP must be finite, got {s!r}")
    return [float(v) for v in np.linspace(start, stop, int(parts[2]))]


def parse_choices(text, options, name: str = "value"):
    """``"rc,iso6358"`` -> those options (each one of ``options``)."""
    values = [v.strip() for v in str(text).split(",")]
    for v in values:
        if v not in options:
            raise ParameterError(f"{name} must be one of {', '.join(options)}, got {v!r}")
    return values if len(values) > 1 else values[0]
