"""Design by optimisation (docs/design.md): the least air, or the most robustness, for a
wanted swing, under requirements, over the pulse settings, Joint fields and choices among
presets.

The problem in the variables x (the free pulse settings and Joint fields, SI)::

    minimise  f(x)             (free air, air per cycle, pneumatic power; or -robustness)
    subject to  Theta_F(x) = A,  T_F(x) = T          (targets; or ranges)
                h_i(x) >= 0      (the physical limits and the requirements)
                low <= x <= high

is solved by SQP (scipy's SLSQP) in variables scaled by the start. Along the pulse
settings the gradients of the figures that follow from a joint's fixed point (targets, air,
power, margins) are exact: the fixed point's sensitivities of the state and of the
quadratures from the variational equations (implicit function theorem,
``dy*/dx = (I - dP/dy)^-1 dP/dx``, carried by the kernels), through the figures' formulas
by the complex step. The multiplier, the slack and braid margins and every figure along a
Joint field are central differences of converged fixed points (forward differences with a
wider step for the Markov-chain and bisection figures, which are not smooth at the finest
scale). At the answer the Lagrange multipliers of the active requirements are solved from
the KKT stationarity condition, and its residual is reported.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field, replace
from itertools import product

import numpy as np

from ..errors import OutcomeError, ParameterError, Unreachable
from ..model.joint import FIELDS, Joint, Pulse
from ..progress import duration_text
from ..validate import check_count, check_instance, check_number, format_value
from .limit_cycle import LimitCycle, find_limit_cycle
from .periodic import air_figures

__all__ = ["FIGURES", "OBJECTIVES", "Design", "design"]


@dataclass(frozen=True)
class Figure:
    """A figure of a cycle a design can aim at or require."""

    unit: str
    what: str
    better: int  # +1: larger is better, -1: smaller
    scale: float  # a change that matters, in ``unit`` (the constraints' scaling)
    cost: str = "cycle"  # "cycle": from the cycle; "push", "passage": a computation each
    log: bool = False  # constrained and differenced in log10
    margin: float = 0.0  # its noise (units of scale): SQP aims this far inside a bound,
    # and within 3 times it of the bound a requirement counts as active


FIGURES = {
    "amplitude_deg": Figure("deg", "the peak angle Theta_F", +1, 1.0),
    "period": Figure("s", "the period T_F", +1, 0.01),
    "free_air_nl_min": Figure("NL/min", "free air taken from the high line", -1, 0.01),
    "air_mg_per_cycle": Figure("mg", "air mass per cycle", -1, 0.01),
    "pneumatic_power_mW": Figure("mW", "the exergy of that air per second", -1, 0.01),
    "power_mW": Figure("mW", "mechanical power Q, eq. (10)", -1, 0.01),
    "multiplier": Figure("", "the return map's dominant multiplier (real part)", -1, 0.01),
    "multiplier_modulus": Figure("", "its modulus", -1, 0.01),
    "largest_push": Figure(
        "rad/s", "the largest push the cycle survives", +1, 0.1, "push", margin=1e-3
    ),
    "mean_first_passage": Figure(
        "cycles", "mean cycles to failure under the noise", +1, 0.1, "passage", True, 0.1
    ),
    "speed": Figure("m/s", "a walker's speed", +1, 0.01),
    "step_length": Figure("m", "a walker's step length", +1, 1e-3),
    "cost_of_transport": Figure("", "a walker's mechanical cost of transport", -1, 0.01),
    "width_margin": Figure("s", "T_F/2 - dt (the working area's edge)", +1, 0.01),
    "pressure_margin": Figure("Pa", "P_max - P_N - dP", +1, 1e4),
    "slack_margin": Figure("deg", "the angle left before a muscle goes slack", +1, 1.0),
    "braid_margin": Figure("deg", "the angle left to the braid's limit", +1, 1.0),
}
# what a walker's gait has (``period`` is its step period, ``air_mg_per_cycle`` per step)
WALKER_FIGURES = (
    "period",
    "speed",
    "step_length",
    "cost_of_transport",
    "free_air_nl_min",
    "air_mg_per_cycle",
    "pneumatic_power_mW",
    "multiplier",
    "multiplier_modulus",
    "width_margin",
    "pressure_margin",
)
JOINT_FIGURES = tuple(k for k in FIGURES if k not in ("speed", "step_length", "cost_of_transport"))
# the CLI's words for the objectives
OBJECTIVES = {
    "free-air": "free_air_nl_min",
    "air-per-cycle": "air_mg_per_cycle",
    "pneumatic-power": "pneumatic_power_mW",
    "largest-push": "largest_push",
    "mean-first-passage": "mean_first_passage",
}
# what always holds: the paper's working area, taut muscles inside the braid, stable
PHYSICAL = (
    ("width_margin", ">=", 0.0),
    ("pressure_margin", ">=", 0.0),
    ("slack_margin", ">=", 0.0),
    ("braid_margin", ">=", 0.0),
    ("multiplier_modulus", "<=", 1.0),
)
PULSE_SETTINGS = {"p_nominal": "Pa", "delta_p": "Pa", "width": "s"}
PASSAGE_CAP = 1e15  # cycles: a mean first passage beyond counts as this (order of magnitude)
_FD_STEP = 1e-4  # relative step of the central differences of cheap figures
_FD_STEP_COSTLY = 2e-2  # ... of the forward differences of pushes and passages
_COMPLEX_STEP = 1e-30  # the complex step of the exact derivatives of the figures' formulas
_FOLD_COND = 1e8  # d(Theta_F, T_F)/d(P_N, dP) this ill-conditioned: a fold of the held swing
_SCAN = 8  # widths tried for the start
_COARSE = 7  # values of each free pulse setting on the coarse grid of a start
_FEASIBLE = 1e-6  # violation allowed at the answer, in units of each figure's scale
_STALLED = 3  # SQP iterations without progress on a feasible point: the answer
_ONTO_TARGETS = 4  # Gauss-Newton steps onto the exact targets after SQP
_ACTIVE = 1e-4  # a requirement this close to its bound (same units) is active


# --- the problem ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Requirement:
    """``name op bound``: a figure of the cycle against a bound (``>=``, ``<=`` or ``==``)."""

    name: str
    op: str
    bound: float
    source: str = "requirement"  # "target", "physical", "requirement" or "bound"

    def __str__(self) -> str:
        unit = FIGURES[self.name].unit if self.name in FIGURES else unit_of(self.name)
        return f"{self.name} {self.op} {_show(self.bound, unit)}"

    def residual(self, value: float) -> float:
        """>= 0 when met (== : signed), in units of the figure's scale (log10 for logs)."""
        fig = FIGURES.get(self.name)
        scale = fig.scale if fig else 1.0
        if fig is not None and fig.log:
            value, bound = _log(value), _log(self.bound)
        else:
            bound = self.bound
        r = (value - bound) / scale
        return -r if self.op == "<=" else r


