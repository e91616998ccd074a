"""Walkers: Garcia's simplest walker on a slope, and a compass-gait biped whose hip is the
phasic McKibben joint, walking on level ground on the energy of its pulses.

The equations, the impact and the parameter sets are in ``docs/walking.md``. A gait is a
fixed point of the step map (from just after one heel strike to just after the next),
found by the same machinery as the joint's limit cycles: Newton on the step map with its
Jacobian from variational equations carried through the impact, the walk itself as the
fallback, and a named status when there is no gait.
"""

from __future__ import annotations

import math
import warnings
from array import array
from dataclasses import dataclass, field, fields

import numpy as np

from .. import status as S
from .._numerics import pack as _pack
from .._numerics import walkers as _w
from .._numerics.pack import (
    SECTION_SIZE,
    Summary,
    after_one_period,
    integrated_size,
    pack_compass,
    pack_simplest,
    section_of,
    section_size,
    set_width,
    state_size,
)
from .._numerics.stepping import END, FULL, SECTION, Stepper, state_on_section
from ..analysis.limit_cycle import where
from ..analysis.periodic import PeriodicOrbit, multipliers_json
from ..analysis.simulate import _Recorder
from ..atlas import engine
from ..errors import NoGait, ParameterError, error_for_status
from ..progress import Progress
from ..validate import (
    check_controller,
    check_count,
    check_instance,
    check_number,
    check_rtol,
    format_value,
)
from .joint import CABLE_LAWS, PULSE_FIELDS, Joint, Pulse

__all__ = [
    "Gait",
    "PneumaticWalker",
    "SimplestWalker",
    "WalkTrajectory",
    "WalkerFell",
    "find_gait",
    "simulate_walk",
]

_NPARAM_PULSE = 3  # sensitivities to (width, P_N, dP)


class WalkerFell(UserWarning):
    """simulate_walk stopped before its last step: the walker fell (or a muscle reached its
    thread length)."""


@dataclass(frozen=True)
class SimplestWalker:
    """Garcia, Chatterjee, Ruina and Coleman's simplest walking model (J. Biomech. Eng.
    120, 1998): a point-mass hip on massless legs of length 1 with point feet, walking
    down a slope; time in units of sqrt(l/g).

    Parameters
    ----------
    slope : float
        gamma [rad], 0 to 0.1 (period-one gaits exist up to about 0.019).
    """

    slope: float = 0.009

    def __post_init__(self):
        v = check_number("slope", self.slope, "rad", low=0.0, low_open=False, high=0.1)
        object.__setattr__(self, "slope", v)

    kind = "simplest"
    leg_length = 1.0
    gravity = 1.0
    total_mass = 1.0

    def replace(self, **changes) -> SimplestWalker:
        """A copy with the slope changed (validated like the constructor)."""
        return _replace(self, changes)

    def _par(self, pulse, rtol, mass_flows=False, guess=None):
        return pack_simplest(self.slope, rtol=rtol)

    def orbit_from(self, pulse, par, res) -> Gait:
        """The gait a summary of the kernels (at the vector ``par``) describes."""
        return _gait_from(self, pulse, par, res)

    def to_dict(self) -> dict:
        return {"walker": "simplest", "slope": self.slope}


def _replace(walker, changes):
    import dataclasses

    names = [f.name for f in fields(walker)]
    unknown = sorted(set(changes) - set(names))
    if unknown:
        raise ParameterError(
            f"unknown {type(walker).__name__} field {unknown[0]!r}; expected one of: "
            f"{', '.join(names)}"
        )
    return dataclasses.replace(walker, **changes)


# a small biped: 0.6 m legs, 12 kg in all, DMSP-10 muscles at the hip (docs/walking.md)
_PNEUMATIC_DEFAULTS = {
    "leg_length": 0.6,
    "leg_mass": 1.5,
    "leg_com": 0.25,
    "leg_inertia": 0.04,
    "hip_mass": 9.0,
    "hip_damping": 0.05,
    "slope": 0.0,
    "gravity": 9.81,
}
_PNEUMATIC_BOUNDS = {  # name: (unit, low, high, description)
    "leg_length": ("m", 0.05, 3.0, "leg length l"),
    "leg_mass": ("kg", 0.0, 100.0, "mass of one leg m"),
    "leg_com": ("m", 0.0, 3.0, "distance of a leg's centre of mass from the hip c"),
    "leg_inertia": ("kg m^2", 0.0, 100.0, "a leg's inertia about its centre of mass I_c"),
    "hip_mass": ("kg", 0.0, 1000.0, "hip (body) mass M"),
    "hip_damping": ("N m s", 0.0, 100.0, "viscous damping of the hip"),
    "slope": ("rad", -0.1, 0.1, "ground slope gamma (positive downhill)"),
    "gravity": ("m/s^2", 0.1, 100.0, "gravitational acceleration"),
}


HIP_MUSCLE_LENGTH = 0.200  # m, nominal length of the hip's DMSP-10 muscles


def _hip_joint() -> Joint:
    """The hip: Festo DMSP-10 muscles of 200 mm nominal length (four data-sheet numbers
    under Tondu-Lopez) on a 20 mm pulley, the paper's hose and gas."""
    from .presets import muscle_from_datasheet

    fields_ = muscle_from_datasheet(0.010, HIP_MUSCLE_LENGTH, 630.0, 6e5, 0.25, 8e5)
    return Joint.paper().replace(radius=0.02, **fields_)


