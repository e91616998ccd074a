"""The ISO 6358 valve law: a data sheet's valve, on absolute pressures.

The law gives the mass flow through a valve from the absolute upstream pressure
``p_u`` to the downstream one ``p_d`` with two numbers from the valve's data sheet: the
sonic conductance ``C`` [m^3/(s Pa)] and the critical pressure ratio ``b_c``. With
``x = p_d/p_u`` and the flow coefficient ``c_q = C rho_ref sqrt(T_ref/T)``:

- choked (``x <= b_c``): ``mdot = c_q p_u``;
- subsonic (``b_c < x <= x_lam``): ``mdot = c_q p_u sqrt(1 - ((x - b_c)/(1 - b_c))^2)``;
- laminar (``x_lam < x <= 1``): linear in ``p_u - p_d`` and continuous at ``x_lam`` (the
  subsonic law has an infinite slope at ``x = 1``, which would make the pressure equation
  non-Lipschitz at equal pressures).

Reversed flow follows by symmetry. ``rho_ref`` and ``T_ref`` are the ISO 8778 standard
reference atmosphere. The laws are plain arithmetic so that the compiled kernels compile
these very functions and Python calls them as they are.
"""

from __future__ import annotations

import math

from ..._numerics import kernel
from ..._numerics.layout import J_PATM, P_VALVE
from . import ValveLaw, register

__all__ = [
    "ISO_LAMINAR_RATIO",
    "ISO_REFERENCE_DENSITY",
    "ISO_REFERENCE_TEMPERATURE",
    "STANDARD_NOMINAL_FLOW_PRESSURES",
    "flow_coefficient",
    "iso6358_flow",
    "iso6358_piece",
    "laminar_slope",
    "mass_flow",
    "sonic_conductance_from_nominal_flow",
    "Iso6358",
]

ISO_REFERENCE_DENSITY = 1.185  # kg/m^3, ISO 8778 standard reference atmosphere
ISO_REFERENCE_TEMPERATURE = 293.15  # K
ISO_LAMINAR_RATIO = 0.999  # x_lam: above it the flow is linear in the pressure drop
# the conditions of a data sheet's "standard nominal flow": 6 bar gauge in, 5 bar out
STANDARD_NOMINAL_FLOW_PRESSURES = (6e5, 5e5)


def flow_coefficient(sonic_conductance, temperature):
    """c_q = C rho_ref sqrt(T_ref/T) [kg/(s Pa)]: the choked mass flow per pascal upstream."""
    return (
        sonic_conductance
        * ISO_REFERENCE_DENSITY
        * math.sqrt(ISO_REFERENCE_TEMPERATURE / temperature)
    )


def laminar_slope(cq, critical_ratio):
    """d mdot/d(p_u - p_d) [kg/(s Pa)] of the linear law above x_lam: c_q phi(x_lam)/(1 -
    x_lam), so that at x = x_lam it meets the subsonic law c_q p_u phi(x) (the drop there
    is (1 - x_lam) p_u)."""
    s = (ISO_LAMINAR_RATIO - critical_ratio) / (1.0 - critical_ratio)
    return cq * math.sqrt(1.0 - s * s) / (1.0 - ISO_LAMINAR_RATIO)


def iso6358_piece(pu, pd, cq, critical_ratio, inv_one_minus_bc, k_lam, laminar):
    """ISO 6358 mass flow [kg/s] from ``pu`` to ``pd`` (absolute, ``pu >= pd``) and its
    partial derivatives (d/d pu, d/d pd), on the laminar piece when ``laminar``, else on
    the choked or subsonic one; ``inv_one_minus_bc`` = 1/(1 - b_c). The compiled kernels
    choose the piece by a mode that is switched at located events, so that each piece is
    integrated smoothly."""
    if laminar:
        return k_lam * (pu - pd), k_lam, -k_lam
    x = pd / pu
    if x <= critical_ratio:
        return cq * pu, cq, 0.0
    s = (x - critical_ratio) * inv_one_minus_bc
    phi = math.sqrt(max(1.0 - s * s, 1e-12))  # > 0 also where a trial step overshoots
    dphi = -s * inv_one_minus_bc / phi  # d phi / d x
    return cq * pu * phi, cq * (phi - x * dphi), cq * dphi


def iso6358_flow(pu, pd, cq, critical_ratio, x_lam, k_lam):
    """ISO 6358 mass flow [kg/s] from ``pu`` to ``pd`` (absolute, ``pu >= pd``) and its
    partial derivatives (d/d pu, d/d pd); ``k_lam`` is :func:`laminar_slope`."""
    inv = 1.0 / (1.0 - critical_ratio)
    return iso6358_piece(pu, pd, cq, critical_ratio, inv, k_lam, pd / pu > x_lam)


