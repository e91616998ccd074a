"""The muscle's force law as a submodel of the kernels: the four laws of
:mod:`pamjoint.model.muscle` compiled, their packing into the joint's block, and the events a
muscle brings (slack, at its thread length).

A braid law (Chou-Hannaford, Tondu-Lopez) gives F = P g(u); a law on a cable (Sarosi, a
tabulated law) gives F = P g(u) + h(u) and is slack wherever F <= 0. ``u`` is the muscle's
stretch beyond its rest length L_0 (u = U_0 +- r theta, eq. 6).
"""

import numpy as np

from ..model import muscle as _m
from . import kernel
from .layout import (
    J_L0,
    J_M_AREA,
    J_MUSCLE,
    J_RADIUS,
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
    MODE_TAUT1,
    MODE_TAUT2,
    MUSCLE_CHOU_HANNAFORD,
    MUSCLE_SAROSI,
    MUSCLE_TABULATED,
    MUSCLE_TONDU_LOPEZ,
    T_COUNT,
    T_G,
    T_GD,
    T_GE,
    T_H,
    T_HD,
    T_HE,
    T_HI,
    T_LO,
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


def pack(par, joint) -> None:
    """The law's tag and coefficients into the joint's block of ``par`` (rows)."""
    if joint.muscle_model == "chou-hannaford":
        par[:, J_MUSCLE] = MUSCLE_CHOU_HANNAFORD
        par[:, J_M_AREA] = joint.force_coefficient
    elif joint.muscle_model == "sarosi":
        par[:, J_MUSCLE] = MUSCLE_SAROSI
        for slot, name in (
            (J_SA_A, "a"),
            (J_SA_B, "b"),
            (J_SA_C, "c"),
            (J_SA_D, "d"),
            (J_SA_E, "e"),
            (J_SA_F, "f"),
        ):
            par[:, slot] = getattr(joint, f"sarosi_{name}")
        par[:, J_SA_LN] = joint.nominal_length
    elif joint.muscle_model == "tabulated":
        par[:, J_MUSCLE] = MUSCLE_TABULATED
        t = joint.table
        par[:, T_LO] = t.shortest
        par[:, T_HI] = t.longest
        par[:, T_COUNT] = t.count
        curves = (T_G, t.g), (T_GD, t.g_derivative), (T_GE, t.g_ends)
        curves += (T_H, t.h), (T_HD, t.h_derivative), (T_HE, t.h_ends)
        for slot, values in curves:
            par[:, slot : slot + len(values)] = values
    else:
        area, a, c = joint.tondu_lopez_constants
        par[:, J_MUSCLE] = MUSCLE_TONDU_LOPEZ
        par[:, J_M_AREA] = area
        par[:, J_TL_A] = a
        par[:, J_TL_C] = c
        par[:, J_TL_K] = joint.end_effect
        par[:, J_TL_L0] = joint.mounted_length


@kernel
def muscle_area(u, par):
    """(g, dg/du) of a taut muscle on a braid law stretched by u: F = P g."""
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
