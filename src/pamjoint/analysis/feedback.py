"""The law of the paper's feedback on the pulse width (eqs. 14-16): the proportional
controller, its history, the closed loop's multiplier and the warning when it is not
stable. A controller is any object with ``on_peak(theta_peak) -> width``; this one limits
its width to 0 <= dt <= max_width (eq. 14), answers a non-finite measurement with the
nominal width, and records per cycle what it measured, what it commanded and whether the
limit cut it. The controllers built on it (scheduled, exact) and the push experiments are
in :mod:`pamjoint.analysis.control`.
"""

from __future__ import annotations

import math
import warnings
from array import array

import numpy as np

from ..model.joint import Joint, Pulse
from ..validate import check_number
from .limit_cycle import LimitCycle, find_limit_cycle

__all__ = [
    "ControlHistory",
    "LoopStabilityWarning",
    "PulseWidthController",
    "check_gain",
    "closed_loop_multiplier",
]


def check_gain(gain) -> float:
    """A pulse-width feedback gain [s/rad], within what any joint could ask for."""
    return check_number("gain", gain, "s/rad", low=-1e6, low_open=False, high=1e6)


class LoopStabilityWarning(UserWarning):
    """The closed loop ``|lambda + G dP/d(dt)|`` is not inside the unit circle.

    Examples
    --------
    >>> import warnings
    >>> import pamjoint as pj
    >>> cycle = pj.find_limit_cycle(pj.Pulse(1.5e5, 0.4e5, 0.1))
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     ctl = pj.PulseWidthController.for_cycle(cycle, gain=-20.0)
    >>> caught[0].category.__name__
    'LoopStabilityWarning'
    """


def closed_loop_multiplier(cycle: LimitCycle, gain: float) -> float:
    """lambda + G dP/d(dt), eq. (15): the peak-to-peak multiplier with feedback."""
    return cycle.multiplier + gain * cycle.dmap_dwidth


class ControlHistory:
    """What a controller saw and did, one entry per peak (compact arrays: a million cycles
    take 17 MB)."""

    def __init__(self):
        self.measured = array("d")
        self.widths = array("d")
        self.saturated = array("b")

    def record(self, theta, width, saturated):
        self.measured.append(theta)
        self.widths.append(width)
        self.saturated.append(bool(saturated))

    def as_arrays(self):
        return (
            np.frombuffer(self.measured, dtype=float).copy(),
            np.frombuffer(self.widths, dtype=float).copy(),
            np.frombuffer(self.saturated, dtype=np.int8).astype(bool),
        )

    def __len__(self):
        return len(self.widths)


class PulseWidthController:
    """Proportional feedback on the pulse width, eq. (14):
    dt_n = dt_N + G (theta_n - Theta_F), limited to 0 <= dt_n <= max_width.

    Parameters
    ----------
    nominal_width : float
        dt_N [s].
    gain : float
        G [s/rad].
    target_peak : float
        Theta_F [rad], the peak to hold.
    max_width : float
        Upper limit [s], T_F/2 in the paper.

    Examples
    --------
    >>> import math
    >>> import pamjoint as pj
    >>> cycle = pj.find_limit_cycle(pj.Pulse(1.5e5, 0.4e5, 0.1))
    >>> ctl = pj.PulseWidthController.for_cycle(cycle)  # the dead-beat gain of eq. (16)
    >>> round(ctl.gain, 3)
    -3.388
    >>> round(1e3 * ctl.on_peak(cycle.amplitude_rad + math.radians(1.0)), 2)  # [ms]
    40.87
    """

    def __init__(self, nominal_width, gain, target_peak, max_width):
        self._configure(nominal_width, gain, target_peak, max_width)
        self.history = ControlHistory()

    def _configure(self, nominal_width, gain, target_peak, max_width):
        """Set (and check) the law's constants."""
        self.max_width = check_number("max_width", max_width, "s", high=1e4)
        self.nominal_width = check_number(
            "nominal_width", nominal_width, "s", low=0.0, low_open=False, high=self.max_width
        )
        self.gain = check_gain(gain)
        self.target_peak = check_number("target_peak", target_peak, "rad", high=math.pi)

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(dt_N={self.nominal_width:.6g} s, G={self.gain:.6g} s/rad, "
            f"Theta_F={math.degrees(self.target_peak):.6g} deg, "
            f"limit={self.max_width:.6g} s, {len(self.history)} peaks seen)"
        )

    def _repr_html_(self) -> str:
        from .._repr import html_table

        rows = [
            ("nominal width Δt_N", f"{self.nominal_width:.6g}", "s"),
            ("gain G", f"{self.gain:.6g}", "s/rad"),
            ("target peak Θ_F", f"{math.degrees(self.target_peak):.6g}", "deg"),
            ("width limit", f"{self.max_width:.6g}", "s"),
            ("peaks seen", len(self.history), ""),
        ]
        return html_table(type(self).__name__, rows)

    def _law(self, theta_peak: float) -> float:
        return self.nominal_width + self.gain * (theta_peak - self.target_peak)

    def on_peak(self, theta_peak: float) -> float:
        """The width for the pulse that starts at this peak [s]."""
        theta = float(theta_peak)
        raw = self._law(theta) if math.isfinite(theta) else self.nominal_width
        if math.isnan(raw):
            raw = self.nominal_width
        width = float(min(max(raw, 0.0), self.max_width))  # an overflow saturates
        self.history.record(theta, width, width != raw)
        return width

    @classmethod
    def deadbeat(cls, pulse: Pulse, *, joint: Joint | None = None, gain=None):
        """The controller at the fixed point of ``pulse`` with the dead-beat gain of
        eq. (16), G = -grad P^F / (dP/d dt), or a given gain (checked for stability)."""
        cycle = find_limit_cycle(pulse, joint=joint)
        return cls.for_cycle(cycle, gain=gain)

    @classmethod
    def for_cycle(cls, cycle: LimitCycle, gain=None):
        """The controller around a computed cycle; warns if the loop is unstable."""
        g = cycle.deadbeat_gain if gain is None else float(gain)
        lam = closed_loop_multiplier(cycle, g)
        if not abs(lam) < 1.0:
            warnings.warn(
                f"gain {g:g} s/rad makes the loop unstable: closed-loop multiplier "
                f"lambda + G dP/d(dt) = {lam:.4g} (dead-beat gain {cycle.deadbeat_gain:.4g})",
                LoopStabilityWarning,
                stacklevel=3,
            )
        ctl = cls(cycle.pulse.width, g, cycle.amplitude_rad, 0.5 * cycle.period)
        ctl.cycle = cycle
        return ctl
