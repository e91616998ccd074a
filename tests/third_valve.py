"""A third valve law, defined here only: the hose's linear resistance again, as a
conductance of its own (``1/R`` in the valve's block), of one piece. A joint with it must
swing as one with the ``rc`` law off the paper's exact model (a geometric volume);
``tests/test_law_registry.py`` registers it in a fresh process and checks that."""

from pamjoint._numerics import kernel
from pamjoint._numerics.layout import P_VALVE
from pamjoint.model import valve
from pamjoint.model.valve import rc

_CONDUCTANCE = P_VALVE  # 1/R [kg/(s Pa)]


@kernel
def flow(p_line, p, par, laminar):
    k = par[_CONDUCTANCE]
    return k * (p_line - p), k, -k


class Conductance(valve.ValveLaw):
    name = "conductance"
    tag = 9
    flow = flow
    laminar = rc.laminar  # one piece, as the hose's
    events = rc.events

    def pack(self, par, joint):
        par[:, _CONDUCTANCE] = 1.0 / joint.hose_resistance

    def slope(self, joint):
        return 1.0 / joint.hose_resistance


LAW = valve.register(Conductance())
