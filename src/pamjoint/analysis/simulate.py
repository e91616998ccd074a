"""Time simulation of the pulsed joint: triggers, pulses, disturbances, controllers.

A pulse starts at every positive peak (omega falls through zero); slack switches are
located on the way; the run stops where the model ends (a muscle at its thread length,
the pendulum over the top) and says so in ``Trajectory.status``.
"""

from __future__ import annotations

import math
import warnings
from array import array
from dataclasses import dataclass

import numpy as np

from .. import status as S
from .._numerics.joint_plant import X_OMEGA, X_P, X_THETA
from .._numerics.pack import pack_one, pressure_time_constant
from .._numerics.stepping import FULL, RECORD_COLUMNS, SECTION, Stepper
from ..errors import IntegrationError, ParameterError
from ..model.joint import Joint, Pulse
from ..progress import Progress
from ..validate import (
    check_controller,
    check_instance,
    check_number,
    check_path,
    check_rtol,
    format_value,
)

__all__ = [
    "Impulse",
    "PeakNoise",
    "SimulationStopped",
    "TorquePulse",
    "Trajectory",
    "simulate",
]

MAX_STEPS_PER_RUN = 1e8  # work bound of one simulation (about a minute)
_CHUNK = 65536  # samples the kernel records between two returns to Python


class SimulationStopped(UserWarning):
    """The simulation stopped before its end: the model's limit was reached
    (``Trajectory.status`` names it).

    Examples
    --------
    >>> import warnings
    >>> import pamjoint as pj
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     run = pj.simulate(pj.Pulse(1e5, 2.1e5, 0.1), 30.0)
    >>> run.status, caught[0].category.__name__
    ('overstretched', 'SimulationStopped')
    """


@dataclass(frozen=True)
class Impulse:
    """A push: an instantaneous change of the joint's rate.

    Parameters
    ----------
    time : float
        When [s], from the run's start (>= 0).
    delta_omega : float
        The change of the rate [rad/s] (-1000 .. 1000).

    Examples
    --------
    >>> import pamjoint as pj
    >>> run = pj.simulate(pj.Pulse(1.5e5, 0.4e5, 0.1), 3.0,
    ...                   disturbances=[pj.Impulse(time=1.0, delta_omega=0.3)])
    >>> run.peaks_deg.round(2).tolist()
    [11.46, 10.9, 8.43, 8.28]
    """

    time: float
    delta_omega: float

    def __post_init__(self):
        check_number("Impulse.time", self.time, "s", low=0.0, low_open=False)
        check_number("Impulse.delta_omega", self.delta_omega, "rad/s", low=-1e3, high=1e3)


@dataclass(frozen=True)
class TorquePulse:
    """A constant external torque on the joint over an interval.

    Parameters
    ----------
    time : float
        When it starts [s], from the run's start (>= 0).
    duration : float
        How long it acts [s].
    torque : float
        The torque [N m], positive in the direction of theta (-1e6 .. 1e6).

    Examples
    --------
    >>> import pamjoint as pj
    >>> run = pj.simulate(pj.Pulse(1.5e5, 0.4e5, 0.1), 2.0,
    ...                   disturbances=[pj.TorquePulse(time=0.5, duration=0.05, torque=0.2)])
    >>> run.peaks_deg.round(1).tolist()
    [11.5, 12.8, 12.1]
    """

    time: float
    duration: float
    torque: float

    def __post_init__(self):
        check_number("TorquePulse.time", self.time, "s", low=0.0, low_open=False)
        check_number("TorquePulse.duration", self.duration, "s")
        check_number("TorquePulse.torque", self.torque, "N m", low=-1e6, high=1e6)


@dataclass(frozen=True)
class PeakNoise:
    """Gaussian noise on the peak angle the controller measures (the motion itself is not
    disturbed); seeded for repeatable runs.

    Parameters
    ----------
    std : float
        Standard deviation [rad] (0 .. 1).
    seed : int
        Seed of the noise's generator (>= 0).

    Examples
    --------
    >>> import math
    >>> import pamjoint as pj
    >>> pulse = pj.Pulse(1.5e5, 0.4e5, 0.1)
    >>> cycle = pj.find_limit_cycle(pulse)
    >>> noise = pj.PeakNoise(math.radians(0.05), seed=1)
    >>> run = pj.simulate(pulse, 4.0, theta0=cycle.amplitude_rad, p0=cycle.p_activation,
    ...                   controller=pj.PulseWidthController.for_cycle(cycle),
    ...                   disturbances=[noise])
    >>> bool(abs(run.pulse_widths - 0.1).max() > 0)  # the widths follow the noisy peaks
    True
    """

    std: float
    seed: int = 0

    def __post_init__(self):
        check_number("PeakNoise.std", self.std, "rad", low=0.0, low_open=False, high=1.0)
        if (
            isinstance(self.seed, bool)
            or not isinstance(self.seed, int | np.integer)
            or (self.seed < 0)
        ):
            raise ParameterError(
                f"PeakNoise.seed must be an integer >= 0, got {format_value(self.seed)}"
            )


