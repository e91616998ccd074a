"""A plain scipy implementation of the model, written independently of the kernels.

It exists to check the compiled code (tests) and to measure its speed (benchmarks):
``solve_ivp`` with DOP853 at tight tolerance and its own event location, the fixed point
by ``scipy.optimize.fsolve`` and the Jacobian by central finite differences. It shares
nothing with :mod:`pamjoint._kernels` but the :class:`~pamjoint.joint.Joint` parameters.
It is slow on purpose: clarity over speed.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

RTOL = 1e-12
ATOL = 1e-13


class ReferenceModel:
    """The joint's equations (1), (5)-(8), (10) as a numpy vector field."""

    def __init__(self, joint, pulse):
        self.j = joint
        self.pulse = pulse
        L0 = joint.thread_length / math.sqrt(3.0)
        self.L0 = L0
        self.tau = (
            joint.hose_resistance
            * joint.muscle_volume
            / (joint.gas_constant * joint.gas_temperature)
        )
        b, n = joint.thread_length, joint.turns
        self.c = b * b / (4.0 * math.pi * n * n)
        eps0 = joint.pre_elongation / L0
        pn = pulse.p_nominal
        stiffness = 2.0 * joint.radius**2 * self.c * pn * (2.0 + 2.0 * eps0) / L0
        self.omega_b = math.sqrt(
            (joint.mass * joint.gravity * joint.com_distance + stiffness) / joint.inertia
        )

    def muscle_force(self, eps, p):
        e = max(eps, 0.0)
        b = self.j.thread_length
        # eq. (5) in its original form, 3 L0^2 (1+eps)^2 / b^2 - 1, zero when slack
        return (
            b
            * b
            * p
            / (4.0 * math.pi * self.j.turns**2)
            * (3.0 * self.L0**2 * (1.0 + e) ** 2 / b**2 - 1.0)
        )

    def f(self, t, x, supply, torque=0.0):
        j = self.j
        th, om, p = x[0], x[1], x[2]
        e1 = (j.pre_elongation + j.radius * th) / self.L0
        e2 = (j.pre_elongation - j.radius * th) / self.L0
        pn = self.pulse.p_nominal
        k = j.beta * self.omega_b * j.inertia / j.radius**2  # eq. (8)
        acc = (
            -j.mass * j.gravity * j.com_distance * math.sin(th)
            - self.muscle_force(e1, p) * j.radius
            + self.muscle_force(e2, pn) * j.radius
            - 2.0 * k * j.radius**2 * om
            + torque
        ) / j.inertia
        L1 = self.L0 * (1.0 + e1)
        dV = (j.thread_length**2 - 3.0 * L1**2) / (4.0 * math.pi * j.turns**2)
        return [
            om,
            acc,
            (supply - p) / self.tau,
            p * dV * j.radius * om,
            2.0 * k * j.radius**2 * om * om,
        ]

    def one_cycle(self, theta0, p0, width=None):
        """(theta_1, P_1, T, work, dissipation) from a trigger to the next one."""
        width = self.pulse.width if width is None else width
        on = self.pulse.p_nominal + self.pulse.delta_p
        s1 = solve_ivp(
            self.f,
            (0.0, width),
            [theta0, 0.0, p0, 0.0, 0.0],
            method="DOP853",
            rtol=RTOL,
            atol=ATOL,
            args=(on,),
        )
        peak = _peak_event()
        s2 = solve_ivp(
            self.f,
            (width, width + 10.0),
            s1.y[:, -1],
            method="DOP853",
            rtol=RTOL,
            atol=ATOL,
            args=(self.pulse.p_nominal,),
            events=peak,
        )
        if len(s2.t_events[0]) == 0:
            raise RuntimeError("no return")
        t1 = s2.t_events[0][0]
        x1 = s2.y_events[0][0]
        return x1[0], x1[2], t1, x1[3], x1[4]


def _peak_event():
    def omega(t, x, *args):
        return x[1]

    omega.direction = -1
    omega.terminal = True
    return omega


def reference_cycle(pulse, joint, guess=0.13, fd_step=1e-6):
    """The limit cycle by fsolve on the return map and finite-difference derivatives.

    Returns a dict with amplitude_rad, amplitude_deg, period, multiplier, power_mW,
    dissipation_mW, dmap_dwidth, p_activation.
    """
    m = ReferenceModel(joint, pulse)
    pscale = joint.p_max

    def residual(z):
        th, p = z[0], z[1] * pscale
        r = m.one_cycle(th, p)
        return [r[0] - th, (r[1] - p) / pscale]

    z, info, ier, msg = fsolve(
        residual, [guess, pulse.p_nominal / pscale], xtol=1e-12, full_output=True
    )
    # fsolve may stop at the integrator's noise floor with a warning: judge the residual
    if np.max(np.abs(info["fvec"])) > 1e-11:
        raise RuntimeError(f"reference fixed point not found: {msg}")
    th, p = z[0], z[1] * pscale
    th1, p1, T, work, diss = m.one_cycle(th, p)
    # Jacobian of the return map by central differences (theta in rad, P in Pa)
    jac = np.empty((2, 2))
    for col, (dth, dp) in enumerate(((fd_step, 0.0), (0.0, fd_step * pscale))):
        a = m.one_cycle(th + dth, p + dp)
        b = m.one_cycle(th - dth, p - dp)
        h = 2.0 * (dth + dp)
        jac[0, col] = (a[0] - b[0]) / h
        jac[1, col] = (a[1] - b[1]) / h
    eig = np.linalg.eigvals(jac)
    dom = eig[np.argmax(np.abs(eig))]
    hw = 1e-6
    dwidth = (m.one_cycle(th, p, pulse.width + hw)[0] - m.one_cycle(th, p, pulse.width - hw)[0]) / (
        2 * hw
    )
    return {
        "amplitude_rad": th,
        "amplitude_deg": math.degrees(th),
        "p_activation": p,
        "period": T,
        "multiplier": float(np.real(dom)),
        "power_mW": 1e3 * work / T,
        "dissipation_mW": 1e3 * diss / T,
        "dmap_dwidth": dwidth,
    }


def reference_simulation(pulse, joint, theta0, duration, p0=None):
    """Trigger times and peak angles of a free run from rest at theta0 (a peak at t=0).

    A pulse of the nominal width starts at every downward zero crossing of omega.
    """
    m = ReferenceModel(joint, pulse)
    on = pulse.p_nominal + pulse.delta_p
    x = np.array([theta0, 0.0, pulse.p_nominal if p0 is None else p0, 0.0, 0.0])
    t = 0.0
    triggers, peaks = [0.0], [theta0]
    while True:
        end = min(t + pulse.width, duration)
        s = solve_ivp(m.f, (t, end), x, method="DOP853", rtol=RTOL, atol=ATOL, args=(on,))
        x, t = s.y[:, -1], end
        if t >= duration:
            break
        s = solve_ivp(
            m.f,
            (t, duration),
            x,
            method="DOP853",
            rtol=RTOL,
            atol=ATOL,
            args=(pulse.p_nominal,),
            events=_peak_event(),
        )
        if s.status != 1:
            break
        t = s.t_events[0][0]
        x = s.y_events[0][0].copy()
        x[1] = 0.0
        triggers.append(t)
        peaks.append(x[0])
    return np.array(triggers), np.array(peaks)
