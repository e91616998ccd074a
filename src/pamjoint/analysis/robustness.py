"""How hard a push a cycle survives, and what brings it back: the largest push, the basin
of attraction, the gait sensitivity norm and the mean first passage time.

* **Largest push** (joint): an instantaneous change of the rate in the direction of motion
  when theta crosses 0 going down; survived when the swing comes back to the cycle (a peak
  within 1e-6 rad of Theta_F within 200 cycles) rather than ending ``overstretched`` or
  ``over-top``. Found by bisection on the push. The push against the motion that stops the
  swing is the rate there (the joint is left at rest at theta = 0, where no pulse fires).
  For a walker the push changes the stance leg's rate just after heel strike (Garcia's
  walker's swing leg keeps the rate the strike gives it, its section being (theta,
  theta')).
* **Basin**: the trigger states (theta, P_AM) (a walker: the states after heel strike)
  from which the map iterated returns to the cycle.
* **Gait sensitivity norm** (Hobbelen & Wisse 2007): the 2-norm of (D, CB, CAB, CA^2B, ...) of the
  linearised map x' = A x + B e, g = C x + D e, with e a pulse-width error [s] and g the
  peak angle [rad] and the period [s] (a walker: the step length [m] and the step time).
* **Mean first passage time** (Byl & Tedrake 2009): cycles before failure when every pulse
  carries Gaussian noise on dP (or on its width), from the Markov chain of the noisy map
  on the peak angle; for a walker, steps before a fall with noise on each step's slope
  (or dP), from the chain on a mesh of the states the noisy walker visits.

See ``docs/continuation.md``.
"""

from __future__ import annotations

import copy
import math
import threading
import warnings
from dataclasses import dataclass, field

import numpy as np

from .. import status as S
from .._numerics import pack as _pack
from .._numerics.pack import (
    after_one_period,
    base_size,
    integrated_size,
    period_slopes,
    section_scale,
    set_setting,
    setting,
)
from ..errors import NoLimitCycle, ParameterError
from ..interrupts import run_on_threads
from ..model.joint import Joint, Pulse
from ..validate import check_count, check_number, default_workers
from ._markov import absorption_time, cell_images, distinct
from ._markov import passage_text as passage_text  # the chain's answer, as read
from .limit_cycle import find_limit_cycle
from .periodic import PeriodicOrbit
from .simulate import Impulse, SimulationStopped, simulate

__all__ = [
    "Push",
    "largest_push",
    "basin",
    "gait_sensitivity_norm",
    "mean_first_passage",
    "robustness_map",
]

RECOVERY_TOL = 1e-6  # rad: back on the cycle
RECOVERY_BUDGET = 200  # cycles to get there
_BASIN_BALL = 1e-3  # scaled distance from the cycle inside which the map contracts


