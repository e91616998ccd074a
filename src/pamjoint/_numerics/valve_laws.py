"""The valve's flow law as a submodel of the kernels: the laws of
:mod:`pamjoint.model.valve` dispatched on their tags, their packing into the joint's
block, and the events a law with pieces brings (the edges of ISO 6358's laminar piece).

Pressures in ``par`` and in the state are gauge; the ISO law works on absolute pressures
``p + p_atm``. Mass flows are in kg/s, reversed flow negative. As for the muscle laws
(:mod:`.muscle_laws`), the dispatch is a chain of small compiled functions built from
the registry until the first kernel set is loaded; the three functions the kernels call
(``valve_flow``, ``laminar_flow``, ``laminar_events``) find it when they are compiled.
"""

from ..model import valve as _v
from ..model.registry import compiled
from . import kernel
from .layout import J_INV_R, J_PAPER, J_VALVE


def pack(par, joint) -> None:
    """The law's tag and coefficients into the joint's block of ``par`` (rows); the
    hose's 1/R (the paper's pressure lag) and the ambient pressure J_PATM are the
    joint's."""
    law = joint.valve_law
    par[:, J_VALVE] = law.tag
    par[:, J_INV_R] = 1.0 / joint.hose_resistance
    law.pack(par, joint)


@kernel
def _no_flow(p_line, p, par, laminar):
    return 0.0, 0.0, 0.0


@kernel
def _no_laminar(p_line, p, par):
    return False


@kernel
def _no_events(line, p, pdot, par, laminar, g, gd, k):
    g[k] = g[k + 1] = 1.0
    gd[k] = gd[k + 1] = 0.0


def _links(tag, law, rest):
    """The three links of one law in front of ``rest``'s."""
    flow, laminar, events = (compiled(law, k) for k in ("flow", "laminar", "events"))
    rest_flow, rest_laminar, rest_events = rest

    @kernel
    def flow_link(p_line, p, par, on_laminar):
        if par[J_VALVE] == tag:
            return flow(p_line, p, par, on_laminar)
        return rest_flow(p_line, p, par, on_laminar)

    @kernel
    def laminar_link(p_line, p, par):
        if par[J_VALVE] == tag:
            return laminar(p_line, p, par)
        return rest_laminar(p_line, p, par)

    @kernel
    def events_link(line, p, pdot, par, on_laminar, g, gd, k):
        if par[J_VALVE] == tag:
            events(line, p, pdot, par, on_laminar, g, gd, k)
        else:
            rest_events(line, p, pdot, par, on_laminar, g, gd, k)

    return flow_link, laminar_link, events_link


def _rebuild(laws) -> None:
    chain = (_no_flow, _no_laminar, _no_events)
    for law in reversed(laws):
        chain = _links(float(law.tag), law, chain)
    globals().update(_law_flow=chain[0], _law_laminar=chain[1], _law_events=chain[2])


_law_flow, _law_laminar, _law_events = _no_flow, _no_laminar, _no_events
_v.on_register(_rebuild)


@kernel(inline="always")
def valve_flow(p_line, p, par, laminar):
    """Mass flow [kg/s] from a supply line at gauge p_line into the chamber at gauge p, and
    its derivatives (d/d p_line, d/d p); ``laminar``: the law's laminar piece (ISO 6358).
    Reversed flow is negative."""
    return _law_flow(p_line, p, par, laminar)


@kernel
def mass_flow(p_line, p, par, laminar):
    """The pulsed muscle's mass flow [kg/s] from p_line and its derivatives (d/d p_line,
    d/d p), as the chamber takes it: the paper's hose or the valve's law."""
    if par[J_PAPER] == 1.0:
        inv_r = par[J_INV_R]
        return (p_line - p) * inv_r, inv_r, -inv_r
    return valve_flow(p_line, p, par, laminar)


@kernel(inline="always")
def laminar_flow(p_line, p, par):
    """True where the valve's flow between p_line and p (gauge) is on its laminar piece."""
    return _law_laminar(p_line, p, par)


@kernel(inline="always")
def laminar_events(line, p, pdot, par, laminar, g, gd, k):
    """Events k, k+1 of the valve's law between a line and a muscle (gauge pressures,
    pdot the muscle's dp/dt): where its piece changes, oriented by ``laminar``; a law of
    one piece gives events that never fire."""
    _law_events(line, p, pdot, par, laminar, g, gd, k)
