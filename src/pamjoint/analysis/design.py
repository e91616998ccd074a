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
from dataclasses import dataclass, field, replace
from itertools import product

import numpy as np

from ..errors import ParameterError, Unreachable
from ..model.joint import FIELDS, Joint, Pulse
from ..model.plant import fields_of
from ..validate import check_count, check_instance, check_number, check_workers, format_value

# parse_requirement and Met are the design's API: pamjoint.analysis.design.Met, ...
from ._design_problem import (  # noqa: F401
    ACTIVE,
    FEASIBLE,
    FIGURES,
    JOINT_FIGURES,
    OBJECTIVES,
    PHYSICAL,
    PULSE_SETTINGS,
    WALKER_FIGURES,
    Problem,
    Requirement,
    parse_requirement,
    show,
    unit_of,
)
from ._design_search import (  # noqa: F401
    DEFAULT_BOUNDS,
    Met,
    Outcome,
    kkt,
    solve_problem,
)
from .limit_cycle import LimitCycle

__all__ = ["FIGURES", "OBJECTIVES", "Design", "design"]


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
    walker : PneumaticWalker or None
        The walker at the answer, for a walker's design (None for a joint's).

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
    walker: object = field(default=None, repr=False)  # a walker's design: the walker

    status = "optimal"

    @property
    def pulse(self) -> Pulse:
        return self.cycle.pulse

    @property
    def joint(self) -> Joint:
        return self.cycle.plant if self.walker is None else self.walker.joint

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
            f"{show(self.value, fig.unit, 3)}",
            f"  settings: P_N {p.p_nominal / 1e3:.3g} kPa, dP {p.delta_p / 1e3:.3g} kPa, "
            f"dt {p.width * 1e3:.3g} ms",
        ]
        for k, v in {**self.choice, **self.changed}.items():
            lines.append(f"  {k}: {v if isinstance(v, str) else show(v, unit_of(k), 3)}")
        c = self.cycle
        if self.walker is None:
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
            on_bound = m.active and abs(r.residual(m.value)) <= ACTIVE
            value = show(r.bound if on_bound else m.value, FIGURES[r.name].unit, 3)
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
        lo, hi = free.get(k, DEFAULT_BOUNDS[k])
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
    pareto_points = check_count("pareto_points", pareto_points, 3, 40)
    workers = check_workers(workers)  # each checked here, before any work, used or not
    fixed = {k: check_number(k, v, PULSE_SETTINGS.get(k, "")) for k, v in (fixed or {}).items()}
    free = {k: tuple(map(float, v)) for k, v in (free or {}).items()}
    names, low, high = _variables(joint, free, fixed, walker)
    base = Problem(joint, names, low, high, fixed, objective, sense, constraints,
                    noise or ("delta_p", 0.0), progress is True, walker=walker)  # fmt: skip
    problems = [(c, replace(base, joint=j)) for c, j in _combinations(joint, choices)]
    outcomes = _run_all(problems, max_iter, workers, client)
    best = _best(outcomes)
    if best.worst > FEASIBLE:
        raise _unmet(best, max_iter)
    answer = _answer(best, outcomes, joint if walker is None else walker)
    if pareto is not None:
        answer.front = _front(best, pareto, pareto_points, max_iter)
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
        return [solve_problem(problems[0][1], problems[0][0], max_iter)]
    if client is not None:
        futures = [client.submit(solve_problem, p, c, max_iter, pure=False) for c, p in problems]
        return client.gather(futures)
    from ..interrupts import run_on_threads

    def solve(problem):
        return solve_problem(problem[1], problem[0], max_iter)

    return run_on_threads(solve, problems, workers)


def _best(outcomes) -> Outcome:
    def rank(o):
        feasible = o.worst <= FEASIBLE
        f = o.problem.sense * o.point.figures[o.problem.objective] if o.point.cycle else math.inf
        return (not feasible, o.worst if not feasible else 0.0, f)

    return min(outcomes, key=rank)


def _answer(best: Outcome, outcomes, joint: Joint) -> Design:
    problem, point = best.problem, best.point
    mets, bounds_active, residual = kkt(problem, point)
    chosen = point.cycle.plant
    changed = {
        name: getattr(chosen, name)
        for name in fields_of(chosen)
        if getattr(chosen, name) != getattr(joint, name)
    }
    candidates = [
        {
            **o.choice,
            problem.objective: o.point.figures.get(problem.objective)
            if o.worst <= FEASIBLE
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
        walker=None if problem.walker is None else chosen,
    )


def _unmet(best: Outcome, max_iter: int) -> Unreachable:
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
    reach = solve_problem(problem, best.choice, max_iter)
    unit = FIGURES[r.name].unit
    if reach.worst <= FEASIBLE:
        tail = f"the best reachable is {show(reach.point.figures[r.name], unit)}"
    else:
        tail = "the other requirements cannot all be met either"
    return Unreachable(f"{r} ({r.source}) cannot be met: {tail}")


def _front(best: Outcome, name: str, points: int, max_iter: int) -> list:
    """The objective's best against bounds on ``name`` from its value at the answer to the
    best reachable: rows {name: bound, objective: value, p_nominal, delta_p, width}."""
    problem = best.problem
    req = next(
        (r for r in problem.constraints if r.name == name and r.source == "requirement"), None
    )
    op = req.op if req is not None else (">=" if FIGURES[name].better > 0 else "<=")
    others = [c for c in problem.constraints if c is not req]
    loose = replace(problem, constraints=others, progress=False)
    start = solve_problem(loose, best.choice, max_iter)
    far = solve_problem(
        replace(loose, objective=name, sense=-1 if op == ">=" else 1), best.choice, max_iter
    )
    if start.worst > FEASIBLE or far.worst > FEASIBLE:
        raise Unreachable(f"pareto: no front of {name}: the problem without it has no answer")
    v0, v1 = start.point.figures[name], far.point.figures[name]
    if FIGURES[name].log:
        bounds = np.geomspace(max(v0, 1.0), max(v1, 1.0), points)
    else:
        bounds = np.linspace(v0, v1, points)
    rows, last = [], start
    for b in bounds:
        tight = replace(loose, constraints=[*others, Requirement(name, op, float(b))])
        o = solve_problem(tight, best.choice, max_iter, starts=(last, start, far))
        if o.worst > FEASIBLE:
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