@dataclass(frozen=True)
class PneumaticWalker:
    """A compass-gait biped whose hip carries the phasic McKibben joint: two legs with mass
    and inertia, a hip mass, and between the legs a pulley of radius ``joint.radius`` with
    two antagonistic muscles. At every heel strike the muscle that swings the new swing leg
    forward gets the pulse; the other stays at P_N. ``PneumaticWalker()`` is the
    documented level-ground design (docs/walking.md).

    The joint's pendulum fields (mass, inertia, damping) are not used: the legs replace the
    pendulum. Its muscles, valve and gas are.
    """

    leg_length: float = _PNEUMATIC_DEFAULTS["leg_length"]
    leg_mass: float = _PNEUMATIC_DEFAULTS["leg_mass"]
    leg_com: float = _PNEUMATIC_DEFAULTS["leg_com"]
    leg_inertia: float = _PNEUMATIC_DEFAULTS["leg_inertia"]
    hip_mass: float = _PNEUMATIC_DEFAULTS["hip_mass"]
    hip_damping: float = _PNEUMATIC_DEFAULTS["hip_damping"]
    slope: float = _PNEUMATIC_DEFAULTS["slope"]
    gravity: float = _PNEUMATIC_DEFAULTS["gravity"]
    joint: Joint = field(default_factory=_hip_joint)

    kind = "pneumatic"

    def __post_init__(self):
        for name, (unit, low, high, _) in _PNEUMATIC_BOUNDS.items():
            low_open = name in ("leg_length", "gravity")
            v = check_number(name, getattr(self, name), unit, low=low, low_open=low_open, high=high)
            object.__setattr__(self, name, v)
        check_instance("joint", self.joint, Joint)
        if self.joint.muscle_model in CABLE_LAWS:
            raise ParameterError(
                "joint.muscle_model must be chou-hannaford or tondu-lopez for a walker's hip "
                f"(the hip's slack switches are the braid laws' fixed angles), got "
                f"{self.joint.muscle_model}"
            )
        if self.leg_com > self.leg_length:
            raise ParameterError(
                f"leg_com must be <= leg_length = {self.leg_length:g} m, got "
                f"{format_value(self.leg_com)} m"
            )
        if self.hip_mass + 2.0 * self.leg_mass <= 0.0:
            raise ParameterError("hip_mass + 2 leg_mass must be > 0 kg")

    def replace(self, **changes) -> PneumaticWalker:
        """A copy with some fields changed (validated like the constructor)."""
        return _replace(self, changes)

    @property
    def total_mass(self) -> float:
        return self.hip_mass + 2.0 * self.leg_mass

    def mechanics(self) -> dict:
        """The constants of the equations of motion and of the impact (docs/walking.md)."""
        M, m, ell, c, ic, g = (
            self.hip_mass,
            self.leg_mass,
            self.leg_length,
            self.leg_com,
            self.leg_inertia,
            self.gravity,
        )
        return {
            "W_SLOPE": self.slope,
            "W_A": M * ell**2 + m * (ell - c) ** 2 + m * ell**2 + ic,
            "W_B": m * c**2 + ic,
            "W_K": m * ell * c,
            "W_GW": g * (M * ell + m * (2.0 * ell - c)),
            "W_GWW": g * m * c,
            "W_DAMP": self.hip_damping,
            "W_IMP_A11": M * ell**2 + ic + m * (ell - c) ** 2 + m * ell**2,
            "W_IMP_A12": ic + m * c**2,
            "W_IMP_A22": ic + m * c**2,
            "W_IMP_B11": ic - m * c * (ell - c),
            "W_IMP_B12": ic - m * c * (ell - c),
            "W_IMP_C": M * ell**2 + 2.0 * m * ell * (ell - c),
        }

    def cold_guess(self) -> tuple:
        """Where a walk starts when nothing better is known: (theta, theta', phi')."""
        rate = math.sqrt(self.gravity / self.leg_length)
        return (0.2, -1.28 * 0.2 * rate, -0.83 * 0.2 * rate)

    def _par(self, pulse, rtol, mass_flows=False, guess=None):
        if pulse is None:
            raise ParameterError("a PneumaticWalker needs a pulse (Pulse(P_N, dP, dt))")
        check_instance("pulse", pulse, Pulse)
        return pack_compass(
            self,
            pulse.p_nominal,
            pulse.delta_p,
            pulse.width,
            rtol=rtol,
            mass_flows=mass_flows,
            guess=guess,
        )[0]

    def orbit_from(self, pulse, par, res) -> Gait:
        """The gait a summary of the kernels (at the vector ``par``) describes."""
        return _gait_from(self, pulse, par, res)

    def to_dict(self) -> dict:
        d = {"walker": "pneumatic"}
        d.update({f.name: getattr(self, f.name) for f in fields(self) if f.name != "joint"})
        return d


# the documented level-ground setting of PneumaticWalker()
LEVEL_GROUND_PULSE = Pulse(2.0e5, 1.0e5, 0.1)


def _check_walker(walker):
    if not isinstance(walker, SimplestWalker | PneumaticWalker):
        raise ParameterError(
            f"walker must be a SimplestWalker or a PneumaticWalker, got {type(walker).__name__}"
        )
    return walker


