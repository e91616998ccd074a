"""Dispatch to the plant named by ``par[P_PLANT]``, and the variational equations that every
plant shares.

A plant supplies its vector field (and, on request, its Jacobian A and forcing B in the
scratch row ``jw``), its events, what each event does, its initial mode, and how a point
of its section is lifted into the state. The integrator and the cycle machinery call only
the functions here; adding a plant means adding one branch to each.
"""

from . import joint_plant as joint
from . import kernel
from .layout import MODE_TAUT1, MODE_TAUT2, P_NBASE, P_ND, P_NSEC, P_PLANT, PLANT_JOINT


@kernel
def variational(x, par, n, dx, jw):
    """d S_c/dt = A S_c (+ B column for the pressure columns), for every column c, from
    the Jacobian A (row major) and forcing B a plant left in jw."""
    nd = int(par[P_ND])
    nbase = int(par[P_NBASE])
    m = int(par[P_NSEC])
    ncols = (n - nbase) // nd
    nn = nd * nd
    for c in range(ncols):
        off = nbase + c * nd
        forcing = -1
        if c == m + 1:
            forcing = 0  # d f / d P_N
        elif c == m + 2:
            forcing = 1  # d f / d dP
        for i in range(nd):
            s = 0.0
            row = i * nd
            for j in range(nd):
                s += jw[row + j] * x[off + j]
            if forcing >= 0:
                s += jw[nn + 2 * i + forcing]
            dx[off + i] = s


def _rhs(x, par, mode, n, dx, jw):
    """dx/dt of the first n entries of x in the given mode."""
    plant = par[P_PLANT]
    if plant == PLANT_JOINT:  # integrates its own variational equations
        joint.rhs(x, par, mode, n, dx, jw)


rhs = kernel(_rhs)
rhs_inline = kernel(_rhs, inline="always")  # for the twelve stages of a step


def _events(x, f, par, mode, g, gd):
    """Every event's value g (it fires going down through zero) and dg/dt."""
    if par[P_PLANT] == PLANT_JOINT:
        joint.events(x, f, par, mode, g, gd)


events = kernel(_events)
events_inline = kernel(_events, inline="always")  # after every step


@kernel
def action(par, k):
    """(what event k does, its argument): see the ACT_* codes of the layout."""
    return joint.action(k)


@kernel
def initial_mode(x, par):
    """The plant's mode at x with the valve closed."""
    return joint.initial_mode(x, par)


@kernel
def valve_mode(x, par, mode, on):
    """The mode at x with the valve opened (``on``) or closed."""
    return joint.valve_mode(x, par, mode, on)


@kernel
def lift(y, x, par, ncols):
    """State on the section at coordinates y, with d x/d y as the first variational columns."""
    joint.lift(y, x, int(par[P_NBASE]), ncols)


@kernel
def section_gradient(par, grad):
    joint.section_gradient(grad)


@kernel
def is_slack(par, mode):
    """True when a muscle of the plant is slack in this mode."""
    return (mode & (MODE_TAUT1 | MODE_TAUT2)) != (MODE_TAUT1 | MODE_TAUT2)