def _log(v: float) -> float:
    return math.log10(min(max(v, 1.0), PASSAGE_CAP))


def unit_of(name: str) -> str:
    from ..model.walkers import PNEUMATIC_BOUNDS

    if name in PULSE_SETTINGS:
        return PULSE_SETTINGS[name]
    if name in FIELDS:
        return FIELDS[name].unit
    return PNEUMATIC_BOUNDS[name][0] if name in PNEUMATIC_BOUNDS else ""


def _show(value: float, unit: str, digits: int = 4) -> str:
    if unit == "Pa":
        return f"{value / 1e3:.{digits}g} kPa"
    if unit in ("s", "m") and abs(value) < 1.0:
        return f"{value * 1e3:.{digits}g} m{unit}"
    return f"{value:.{digits}g} {unit}".rstrip()


def parse_requirement(text) -> Requirement:
    """``"mean_first_passage>=1e6"``, ``"multiplier<=0.9"``, ``"largest_push>=1.5rad/s"``."""
    from ..units import parse_quantity

    if isinstance(text, Requirement):
        return text
    if isinstance(text, tuple) and len(text) == 3:
        name, op, value = text
    else:
        s = str(text).replace(" ", "")
        op = ">=" if ">=" in s else "<=" if "<=" in s else None
        if op is None:
            raise ParameterError(f"require must be NAME>=VALUE or NAME<=VALUE, got {str(text)!r}")
        name, value = s.split(op, 1)
    if name not in FIGURES:
        raise ParameterError(
            f"require: unknown figure {name!r}; one of {', '.join(FIGURES)} (got {str(text)!r})"
        )
    if op not in (">=", "<="):
        raise ParameterError(f"require: the comparison must be >= or <=, got {op!r}")
    unit = FIGURES[name].unit
    value = parse_quantity(value, "" if unit in ("cycles", "NL/min", "mg", "mW") else unit, name)
    return Requirement(name, op, check_number(name, value, unit, low_open=False, low=-1e300))


@dataclass
class _Problem:
    joint: Joint
    names: list  # the free variables
    low: np.ndarray
    high: np.ndarray
    fixed: dict  # pulse settings held
    objective: str
    sense: int  # +1 minimise, -1 maximise
    constraints: list  # Requirement, the targets first
    noise: tuple  # (setting, std) of mean_first_passage
    progress: bool = False
    hold: tuple | None = None  # (Theta_F [deg], T_F [s]) held by Newton on (P_N, dP)
    walker: object = None  # a PneumaticWalker: the variables' fields are its
    pressure_box: tuple = ()  # then (P_N and dP's bounds), which are no variables

    def costly(self) -> set:
        used = {r.name for r in self.constraints} | {self.objective}
        return {n for n in used if FIGURES[n].cost != "cycle"}

    def build(self, x) -> tuple[Joint, dict]:
        """The joint and the pulse settings (those held by ``hold`` missing) at x."""
        values = dict(zip(self.names, map(float, x), strict=True))
        settings = {k: values.pop(k, self.fixed.get(k)) for k in PULSE_SETTINGS}
        plant = self.joint if self.walker is None else self.walker
        return (plant.replace(**values) if values else plant), settings

    def reduced(self) -> _Problem:
        """With exact targets for both and P_N, dP free: the same problem with (P_N, dP)
        solved for the targets at every point (Newton on the fixed point's sensitivities),
        so that SQP moves along the settings that give the wanted swing."""
        targets = {r.name: r for r in self.constraints if r.source == "target"}
        exact = [targets.get(n) for n in ("amplitude_deg", "period")]
        if (
            self.walker is not None
            or any(r is None or r.op != "==" for r in exact)
            or not {
                "p_nominal",
                "delta_p",
            }
            <= set(self.names)
        ):
            return self
        keep = [i for i, n in enumerate(self.names) if n not in ("p_nominal", "delta_p")]
        box = tuple((self.low[i], self.high[i]) for i in range(2))
        return replace(
            self,
            names=[self.names[i] for i in keep],
            low=self.low[keep],
            high=self.high[keep],
            constraints=[r for r in self.constraints if r.source != "target"],
            hold=(exact[0].bound, exact[1].bound),
            pressure_box=box,
        )


def _gait_figures(gait) -> dict:
    """The figures of WALKER_FIGURES of a walker's gait."""
    air, pulse = gait.air, gait.pulse
    figs = {
        "period": gait.step_period,
        "speed": gait.speed,
        "step_length": gait.step_length,
        "cost_of_transport": gait.cost_of_transport,
        "free_air_nl_min": air["free_air_nl_min"],
        "air_mg_per_cycle": air["air_mg_per_step"],
        "pneumatic_power_mW": air["pneumatic_power_mW"],
        "multiplier": gait.multiplier,
        "multiplier_modulus": gait.multiplier_modulus,
        "width_margin": 0.5 * gait.step_period - pulse.width,
        "pressure_margin": gait.walker.joint.p_max - pulse.p_nominal - pulse.delta_p,
    }
    return {k: float(v) for k, v in figs.items()}