# --- gaits ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Gait(PeriodicOrbit):
    """A period-one gait: the fixed point of the step map and what it means.

    ``state`` is the state just after heel strike: for the simplest walker (theta, phi,
    theta', phi') in Garcia's convention, for the pneumatic walker (theta, phi, theta',
    phi', p_1, p_2). Lengths in metres (the simplest walker: leg lengths), times in seconds
    (the simplest walker: sqrt(l/g))."""

    walker: object
    pulse: Pulse | None
    state: np.ndarray
    step_period: float
    step_length: float
    multipliers: np.ndarray
    muscle_work: float  # per step [J]
    damping_loss: float  # per step [J]
    impact_loss: float  # per step [J]
    air_mass_high: float  # per step [kg]
    dmap_dwidth: float  # d theta_{n+1} / d(width) [rad/s]
    deadbeat_gain: float  # eq. (16) for the step map [s/rad]
    status: str
    iterations: int = field(repr=False, default=0)
    jacobian: np.ndarray = field(repr=False, default=None)  # d y_{n+1} / d y_n
    width_column: np.ndarray = field(repr=False, default=None)  # d y_{n+1} / d(width)

    kind = "walker"

    @property
    def plant(self):
        return self.walker

    def map_vector(self, rtol: float):
        return self.walker._par(self.pulse, rtol)

    def section_point(self, rtol: float) -> np.ndarray:
        return section_of(self.map_vector(rtol), self.state)

    @property
    def speed(self) -> float:
        return self.step_length / self.step_period

    @property
    def cost_of_transport(self) -> float:
        """Mechanical cost of transport: the work that drives a step over m_total g times
        the step length (the muscles' net work; on a slope, gravity's for the passive
        walker)."""
        w = self.walker
        gravity_work = w.total_mass * w.gravity * self.step_length * math.sin(w.slope)
        work = self.muscle_work if isinstance(w, PneumaticWalker) else gravity_work
        return work / (w.total_mass * w.gravity * self.step_length)

    @property
    def air(self) -> dict:
        """Air per step and pneumatic power (the pneumatic walker), as for a limit cycle."""
        if self.pulse is None:
            return {}
        figs = self._air_of(
            self.walker.joint, self.step_period, self.muscle_work / self.step_period
        )
        return {k.replace("per_cycle", "per_step"): v for k, v in figs.items()}

    def closed_loop_multipliers(self, gain: float) -> np.ndarray:
        """The step map's multipliers with the width set each step by ``dt_N + gain
        (theta_n - theta*)`` (theta just after heel strike): eigenvalues of J + b gain e_0^T,
        b the map's sensitivity to the width."""
        self._need_pulse()
        e0 = np.zeros(self.jacobian.shape[0])
        e0[0] = 1.0
        a = self.jacobian + np.outer(self.width_column, e0) * float(gain)
        eig = np.linalg.eigvals(a)
        return eig[np.argsort(-np.abs(eig))]

    def best_gain(self) -> float:
        """The gain [s/rad] that makes the closed loop's largest multiplier smallest. With
        one measured angle and a five-dimensional step map, the paper's dead-beat gain
        (eq. 16, :attr:`deadbeat_gain`) does not make the loop dead-beat; this one is the
        best a per-step rule on theta can do."""
        from scipy.optimize import minimize_scalar

        self._need_pulse()
        scale = abs(self.deadbeat_gain) if math.isfinite(self.deadbeat_gain) else 1.0
        scale = max(scale, 1e-6)
        res = minimize_scalar(
            lambda g: float(np.abs(self.closed_loop_multipliers(g)).max()),
            bounds=(-4.0 * scale, 4.0 * scale),
            method="bounded",
            options={"xatol": 1e-6 * scale},
        )
        return float(res.x)

    def controller(self, gain: float | None = None, **kw):
        """A pulse-width controller for this gait (eq. 14 on theta just after each heel
        strike) with ``gain`` (by default :meth:`best_gain`); warns with
        :class:`pamjoint.LoopStabilityWarning` if the closed loop is not stable."""
        from ..analysis.feedback import LoopStabilityWarning, PulseWidthController

        self._need_pulse()
        gain = self.best_gain() if gain is None else float(gain)
        rho = float(np.abs(self.closed_loop_multipliers(gain)).max())
        if rho >= 1.0:
            warnings.warn(
                f"the walker's closed loop with gain {gain:.4g} s/rad has a multiplier of "
                f"modulus {rho:.4g} >= 1 (best gain {self.best_gain():.4g} s/rad)",
                LoopStabilityWarning,
                stacklevel=2,
            )
        return PulseWidthController(
            self.pulse.width,
            gain,
            float(self.state[0]),
            kw.pop("max_width", 0.5 * self.step_period),
            **kw,
        )

    def _need_pulse(self):
        if self.pulse is None:
            raise ParameterError("the simplest walker has no pulse to control")

    def to_dict(self) -> dict:
        d = {
            **self.walker.to_dict(),
            **(self.pulse.to_dict() if self.pulse else {}),
            "state": self.state.tolist(),
            "step_period": self.step_period,
            "step_length": self.step_length,
            "speed": self.speed,
            "multipliers": multipliers_json(self.multipliers),
            "multiplier": self.multiplier,
            "multiplier_modulus": self.multiplier_modulus,
            "stable": self.stable,
            "cost_of_transport": self.cost_of_transport,
            "muscle_work": self.muscle_work,
            "damping_loss": self.damping_loss,
            "impact_loss": self.impact_loss,
            "status": self.status,
            **self.air,
        }
        return d

    def __repr__(self) -> str:
        return (
            f"Gait({self.walker.kind}, slope {self.walker.slope:g}: theta {self.state[0]:.6g}"
            f" rad, step {self.step_length:.4g}, period {self.step_period:.4g}, speed "
            f"{self.speed:.4g}, |multiplier| {self.multiplier_modulus:.4g}, status={self.status})"
        )


