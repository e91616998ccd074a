"""Compiled pneumatic parts shared by every plant with muscles: the muscle laws (compiled
from :mod:`pamjoint.muscle`), the valve's mass flow (linear resistance or ISO 6358), the
chamber's pressure equation, and the events they bring: the muscles' slack and braid
surfaces and the edges of the ISO law's laminar piece.

Pressures in ``par`` and in the state are gauge; the flow laws work on absolute
pressures ``p + p_atm``.
"""

import numpy as np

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
    J_INV_XLAM,
    J_KAPPA,
    J_KLAM,
    J_L0,
    J_M_AREA,
    J_MUSCLE,
    J_PAPER,
    J_PATM,
    J_RADIUS,
    J_RT,
    J_SA_A,
    J_SA_B,
    J_SA_C,
    J_SA_D,
    J_SA_E,
    J_SA_F,
    J_SA_LN,
    J_TH_BRAID,
    J_TH_SLACK,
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
    MODE_TAUT1,
    MODE_TAUT2,
    MUSCLE_CHOU_HANNAFORD,
    MUSCLE_SAROSI,
    MUSCLE_TABULATED,
    T_COUNT,
    T_G,
    T_GD,
    T_GE,
    T_H,
    T_HD,
    T_HE,
    T_HI,
    T_LO,
    VALVE_RC,
    VOLUME_CONSTANT,
)

ch_area = kernel(_m.chou_hannaford_area)
ch_area_dstrain = kernel(_m.chou_hannaford_area_dstrain)
tl_area = kernel(_m.tondu_lopez_area)
tl_area_dcontraction = kernel(_m.tondu_lopez_area_dcontraction)
sa_area = kernel(_m.sarosi_area)
sa_area_dcontraction = kernel(_m.sarosi_area_dcontraction)
sa_rubber = kernel(_m.sarosi_rubber)
sa_rubber_dcontraction = kernel(_m.sarosi_rubber_dcontraction)
tabulated_curve = kernel(_m.tabulated_curve)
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


# a curve's slots (series, derivative, ends), typed: literal arguments would compile again
_G_SLOTS = np.array([T_G, T_GD, T_GE], dtype=np.int64)
_H_SLOTS = np.array([T_H, T_HD, T_HE], dtype=np.int64)


@kernel
def _table(length, par, slots):
    """One curve of a tabulated law at a muscle length, and its derivative."""
    n = int(par[T_COUNT])
    series, derivative, ends = slots[0], slots[1], slots[2]
    return tabulated_curve(
        length,
        par[T_LO],
        par[T_HI],
        n,
        par[series : series + n],
        par[derivative : derivative + n],
        par[ends : ends + 6],
    )


@kernel(inline="always")
def on_cable(par) -> bool:
    """True for the laws that hang on a cable (slack where F <= 0, at any pressure)."""
    return par[J_MUSCLE] >= MUSCLE_SAROSI


@kernel
def cable_parts(u, par):
    """(g, dg/du, h, dh/du) of a taut muscle on a cable (see on_cable) stretched by u:
    F = P g(u) + h(u), h the force at zero gauge pressure (the rubber's). Apart from
    muscle_area, so that the braid laws' path stays as small as it was."""
    if par[J_MUSCLE] == MUSCLE_TABULATED:  # G(L), H(L) with L = L_0 + u
        g, dg = _table(par[J_L0] + u, par, _G_SLOTS)
        h, dh = _table(par[J_L0] + u, par, _H_SLOTS)
        return g, dg, h, dh
    ln = par[J_SA_LN]
    kappa = (ln - par[J_L0] - u) / ln  # contraction from the nominal length
    a, c, d = par[J_SA_A], par[J_SA_C], par[J_SA_D]
    g = sa_area(kappa, a, c, d, par[J_SA_E])
    h = sa_rubber(kappa, par[J_SA_B], c, par[J_SA_F])
    dg = -sa_area_dcontraction(kappa, a, c, d) / ln
    return g, dg, h, -sa_rubber_dcontraction(kappa, par[J_SA_B], c) / ln


@kernel
def cable_events(angle, rate, p1, pdot1, p2, par, mode, g, gd, k):
    """Events k, k+1 of a joint's two muscles on cables (see on_cable): muscle i is taut
    while its force F_i = p_i g(u_i) + h(u_i) > 0, u_1 = U_0 + r angle, u_2 = U_0 - r
    angle; oriented by the mode's taut bits. Muscle 2's pressure p2 is constant."""
    r = par[J_RADIUS]
    u1 = par[J_U0] + r * angle
    u2 = par[J_U0] - r * angle
    a1, da1, h1, dh1 = cable_parts(u1, par)
    a2, da2, h2, dh2 = cable_parts(u2, par)
    s1 = 1.0 if mode & MODE_TAUT1 else -1.0
    g[k] = s1 * (p1 * a1 + h1)
    gd[k] = s1 * ((p1 * da1 + dh1) * r * rate + a1 * pdot1)
    s2 = 1.0 if mode & MODE_TAUT2 else -1.0
    g[k + 1] = s2 * (p2 * a2 + h2)
    gd[k + 1] = -s2 * (p2 * da2 + dh2) * r * rate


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
    d/d p), as ``chamber`` takes it: the paper's hose or the valve's law."""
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


@kernel
def either_slack(mode):
    """True when a muscle of the pair is slack in this mode (a plant's ``is_slack``)."""
    return (mode & (MODE_TAUT1 | MODE_TAUT2)) != (MODE_TAUT1 | MODE_TAUT2)


@kernel(inline="always")
def muscle_events(angle, rate, par, mode, g, gd, k):
    """Events k .. k+3 of a joint's two muscles at the joint's angle and its rate: muscle 1
    taut <-> slack, muscle 2 taut <-> slack (oriented by the mode's taut bits), muscle 1
    and muscle 2 at their thread length."""
    ts = par[J_TH_SLACK]  # muscle 1 taut above ts, muscle 2 taut below -ts
    s1 = 1.0 if mode & MODE_TAUT1 else -1.0
    g[k] = s1 * (angle - ts)
    gd[k] = s1 * rate
    s2 = 1.0 if mode & MODE_TAUT2 else -1.0
    g[k + 1] = s2 * (-ts - angle)
    gd[k + 1] = -s2 * rate
    tb = par[J_TH_BRAID]
    g[k + 2] = tb - angle
    gd[k + 2] = -rate
    g[k + 3] = tb + angle
    gd[k + 3] = rate


@kernel(inline="always")
def laminar_events(line, p, pdot, par, laminar, g, gd, k):
    """Events k, k+1 of the ISO valve's laminar piece between a line and a muscle (gauge
    pressures, pdot the muscle's dp/dt): the ratio is above x_lam between the surfaces
    p_abs = x_lam a (the muscle below its line) and p_abs = a / x_lam (above it), a the
    line's absolute pressure; oriented by ``laminar``."""
    pa = par[J_PATM]
    a = line + pa
    b = p + pa
    s = 1.0 if laminar else -1.0
    g[k] = s * (b - par[J_XLAM] * a)
    gd[k] = s * pdot
    g[k + 1] = s * (a * par[J_INV_XLAM] - b)
    gd[k + 1] = -s * pdot