def _swing_figures(joint: Joint, amplitude, period, p_nominal, delta_p, width, mass, power_mw):
    """The figures that follow from the fixed point's swing, period and quadratures and
    the pulse settings (also evaluated on complex numbers: their exact derivatives by the
    complex step)."""
    air = air_figures(
        p_nominal,
        delta_p,
        mass,
        period,
        1e-3 * power_mw,
        gas_constant=joint.gas_constant,
        gas_temperature=joint.gas_temperature,
        ambient_pressure=joint.ambient_pressure,
    )
    return {
        "amplitude_deg": amplitude / (math.pi / 180.0),  # what math.degrees computes
        "period": period,
        "free_air_nl_min": air["free_air_nl_min"],
        "air_mg_per_cycle": air["air_mg_per_cycle"],
        "pneumatic_power_mW": air["pneumatic_power_mW"],
        "power_mW": power_mw,
        "width_margin": 0.5 * period - width,
        "pressure_margin": joint.p_max - p_nominal - delta_p,
    }


SWING_FIGURES = tuple(_swing_figures(Joint.paper(), *(1.0,) * 7))  # their names


def _figures(cycle, problem: _Problem, costly=()) -> dict:
    """Every figure of FIGURES a cycle has without further work, and the costly ones asked."""
    from .robustness import largest_push, mean_first_passage

    if problem.walker is not None:
        return _gait_figures(cycle)
    joint = cycle.joint
    extent = math.degrees(max(cycle.amplitude_rad, -cycle.theta_min))
    figs = _swing_figures(joint, *_primitives(cycle))
    figs.update(
        {
            "multiplier": cycle.multiplier,
            "multiplier_modulus": cycle.multiplier_modulus,
            "slack_margin": math.degrees(joint.slack_angle_at(cycle.pulse.p_nominal)) - extent,
            "braid_margin": math.degrees(min(joint.braid_angle, math.pi)) - extent,
        }
    )
    if "largest_push" in costly:
        figs["largest_push"] = largest_push(cycle, recovery=False).delta_omega
    if "mean_first_passage" in costly:
        setting, std = problem.noise
        figs["mean_first_passage"] = min(mean_first_passage(cycle, std, noise=setting), PASSAGE_CAP)
    return {k: float(v) for k, v in figs.items()}


def _primitives(cycle, tangent=None) -> tuple:
    """(Theta_F, T_F, P_N, dP, dt, air mass, Q [mW]) of a cycle; with ``tangent`` (one of
    the pulse settings) each moved by i h times its fixed-point sensitivity to it."""
    pulse = cycle.pulse
    values = [
        cycle.amplitude_rad,
        cycle.period,
        pulse.p_nominal,
        pulse.delta_p,
        pulse.width,
        cycle.air_mass_high,
        1e-3 * cycle.power_mW * cycle.period,  # the work per cycle [J]
    ]
    if tangent is not None:
        s = cycle.fixed_point_sensitivity
        own = {k: float(k == tangent) for k in PULSE_SETTINGS}
        slopes = [s["amplitude_rad"][tangent], s["period"][tangent], own["p_nominal"]]
        slopes += [own["delta_p"], own["width"], s["air_mass_high"][tangent], s["work"][tangent]]
        values = [v + 1j * _COMPLEX_STEP * d for v, d in zip(values, slopes, strict=True)]
    work = values.pop()
    if tangent is None:
        return (*values, cycle.power_mW)
    return (*values, 1e3 * work / values[1])


def _exact_gradients(cycle, problem: _Problem) -> dict:
    """d figure / d (pulse settings that are variables) of SWING_FIGURES, exact: the
    fixed point's sensitivities (kernels) through the figures' formulas by the complex
    step. In a held swing the width moves (P_N, dP) along the held targets:
    d/d dt + d/d(P_N, dP) . d(P_N, dP)/d dt, with d(P_N, dP)/d dt = -A^-1 b from the
    sensitivities of (Theta_F, T_F)."""
    joint = cycle.joint
    per_setting = {}
    for name in PULSE_SETTINGS:
        figs = _swing_figures(joint, *_primitives(cycle, tangent=name))
        per_setting[name] = {k: float(np.imag(v)) / _COMPLEX_STEP for k, v in figs.items()}
    if problem.hold is not None:
        s = cycle.fixed_point_sensitivity
        a = [[s[q]["p_nominal"], s[q]["delta_p"]] for q in ("amplitude_rad", "period")]
        a, b = np.array(a), np.array([s[q]["width"] for q in ("amplitude_rad", "period")])
        rows = np.linalg.norm(a, axis=1, keepdims=True)
        if not np.all(rows > 0) or np.linalg.cond(a / rows) > _FOLD_COND:
            return {}  # at a fold of the swing over (P_N, dP): the differences instead
        dpn, ddp = -np.linalg.solve(a, b)
        d = per_setting
        per_setting = {
            "width": {
                k: d["width"][k] + d["p_nominal"][k] * dpn + d["delta_p"][k] * ddp
                for k in SWING_FIGURES
            }
        }
    return per_setting


# --- evaluations: a converged cycle, its figures and their gradients ------------------------
@dataclass
class _Point:
    x: np.ndarray
    cycle: LimitCycle | None
    figures: dict = field(default_factory=dict)
    gradient: dict = field(default_factory=dict)  # name -> d figure / d x (SI)


class _Evaluator:
    """Cycles at x, warm-started from the last one, with their figures and gradients;
    cached, so that SLSQP's separate calls for f, the constraints and their Jacobians cost
    one solve."""

    def __init__(self, problem: _Problem):
        self.problem = problem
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
                point.figures = _figures(cyc, self.problem)
                self.guess = _guess_of(cyc)
            self.cache[key] = point
        if point.cycle is None:
            return point
        missing = self.problem.costly() - set(point.figures)
        if costly and missing:
            point.figures.update(_figures(point.cycle, self.problem, missing))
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
        exact = {} if self.problem.walker is not None else _exact_gradients(cyc, self.problem)
        for i, name in enumerate(names):
            h = _FD_STEP * max(abs(x0[i]), 1e-12)
            moved = []
            for s in (+1.0, -1.0):
                x = x0.copy()
                x[i] += s * h
                if not self.problem.low[i] <= x[i] <= self.problem.high[i] * (1 + 1e-9):
                    moved.append(None)
                    continue
                c = self.cycle(x, guess)
                moved.append(None if c is None else (x[i], _figures(c, self.problem)))
            _difference(grad, i, x0[i], point.figures, moved, skip=costly)
            if costly:
                self._costly_difference(grad, i, point, guess)
            for figure, value in exact.get(name, {}).items():
                grad[figure][i] = value
        return grad

    def _costly_difference(self, grad, i, point, guess):
        x = point.x.copy()
        h = _FD_STEP_COSTLY * max(abs(x[i]), 1e-12)
        side = -1.0 if x[i] + h > self.problem.high[i] else 1.0
        x[i] += side * h
        c = self.cycle(x, guess)
        if c is None:
            return
        figs = _figures(c, self.problem, self.problem.costly())
        for name in self.problem.costly():
            f1, f0 = figs[name], point.figures[name]
            if FIGURES[name].log:  # differenced in log10, returned in the figure's unit
                grad[name][i] = f0 * math.log(10) * (_log(f1) - _log(f0)) / (side * h)
            else:
                grad[name][i] = (f1 - f0) / (side * h)