def find_gait(walker=None, pulse=None, *, guess=None, rtol=1e-10, max_iter=40, swing_budget=200):
    """The period-one gait of ``walker`` (its pulse settings ``pulse`` for the pneumatic
    walker; the documented level-ground setting by default).

    ``guess``: the state just after heel strike to start from, (theta, theta') for the
    simplest walker, (theta, theta', phi', p_1, p_2) for the pneumatic one. Raises
    :class:`pamjoint.errors.NoGait` (``.status`` names why: ``falls``, ``overstretched``,
    ``not-converged``, ...).
    """
    walker = SimplestWalker() if walker is None else _check_walker(walker)
    if isinstance(walker, PneumaticWalker) and pulse is None:
        pulse = LEVEL_GROUND_PULSE
    if isinstance(walker, SimplestWalker):
        pulse = None
    else:
        _check_pulse(pulse, walker)
    rtol = check_rtol(rtol)
    par = walker._par(pulse, rtol, mass_flows=True)
    m = section_size(par)
    g = np.zeros(SECTION_SIZE)
    if guess is not None:
        guess = np.asarray(guess, float).ravel()
        if guess.size != m or not np.all(np.isfinite(guess)) or not guess[0] > 0.0:
            raise ParameterError(
                f"guess must be {m} finite numbers with theta > 0 (the state after heel "
                f"strike), got {guess.tolist()}"
            )
        g[:m] = guess
    else:
        g[0] = -1.0
    nparam = _NPARAM_PULSE if pulse is not None else 0
    res = _pack.cycles_for(par).solve_one(par, g, nparam, 1e-10, max_iter, swing_budget)
    code = int(Summary(res).status)
    if S.by_code(code).kind != "cycle":
        raise error_for_status(code, "for " + _where(walker, pulse), NoGait, "gait")
    return _gait_from(walker, pulse, par, res)


def _check_pulse(pulse, walker):
    """The pulse fits the hip: P_N + dP within the muscles' p_max."""
    check_instance("pulse", pulse, Pulse)
    total = pulse.p_nominal + pulse.delta_p
    if total > walker.joint.p_max:
        raise ParameterError(
            f"p_nominal + delta_p must be <= p_max = {walker.joint.p_max:g} Pa (the hip's "
            f"muscles), got {total:g} Pa"
        )


def _where(walker, pulse):
    s = f"the {walker.kind} walker on slope {walker.slope:g} rad"
    return s if pulse is None else f"{s} {where(pulse)}"


def _gait_from(walker, pulse, par, res):
    m = section_size(par)
    s = Summary(res)
    state = state_on_section(par, s.section(m))[: state_size(par)].copy()
    theta = float(state[0])
    re, im = s.multiplier_parts(m)
    eig = re + 1j * im
    status = S.by_code(int(s.status)).name
    if status == "outside-working-area":
        status = "ok"  # a pulse longer than half a step is allowed for a walker
    return Gait(
        walker=walker,
        pulse=pulse,
        state=state,
        step_period=float(s.period),
        step_length=2.0 * walker.leg_length * math.sin(theta),
        multipliers=eig,
        muscle_work=float(s.quadrature("work")),
        damping_loss=float(s.quadrature("dissipation")),
        impact_loss=float(s.quadrature("impacts")),
        air_mass_high=float(s.quadrature("air_high")),
        dmap_dwidth=float(s.map_slopes()[0]),
        deadbeat_gain=float(s.deadbeat_gain),
        status=status,
        iterations=int(s.iterations),
        jacobian=s.jacobian(m),
        width_column=s.width_column(m),
    )


# --- walking in time ----------------------------------------------------------------------
@dataclass
class WalkTrajectory:
    """A simulated walk: samples of the state, the heel strikes, and how it ended.

    ``state`` columns as :attr:`Gait.state`; ``strike_times`` and ``strike_states`` (the
    state just after each heel strike); ``status`` is ``"ok"`` or why it stopped
    (``falls``, ``overstretched``)."""

    walker: object
    pulse: Pulse | None
    t: np.ndarray
    state: np.ndarray
    strike_times: np.ndarray
    strike_states: np.ndarray
    widths: np.ndarray
    status: str = "ok"

    @property
    def steps(self) -> int:
        return int(self.strike_times.size)

    @property
    def fell(self) -> bool:
        return self.status != "ok"

    @property
    def hip(self) -> np.ndarray:
        """Hip positions (x forward along the ground, y up from it), with the stance foot
        advancing at each heel strike."""
        ell = self.walker.leg_length
        foot = np.zeros(self.t.size)
        if self.strike_times.size:
            k = np.searchsorted(self.strike_times, self.t, side="right")
            lengths = 2.0 * ell * np.sin(np.abs(self.strike_states[:, 0]))
            foot = np.concatenate([[0.0], np.cumsum(lengths)])[k]
        th = self.state[:, 0]
        return np.column_stack([foot - ell * np.sin(th), ell * np.cos(th)])

    def plot(self, ax=None, save=None, overwrite=False, every=None):
        """A stick figure of the walk (legs at the heel strikes and in between); returns the
        axes (``save``: also write the figure)."""
        from ..plotting import plot_walk, save_figure

        ax = plot_walk(self, ax=ax, every=every)
        if save is not None:
            save_figure(ax, save, overwrite=overwrite)
        return ax

    def animate(self, path, *, fps=25, overwrite=False, progress=None):
        """An animation of the walk: a GIF (or MP4 where ffmpeg is installed); returns the
        path written (a PNG strip of frames when no writer is available). ``progress``:
        True for progress on stderr, or a callable ``progress(frames done, frames)``."""
        from ..plotting import animate_walk

        return animate_walk(self, path, fps=fps, overwrite=overwrite, progress=progress)

    def __repr__(self) -> str:
        return (
            f"WalkTrajectory({self.walker.kind}: {self.steps} steps in {self.t[-1]:.4g}, "
            f"status={self.status})"
        )