# --- a cycle or gait as a map --------------------------------------------------------------
class _Model:
    """The cycle's map, from Python: (status, next section coordinates) from y."""

    def __init__(self, cycle, rtol=1e-10):
        self.cycle = cycle
        self.work = _pack.new_workspaces()
        self.par = cycle.map_vector(rtol)
        self.y = cycle.section_point(rtol)
        self.m = self.y.size
        self.scale = section_scale(self.par)

    def step(self, y, par=None):
        par = self.par if par is None else par
        st, y1, *_ = _pack.one_period(self.work, self.m, par, y, base_size(par))
        return st, y1

    def steps(self, tasks):
        """[(status, next coordinates)] of ``task(model)`` for each of ``tasks``, on local
        threads (the kernels release the GIL), each with its own workspaces; Ctrl-C stops
        them at their next map."""
        workers = min(default_workers(), max(1, len(tasks) // 32))
        if workers == 1:
            return [task(self) for task in tasks]
        stop = threading.Event()

        def run(part):
            local = copy.copy(self)
            local.work = _pack.new_workspaces()
            out = []
            for task in part:
                if stop.is_set():
                    return out
                out.append(task(local))
            return out

        parts = [tasks[k::workers] for k in range(workers)]
        done = run_on_threads(run, parts, workers, stop)
        results = [None] * len(tasks)
        for k, part in enumerate(done):
            results[k::workers] = part
        return results

    def linear(self):
        """(A, B, the output of the map): the Jacobian and d y'/d(width) at the cycle."""
        par = self.par
        n = integrated_size(par, self.m + 3)  # the section's and the three settings
        st, _, jac, cols, _, out = _pack.one_period(self.work, self.m, par, self.y, n)
        return jac, cols[:, 0], out

    def fate(self, y, budget=RECOVERY_BUDGET, tol=RECOVERY_TOL, ball=None):
        """(status name, cycles): ``"cycle"`` once within tol of the cycle's first
        coordinate (or inside the scaled ball), else what ended the swing."""
        for k in range(1, budget + 1):
            st, y = self.step(y)
            if st == S.NOT_ON_SECTION and k == 1:
                return "not-a-peak", k  # at rest there the swing goes up, not down
            if st != 0:
                return S.by_code(st).name, k
            d = np.abs(y - self.y) / self.scale
            if (ball is not None and d.max() < ball) or (
                ball is None and abs(y[0] - self.y[0]) < tol
            ):
                return "cycle", k
        return "not-settled", budget


class _SwingMap(_Model):
    """A joint's cycle: pushed within the swing (at theta = 0), its basin over trigger
    states, its noise chain on the peak angle."""

    def disturbances(self) -> tuple:
        return tuple(_DISTURBANCES)

    def push_fate(self):
        """(when the push acts, the rate there, fate(dw))."""
        t0, rate = _zero_crossing(self.cycle)
        return t0, rate, lambda dw: _joint_push_fate(self, t0, dw)

    def basin_axes(self, n):
        """(names, first, second): the basin's default coordinates."""
        j, p = self.cycle.joint, self.cycle.pulse
        theta = np.linspace(0.02, 0.999 * j.braid_angle, n)
        pressure = np.linspace(p.p_nominal - p.delta_p, p.p_nominal + p.delta_p, n)
        return ("theta", "p_activation"), theta, pressure

    def indicators(self):
        """d(first indicator)/dy: the peak angle."""
        return np.eye(self.m)[0]

    def first_passage(self, std, noise, bins, nodes):
        return _swing_first_passage(self, std, noise or "delta_p", bins, nodes)


class _StepMap(_Model):
    """A walker's gait: pushed at heel strike, its basin over (theta, theta') after it,
    its noise chain on a mesh of the states noisy walks visit."""

    def disturbances(self) -> tuple:
        return (() if self.cycle.pulse is None else tuple(_DISTURBANCES)) + ("slope",)

    def push_fate(self):
        return 0.0, float(self.y[1]), lambda dw: _walker_push_fate(self, dw)

    def basin_axes(self, n):
        y0 = self.y
        theta = np.linspace(0.5 * y0[0], 1.5 * y0[0], n)
        return ("theta", "theta_rate"), theta, np.linspace(1.5 * y0[1], 0.5 * y0[1], n)

    def indicators(self):
        """d(step length)/dy: the step length 2 l sin(theta) after the step."""
        return 2.0 * self.cycle.plant.leg_length * math.cos(self.y[0]) * np.eye(self.m)[0]

    def first_passage(self, std, noise, bins, nodes):
        return _walker_first_passage(self, std, noise or "slope", nodes)


def _map_of(start, joint) -> _Model:
    """The map of the start's cycle (a Pulse: its cycle on ``joint``)."""
    cycle = find_limit_cycle(start, joint=joint) if isinstance(start, Pulse) else start
    if not isinstance(cycle, PeriodicOrbit):
        raise ParameterError(f"expected a LimitCycle or a Gait, got {type(cycle).__name__}")
    # the one place robustness asks which plant it holds: a joint's disturbances act
    # within its swing and its chain lives on the peak angle, a walker's at heel strike
    # and on the states after it
    return (_StepMap if cycle.kind == "walker" else _SwingMap)(cycle)


# --- the largest push -------------------------------------------------------------------------
@dataclass(frozen=True)
class Push:
    """The largest push a cycle survives: what :func:`largest_push` returns.

    Parameters
    ----------
    delta_omega : float
        The largest push in the direction of motion survived [rad/s].
    cycles_to_recover : int
        Cycles after it until the peak is within 1e-6 rad of Theta_F.
    stopping_push : float
        The push against the motion that leaves the joint at rest [rad/s].
    fate_beyond : str
        How the swing ends after a larger push (a status name).
    recovery : dict
        Cycles to recover from fractions (0.25, 0.5, 0.75, 1) of the largest push.
    push_time : float
        When the push acts, after the peak [s] (the joint's zero crossing; 0 for a walker).
    cycle : LimitCycle or Gait
        The cycle pushed.

    Examples
    --------
    >>> import pamjoint as pj
    >>> push = pj.largest_push(pj.Pulse(1.5e5, 0.4e5, 0.1))
    >>> round(push.stopping_push, 3), sorted(push.recovery)
    (1.106, [0.25, 0.5, 0.75, 1.0])
    """

    delta_omega: float
    cycles_to_recover: int
    stopping_push: float
    fate_beyond: str
    recovery: dict
    push_time: float  # s after the peak (the joint), 0 for a walker
    cycle: object = field(repr=False)

    def to_dict(self) -> dict:
        return {
            "delta_omega": self.delta_omega,
            "cycles_to_recover": self.cycles_to_recover,
            "stopping_push": self.stopping_push,
            "fate_beyond": self.fate_beyond,
            "recovery": {str(k): v for k, v in self.recovery.items()},
            "push_time": self.push_time,
        }


def _zero_crossing(cycle):
    """Time after the peak when theta crosses 0 going down, and the rate there."""
    kw = {"joint": cycle.joint, "theta0": cycle.amplitude_rad, "p0": cycle.p_activation}
    run = simulate(cycle.pulse, 0.5 * cycle.period, **kw)
    i = int(np.argmax(run.theta < 0.0))
    t = float(run.t[i - 1] - run.theta[i - 1] / run.omega[i - 1])
    for _ in range(4):  # Newton on theta(t) = 0
        end = simulate(cycle.pulse, t, **kw)
        t -= float(end.theta[-1] / end.omega[-1])
    end = simulate(cycle.pulse, t, **kw)
    return t, float(end.omega[-1])


def _joint_push_fate(model, t0, dw):
    """Fate of the cycle pushed by dw (positive: with the motion) at theta = 0."""
    c = model.cycle
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SimulationStopped)
        run = simulate(
            c.pulse,
            t0 + 2.0 * c.period,
            joint=c.joint,
            theta0=c.amplitude_rad,
            p0=c.p_activation,
            disturbances=[Impulse(t0, -dw)],
        )
    if run.status != "ok":
        return run.status, 0
    if run.trigger_times.size < 2:
        return "dies-out", 0
    k = int(np.searchsorted(run.t, run.trigger_times[1]))
    y = np.array([run.peaks[1], run.p_activation[min(k, run.t.size - 1)]])
    if abs(y[0] - c.amplitude_rad) < RECOVERY_TOL:
        return "cycle", 1
    fate, n = model.fate(y, RECOVERY_BUDGET - 1)
    return fate, n + 1


def _walker_push_fate(model, dw):
    y = model.y.copy()
    y[1] += -dw if y[1] < 0 else dw  # the stance leg's rate, with its motion
    return model.fate(y, RECOVERY_BUDGET)


def largest_push(
    start,
    *,
    joint: Joint | None = None,
    rtol: float = 1e-6,
    recovery: bool = True,
    scan: int = 32,
) -> Push:
    """The largest push (a change of the rate at the zero crossing) the cycle survives.

    Parameters
    ----------
    start : Pulse, LimitCycle or Gait
        The cycle: a Pulse (its cycle on ``joint``), a computed LimitCycle, or a walker's
        Gait.
    joint : Joint, optional
        The joint of a Pulse; the paper's Table I when omitted.
    rtol : float
        Relative width of the final bracket on the push (1e-12 .. 0.1).
    recovery : bool
        Also count the cycles to recover from 1/4, 1/2 and 3/4 of the push.
    scan : int
        Pushes tried evenly up to the first failing one found by doubling from the rate
        (and again while the first failure lies in the scan's lower half), so that bisection
        starts at the first failure; a failing interval narrower than 2/``scan`` of that
        push may go unseen (a walker's set of survived pushes can be ragged beyond it).

    Returns
    -------
    Push
        The push [rad/s], the cycles to recover from it, the rate there, what a larger
        push ends in.

    Examples
    --------
    >>> import pamjoint as pj
    >>> push = pj.largest_push(pj.Pulse(1.5e5, 0.4e5, 0.1))
    >>> print(f"{push.delta_omega:.2f} rad/s; beyond it: {push.fate_beyond}")
    13.40 rad/s; beyond it: overstretched
    """
    rtol = check_number("rtol", rtol, "", low=1e-12, high=0.1)
    scan = check_count("scan", scan, 2, 10000)
    model = _map_of(start, joint)
    t0, rate, fate = model.push_fate()
    stopping = abs(rate)
    lo, beyond = _first_failure(fate, abs(rate), scan, rtol)
    fractions = (0.25, 0.5, 0.75, 1.0) if recovery else (1.0,)
    recovery = {}
    for frac in fractions:
        f, n = fate(frac * lo)
        recovery[frac] = n if f == "cycle" else None
    return Push(lo, recovery[1.0], stopping, beyond, recovery, t0, model.cycle)


def _first_failure(fate, rate, scan, rtol):
    """(the largest push below the first failing one, that one's fate): doubling from the
    rate to a push that fails, ``scan`` pushes evenly up to it for the first failure, again
    up to that one while it lies in the lower half (so that the scan's spacing ends below
    1/16 of it), then bisection to ``rtol``."""
    known = {}

    def survives(dw):
        if dw not in known:
            known[dw] = fate(dw)[0]
        return known[dw] == "cycle"

    hi = max(rate, 1e-3)
    for _ in range(40):
        if not survives(hi):
            break
        hi *= 2.0
    else:
        raise NoLimitCycle(f"the cycle survived every push up to {hi:g} rad/s", "not-converged")
    for _ in range(20):
        pushes = [float(dw) for dw in np.linspace(0.0, hi, scan + 1)[1:]]  # ends at hi
        first = next(k for k, dw in enumerate(pushes) if not survives(dw))  # not just any
        lo, hi = (pushes[first - 1] if first else 0.0), pushes[first]
        if first >= scan // 2:
            break
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if survives(mid):
            lo = mid
        else:
            hi = mid
    return lo, known[hi]


def _grid(name, values):
    """A basin axis: one or more finite numbers."""
    try:
        grid = np.atleast_1d(np.asarray(values, float))
    except (TypeError, ValueError):
        grid = None
    if grid is None or grid.ndim != 1 or grid.size == 0 or not np.isfinite(grid).all():
        raise ParameterError(f"{name} must be one or more finite numbers, got {values!r}")
    return grid


# --- the basin of attraction ------------------------------------------------------------
def basin(start, *, joint: Joint | None = None, theta=None, second=None, n: int = 40):
    """The basin of attraction over a grid of section states.

    The joint: trigger states (theta [rad], P_AM [Pa]); a walker: (theta, theta') after
    heel strike, the other coordinates at the gait's values. Each cell's fate: ``cycle``
    (the map iterated enters a small ball around the cycle, inside which it contracts), or
    what ends the swing (``overstretched``, ``falls``, ``dies-out``, ``not-settled`` after
    200 cycles); ``not-a-peak`` where the state is no trigger state (from rest there the
    joint swings up, not down).

    Parameters
    ----------
    start : Pulse, LimitCycle or Gait
        The cycle (a Pulse: its cycle on ``joint``).
    joint : Joint, optional
        The joint of a Pulse; the paper's Table I when omitted.
    theta : 1-D array, optional
        The first coordinate's values [rad]: by default from 0.02 rad to the braid's angle
        (the joint) or +-50 % around the gait (a walker).
    second : 1-D array, optional
        The second coordinate's values: P_AM [Pa] over P_N +- dP (the joint), theta'
        [rad/s] +-50 % around the gait (a walker).
    n : int
        Cells along each default coordinate (2 .. 400).

    Returns
    -------
    xarray.Dataset
        ``fate`` (names in ``attrs['fates']``), ``cycles`` to settle, and
        ``attrs['area_fraction']``, the share of cells that reach the cycle.

    Examples
    --------
    >>> import pamjoint as pj
    >>> ds = pj.basin(pj.Pulse(1.5e5, 0.4e5, 0.1), n=8)
    >>> dict(ds.sizes), round(ds.attrs["area_fraction"], 2)
    ({'theta': 8, 'p_activation': 8}, 0.97)
    """
    n = check_count("n", n, 2, 400)
    model = _map_of(start, joint)
    y0 = model.y
    names, theta_axis, second_axis = model.basin_axes(n)
    theta = theta_axis if theta is None else theta
    second = second_axis if second is None else second
    theta, second = _grid("theta", theta), _grid(names[1], second)
    fates = ["cycle"] + [s.name for s in S.STATUSES if s.kind == "no-cycle"] + ["not-settled"]
    code = np.zeros((theta.size, second.size), np.int8)
    cycles = np.zeros_like(code, dtype=np.int16)
    for i, th in enumerate(theta):
        for k, s in enumerate(second):
            y = y0.copy()
            y[0], y[1] = th, s
            f, c = model.fate(y, ball=_BASIN_BALL)
            if f not in fates:
                fates.append(f)
            code[i, k], cycles[i, k] = fates.index(f), c
    import xarray as xr  # on use: importing it costs ~50 MB and 0.4 s

    ds = xr.Dataset(
        {"fate": ((names[0], names[1]), code), "cycles": ((names[0], names[1]), cycles)},
        coords={names[0]: theta, names[1]: second},
    )
    ds.attrs.update(
        fates=",".join(fates),
        area_fraction=float((code == 0).mean()),
        cycle_state=[float(v) for v in y0[:2]],
    )
    return ds


# --- the gait sensitivity norm ---------------------------------------------------------
_DISTURBANCES = {"width": 0, "delta_p": 2}  # their columns of the variational equations


def gait_sensitivity_norm(
    start, *, disturbance: str | None = None, joint: Joint | None = None, terms: int = 2000
) -> float:
    """Hobbelen and Wisse's gait sensitivity norm.

    The 2-norm of the indicators' response to a unit disturbance of one cycle: the peak
    angle [rad] and the period [s] (a walker: the step length [m] and the step time [s]).

    Parameters
    ----------
    start : Pulse, LimitCycle or Gait
        The cycle (a Pulse: its cycle on ``joint``).
    disturbance : str, optional
        ``width`` [s] (the default where there is a pulse) or ``delta_p`` [Pa] of one pulse,
        or (a walker) ``slope`` [rad] of one step, the default for Garcia's walker; the
        slope's sensitivities are central differences of the map (1e-5 rad).
    joint : Joint, optional
        The joint of a Pulse; the paper's Table I when omitted.
    terms : int
        Cycles of the response summed (1 .. 1e6).

    Returns
    -------
    float
        The norm, in the indicators' units per unit of the disturbance.

    Examples
    --------
    >>> import pamjoint as pj
    >>> print(f"{pj.gait_sensitivity_norm(pj.Pulse(1.5e5, 0.4e5, 0.1)):.3f}")
    0.509
    """
    terms = check_count("terms", terms, 1, 10**6)
    model = _map_of(start, joint)
    allowed = model.disturbances()
    disturbance = allowed[0] if disturbance is None else disturbance
    if disturbance not in allowed:
        raise ParameterError(
            f"disturbance must be one of {', '.join(allowed)}, got {disturbance!r}"
        )
    a, _, out = model.linear()
    m = model.m
    dt_dy, dt_dsettings = period_slopes(out, m)
    if disturbance == "slope":
        b, dt_de = _slope_sensitivity(model)
    else:
        col = _DISTURBANCES[disturbance]
        b = after_one_period(out, m)[2][:, col]
        dt_de = dt_dsettings[col]
    c = np.vstack([model.indicators(), dt_dy])
    total = dt_de**2
    x = b.copy()
    for _ in range(terms):
        g = c @ x
        total += float(g @ g)
        if np.abs(x).max() < 1e-14 * (1.0 + np.abs(b).max()):
            break
        x = a @ x
    return math.sqrt(total)


def _slope_sensitivity(model, h=1e-5):
    """(d y'/d slope, d T/d slope) of one step at the gait, by central differences."""
    ys, ts = [], []
    slope0 = model.cycle.plant.slope
    for slope in (slope0 + h, slope0 - h):
        par = _noisy_par(model, "slope", slope)
        st, y1, _, _, period, _ = _pack.one_period(
            model.work, model.m, par, model.y, base_size(par)
        )
        if st != 0:
            raise NoLimitCycle(
                f"the step on slope {slope:g} rad ends: {S.by_code(st).name}", S.by_code(st).name
            )
        ys.append(y1)
        ts.append(period)
    return (ys[0] - ys[1]) / (2.0 * h), (ts[0] - ts[1]) / (2.0 * h)


# --- the mean first passage time ------------------------------------------------------------
NOISES = {"delta_p": "Pa", "width": "s"}  # a joint's noisy settings and their units


def mean_first_passage(
    start,
    std: float,
    *,
    noise: str | None = None,
    joint: Joint | None = None,
    bins: int = 600,
    nodes: int = 9,
) -> float:
    """Mean number of cycles before failure (the swing runs away or dies out) under noise.

    The setting ``noise`` of every pulse is its value plus N(0, std^2) (clipped at zero);
    the answer comes from the Markov chain of the noisy map on the peak angle (``bins``
    cells up to the model's limit, Gauss-Hermite quadrature over the noise). The chain's
    state is the peak angle alone: the map's second multiplier is ~1e-8, so P_AM at a peak
    follows from the peak. For a walker's Gait the noise is on each step's ``slope`` (rough
    ground, as in Byl and Tedrake) or, for the pneumatic walker, on ``delta_p``; the chain
    lives on a mesh of the states after heel strike that noisy walks visit.

    Parameters
    ----------
    start : Pulse, LimitCycle or Gait
        The cycle (a Pulse: its cycle on ``joint``).
    std : float
        Standard deviation of the noise, in the setting's unit ([Pa], [s] or [rad]).
    noise : str, optional
        ``delta_p`` (the default for a joint), ``width``, or ``slope`` (the default for a
        walker).
    joint : Joint, optional
        The joint of a Pulse; the paper's Table I when omitted.
    bins : int
        Cells of the peak angle (10 .. 20000).
    nodes : int
        Gauss-Hermite nodes over the noise (1 .. 40).

    Returns
    -------
    float
        The mean first passage in cycles (``inf`` when no failure is reachable); figures
        this large are trustworthy to their order of magnitude.

    Examples
    --------
    >>> import math
    >>> import pamjoint as pj
    >>> math.floor(math.log10(pj.mean_first_passage(pj.Pulse(1.5e5, 0.4e5, 0.1), 1e5)))
    14
    """
    bins = check_count("bins", bins, 10, 20000)
    nodes = check_count("nodes", nodes, 1, 40)
    return _map_of(start, joint).first_passage(std, noise, bins, nodes)


def _swing_first_passage(model, std, noise, bins, nodes):
    """The chain of a joint's noisy map on the peak angle (:func:`mean_first_passage`)."""
    cycle = model.cycle
    if noise not in NOISES:
        raise ParameterError(f"noise must be one of {', '.join(NOISES)}, got {noise!r}")
    std = check_number("std", std, NOISES[noise], high=1e6)
    limit = cycle.joint.braid_angle
    edges = np.linspace(0.0, limit, bins + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    p_of = _slaved_pressure(model, centres)
    z, wts = np.polynomial.hermite_e.hermegauss(nodes)
    wts = wts / wts.sum()
    q = np.zeros((bins, bins))
    absorbed = np.zeros(bins)  # each cell's chance to fail in one cycle, summed, never 1 - sum
    values, node = distinct([max(0.0, setting(model.par, noise) + std * zk) for zk in z])
    pars = []
    for value in values:
        par = model.par.copy()
        set_setting(par, noise, value)
        pars.append(par)
    starts = [np.array([th, p_of[i]]) for i, th in enumerate(centres)]

    def compute(pairs):
        images = model.steps([_map_task(starts[i], pars[k]) for k, i in pairs])
        return [(st == 0 and 0.0 < y1[0] < limit, y1[0]) for st, y1 in images]

    inside, image = cell_images(compute, len(values), edges)
    inside, image = inside[node], image[node]  # each node's map (nodes clipped alike share)
    for k, wk in enumerate(wts):
        for i in range(bins):
            if inside[k, i]:
                q[i, min(int(image[k, i] / limit * bins), bins - 1)] += wk
            else:
                absorbed[i] += wk
    i0 = min(int(cycle.amplitude_rad / limit * bins), bins - 1)
    return absorption_time(q, absorbed, i0)


_WALKER_NOISES = {"slope": "rad", "delta_p": "Pa"}


def _noisy_par(model, noise, value):
    """The map's parameter vector with the noisy setting (slope or dP) at ``value``."""
    if noise == "slope":
        return model.cycle.plant.par_on_slope(model.cycle.pulse, value, 1e-10)
    par = model.par.copy()
    set_setting(par, "delta_p", max(0.0, value))
    return par


def _walker_first_passage(model, std, noise, nodes, cell=5e-4, walks=40, steps=200, seed=1):
    """Byl and Tedrake's chain on a mesh of the states the noisy walker visits: Monte
    Carlo walks find the visited region (thin: a gait's basin is a narrow strip), cells of
    ``cell`` (scaled) cover it, and each cell's centre is mapped under the noise's
    quadrature nodes; an image outside the mesh goes to its nearest cell, a fall is the
    failure state."""
    from scipy.sparse import coo_matrix
    from scipy.spatial import cKDTree

    if noise not in _WALKER_NOISES or (noise == "delta_p" and model.cycle.pulse is None):
        raise ParameterError(
            f"noise must be slope (or delta_p for the pneumatic walker), got {noise!r}"
        )
    std = check_number("std", std, _WALKER_NOISES[noise], high=1e6)
    base = model.cycle.plant.slope if noise == "slope" else model.cycle.pulse.delta_p
    scale = model.scale

    def key(y):
        return tuple(np.round(y / (cell * scale)).astype(int))

    rng = np.random.default_rng(seed)
    cells = dict.fromkeys([key(model.y)])
    for _ in range(walks):  # the region the noisy walks visit
        y = model.y.copy()
        for _ in range(steps):
            st, y = model.step(y, _noisy_par(model, noise, base + std * rng.standard_normal()))
            if st != 0:
                break
            cells.setdefault(key(y), None)
    keys = list(cells)
    index = {k: i for i, k in enumerate(keys)}
    centres = np.array(keys, float) * cell * scale
    z, wts = np.polynomial.hermite_e.hermegauss(nodes)
    wts = wts / wts.sum()
    n = len(keys)
    low = -math.inf if noise == "slope" else 0.0  # dP is clipped at zero
    values, node = distinct([max(low, base + std * zk) for zk in z])
    pars = [_noisy_par(model, noise, value) for value in values]
    computed = model.steps([_map_task(c, par) for par in pars for c in centres])
    images = [computed[node[k] * n + i] for k in range(len(z)) for i in range(n)]
    rows, cols, vals, outside = [], [], [], []
    for k, wk in enumerate(wts):
        for i in range(n):
            st, y1 = images[k * n + i]
            if st != 0:
                continue  # a fall: absorbed
            j = index.get(key(y1))
            if j is None:
                outside.append((i, y1 / (cell * scale), wk))
            else:
                rows.append(i)
                cols.append(j)
                vals.append(wk)
    if outside:  # an image off the mesh goes to its nearest cell (max-norm)
        _, near = cKDTree(centres / (cell * scale)).query([o[1] for o in outside], p=np.inf)
        rows += [o[0] for o in outside]
        cols += [int(j) for j in near]
        vals += [o[2] for o in outside]
    q = coo_matrix((vals, (rows, cols)), shape=(n, n)).tocsr()  # repeated entries add up
    absorbed = np.zeros(n)
    for k, wk in enumerate(wts):  # a fall's chance, summed
        for i in range(n):
            if images[k * n + i][0] != 0:
                absorbed[i] += wk
    return absorption_time(q, absorbed, index[key(model.y)])


def _map_task(y, par):
    """A task for ``_Model.steps``: the map once from y with par."""
    return lambda model: model.step(y, par)


def _slaved_pressure(model, thetas):
    """P_AM at a peak as a function of the peak: the map's image of (theta, P_N)."""
    pts = []
    for th in np.linspace(thetas.min(), thetas.max(), 40):
        st, y1 = model.step(np.array([th, model.y[1]]))
        if st == 0:
            pts.append(y1)
    pts = np.array(sorted(pts, key=lambda r: r[0]))
    return np.interp(thetas, pts[:, 0], pts[:, 1])


# --- over a grid -------------------------------------------------------------------------------
def robustness_map(
    p_nominal, delta_p, width, *, joint: Joint | None = None, delta_p_std=None, rtol=1e-3
):
    """The robustness figures over a grid of (P_N, dP) at one width.

    Parameters
    ----------
    p_nominal, delta_p : float or 1-D array
        The grid's nominal pressures and pressure rises [Pa].
    width : float
        The pulse width [s].
    joint : Joint, optional
        The joint; the paper's Table I when omitted.
    delta_p_std : float, optional
        With it, also the mean first passage under dP noise of this standard deviation [Pa].
    rtol : float
        The pushes' relative precision.

    Returns
    -------
    xarray.Dataset
        ``largest_push`` [rad/s], ``cycles_to_recover``, ``gait_sensitivity_norm`` (and
        ``mean_first_passage``) over ``p_nominal`` x ``delta_p``; NaN where there is no cycle.

    Examples
    --------
    >>> import pamjoint as pj
    >>> ds = pj.robustness_map([1.5e5, 2e5], [4e4, 5e4], 0.1)
    >>> dict(ds.sizes), round(float(ds.largest_push[0, 0]), 1)
    ({'p_nominal': 2, 'delta_p': 2}, 13.4)
    """
    joint = Joint.paper() if joint is None else joint
    pn = np.atleast_1d(np.asarray(p_nominal, float))
    dp = np.atleast_1d(np.asarray(delta_p, float))
    names = ["largest_push", "cycles_to_recover", "gait_sensitivity_norm"]
    if delta_p_std is not None:
        names.append("mean_first_passage")
    out = {k: np.full((pn.size, dp.size), np.nan) for k in names}
    for i, a in enumerate(pn):
        for k, b in enumerate(dp):
            try:
                cyc = find_limit_cycle(Pulse(a, b, width), joint=joint)
                push = largest_push(cyc, rtol=rtol, recovery=False, scan=4)
            except (NoLimitCycle, ParameterError):
                continue
            out["largest_push"][i, k] = push.delta_omega
            out["cycles_to_recover"][i, k] = push.cycles_to_recover or np.nan
            out["gait_sensitivity_norm"][i, k] = gait_sensitivity_norm(cyc)
            if delta_p_std is not None:
                out["mean_first_passage"][i, k] = mean_first_passage(cyc, delta_p_std)
    import xarray as xr  # on use: importing it costs ~50 MB and 0.4 s

    ds = xr.Dataset(
        {k: (("p_nominal", "delta_p"), v) for k, v in out.items()},
        coords={"p_nominal": pn, "delta_p": dp, "width": width},
    )
    ds["largest_push"].attrs.update(units="rad/s", long_name="largest push survived")
    ds["gait_sensitivity_norm"].attrs.update(long_name="gait sensitivity norm (width error)")
    ds.attrs["joint_p_max"] = joint.p_max
    return ds
