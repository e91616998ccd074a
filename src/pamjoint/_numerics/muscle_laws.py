"""The muscle's force law as a submodel of the kernels: the laws of
:mod:`pamjoint.model.muscle` dispatched on their tags, their packing into the joint's
block, and the events a muscle brings (slack, at its thread length).

A braid law gives F = P g(u); a law on a cable gives F = P g(u) + h(u) and is slack
wherever F <= 0. ``u`` is the muscle's stretch beyond its rest length L_0 (u = U_0 +- r
theta, eq. 6). The dispatch is built from the registry, again at each registration until
the first kernel set is loaded (:func:`_dispatch`): a chain of small compiled functions,
one per law, each calling its law's ``parts`` when ``par[J_MUSCLE]`` is its tag.
"""

from ..model import muscle as _m
from . import kernel
from .layout import (
    J_CABLE,
    J_MUSCLE,
    J_RADIUS,
    J_TH_BRAID,
    J_TH_SLACK,
    J_U0,
    MODE_TAUT1,
    MODE_TAUT2,
)


def pack(par, joint) -> None:
    """The law's tag, its cable flag and its coefficients into the joint's block of
    ``par`` (rows)."""
    law = joint.law
    par[:, J_MUSCLE] = law.tag
    par[:, J_CABLE] = 1.0 if law.on_cable else 0.0
    law.pack(par, joint)


@kernel
def _no_law(u, par):
    """A tag no law has (never packed): nothing pulls."""
    return 0.0, 0.0, 0.0, 0.0


def _link(tag, parts, rest):
    @kernel
    def law_parts(u, par):
        if par[J_MUSCLE] == tag:
            return parts(u, par)
        return rest(u, par)

    return law_parts


def _dispatch(laws):
    """(u, par) -> (g, dg/du, h, dh/du) of the law ``par`` names, among ``laws``."""
    chain = _no_law
    for law in reversed(laws):
        chain = _link(float(law.tag), _m.compiled_parts(law), chain)
    return chain


def _rebuild(laws) -> None:
    """The dispatch over ``laws``, bound as ``muscle_parts`` (the functions that call it
    find it there when they are compiled: after the registry is sealed)."""
    globals()["muscle_parts"] = _dispatch(laws)


muscle_parts = _no_law
_m.on_register(_rebuild)


@kernel(inline="always")
def muscle_area(u, par):
    """(g, dg/du) of a taut muscle on a braid law stretched by u: F = P g."""
    g, dg, _, _ = muscle_parts(u, par)
    return g, dg


@kernel(inline="always")
def on_cable(par) -> bool:
    """True for the laws that hang on a cable (slack where F <= 0, at any pressure)."""
    return par[J_CABLE] != 0.0


@kernel(inline="always")
def cable_parts(u, par):
    """(g, dg/du, h, dh/du) of a taut muscle on a cable (see on_cable) stretched by u:
    F = P g(u) + h(u), h the force at zero gauge pressure (the rubber's)."""
    return muscle_parts(u, par)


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