def simulate_walk(
    walker=None,
    steps=20,
    pulse=None,
    *,
    state=None,
    controller=None,
    pushes=(),
    rtol=1e-10,
    samples_per_step=60,
    max_samples=1_000_000,
    progress=None,
):
    """Walk ``steps`` steps from ``state`` (the state just after a heel strike; the gait's
    by default, so pass one to perturb it). ``pushes``: (step, delta_theta_rate) pairs, a
    change of the stance leg's rate just after that heel strike. ``controller``: any
    object with ``on_peak(theta) -> width`` (called with theta just after each heel strike)
    chooses each pulse's width. Stops early, with a :class:`WalkerFell` warning, where the
    walker falls or a muscle reaches its thread length. At most ``max_samples`` samples of
    the motion are kept (a longer walk is thinned evenly; every heel strike is kept).
    ``progress``: True for a line on stderr at each tenth of a walk that takes over 2 s,
    or a callable(steps done, steps)."""
    walker = SimplestWalker() if walker is None else _check_walker(walker)
    if isinstance(walker, PneumaticWalker) and pulse is None:
        pulse = LEVEL_GROUND_PULSE
    if isinstance(walker, SimplestWalker):
        pulse = None
    steps = int(check_number("steps", steps, "", low=1.0, low_open=False, high=1e6))
    par = walker._par(pulse, rtol).copy()
    nd = state_size(par)
    if state is None:
        state = find_gait(walker, pulse, rtol=rtol).state
    state = np.asarray(state, float)
    if state.shape != (nd,) or not np.all(np.isfinite(state)):
        raise ParameterError(f"state must be {nd} finite numbers, got {state.tolist()}")
    pushes = check_pushes(pushes, steps)
    check_controller(controller)
    run = Stepper(par, 0.0, record_rows=4096)
    x = run.x
    x[:nd] = state
    if isinstance(max_samples, bool) or not isinstance(max_samples, int) or max_samples < 2:
        raise ParameterError(f"max_samples must be an integer >= 2, got {max_samples!r}")
    samples = _Recorder(max_samples, cols=1 + nd)  # a long walk thinned evenly: bounded
    samples.add(np.concatenate([[0.0], state])[None, :])
    strikes, strike_states, widths = array("d"), array("d"), array("d")  # compact
    t0 = 0.0
    status = "ok"
    with Progress("walk", steps, "steps", progress) as report:
        for k in range(steps):
            report(k)
            if k in pushes:
                x[_w.X_THD] += pushes[k]
            width = pulse.width if pulse is not None else 0.0
            if controller is not None and pulse is not None:
                width = float(controller.on_peak(float(x[_w.X_TH])))
                width = min(max(width, 0.0), 10.0)
            widths.append(width)
            set_width(par, width)
            run.start()
            code, t = _step(run, width, samples, t0)
            if code != SECTION:
                status = S.by_code(code).name if code < 100 else "falls"
                break
            run.reset()
            t0 = t
            strikes.append(t)
            strike_states.extend(x[:nd])
    if status != "ok":
        warnings.warn(
            f"the walker stopped after {len(strikes)} steps: {status}", WalkerFell, stacklevel=2
        )
    return WalkTrajectory(
        walker=walker,
        pulse=pulse,
        t=samples.array()[:, 0].copy(),
        state=samples.array()[:, 1:].copy(),
        strike_times=np.frombuffer(strikes, dtype=float).copy(),
        strike_states=np.frombuffer(strike_states, dtype=float).reshape(-1, nd).copy(),
        widths=np.frombuffer(widths, dtype=float)[: len(strikes)].copy(),
        status=status,
    )


def check_pushes(pushes, steps):
    """{step: change of the stance leg's rate} from (step, rate) pairs, each step one of
    the walk's (a push after its end would never happen)."""
    out = {}
    for item in pushes:
        try:
            k, rate = item
        except (TypeError, ValueError):
            raise ParameterError(
                f"pushes must be (step, rate) pairs, got {format_value(item)}"
            ) from None
        k = check_count("push step", k, 0, max(steps - 1, 0))
        out[k] = check_number("push rate", rate, "rad/s", low=-100.0, high=100.0)
    return out


