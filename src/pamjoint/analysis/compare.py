"""The model against a pulsed run: the joint simulated from a measurement's initial state
beside the measurement, its peaks paired with the measured ones (:func:`compare`)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ..model.joint import Joint, Pulse
from ..model.measurement import (
    Measurement,
    MeasurementError,
    angle_from_rate,
    as_measurement,
    peaks_of,
)

__all__ = ["Comparison", "compare"]


@dataclass(frozen=True)
class Comparison:
    """The model run from a measurement's initial state beside the measurement."""

    measured_peak_times: np.ndarray
    measured_peaks: np.ndarray
    model_peak_times: np.ndarray
    model_peaks: np.ndarray
    rms_theta: float
    trajectory: object = field(repr=False)
    measurement: Measurement = field(repr=False)

    @property
    def measured_periods(self):
        return np.diff(self.measured_peak_times)

    @property
    def model_periods(self):
        return np.diff(self.model_peak_times)

    def __repr__(self) -> str:
        d = self.to_dict()
        worst = d["worst_peak_error_deg"]
        worst = "no peaks paired" if worst is None else f"worst peak error {worst:.3g} deg"
        return (
            f"Comparison({len(d['peaks_measured_deg'])} peaks paired, {worst}, "
            f"rms theta error {d['rms_theta_deg']:.3g} deg)"
        )

    def to_dict(self) -> dict:
        """Peaks paired one to one (the record's and the model's k-th peak after the start),
        their errors, and the RMS error of theta."""
        n = min(self.measured_peaks.size, self.model_peaks.size)
        meas, model = self.measured_peaks[:n], self.model_peaks[:n]
        return {
            "rms_theta_deg": math.degrees(self.rms_theta),
            "peaks_measured_deg": np.degrees(meas).tolist(),
            "peaks_model_deg": np.degrees(model).tolist(),
            "periods_measured_s": np.diff(self.measured_peak_times[:n]).tolist(),
            "periods_model_s": np.diff(self.model_peak_times[:n]).tolist(),
            "worst_peak_error_deg": float(np.degrees(np.abs(meas - model)).max()) if n else None,
            "unpaired_peaks": {
                "measured": int(self.measured_peaks.size - n),
                "model": int(self.model_peaks.size - n),
            },
        }

    def plot(self, ax=None, save=None, overwrite=False):
        """theta of model and measurement against time, peaks marked; returns the axes
        (``save``: also write the figure to that image file)."""
        from ..plotting import plot_comparison, save_figure

        ax = plot_comparison(self, ax=ax)
        if save is not None:
            save_figure(ax, save, overwrite=overwrite)
        return ax


def compare(measured, pulse: Pulse, *, joint: Joint | None = None) -> Comparison:
    """The model beside a pulsed run, both from the record's first peak.

    At a peak the state is known from the record alone (omega = 0, theta the peak, P_AM
    measured or P_N), and the rig's valve fires there as the model's does; from that peak
    on, the model runs free for the rest of the record with pulses at its own peaks.

    Parameters
    ----------
    measured : Measurement or path
        A pulsed run: ``time_s`` with ``theta_rad`` or ``omega_rad_s`` (and optionally
        ``p_activation_pa``), as in ``docs/files.md``.
    pulse : Pulse
        The pulse settings the rig ran with.
    joint : Joint, optional
        The model's joint; the paper's Table I when omitted.

    Returns
    -------
    Comparison
        The peaks of both paired one to one, the RMS error of theta, the model's run.

    Examples
    --------
    >>> import pamjoint as pj
    >>> pulse = pj.Pulse(1.5e5, 0.4e5, 0.1)
    >>> c = pj.compare(pj.synthetic.pulsed_run(pulse, seed=1), pulse)
    >>> len(c.measured_peaks), round(c.to_dict()["rms_theta_deg"], 2)
    (8, 0.23)
    """
    from .simulate import simulate

    joint = Joint.paper() if joint is None else joint
    m = as_measurement(measured, "pulsed_run")
    t = m["time_s"] - m["time_s"][0]
    th = m["theta_rad"] if "theta_rad" in m else None
    angle = th if th is not None else angle_from_rate(t, m["omega_rad_s"])
    tp, yp = peaks_of(t, angle)
    if tp.size < 2:
        col = "theta_rad" if th is not None else "omega_rad_s"
        raise MeasurementError(
            f"{m.source}, column {col}: fewer than two peaks in the record, cannot compare"
        )
    t0 = float(tp[0])
    p0 = float(np.interp(t0, t, m["p_activation_pa"])) if "p_activation_pa" in m else None
    traj = simulate(pulse, float(t[-1]) - t0, theta0=float(yp[0]), omega0=0.0, p0=p0, joint=joint)
    traj = dataclasses.replace(traj, t=traj.t + t0, trigger_times=traj.trigger_times + t0)
    rms = float("nan")
    if th is not None:
        after = t >= t0
        rms = float(np.sqrt(np.mean((np.interp(t[after], traj.t, traj.theta) - th[after]) ** 2)))
    later = traj.trigger_times > t0  # the shared starting peak is not compared
    return Comparison(tp[1:], yp[1:], traj.trigger_times[later], traj.peaks[later], rms, traj, m)
