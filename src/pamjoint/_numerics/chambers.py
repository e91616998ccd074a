"""The muscle's chamber as a submodel of the kernels: its pressure equation and volume
(constant, or the braid's V(L) of :mod:`pamjoint.model.muscle` plus a dead volume), fed through
the valve's law (:mod:`.valve_laws`), and its packing into the joint's block.

The paper's model (RC valve, constant volume, isothermal) is eq. (1) exactly; otherwise
dp/dt = kappa (R T mdot - p_abs dV/dt) / V.
"""

from ..model import muscle as _m
from . import kernel
from .layout import (
    J_B,
    J_INV_R,
    J_INV_TAU,
    J_KAPPA,
    J_PAPER,
    J_PATM,
    J_RT,
    J_TAU,
    J_VCOEF,
    J_VDEAD,
    J_VM,
    J_VOLUME,
    VOLUME_CONSTANT,
    VOLUME_GEOMETRIC,
)
from .valve_laws import valve_flow

volume = kernel(_m.volume)
volume_dlength = kernel(_m.volume_dlength)
volume_dlength2 = kernel(_m.volume_dlength2)


def pack(par, joint) -> None:
    """The chamber's model and constants into the joint's block of ``par`` (rows); the
    volume's braid (J_B, J_VCOEF) and J_PATM are the joint's."""
    par[:, J_PAPER] = 1.0 if joint.is_paper_model else 0.0
    par[:, J_TAU] = joint.time_constant
    par[:, J_INV_TAU] = 1.0 / joint.time_constant
    par[:, J_KAPPA] = joint.polytropic_index
    par[:, J_VOLUME] = VOLUME_CONSTANT if joint.volume_model == "constant" else VOLUME_GEOMETRIC
    par[:, J_VM] = joint.muscle_volume
    par[:, J_VDEAD] = joint.dead_volume
    par[:, J_RT] = joint.gas_constant * joint.gas_temperature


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