def _step(run, width, samples, t0):
    """One step from t0: the pulse, then on to heel strike, recording the samples;
    (how it ended, the time)."""
    nd = state_size(run.par)
    run.t, run.h = t0, min(run.max_step, run.first_step)
    end = t0 + run.time_limit
    phases = ((t0 + width, True), (end, False)) if width > 0 else ((end, False),)
    for t_end, on in phases:
        run.valve(on)
        while True:
            st, nrec = run.advance(t_end)
            samples.add(run.rec[:nrec, : 1 + nd])
            if st != FULL:
                break
        if st == SECTION:  # heel strike (during the pulse too: the step ends there)
            return SECTION, run.t
        if st != END:
            return st, run.t
        run.h = min(run.h, run.first_step)
    return S.FALLS, run.t


# --- the step map from Python: period two ----------------------------------------------
def _step_map(par, y, ws_tuple, jacobian=True):
    """One step from y; (status, y', J) with J = d y'/d y (m x m)."""
    ws, out, _, _, tally, rec0, _ = ws_tuple
    m = section_size(par)
    n = integrated_size(par, m if jacobian else 0)
    y0 = np.zeros(SECTION_SIZE)
    y0[:m] = y
    tally[:] = 0.0
    st = _pack.cycles_for(par).return_map(y0, par, n, ws, out, tally, rec0)
    y1, jac, _, period = after_one_period(out, m)
    return int(st), y1, jac, period


@dataclass(frozen=True)
class PeriodTwoGait:
    """A period-two gait: two alternating steps (states just after each heel strike, in
    the order walked), their step times, and the multipliers of the two-step map."""

    walker: object
    states: np.ndarray  # 2 x m section coordinates
    step_periods: np.ndarray
    multipliers: np.ndarray

    @property
    def stable(self) -> bool:
        return bool(np.abs(self.multipliers).max() < 1.0)


def find_period_two(walker, pulse=None, *, guess, rtol=1e-10, max_iter=30, tol=1e-12):
    """The period-two gait near ``guess`` (section coordinates of one of its two steps) by
    Newton on the two-step map P(P(y)) = y, its Jacobian the product of the steps'."""
    walker = _check_walker(walker)
    if isinstance(walker, PneumaticWalker) and pulse is None:
        pulse = LEVEL_GROUND_PULSE
    par = walker._par(None if isinstance(walker, SimplestWalker) else pulse, rtol)
    m = section_size(par)
    y = np.asarray(guess, float).copy()
    if y.shape != (m,):
        raise ParameterError(f"guess must be {m} numbers, got {y.tolist()}")
    work = _pack.new_workspaces()
    for _ in range(max_iter):
        st1, y1, j1, t1 = _step_map(par, y, work)
        st2, y2, j2, t2 = _step_map(par, y1, work) if st1 == 0 else (st1, y1, j1, 0.0)
        if st1 != 0 or st2 != 0:
            raise error_for_status(
                st1 or st2, "for " + _where(walker, pulse), NoGait, "period-two gait"
            )
        r = y2 - y
        d = np.linalg.solve(j2 @ j1 - np.eye(m), -r)
        y = y + d
        if np.abs(d).max() < tol:
            break
    else:
        raise NoGait(f"no period-two gait found near {np.asarray(guess).tolist()}", "not-converged")
    _, y1, j1, t1 = _step_map(par, y, work)
    _, _, j2, t2 = _step_map(par, y1, work)
    return PeriodTwoGait(walker, np.array([y, y1]), np.array([t1, t2]), np.linalg.eigvals(j2 @ j1))


# --- maps of gaits ----------------------------------------------------------------------------
_GAIT_VARIABLES = {
    "speed": ("m/s", "walking speed"),  # units: WALK_UNITS
    "step_length": ("m", "step length"),
    "step_period": ("s", "step time"),
    "multiplier_modulus": ("1", "modulus of the step map's dominant multiplier"),
    "cost_of_transport": ("1", "mechanical cost of transport"),
    "air_mg_per_step": ("mg", "air taken from the high line per step"),
    "free_air_nl_min": ("NL/min", "free air consumption"),
}
WALK_UNITS = {  # (length, time, speed) as each walker reports them
    "pneumatic": ("m", "s", "m/s"),
    "simplest": ("l", "sqrt(l/g)", "sqrt(g l)"),  # dimensionless: legs of length l = 1
}
MAX_GAIT_POINTS = 200_000


_GAIT_NUMBERS = tuple(_GAIT_VARIABLES)  # the columns of a stored point, then status, guess
_GUESS = 5  # section coordinates kept per point (the pneumatic walker's; NaN beyond)
GAIT_CHUNK = 64  # points of the walk through the grid a store keeps together


def gait_atlas(
    walker=None,
    p_nominal=None,
    delta_p=None,
    width=None,
    *,
    axes=None,
    client=None,
    progress=None,
    store=None,
    overwrite=False,
    wait=False,
):
    """Gaits over a grid: the pulse settings (the pneumatic walker) and any walker fields
    given in ``axes`` (e.g. ``{"slope": [...]}``, ``{"hip_mass": [...]}``). Each point is
    warm-started from the last gait found (the grid is walked so that each point
    neighbours the last). Returns an ``xarray.Dataset`` with speed, step_length,
    step_period, multiplier_modulus, stable, cost_of_transport, air and status.

    ``store``: a ``.nc`` file, as for :func:`pamjoint.atlas`: the walk's finished stretches
    are kept beside it, so the same call after an interruption continues where it stopped
    (from the same warm starts: the same numbers); a finished atlas of the same grid is
    read back, anything else there refused unless ``overwrite``; ``wait`` for another
    process writing it. ``progress``: True for lines on stderr on a long run, or a
    callable(points done, points). ``client``: a ``dask.distributed.Client`` that computes
    the stretches of GAIT_CHUNK points as its tasks, each from the walker's cold start
    (deterministic, so a run again or resumed gives the same numbers; they agree with the
    walk's to the solver's tolerance, and the two never share a store)."""
    grid = _GaitGrid(walker, p_nominal, delta_p, width, axes, own_stretches=client is not None)
    return engine.run(
        _GaitWalk(grid), store=store, overwrite=overwrite, wait=wait, client=client,
        progress=progress,
    )  # fmt: skip


