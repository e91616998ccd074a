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
from ..model.joint import FIELDS, SAROSI, Joint, Pulse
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
from ..model.muscle import sarosi_area, sarosi_rubber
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
    if joint.muscle_model == "tabulated":
        inside = (grid >= joint.table.shortest) & (grid <= joint.table.longest)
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


# what each law can fit, and what it fits by default
MUSCLE_FREE = {
    "chou-hannaford": ("thread_length", "turns"),
    "tondu-lopez": ("thread_length", "turns", "end_effect"),
    "sarosi": SAROSI,  # all six together (linear in five of them)
    "tabulated": (),  # the stretch test's own force surface (pamjoint.model.muscle_table)
}
_TERMS_OF_THE_TABLE = 99  # sorts the tabulated law last: it has the most coefficients


def _muscle_start(L, P, F, joint):
    """b and n from the closed-form linear fit of eq. (5) on relative errors:
    F/P = 3 L^2/(4 pi n^2) - b^2/(4 pi n^2)."""
    A = np.column_stack([L**2, -np.ones_like(L)]) * (P / F)[:, None]
    (a, c), *_ = np.linalg.lstsq(A, np.ones_like(F), rcond=None)
    return {
        "turns": math.sqrt(3 / (4 * math.pi * a)) if a > 0 else joint.turns,
        "thread_length": math.sqrt(3 * c / a) if a > 0 and c > 0 else joint.thread_length,
        "end_effect": 1.0,  # the Tondu-Lopez law with k = 1 is eq. (5)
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


def _nominal_question(joint):
    """The advice of a law that does not fit where the joint mounts the muscle."""
    return (
        f"is {joint.nominal_length:g} m this muscle's nominal length? (give it: "
        f"--nominal-length, nominal_length=; the muscle is mounted at it)"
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

    ``model`` is ``"chou-hannaford"`` (eq. 5; fits b and n), ``"tondu-lopez"`` (fits b,
    n and the end-effect factor k), ``"sarosi"`` (the six coefficients of the empirical
    law, on absolute force errors, with the contraction from the joint's
    ``nominal_length``), or ``"auto"``: every law, the one kept whose RMS force error is
    smallest once each coefficient is paid for (:func:`information_criterion`: six
    coefficients must buy more than two); by default the joint's own law; ``free``
    names a subset of one law's.
    The start is the closed-form linear fit of eq. (5) (and k = 1). Other fields (the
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
        ``chou-hannaford``, ``tondu-lopez``, ``sarosi`` or ``auto``; the joint's own law
        when omitted.
    free : sequence of str, optional
        The coefficients to fit (a subset of the law's); all of them when omitted.
    nominal_length : float, optional
        The muscle's nominal (free) length l_N [m]: the Sarosi law's reference, and what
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
    from scipy.optimize import least_squares

    joint = Joint.paper() if joint is None else check_instance("joint", joint, Joint)
    model = joint.muscle_model if model is None else model
    if model == "auto":
        return _fit_every_law(data, joint, free, nominal_length)
    if model not in MUSCLE_FREE:
        raise ParameterError(
            f"model must be one of {', '.join(MUSCLE_FREE)} or auto, got {model!r}"
        )
    if model == "tabulated":
        if free is not None:
            raise ParameterError("free names coefficients: the tabulated law has none to name")
        return _fit_tabulated(data, joint, nominal_length)
    free = MUSCLE_FREE[model] if free is None else tuple(free)
    bad = [f for f in free if f not in MUSCLE_FREE[model]]
    if model == "sarosi" and set(free) != set(SAROSI):
        raise ParameterError(f"free must name all of {', '.join(SAROSI)} for the sarosi law")
    if not free or bad:
        raise ParameterError(
            f"free must name some of {', '.join(MUSCLE_FREE[model])}, got {free!r}"
        )
    m = as_measurement(data, "stretch_test")
    L, P, F, joint = _stretch_rows(m, joint, nominal_length)
    L_all, P_all, F_all = L, P, F
    use = F > 0.0  # slack points carry no information on the law
    if use.sum() < len(free) + 1:
        raise MeasurementError(
            f"{m.source}, column force_n: fewer than {len(free) + 1} rows with force > 0"
        )
    L, P, F = L[use], P[use], F[use]
    if np.unique(L).size < len(free):
        raise MeasurementError(
            f"{m.source}, column length_m: every row with a force has the same length "
            f"({format_value(L[0])}): {' and '.join(free)} cannot be told apart (stretch to "
            f"several lengths)"
        )
    if np.unique(P).size < 2:
        raise MeasurementError(
            f"{m.source}, column pressure_pa: every row with a force has the same pressure "
            f"({P[0]:g} Pa): a muscle law's dependence on pressure needs a "
            f"stretch test at two pressures or more"
        )
    check_force_unit(m.source, L, P, F)
    if model == "sarosi":  # on a cable: its slack rows say where the law is <= 0
        return _fit_sarosi(L_all, P_all, F_all, joint, m.source)
    base = joint.replace(muscle_model=model)
    start = _muscle_start(L, P, F, joint)

    def law(z):
        try:
            return base.replace(**dict(zip(free, z, strict=True)))
        except ParameterError:
            return None  # outside the fields' ranges

    def residual(z):
        j = law(z)
        if j is None:
            return np.full(F.size, 1e3)
        return j.muscle_force(L, P) / F - 1.0

    z0 = np.array([start[f] for f in free])
    if law(z0) is None:  # the linear start is outside the fields' ranges
        z0 = np.array([getattr(joint, f) for f in free])
    lower = np.array([1.0 if f == "end_effect" else 1e-6 for f in free])
    fit = least_squares(residual, z0, bounds=(lower, np.inf), x_scale=z0)
    fitted = law(fit.x)
    if fitted is None:
        raise MeasurementError(
            f"{m.source}: the fitted {', '.join(free)} leave the joint's ranges "
            f"({', '.join(f'{v:.4g}' for v in fit.x)}); is the record a stretch test of "
            f"this muscle?"
        )
    values = {f: float(v) for f, v in zip(free, fit.x, strict=True)}
    ci = {
        f: (values[f] - float(_ci(fit, k)), values[f] + float(_ci(fit, k)))
        for k, f in enumerate(free)
    }
    err = float(np.mean(np.abs(residual(fit.x))))
    rms = float(np.sqrt(np.mean((fitted.muscle_force(L, P) - F) ** 2)))
    return MuscleFit(
        values=values,
        ci95=ci,
        mean_relative_error=err,
        model=model,
        joint=fitted,
        rms_force_error_n=rms,
        max_force_n=float(np.max(F)),
        rows=(L, P, F),
    )


_SAROSI_SCAN = np.linspace(-60.0, 60.0, 241)  # the exponent c scanned for the start


def _fit_tabulated(data, joint, nominal_length) -> MuscleFit:
    """The tabulated law of a stretch-test file: the joint reads it (its force surface,
    :mod:`pamjoint.model.muscle_table`), the fit's figures on the rows that pull."""
    if isinstance(data, Measurement):
        raise ParameterError(
            "data must be a stretch-test file for the tabulated law (the joint keeps its path)"
        )
    path = str(check_path("measurement file", data).resolve())
    m = load(path, "stretch_test")
    L, P, F, joint = _stretch_rows(m, joint, nominal_length)
    check_force_unit(m.source, L, P, F)
    try:
        fitted = joint.replace(muscle_model="tabulated", muscle_table=path)
    except MeasurementError:
        raise
    except ParameterError as exc:
        shortest, longest = float(L.min()), float(L.max())
        if shortest <= joint.mounted_length <= longest:
            raise MeasurementError(f"{m.source}: {exc}") from None
        raise MeasurementError(
            f"{m.source}: the joint mounts the muscle at {joint.mounted_length:.4g} m, outside "
            f"the stretch test's {shortest:.4g} .. {longest:.4g} m: {_nominal_question(joint)}"
        ) from None
    table = fitted.table
    pulls = F > 0.0
    model_force = fitted.pull_at(L[pulls] - fitted.rest_length, P[pulls])
    return MuscleFit(
        values={},
        ci95={},
        mean_relative_error=float(np.mean(np.abs(model_force / F[pulls] - 1.0))),
        model="tabulated",
        joint=fitted,
        rms_force_error_n=table.rms_force_error_n,
        max_force_n=table.max_force_n,
        rows=(L, P, F),
        coefficients=2 * table.count,
    )


def _fit_sarosi(L, P, F, joint, source) -> MuscleFit:
    """The Sarosi law by least squares on the force [N] of every row: a row with a force
    (a data sheet's below zero too) is the law's value there, a zero row may be slack on
    the cable (the law's max(F, 0) is compared). Start: the rows that pull, where for a
    fixed exponent c the law is linear in a, b, d, e, f (solved exactly), c from a scan and
    a bounded 1-D search of that projected problem; then all six polished together on
    every row (their intervals from the full Jacobian)."""
    from scipy.optimize import least_squares, minimize_scalar

    ln = joint.nominal_length
    pulls = F > 0.0
    kappa_all = (ln - L) / ln
    L_all, P_all, F_all = L, P, F
    L, P, F, kappa = L[pulls], P[pulls], F[pulls], kappa_all[pulls]

    def design(c):
        ex = np.exp(c * kappa)
        return np.column_stack([P * ex, ex, P * kappa, P, np.ones_like(P)])

    def projected(c):
        A = design(c)
        coef = np.linalg.lstsq(A, F, rcond=None)[0]
        return coef, float(np.sum((A @ coef - F) ** 2))

    costs = [projected(c)[1] for c in _SAROSI_SCAN]
    k = int(np.argmin(costs))
    lo, hi = _SAROSI_SCAN[max(k - 1, 0)], _SAROSI_SCAN[min(k + 1, _SAROSI_SCAN.size - 1)]
    c = minimize_scalar(lambda c: projected(c)[1], bounds=(lo, hi), method="bounded").x
    coef = projected(c)[0]
    z0 = np.array([coef[0], coef[1], c, coef[2], coef[3], coef[4]])

    slack = F_all == 0.0  # a zero row may be slack: there the law need only be <= 0

    def residual(z):
        a, b, c, d, e, f = z
        pull = (a * P_all + b) * np.exp(c * kappa_all) + d * P_all * kappa_all + e * P_all + f
        return np.where(slack, np.maximum(pull, 0.0), pull) - F_all

    fit = least_squares(residual, z0, x_scale="jac", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    values = {name: float(v) for name, v in zip(SAROSI, fit.x, strict=True)}
    a, b, c, d, e, f = fit.x
    kappa = (ln - joint.mounted_length) / ln  # where the joint's check asks for a pull
    pull = joint.p_max * sarosi_area(kappa, a, c, d, e) + sarosi_rubber(kappa, b, c, f)
    if not pull > 0.0:
        raise MeasurementError(
            f"{source}: the sarosi law fitted to this stretch test pushes (F = {pull:.4g} N) "
            f"where the joint mounts the muscle, {joint.mounted_length:.4g} m at p_max: "
            f"{_nominal_question(joint)}"
        )
    fitted = joint.replace(muscle_model="sarosi", **values)
    ci = {
        name: (values[name] - _ci(fit, k), values[name] + _ci(fit, k))
        for k, name in enumerate(SAROSI)
    }
    model_force = fitted.muscle_force(L, P)
    return MuscleFit(
        values=values,
        ci95=ci,
        mean_relative_error=float(np.mean(np.abs(model_force / F - 1.0))),
        model="sarosi",
        joint=fitted,
        rms_force_error_n=float(np.sqrt(np.mean((model_force - F) ** 2))),
        max_force_n=float(np.max(F)),
        rows=(L_all, P_all, F_all),
    )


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
        return len(MUSCLE_FREE[name]) if MUSCLE_FREE[name] else _TERMS_OF_THE_TABLE

    for name in sorted(MUSCLE_FREE, key=size):  # simplest first
        try:
            fits[name] = fit_muscle(data, joint=joint, model=name, nominal_length=nominal_length)
        except (MeasurementError, ParameterError) as exc:
            first = first or exc
            failed[name] = str(exc)
    if not fits:
        raise first
    best = min(fits.values(), key=information_criterion)  # the simplest first on a tie
    return dataclasses.replace(best, candidates=fits, failed=failed)
