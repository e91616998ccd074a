"""What a design asks for: the figures (a cycle's or a gait's amplitude, period, power,
air, pushes and passages, with their units and scales), the requirements on them, the
problem over a joint's or a walker's free settings, and the figures' values and exact
gradients at a converged cycle (``docs/design.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import ParameterError
from ..model.joint import FIELDS, Joint
from ..validate import check_number
from .periodic import air_figures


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
FD_STEP = 1e-4  # relative step of the central differences of cheap figures
FD_STEP_COSTLY = 2e-2  # ... of the forward differences of pushes and passages
SAME_SETTINGS = 1e-9  # relative: pulse settings this close share their pushes and passages
SCREEN_BINS = 75  # cells of the screening chain (the full one's quadrature, 1/8 of its cells)
SCREEN_ORDERS = 2.0  # its passage stands this many orders of magnitude from every bound on it
SCREEN_NEAR = 1e-2  # relative: not screened this close to settings that needed the full chain
_COMPLEX_STEP = 1e-30  # the complex step of the exact derivatives of the figures' formulas
_FOLD_COND = 1e8  # d(Theta_F, T_F)/d(P_N, dP) this ill-conditioned: a fold of the held swing
SCAN = 8  # widths tried for the start
COARSE = 7  # values of each free pulse setting on the coarse grid of a start
FEASIBLE = 1e-6  # violation allowed at the answer, in units of each figure's scale
STALLED = 3  # SQP iterations without progress on a feasible point: the answer
ONTO_TARGETS = 4  # Gauss-Newton steps onto the exact targets after SQP
ACTIVE = 1e-4  # a requirement this close to its bound (same units) is active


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
        return f"{self.name} {self.op} {show(self.bound, unit)}"

    def residual(self, value: float) -> float:
        """>= 0 when met (== : signed), in units of the figure's scale (log10 for logs)."""
        fig = FIGURES.get(self.name)
        scale = fig.scale if fig else 1.0
        if fig is not None and fig.log:
            value, bound = passage_log(value), passage_log(self.bound)
        else:
            bound = self.bound
        r = (value - bound) / scale
        return -r if self.op == "<=" else r


def passage_log(v: float) -> float:
    return math.log10(min(max(v, 1.0), PASSAGE_CAP))


def unit_of(name: str) -> str:
    from ..model.walkers import PNEUMATIC_BOUNDS

    if name in PULSE_SETTINGS:
        return PULSE_SETTINGS[name]
    if name in FIELDS:
        return FIELDS[name].unit
    return PNEUMATIC_BOUNDS[name][0] if name in PNEUMATIC_BOUNDS else ""


def show(value: float, unit: str, digits: int = 4) -> str:
    if unit == "Pa":
        return f"{value / 1e3:.{digits}g} kPa"
    if unit in ("s", "m") and abs(value) < 1.0:
        return f"{value * 1e3:.{digits}g} m{unit}"
    return f"{value:.{digits}g} {unit}".rstrip()


def parse_requirement(text) -> Requirement:
    """``"mean_first_passage>=1e6"``, ``"multiplier<=0.9"``, ``"largest_push>=1.5rad/s"``."""
    from ..units import parse_quantity

    if isinstance(text, Requirement):
        text = (text.name, text.op, text.bound)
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
    # a passage's chain resolves 1 .. PASSAGE_CAP cycles: a bound beyond would count as met
    low, high = (1.0, PASSAGE_CAP) if FIGURES[name].log else (-1e300, None)
    bound = check_number(name, value, unit, low=low, low_open=False, high=high)
    return Requirement(name, op, bound)


@dataclass
class Problem:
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

    def reduced(self) -> Problem:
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


def figures_of(cycle, problem: Problem, costly=(), screen=False) -> dict:
    """Every figure of FIGURES a cycle has without further work, and the costly ones asked
    (``screen``: the passage by the screening chain of SCREEN_BINS cells)."""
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
        bins = {"bins": SCREEN_BINS} if screen else {}
        m = mean_first_passage(cycle, std, noise=setting, **bins)
        figs["mean_first_passage"] = min(m, PASSAGE_CAP)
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


def exact_gradients(cycle, problem: Problem) -> dict:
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
