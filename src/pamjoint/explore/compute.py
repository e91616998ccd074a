"""What the explorer's pages show, computed without a browser: numbers as text and the
arrays of each figure, from the package's public functions (no model code here).

Every function returns a plain dict; a setting without an answer returns its status and
the sentence that explains it instead of raising, so a page never shows a traceback.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from .. import status as S
from ..errors import PamjointError, ParameterError
from ..model.joint import FIELDS, Joint, Pulse
from ..units import parse_quantity

FPS = 25  # frames per second of the animations
MAP_POINTS = 40  # the Fig. 2 map's grid is MAP_POINTS x MAP_POINTS
GAIT_MAP_POINTS = 16
MAP_P_NOMINAL = (1e4, 3.4e5)  # Pa, the domain of the maps (as `pamjoint envelope`)
MAP_DELTA_P = (1e4, 3e5)
RESPONSE_PERIODS = 10  # the push response runs this long
PUSH_PERIODS = 1.25  # ... with the push a quarter period after the second peak
SETTINGS = {  # the pulse settings a page takes: (unit, label unit, scale to it)
    "p_nominal": ("Pa", "kPa", 1e-3, "P_N, nominal pressure"),
    "delta_p": ("Pa", "kPa", 1e-3, "ΔP, pressure rise"),
    "width": ("s", "ms", 1e3, "Δt, pulse width"),
}


def parse_setting(name: str, text) -> float:
    """A pulse setting from what was typed (SI units unless a unit is given)."""
    unit = SETTINGS[name][0]
    value = parse_quantity(str(text).strip(), unit, name)
    if not (value > 0.0 and math.isfinite(value)):
        raise ParameterError(f"{name} must be > 0 {unit}, got {text!r}")
    return value


def parse_field(name: str, text):
    """A Joint field from what was typed, checked against its bounds."""
    spec = FIELDS[name]
    if spec.is_choice:
        return spec.check(str(text))
    return spec.check(parse_quantity(str(text).strip(), spec.unit, name))


def label(name: str, value: float) -> str:
    """An input's label: the setting's name with its value in the label's unit."""
    unit, shown, scale, words = SETTINGS[name]
    return f"{words} [{unit}] = {value * scale:.6g} {shown}"


def failure(exc: Exception) -> dict:
    """A status and one line for an exception (pamjoint's own, or anything else)."""
    if isinstance(exc, PamjointError):
        name = getattr(exc, "status", "bad-input" if isinstance(exc, ParameterError) else "")
        sentence = _sentence(name)
        return {"status": name or "error", "message": str(exc), "sentence": sentence}
    return {"status": "error", "message": f"{type(exc).__name__}: {exc}", "sentence": ""}


def _sentence(name: str) -> str:
    try:
        return S.by_name(name).sentence
    except (KeyError, ValueError):
        return ""


def _fmt(value, spec=".6g") -> str:
    if value is None or not np.isfinite(value):
        return "–"
    return format(value, spec)


def cycle_numbers(cycle) -> dict:
    """The figures the joint page shows, as text."""
    m = np.asarray(cycle.multipliers)
    air = cycle.air
    return {
        "amplitude": f"{cycle.amplitude_deg:.5f}",
        "period": f"{cycle.period:.5f}",
        "multipliers": ", ".join(_multiplier_text(z) for z in m),
        "multiplier_modulus": f"{float(np.max(np.abs(m))):.5f}",
        "power": _fmt(cycle.power_mW, ".4g"),
        "air_per_cycle": _fmt(air["air_mg_per_cycle"], ".4g"),
        "free_air": _fmt(air["free_air_nl_min"], ".4g"),
        "pneumatic_power": _fmt(air["pneumatic_power_mW"], ".4g"),
        "status": cycle.status,
        "sentence": _sentence(cycle.status),
    }


