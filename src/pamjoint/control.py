"""Feedback on the pulse width (SPEC section 6, eqs. 13-16).

A controller is any object with ``on_peak(theta_peak) -> width``: :func:`simulate` calls it
at every trigger, and so can code that drives a real valve from gyro peaks. Each
controller here limits its width to 0 <= dt <= T_F/2 (eq. 14), answers a non-finite
measurement with the nominal width, and records per cycle what it measured, what it
commanded and whether the limit cut it.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from ._numerics import cycles as _cycles
from ._numerics import layout as L
from ._numerics.pack import pack_one
from .errors import ParameterError
from .joint import Joint, Pulse, check_number
from .limit_cycle import LimitCycle, find_limit_cycle


class LoopStabilityWarning(UserWarning):
    """The closed loop |lambda + G dP/d(dt)| is not inside the unit circle."""


def closed_loop_multiplier(cycle: LimitCycle, gain: float) -> float:
    """lambda + G dP/d(dt), eq. (15): the peak-to-peak multiplier with feedback."""
    return cycle.multiplier + gain * cycle.dmap_dwidth


@dataclass
class ControlHistory:
    """What a controller saw and did, one entry per peak."""

    measured: list = field(default_factory=list)
    widths: list = field(default_factory=list)
    saturated: list = field(default_factory=list)

    def record(self, theta, width, saturated):
        self.measured.append(theta)
        self.widths.append(width)
        self.saturated.append(saturated)

    def as_arrays(self):
        return (
            np.array(self.measured),
            np.array(self.widths),
            np.array(self.saturated, dtype=bool),
        )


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
    """

    def __init__(self, nominal_width, gain, target_peak, max_width):
        self.max_width = check_number("max_width", max_width, "s")
        self.nominal_width = check_number(
            "nominal_width", nominal_width, "s", low=0.0, low_open=False, high=self.max_width
        )
        self.gain = check_number("gain", gain, "s/rad", low=None)
        self.target_peak = check_number("target_peak", target_peak, "rad")
        self.history = ControlHistory()

    def _law(self, theta_peak: float) -> float:
        return self.nominal_width + self.gain * (theta_peak - self.target_peak)

    def on_peak(self, theta_peak: float) -> float:
        """The width for the pulse that starts at this peak [s]."""
        theta = float(theta_peak)
        raw = self._law(theta) if math.isfinite(theta) else self.nominal_width
        if math.isnan(raw):
            raw = self.nominal_width
        width = min(max(raw, 0.0), self.max_width)  # an overflow to +-inf saturates
        self.history.record(theta, width, width != raw)
        return width

    def reset(self):
        self.history = ControlHistory()

    @classmethod
    def deadbeat(cls, pulse: Pulse, joint: Joint | None = None, *, gain=None):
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


class ScheduledPulseWidthController(PulseWidthController):
    """Eq. (14) with gain, target and limit scheduled on the operating point.

    The optimal gain changes over the working area (the paper's Fig. 5); this controller
    looks the local fixed point's dead-beat gain, peak and period up in an atlas (linear
    interpolation) whenever :meth:`retarget` sets new pressures, so that it stays dead-beat
    when a feedforward moves the settings. Cheap enough for a real-time loop.

    Parameters
    ----------
    table : xarray.Dataset
        An atlas over ``p_nominal`` and ``delta_p`` at one width (``pamjoint.atlas``).
    p_nominal, delta_p : float
        The operating point to start at [Pa].
    """

    def __init__(self, table, p_nominal, delta_p):
        from .sweep import OK

        if "p_nominal" not in table.dims or "delta_p" not in table.dims:
            raise ParameterError("table must be an atlas over p_nominal and delta_p")
        if "width" in table.dims:
            raise ParameterError("table must be an atlas at one width (width not a dimension)")
        self.table = table.where(table["status"] == OK)
        self.history = ControlHistory()
        self.retarget(p_nominal, delta_p)

    def retarget(self, p_nominal, delta_p):
        """Take gain, target peak and width limit from the fixed point at these settings."""
        for name, v, coord in (
            ("p_nominal", p_nominal, "p_nominal"),
            ("delta_p", delta_p, "delta_p"),
        ):
            c = self.table[coord].values
            check_number(name, v, "Pa", low=float(c.min()), low_open=False, high=float(c.max()))
        local = self.table.interp(p_nominal=p_nominal, delta_p=delta_p)
        gain, amp, period = (float(local[k]) for k in ("deadbeat_gain", "amplitude_deg", "period"))
        if not all(map(math.isfinite, (gain, amp, period))):
            raise ParameterError(
                f"no valid fixed point in the table near p_nominal={p_nominal:g} Pa, "
                f"delta_p={delta_p:g} Pa"
            )
        self.nominal_width = float(self.table["width"])
        self.gain = gain
        self.target_peak = math.radians(amp)
        self.max_width = 0.5 * period


