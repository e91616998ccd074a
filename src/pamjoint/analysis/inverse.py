"""Adjustability: settings for a wanted swing (the paper's Sec. III-C, eqs. 11-12).

``linearize`` gives the paper's plane through an operating point; ``settings_for`` solves
the true model for (P_N, dP) by Newton on the fixed point's sensitivities.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConvergenceError, NoLimitCycle, ParameterError, Unreachable
from ..model.joint import Joint, Pulse
from ..validate import check_number
from .limit_cycle import LimitCycle, find_limit_cycle

__all__ = [
    "LinearMap",
    "inverse",
    "linearize",
    "settings_for",
]


def _gradient(cycle: LimitCycle) -> np.ndarray:
    """d(Theta_F [rad], T_F [s]) / d(P_N, dP) [1/Pa] at a fixed point."""
    s = cycle.fixed_point_sensitivity
    return np.array(
        [
            [s["amplitude_rad"]["p_nominal"], s["amplitude_rad"]["delta_p"]],
            [s["period"]["p_nominal"], s["period"]["delta_p"]],
        ]
    )


@dataclass(frozen=True)
class LinearMap:
    """The plane of eq. (11): [Theta_F, T_F] = gradient . [P_N, dP] + offset; built by
    :func:`linearize`.

    Parameters
    ----------
    gradient : ndarray (2, 2)
        nabla L: rows (Theta_F [rad], T_F [s]), columns (P_N, dP) [per Pa].
    offset : ndarray (2,)
        K [rad, s], chosen so that the plane passes through the operating point.
    cycle : LimitCycle
        The operating point.

    Examples
    --------
    >>> import pamjoint as pj
    >>> plane = pj.linearize(pj.Pulse(1.5e5, 0.4e5, 0.1))
    >>> amp, per = plane.predict(1.52e5, 0.41e5)  # [deg], [s]
    >>> round(float(amp), 3), round(float(per), 4)
    (7.569, 0.7941)
    """

    gradient: np.ndarray
    offset: np.ndarray
    cycle: LimitCycle

    def predict(self, p_nominal, delta_p):
        """Eq. (11): the (amplitude [deg], period [s]) the plane gives at the settings."""
        pn, dp = np.asarray(p_nominal, float), np.asarray(delta_p, float)
        theta = self.gradient[0, 0] * pn + self.gradient[0, 1] * dp + self.offset[0]
        period = self.gradient[1, 0] * pn + self.gradient[1, 1] * dp + self.offset[1]
        return np.degrees(theta), period

    def settings_for(self, amplitude_deg: float, period: float) -> tuple[float, float]:
        """Eq. (12): the (P_N, dP) [Pa] at which the plane has the wanted swing."""
        target = np.array([math.radians(amplitude_deg), period])
        try:
            pn, dp = np.linalg.solve(self.gradient, target - self.offset)
        except np.linalg.LinAlgError:
            raise Unreachable(
                "the plane of eq. (11) is singular here (the amplitude and the period do not "
                "move apart with P_N and dP): no settings give the wanted swing by eq. (12)"
            ) from None
        return float(pn), float(dp)

    def error(self, ds):
        """The plane's error over an atlas: predicted minus computed, where the atlas is ok.

        Returns an ``xarray.Dataset`` with ``amplitude_error_deg`` and ``period_error``.
        """
        import xarray as xr

        from ..atlas.atlas import OK

        ok = ds["status"] == OK
        g, k = self.gradient, self.offset
        pn, dp = ds["p_nominal"], ds["delta_p"]  # broadcast by xarray over the grid
        amp = np.degrees(g[0, 0] * pn + g[0, 1] * dp + k[0])  # eq. (11), like predict()
        per = g[1, 0] * pn + g[1, 1] * dp + k[1]
        out = xr.Dataset(
            {
                "amplitude_error_deg": (amp - ds["amplitude_deg"]).where(ok),
                "period_error": (per - ds["period"]).where(ok),
            }
        )
        out["amplitude_error_deg"].attrs["units"] = "deg"
        out["period_error"].attrs["units"] = "s"
        return out


def linearize(pulse: Pulse, *, joint: Joint | None = None) -> LinearMap:
    """The linear feedforward map (eq. 11) at an operating point, from the fixed point's
    exact sensitivities to P_N and dP (variational equations, not finite differences).

    Parameters
    ----------
    pulse : Pulse
        The operating point.
    joint : Joint, optional
        The joint; the paper's Table I when omitted.

    Returns
    -------
    LinearMap
        The tangent plane of (Theta_F, T_F) over (P_N, dP) there.

    Examples
    --------
    >>> import pamjoint as pj
    >>> plane = pj.linearize(pj.Pulse(1.5e5, 0.4e5, 0.1))
    >>> [round(v / 1e3, 1) for v in plane.settings_for(8.0, 0.78)]  # eq. (12) [kPa]
    [161.8, 43.5]
    """
    cycle = find_limit_cycle(pulse, joint=joint)
    grad = _gradient(cycle)
    point = np.array([pulse.p_nominal, pulse.delta_p])
    offset = np.array([cycle.amplitude_rad, cycle.period]) - grad @ point
    return LinearMap(gradient=grad, offset=offset, cycle=cycle)


_AMP_SCALE = math.radians(1.0)  # residual scales of the inverse: 1 deg and 10 ms
_PER_SCALE = 0.01


def settings_for(
    amplitude_deg: float,
    period: float,
    width: float,
    *,
    joint: Joint | None = None,
    guess: tuple[float, float] | None = None,
    amplitude_tol: float = 1e-7,
    period_tol: float = 1e-9,
    nearest: bool = True,
) -> LimitCycle:
    """The settings (P_N, dP) whose limit cycle has the wanted amplitude and period.

    Newton on the true model with the Jacobian from the fixed point's sensitivities,
    kept inside P_N + dP <= p_max. It starts from the cycle at ``guess`` when that
    setting has one in the working area, else from the point of a coarse map (16 x 16,
    geometric over the allowed settings at this width) nearest the target; where Newton alone
    does not get there, the target is moved there from the start's in steps
    (continuation in the target), each solved from the last.

    Parameters
    ----------
    amplitude_deg, period : float
        The wanted Theta_F [deg] and T_F [s].
    width : float
        The pulse width dt [s], held fixed.
    joint : Joint, optional
        The joint (the paper's Table I by default).
    guess : (float, float), optional
        (P_N, dP) [Pa] to start from (the paper's point by default); any setting, with
        or without a cycle.
    amplitude_tol, period_tol : float
        Tolerances on the amplitude [deg] and the period [s].
    nearest : bool
        When the target is out of reach, search for the nearest reachable swing to name
        it (seconds of work); ``False`` raises ``Unreachable`` without it, for a caller
        that only needs to know (the design's candidates). The settings found are the
        same either way.

    Returns
    -------
    LimitCycle
        The cycle at the settings found (``.pulse`` holds them).

    Raises
    ------
    Unreachable
        When the target lies outside the working area; the message names the nearest
        reachable amplitude and period, its settings and the boundary in the way.

    Examples
    --------
    >>> import pamjoint as pj
    >>> cycle = pj.settings_for(10.0, 0.75, 0.1)  # 10 deg at 0.75 s with 100 ms pulses
    >>> print(cycle.pulse)
    Pulse(P_N=185855 Pa, dP=54247.1 Pa, dt=0.1 s)
    >>> round(cycle.amplitude_deg, 6), round(cycle.period, 6)
    (10.0, 0.75)
    """
    joint = Joint.paper() if joint is None else joint
    amplitude_deg = check_number("amplitude_deg", amplitude_deg, "deg", high=180.0)
    period = check_number("period", period, "s", high=_LONGEST_PERIOD)
    width = check_number("width", width, "s")
    target = np.array([math.radians(amplitude_deg), period])
    tol = np.array([math.radians(amplitude_tol), period_tol])
    start = _start(joint, width, target, _PAPER_SETTINGS if guess is None else guess)
    starts = [start]
    cycle, best = _solve_from(joint, width, target, start, tol)
    if cycle is None:  # the reachable set may be in pieces: more starts, spread over it
        starts += _map_starts(joint, width, target, exclude=start)
        for other in starts[1:]:
            cycle, seen = _solve_from(joint, width, target, other, tol)
            best = min(best, seen, key=lambda b: b[0])
            if cycle is not None:
                break
    if cycle is not None:
        return cycle
    if not nearest:
        raise Unreachable(
            f"amplitude {amplitude_deg:g} deg with period {period:g} s at width {width:g} s "
            f"is outside the working area (searched from {len(starts)} starts)"
        )
    tried = [best[1], *(c for c in starts if c is not best[1])]
    found = [_nearest(joint, width, target, c) for c in tried]
    nearest = min(found, key=lambda c: _scaled(c, target))
    off_deg, off_s = nearest.amplitude_deg - amplitude_deg, nearest.period - period
    raise Unreachable(
        f"amplitude {amplitude_deg:g} deg with period {period:g} s at width {width:g} s is "
        f"outside the working area; nearest reachable: {nearest.amplitude_deg:.4g} deg, "
        f"{nearest.period:.4g} s ({off_deg:+.3g} deg, {1e3 * off_s:+.3g} ms from the "
        f"request; p_nominal={nearest.pulse.p_nominal:.4g} Pa, "
        f"delta_p={nearest.pulse.delta_p:.4g} Pa), where {_boundary(nearest)}; searched from "
        f"{len(starts)} starts (the first p_nominal={start.pulse.p_nominal:.4g} Pa, "
        f"delta_p={start.pulse.delta_p:.4g} Pa)",
        nearest=(nearest.amplitude_deg, nearest.period),
        settings=(nearest.pulse.p_nominal, nearest.pulse.delta_p),
    )


def _solve_from(joint, width, target, start, tol):
    """Newton from ``start``, then the target moved there from the start's in steps:
    (the cycle at the target or None, (scaled residual, cycle) of the closest seen)."""
    cycle, best = _newton(joint, width, target, start, tol)
    if cycle is None:
        cycle, best = _target_homotopy(joint, width, target, start, tol, best)
    return cycle, best


_NO_ANSWER = (NoLimitCycle, ConvergenceError, ParameterError)
_LONGEST_PERIOD = 1000.0  # s: a wanted period beyond is no swing of a joint
_PAPER_SETTINGS = (1.5e5, 0.4e5)  # Pa: the first start tried (the paper's point)
_MAP_POINTS = 16  # a side of the coarse map that finds a start
_MORE_STARTS = 4  # the starts tried when the first does not reach the target


def _scaled(cycle: LimitCycle, target) -> float:
    """The distance of a cycle's (Theta_F, T_F) from the target in units of 1 deg, 10 ms."""
    r = np.array([cycle.amplitude_rad, cycle.period]) - target
    return math.hypot(r[0] / _AMP_SCALE, r[1] / _PER_SCALE)


def _start(joint: Joint, width: float, target, guess) -> LimitCycle:
    """A cycle in the working area to start from: at ``guess`` if it has one there, else
    the coarse map's point nearest the target."""
    if guess is not None:
        try:
            cycle = find_limit_cycle(Pulse(*_clip(joint, *guess), width), joint=joint)
            if cycle.in_working_area:
                return cycle
        except _NO_ANSWER:
            pass
    starts = _map_starts(joint, width, target, count=1)
    if not starts:
        raise Unreachable(f"no setting of the coarse map at width {width:g} s solves again")
    return starts[0]


@functools.lru_cache(maxsize=8)
def _coarse_map(joint: Joint, width: float):
    """(P_N, dP, atlas) of the 16 x 16 map, geometric over the allowed settings at this
    width (small dP matter as much as large)."""
    from ..atlas.atlas import atlas

    pmax = joint.p_max
    pn = np.geomspace(0.01, 0.9, _MAP_POINTS) * pmax
    dp = np.geomspace(1e-3, 0.6, _MAP_POINTS) * pmax
    ds = atlas(pn, dp, width, joint=joint, workers=1, progress=False)
    return pn, dp, ds


def _map_starts(joint, width, target, count=_MORE_STARTS, exclude=None) -> list[LimitCycle]:
    """Up to ``count`` cycles of the coarse map to start from: the working-area point
    nearest the target, then the nearest of each other part of the map (points at least
    a quarter of the map apart), ``exclude``'s setting left out."""
    pn, dp, ds = _coarse_map(joint, width)
    ok = (ds["status"] == 0).values
    if not ok.any():
        raise Unreachable(
            f"no setting at width {width:g} s has a cycle in the working area on this joint "
            f"(a {_MAP_POINTS} x {_MAP_POINTS} map over P_N + dP <= p_max = "
            f"{joint.p_max:g} Pa): try another width",
        )
    dist = np.hypot(
        (np.radians(ds["amplitude_deg"].values) - target[0]) / _AMP_SCALE,
        (ds["period"].values - target[1]) / _PER_SCALE,
    )
    taken, starts = [], []
    for k in np.argsort(np.where(ok, dist, np.inf), axis=None):
        i, j = np.unravel_index(k, dist.shape)
        if not ok[i, j] or len(starts) == count:
            break
        if any(max(abs(i - a), abs(j - b)) < _MAP_POINTS // 4 for a, b in taken):
            continue
        pulse = Pulse(float(pn[i]), float(dp[j]), width)
        if exclude is not None and pulse == exclude.pulse:
            taken.append((i, j))  # the others spread away from it too
            continue
        try:
            starts.append(find_limit_cycle(pulse, joint=joint))
        except _NO_ANSWER:
            continue
        taken.append((i, j))
    return starts


def _newton(joint, width, target, cycle, tol, iterations=40):
    """Newton on (P_N, dP) from ``cycle`` towards ``target``: (the cycle reached, or None;
    (scaled residual, cycle) of the closest working-area point seen)."""
    best = (_scaled(cycle, target), cycle)
    x = np.array([cycle.pulse.p_nominal, cycle.pulse.delta_p])
    for _ in range(iterations):
        r = np.array([cycle.amplitude_rad, cycle.period]) - target
        if np.all(np.abs(r) < tol):
            return (cycle if cycle.in_working_area else None), best
        try:
            step = np.linalg.solve(_gradient(cycle), -r)
        except np.linalg.LinAlgError:  # the cycle does not move with (P_N, dP) here
            return None, best
        if not np.all(np.isfinite(step)):
            return None, best
        new = _clip(joint, *(x + step))
        for _ in range(8):  # halve the step until the setting has a cycle
            try:
                trial = find_limit_cycle(
                    Pulse(new[0], new[1], width),
                    joint=joint,
                    guess=(cycle.amplitude_rad, cycle.p_activation),
                )
                break
            except _NO_ANSWER:
                new = 0.5 * (new + x)
        else:
            return None, best
        if np.allclose(new, x, rtol=0, atol=1e-6):  # pinned at a bound
            return None, best
        x, cycle = new, trial
        if cycle.in_working_area and _scaled(cycle, target) < best[0]:
            best = (_scaled(cycle, target), cycle)
    return None, best


def _target_homotopy(joint, width, target, start, tol, best, min_step=1.0 / 64):
    """Targets on the line from the start's (Theta_F, T_F) to ``target``, each solved by
    Newton from the last: a step that fails is halved (down to ``min_step``), one that
    succeeds is doubled. (cycle at the target or None, best seen)."""
    origin = np.array([start.amplitude_rad, start.period])
    s, ds, cycle = 0.0, 0.25, start
    while s < 1.0:
        trial_s = min(1.0, s + ds)
        reached, seen = _newton(joint, width, origin + trial_s * (target - origin), cycle, tol)
        if seen[1].in_working_area and _scaled(seen[1], target) < best[0]:
            best = (_scaled(seen[1], target), seen[1])
        if reached is None:
            ds *= 0.5
            if ds < min_step:
                return None, best
            continue
        s, cycle, ds = trial_s, reached, min(2.0 * ds, 1.0)
    return cycle, best


def _boundary(cycle: LimitCycle) -> str:
    """Which edge of the working area the nearest reachable cycle is pressed against."""
    j = cycle.joint
    swing = max(cycle.theta_max, -cycle.theta_min)
    edges = [
        (
            swing / j.slack_angle_at(cycle.pulse.p_nominal),
            "a muscle is about to go slack (the swing nears the slack angle)",
        ),
        (cycle.pulse.width / (0.5 * cycle.period), "the pulse nears half the period"),
        (
            (cycle.pulse.p_nominal + cycle.pulse.delta_p) / j.p_max,
            f"P_N + dP nears p_max = {j.p_max:g} Pa",
        ),
    ]
    share, text = max(edges)
    return text if share > 0.95 else "the cycle's amplitude and period cannot move further"


def _nearest(joint: Joint, width: float, target, start: LimitCycle) -> LimitCycle:
    """The reachable cycle closest to the target (residuals scaled by 1 deg and 10 ms):
    bounded least squares over (P_N, dP/(p_max - P_N)), with penalties that keep it in
    the working area (no slack muscle: the swing inside the antagonist's slack angle at
    P_N; dt <= T_F/2); the closest working-area cycle it evaluated (``start`` at worst)."""
    from scipy.optimize import least_squares

    pmax = joint.p_max
    cache = {}
    last = [start]
    best = [(_scaled(start, target), start)]

    def solve(z):
        key = tuple(z)
        if key not in cache:
            pn, frac = z
            guess = (last[0].amplitude_rad, last[0].p_activation)
            cache[key] = find_limit_cycle(
                Pulse(pn, frac * (pmax - pn), width), joint=joint, guess=guess
            )
            last[0] = cache[key]
        return cache[key]

    def fun(z):
        try:
            c = solve(z)
        except _NO_ANSWER:
            return np.full(4, 1e3)
        if c.in_working_area and _scaled(c, target) < best[0][0]:
            best[0] = (_scaled(c, target), c)
        swing = max(c.theta_max, -c.theta_min)
        limit = 0.99 * joint.slack_angle_at(c.pulse.p_nominal)  # a margin for the penalty
        return np.array(
            [
                (c.amplitude_rad - target[0]) / _AMP_SCALE,
                (c.period - target[1]) / _PER_SCALE,
                100.0 * max(0.0, swing - limit) / _AMP_SCALE,
                100.0 * max(0.0, width - 0.499 * c.period) / _PER_SCALE,
            ]
        )

    s = start.pulse
    z0 = np.array([s.p_nominal, s.delta_p / (pmax - s.p_nominal)])
    lo = np.array([1e-3 * pmax, 1e-3])
    hi = np.array([0.999 * pmax, 1.0])
    least_squares(
        fun, np.clip(z0, lo, hi), bounds=(lo, hi), diff_step=1e-6, x_scale=np.array([1e5, 0.1])
    )
    return best[0][1]


def _clip(joint: Joint, pn: float, dp: float) -> np.ndarray:
    """Keep settings allowed: 0 < P_N, 0 < dP, P_N + dP <= p_max (a little inside)."""
    lo = 1e-3 * joint.p_max
    pn = min(max(pn, lo), joint.p_max - lo)
    dp = min(max(dp, lo), joint.p_max - pn)
    return np.array([pn, dp])


def inverse(amplitude_deg, period, width, *, joint=None, around=(1.5e5, 0.4e5), method="exact"):
    """Settings for a wanted swing, by the plane of eq. (12) (``"linear"``) or on the true
    model (``"exact"``), with the cycle they give; a dict (the keys of
    ``pamjoint inverse --json``). Raises Unreachable where the settings leave the allowed
    range (linear) or the working area (exact)."""
    joint = Joint.paper() if joint is None else joint
    if method not in ("linear", "exact"):
        raise ParameterError(f"method must be one of linear, exact, got {method!r}")
    amplitude_deg = check_number("amplitude_deg", amplitude_deg, "deg", high=180.0)
    if method == "linear":
        lin = linearize(Pulse(around[0], around[1], width), joint=joint)
        pn, dp = lin.settings_for(amplitude_deg, period)
        if not (pn > 0 and dp > 0 and joint.settings_allowed(pn, dp, width)):
            raise Unreachable(
                f"the linear map puts amplitude {amplitude_deg:g} deg, period {period:g} s "
                f"at p_nominal={pn:.4g} Pa, delta_p={dp:.4g} Pa: outside the allowed "
                f"settings; try the exact method"
            )
        predicted = lin.predict(pn, dp)
        cyc = find_limit_cycle(Pulse(pn, dp, width), joint=joint)
    else:
        cyc = settings_for(amplitude_deg, period, width, joint=joint, guess=tuple(around))
        pn, dp = cyc.pulse.p_nominal, cyc.pulse.delta_p
        predicted = (cyc.amplitude_deg, cyc.period)
    return {
        "method": method,
        "p_nominal": float(pn),
        "delta_p": float(dp),
        "width": width,
        "requested_amplitude_deg": amplitude_deg,
        "requested_period_s": period,
        "predicted_amplitude_deg": float(predicted[0]),
        "predicted_period_s": float(predicted[1]),
        "achieved_amplitude_deg": cyc.amplitude_deg,
        "achieved_period_s": cyc.period,
        "in_working_area": cyc.in_working_area,
    }
