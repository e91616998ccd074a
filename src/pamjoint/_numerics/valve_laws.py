"""The valve's flow law as a submodel of the kernels: a linear resistance (the paper's hose,
or the RC law) or ISO 6358 (compiled from :mod:`pamjoint.model.valve`), its packing into the
joint's block, and the events it brings (the edges of the ISO law's laminar piece).

Pressures in ``par`` and in the state are gauge; the ISO law works on absolute pressures
``p + p_atm``. Mass flows are in kg/s, reversed flow negative.
"""

from ..model import valve as _v
from . import kernel
from .layout import (
    J_BCRIT,
    J_CQ,
    J_INV_1MBC,
    J_INV_R,
    J_INV_XLAM,
    J_KLAM,
    J_PAPER,
    J_PATM,
    J_VALVE,
    J_XLAM,
    VALVE_ISO6358,
    VALVE_RC,
)

iso6358_piece = kernel(_v.iso6358_piece)


def laminar_slope(joint) -> float:
    """d mdot / d(pressure drop) [kg/(s Pa)] of the joint's ISO 6358 valve near equal
    pressures."""
    return _v.laminar_slope(joint.iso_flow_coefficient, joint.critical_ratio)


def pack(par, joint) -> None:
    """The law's tag and coefficients into the joint's block of ``par`` (rows); the
    ambient pressure J_PATM is the joint's."""
    par[:, J_VALVE] = VALVE_RC if joint.valve == "rc" else VALVE_ISO6358
    par[:, J_INV_R] = 1.0 / joint.hose_resistance
    par[:, J_CQ] = joint.iso_flow_coefficient
    par[:, J_BCRIT] = joint.critical_ratio
    par[:, J_XLAM] = _v.ISO_LAMINAR_RATIO
    par[:, J_INV_XLAM] = 1.0 / _v.ISO_LAMINAR_RATIO
    par[:, J_INV_1MBC] = 1.0 / (1.0 - joint.critical_ratio)
    par[:, J_KLAM] = laminar_slope(joint)  # continuous with the subsonic law at x_lam


@kernel
def valve_flow(p_line, p, par, laminar):
    """Mass flow [kg/s] from a supply line at gauge p_line into the chamber at gauge p, and
    its derivatives (d/d p_line, d/d p); ``laminar``: the ISO 6358 law's laminar piece.
    Reversed flow is negative."""
    if par[J_VALVE] == VALVE_RC:
        inv_r = par[J_INV_R]
        return (p_line - p) * inv_r, inv_r, -inv_r
    pa = par[J_PATM]
    cq, bc, inv, klam = par[J_CQ], par[J_BCRIT], par[J_INV_1MBC], par[J_KLAM]
    if p_line >= p:
        m, du, dd = iso6358_piece(p_line + pa, p + pa, cq, bc, inv, klam, laminar)
        return m, du, dd
    m, du, dd = iso6358_piece(p + pa, p_line + pa, cq, bc, inv, klam, laminar)
    return -m, -dd, -du


@kernel
def mass_flow(p_line, p, par, laminar):
    """The pulsed muscle's mass flow [kg/s] from p_line and its derivatives (d/d p_line,
    d/d p), as the chamber takes it: the paper's hose or the valve's law."""
    if par[J_PAPER] == 1.0:
        inv_r = par[J_INV_R]
        return (p_line - p) * inv_r, inv_r, -inv_r
    return valve_flow(p_line, p, par, laminar)


@kernel
def laminar_flow(p_line, p, par):
    """True where the ISO 6358 valve's flow between p_line and p (gauge) is on its laminar
    piece (the pressure ratio above x_lam)."""
    if par[J_VALVE] == VALVE_RC:
        return False
    pa = par[J_PATM]
    a = p_line + pa
    b = p + pa
    ratio = b / a if b <= a else a / b
    return ratio > par[J_XLAM]


@kernel(inline="always")
def laminar_events(line, p, pdot, par, laminar, g, gd, k):
    """Events k, k+1 of the valve's flow law between a line and a muscle (gauge pressures,
    pdot the muscle's dp/dt). ISO 6358: its laminar piece, where the ratio is above x_lam,
    lies between the surfaces p_abs = x_lam a (the muscle below its line) and p_abs = a /
    x_lam (above it), a the line's absolute pressure; oriented by ``laminar``. A linear
    resistance has no kink: the events never fire."""
    if par[J_VALVE] == VALVE_RC:
        g[k] = g[k + 1] = 1.0
        gd[k] = gd[k + 1] = 0.0
        return
    pa = par[J_PATM]
    a = line + pa
    b = p + pa
    s = 1.0 if laminar else -1.0
    g[k] = s * (b - par[J_XLAM] * a)
    gd[k] = s * pdot
    g[k + 1] = s * (a * par[J_INV_XLAM] - b)
    gd[k + 1] = -s * pdot