class ExactPulseWidthController(PulseWidthController):
    """Beyond eq. (16): at each peak, the width whose one-step map lands the next peak on
    Theta_F exactly (Newton on the compiled return map with its width sensitivity).

    Free of the first-order error of the linear law; limited to [0, T_F/2] like it.
    The pressure at the peak is taken as the fixed point's (tau << T_F).
    """

    def __init__(self, cycle: LimitCycle, joint: Joint | None = None):
        super().__init__(
            cycle.pulse.width, cycle.deadbeat_gain, cycle.amplitude_rad, 0.5 * cycle.period
        )
        self.cycle = cycle
        self._joint = cycle.joint if joint is None else joint
        self._ws, self._out, self._y, _, self._tally, self._rec0, _ = _cycles.new_workspaces()
        self._par = pack_one(self._joint, cycle.pulse)
        nd, m = int(self._par[L.P_ND]), int(self._par[L.P_NSEC])
        self._n = int(self._par[L.P_NBASE]) + nd * (m + 1)  # the section and the width

    @classmethod
    def at(cls, pulse: Pulse, joint: Joint | None = None):
        return cls(find_limit_cycle(pulse, joint=joint))

    def _next_peak(self, theta, width):
        """The next peak and its sensitivity to the width, from a peak theta."""
        self._par[L.P_WIDTH] = max(width, 1e-6)
        self._y[0] = theta
        self._y[1] = self.cycle.p_activation
        st = _cycles.return_map(
            self._y, self._par, self._n, self._ws, self._out, self._tally, self._rec0
        )
        if st != 0:
            return math.nan, math.nan
        return self._out[L.O_Y], self._out[L.O_JAC + L.MMAX]

    def _law(self, theta_peak: float) -> float:
        width = super()._law(theta_peak)  # the linear law's answer as a start
        for _ in range(8):
            w = min(max(width, 1e-6), self.max_width)
            nxt, slope = self._next_peak(theta_peak, w)
            if not (math.isfinite(nxt) and math.isfinite(slope) and slope != 0.0):
                return width
            step = (self.target_peak - nxt) / slope
            width = w + step
            if abs(step) < 1e-12 or not (0.0 < width < self.max_width):
                break
        return width


@dataclass(frozen=True)
class PushResponse:
    """The run after a push: peaks, their deviation from Theta_F, and recovery."""

    trajectory: object
    cycle: LimitCycle
    push_time: float
    deviations_deg: np.ndarray  # peak minus Theta_F at each peak after the push
    cycles_to_recover: int | None  # peaks after the push until within `band` for good
    band: float

    def to_dict(self) -> dict:
        return {
            "push_time_s": self.push_time,
            "amplitude_deg": self.cycle.amplitude_deg,
            "deviations_deg": self.deviations_deg.tolist(),
            "cycles_to_recover": self.cycles_to_recover,
            "recovery_band": self.band,
        }


def push_response(
    pulse: Pulse,
    push: float,
    push_time: float = 2.0,
    controller=None,
    joint: Joint | None = None,
    duration: float | None = None,
    band: float = 0.01,
    noise=None,
) -> PushResponse:
    """Start on the limit cycle, push (change omega by ``push`` rad/s at ``push_time``),
    and follow the peaks with or without a controller (the paper's Fig. 4).

    ``cycles_to_recover`` counts the peaks after the push until every later peak is within
    ``band`` (relative) of Theta_F; None if that does not happen within the run.
    """
    from .simulate import Impulse, simulate

    cycle = find_limit_cycle(pulse, joint=joint)
    push_time = check_number("push_time", push_time, "s")
    push = check_number("push", push, "rad/s", low=None)
    duration = push_time + 12.0 * cycle.period if duration is None else duration
    disturbances = [Impulse(push_time, push)] + ([noise] if noise is not None else [])
    traj = simulate(
        pulse,
        duration,
        theta0=cycle.amplitude_rad,
        p0=cycle.p_activation,
        joint=cycle.joint,
        disturbances=disturbances,
        controller=controller,
    )
    after = traj.trigger_times > push_time
    dev = np.degrees(traj.peaks[after] - cycle.amplitude_rad)
    inside = np.abs(dev) <= band * cycle.amplitude_deg
    outside = np.flatnonzero(~inside)
    if outside.size == 0:
        recover = 0
    elif outside[-1] + 1 < dev.size:
        recover = int(outside[-1] + 1)
    else:
        recover = None
    return PushResponse(traj, cycle, push_time, dev, recover, band)
