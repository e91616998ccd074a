"""What the pneumatic models mean for a designer: how fast the pulsed muscle's pressure
rises through a valve, the valve that matches a wanted rise, and a study of what each
model beyond the paper's changes in the cycle.

The rise time is the 10-90 % rise of the pulsed muscle's pressure for a step of its supply
from ``P_N`` to ``P_N + dP``, with the muscle held at its mounted length (theta = 0, so
its volume is constant): ``t = integral of V/(kappa R T mdot(p)) dp`` from
``P_N + 0.1 dP`` to ``P_N + 0.9 dP``. For the paper's hose (``mdot = (P_S - p)/R``,
``kappa = 1``, ``V = V_M``) it is ``tau ln 9`` exactly.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import OutcomeError, ParameterError
from ..model import muscle as _m
from ..model import valve as _v
from ..model.joint import Joint, Pulse
from ..validate import check_instance, check_number

__all__ = [
    "chamber_volume_at_rest",
    "equivalent_time_constant",
    "rise_time",
    "sonic_conductance_for_rise_time",
    "model_study",
    "STUDY_STEPS",
]


def chamber_volume_at_rest(joint: Joint) -> float:
    """The pulsed muscle's volume at theta = 0 [m^3]: V_M, or V(L_0 + U_0) + V_dead."""
    if joint.volume_model == "constant":
        return joint.muscle_volume
    return (
        _m.volume(joint.mounted_length, joint.thread_length, joint.volume_coefficient)
        + joint.dead_volume
    )


def _inflow(joint: Joint, p_line: float, p: float) -> float:
    """Mass flow [kg/s] from a line at gauge p_line into the muscle at gauge p."""
    if joint.valve == "rc":
        return (p_line - p) / joint.hose_resistance
    pa = joint.ambient_pressure
    return _v.mass_flow(
        p_line + pa, p + pa, joint.sonic_conductance, joint.critical_ratio, joint.gas_temperature
    )


def rise_time(joint: Joint, p_nominal: float = 1.5e5, delta_p: float = 0.4e5) -> float:
    """The 10-90 % rise time [s] of the pulsed muscle's pressure for a supply step from
    ``p_nominal`` to ``p_nominal + delta_p`` (gauge), the muscle held at theta = 0."""
    from scipy.integrate import quad

    joint = check_instance("joint", joint, Joint)
    p_nominal = check_number("p_nominal", p_nominal, "Pa", low=0.0, low_open=False, high=1e8)
    delta_p = check_number("delta_p", delta_p, "Pa", high=1e8)
    line = p_nominal + delta_p
    scale = chamber_volume_at_rest(joint) / (
        joint.polytropic_index * joint.gas_constant * joint.gas_temperature
    )
    lo, hi = p_nominal + 0.1 * delta_p, p_nominal + 0.9 * delta_p
    breaks = []
    if joint.valve == "iso6358":  # where the flow law changes form
        pa = joint.ambient_pressure
        for x in (joint.critical_ratio, _v.ISO_LAMINAR_RATIO):
            pb = x * (line + pa) - pa
            if lo < pb < hi:
                breaks.append(pb)
    value, err = quad(
        lambda p: 1.0 / _inflow(joint, line, p),
        lo,
        hi,
        points=breaks or None,
        epsabs=0.0,
        epsrel=1e-12,
        limit=200,
    )
    return scale * value


def equivalent_time_constant(joint: Joint, p_nominal: float = 1.5e5, delta_p: float = 0.4e5):
    """The time constant [s] of the first-order lag with the same 10-90 % rise time
    (rise time / ln 9): for the paper's model, tau itself."""
    return rise_time(joint, p_nominal, delta_p) / math.log(9.0)


def sonic_conductance_for_rise_time(
    joint: Joint, target: float, p_nominal: float = 1.5e5, delta_p: float = 0.4e5
) -> float:
    """The ISO 6358 sonic conductance [m^3/(s Pa)] that gives the pulsed muscle of ``joint``
    the 10-90 % rise time ``target`` [s] (the joint's critical ratio kept). Every regime of
    the flow law is proportional to C, so the rise time is inversely proportional to it."""
    target = check_number("target", target, "s", high=1e4)
    trial = joint.replace(valve="iso6358")
    return trial.sonic_conductance * rise_time(trial, p_nominal, delta_p) / target


# --- the study: from the paper's model to real pneumatics, one change at a time -----------
STUDY_STEPS = (
    ("the paper's model (RC hose, constant volume, isothermal)", {}),
    ("ISO 6358 valve with the same 10-90 % rise time", {"valve": "iso6358"}),
    ("+ geometric volume V(L)", {"valve": "iso6358", "volume_model": "geometric"}),
    (
        "+ adiabatic air (kappa = 1.4)",
        {"valve": "iso6358", "volume_model": "geometric", "polytropic_index": 1.4},
    ),
)


