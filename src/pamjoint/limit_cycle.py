"""Limit cycles by return-map analysis (SPEC section 4, eq. 9)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import _kernels as K
from .errors import ConvergenceError, IntegrationError, NoLimitCycle, ParameterError
from .joint import Joint, Pulse

_REASONS = {
    K.ERR_STEP: "the integrator's step size underflowed",
    K.ERR_NONFINITE: "the state became non-finite",
    K.ERR_OVER_TOP: "the pendulum goes over the top (|theta| > 180 deg)",
    K.ERR_NOT_PEAK: "the iteration left the section's domain (no positive peak)",
    K.ERR_PULSE_TOO_LONG: "the next peak comes before the pulse ends",
    K.ERR_NO_RETURN: "the swing dies out (no next peak within six natural periods)",
    K.ERR_NOT_CONVERGED: "Newton did not converge",
    K.ERR_BAD_FIXED_POINT: "Newton was driven to a non-positive peak angle",
    K.ERR_SINGULAR: "the Newton matrix is singular (a multiplier at 1)",
    K.ERR_INVALID_SETTING: "the setting is outside the allowed range",
}

_NO_CYCLE = {K.ERR_OVER_TOP, K.ERR_NOT_PEAK, K.ERR_PULSE_TOO_LONG, K.ERR_NO_RETURN}
_NOT_CONVERGED = {K.ERR_NOT_CONVERGED, K.ERR_BAD_FIXED_POINT, K.ERR_SINGULAR}


def status_reason(code: int) -> str:
    """A sentence for a kernel status code."""
    return _REASONS.get(int(code), f"status {int(code)}")


def raise_for_status(code: int, pulse: Pulse) -> None:
    """Raise the exception that matches a negative kernel status."""
    if code >= 0:
        return
    where = (
        f"at p_nominal={pulse.p_nominal:g} Pa, delta_p={pulse.delta_p:g} Pa, "
        f"width={pulse.width:g} s"
    )
    msg = f"no limit cycle {where}: {status_reason(code)}"
    if code in _NO_CYCLE:
        raise NoLimitCycle(msg)
    if code in _NOT_CONVERGED:
        raise ConvergenceError(msg)
    raise IntegrationError(msg)


def slack_muscle(theta_min, theta_max, slack_angle):
    """True where a muscle goes slack during the cycle: |theta| reaches U_0/r (SPEC 9)."""
    return (np.asarray(theta_max) >= slack_angle) | (np.asarray(theta_min) <= -slack_angle)


def pulse_in_limits(width, period):
    """True where 0 < dt <= T_F/2 (SPEC section 9, eq. 14's limit)."""
    return (np.asarray(width) > 0.0) & (np.asarray(width) <= 0.5 * np.asarray(period))


@dataclass(frozen=True)
class LimitCycle:
    """A limit cycle of the pulsed joint: the fixed point of the return map and its
    properties (SPEC section 4). Build it with :func:`find_limit_cycle`."""

    pulse: Pulse
    joint: Joint = field(repr=False)
    amplitude_rad: float
    p_activation: float
    period: float
    jacobian: np.ndarray = field(repr=False)
    multipliers: np.ndarray
    power_mW: float
    dissipation_mW: float
    dmap_dwidth: float
    dmap_dp_nominal: float
    dmap_delta_p: float
    deadbeat_gain: float  # G = -grad P^F / (dP/d dt) [s/rad], eq. (16)
    theta_min: float
    theta_max: float
    iterations: int
    converged: bool = True
    fixed_point_sensitivity: dict = field(default_factory=dict, repr=False)

    @classmethod
    def from_result(cls, pulse: Pulse, joint: Joint, res: np.ndarray) -> LimitCycle:
        """Build from a kernel result vector (layout ``_kernels.R_*``)."""
        m1 = complex(res[K.R_M1RE], res[K.R_M1IM])
        m2 = complex(res[K.R_M2RE], res[K.R_M2IM])
        mult = np.array([m1, m2]) if m1.imag != 0.0 else np.array([m1.real, m2.real])
        names = ("width", "p_nominal", "delta_p")
        sens = {
            "amplitude_rad": dict(zip(names, map(float, res[K.R_SENS_THETA :][:3]), strict=True)),
            "period": dict(zip(names, map(float, res[K.R_SENS_PERIOD :][:3]), strict=True)),
        }
        return cls(
            pulse=pulse,
            joint=joint,
            amplitude_rad=float(res[K.R_THETA]),
            p_activation=float(res[K.R_P]),
            period=float(res[K.R_PERIOD]),
            jacobian=res[K.R_JAC : K.R_JAC + 4].reshape(2, 2).copy(),
            multipliers=mult,
            power_mW=1e3 * float(res[K.R_POWER]),
            dissipation_mW=1e3 * float(res[K.R_DISS]),
            dmap_dwidth=float(res[K.R_DWIDTH]),
            dmap_dp_nominal=float(res[K.R_DPN]),
            dmap_delta_p=float(res[K.R_DDP]),
            deadbeat_gain=float(res[K.R_GAIN]),
            theta_min=float(res[K.R_THMIN]),
            theta_max=float(res[K.R_THMAX]),
            iterations=int(res[K.R_ITER]),
            fixed_point_sensitivity=sens,
        )

    @property
    def amplitude_deg(self) -> float:
        """Peak angle Theta_F [deg]."""
        return math.degrees(self.amplitude_rad)

    @property
    def multiplier(self) -> float:
        """The dominant multiplier (the paper's grad P^F); real for this system."""
        m = self.multipliers[0]
        return float(m.real) if np.iscomplexobj(self.multipliers) else float(m)

    @property
    def stable(self) -> bool:
        """True when every multiplier lies inside the unit circle."""
        return bool(np.all(np.abs(self.multipliers) < 1.0))

    @property
    def slack(self) -> bool:
        """True when a muscle goes slack during the cycle (|theta| >= U_0/r)."""
        return bool(slack_muscle(self.theta_min, self.theta_max, self.joint.slack_angle))

    @property
    def in_working_area(self) -> bool:
        """SPEC section 9: 0 < dt <= T_F/2 and no slack muscle (pressures checked on input)."""
        return bool(pulse_in_limits(self.pulse.width, self.period)) and not self.slack

    @property
    def status(self) -> str:
        if self.slack:
            return "slack-muscle"
        return "ok" if self.in_working_area else "outside-working-area"

    def to_dict(self) -> dict:
        """The properties as plain Python types (the keys of ``pamjoint cycle --json``)."""
        mult = [
            (complex(m) if np.iscomplexobj(self.multipliers) else float(m))
            for m in self.multipliers
        ]
        mult = [m if isinstance(m, float) else [m.real, m.imag] for m in mult]
        return {
            "p_nominal": self.pulse.p_nominal,
            "delta_p": self.pulse.delta_p,
            "width": self.pulse.width,
            "amplitude_deg": self.amplitude_deg,
            "amplitude_rad": self.amplitude_rad,
            "period_s": self.period,
            "multipliers": mult,
            "multiplier": self.multiplier,
            "power_mW": self.power_mW,
            "dmap_dwidth": self.dmap_dwidth,
            "dmap_dp_nominal": self.dmap_dp_nominal,
            "dmap_delta_p": self.dmap_delta_p,
            "deadbeat_gain": self.deadbeat_gain,
            "p_activation": self.p_activation,
            "theta_min_deg": math.degrees(self.theta_min),
            "in_working_area": self.in_working_area,
            "stable": self.stable,
            "converged": self.converged,
            "iterations": self.iterations,
            "status": self.status,
        }


def find_limit_cycle(
    pulse: Pulse,
    joint: Joint | None = None,
    guess: tuple[float, float] | float | None = None,
    *,
    rtol: float = 1e-10,
    xtol: float = 1e-10,
    max_iter: int = 40,
) -> LimitCycle:
    """Find the limit cycle of the pulsed joint by Newton-Raphson on the return map.

    Parameters
    ----------
    pulse : Pulse
        The pressure course (P_N, dP, dt).
    joint : Joint, optional
        The joint; the paper's Table I when omitted.
    guess : float or (float, float), optional
        Start of Newton: the peak angle [rad], optionally with P_AM at the peak [Pa].
    rtol : float
        Relative tolerance of the integrator's step control.
    xtol : float
        Newton stops when the step is below xtol (rad; for P_AM relative to p_max).
    max_iter : int
        Most Newton iterations.

    Returns
    -------
    LimitCycle

    Raises
    ------
    NoLimitCycle
        When the swing dies out, goes over the top, or the next peak comes before the
        pulse ends.
    ConvergenceError
        When Newton does not converge.
    """
    joint = Joint.paper() if joint is None else joint
    if not isinstance(pulse, Pulse):
        raise ParameterError(f"pulse must be a pamjoint.Pulse, got {type(pulse).__name__}")
    pulse.check_for(joint)
    if guess is None:
        theta_g, p_g = -1.0, pulse.p_nominal
    elif np.ndim(guess) == 0:
        theta_g, p_g = float(guess), pulse.p_nominal
    else:
        theta_g, p_g = (float(v) for v in guess)
    if guess is not None and not (math.isfinite(theta_g) and 0.0 < theta_g < math.pi):
        raise ParameterError(f"guess (peak angle) must be > 0 and < pi rad, got {theta_g!r}")
    par = K.pack(joint, pulse, rtol=rtol)
    res = np.empty(K.NRES)
    K.solve_point(
        par,
        theta_g,
        p_g,
        K.NFULL,
        xtol,
        max_iter,
        K.new_workspace(),
        np.zeros(K.NOUT),
        np.zeros(2),
        res,
    )
    raise_for_status(int(res[K.R_STATUS]), pulse)
    return LimitCycle.from_result(pulse, joint, res)