class _GaitGrid:
    """A gait atlas's grid: the walker, its dimensions and coordinates, the walk's order."""

    def __init__(self, walker, p_nominal, delta_p, width, axes, own_stretches=False):
        self.own_stretches = own_stretches  # each stretch from the cold start (Dask)
        walker = SimplestWalker() if walker is None else _check_walker(walker)
        dims, coords = [], {}
        if isinstance(walker, PneumaticWalker):
            base = LEVEL_GROUND_PULSE
            for name, v in (("p_nominal", p_nominal), ("delta_p", delta_p), ("width", width)):
                vals = np.atleast_1d(np.asarray(getattr(base, name) if v is None else v, float))
                if vals.size > 1:
                    dims.append(name)
                coords[name] = vals
        elif any(v is not None for v in (p_nominal, delta_p, width)):
            raise ParameterError("the simplest walker has no pulse: give only axes={'slope': ...}")
        names = [f.name for f in fields(walker) if f.name != "joint"]
        for name, vals in (axes or {}).items():
            if name not in names:
                raise ParameterError(
                    f"axes: {name!r} is not a field of {type(walker).__name__} (one of "
                    f"{', '.join(names)})"
                )
            dims.insert(0, name)
            coords[name] = np.atleast_1d(np.asarray(vals, float))
        self.walker, self.dims, self.coords, self.axes = walker, dims, coords, dict(axes or {})
        self.shape = tuple(coords[d].size for d in dims)
        self.size = int(np.prod(self.shape)) if self.shape else 1
        if self.size > MAX_GAIT_POINTS:
            raise ParameterError(f"the grid has {self.size} points; at most {MAX_GAIT_POINTS}")
        self.order = list(_serpentine(self.shape))

    def signature(self) -> str:
        """The grid's hash (with how its stretches start: a Dask run's numbers agree with
        the walk's to the solver's tolerance only, so neither resumes the other)."""
        import hashlib
        import json

        from .. import __version__

        h = hashlib.sha256()
        what = {"kind": "gaits", "dims": self.dims, "walker": self.walker.to_dict()}
        if self.own_stretches:
            what["stretches"] = "own"
        h.update(json.dumps({**what, "version": __version__, "chunk": GAIT_CHUNK},
                            sort_keys=True, default=str).encode())  # fmt: skip
        for name in sorted(self.coords):
            h.update(name.encode() + np.ascontiguousarray(self.coords[name]).tobytes())
        return h.hexdigest()[:32]

    def point(self, idx):
        """The walker and the pulse at grid index ``idx``."""
        point = {d: float(self.coords[d][i]) for d, i in zip(self.dims, idx, strict=True)}
        w = (
            self.walker.replace(**{n: v for n, v in point.items() if n in self.axes})
            if self.axes
            else self.walker
        )
        pulse = None
        if isinstance(w, PneumaticWalker):
            pulse = Pulse(
                *(point.get(n, float(self.coords[n][0])) for n in ("p_nominal", "delta_p", "width"))
            )
        return w, pulse

    def dataset(self, results):
        """The dataset of the walk's results (rows in grid order)."""
        import xarray as xr

        dims, shape = self.dims, self.shape
        status = results[:, len(_GAIT_NUMBERS)].astype(np.int8)
        length, time, speed = WALK_UNITS[self.walker.kind]
        units = {"speed": speed, "step_length": length, "step_period": time}
        data = {
            name: (
                dims,
                results[:, k].reshape(shape),
                {"units": units.get(name, u), "long_name": ln},
            )
            for k, (name, (u, ln)) in enumerate(_GAIT_VARIABLES.items())
        }
        data["stable"] = (dims, (status == S.OK).reshape(shape), {"long_name": "a stable gait"})
        data["status"] = (dims, status.reshape(shape), {"long_name": "status of the grid point"})
        ds_coords = {}
        for name, vals in self.coords.items():
            value = (name, vals) if name in dims else ((), float(vals[0]))
            ds_coords[name] = (*value, _coordinate_attrs(name))
        attrs = {
            "title": f"pamjoint gaits of the {self.walker.kind} walker",
            "status_meanings": S.meanings(),
            "signature": self.signature(),
            **{f"walker_{k}": v for k, v in self.walker.to_dict().items()},
        }
        return xr.Dataset(data, coords=ds_coords, attrs=attrs)


def _coordinate_attrs(name) -> dict:
    """Units and long name of a gait atlas's coordinate: a pulse setting, a walker field
    (the simplest walker's one field, its slope, is in rad)."""
    if name in PULSE_FIELDS:
        return {"units": PULSE_FIELDS[name].unit, "long_name": PULSE_FIELDS[name].description}
    unit, _, _, description = _PNEUMATIC_BOUNDS[name]
    return {"units": unit, "long_name": description}