def mass_flow(p_from, p_to, sonic_conductance, critical_ratio, temperature):
    """Signed ISO 6358 mass flow [kg/s] from absolute ``p_from`` to absolute ``p_to``
    (negative when the air flows the other way)."""
    cq = flow_coefficient(sonic_conductance, temperature)
    k = laminar_slope(cq, critical_ratio)
    if p_from >= p_to:
        return iso6358_flow(p_from, p_to, cq, critical_ratio, ISO_LAMINAR_RATIO, k)[0]
    return -iso6358_flow(p_to, p_from, cq, critical_ratio, ISO_LAMINAR_RATIO, k)[0]


def sonic_conductance_from_nominal_flow(
    nominal_flow, critical_ratio, p_atm=101325.0, temperature=ISO_REFERENCE_TEMPERATURE
):
    """The sonic conductance C [m^3/(s Pa)] of a valve whose data sheet gives only its
    standard nominal flow ``nominal_flow`` [m^3/s of air at the reference density] at
    6 bar gauge in and 5 bar gauge out, for an assumed critical ratio: the subsonic law
    solved for C."""
    pu, pd = (p + p_atm for p in STANDARD_NOMINAL_FLOW_PRESSURES)
    s = (pd / pu - critical_ratio) / (1.0 - critical_ratio)
    mdot = nominal_flow * ISO_REFERENCE_DENSITY
    cq_per_c = ISO_REFERENCE_DENSITY * math.sqrt(ISO_REFERENCE_TEMPERATURE / temperature)
    return mdot / (cq_per_c * pu * math.sqrt(1.0 - s * s))


# the law's block: c_q, b_c, x_lam, 1/x_lam, 1/(1 - b_c), the laminar slope
_CQ, _BC, _XLAM, _INV_XLAM, _INV_1MBC, _KLAM = (P_VALVE + k for k in range(6))
_piece = kernel(iso6358_piece)


@kernel
def flow(p_line, p, par, laminar):
    """Mass flow [kg/s] from a line at gauge p_line into the chamber at gauge p, and its
    derivatives (d/d p_line, d/d p), on the laminar piece when ``laminar``."""
    pa = par[J_PATM]
    cq, bc, inv, klam = par[_CQ], par[_BC], par[_INV_1MBC], par[_KLAM]
    if p_line >= p:
        m, du, dd = _piece(p_line + pa, p + pa, cq, bc, inv, klam, laminar)
        return m, du, dd
    m, du, dd = _piece(p + pa, p_line + pa, cq, bc, inv, klam, laminar)
    return -m, -dd, -du


@kernel
def laminar(p_line, p, par):
    """True where the flow between p_line and p (gauge) is on the laminar piece (the
    pressure ratio above x_lam)."""
    pa = par[J_PATM]
    a = p_line + pa
    b = p + pa
    ratio = b / a if b <= a else a / b
    return ratio > par[_XLAM]


@kernel
def events(line, p, pdot, par, on_laminar, g, gd, k):
    """Events k, k+1: the laminar piece, where the ratio is above x_lam, lies between the
    surfaces p_abs = x_lam a (the muscle below its line) and p_abs = a / x_lam (above
    it), a the line's absolute pressure; oriented by ``on_laminar``."""
    pa = par[J_PATM]
    a = line + pa
    b = p + pa
    s = 1.0 if on_laminar else -1.0
    g[k] = s * (b - par[_XLAM] * a)
    gd[k] = s * pdot
    g[k + 1] = s * (a * par[_INV_XLAM] - b)
    gd[k + 1] = -s * pdot


class Iso6358(ValveLaw):
    """ISO 6358 with the joint's ``sonic_conductance`` and ``critical_ratio``."""

    name = "iso6358"
    tag = 1
    flow = flow
    laminar = laminar
    events = events

    def slope(self, joint) -> float:
        """d mdot / d(pressure drop) [kg/(s Pa)] near equal pressures (the laminar piece)."""
        return laminar_slope(joint.iso_flow_coefficient, joint.critical_ratio)

    def pack(self, par, joint) -> None:
        par[:, _CQ] = joint.iso_flow_coefficient
        par[:, _BC] = joint.critical_ratio
        par[:, _XLAM] = ISO_LAMINAR_RATIO
        par[:, _INV_XLAM] = 1.0 / ISO_LAMINAR_RATIO
        par[:, _INV_1MBC] = 1.0 / (1.0 - joint.critical_ratio)
        par[:, _KLAM] = self.slope(joint)  # continuous with the subsonic law at x_lam


register(Iso6358())
