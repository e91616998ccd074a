"""Dispatch to the plant named by ``par[P_PLANT]``.

A plant supplies its vector field (and, on request, its Jacobian and the variational
columns), its fastest relaxation rate, its events, what each event does, its initial
mode and how opening the valve changes it, how a point of its section is lifted into the
state, which way the flow must leave the section, and (a walker) the reset at the
section. The integrator and the cycle machinery call only the functions here; adding a
plant means adding one branch to each.
"""

from . import joint_plant as joint
from . import kernel
from . import walkers as walk
from .layout import (
    MODE_TAUT1,
    MODE_TAUT2,
    P_NBASE,
    P_ND,
    P_PLANT,
    PLANT_JOINT,
    PLANT_PNEUMATIC_WALKER,
    PLANT_SIMPLEST_WALKER,
)


def _rhs(x, par, mode, n, dx, jw):
    """dx/dt of the first n entries of x in the given mode."""
    plant = par[P_PLANT]
    if plant == PLANT_JOINT:
        joint.rhs(x, par, mode, n, dx, jw)
    elif plant == PLANT_SIMPLEST_WALKER:
        walk.simplest_rhs(x, par, mode, n, dx, jw)
    else:
        walk.compass_rhs(x, par, mode, n, dx, jw)


rhs = kernel(_rhs)
rhs_inline = kernel(_rhs, inline="always")  # for the twelve stages of a step


def _events(x, f, par, mode, g, gd):
    """Every event's value g (it fires going down through zero) and dg/dt."""
    plant = par[P_PLANT]
    if plant == PLANT_JOINT:
        joint.events(x, f, par, mode, g, gd)
    elif plant == PLANT_SIMPLEST_WALKER:
        walk.simplest_events(x, f, par, mode, g, gd)
    else:
        walk.compass_events(x, f, par, mode, g, gd)


events = kernel(_events)
events_inline = kernel(_events, inline="always")  # after every step


@kernel
def action(par, k):
    """(what event k does, its argument): see the ACT_* codes of the layout."""
    if par[P_PLANT] == PLANT_JOINT:
        return joint.action(k)
    return walk.walker_action(k)


@kernel
def initial_mode(x, par):
    """The plant's mode at x with the valve closed."""
    plant = par[P_PLANT]
    if plant == PLANT_JOINT:
        return joint.initial_mode(x, par)
    if plant == PLANT_SIMPLEST_WALKER:
        return 0
    return walk.compass_initial_mode(x, par)


@kernel
def valve_mode(x, par, mode, on):
    """The mode at x with the valve opened (``on``) or closed."""
    plant = par[P_PLANT]
    if plant == PLANT_JOINT:
        return joint.valve_mode(x, par, mode, on)
    if plant == PLANT_SIMPLEST_WALKER:
        return mode
    return walk.compass_valve_mode(x, par, mode, on)


@kernel
def lift(y, x, par, ncols):
    """State on the section at coordinates y, with d x/d y as the first variational columns."""
    plant = par[P_PLANT]
    nbase = int(par[P_NBASE])
    if plant == PLANT_JOINT:
        joint.lift(y, x, nbase, ncols)
    elif plant == PLANT_SIMPLEST_WALKER:
        walk.simplest_lift(y, x, nbase, ncols)
    else:
        walk.compass_lift(y, x, nbase, ncols)


@kernel
def leaves_section(par, x, f, gd0):
    """True when the flow at x leaves the section the way a period starts: the joint's
    rate falls (its section event goes down), a walker's stance leg rotates forward."""
    if par[P_PLANT] == PLANT_JOINT:
        return gd0 < 0.0
    return f[walk.X_TH] < 0.0


@kernel
def section_gradient(par, grad):
    """d g / d x of the section event."""
    if par[P_PLANT] == PLANT_JOINT:
        joint.section_gradient(grad)
    else:
        walk.walker_gradient(grad, int(par[P_ND]))


@kernel
def reset(x, par, ncols):
    """The jump at the section (a walker's heel strike) on the state and its variational
    columns; nothing for the joint."""
    plant = par[P_PLANT]
    nbase = int(par[P_NBASE])
    if plant == PLANT_SIMPLEST_WALKER:
        walk.simplest_reset(x, par, nbase, ncols)
    elif plant == PLANT_PNEUMATIC_WALKER:
        walk.compass_reset(x, par, nbase, ncols)


@kernel(inline="always")  # one call site, once per accepted step
def relaxation_rate(x, par, mode):
    """The plant's fastest relaxation rate at x [1/s] (a muscle's pressure; 0 for a plant
    without one): the integrator keeps its step times this inside DOP853's stability
    interval."""
    plant = par[P_PLANT]
    if plant == PLANT_JOINT:
        return joint.relaxation_rate(x, par, mode)
    if plant == PLANT_SIMPLEST_WALKER:
        return 0.0
    return walk.compass_relaxation_rate(x, par, mode)


@kernel
def is_slack(par, mode):
    """True when a muscle of the plant is slack in this mode."""
    if par[P_PLANT] == PLANT_SIMPLEST_WALKER:
        return False
    return (mode & (MODE_TAUT1 | MODE_TAUT2)) != (MODE_TAUT1 | MODE_TAUT2)