def _gait_row(g):
    """A gait's stored numbers (status and section coordinates follow)."""
    air = g.air
    return [
        g.speed,
        g.step_length,
        g.step_period,
        g.multiplier_modulus,
        g.cost_of_transport,
        air.get("air_mg_per_step", np.nan),
        air.get("free_air_nl_min", np.nan),
    ]


class _GaitWalk(engine.GridRun):
    """A gait atlas being computed (an ``engine.GridRun``): the walk through the
    grid cut into stretches of GAIT_CHUNK points, each point warm-started from the last
    gait found and from the computed neighbours; a stretch keeps the gaits' section
    coordinates, so that a resumed walk starts from the same guesses. With Dask, each
    stretch is a task on its own from the cold start."""

    label, unit = "gait atlas", "points"

    def __init__(self, grid):
        self.grid = grid
        self.columns = len(_GAIT_NUMBERS) + 1 + _GUESS
        self.results = np.full((grid.size, self.columns), np.nan)  # rows in grid order
        self.flat = [
            np.ravel_multi_index(idx, grid.shape) if grid.shape else 0 for idx in grid.order
        ]
        self.stretches = [
            list(range(start, min(start + GAIT_CHUNK, grid.size)))
            for start in range(0, grid.size, GAIT_CHUNK)
        ]
        self.kept = {}

    def signature(self) -> str:
        return self.grid.signature()

    def chunk_shapes(self):
        return [(len(stretch), self.columns) for stretch in self.stretches]

    def weight(self, c: int) -> int:
        return len(self.stretches[c])

    def absorb(self, c, rows) -> None:
        self.kept[c] = rows
        for r, k in enumerate(self.stretches[c]):
            self.results[self.flat[k]] = rows[r]

    def task(self, c, pending):
        return _gait_stretch, (self.grid, self.stretches[c])

    def solve_here(self, pending, finish, report) -> None:
        """The walk, stretch by stretch: each computed one warm-started from those before
        it (read back or computed)."""
        found, guess, pending = {}, None, set(pending)
        for c, stretch in enumerate(self.stretches):
            if c in pending:
                finish(c, _gait_stretch(self.grid, stretch, guess, found, report))
            rows = self.kept[c]
            for r, k in enumerate(stretch):
                y = rows[r, len(_GAIT_NUMBERS) + 1 :]
                found.pop(self.grid.order[k], None)
                if np.isfinite(y[0]):
                    found[self.grid.order[k]] = y[np.isfinite(y)]
            last = rows[-1, len(_GAIT_NUMBERS) + 1 :]
            guess = last[np.isfinite(last)] if np.isfinite(last[0]) else None

    def dataset(self):
        return self.grid.dataset(self.results)


def _gait_stretch(grid, stretch, guess=None, found=None, report=None):
    """The rows of a stretch of the walk (indices into its order), each point warm-started
    from the last gait and the neighbours found; on its own (a Dask task) from the cold
    start."""
    found = {} if found is None else found
    kept = np.full((len(stretch), len(_GAIT_NUMBERS) + 1 + _GUESS), np.nan)
    for r, k in enumerate(stretch):
        kept[r], guess = _gait_point(grid, grid.order[k], guess, found)
        if report is not None:
            report(k + 1)
    return kept


def _gait_point(grid, idx, guess, found):
    """(the stored row of the point, the next warm start)."""
    row = np.full(len(_GAIT_NUMBERS) + 1 + _GUESS, np.nan)
    w, pulse = grid.point(idx)
    guesses = [guess] + [found[n] for n in _neighbours(idx, grid.shape) if n in found]
    try:
        g = _first_gait(w, pulse, guesses)
    except (NoGait, ParameterError) as exc:
        row[len(_GAIT_NUMBERS)] = S.by_name(getattr(exc, "status", "invalid-setting")).code
        return row, None
    m = 2 if isinstance(w, SimplestWalker) else 5
    y = g.state[[0, 2]] if m == 2 else g.state[[0, 2, 3, 4, 5]]
    row[: len(_GAIT_NUMBERS)] = _gait_row(g)
    row[len(_GAIT_NUMBERS)] = S.by_name(g.status).code
    row[len(_GAIT_NUMBERS) + 1 : len(_GAIT_NUMBERS) + 1 + m] = y
    found[idx] = y
    return row, y


def _first_gait(walker, pulse, guesses):
    """The gait from the first of ``guesses`` (the last gait found, then the grid's
    computed neighbours) that leads to one, else from the cold start: a neighbour across
    the edge of the gaits' region can lead Newton and the walk astray."""
    tried = set()
    for guess in guesses:
        if guess is None or tuple(guess) in tried:
            continue
        tried.add(tuple(guess))
        try:
            return find_gait(walker, pulse, guess=guess)
        except NoGait:
            pass
    return find_gait(walker, pulse)


def _neighbours(idx, shape):
    """The grid points next to idx (one index one step away)."""
    for axis in range(len(idx)):
        for step in (-1, 1):
            j = idx[axis] + step
            if 0 <= j < shape[axis]:
                yield (*idx[:axis], j, *idx[axis + 1 :])


def _serpentine(shape):
    """Grid indices in an order where each point neighbours the last (the last axis runs
    back and forth)."""
    if not shape:
        yield ()
        return
    import itertools

    outer = list(itertools.product(*(range(n) for n in shape[:-1])))
    for k, head in enumerate(outer):
        inner = range(shape[-1]) if k % 2 == 0 else range(shape[-1] - 1, -1, -1)
        for i in inner:
            yield (*head, i)