@dataclass(frozen=True)
class Trajectory:
    """A simulated run: what :func:`simulate` returns.

    Arrays are sampled at the integrator's steps and at every event (thinned evenly when
    the run is longer than its sample budget).

    Parameters
    ----------
    pulse : Pulse
        The pulse settings of the run.
    t, theta, omega, p_activation : ndarray
        Time [s], angle [rad], rate [rad/s] and activation-muscle pressure [Pa].
    trigger_times, peaks, pulse_widths : ndarray
        Time of each trigger [s], the peak angle there [rad] and the width of the pulse it
        started [s].
    status : str
        ``"ok"`` when the run reached its end, else the limit that stopped it
        (``"overstretched"``, ``"over-top"``).
    decimation : int
        Every how many samples were kept (1: all).
    joint : Joint, optional
        The joint that was simulated.
    t_end : float
        The time the run was simulated to [s]: its duration, or where it stopped (the
        last sample kept may be earlier when the samples were thinned).

    Examples
    --------
    >>> import pamjoint as pj
    >>> run = pj.simulate(pj.Pulse(1.5e5, 0.4e5, 0.1), 3.0)
    >>> run.status, len(run.trigger_times), round(float(run.t[-1]), 6)
    ('ok', 4, 3.0)
    """

    pulse: Pulse
    t: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    p_activation: np.ndarray
    trigger_times: np.ndarray
    peaks: np.ndarray
    pulse_widths: np.ndarray
    status: str = "ok"
    decimation: int = 1
    joint: Joint | None = None
    t_end: float = math.nan

    @property
    def p_supply(self) -> np.ndarray:
        """Supply pressure P_S of muscle 1 at each sample [Pa] (P_N + dP inside a pulse)."""
        return self.supply_at(self.t)

    def supply_at(self, times) -> np.ndarray:
        """Supply pressure P_S of muscle 1 at ``times`` [Pa] (P_N + dP inside a pulse)."""
        times = np.asarray(times, dtype=float)
        on = np.zeros(times.shape, dtype=bool)
        ends = self.trigger_times + self.pulse_widths
        k = np.searchsorted(self.trigger_times, times, side="right") - 1
        ok = k >= 0
        on[ok] = times[ok] < ends[k[ok]]
        return self.pulse.p_nominal + self.pulse.delta_p * on

    def animate(self, path, *, fps=25, overwrite=False, progress=None):
        """Write the run as an animation, ``.gif`` or ``.mp4``: the pendulum and its two
        muscles (length, diameter and pressure) beside theta and P_AM against time. At
        most ``plotting.MAX_FRAMES`` frames (a longer run plays faster than real time).
        ``progress``: True for progress on stderr, or a callable ``progress(frames done,
        frames)``. Returns the path written."""
        from ..plotting import animate_joint

        return animate_joint(self, path, fps=fps, overwrite=overwrite, progress=progress)

    @property
    def peaks_deg(self) -> np.ndarray:
        return np.degrees(self.peaks)

    def to_csv(self, path, *, overwrite: bool = False) -> None:
        """Write time_s, theta_rad, omega_rad_s, p_activation_pa, p_supply_pa (the pulsed-run
        format :func:`pamjoint.compare` reads). At a push, the state after it is written.
        An existing file pamjoint did not write is replaced only with ``overwrite``."""
        from ..outputs import csv_header, writing

        path = check_path("path", path)
        keep = np.ones(self.t.size, dtype=bool)
        keep[:-1] = np.diff(self.t) > 0.0  # a push repeats a time: keep the later state
        data = np.column_stack([self.t, self.theta, self.omega, self.p_activation, self.p_supply])
        columns = ("time_s", "theta_rad", "omega_rad_s", "p_activation_pa", "p_supply_pa")
        header = csv_header(columns, "a simulated pulsed run")
        with writing(path, "csv", overwrite=overwrite, option="csv") as tmp:
            np.savetxt(tmp, data[keep], delimiter=",", header=header, comments="", fmt="%.12g")

    def plot(self, ax=None, save=None, overwrite=False):
        """theta, omega and P_AM against time with the pulses shaded; returns the axes.
        ``save`` writes the figure to that image file (a script shows nothing otherwise)."""
        from ..plotting import plot_trajectory, save_figure

        axes = plot_trajectory(self, ax=ax)
        if save is not None:
            save_figure(axes, save, overwrite=overwrite)
        return axes

    def __repr__(self) -> str:
        return (
            f"Trajectory({self.t[-1] - self.t[0]:.4g} s, {self.t.size} samples, "
            f"{self.trigger_times.size} pulses, status={self.status})"
        )

    def _repr_html_(self) -> str:
        from .._repr import html_table

        peaks = np.degrees(self.peaks)
        rows = [
            ("duration", f"{self.t[-1] - self.t[0]:.6g}", "s"),
            ("samples", self.t.size, ""),
            ("pulses", self.trigger_times.size, ""),
            ("last peaks", ", ".join(f"{x:.4g}" for x in peaks[-3:]), "deg"),
            ("status", self.status, ""),
        ]
        return html_table("Trajectory", rows)