def _multiplier_text(z) -> str:
    z = complex(z)
    if abs(z) < 1e-12:
        return "< 1e-12"
    if z.imag == 0.0:
        return f"{z.real:.5g}"
    return f"{z.real:.5g} {'+' if z.imag >= 0 else '-'} {abs(z.imag):.5g}i"


def joint_view(joint: Joint, pulse: Pulse, push: float, guess=None) -> dict:
    """The joint page at one setting: ``status``; with a cycle its ``numbers``, the
    ``cycle`` (for the next guess), θ(t) and P(t) over two periods (``trace``), the
    ``frames`` of the pendulum's animation and the ``response`` to a push of ``push``
    [rad/s] with and without dead-beat feedback."""
    from ..analysis.limit_cycle import find_limit_cycle

    try:
        cycle = find_limit_cycle(pulse, joint=joint, guess=guess)
    except PamjointError as exc:
        if guess is None:
            return failure(exc)
        return joint_view(joint, pulse, push)  # a guess that led astray: from cold
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a stopped run says so in its status
        traj = cycle.simulate(2.0)
        view = {
            "status": cycle.status,
            "numbers": cycle_numbers(cycle),
            "guess": (cycle.amplitude_rad, cycle.p_activation),
            "trace": _trace(traj),
            "frames": _frames(traj, joint),
            "response": push_response(cycle, push),
        }
    return view


def _trace(traj) -> dict:
    return {
        "t": traj.t - traj.t[0],
        "theta_deg": np.degrees(traj.theta),
        "omega_deg_s": np.degrees(traj.omega),
        "p_kpa": traj.p_activation / 1e3,
        "supply_kpa": traj.p_supply / 1e3,
    }


def _frames(traj, joint) -> dict:
    """The pendulum and its muscles at FPS frames a second of the run (as
    :func:`pamjoint.plotting.animate_joint` poses them): the rod's end, each muscle's
    rectangle (centre x, top, length, diameter), pressure and slackness."""
    from ..plotting import joint_pose

    times = traj.t[0] + np.arange(0.0, traj.t[-1] - traj.t[0], 1.0 / FPS)
    theta, p, on, lengths, diam, slack = joint_pose(traj, joint, times)
    ell, r = joint.com_distance, joint.radius
    return {
        "t": times - traj.t[0],
        "x": ell * np.sin(theta),
        "y": -ell * np.cos(theta),
        "lengths": lengths,
        "diameters": diam,
        "slack": slack,
        "p_kpa": np.stack([p, np.full_like(p, traj.pulse.p_nominal)]) / 1e3,
        "on": on,
        "top": r + 1.5 * joint.mounted_length,
        "radius": r,
        "reach": ell,
    }


def push_response(cycle, push: float) -> dict:
    """θ(t) after a push of ``push`` [rad/s] on the cycle, without and with the dead-beat
    pulse-width controller of eq. (16); each run's status."""
    from ..analysis.control import PulseWidthController
    from ..analysis.simulate import Impulse, simulate

    at = PUSH_PERIODS * cycle.period
    out = {"push_time": at}
    runs = {"open": None}
    try:
        runs["deadbeat"] = PulseWidthController.for_cycle(cycle)
    except PamjointError:
        runs["deadbeat"] = "none"
    for name, controller in runs.items():
        if controller == "none":
            out[name] = {"t": np.zeros(0), "theta_deg": np.zeros(0), "status": "no controller"}
            continue
        traj = simulate(
            cycle.pulse,
            RESPONSE_PERIODS * cycle.period,
            theta0=cycle.amplitude_rad,
            p0=cycle.p_activation,
            joint=cycle.joint,
            disturbances=[Impulse(time=at, delta_omega=push)] if push else [],
            controller=controller,
            max_samples=4000,
        )
        out[name] = {"t": traj.t, "theta_deg": np.degrees(traj.theta), "status": traj.status}
    return out


