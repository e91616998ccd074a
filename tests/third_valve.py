"""A third valve law, defined here only: the hose's linear resistance again, as a
conductance of its own (``1/R`` in the valve's block), of one piece. A joint with it must
swing as one with the ``rc`` law off the paper's exact model (a geometric volume);
``tests/test_law_registry.py`` registers it in a fresh process and checks that."""

from pamjoint._numerics import kernel
from pamjoint._numerics.layout import P_VALVE
from pamjoint.model import valve

_CONDUCTANCE = P_VALVE  # 1/R [kg/(s Pa)]


@kernel
def flow(p_line, p, par, laminar):
    k = par[_CONDUCTANCE]
    return k * (p_line - p), k, -k


@kernel
def laminar(p_line, p, par):
    return False


@kernel
def events(line, p, pdot, par, on_laminar, g, gd, k):
    g[k] = g[k + 1] = 1.0
    gd[k] = gd[k + 1] = 0.0


class Conductance(valve.ValveLaw):
    name = "conductance"
    tag = 9
    flow = flow
    laminar = laminar
    events = events

    def pack(self, par, joint):
        par[:, _CONDUCTANCE] = 1.0 / joint.hose_resistance

    def slope(self, joint):
        return 1.0 / joint.hose_resistance


LAW = valve.register(Conductance())