def _width_from(controller, theta_peak, nominal):
    if controller is None:
        return nominal
    w = controller.on_peak(float(theta_peak))
    if not _is_real(w) or not (math.isfinite(w) and w >= 0.0):
        raise ParameterError(
            f"the controller's width must be a finite number >= 0 s, got {format_value(w)}"
        )
    return float(w)


def _is_real(v):
    return isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool)


_KEPT = 1 + 3  # the columns a trajectory keeps of a kernel's record: t, theta, omega, P_AM


class Recorder:
    """Samples from the kernel's chunks in one buffer; past ``max_samples`` every second
    sample is dropped (and from then on, every second offered one), so that the kept
    samples stay evenly spread. Memory: at most ``max_samples`` rows of t, theta, omega
    and P_AM."""

    def __init__(self, max_samples, cols=_KEPT):
        self.max = max_samples
        self.buf = np.empty((min(max_samples, 4096), cols))
        self.n = 0
        self.seen = 0  # samples offered so far
        self.stride = 1

    def add(self, rows):
        k = rows.shape[0]
        if k == 0:
            return
        rows = rows[:, : self.buf.shape[1]]
        start = self.seen  # the buffer holds the samples whose index is a multiple of stride
        self.seen += k
        kept = rows[(-start) % self.stride :: self.stride]
        while self.n + kept.shape[0] > self.max:
            half = (self.n + 1) // 2
            self.buf[:half] = self.buf[: self.n : 2]  # every second row to the front
            self.n = half
            self.stride *= 2
            kept = rows[(-start) % self.stride :: self.stride]
        m = kept.shape[0]
        if self.n + m > self.buf.shape[0]:
            size = min(self.max, max(2 * self.buf.shape[0], self.n + m))
            grown = np.empty((size, self.buf.shape[1]))
            grown[: self.n] = self.buf[: self.n]
            self.buf = grown
        self.buf[self.n : self.n + m] = kept
        self.n += m

    def array(self):
        return self.buf[: self.n]


