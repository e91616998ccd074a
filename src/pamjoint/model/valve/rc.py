"""The linear valve law: the paper's hose, a resistance R (eq. 1).

``mdot = (p_line - p)/R``, the same for either direction and with no change of piece
(its laminar test is never true and its events never fire). With a constant volume and
isothermal air it is the paper's pressure lag, eq. (1), which the chamber then takes
exactly.
"""

from __future__ import annotations

from ..._numerics import kernel
from ..._numerics.layout import J_INV_R
from . import ValveLaw, register

__all__ = ["Rc"]


@kernel
def flow(p_line, p, par, laminar):
    """Mass flow [kg/s] from p_line into the chamber at p (gauge) and its derivatives."""
    inv_r = par[J_INV_R]
    return (p_line - p) * inv_r, inv_r, -inv_r


@kernel
def laminar(p_line, p, par):
    """A resistance has one piece: never the ISO law's laminar one."""
    return False


@kernel
def events(line, p, pdot, par, on_laminar, g, gd, k):
    """Events k, k+1: none (they never fire)."""
    g[k] = g[k + 1] = 1.0
    gd[k] = gd[k + 1] = 0.0


class Rc(ValveLaw):
    """The hose's resistance ``hose_resistance``."""

    name = "rc"
    tag = 0
    flow = flow
    laminar = laminar
    events = events

    def slope(self, joint) -> float:
        return 1.0 / joint.hose_resistance

    def time_constant(self, joint) -> float:
        return joint.time_constant  # R C_M, eq. (1)


register(Rc())