def model_study(pulse: Pulse | None = None, *, joint: Joint | None = None) -> list[dict]:
    """The limit cycle at ``pulse`` (the paper's point by default) for each step of
    :data:`STUDY_STEPS`: the ISO valve's conductance matched to the joint's own 10-90 %
    rise time at the pulse's step. One dict per step: label, the joint, the cycle's
    numbers, their change against the first step, and ``one_cycle``, the run over one
    period from the cycle's peak (a :class:`~pamjoint.Trajectory` sampled at 2 kHz)."""
    from .limit_cycle import find_limit_cycle
    from .simulate import simulate

    joint = Joint.paper() if joint is None else check_instance("joint", joint, Joint)
    pulse = Pulse(1.5e5, 0.4e5, 0.1) if pulse is None else check_instance("pulse", pulse, Pulse)
    if joint.valve != "rc":
        raise ParameterError("model_study starts from a joint with valve='rc' (the paper's)")
    target = rise_time(joint, pulse.p_nominal, pulse.delta_p)
    conductance = sonic_conductance_for_rise_time(joint, target, pulse.p_nominal, pulse.delta_p)
    rows = []
    for label, change in STUDY_STEPS:
        j = joint.replace(**change)
        if j.valve == "iso6358":
            j = j.replace(sonic_conductance=conductance)
        cyc = find_limit_cycle(pulse, joint=j)
        row = {
            "model": label,
            "joint": j,
            "pulse": pulse,
            "rise_time_s": rise_time(j, pulse.p_nominal, pulse.delta_p),
            "amplitude_deg": cyc.amplitude_deg,
            "period_s": cyc.period,
            "multiplier": cyc.multiplier,
            "power_mW": cyc.power_mW,
            **cyc.air,
            "one_cycle": simulate(
                pulse,
                cyc.period * 0.999,
                theta0=cyc.amplitude_rad,
                p0=cyc.p_activation,
                joint=j,
                sample_rate=2000.0,
            ),
        }
        rows.append(row)
    base = rows[0]
    for row in rows:
        row["change"] = {
            k: (row[k] - base[k]) / base[k]
            for k in ("amplitude_deg", "period_s", "multiplier", "air_mg_per_cycle")
        }
    return rows


def preset_fit_error(name: str):
    """(RMS force error [N], its share of the largest force) of a muscle preset against its
    size's data-sheet curves at its nominal length; None for a valve."""
    from ..model.presets import PRESETS

    preset = PRESETS[name]
    if preset.kind != "muscle":
        return None
    return curve_fit_error(preset.fields, int(name.split("-")[2]))


def curve_fit_error(fields: dict, size_mm: int):
    """(RMS force error [N], its share of the largest force) of a muscle (its Joint
    fields, mounted at its nominal length) against the data-sheet curves of the Festo DMSP
    of this inside diameter."""
    from ..model.measurement import load
    from ..model.presets import curves_file

    joint = Joint.paper().replace(**fields)
    sheet = load(curves_file(size_mm), "stretch_test")
    pulls = sheet["force_n"] > 0.0
    nominal = fields.get("nominal_length", joint.mounted_length)  # mounted at l_N
    length = nominal * (1.0 - sheet["contraction"][pulls])
    force = sheet["force_n"][pulls]
    model = joint.pull_at(length - joint.rest_length, sheet["pressure_pa"][pulls])
    rms = float(np.sqrt(np.mean((np.maximum(model, 0.0) - force) ** 2)))
    return rms, rms / float(force.max())


CURVE_MUSCLES = (
    "festo-dmsp-10-100",
    "festo-dmsp-10-200",
    "festo-dmsp-20-300",
    "festo-dmsp-40-400",
)
LAWS = _m.names()  # the built-in laws (registered when the package is imported)


def law_joint(muscle: str, law: str, valve: str = "festo-mha2") -> tuple:
    """The paper's pendulum with a data-sheet muscle preset and a valve preset, its force
    law fitted to the muscle's curves (``tabulated``: the preset as it is), mounted at its
    nominal length; with the fit's RMS share of the largest force. Tondu-Lopez keeps the
    sheet's thread length (its contraction is counted from the mounting), and fits the
    turns and the end effect."""
    from ..model.presets import PRESETS, curves_file
    from .identify import fit_muscle

    base = Joint.preset(muscle, valve)
    ln = PRESETS[muscle].fields["nominal_length"]
    if law == "tabulated":
        fit = fit_muscle(base.muscle_table, joint=base, model=law, nominal_length=ln)
        return base, fit.rms_share
    size = int(muscle.split("-")[2])
    free = ("turns", "end_effect") if law == "tondu-lopez" else None
    fit = fit_muscle(curves_file(size), joint=base, model=law, free=free, nominal_length=ln)
    joint = fit.joint
    if law == "chou-hannaford":  # eq. (5) does not depend on the mounting: mount it at l_N
        joint = joint.replace(pre_elongation=ln - joint.rest_length)
    return joint, fit.rms_share


def muscle_law_study(pulse: Pulse | None = None, *, muscles=CURVE_MUSCLES) -> list[dict]:
    """The limit cycle at ``pulse`` (2 bar, 0.5 bar, 50 ms by default) of the paper's
    pendulum behind an MHA2 valve with each data-sheet muscle under each law of
    :func:`law_joint`: one dict per pair with the status, amplitude, period, multiplier,
    air per cycle and the law's miss of the curves."""
    from .limit_cycle import find_limit_cycle

    pulse = Pulse(2e5, 0.5e5, 0.05) if pulse is None else check_instance("pulse", pulse, Pulse)
    rows = []
    for muscle in muscles:
        for law in LAWS:
            joint, share = law_joint(muscle, law)
            row = {"muscle": muscle, "law": law, "rms_share": share}
            try:
                cyc = find_limit_cycle(pulse, joint=joint)
            except OutcomeError as exc:
                row.update(dict.fromkeys(_STUDY_FIGURES, math.nan), status=exc.status)
            else:
                row.update(
                    status=cyc.status,
                    amplitude_deg=cyc.amplitude_deg,
                    period_s=cyc.period,
                    multiplier=cyc.multiplier,
                    air_mg_per_cycle=cyc.air["air_mg_per_cycle"],
                )
            rows.append(row)
    return rows


_STUDY_FIGURES = ("amplitude_deg", "period_s", "multiplier", "air_mg_per_cycle")
