"""Compiled pneumatic parts shared by every plant with muscles: the muscle laws (compiled
from :mod:`pamjoint.muscle`), the valve's mass flow (linear resistance or ISO 6358) and the
chamber's pressure equation.

Pressures in ``par`` and in the state are gauge; the flow laws work on absolute
pressures ``p + p_atm``.
"""

from .. import muscle as _m
from .. import valve as _v
from . import kernel
from .layout import (
    J_B,
    J_BCRIT,
    J_CQ,
    J_INV_1MBC,
    J_INV_R,
    J_INV_TAU,
    J_KAPPA,
    J_KLAM,
    J_L0,
    J_M_AREA,
    J_MUSCLE,
    J_PAPER,
    J_PATM,
    J_RT,
    J_TL_A,
    J_TL_C,
    J_TL_K,
    J_TL_L0,
    J_U0,
    J_VALVE,
    J_VCOEF,
    J_VDEAD,
    J_VM,
    J_VOLUME,
    J_XLAM,
    MUSCLE_CHOU_HANNAFORD,
    VALVE_RC,
    VOLUME_CONSTANT,
)

ch_area = kernel(_m.chou_hannaford_area)
ch_area_dstrain = kernel(_m.chou_hannaford_area_dstrain)
tl_area = kernel(_m.tondu_lopez_area)
tl_area_dcontraction = kernel(_m.tondu_lopez_area_dcontraction)
volume = kernel(_m.volume)
volume_dlength = kernel(_m.volume_dlength)
volume_dlength2 = kernel(_m.volume_dlength2)
iso6358_piece = kernel(_v.iso6358_piece)


@kernel
def muscle_area(u, par):
    """(g, dg/du) of a taut muscle stretched by u beyond its rest length L_0 (u = U_0 +- r theta,
    eq. 6): F = P g."""
    if par[J_MUSCLE] == MUSCLE_CHOU_HANNAFORD:
        l0 = par[J_L0]
        e = u / l0
        return ch_area(e, par[J_M_AREA]), ch_area_dstrain(e, par[J_M_AREA]) / l0
    lref = par[J_TL_L0]
    cr = (par[J_U0] - u) / lref  # contraction ratio 1 - L/l_0 with L = L_0 + u
    g = tl_area(cr, par[J_M_AREA], par[J_TL_A], par[J_TL_C], par[J_TL_K])
    return g, -tl_area_dcontraction(cr, par[J_M_AREA], par[J_TL_A], par[J_TL_K]) / lref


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


@kernel
def chamber(p_line, p, length, dlength, par, laminar):
    """dp/dt of the pulsed muscle fed from p_line, with its length and rate of length.

    Returns (dp/dt, d/dp, d/d length, d/d rate of length, d/d p_line, mass flow);
    ``laminar`` selects the ISO valve's laminar piece.
    The paper's model (RC valve, constant volume, isothermal) is eq. (1) exactly;
    otherwise dp/dt = kappa (R T mdot - p_abs dV/dt)/V with V = V_M or V(L) + V_dead.
    """
    if par[J_PAPER] == 1.0:
        inv_tau = par[J_INV_TAU]
        return (
            (p_line - p) * inv_tau,
            -inv_tau,
            0.0,
            0.0,
            inv_tau,
            (p_line - p) * par[J_INV_R],
        )
    mdot, dm_line, dm_p = valve_flow(p_line, p, par, laminar)
    kappa = par[J_KAPPA]
    rt = par[J_RT]
    pabs = p + par[J_PATM]
    if par[J_VOLUME] == VOLUME_CONSTANT:
        v = par[J_VM]
        rate = kappa * rt * mdot / v
        return rate, kappa * rt * dm_p / v, 0.0, 0.0, kappa * rt * dm_line / v, mdot
    b = par[J_B]
    c = par[J_VCOEF]
    kv = kappa / (volume(length, b, c) + par[J_VDEAD])  # kappa / V
    dv = volume_dlength(length, b, c)
    vdot = dv * dlength
    rate = kv * (rt * mdot - pabs * vdot)
    d_len = -kv * (pabs * volume_dlength2(length, b, c) * dlength) - rate * dv * (kv / kappa)
    return (
        rate,
        kv * (rt * dm_p - vdot),
        d_len,
        -kv * pabs * dv,
        kv * rt * dm_line,
        mdot,
    )