def map_view(joint: Joint, width: float) -> dict:
    """The Fig. 2 map at pulse width ``width``: Θ_F over (ΔP, P_N) where a cycle is in
    the working area (NaN elsewhere), the envelope's boundary curves and P_N + ΔP = P_max.
    Pressures in kPa."""
    from ..analysis.envelope import envelope
    from ..atlas.atlas import OK, atlas

    pn = np.linspace(*MAP_P_NOMINAL, MAP_POINTS)
    dp = np.linspace(*MAP_DELTA_P, MAP_POINTS)
    ds = atlas(pn, dp, width, joint=joint, workers=1).transpose("p_nominal", "delta_p")
    amp = np.where(ds["status"].values == OK, ds["amplitude_deg"].values, np.nan)
    curves = {}
    try:
        env = envelope(width, joint=joint, p_nominal=MAP_P_NOMINAL, delta_p=MAP_DELTA_P)
        for kind, pieces in env.curves.items():
            curves[kind] = [(c[:, 1] / 1e3, c[:, 0] / 1e3) for c in pieces]
    except PamjointError:
        pass  # the map without its curves
    return {
        "amplitude_deg": amp,
        "delta_p_kpa": dp / 1e3,
        "p_nominal_kpa": pn / 1e3,
        "curves": curves,
        "p_max_kpa": joint.p_max / 1e3,
        "width": width,
    }


def walker_view(walker, pulse: Pulse, guess=None) -> dict:
    """The walker page at one setting: ``status``; with a gait its ``numbers`` and the
    stick figure's ``frames`` over four steps."""
    from ..analysis.gait import find_gait, simulate_walk

    try:
        gait = find_gait(walker, pulse, guess=guess)
    except PamjointError as exc:
        if guess is None:
            return failure(exc)
        return walker_view(walker, pulse)
    air = gait.air
    numbers = {
        "speed": f"{gait.speed:.5f}",
        "step_length": f"{gait.step_length:.5f}",
        "step_period": f"{gait.step_period:.5f}",
        "multiplier_modulus": f"{gait.multiplier_modulus:.5f}",
        "cost_of_transport": _fmt(gait.cost_of_transport, ".4g"),
        "free_air": _fmt(air.get("free_air_nl_min"), ".4g"),
        "status": gait.status,
        "sentence": "a stable gait" if gait.status == "ok" else _sentence(gait.status),
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        walk = simulate_walk(walker, 4, pulse, state=gait.state, samples_per_step=60)
    return {
        "status": gait.status,
        "numbers": numbers,
        "guess": tuple(_after_strike(gait)),
        "frames": _walk_frames(walk),
    }


def _after_strike(gait):
    """find_gait's guess from a gait: (theta, theta', phi', p_1, p_2) just after strike."""
    s = np.asarray(gait.state, float)
    return [s[0], s[2], s[3], *s[4:]]


def _walk_frames(walk) -> dict:
    from ..plotting import walker_pose

    times = np.arange(0.0, float(walk.t[-1]), 1.0 / FPS)
    foot, hip, swing = walker_pose(walk, times)
    return {
        "t": times,
        "xs": np.stack([foot, hip[:, 0], swing[:, 0]], axis=1),
        "ys": np.stack([np.zeros_like(foot), hip[:, 1], swing[:, 1]], axis=1),
        "leg": walk.walker.leg_length,
    }


def gait_map(walker, p_nominal: float) -> dict:
    """The walker's speed over (ΔP, Δt) at ``p_nominal`` (NaN where it has no stable
    gait), ΔP in kPa and Δt in ms."""
    from ..atlas.gaits import gait_atlas

    dp = np.linspace(2e4, 2e5, GAIT_MAP_POINTS)
    widths = np.linspace(0.02, 0.2, GAIT_MAP_POINTS)
    ds = gait_atlas(walker, p_nominal=p_nominal, delta_p=dp, width=widths)
    ds = ds.transpose("width", "delta_p")
    ok = ds["status"].values == S.OK
    return {
        "speed": np.where(ok, ds["speed"].values, np.nan),
        "delta_p_kpa": dp / 1e3,
        "width_ms": widths * 1e3,
    }
