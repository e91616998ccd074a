"""The checks every public entry point makes of its arguments, in one place: each returns
the value (as the type it should be) or raises a :class:`ParameterError` whose message
names the parameter, the allowed range and the value received."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import ParameterError

__all__ = [
    "Field",
    "RTOL_RANGE",
    "check_controller",
    "check_count",
    "check_instance",
    "check_number",
    "check_path",
    "check_rtol",
    "check_workers",
    "default_workers",
    "format_value",
]


def format_value(v) -> str:
    """A number as a user reads it: ``4.05``, ``1.5e+05``, never ``np.float64(4.05)``."""
    if isinstance(v, bool | np.bool_):
        return str(bool(v))
    if isinstance(v, int | np.integer):
        return str(int(v))
    if isinstance(v, float | np.floating):
        return repr(float(v))
    return repr(v)


def _is_number(value) -> bool:
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool | np.bool_
    )


def check_number(
    name: str, value, unit: str = "", *, low=0.0, low_open=True, high=None, high_open=False
):
    """Return ``value`` as a float if it is a finite number inside the range, else raise.

    The message names the parameter, the allowed range and the value received, e.g.
    ``"delta_p must be > 0 Pa, got -4000.0"``. Booleans and strings are not numbers.
    """
    u = f" {unit}" if unit else ""
    parts = []
    if low is not None:
        parts.append(f"{'>' if low_open else '>='} {low:g}{u}")
    if high is not None:
        parts.append(f"{'<' if high_open else '<='} {high:g}{u}")
    rng = " and ".join(parts) if parts else "finite"
    if not _is_number(value) or (isinstance(value, np.ndarray)):
        what = f"a number {rng}" if parts else "a finite number"
        raise ParameterError(f"{name} must be {what}, got {format_value(value)}")
    v = float(value)
    bad = not math.isfinite(v)
    if not bad and low is not None:
        bad = v <= low if low_open else v < low
    if not bad and high is not None:
        bad = v >= high if high_open else v > high
    if bad:
        raise ParameterError(f"{name} must be {rng}, got {format_value(v)}")
    return v


RTOL_RANGE = (1e-14, 1e-3)  # the integrator's relative tolerance


def check_rtol(rtol) -> float:
    """The integrator's relative tolerance, inside RTOL_RANGE."""
    return check_number("rtol", rtol, "", low=RTOL_RANGE[0], low_open=False, high=RTOL_RANGE[1])


def check_controller(controller):
    """None or an object with ``on_peak(theta) -> width``."""
    if controller is not None and not callable(getattr(controller, "on_peak", None)):
        raise ParameterError(
            "controller must be an object with a method on_peak(theta) -> width, got "
            f"{type(controller).__name__}"
        )
    return controller


def check_count(name: str, value, low: int, high: int) -> int:
    """``value`` as an int if it is a whole number (not a bool) from ``low`` to ``high``,
    else a ParameterError naming ``name``, the range and the value."""
    if (
        isinstance(value, bool)
        or not isinstance(value, int | np.integer)
        or not (low <= value <= high)
    ):
        raise ParameterError(
            f"{name} must be an integer from {low} to {high}, got {format_value(value)}"
        )
    return int(value)


def check_flag(name: str, value) -> bool:
    """``value`` if it is True or False (numpy's bool too), else a ParameterError."""
    if not isinstance(value, bool | np.bool_):
        raise ParameterError(f"{name} must be True or False, got {format_value(value)}")
    return bool(value)


def check_path(name: str, value) -> Path:
    """``value`` as a Path (a str or os.PathLike), else a ParameterError naming ``name``."""
    if isinstance(value, str | os.PathLike) and str(value):
        return Path(value)
    raise ParameterError(f"{name} must be a file path, got {format_value(value)}")


def check_instance(name: str, value, cls):
    """``value`` if it is a ``cls``, else a ParameterError naming ``name``."""
    if not isinstance(value, cls):
        raise ParameterError(
            f"{name} must be a pamjoint.{cls.__name__}, got {type(value).__name__}"
        )
    return value


THREADS_VARIABLE = "PAMJOINT_THREADS"


def default_workers() -> int:
    """Local threads when none are asked for: ``$PAMJOINT_THREADS``, else every core."""
    text = os.environ.get(THREADS_VARIABLE, "").strip()
    if not text:
        return os.cpu_count() or 1
    if not text.isdigit() or int(text) < 1:
        raise ParameterError(f"{THREADS_VARIABLE} must be an integer >= 1, got {text!r}")
    return int(text)


def check_workers(workers) -> int:
    """The number of local threads: ``workers``, or ``default_workers()`` when None."""
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1
    ):
        raise ParameterError(f"workers must be an integer >= 1, got {format_value(workers)}")
    return int(workers or default_workers())


@dataclass(frozen=True)
class Field:
    """One parameter (a joint's field, a pulse setting): unit, meaning, allowed values.

    Numbers have ``low``/``high`` bounds (``None``: unbounded); choices list ``options``.
    """

    name: str
    unit: str
    description: str
    symbol: str
    low: float | None = 0.0
    low_open: bool = True
    high: float | None = None
    high_open: bool = False
    options: tuple = ()
    text: bool = False  # a free text (a file's path), not a number

    @property
    def is_choice(self) -> bool:
        """Not a number: one of ``options``, or a text."""
        return bool(self.options) or self.text

    def check(self, value):
        if self.text:
            if not isinstance(value, str):
                raise ParameterError(f"{self.name} must be a text, got {format_value(value)}")
            return value
        if self.is_choice:
            if not isinstance(value, str) or value not in self.options:
                raise ParameterError(
                    f"{self.name} must be one of {', '.join(self.options)}, got "
                    f"{format_value(value)}"
                )
            return value
        return check_number(
            self.name,
            value,
            self.unit,
            low=self.low,
            low_open=self.low_open,
            high=self.high,
            high_open=self.high_open,
        )