def simulate(
    pulse: Pulse,
    duration: float,
    theta0: float = 0.2,
    omega0: float = 0.0,
    p0: float | None = None,
    *,
    joint: Joint | None = None,
    disturbances=(),
    controller=None,
    max_step: float | None = None,
    rtol: float = 1e-10,
    max_samples: int = 1_000_000,
    sample_rate: float | None = None,
    progress=None,
) -> Trajectory:
    """Simulate the joint in time.

    A pulse of width ``pulse.width`` (or the controller's choice) starts at every downward
    zero crossing of omega (a positive peak). When the run starts at rest (omega0 == 0)
    at a peak, the first pulse starts at t = 0. The run stops early, with a
    :class:`SimulationStopped` warning and ``Trajectory.status``, where the model ends: a
    muscle at its thread length (``overstretched``) or the pendulum over the top.

    Parameters
    ----------
    pulse : Pulse
        The pressure course.
    duration : float
        Length of the run [s].
    theta0, omega0 : float
        Initial angle [rad] and rate [rad/s].
    p0 : float, optional
        Initial activation pressure [Pa]; P_N when omitted.
    joint : Joint, optional
        The paper's Table I when omitted.
    disturbances : sequence of Impulse, TorquePulse or PeakNoise
        Pushes, torque pulses, and noise on the peak the controller measures.
    controller : object with ``on_peak(theta_peak) -> width``, optional
        Called at every trigger with the peak angle [rad]; returns that pulse's width [s].
    max_step : float, optional
        Largest integration step [s] (sets the sampling density); period/100 by default.
    rtol : float
        Relative tolerance of the step control.
    max_samples : int
        Most samples kept; a longer run is thinned evenly (``Trajectory.decimation``
        says by how much). Triggers, peaks and widths are always kept whole.
    sample_rate : float, optional
        Record the state exactly at multiples of 1/sample_rate [Hz] (as a data logger
        would) instead of at the integrator's steps.
    progress : bool or callable(done_s, total_s), optional
        True: a line on stderr at each tenth of a run that takes over 2 s; a callable is
        told the simulated time as the run goes.

    Returns
    -------
    Trajectory
        The run: samples, triggers, peaks, widths and its status.

    Examples
    --------
    >>> import pamjoint as pj
    >>> pulse = pj.Pulse(1.5e5, 0.4e5, 0.1)
    >>> run = pj.simulate(pulse, 40.0)  # from theta0 = 0.2 rad
    >>> round(float(run.peaks_deg[-1]), 2)  # settling on the cycle's 7.378 deg
    7.38
    """
    joint = Joint.paper() if joint is None else check_instance("joint", joint, Joint)
    check_instance("pulse", pulse, Pulse).check_for(joint)
    check_controller(controller)
    duration = check_number("duration", duration, "s", high=1e7)
    theta0 = check_number("theta0", theta0, "rad", low=-math.pi, high=math.pi)
    omega0 = check_number("omega0", omega0, "rad/s", low=-1e3, high=1e3)
    if p0 is None:
        p0 = pulse.p_nominal
    p0 = check_number("p0", p0, "Pa", low=-joint.ambient_pressure, high=10 * joint.p_max)
    period_b = 2.0 * math.pi / joint.natural_frequency(pulse.p_nominal)
    max_step = period_b / 100.0 if max_step is None else max_step
    max_step = check_number("max_step", max_step, "s")
    if duration / max_step > MAX_STEPS_PER_RUN:
        raise ParameterError(
            f"duration / max_step must be <= {MAX_STEPS_PER_RUN:g} steps, got "
            f"{duration:g} s / {max_step:g} s = {duration / max_step:.3g}: use a larger "
            f"max_step or a shorter run"
        )
    rtol = check_rtol(rtol)
    if isinstance(max_samples, bool) or not isinstance(max_samples, int) or max_samples < 2:
        raise ParameterError(f"max_samples must be an integer >= 2, got {max_samples!r}")
    if sample_rate is not None:
        sample_rate = check_number("sample_rate", sample_rate, "Hz", high=1e6)
        if duration * sample_rate > MAX_STEPS_PER_RUN:
            raise ParameterError(
                f"duration * sample_rate must be <= {MAX_STEPS_PER_RUN:g} samples, got "
                f"{duration * sample_rate:.3g}"
            )
    impulses, torques, noises = _split_disturbances(disturbances)
    par = pack_one(joint, pulse, rtol=rtol, max_step=max_step, t_max=np.inf)
    run = _Run(par, pulse, controller, noises, max_samples, sample_rate)
    run.start(theta0, omega0, p0, impulses, torques)
    with Progress("simulate", duration, "s", progress) as report:
        run.go(duration, impulses, torques, 0.25 * pressure_time_constant(joint), report)
    cols = np.ascontiguousarray(run.recorder.array().T)  # one row a quantity
    stride, run.recorder = run.recorder.stride, None
    if run.status != "ok":
        warnings.warn(
            f"the simulation stopped at t = {run.t:.6g} s: {S.by_name(run.status).sentence} "
            f"(status {run.status})",
            SimulationStopped,
            stacklevel=2,
        )
    return Trajectory(
        pulse=pulse,
        t=cols[0],
        theta=cols[1 + X_THETA],
        omega=cols[1 + X_OMEGA],
        p_activation=cols[1 + X_P],
        trigger_times=np.frombuffer(run.triggers, dtype=float),
        peaks=np.frombuffer(run.peaks, dtype=float),
        pulse_widths=np.frombuffer(run.widths, dtype=float),
        status=run.status,
        decimation=stride,
        joint=joint,
        t_end=float(run.t),
    )