def _guess_of(orbit):
    """Where the next solve near this cycle or gait starts."""
    if hasattr(orbit, "amplitude_rad"):
        return (orbit.amplitude_rad, orbit.p_activation)
    return np.asarray(orbit.state)[[0, 2, 3, 4, 5]]  # theta, theta', phi', p_1, p_2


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

    def __init__(self, problem: _Problem, evaluator: _Evaluator, x0: np.ndarray):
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


def _sqp(problem: _Problem, evaluator: _Evaluator, x0: np.ndarray, max_iter: int):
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
        met = _violation(problem, sc.point(z))[0] <= _FEASIBLE
        stalled[0] = stalled[0] + 1 if met and f >= best[0] - ftol * abs(f) else 0
        best[0] = min(best[0], f)
        if stalled[0] >= _STALLED:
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
    its loose ftol can leave a target missed by more than _FEASIBLE. The least-norm step
    dz = -J^+ r keeps the point where it was but for the miss; kept only if it lessens
    the largest violation."""
    lo, hi = sc.p.low / sc.s, sc.p.high / sc.s
    worst = _violation(sc.p, sc.point(z))[0]
    for _ in range(_ONTO_TARGETS):
        if worst <= _FEASIBLE or sc.point(z).cycle is None:
            break
        r, jac = sc.values(z, sc.eq), sc.gradients(z, sc.eq)
        step = np.linalg.lstsq(jac, -r, rcond=None)[0]
        trial = np.clip(z + step, lo, hi)
        now = _violation(sc.p, sc.point(trial))[0]  # inf where there is no cycle
        if now >= worst:
            break
        z, worst = trial, now
    return z


def _violation(problem: _Problem, point: _Point) -> tuple[float, Requirement | None]:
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


def _kkt(problem: _Problem, point: _Point):
    """(each constraint's Met, the bounds active, the relative KKT residual) at ``point``:
    the multipliers solve grad f = sum lambda_i grad h_i over the active set (lambda >= 0
    for inequalities) in variables scaled by x."""
    from scipy.optimize import lsq_linear

    s = np.where(np.abs(point.x) > 0, np.abs(point.x), 1.0)
    gf = problem.sense * point.gradient[problem.objective] * s
    rows, lows, which = [], [], []
    for r in problem.constraints:
        if (
            r.op == "=="
            or r.residual(point.figures[r.name]) <= _ACTIVE + 3 * FIGURES[r.name].margin
        ):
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


def _price_text(r: Requirement, mult: float, problem: _Problem, f: float) -> str:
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
        what = f"{_show(step, fig.unit)} {word} {r.name}"
        change = mult * (step if r.op != "<=" else -step)
    # a difference of a noisy figure, or a price that one enters (any price of a problem
    # with a push or a passage in it, the targets' too): one digit
    d = 1 if fig.cost != "cycle" or problem.costly() else 2
    if r.op == "==":
        return f"{what}: {obj} changes by {100.0 * change / abs(f):+.{d}g} %"
    word = "more" if change > 0 else "less"
    return f"{what} costs {abs(100.0 * change / f):.{d}g} % {word} {obj}" if f else ""


# --- the start: along the target curve, at widths spread over their range -------------------
_DEFAULT_BOUNDS = {"p_nominal": (1e3, None), "delta_p": (1e2, None), "width": (1e-3, 5.0)}
_DEFAULT_START = {"p_nominal": 1.5e5, "delta_p": 0.4e5, "width": 0.1}


def _target(problem: _Problem, name: str):
    """The wanted value of a target (the middle of a range), or None."""
    rs = [r for r in problem.constraints if r.name == name and r.source == "target"]
    return float(np.mean([r.bound for r in rs])) if rs else None


def _base(problem: _Problem) -> np.ndarray:
    out = []
    for i, name in enumerate(problem.names):
        plant = problem.joint if problem.walker is None else problem.walker
        v = _DEFAULT_START[name] if name in PULSE_SETTINGS else getattr(plant, name)
        out.append(min(max(v, problem.low[i]), problem.high[i]))
    return np.array(out, float)


def _candidates(problem: _Problem, ev: _Evaluator) -> list:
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
    for w in np.geomspace(lo, hi, _SCAN) if hi > lo else [problem.low[i]]:
        x = x0.copy()
        x[i] = w
        out.append(x)
    return out


def _coarse_start(problem: _Problem, ev: _Evaluator, x0: np.ndarray) -> list:
    """The best point of a coarse grid over the free pulse settings (the cheap figures
    only): where the targets are ranges or a pulse setting is fixed."""
    axes = []
    for i, name in enumerate(problem.names):
        if name not in PULSE_SETTINGS:
            axes.append([x0[i]])
            continue
        hi = min(problem.high[i], 0.5 if name == "width" else problem.joint.p_max)
        lo = max(problem.low[i], 5e-3 if name == "width" else 1e3)
        axes.append(np.geomspace(lo, hi, _COARSE) if hi > lo else [problem.low[i]])
    grid = [np.array(x, float) for x in product(*axes)]

    def rank(x):
        p = ev.at(x, gradients=False, costly=False)
        return _violation(problem, p)[0] if p.cycle is not None else math.inf

    return [min(grid, key=rank)]


def _pick(problem: _Problem, ev: _Evaluator, xs: list) -> np.ndarray:
    """The start that meets the most (least violation), then has the best objective."""

    def rank(x):
        p = ev.at(x, gradients=False)
        worst = _violation(problem, p)[0]
        f = problem.sense * p.figures[problem.objective] if p.cycle is not None else math.inf
        return (worst > _FEASIBLE, worst if worst > _FEASIBLE else 0.0, f)

    best = min(xs, key=rank)
    if ev.at(best, gradients=False).cycle is None:
        raise Unreachable(_no_start(problem, xs))
    return best


def _no_start(problem: _Problem, xs: list) -> str:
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
class _Outcome:
    choice: dict
    problem: _Problem
    point: _Point
    worst: float
    which: Requirement | None
    iterations: int
    solves: int


def _solve_problem(problem: _Problem, choice: dict, max_iter: int, starts=()) -> _Outcome:
    """One continuous design: the best start (of the scan and ``starts``, earlier answers
    as _Outcome), SQP (along the held swing where the targets are exact), the better of the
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
        return _Outcome(choice, problem, _Point(None, None), math.inf, None, 0, ev.solves)
    x, nit = _sqp(work, ev, x0, max_iter) if work.names else (x0, 0)
    point = ev.at(x, gradients=False)
    if (
        _violation(work, point)[0] > _FEASIBLE
        and _violation(work, ev.at(x0, False))[0] < (_violation(work, point)[0])
    ):  # SQP lost its way: keep the start
        point = ev.at(x0, gradients=False)
    full = _Evaluator(problem)
    c = point.cycle
    full.guess = None if c is None else _guess_of(c)
    if c is not None:
        x_full = np.array([_value_at(c, n) for n in problem.names])
        point = full.at(x_full, gradients=True)
    worst, which = _violation(problem, point)
    return _Outcome(choice, problem, point, worst, which, nit, ev.solves + full.solves)


def _value_at(orbit, name: str) -> float:
    if name in PULSE_SETTINGS:
        return getattr(orbit.pulse, name)
    return getattr(orbit.joint if hasattr(orbit, "joint") else orbit.walker, name)


# --- the answer ---------------------------------------------------------------------------
@dataclass
class Design:
    """A design: the settings and fields that meet the targets and requirements at the best
    objective, with the prices of the active requirements. Build it with :func:`design`.

    Parameters
    ----------
    objective : str
        The figure optimised (a key of :data:`FIGURES`).
    sense : int
        +1 when it is minimised, -1 when maximised.
    value : float
        Its value at the answer.
    cycle : LimitCycle
        The limit cycle at the answer (``cycle.pulse``, ``cycle.joint``).
    changed : dict
        The Joint fields the design chose (free fields and the chosen presets').
    choice : dict
        The option taken in each group of ``choices``.
    figures : dict
        Every figure of :data:`FIGURES` computed at the answer.
    requirements : list of Met
        Targets, physical limits and requirements: value, active, multiplier, price.
    bounds_active : list of Requirement
        The variables' bounds the answer lies on.
    kkt_residual : float
        The norm of (grad f - sum lambda_i grad h_i) over the norm of grad f, on the
        active set.
    iterations, solves : int
        SQP iterations and limit cycles solved (all choices together).
    candidates : list of dict
        Each choice's objective (None: no feasible design).
    front : list of dict or None
        The Pareto front asked for with ``pareto=``.

    Examples
    --------
    >>> import pamjoint as pj
    >>> d = pj.design(10.0, 0.8, fixed={"width": 0.1})
    >>> d.status, [m.requirement.name for m in d.requirements if m.active]
    ('optimal', ['amplitude_deg', 'period'])
    >>> print(d.text().splitlines()[1])
      settings: P_N 148 kPa, dP 51.7 kPa, dt 100 ms
    """

    objective: str
    sense: int
    value: float
    cycle: LimitCycle = field(repr=False)
    changed: dict
    choice: dict
    figures: dict = field(repr=False)
    requirements: list = field(repr=False)
    bounds_active: list = field(repr=False)
    kkt_residual: float
    iterations: int = field(repr=False)
    solves: int = field(repr=False)
    candidates: list = field(default_factory=list, repr=False)
    front: list | None = field(default=None, repr=False)

    status = "optimal"

    @property
    def pulse(self) -> Pulse:
        return self.cycle.pulse

    @property
    def joint(self) -> Joint:
        return self.cycle.joint if self.walker is None else self.walker.joint

    @property
    def walker(self):
        """The walker of a walker's design (None for a joint's)."""
        return getattr(self.cycle, "walker", None)

    @property
    def active(self) -> list:
        """The active requirements and bounds, as text."""
        reqs = [str(m.requirement) for m in self.requirements if m.active]
        return reqs + [str(b) for b in self.bounds_active]

    def to_dict(self) -> dict:
        """The keys of ``pamjoint design --json``."""
        p = self.pulse
        out = {
            "status": self.status,
            "p_nominal": p.p_nominal,
            "delta_p": p.delta_p,
            "width": p.width,
            "changed": dict(self.changed),
            "choice": dict(self.choice),
            "objective": self.objective,
            "value": self.value,
            **self.figures,
            "active": self.active,
            "requirements": [m.to_dict() for m in self.requirements],
            "kkt_residual": self.kkt_residual,
            "iterations": self.iterations,
            "solves": self.solves,
            "candidates": self.candidates,
        }
        if self.front is not None:
            out["front"] = self.front
        return out

    def text(self) -> str:
        """The answer as a designer reads it (to the digits that hold on another machine:
        the settings to 3, the figures to 4, the KKT residual as an order of magnitude)."""
        p, fig = self.pulse, FIGURES[self.objective]
        lines = [
            f"design: {'minimum' if self.sense > 0 else 'maximum'} {self.objective} "
            f"{_show(self.value, fig.unit, 3)}",
            f"  settings: P_N {p.p_nominal / 1e3:.3g} kPa, dP {p.delta_p / 1e3:.3g} kPa, "
            f"dt {p.width * 1e3:.3g} ms",
        ]
        for k, v in {**self.choice, **self.changed}.items():
            lines.append(f"  {k}: {v if isinstance(v, str) else _show(v, unit_of(k), 3)}")
        c = self.cycle
        if hasattr(c, "amplitude_deg"):
            lines.append(
                f"  cycle: {c.amplitude_deg:.4f} deg, {c.period:.4f} s, "
                f"multiplier {c.multiplier:.3f}"
            )
        else:
            lines.append(
                f"  gait: speed {c.speed:.4f} m/s, step {c.step_length:.4f} m, "
                f"period {c.step_period:.4f} s, multiplier {c.multiplier:.3f}"
            )
        for m in self.requirements:
            r, mark = m.requirement, "active" if m.active else "met"
            tail = f"; {m.price}" if m.price else ""
            # on its bound to within the tolerance: the bound (a margin's 1e-11 is noise)
            on_bound = m.active and abs(r.residual(m.value)) <= _ACTIVE
            value = _show(r.bound if on_bound else m.value, FIGURES[r.name].unit, 3)
            lines.append(f"  {r} ({r.source}): {value} {mark}{tail}")
        for b in self.bounds_active:
            lines.append(f"  bound {b}: active")
        r = self.kkt_residual
        lines.append(f"  KKT residual {'below 1e-4' if r < 1e-4 else f'{r:.0e}'}")
        return "\n".join(lines)

    def __repr__(self) -> str:
        p = self.pulse
        return (
            f"Design({self.objective}={self.value:.6g}, P_N={p.p_nominal:.6g} Pa, "
            f"dP={p.delta_p:.6g} Pa, dt={p.width:.6g} s, active={self.active})"
        )

    def plot_front(self, ax=None, save=None, overwrite=False):
        """The Pareto front (``pareto=`` of :func:`design`): the objective against the
        requirement, the answer marked."""
        from ..plotting import plot_pareto, save_figure

        ax = plot_pareto(self, ax=ax)
        if save is not None:
            save_figure(ax, save, overwrite=overwrite)
        return ax


# --- design() -------------------------------------------------------------------------------
def _targets(amplitude, period, speed, step_length, walker) -> list:
    """The targets as requirements (``==``, or a range's two ends)."""
    out = []
    wanted = (
        ("amplitude_deg", amplitude, "deg", 180.0),
        ("period", period, "s", 1e3),
        ("speed", speed, "m/s", 100.0),
        ("step_length", step_length, "m", 10.0),
    )
    for name, value, unit, high in wanted:
        if value is None:
            continue
        if (name in ("speed", "step_length")) != (walker is not None) and name != "period":
            what = "a walker's" if walker is None else "a joint's"
            raise ParameterError(
                f"{name} is {what} target; give walker= for speed or step "
                f"length, a joint's amplitude without one"
            )
        if isinstance(value, tuple | list):
            if len(value) != 2:
                raise ParameterError(f"{name} must be a number or (low, high), got {value!r}")
            lo, hi = (check_number(name, v, unit, high=high) for v in value)
            if not lo < hi:
                raise ParameterError(
                    f"{name}: the range's low end must be below its high end, got ({lo:g}, {hi:g})"
                )
            out += [Requirement(name, ">=", lo, "target"), Requirement(name, "<=", hi, "target")]
        else:
            out.append(
                Requirement(name, "==", check_number(name, value, unit, high=high), "target")
            )
    if walker is None and not any(r.name == "amplitude_deg" for r in out):
        raise ParameterError("amplitude: a design needs a target amplitude (deg), got none")
    if walker is not None and not out:
        raise ParameterError(
            "speed: a walker's design needs a target speed, step length or period, got none"
        )
    return out


def _check_figures(names, walker):
    """Every figure asked for exists for this kind of model."""
    allowed = WALKER_FIGURES if walker is not None else JOINT_FIGURES
    for name in names:
        if name not in allowed:
            what = "a walker's gait" if walker is not None else "a joint's cycle"
            raise ParameterError(f"{name} is no figure of {what}; one of {', '.join(allowed)}")


def _variables(joint: Joint, free: dict, fixed: dict, walker=None):
    """(names, low, high, fixed pulse settings): the pulse settings are free unless fixed,
    within ``free``'s bounds or the defaults; Joint fields are free where ``free`` says."""
    for k in fixed:
        if k not in PULSE_SETTINGS:
            raise ParameterError(
                f"fixed: only the pulse settings ({', '.join(PULSE_SETTINGS)}) "
                f"can be fixed (set a Joint field on the joint), got {k!r}"
            )
        if k in free:
            raise ParameterError(f"{k} is both fixed and free; give one")
    names, low, high = [], [], []
    for k in PULSE_SETTINGS:
        if k in fixed:
            continue
        lo, hi = free.get(k, _DEFAULT_BOUNDS[k])
        names.append(k)
        low.append(lo)
        high.append(joint.p_max if hi is None else hi)
    for k, (lo, hi) in free.items():
        if k in PULSE_SETTINGS:
            continue
        if walker is not None:
            walker.replace(**{k: lo}), walker.replace(**{k: hi})  # a field, in range
            names.append(k)
            low.append(lo)
            high.append(hi)
            continue
        if k not in FIELDS or FIELDS[k].options:
            raise ParameterError(
                f"free: {k!r} is no numeric Joint field or pulse setting "
                f"({', '.join(PULSE_SETTINGS)} or a field of pamjoint params)"
            )
        FIELDS[k].check(lo), FIELDS[k].check(hi)
        names.append(k)
        low.append(lo)
        high.append(hi)
    for k, lo, hi in zip(names, low, high, strict=True):
        if not lo < hi:
            raise ParameterError(
                f"free: {k}'s bounds contradict each other: low "
                f"{format_value(lo)} is not below high {format_value(hi)}"
            )
    return names, np.array(low, float), np.array(high, float)


def _combinations(joint: Joint, choices: dict) -> list:
    """[(choice, joint)] for every combination of the choices: each option a preset's name
    or, in a group named after a Joint field, a value of that field."""
    from ..model import presets

    groups = []
    for group, options in (choices or {}).items():
        options = list(options)
        if not options:
            raise ParameterError(f"choices: group {group!r} has no options")
        for o in options:
            if not (isinstance(o, str) and o in presets.names()) and group not in FIELDS:
                raise ParameterError(
                    f"choices: {group}: {o!r} is no preset (one of "
                    f"{', '.join(presets.names())}) and {group!r} no Joint field"
                )
        groups.append((group, options))
    out = []
    for combo in product(*(opts for _, opts in groups)):
        choice = {g: o for (g, _), o in zip(groups, combo, strict=True)}
        j = joint
        for g, o in choice.items():
            if isinstance(o, str) and o in presets.names():
                j = Joint.preset(o, base=j)
            else:
                j = j.replace(**{g: FIELDS[g].check(o)})
        out.append((choice, j))
    return out


def _objective(minimize, maximize):
    if minimize is not None and maximize is not None:
        raise ParameterError("give minimize or maximize, not both")
    word, sense = (maximize, -1) if maximize is not None else (minimize or "free_air_nl_min", 1)
    name = OBJECTIVES.get(word, word)
    if name not in FIGURES:
        raise ParameterError(
            f"objective: unknown figure {word!r}; one of {', '.join([*OBJECTIVES, *FIGURES])}"
        )
    return name, sense


def design(
    amplitude=None,
    period=None,
    *,
    speed=None,
    step_length=None,
    walker=None,
    joint: Joint | None = None,
    minimize: str | None = None,
    maximize: str | None = None,
    require=(),
    free: dict | None = None,
    fixed: dict | None = None,
    choices: dict | None = None,
    noise: tuple | None = None,
    pareto: str | None = None,
    pareto_points: int = 6,
    workers: int | None = None,
    client=None,
    max_iter: int = 60,
    progress=False,
) -> Design:
    """The settings (and fields, and parts) that give a wanted swing at the least air, or
    the most robustness, meeting every requirement.

    The physical limits always hold: dt <= T_F/2, P_N + dP <= P_max, no slack or
    overstretched muscle, a stable cycle. Solved by SQP with the fixed point's exact
    sensitivities for the targets; each combination of ``choices`` is solved on its own
    (on ``workers`` threads or a Dask ``client``) and the best feasible one kept.

    Parameters
    ----------
    amplitude : float or (float, float)
        The wanted Theta_F [deg], or a range.
    period : float or (float, float), optional
        The wanted T_F [s] (a walker's step period), or a range; free when omitted.
    speed, step_length : float or (float, float), optional
        A walker's wanted speed [m/s] and step length [m], or ranges.
    walker : PneumaticWalker, optional
        Design the walker's gait instead of a joint's cycle (its fields can be ``free``).
    joint : Joint, optional
        The joint (the paper's Table I by default).
    minimize, maximize : str, optional
        The objective: a key of :data:`OBJECTIVES` (``free-air``, ``air-per-cycle``,
        ``pneumatic-power``, ``largest-push``, ``mean-first-passage``) or of
        :data:`FIGURES`; the default minimises free air.
    require : sequence of str
        Requirements ``"NAME>=VALUE"`` / ``"NAME<=VALUE"`` on figures of :data:`FIGURES`.
    free : dict, optional
        Bounds ``name: (low, high)`` (SI) of the pulse settings, and Joint fields made free.
    fixed : dict, optional
        Pulse settings held at a value (``{"width": 0.05}``).
    choices : dict, optional
        ``group: [options]``: preset names (``{"muscle": ["festo-dmsp-10-200", ...]}``) or values
        of a Joint field (``{"radius": [0.012, 0.018]}``); every combination is tried.
    noise : (str, float), optional
        The setting and standard deviation of the noise for ``mean_first_passage``
        (``("delta_p", 1e4)``: 10 kPa on dP).
    pareto : str, optional
        A figure: also trace the front of the objective against it.
    pareto_points : int
        Points of that front (3 .. 40).
    workers : int, optional
        Threads for the choices (every core by default).
    client : dask.distributed.Client, optional
        Solve the choices on a Dask cluster instead.
    max_iter : int
        SQP iterations per combination (1 .. 1000).
    progress : bool
        Say each SQP iteration on stderr.

    Returns
    -------
    Design
        The answer (``.text()`` reads it out, ``.to_dict()`` has the JSON keys).

    Raises
    ------
    Unreachable
        A target outside what the joint can do, or a requirement that cannot be met
        (the message names the tightest and the best value reachable).

    Examples
    --------
    >>> import pamjoint as pj
    >>> d = pj.design(10.0, 0.8, fixed={"width": 0.1})  # 10 deg at 0.8 s, 100 ms pulses
    >>> print(f"{d.pulse.p_nominal / 1e3:.1f} kPa, {d.pulse.delta_p / 1e3:.2f} kPa")
    147.9 kPa, 51.69 kPa
    >>> print(f"{d.value:.3f} NL/min of free air; active: {d.active}")
    0.458 NL/min of free air; active: ['amplitude_deg == 10 deg', 'period == 800 ms']
    """
    joint = _check_plant(joint, walker, choices)
    objective, sense = _objective(minimize, maximize)
    targets = _targets(amplitude, period, speed, step_length, walker)
    constraints = _constraints(targets, require, walker)
    _check_figures([r.name for r in constraints] + [objective, pareto or objective], walker)
    _check_noise(noise, constraints, objective, pareto)
    max_iter = check_count("max_iter", max_iter, 1, 1000)
    fixed = {k: check_number(k, v, PULSE_SETTINGS.get(k, "")) for k, v in (fixed or {}).items()}
    free = {k: tuple(map(float, v)) for k, v in (free or {}).items()}
    names, low, high = _variables(joint, free, fixed, walker)
    base = _Problem(joint, names, low, high, fixed, objective, sense, constraints,
                    noise or ("delta_p", 0.0), progress is True, walker=walker)  # fmt: skip
    problems = [(c, replace(base, joint=j)) for c, j in _combinations(joint, choices)]
    outcomes = _run_all(problems, max_iter, workers, client)
    best = _best(outcomes)
    if best.worst > _FEASIBLE:
        raise _unmet(best, max_iter)
    answer = _answer(best, outcomes, joint if walker is None else walker)
    if pareto is not None:
        answer.front = _front(
            best, pareto, check_count("pareto_points", pareto_points, 3, 40), max_iter
        )
    return answer


def _check_plant(joint, walker, choices) -> Joint:
    """The joint of the design (a walker's own)."""
    if walker is not None:
        from ..model.walkers import PneumaticWalker

        check_instance("walker", walker, PneumaticWalker)
        if joint is not None or choices:
            raise ParameterError(
                "a walker's design takes its own joint (walker.joint) and no "
                "choices; make its fields free instead"
            )
        return walker.joint
    return Joint.paper() if joint is None else check_instance("joint", joint, Joint)


def _constraints(targets, require, walker) -> list:
    """The targets, the physical limits (those of a walker's gait for a walker) and the
    requirements."""
    physical = [
        Requirement(n, op, b, "physical")
        for n, op, b in PHYSICAL
        if walker is None or n in WALKER_FIGURES
    ]
    return targets + physical + [parse_requirement(r) for r in require]


def _check_noise(noise, constraints, objective, pareto):
    used = {r.name for r in constraints} | {objective, pareto}
    if "mean_first_passage" in used and noise is None:
        raise ParameterError(
            "noise: mean_first_passage needs the noise, e.g. "
            "noise=('delta_p', 1e4) (--noise delta_p=10kPa)"
        )
    if noise is not None:
        from .robustness import NOISES

        if len(noise) != 2 or noise[0] not in NOISES:
            raise ParameterError(
                f"noise must be (setting, std) with setting one of "
                f"{', '.join(NOISES)}, got {noise!r}"
            )
        check_number("noise std", noise[1], NOISES[noise[0]], high=1e6)
    if pareto is not None and pareto not in FIGURES:
        raise ParameterError(f"pareto: unknown figure {pareto!r}; one of {', '.join(FIGURES)}")


def _run_all(problems, max_iter, workers, client) -> list:
    if len(problems) == 1:
        return [_solve_problem(problems[0][1], problems[0][0], max_iter)]
    if client is not None:
        futures = [client.submit(_solve_problem, p, c, max_iter, pure=False) for c, p in problems]
        return client.gather(futures)
    from ..interrupts import run_on_threads
    from ..validate import check_workers

    def solve(problem):
        return _solve_problem(problem[1], problem[0], max_iter)

    return run_on_threads(solve, problems, check_workers(workers))


def _best(outcomes) -> _Outcome:
    def rank(o):
        feasible = o.worst <= _FEASIBLE
        f = o.problem.sense * o.point.figures[o.problem.objective] if o.point.cycle else math.inf
        return (not feasible, o.worst if not feasible else 0.0, f)

    return min(outcomes, key=rank)


def _answer(best: _Outcome, outcomes, joint: Joint) -> Design:
    problem, point = best.problem, best.point
    mets, bounds_active, residual = _kkt(problem, point)
    import dataclasses

    chosen = getattr(point.cycle, "joint", None) or point.cycle.walker
    changed = {
        f.name: getattr(chosen, f.name)
        for f in dataclasses.fields(chosen)
        if f.name != "joint" and getattr(chosen, f.name) != getattr(joint, f.name)
    }
    candidates = [
        {
            **o.choice,
            problem.objective: o.point.figures.get(problem.objective)
            if o.worst <= _FEASIBLE
            else None,
        }
        for o in outcomes
    ]
    return Design(
        objective=problem.objective,
        sense=problem.sense,
        value=point.figures[problem.objective],
        cycle=point.cycle,
        changed=changed,
        choice=dict(best.choice),
        figures=dict(point.figures),
        requirements=mets,
        bounds_active=bounds_active,
        kkt_residual=residual,
        iterations=sum(o.iterations for o in outcomes),
        solves=sum(o.solves for o in outcomes),
        candidates=candidates,
    )


def _unmet(best: _Outcome, max_iter: int) -> Unreachable:
    """The error for a design that meets not everything: the tightest requirement and the
    best value of it reachable with the others met."""
    r = best.which
    if r is None:
        return Unreachable("no setting has a limit cycle that meets the targets")
    if r.source == "target" or r.op == "==":
        return Unreachable(f"the target {r} cannot be met with the other limits held")
    others = [c for c in best.problem.constraints if c is not r]
    problem = replace(
        best.problem,
        objective=r.name,
        sense=-1 if r.op == ">=" else 1,
        constraints=others,
        progress=False,
    )
    reach = _solve_problem(problem, best.choice, max_iter)
    unit = FIGURES[r.name].unit
    if reach.worst <= _FEASIBLE:
        tail = f"the best reachable is {_show(reach.point.figures[r.name], unit)}"
    else:
        tail = "the other requirements cannot all be met either"
    return Unreachable(f"{r} ({r.source}) cannot be met: {tail}")


def _front(best: _Outcome, name: str, points: int, max_iter: int) -> list:
    """The objective's best against bounds on ``name`` from its value at the answer to the
    best reachable: rows {name: bound, objective: value, p_nominal, delta_p, width}."""
    problem = best.problem
    req = next(
        (r for r in problem.constraints if r.name == name and r.source == "requirement"), None
    )
    op = req.op if req is not None else (">=" if FIGURES[name].better > 0 else "<=")
    others = [c for c in problem.constraints if c is not req]
    loose = replace(problem, constraints=others, progress=False)
    start = _solve_problem(loose, best.choice, max_iter)
    far = _solve_problem(
        replace(loose, objective=name, sense=-1 if op == ">=" else 1), best.choice, max_iter
    )
    if start.worst > _FEASIBLE or far.worst > _FEASIBLE:
        raise Unreachable(f"pareto: no front of {name}: the problem without it has no answer")
    v0, v1 = start.point.figures[name], far.point.figures[name]
    if FIGURES[name].log:
        bounds = np.geomspace(max(v0, 1.0), max(v1, 1.0), points)
    else:
        bounds = np.linspace(v0, v1, points)
    rows, last = [], start
    for b in bounds:
        tight = replace(loose, constraints=[*others, Requirement(name, op, float(b))])
        o = _solve_problem(tight, best.choice, max_iter, starts=(last, start, far))
        if o.worst > _FEASIBLE:
            continue
        last = o
        p = o.point.cycle.pulse
        rows.append(
            {
                name: float(b),
                problem.objective: o.point.figures[problem.objective],
                "p_nominal": p.p_nominal,
                "delta_p": p.delta_p,
                "width": p.width,
            }
        )
    return rows
