"""Identify a real rig: the fits of the damping ratio and of the muscle law to its
records (:mod:`pamjoint.model.measurement` reads them: the formats are there and in
``docs/files.md``), and model-against-measurement comparison of a pulsed run.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .._numerics import pack as _pack
from .._numerics.pack import pack_one
from ..errors import ParameterError
from ..model import muscle
from ..model.joint import FIELDS, Joint, Pulse
from ..model.measurement import (
    COLUMNS,
    KINDS,
    Measurement,
    MeasurementError,
    angle_from_rate,
    as_measurement,
    check_force_unit,
    free_stretch,
    load,
    peaks_of,
)
from ..validate import check_instance, check_number, check_path, format_value
from .compare import Comparison, compare  # noqa: F401 (pj.identify.compare, as before)

__all__ = [
    "COLUMNS",
    "Comparison",
    "DampingFit",
    "KINDS",
    "Measurement",
    "MeasurementError",
    "MuscleFit",
    "compare",
    "fit_damping",
    "fit_muscle",
    "free_response",
    "load",
    "log_decrement",
]


# --- the free swing -----------------------------------------------------------------------


def initial_state(t, theta, window):
    """(theta, theta') at t[0] from a least-squares cubic over the first ``window`` seconds
    (at least 6 samples): robust to noise where a finite difference is not."""
    n = max(6, int(np.searchsorted(t, t[0] + window)))
    c = np.polyfit(t[:n] - t[0], theta[:n], 3)
    return float(c[3]), float(c[2])


def free_response(p_nominal: float, times, theta0: float, omega0: float = 0.0, *, joint: Joint):
    """theta and omega of the unactuated joint (both muscles at P_N) at ``times``."""
    times = np.asarray(times, float)
    check_number("p_nominal", p_nominal, "Pa", high=joint.p_max)
    pulse = Pulse(p_nominal, 1.0, 1e-3)  # dP and dt unused: no pulse is ever started
    par = pack_one(joint, pulse)
    st, out = _pack.free_run(par, (theta0, omega0, p_nominal), times)
    if st != 0:
        from ..status import by_code

        raise ParameterError(f"the free swing could not be integrated: {by_code(st).sentence}")
    return out[:, 0], out[:, 1]


def log_decrement(t, theta, where="the free swing"):
    """(zeta, damped frequency [rad/s]) from the decay of successive positive peaks.

    For the linearised joint the damping term 2 beta omega_B theta' makes zeta = beta."""
    tp, yp = peaks_of(t, theta)
    if tp.size < 2:
        raise MeasurementError(
            f"{where}: fewer than two peaks, cannot estimate the damping (a longer record "
            f"is needed)"
        )
    delta = np.mean(np.log(yp[:-1] / yp[1:]))
    zeta = delta / math.sqrt(4 * math.pi**2 + delta**2)
    return zeta, 2 * math.pi / float(np.mean(np.diff(tp)))


@dataclass(frozen=True)
class DampingFit:
    """The damping ratio fitted to a free swing (eq. 8)."""

    beta: float
    ci95: tuple
    residual_rms: float  # of theta [rad] (of omega [rad/s] when only a gyro was recorded)
    natural_frequency: float  # omega_B of the model at p_nominal [rad/s]
    measured_frequency: float  # damped frequency of the record [rad/s]
    log_decrement_beta: float  # the start of the fit
    theta0: float
    omega0: float
    joint: Joint = field(repr=False)
    samples_fitted: int = 0  # the record's samples the least squares used (evenly thinned)
    samples: int = 0  # the record's samples

    def __repr__(self) -> str:
        return (
            f"DampingFit(beta={self.beta:.6g} ({self.ci95[0]:.6g} .. {self.ci95[1]:.6g}), "
            f"residual rms {self.residual_rms:.3g}, damped frequency "
            f"{self.measured_frequency:.5g} rad/s)"
        )

    def to_dict(self) -> dict:
        return {
            "beta": self.beta,
            "beta_ci95": list(self.ci95),
            "residual_rms": self.residual_rms,
            "natural_frequency": self.natural_frequency,
            "measured_frequency": self.measured_frequency,
            "log_decrement_beta": self.log_decrement_beta,
            "theta0": self.theta0,
            "omega0": self.omega0,
            "samples": self.samples,
            "samples_fitted": self.samples_fitted,
        }


FIT_SAMPLES = 20_000  # the most samples a least-squares fit uses: a longer record is thinned


def _ci(fit, k, scale=1.0):
    """95 % half-width of parameter k of a scipy least_squares fit."""
    J = fit.jac
    dof = max(1, J.shape[0] - J.shape[1])
    s2 = 2 * fit.cost / dof
    cov = np.linalg.pinv(J.T @ J) * s2
    return 1.96 * math.sqrt(max(cov[k, k], 0.0)) * scale


def fit_damping(data, p_nominal: float, *, joint: Joint | None = None, free=None) -> DampingFit:
    """Fit beta (and the initial state) so that the model's free swing at ``p_nominal``
    matches the record, by least squares started from the logarithmic decrement.

    Angle and rate residuals are each weighted by their own scatter when both are given.
    A record of more than FIT_SAMPLES samples is thinned evenly for the least squares
    (the logarithmic decrement reads all of it): time and memory stay bounded, and the
    interval is that of the samples fitted (``samples_fitted`` of ``samples``).

    Parameters
    ----------
    data : Measurement or path
        A free swing at constant pressure: ``time_s`` with ``theta_rad`` and/or
        ``omega_rad_s`` (a CSV file as in ``docs/files.md``, or a Measurement).
    p_nominal : float
        The pressure both muscles held during the swing [Pa].
    joint : Joint, optional
        The joint whose ``beta`` is fitted; the paper's Table I when omitted.
    free : (float, float), optional
        The stretch of the record that swings free, ``(t0, t1)`` [s] in its ``time_s``
        (None for either end: the record's); the whole record when omitted. A stretch
        whose ``p_activation_pa`` shows the valve opening is refused (a pulsed run is no
        free swing).

    Returns
    -------
    DampingFit
        ``beta`` with its 95 % interval, the residual, the model's and the record's
        frequencies, the joint with the fitted ``beta`` (``.joint``).

    Examples
    --------
    >>> import pamjoint as pj
    >>> fit = pj.fit_damping(pj.synthetic.free_swing(seed=1), p_nominal=1.5e5)
    >>> round(fit.beta, 3), [round(v, 3) for v in fit.ci95]  # made with beta = 0.026
    (0.026, [0.026, 0.026])
    """
    from scipy.optimize import least_squares

    joint = Joint.paper() if joint is None else joint
    p_nominal = check_number("p_nominal", p_nominal, "Pa")
    if free is not None:
        if not isinstance(free, (tuple, list)) or len(free) != 2:
            raise ParameterError(f"free must be (t0, t1) in seconds, got {format_value(free)}")
        free = tuple(None if v is None else check_number(f"free[{i}]", v, "s", low=None)
                     for i, v in enumerate(free))  # fmt: skip
    m = free_stretch(as_measurement(data, "free_swing"), free)
    t = m["time_s"] - m["time_s"][0]
    has_th, has_om = "theta_rad" in m, "omega_rad_s" in m
    th = m["theta_rad"] if has_th else None
    om = m["omega_rad_s"] if has_om else None
    if has_th:
        beta0, wd = log_decrement(t, th, f"{m.source}, column theta_rad")
    else:
        beta0, wd = log_decrement(t, om, f"{m.source}, column omega_rad_s")
    beta0 = max(beta0, 1e-4)
    window = 0.25 * math.pi / joint.natural_frequency(p_nominal)  # an eighth of a period
    th0 = initial_state(t, th, window)[0] if has_th else float(angle_from_rate(t, om)[0])
    om0 = float(om[0]) if has_om else initial_state(t, th, window)[1]
    n = t.size
    stride = -(-n // FIT_SAMPLES)
    if stride > 1:  # evenly thinned, from the first sample (where the state is fitted)
        t = np.ascontiguousarray(t[::stride])  # contiguous: the kernels' own array type
        th = np.ascontiguousarray(th[::stride]) if has_th else None
        om = np.ascontiguousarray(om[::stride]) if has_om else None

    def unpack(z):
        return joint.replace(beta=float(z[0])), z[1], z[2]

    def residual(z, wt=1.0, wo=1.0):
        j, a, b = unpack(z)
        mt, mo = free_response(p_nominal, t, a, b, joint=j)
        parts = []
        if has_th:
            parts.append((mt - th) / wt)
        if has_om:
            parts.append((mo - om) / wo)
        return np.concatenate(parts)

    z0 = np.array([beta0, th0, om0])
    lo, hi = [0.0, -np.pi, -np.inf], [5.0, np.pi, np.inf]
    fit = least_squares(residual, z0, bounds=(lo, hi), x_scale=[0.01, 0.1, 1.0])
    wt = wo = 1.0
    if has_th and has_om:  # weight each signal by its own scatter, then refit
        r = residual(fit.x)
        wt = float(np.std(r[: t.size])) or 1.0
        wo = float(np.std(r[t.size :])) or 1.0
        fit = least_squares(
            residual, fit.x, bounds=(lo, hi), x_scale=[0.01, 0.1, 1.0], args=(wt, wo)
        )
    beta = float(fit.x[0])
    half = _ci(fit, 0)
    fitted = joint.replace(beta=beta)
    mt, mo = free_response(p_nominal, t, fit.x[1], fit.x[2], joint=fitted)
    rms = float(np.sqrt(np.mean((mt - th) ** 2 if has_th else (mo - om) ** 2)))
    return DampingFit(
        beta=beta,
        ci95=(beta - half, beta + half),
        residual_rms=rms,
        natural_frequency=fitted.natural_frequency(p_nominal),
        measured_frequency=wd,
        log_decrement_beta=beta0,
        theta0=float(fit.x[1]),
        omega0=float(fit.x[2]),
        joint=fitted,
        samples_fitted=int(t.size),
        samples=int(n),
    )


# --- the stretch test --------------------------------------------------------------------
@dataclass(frozen=True)
class MuscleFit:
    """A muscle law fitted to a quasi-static stretch test: the coefficients with their 95 %
    intervals, the mean relative force error, the RMS force error [N] beside the largest
    force measured [N], the joint with the law, and (``model="auto"``) every law's fit."""

    values: dict
    ci95: dict
    mean_relative_error: float
    model: str = "chou-hannaford"
    joint: Joint = field(repr=False, default=None)
    rms_force_error_n: float = math.nan
    max_force_n: float = math.nan
    candidates: dict = field(repr=False, default_factory=dict)
    rows: tuple = field(repr=False, default=())  # (length_m, pressure_pa, force_n) fitted
    coefficients: int = 0  # how many were fitted, where not the values' (a table's terms)
    failed: dict = field(repr=False, default_factory=dict)  # law -> why it was not fitted

    def curves(self, points: int = 60) -> dict:
        """Each law's force along the record's range of lengths at each pressure of the
        record: ``{"pressures": [Pa], "length_m": array, "force_n": {law: array (pressure,
        length)}}`` (the kept law's first), for drawing data and fit together."""
        length, pressure, _ = self.rows
        pressures = np.unique(np.round(pressure, 6))
        grid = np.linspace(length.min(), length.max(), points)
        fits = self.candidates or {self.model: self}
        order = [self.model, *(n for n in fits if n != self.model)]
        force = {name: _law_curves(fits[name].joint, grid, pressures) for name in order}
        return {"pressures": pressures, "length_m": grid, "force_n": force}

    def plot(self, ax=None, save=None, overwrite=False):
        """The record and each law's force against length, a colour per pressure (see
        :func:`pamjoint.plotting.plot_muscle_fit`); ``save``: also write it to that image."""
        from ..plotting import plot_muscle_fit, save_figure

        ax = plot_muscle_fit(self, ax=ax)
        if save is not None:
            save_figure(ax, save, overwrite=overwrite)
        return ax

    @property
    def rms_share(self) -> float:
        """The RMS force error as a share of the largest force measured."""
        return self.rms_force_error_n / self.max_force_n

    def __repr__(self) -> str:
        parts = [
            f"{k}={v:.6g}{' ' + FIELDS[k].unit if FIELDS[k].unit else ''} "
            f"({self.ci95[k][0]:.6g} .. {self.ci95[k][1]:.6g})"
            for k, v in self.values.items()
        ]
        return (
            f"MuscleFit({self.model}: {', '.join(parts)}, mean relative error "
            f"{self.mean_relative_error:.3g})"
        )

    def to_dict(self) -> dict:
        d = {
            "muscle_model": self.model,
            "model": self.model,
            **self.values,
            **{f"{k}_ci95": list(v) for k, v in self.ci95.items()},
            "mean_relative_error": self.mean_relative_error,
            "rms_force_error_n": self.rms_force_error_n,
            "max_force_n": self.max_force_n,
            "rms_share_of_max_force": self.rms_share,
            "nominal_length_m": self.joint.nominal_length,
            "mounted_length_m": self.joint.mounted_length,
        }
        if self.candidates:
            d["laws"] = {name: _law_figures(f) for name, f in self.candidates.items()}
            d["laws"].update({name: {"not_fitted": why} for name, why in self.failed.items()})
        return d


def _law_curves(joint, grid, pressures):
    """A law's force along ``grid`` at each pressure; NaN where a tabulated law has no
    measurement (shorter than its shortest row that pulls)."""
    inside = np.ones(grid.size, bool)
    measured = joint.law.measured(joint)
    if measured is not None:
        inside = (grid >= measured[0]) & (grid <= measured[1])
    out = np.full((pressures.size, grid.size), np.nan)
    for k, p in enumerate(pressures):
        out[k, inside] = joint.muscle_force(grid[inside], np.full(inside.sum(), p))
    return out


def _law_figures(fit) -> dict:
    return {
        "rms_force_error_n": fit.rms_force_error_n,
        "rms_share_of_max_force": fit.rms_share,
        "mean_relative_error": fit.mean_relative_error,
        "information_criterion": information_criterion(fit),
        "values": fit.values,
        "ci95": {k: list(v) for k, v in fit.ci95.items()},
    }


def _mounted_at_nominal(joint: Joint, nominal_length: float) -> Joint:
    """The joint with muscles of another nominal length l_N, mounted at it as a data
    sheet's muscle is (:func:`pamjoint.model.presets.muscle_from_datasheet`): the braid's thread,
    the pre-elongation and the volume scaled by l_N over the mounted length L_0 + U_0 (the
    braid's angle at the mount kept). The joint itself when its nominal length is l_N."""
    if nominal_length == joint.nominal_length:
        return joint
    s = nominal_length / joint.mounted_length
    return joint.replace(
        nominal_length=nominal_length,
        thread_length=s * joint.thread_length,
        pre_elongation=s * joint.pre_elongation,
        muscle_volume=s * joint.muscle_volume,
    )


def _stretch_rows(m, joint, nominal_length):
    """(L, P, F) of a stretch test and the joint with its nominal length: lengths as they
    are, or from a contraction column and the nominal length, L = l_N (1 - kappa). A
    nominal length other than the joint's is another muscle: mounted at it."""
    if nominal_length is not None:
        ln = check_number("nominal_length", nominal_length, "m", low=1e-3, high=10.0)
        joint = _mounted_at_nominal(joint, ln)
    if "length_m" in m.columns:
        return m["length_m"], m["pressure_pa"], m["force_n"], joint
    if nominal_length is None:
        raise MeasurementError(
            f"{m.source}, column contraction: a stretch test given as contraction needs the "
            f"muscle's nominal length (nominal_length=, --nominal-length 300mm)"
        )
    return joint.nominal_length * (1.0 - m["contraction"]), m["pressure_pa"], m["force_n"], joint


def fit_muscle(
    data,
    *,
    joint: Joint | None = None,
    model: str | None = None,
    free=None,
    nominal_length: float | None = None,
) -> MuscleFit:
    """Fit a muscle law to a stretch test by least squares on relative force errors.

    ``model`` names a registered law (:mod:`pamjoint.model.muscle`), each fitting its own
    coefficients: ``"chou-hannaford"`` (eq. 5; b and n), ``"tondu-lopez"`` (b, n and
    the end-effect factor k), a law on a cable (its coefficients, on absolute force
    errors, with the contraction from the joint's ``nominal_length``), ``"tabulated"``
    (the file's own force surface); or ``"auto"``: every law, the one kept whose RMS
    force error is smallest once each coefficient is paid for
    (:func:`information_criterion`: six coefficients must buy more than two). By default
    the joint's own law; ``free`` names a subset of one law's coefficients. The braid
    laws start from the closed-form linear fit of eq. (5) (and k = 1). Other fields (the
    pre-elongation, which sets the Tondu-Lopez reference length) are the joint's.

    Parameters
    ----------
    data : Measurement or path
        A stretch test: ``length_m`` (or ``contraction`` with ``nominal_length``),
        ``pressure_pa``, ``force_n`` (a CSV file as in ``docs/files.md``, or a
        Measurement).
    joint : Joint, optional
        The joint whose muscle is fitted; the paper's Table I when omitted.
    model : str, optional
        A law's name (``pamjoint.model.muscle.names()``) or ``auto``; the joint's own law
        when omitted.
    free : sequence of str, optional
        The coefficients to fit (a subset of the law's); all of them when omitted.
    nominal_length : float, optional
        The muscle's nominal (free) length l_N [m]: where a law's contraction is counted
        from, and what
        turns a ``contraction`` column into lengths; the joint's when omitted (needed
        with a contraction column).

    Returns
    -------
    MuscleFit
        The fitted values with their 95 % intervals, the mean relative force error and
        the joint with them (``.joint``).

    Examples
    --------
    >>> import pamjoint as pj
    >>> fit = pj.fit_muscle(pj.synthetic.stretch_test(seed=1))
    >>> {k: round(v, 3) for k, v in fit.values.items()}  # made with b = 0.1126 m, n = 1.83
    {'thread_length': 0.113, 'turns': 1.833}
    """
    joint = Joint.paper() if joint is None else check_instance("joint", joint, Joint)
    model = joint.muscle_model if model is None else model
    if model == "auto":
        return _fit_every_law(data, joint, free, nominal_length)
    if model not in muscle.NAMES:
        raise ParameterError(
            f"model must be one of {', '.join(muscle.NAMES)} or auto, got {model!r}"
        )
    law = muscle.law(model)
    free = law.check_free(free)
    m = as_measurement(data, "stretch_test")
    # a law may keep the file itself (a tabulated law reads its own surface)
    path = None if isinstance(data, Measurement) else str(check_path("file", data).resolve())
    L, P, F, joint = _stretch_rows(m, joint, nominal_length)
    if free:
        _check_rows(m.source, L, P, F, free)
    check_force_unit(m.source, L, P, F)
    fitted, values, ci, extra = law.fit(joint, (L, P, F), free, m.source, path=path)
    L, P, F = extra.get("rows", (L, P, F))
    pulls = F > 0.0
    model_force = fitted.muscle_force(L[pulls], P[pulls])
    return MuscleFit(
        values=values,
        ci95=ci,
        mean_relative_error=extra.get(
            "mean_relative_error", float(np.mean(np.abs(model_force / F[pulls] - 1.0)))
        ),
        model=model,
        joint=fitted,
        rms_force_error_n=extra.get(
            "rms_force_error_n", float(np.sqrt(np.mean((model_force - F[pulls]) ** 2)))
        ),
        max_force_n=extra.get("max_force_n", float(np.max(F[pulls]))),
        rows=(L, P, F),
        coefficients=extra.get("coefficients", 0),
    )


def _check_rows(source, L, P, F, free):
    """A stretch test that can tell the ``free`` coefficients apart: enough rows that
    pull, at more than one length and more than one pressure."""
    use = F > 0.0  # slack points carry no information on the law
    if use.sum() < len(free) + 1:
        raise MeasurementError(
            f"{source}, column force_n: fewer than {len(free) + 1} rows with force > 0"
        )
    L, P = L[use], P[use]
    if np.unique(L).size < len(free):
        raise MeasurementError(
            f"{source}, column length_m: every row with a force has the same length "
            f"({format_value(L[0])}): {' and '.join(free)} cannot be told apart (stretch to "
            f"several lengths)"
        )
    if np.unique(P).size < 2:
        raise MeasurementError(
            f"{source}, column pressure_pa: every row with a force has the same pressure "
            f"({P[0]:g} Pa): a muscle law's dependence on pressure needs a "
            f"stretch test at two pressures or more"
        )


_TERMS_OF_THE_TABLE = 99  # sorts a law with no named coefficients last: it has the most


def information_criterion(fit) -> float:
    """Schwarz's (Bayesian) information criterion of a fit on its force errors,
    ``n ln(RMS^2) + k ln n`` (n rows that pull, k coefficients): lower is better, and a
    law with more coefficients must earn them (by ln n per coefficient)."""
    n = int(np.count_nonzero(fit.rows[2] > 0.0))
    k = fit.coefficients or len(fit.values)
    return n * math.log(fit.rms_force_error_n**2) + k * math.log(n)


def _fit_every_law(data, joint, free, nominal_length):
    """fit_muscle with every law; the best by the information criterion (the RMS force
    error with each coefficient paid for), with all of them."""
    if free is not None:
        raise ParameterError("free names one law's coefficients: give model as well")
    fits, failed, first = {}, {}, None

    def size(name):
        return len(muscle.law(name).fitted) or _TERMS_OF_THE_TABLE

    for name in sorted(muscle.NAMES, key=size):  # simplest first
        try:
            fits[name] = fit_muscle(data, joint=joint, model=name, nominal_length=nominal_length)
        except (MeasurementError, ParameterError) as exc:
            first = first or exc
            failed[name] = str(exc)
    if not fits:
        raise first
    best = min(fits.values(), key=information_criterion)  # the simplest first on a tie
    return dataclasses.replace(best, candidates=fits, failed=failed)