def _split_disturbances(disturbances):
    impulses, torques, noises = [], [], []
    for d in disturbances:
        if isinstance(d, Impulse):
            impulses.append(d)
        elif isinstance(d, TorquePulse):
            torques.append(d)
        elif isinstance(d, PeakNoise):
            noises.append((np.random.default_rng(d.seed), d.std))
        else:
            raise ParameterError(
                f"disturbances must be Impulse, TorquePulse or PeakNoise, got {type(d).__name__}"
            )
    return sorted(impulses, key=lambda d: d.time), torques, noises


class _Run:
    """The state of one simulation between kernel calls."""

    def __init__(self, par, pulse, controller, noises, max_samples, sample_rate=None):
        self.rate = sample_rate
        self.k_next = 1  # the next sample time is k_next / rate
        self.pulse = pulse
        self.controller = controller
        self.noises = noises
        self.run = Stepper(par, 0.0, _CHUNK if sample_rate is None else 0)
        self.x = self.run.x
        self.recorder = Recorder(max_samples)
        self.triggers, self.peaks, self.widths = array("d"), array("d"), array("d")
        self.pulse_end = -1.0
        self.status = "ok"

    @property
    def t(self) -> float:
        return self.run.t

    def sample(self):
        """Record the state now."""
        row = np.zeros((1, RECORD_COLUMNS))
        row[0, 0] = self.t
        row[0, 1:4] = self.x[:3]
        self.recorder.add(row)

    def trigger(self):
        measured = self.x[X_THETA] + sum(r.normal(0.0, sd) for r, sd in self.noises)
        w = _width_from(self.controller, measured, self.pulse.width)
        self.triggers.append(self.t)
        self.peaks.append(self.x[X_THETA])
        self.widths.append(w)
        self.pulse_end = self.t + w if w > 0.0 else -1.0

    def start(self, theta0, omega0, p0, impulses, torques):
        x = self.x
        x[X_THETA], x[X_OMEGA], x[X_P] = theta0, omega0, p0
        for d in impulses:
            if d.time == 0.0:
                x[X_OMEGA] += d.delta_omega
        self.run.set_torque(sum(d.torque for d in torques if d.time <= 0.0 < d.time + d.duration))
        self.run.start()
        self.sample()
        if x[X_OMEGA] == 0.0 and self.run.rate()[X_OMEGA] < 0.0:
            self.trigger()

    def go(self, duration, impulses, torques, h0, report=lambda done: None):
        breaks = {d.time for d in impulses} | {d.time for d in torques}
        breaks |= {d.time + d.duration for d in torques}
        breaks = sorted(b for b in breaks if 0.0 < b < duration)
        run, x = self.run, self.x
        run.h = min(run.max_step, h0)
        ib = 0
        while self.t < duration:
            on = self.pulse_end > self.t
            run.valve(on)
            stop = min(duration, self.pulse_end) if on else duration
            while ib < len(breaks) and breaks[ib] <= self.t:
                ib += 1
            if ib < len(breaks):
                stop = min(stop, breaks[ib])
            if self.rate is not None:
                stop = min(stop, self.k_next / self.rate)
            run.set_torque(sum(d.torque for d in torques if d.time <= self.t < d.time + d.duration))
            st, nrec = run.advance(stop)
            report(self.t)
            if self.rate is None:
                self.recorder.add(run.rec[:nrec])
            elif self.t == self.k_next / self.rate:
                self.sample()
                self.k_next += 1
            if st in (FULL, S.STEP_BUDGET):
                continue  # a chunk of the run: go on (Ctrl-C is seen between chunks)
            if st in (S.OVERSTRETCHED, S.OVER_TOP):
                self.status = S.by_code(st).name
                return
            if st == S.INTEGRATION:
                raise IntegrationError(
                    f"the simulation failed at t = {self.t:.6g} s: {S.by_code(st).sentence}",
                    S.by_code(st).name,
                )
            if st == SECTION:
                x[X_OMEGA] = 0.0  # on the section exactly
                self.trigger()
            elif self.t == self.pulse_end:
                run.h = min(run.h, h0)
            for d in impulses:
                if d.time == self.t and self.t > 0.0:
                    x[X_OMEGA] += d.delta_omega
                    if self.rate is None:  # a logger at a fixed rate sees no extra sample
                        self.sample()
