"""The search behind :func:`pamjoint.analysis.design.design`: the evaluator (a converged
cycle, its figures and their gradients, warm-started), SQP in variables scaled by the
start, the KKT multipliers (prices) at the answer, and the start along the target curve
(``docs/design.md`` says what each step does and why).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from itertools import product

import numpy as np

from ..errors import OutcomeError, ParameterError, Unreachable
from ..model.joint import Pulse
from ..progress import duration_text
from ._design_problem import (
    ACTIVE,
    COARSE,
    FD_STEP,
    FD_STEP_COSTLY,
    FEASIBLE,
    FIGURES,
    ONTO_TARGETS,
    PASSAGE_CAP,
    PULSE_SETTINGS,
    SAME_SETTINGS,
    SCAN,
    SCREEN_NEAR,
    SCREEN_ORDERS,
    STALLED,
    Problem,
    Requirement,
    exact_gradients,
    figures_of,
    passage_log,
    show,
)
from .limit_cycle import LimitCycle, find_limit_cycle


# --- evaluations: a converged cycle, its figures and their gradients ------------------------
@dataclass
class _Point:
    x: np.ndarray
    cycle: LimitCycle | None
    figures: dict = field(default_factory=dict)
    gradient: dict = field(default_factory=dict)  # name -> d figure / d x (SI)
    screened: bool = False  # its passage is the screening chain's (_Costly)


class _Costly:
    """The costly figures (pushes, passages) of the cycles a design meets, each computed
    once: a cycle of the same joint whose pulse settings lie within SAME_SETTINGS
    (relative) of one met before shares its figures. SLSQP's line search and the answer's
    evaluation come back to points that close, where a bisection or a chain of cells
    cannot tell the difference.

    A passage that is only required (not the objective) is screened first: the chain of
    SCREEN_BINS cells (the same quadrature) is kept where it lies SCREEN_ORDERS orders of
    magnitude from every bound on it (the requirement clearly met or clearly failed: the
    cells change it by well under one order), the full chain computed elsewhere. A
    difference along x is taken with the chain its point had."""

    def __init__(self, problem: Problem):
        self.problem = problem
        self.seen: list = []  # (joint, pulse settings, screened, figures)
        self.bounds = [r.bound for r in problem.constraints if r.name == "mean_first_passage"]
        if problem.objective == "mean_first_passage":
            self.bounds = []

    def of(self, cycle, names: set, screened: bool | None = False) -> tuple[dict, bool]:
        """(The costly figures ``names`` of ``cycle``, whether its passage is the screening
        chain's); ``screened`` None: screened where that stands, else as asked."""
        if screened is None:
            screened = "mean_first_passage" in names and bool(self.bounds) and self._stands(cycle)
        pulse = cycle.pulse
        settings = np.array([pulse.p_nominal, pulse.delta_p, pulse.width])
        for joint, met, was, figs in self.seen:
            if (
                names <= figs.keys()
                and was == screened
                and joint == cycle.joint
                and np.allclose(met, settings, rtol=SAME_SETTINGS, atol=0.0)
            ):
                return {k: figs[k] for k in names}, screened
        figs = figures_of(cycle, self.problem, names, screen=screened)
        self.seen.append((cycle.joint, settings, screened, figs))
        return {k: figs[k] for k in names}, screened

    def _stands(self, cycle) -> bool:
        """Whether the screening chain's passage stands at ``cycle``: not tried near a
        point where the full chain was needed (the line search's and the differences'
        points, where it would not stand either)."""
        pulse = cycle.pulse
        settings = np.array([pulse.p_nominal, pulse.delta_p, pulse.width])
        for joint, met, was, figs in self.seen:
            if (
                not was
                and joint == cycle.joint
                and np.allclose(met, settings, rtol=SCREEN_NEAR, atol=0.0)
                and not self._far(figs.get("mean_first_passage", math.nan))
            ):
                return False
        m = self.of(cycle, {"mean_first_passage"}, screened=True)[0]["mean_first_passage"]
        return self._far(m)

    def _far(self, m: float) -> bool:
        """m lies SCREEN_ORDERS orders of magnitude from every bound on the passage."""
        return all(abs(passage_log(m) - passage_log(b)) > SCREEN_ORDERS for b in self.bounds)


class _Evaluator:
    """Cycles at x, warm-started from the last one, with their figures and gradients;
    cached, so that SLSQP's separate calls for f, the constraints and their Jacobians cost
    one solve. ``costly``: the pushes and passages met so far (shared with another
    evaluator of the same design)."""

    def __init__(self, problem: Problem, costly: _Costly | None = None, screen: bool = True):
        self.problem = problem
        self.screen = screen  # False: every passage by the full chain (the answer's)
        self.costly = _Costly(problem) if costly is None else costly
        self.cache: dict = {}
        self.guess = None  # the last cycle's (peak, P_AM)
        self.pressures = None  # the last (P_N, dP) found for a held swing
        self.solves = 0

    def cycle(self, x, guess=None, gradients=False) -> LimitCycle | None:
        """The cycle at x (a joint's with the quadratures' sensitivities if ``gradients``),
        or None where there is none."""
        if self.problem.hold is not None:
            return self._held(x, gradients)
        plant, st = self.problem.build(x)
        pulse = Pulse(st["p_nominal"], st["delta_p"], st["width"])
        g = self.guess if guess is None else guess
        self.solves += 1
        if self.problem.walker is not None:
            from .gait import find_gait

            def solve(g):
                return find_gait(plant, pulse, guess=g)
        else:

            def solve(g):
                return find_limit_cycle(pulse, joint=plant, guess=g, gradients=gradients)

        for attempt in (g, None) if g is not None else (None,):
            try:  # a guess from far away may lead Newton astray: then the cold start
                return solve(attempt)
            except (OutcomeError, ParameterError):
                continue
        return None

    def _held(self, x, gradients) -> LimitCycle | None:
        """The cycle with the held swing at x: (P_N, dP) by Newton from the last ones."""
        from .inverse import settings_for

        joint, st = self.problem.build(x)
        amp, per = self.problem.hold
        self.solves += 1
        for guess in (self.pressures, None):
            try:
                c = settings_for(amp, per, st["width"], joint=joint, guess=guess, nearest=False)
            except (OutcomeError, ParameterError):
                continue
            (plo, phi), (dlo, dhi) = self.problem.pressure_box
            if plo <= c.pulse.p_nominal <= phi and dlo <= c.pulse.delta_p <= dhi:
                self.pressures = (c.pulse.p_nominal, c.pulse.delta_p)
                if gradients:  # the same fixed point again, with the quadratures' columns
                    g = _guess_of(c)
                    c = find_limit_cycle(c.pulse, joint=joint, guess=g, gradients=True)
                return c
            return None
        return None

    def at(self, x, gradients=True, costly=True) -> _Point:
        """The point at x; ``costly=False`` leaves out the pushes and passages (a coarse
        look), which a later call adds."""
        key = tuple(np.round(np.asarray(x, float), 15))
        point = self.cache.get(key)
        if point is None:
            cyc = self.cycle(x, gradients=self.problem.walker is None)
            point = _Point(np.array(x, float), cyc)
            if cyc is not None:
                point.figures = figures_of(cyc, self.problem)
                self.guess = _guess_of(cyc)
            self.cache[key] = point
        if point.cycle is None:
            return point
        missing = self.problem.costly() - set(point.figures)
        if costly and missing:
            figs, point.screened = self.costly.of(
                point.cycle, missing, None if self.screen else False
            )
            point.figures.update(figs)
        if gradients and not point.gradient:
            point.gradient = self._gradient(point)
        return point

    def _gradient(self, point: _Point) -> dict:
        """d figure / d x: exact along the pulse settings for SWING_FIGURES (a joint's),
        differences of converged cycles for the rest."""
        names, x0, cyc = self.problem.names, point.x, point.cycle
        costly = self.problem.costly()
        grad = {k: np.zeros(len(names)) for k in point.figures}
        guess = _guess_of(cyc)
        exact = {} if self.problem.walker is not None else exact_gradients(cyc, self.problem)
        for i, name in enumerate(names):
            h = FD_STEP * max(abs(x0[i]), 1e-12)
            moved = []
            for s in (+1.0, -1.0):
                x = x0.copy()
                x[i] += s * h
                if not self.problem.low[i] <= x[i] <= self.problem.high[i] * (1 + 1e-9):
                    moved.append(None)
                    continue
                c = self.cycle(x, guess)
                moved.append(None if c is None else (x[i], figures_of(c, self.problem)))
            _difference(grad, i, x0[i], point.figures, moved, skip=costly)
            if costly:
                self._costly_difference(grad, i, point, guess)
            for figure, value in exact.get(name, {}).items():
                grad[figure][i] = value
        return grad

    def _costly_difference(self, grad, i, point, guess):
        x = point.x.copy()
        h = FD_STEP_COSTLY * max(abs(x[i]), 1e-12)
        side = -1.0 if x[i] + h > self.problem.high[i] else 1.0
        x[i] += side * h
        c = self.cycle(x, guess)
        if c is None:
            return
        figs = self.costly.of(c, self.problem.costly(), point.screened)[0]
        for name in self.problem.costly():
            f1, f0 = figs[name], point.figures[name]
            if FIGURES[name].log:  # differenced in log10, returned in the figure's unit
                grad[name][i] = f0 * math.log(10) * (passage_log(f1) - passage_log(f0)) / (side * h)
            else:
                grad[name][i] = (f1 - f0) / (side * h)


def _guess_of(orbit):
    """Where the next solve near this cycle or gait starts: its section point."""
    return orbit.section_point(1e-10)


def _difference(grad, i, x0, f0, moved, skip=()):
    """Central (or one-sided) differences of the figures along variable i."""
    plus, minus = moved
    for name in grad:
        if name in skip:
            continue
        if plus and minus:
            grad[name][i] = (plus[1][name] - minus[1][name]) / (plus[0] - minus[0])
        elif plus or minus:
            xm, fm = plus or minus
            grad[name][i] = (fm[name] - f0[name]) / (xm - x0)


# --- SQP in variables scaled by the start ---------------------------------------------------
_FAILED = 1e3  # the scaled objective where a trial point has no cycle (the line search backs off)


def _residual_gradient(r: Requirement, point: _Point) -> np.ndarray:
    """d residual / d x [per SI unit of x]."""
    fig = FIGURES[r.name]
    g = point.gradient[r.name]
    if fig.log:
        v = point.figures[r.name]
        g = g / (max(v, 1.0) * math.log(10)) if 1.0 < v < PASSAGE_CAP else 0.0 * g
    g = g / fig.scale
    return -g if r.op == "<=" else g


class _Scaled:
    """The problem as SLSQP sees it: z = x / s, the objective over its start's size."""

    def __init__(self, problem: Problem, evaluator: _Evaluator, x0: np.ndarray):
        self.p, self.ev = problem, evaluator
        self.s = np.where(np.abs(x0) > 0, np.abs(x0), 1.0)
        start = evaluator.at(x0, gradients=False)
        self.f0 = abs(start.figures.get(problem.objective, 1.0)) or 1.0
        self.eq = [r for r in problem.constraints if r.op == "=="]
        self.ineq = [r for r in problem.constraints if r.op != "=="]

    def point(self, z, gradients=False) -> _Point:
        return self.ev.at(np.asarray(z) * self.s, gradients)

    def fun(self, z):
        p = self.point(z)
        return _FAILED if p.cycle is None else self.p.sense * p.figures[self.p.objective] / self.f0

    def jac(self, z):
        p = self.point(z, True)
        if p.cycle is None:
            return np.zeros_like(z)
        return self.p.sense * p.gradient[self.p.objective] * self.s / self.f0

    def values(self, z, reqs):
        p = self.point(z)
        if p.cycle is None:
            return -np.ones(len(reqs))
        return np.array([r.residual(p.figures[r.name]) - FIGURES[r.name].margin for r in reqs])

    def gradients(self, z, reqs):
        p = self.point(z, True)
        if p.cycle is None:
            return np.zeros((len(reqs), len(z)))
        return np.array([_residual_gradient(r, p) * self.s for r in reqs])

    def scipy_constraints(self):
        out = []
        for kind, reqs in (("eq", self.eq), ("ineq", self.ineq)):
            if reqs:
                out.append(
                    {
                        "type": kind,
                        "fun": lambda z, q=reqs: self.values(z, q),
                        "jac": lambda z, q=reqs: self.gradients(z, q),
                    }
                )
        return out


def _sqp(problem: Problem, evaluator: _Evaluator, x0: np.ndarray, max_iter: int):
    """SLSQP from x0: (the answer's x, iterations)."""
    from scipy.optimize import minimize

    sc = _Scaled(problem, evaluator, x0)
    bounds = list(zip(problem.low / sc.s, problem.high / sc.s, strict=True))
    ftol = 1e-4 if problem.costly() else 1e-10
    calls, best, stalled = [0], [math.inf], [0]
    started = time.perf_counter()

    def said(intermediate_result):
        calls[0] += 1
        z, f = intermediate_result.x, float(intermediate_result.fun)
        if problem.progress:
            each = (time.perf_counter() - started) / calls[0]
            print(
                f"design: iteration {calls[0]}, {problem.objective} "
                f"{f * sc.f0 * problem.sense:.6g} ({duration_text(each)} an iteration; at "
                f"most {max_iter - calls[0]} more, {duration_text(each * (max_iter - calls[0]))})",
                file=sys.stderr,
                flush=True,
            )
        # a noisy figure (the passage's chain bins) can hold SLSQP short of its aim inside
        # a bound it already meets, the line search backing off step after step: stop
        # when the iterate meets every requirement and the objective has stalled
        met = _violation(problem, sc.point(z))[0] <= FEASIBLE
        stalled[0] = stalled[0] + 1 if met and f >= best[0] - ftol * abs(f) else 0
        best[0] = min(best[0], f)
        if stalled[0] >= STALLED:
            raise StopIteration

    res = minimize(
        sc.fun,
        x0 / sc.s,
        jac=sc.jac,
        bounds=bounds,
        constraints=sc.scipy_constraints(),
        method="SLSQP",
        callback=said,
        options={"maxiter": max_iter, "ftol": ftol},
    )
    z = np.clip(res.x, problem.low / sc.s, problem.high / sc.s)
    if sc.eq:
        z = _onto_targets(sc, z)
    return z * sc.s, int(res.nit)


def _onto_targets(sc: _Scaled, z: np.ndarray) -> np.ndarray:
    """Gauss-Newton onto the exact targets from where SLSQP stopped: with a costly figure
    its loose ftol can leave a target missed by more than FEASIBLE. The least-norm step
    dz = -J^+ r keeps the point where it was but for the miss; kept only if it lessens
    the largest violation."""
    lo, hi = sc.p.low / sc.s, sc.p.high / sc.s
    worst = _violation(sc.p, sc.point(z))[0]
    for _ in range(ONTO_TARGETS):
        if worst <= FEASIBLE or sc.point(z).cycle is None:
            break
        r, jac = sc.values(z, sc.eq), sc.gradients(z, sc.eq)
        step = np.linalg.lstsq(jac, -r, rcond=None)[0]
        trial = np.clip(z + step, lo, hi)
        now = _violation(sc.p, sc.point(trial))[0]  # inf where there is no cycle
        if now >= worst:
            break
        z, worst = trial, now
    return z


def _violation(problem: Problem, point: _Point) -> tuple[float, Requirement | None]:
    """The largest violation (in units of each figure's scale) and its requirement."""
    if point.cycle is None:
        return math.inf, None
    worst, which = 0.0, None
    for r in problem.constraints:
        if r.name not in point.figures:  # a costly figure not yet computed
            continue
        res = r.residual(point.figures[r.name])
        v = abs(res) if r.op == "==" else max(0.0, -res)
        if v > worst:
            worst, which = v, r
    return worst, which


# --- KKT at the answer: the multipliers of the active requirements --------------------------
@dataclass(frozen=True)
class Met:
    """A requirement at the answer: its value, whether it is active, its price."""

    requirement: Requirement
    value: float
    active: bool
    multiplier: float  # d objective* / d bound (per decade of the bound for a log figure)
    price: str

    def to_dict(self) -> dict:
        r = self.requirement
        return {
            "name": r.name,
            "op": r.op,
            "bound": r.bound,
            "source": r.source,
            "value": self.value,
            "active": self.active,
            "multiplier": self.multiplier,
            "price": self.price,
        }


def kkt(problem: Problem, point: _Point):
    """(each constraint's Met, the bounds active, the relative KKT residual) at ``point``:
    the multipliers solve grad f = sum lambda_i grad h_i over the active set (lambda >= 0
    for inequalities) in variables scaled by x."""
    from scipy.optimize import lsq_linear

    s = np.where(np.abs(point.x) > 0, np.abs(point.x), 1.0)
    gf = problem.sense * point.gradient[problem.objective] * s
    rows, lows, which = [], [], []
    for r in problem.constraints:
        if r.op == "==" or r.residual(point.figures[r.name]) <= ACTIVE + 3 * FIGURES[r.name].margin:
            rows.append(_residual_gradient(r, point) * s)
            lows.append(-np.inf if r.op == "==" else 0.0)
            which.append(r)
    bounds_active = []
    for i, name in enumerate(problem.names):
        for sign, b in ((+1.0, problem.low[i]), (-1.0, problem.high[i])):
            if abs(point.x[i] - b) <= 1e-9 * max(abs(b), 1e-12):
                e = np.zeros(len(s))
                e[i] = sign * s[i]
                rows.append(e)
                lows.append(0.0)
                which.append(Requirement(name, ">=" if sign > 0 else "<=", float(b), "bound"))
                bounds_active.append(which[-1])
    lam = np.zeros(0)
    norm = float(np.linalg.norm(gf)) or 1.0
    if rows:
        a = np.array(rows).T
        lam = lsq_linear(a, gf, bounds=(np.array(lows), np.full(len(lows), np.inf))).x
        residual = float(np.linalg.norm(a @ lam - gf)) / norm
    else:
        residual = float(np.linalg.norm(gf)) / norm if np.any(gf) else 0.0
    price = dict(zip(which, lam, strict=True))
    f = point.figures[problem.objective]
    mets = []
    for r in problem.constraints:
        v = point.figures[r.name]
        active = r in price
        mult = _bound_multiplier(r, price.get(r, 0.0), problem.sense)
        mets.append(Met(r, v, active, mult, _price_text(r, mult, problem, f) if active else ""))
    return mets, bounds_active, residual


def _bound_multiplier(r: Requirement, lam: float, sense: int) -> float:
    """d objective* / d bound from the multiplier of its scaled residual."""
    fig = FIGURES[r.name]
    d = lam / fig.scale  # d (sense f*) / d (bound, tightened)
    if r.op == "<=":
        d = -d
    return sense * d


def _price_text(r: Requirement, mult: float, problem: Problem, f: float) -> str:
    """'1 % more mean_first_passage costs 0.3 % more free_air_nl_min'."""
    fig, obj = FIGURES[r.name], problem.objective
    if fig.log:
        step, what = (
            math.log10(1.01),
            f"1 % more {r.name}" if r.op != "<=" else f"1 % less {r.name}",
        )
        change = mult * step if r.op != "<=" else -mult * step
    elif r.bound != 0.0:
        step = 0.01 * abs(r.bound)
        word = "less" if r.op == "<=" else "more"
        what = f"1 % {word} {r.name}"
        change = mult * (step if r.op != "<=" else -step)
    else:
        step = fig.scale
        word = "less" if r.op == "<=" else "more"
        what = f"{show(step, fig.unit)} {word} {r.name}"
        change = mult * (step if r.op != "<=" else -step)
    # a difference of a noisy figure, or a price that one enters (any price of a problem
    # with a push or a passage in it, the targets' too): one digit
    d = 1 if fig.cost != "cycle" or problem.costly() else 2
    if r.op == "==":
        return f"{what}: {obj} changes by {100.0 * change / abs(f):+.{d}g} %"
    word = "more" if change > 0 else "less"
    return f"{what} costs {abs(100.0 * change / f):.{d}g} % {word} {obj}" if f else ""


# --- the start: along the target curve, at widths spread over their range -------------------
DEFAULT_BOUNDS = {"p_nominal": (1e3, None), "delta_p": (1e2, None), "width": (1e-3, 5.0)}
_DEFAULT_START = {"p_nominal": 1.5e5, "delta_p": 0.4e5, "width": 0.1}


def _target(problem: Problem, name: str):
    """The wanted value of a target (the middle of a range), or None."""
    rs = [r for r in problem.constraints if r.name == name and r.source == "target"]
    return float(np.mean([r.bound for r in rs])) if rs else None


def _base(problem: Problem) -> np.ndarray:
    out = []
    for i, name in enumerate(problem.names):
        plant = problem.joint if problem.walker is None else problem.walker
        v = _DEFAULT_START[name] if name in PULSE_SETTINGS else getattr(plant, name)
        out.append(min(max(v, problem.low[i]), problem.high[i]))
    return np.array(out, float)


def _candidates(problem: Problem, ev: _Evaluator) -> list:
    """Starts: a held swing at each of a few widths spread over their range (the pressures
    are solved for it where the point is evaluated), or the base point."""
    x0 = _base(problem)
    if problem.hold is None:
        return _coarse_start(problem, ev, x0)
    if "width" not in problem.names:
        return [x0]
    i = problem.names.index("width")
    lo, hi = max(problem.low[i], 5e-3), min(problem.high[i], 0.45 * problem.hold[1])
    out = []
    for w in np.geomspace(lo, hi, SCAN) if hi > lo else [problem.low[i]]:
        x = x0.copy()
        x[i] = w
        out.append(x)
    return out


def _coarse_start(problem: Problem, ev: _Evaluator, x0: np.ndarray) -> list:
    """The best point of a coarse grid over the free pulse settings (the cheap figures
    only): where the targets are ranges or a pulse setting is fixed."""
    axes = []
    for i, name in enumerate(problem.names):
        if name not in PULSE_SETTINGS:
            axes.append([x0[i]])
            continue
        hi = min(problem.high[i], 0.5 if name == "width" else problem.joint.p_max)
        lo = max(problem.low[i], 5e-3 if name == "width" else 1e3)
        axes.append(np.geomspace(lo, hi, COARSE) if hi > lo else [problem.low[i]])
    grid = [np.array(x, float) for x in product(*axes)]

    def rank(x):
        p = ev.at(x, gradients=False, costly=False)
        return _violation(problem, p)[0] if p.cycle is not None else math.inf

    return [min(grid, key=rank)]


def _pick(problem: Problem, ev: _Evaluator, xs: list) -> np.ndarray:
    """The start that meets the most (least violation), then has the best objective."""

    def rank(x):
        p = ev.at(x, gradients=False)
        worst = _violation(problem, p)[0]
        f = problem.sense * p.figures[problem.objective] if p.cycle is not None else math.inf
        return (worst > FEASIBLE, worst if worst > FEASIBLE else 0.0, f)

    best = min(xs, key=rank)
    if ev.at(best, gradients=False).cycle is None:
        raise Unreachable(_no_start(problem, xs))
    return best


def _no_start(problem: Problem, xs: list) -> str:
    if problem.hold is None:
        return "no limit cycle at the start setting; give other bounds or fixed settings"
    amp, per = problem.hold
    where = ""
    if "width" in problem.names:
        i = problem.names.index("width")
        where = f" at any width from {xs[0][i] * 1e3:.3g} to {xs[-1][i] * 1e3:.3g} ms"
    return (
        f"amplitude {amp:g} deg at period {per:g} s: no settings within P_N and dP's "
        f"bounds give it{where} (outside this joint's envelope)"
    )


@dataclass
class Outcome:
    choice: dict
    problem: Problem
    point: _Point
    worst: float
    which: Requirement | None
    iterations: int
    solves: int


def solve_problem(problem: Problem, choice: dict, max_iter: int, starts=()) -> Outcome:
    """One continuous design: the best start (of the scan and ``starts``, earlier answers
    as Outcome), SQP (along the held swing where the targets are exact), the better of the
    two; the answer's gradients in all the variables."""
    work = problem.reduced()
    ev = _Evaluator(work)
    extra = [
        np.array([_value_at(o.point.cycle, n) for n in work.names])
        for o in starts
        if o.point.cycle is not None
    ]
    try:
        x0 = _pick(work, ev, _candidates(work, ev) + extra)
    except (OutcomeError, ParameterError):
        if not choice:
            raise
        return Outcome(choice, problem, _Point(None, None), math.inf, None, 0, ev.solves)
    x, nit = _sqp(work, ev, x0, max_iter) if work.names else (x0, 0)
    point = ev.at(x, gradients=False)
    if (
        _violation(work, point)[0] > FEASIBLE
        and _violation(work, ev.at(x0, False))[0] < (_violation(work, point)[0])
    ):  # SQP lost its way: keep the start
        point = ev.at(x0, gradients=False)
    full = _Evaluator(problem, ev.costly, screen=False)
    c = point.cycle
    full.guess = None if c is None else _guess_of(c)
    if c is not None:
        x_full = np.array([_value_at(c, n) for n in problem.names])
        point = full.at(x_full, gradients=True)
    worst, which = _violation(problem, point)
    return Outcome(choice, problem, point, worst, which, nit, ev.solves + full.solves)


def _value_at(orbit, name: str) -> float:
    if name in PULSE_SETTINGS:
        return getattr(orbit.pulse, name)
    return getattr(orbit.plant, name)
