"""Time simulation of the pulsed joint: triggers, pulses, disturbances, controllers."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import _kernels as K
from .errors import IntegrationError, ParameterError
from .joint import Joint, Pulse, check_number


@dataclass(frozen=True)
class Impulse:
    """A push: an instantaneous change ``delta_omega`` [rad/s] of the rate at ``time`` [s]."""

    time: float
    delta_omega: float

    def __post_init__(self):
        check_number("Impulse.time", self.time, "s", low=0.0, low_open=False)
        check_number("Impulse.delta_omega", self.delta_omega, "rad/s", low=None)


@dataclass(frozen=True)
class TorquePulse:
    """A constant external torque ``torque`` [N m] on the joint from ``time`` for
    ``duration`` [s]."""

    time: float
    duration: float
    torque: float

    def __post_init__(self):
        check_number("TorquePulse.time", self.time, "s", low=0.0, low_open=False)
        check_number("TorquePulse.duration", self.duration, "s")
        check_number("TorquePulse.torque", self.torque, "N m", low=None)


@dataclass(frozen=True)
class PeakNoise:
    """Gaussian noise of standard deviation ``std`` [rad] on the peak angle the controller
    measures (the motion itself is not disturbed); seeded for repeatable runs."""

    std: float
    seed: int = 0

    def __post_init__(self):
        check_number("PeakNoise.std", self.std, "rad", low=0.0, low_open=False)


@dataclass(frozen=True)
class Trajectory:
    """A simulated run. Arrays are sampled at the integrator's steps (and at every event).

    Attributes
    ----------
    t, theta, omega, p_activation : ndarray
        Time [s], angle [rad], rate [rad/s] and activation-muscle pressure [Pa].
    trigger_times, peaks, pulse_widths : ndarray
        Time of each trigger [s], the peak angle there [rad] and the width of the pulse it
        started [s].
    """

    pulse: Pulse
    t: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    p_activation: np.ndarray
    trigger_times: np.ndarray
    peaks: np.ndarray
    pulse_widths: np.ndarray

    @property
    def p_supply(self) -> np.ndarray:
        """Supply pressure P_S of muscle 1 at each sample [Pa] (P_N + dP inside a pulse)."""
        on = np.zeros(self.t.shape, dtype=bool)
        for t0, w in zip(self.trigger_times, self.pulse_widths, strict=True):
            on |= (self.t >= t0) & (self.t < t0 + w)
        return self.pulse.p_nominal + self.pulse.delta_p * on

    @property
    def peaks_deg(self) -> np.ndarray:
        return np.degrees(self.peaks)

    def to_csv(self, path) -> None:
        """Write t, theta, omega, p_activation, p_supply with units in the header."""
        data = np.column_stack([self.t, self.theta, self.omega, self.p_activation, self.p_supply])
        header = "time_s,theta_rad,omega_rad_s,p_activation_pa,p_supply_pa"
        np.savetxt(Path(path), data, delimiter=",", header=header, comments="", fmt="%.10g")

    def plot(self, ax=None):
        """theta, omega and P_AM against time with the pulses shaded; returns the axes."""
        from .plotting import plot_trajectory

        return plot_trajectory(self, ax=ax)


def _width_from(controller, theta_peak, nominal):
    if controller is None:
        return nominal
    w = float(controller.on_peak(float(theta_peak)))
    if not (math.isfinite(w) and w >= 0.0):
        raise ParameterError(f"controller width must be a finite number >= 0 s, got {w!r}")
    return w


def simulate(
    pulse: Pulse,
    duration: float,
    theta0: float = 0.2,
    omega0: float = 0.0,
    p0: float | None = None,
    joint: Joint | None = None,
    disturbances=(),
    controller=None,
    *,
    max_step: float | None = None,
    rtol: float = 1e-10,
) -> Trajectory:
    """Simulate the joint in time.

    A pulse of width ``pulse.width`` (or the controller's choice) starts at every downward
    zero crossing of omega (a positive peak). When the run starts at rest (omega0 == 0)
    at a peak, the first pulse starts at t = 0.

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

    Returns
    -------
    Trajectory
    """
    joint = Joint.paper() if joint is None else joint
    pulse.check_for(joint)
    duration = check_number("duration", duration, "s")
    theta0 = check_number("theta0", theta0, "rad", low=None)
    omega0 = check_number("omega0", omega0, "rad/s", low=None)
    p0 = pulse.p_nominal if p0 is None else check_number("p0", p0, "Pa", low=0.0, low_open=False)
    period_b = 2.0 * math.pi / joint.natural_frequency(pulse.p_nominal)
    if max_step is None:
        max_step = period_b / 100.0
    max_step = check_number("max_step", max_step, "s")
    par = K.pack(joint, pulse, rtol=rtol, max_step=max_step)

    impulses = sorted((d for d in disturbances if isinstance(d, Impulse)), key=lambda d: d.time)
    torques = [d for d in disturbances if isinstance(d, TorquePulse)]
    noises = [np.random.default_rng(d.seed) for d in disturbances if isinstance(d, PeakNoise)]
    stds = [d.std for d in disturbances if isinstance(d, PeakNoise)]
    for d in disturbances:
        if not isinstance(d, Impulse | TorquePulse | PeakNoise):
            raise ParameterError(
                f"disturbances must be Impulse, TorquePulse or PeakNoise, got {type(d).__name__}"
            )
    # every time where the right-hand side changes or the state jumps
    breaks = {d.time for d in impulses} | {d.time for d in torques}
    breaks |= {d.time + d.duration for d in torques}
    breaks = sorted(b for b in breaks if 0.0 < b < duration)

    ws = K.new_workspace()
    x = np.zeros(K.NFULL)
    x[K.X_THETA], x[K.X_OMEGA], x[K.X_P] = theta0, omega0, p0
    ext = np.zeros(2)
    cap = int(1.5 * duration / max_step) + 64
    rec = np.empty((cap, 4))
    rec[0] = (0.0, theta0, omega0, p0)
    nrec = 1
    triggers, peaks, widths = [], [], []
    t, h = 0.0, min(max_step, 0.25 * joint.time_constant)
    pulse_end = -1.0

    def torque_at(tt):
        return sum(d.torque for d in torques if d.time <= tt < d.time + d.duration)

    def trigger(tt):
        measured = x[K.X_THETA] + sum(r.normal(0.0, sd) for r, sd in zip(noises, stds, strict=True))
        w = _width_from(controller, measured, pulse.width)
        triggers.append(tt)
        peaks.append(x[K.X_THETA])
        widths.append(w)
        return tt + w if w > 0.0 else -1.0

    for d in impulses:
        if d.time == 0.0:
            x[K.X_OMEGA] += d.delta_omega
    K.rhs(x, par, False, torque_at(0.0), K.NBASE, ws[0])
    if omega0 == 0.0 and ws[0, K.X_OMEGA] < 0.0:
        pulse_end = trigger(0.0)
    ib = 0
    while t < duration:
        on = pulse_end > t
        stop = duration
        if on:
            stop = min(stop, pulse_end)
        while ib < len(breaks) and breaks[ib] <= t:
            ib += 1
        if ib < len(breaks):
            stop = min(stop, breaks[ib])
        status, t, h, nrec, _ = K.segment(
            x, t, stop, h, par, on, torque_at(t), K.NBASE, True, False, ws, rec, nrec, ext
        )
        if status == K.SEG_FULL:
            rec = np.concatenate([rec, np.empty((cap, 4))])
            continue
        if status < 0:
            raise IntegrationError(f"simulation failed at t = {t:.6g} s: status {status}")
        if status == K.SEG_TRIGGER:
            x[K.X_OMEGA] = 0.0  # on the section exactly
            pulse_end = trigger(t)
        elif t == pulse_end:
            h = min(h, 0.25 * joint.time_constant)
        for d in impulses:
            if d.time == t and t > 0.0:
                x[K.X_OMEGA] += d.delta_omega
                if nrec == rec.shape[0]:
                    rec = np.concatenate([rec, np.empty((cap, 4))])
                rec[nrec] = (t, x[K.X_THETA], x[K.X_OMEGA], x[K.X_P])
                nrec += 1
    rec = rec[:nrec]
    return Trajectory(
        pulse=pulse,
        t=rec[:, 0].copy(),
        theta=rec[:, 1].copy(),
        omega=rec[:, 2].copy(),
        p_activation=rec[:, 3].copy(),
        trigger_times=np.array(triggers),
        peaks=np.array(peaks),
        pulse_widths=np.array(widths),
    )
