"""The piecewise-smooth engine: slack switches as located events, the model's limits as
statuses, Newton that finishes, bounded cost, and one compiled signature per kernel.

Checked against the independent scipy model of tests/reference (solve_ivp DOP853 at
rtol 1e-12, slack switches and limits as terminal events, fsolve, finite differences).
"""

import math
import warnings

import numpy as np
import pytest
from click.testing import CliRunner

import pamjoint as pj
from pamjoint import status as S
from pamjoint._numerics.pack import base_size
from pamjoint.cli import main
from pamjoint.errors import NoLimitCycle

from .conftest import some_slow
from .reference.joint_model import reference_cycle, reference_fate, reference_simulation

# settings where a muscle goes slack during the cycle, on four joints, dt up to 0.2 s
SLACK_CASES = [
    ({}, (2e5, 1.4e5, 0.1)),
    ({}, (3e4, 1e5, 0.1)),
    ({}, (2e5, 1e5, 0.15)),
    ({}, (1.5e5, 0.9e5, 0.2)),
    ({"beta": 0.01}, (1e5, 0.6e5, 0.1)),
    ({"beta": 0.01}, (2.5e5, 0.4e5, 0.2)),
    ({"radius": 0.025}, (1.5e5, 0.8e5, 0.1)),
    ({"radius": 0.025}, (2.5e5, 0.9e5, 0.2)),
    ({"pre_elongation": 0.006}, (1e5, 1.2e5, 0.1)),
    ({"pre_elongation": 0.006}, (2.5e5, 1e5, 0.2)),
]


def _ids(case):
    changes, s = case
    who = ",".join(f"{k}={v:g}" for k, v in changes.items()) or "paper"
    return f"{who}:PN{s[0]:g}_dP{s[1]:g}_dt{s[2]:g}"


@pytest.mark.parametrize(
    "case", some_slow(SLACK_CASES, keep=(0, 3, 4, 6, 8), ids=_ids)
)  # a joint each
def test_slack_cycles_against_reference(case, report):
    """Theta_F within 1e-6 deg, T_F within 1e-8 s, multiplier within 1e-6."""
    changes, setting = case
    joint = pj.Joint(**changes)
    pulse = pj.Pulse(*setting)
    c = pj.find_limit_cycle(pulse, joint=joint)
    assert c.status == "slack-muscle" and c.slack and c.stable
    ref = reference_cycle(pulse, joint, guess=c.amplitude_rad * 1.001, p_guess=c.p_activation)
    da = abs(c.amplitude_deg - ref["amplitude_deg"])
    dt = abs(c.period - ref["period"])
    dm = abs(c.multiplier - ref["multiplier"])
    dmin = abs(c.theta_min - ref["theta_min"])
    report(
        f"slack {_ids(case)}: Theta_F {c.amplitude_deg:.6f} deg (dev {da:.1e}), T_F "
        f"{c.period:.8f} s (dev {dt:.1e}), multiplier {c.multiplier:.6f} (dev {dm:.1e}), "
        f"theta_min dev {dmin:.1e} rad, {c.iterations} Newton iterations"
    )
    assert da < 1e-6
    assert dt < 1e-8
    assert dm < 1e-6
    assert dmin < 1e-8
    assert c.theta_min < -joint.slack_angle or c.amplitude_rad > joint.slack_angle


def test_published_reference_values_of_slack_cycles():
    """Reference values of two slack cycles (an independent solver with located slack
    switches at rtol 1e-12), quoted to six decimals."""
    a = pj.find_limit_cycle(pj.Pulse(2e5, 1.4e5, 0.1))
    assert a.amplitude_deg == pytest.approx(35.730531, abs=5e-7)
    assert a.period == pytest.approx(0.744725, abs=5e-7)
    assert a.multiplier == pytest.approx(0.9010, abs=5e-5)
    b = pj.find_limit_cycle(pj.Pulse(3e4, 1e5, 0.1))
    assert b.amplitude_deg == pytest.approx(35.720823, abs=5e-7)
    assert b.period == pytest.approx(1.082967, abs=5e-7)


RUNAWAY_CASES = [
    ({}, (1e5, 2.1e5, 0.1)),
    ({}, (2e5, 1.5e5, 0.2)),
    ({"beta": 0.01}, (2.5e5, 0.6e5, 0.2)),
    ({"pre_elongation": 0.006}, (1.5e5, 1.8e5, 0.2)),
]


@pytest.mark.parametrize("case", some_slow(RUNAWAY_CASES, keep=(0, 2), ids=_ids))
def test_runaway_agrees_with_reference(case):
    """Where the swing grows until a muscle reaches its thread length, both the engine and
    the reference (the map iterated from the same start) say overstretched."""
    changes, setting = case
    joint = pj.Joint(**changes)
    pulse = pj.Pulse(*setting)
    with pytest.raises(NoLimitCycle, match="thread length") as info:
        pj.find_limit_cycle(pulse, joint=joint)
    assert info.value.status == "overstretched"
    fate, _ = reference_fate(pulse, joint)
    assert fate == "overstretched"


def test_runaway_simulation_and_cli(joint):
    """(1e5, 2.1e5, 0.1): `simulate` stops at the braid limit; `pamjoint simulate` and
    `pamjoint cycle` exit 1 with one line naming overstretched; no traceback."""
    args = ["--p-nominal", "1e5", "--delta-p", "2.1e5", "--width", "0.1"]
    for cmd in (["simulate", *args, "--duration", "40"], ["cycle", *args]):
        res = CliRunner().invoke(main, cmd)
        assert res.exit_code == 1, res.output
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and "overstretched" in lines[0] and "Traceback" not in res.output


def _brute_force(pulse, joint, periods=300):
    """The fate of a swing released at rest from 0.175 rad, by plain simulation: its last
    peak and status ("cycle" when the peaks settle)."""
    period = 2 * math.pi / joint.natural_frequency(pulse.p_nominal)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", pj.SimulationStopped)
        traj = pj.simulate(pulse, periods * period, theta0=0.175, joint=joint)
    if traj.status != "ok":
        return traj.status, None
    if traj.trigger_times.size < 10 or traj.trigger_times[-1] < traj.t[-1] - 6 * period:
        return "dies-out", None
    a, b, c = traj.peaks[-3:]
    if np.ptp(traj.peaks[-6:]) < 1e-5:  # settled, or settling geometrically: its limit
        denom = (c - b) - (b - a)
        return "cycle", float(c - (c - b) ** 2 / denom) if denom != 0.0 else float(c)
    return "not-settled", float(c)


@pytest.fixture(scope="module")
def wide():
    """The wide domain: P_N 0.1-3.4e5 Pa, dP 0.1-3e5 Pa (P_N + dP <= P_max),
    dt in {0.05, 0.1, 0.2, 0.3} s."""
    return pj.atlas(np.linspace(1e4, 3.4e5, 24), np.linspace(1e4, 3e5, 24), [0.05, 0.1, 0.2, 0.3])


def test_wide_domain_statuses(wide, joint, report):
    """No setting is not-converged where the swing settles; the statuses of a sample of
    points agree with a brute-force simulation from the same start."""
    st = wide["status"].values
    counts = {S.by_code(c).name: int((st == c).sum()) for c in np.unique(st)}
    report(f"wide-domain atlas 4 x 24 x 24: {counts}")
    for a, b, c in np.argwhere(st == S.NOT_CONVERGED):
        p = wide.isel(width=a, p_nominal=b, delta_p=c)
        pulse = pj.Pulse(float(p.p_nominal), float(p.delta_p), float(p.width))
        fate, _ = _brute_force(pulse, joint, periods=1000)
        assert fate != "cycle", pulse
    rng = np.random.default_rng(7)
    valid = np.argwhere(st != S.INVALID)
    for a, b, c in valid[rng.choice(len(valid), 14, replace=False)]:
        p = wide.isel(width=a, p_nominal=b, delta_p=c)
        pulse = pj.Pulse(float(p.p_nominal), float(p.delta_p), float(p.width))
        fate, peak = _brute_force(pulse, joint)
        code = int(p.status)
        if fate == "cycle":
            assert code in (S.OK, S.SLACK, S.OUTSIDE), (pulse, S.by_code(code).name)
            assert math.radians(float(p.amplitude_deg)) == pytest.approx(peak, abs=1e-8)
        else:
            assert S.by_code(code).name == fate, pulse


def test_newton_iterations_in_the_slack_regime(wide, report):
    """The distribution of Newton iterations per converged point where a muscle goes slack:
    in the atlas (warm starts) and from a cold start."""
    slack = wide["status"].values == S.SLACK
    its = wide["iterations"].values[slack]
    cold = [
        pj.find_limit_cycle(pj.Pulse(*s), joint=pj.Joint(**ch)).iterations for ch, s in SLACK_CASES
    ]
    hist = np.bincount(its.astype(int))
    report(
        f"Newton iterations per slack cycle: atlas ({slack.sum()} points) median "
        f"{np.median(its):g}, distribution {dict(enumerate(hist.tolist()))}; cold starts "
        f"{sorted(cold)} (median {np.median(cold):g})"
    )
    assert np.median(its) <= 6
    assert np.median(cold) <= 8


def test_bounded_cost(wide, report):
    """Map evaluations per point: failing and slack points cost a few converged ones."""
    st = wide["status"].values
    ev = wide["evaluations"].values
    ok = ev[st == S.OK].mean()
    run = ev[st == S.OVERSTRETCHED].mean()
    slack = ev[st == S.SLACK].mean()
    report(
        f"map evaluations per point (wide domain): ok {ok:.2f}, slack {slack:.2f}, "
        f"overstretched {run:.2f}, worst {ev.max():g}"
    )
    assert run < 4 * ok and slack < 4 * ok


def test_grazing_is_continuous():
    """The map is continuous where the valley grazes the slack surface (a shallow excursion
    into the slack region inside one step is located in the right order)."""
    from pamjoint._numerics import layout
    from pamjoint._numerics.pack import cycles_for, new_workspaces, pack_one

    pulse = pj.Pulse(187692.3076923077, 121538.46153846153, 0.1)
    par = pack_one(pj.Joint(), pulse)
    work = new_workspaces()
    ws, out, y, tally, rec0 = work.ws, work.out, work.y, work.tally, work.rec0
    thetas = np.linspace(0.5108, 0.5120, 25)
    d = []
    for th in thetas:
        y[:2] = th, pulse.p_nominal
        assert (
            cycles_for(par).return_map(y, par, int(par[layout.P_NBASE]), ws, out, tally, rec0) == 0
        )
        d.append(out[layout.O_Y] - th)
    assert np.max(np.abs(np.diff(d))) < 2e-5  # smooth: about 1e-5 per step of 5e-5 rad
    c = pj.find_limit_cycle(pulse)
    assert c.stable and abs(c.theta_min + pj.Joint().slack_angle) < 2e-3  # grazes


def test_simulation_through_slack_matches_reference(joint):
    """A run in the slack regime: triggers and peaks as the reference's."""
    pulse = pj.Pulse(2e5, 1.4e5, 0.1)
    traj = pj.simulate(pulse, 8.0, theta0=0.3, joint=joint)
    t_ref, peaks_ref, status = reference_simulation(pulse, joint, 0.3, 8.0)
    assert status == traj.status == "ok"
    np.testing.assert_allclose(traj.trigger_times, t_ref, atol=1e-9)
    np.testing.assert_allclose(traj.peaks, peaks_ref, atol=1e-9)


def test_one_signature_per_kernel(tmp_path, monkeypatch):
    """Every compiled kernel has exactly one type signature after the README's paths
    (literal arguments would compile a kernel again)."""
    import importlib
    import pkgutil

    from numba.core.dispatcher import Dispatcher

    from pamjoint._numerics.numba_private import python_face

    monkeypatch.setenv("PAMJOINT_BACKGROUND_COMPILE", "0")  # every call compiled, here

    pulse = pj.Pulse(1.5e5, 0.4e5, 0.1)
    pj.find_limit_cycle(pulse)
    pj.simulate(pulse, 2.0, controller=pj.PulseWidthController.deadbeat(pulse))
    pj.simulate(pulse, 2.0, controller=pj.ExactPulseWidthController.at(pulse))
    pj.atlas([1.4e5, 1.5e5], [3e4, 4e4], 0.1)
    pj.fit_damping(pj.synthetic.free_swing(seed=1, duration=3.0), p_nominal=1.5e5)
    import pamjoint._numerics as numerics
    from pamjoint._numerics.engine import kernels, plants
    from pamjoint._numerics.layout import PLANT_JOINT
    from pamjoint.analysis.gait import find_gait, simulate_walk
    from pamjoint.model.walkers import PneumaticWalker, SimplestWalker

    for walker in (SimplestWalker(0.009), PneumaticWalker()):  # each walker's set too
        find_gait(walker)
        simulate_walk(walker, steps=2)
    joint = kernels(PLANT_JOINT)  # the joint's kernel set: its plants, integrator, cycles
    modules = [importlib.import_module(f"pamjoint._numerics.{info.name}") for info in
               pkgutil.iter_modules(numerics.__path__)]  # fmt: skip
    for tag in plants():
        modules += [kernels(tag).plants, kernels(tag).integrator, kernels(tag).cycles]
    many = {}
    for mod in modules:
        for name, obj in vars(mod).items():
            if not isinstance(obj, Dispatcher):
                continue
            for way, disp in (("", obj), (" from Python", python_face(obj))):
                if len(disp.signatures) > 1:
                    many[f"{mod.__name__}.{name}{way}"] = len(disp.signatures)
    assert not many
    assert python_face(joint.integrator.segment).signatures
    assert python_face(joint.cycles.solve_path).signatures


def _one_period(joint, pulse):
    """(accepted, rejected) steps of one period at the cycle, with Newton's columns."""
    from pamjoint._numerics import layout
    from pamjoint._numerics.pack import cycles_for, new_workspaces, pack_one

    cycle = pj.find_limit_cycle(pulse, joint=joint)
    par = pack_one(joint, pulse)
    work = new_workspaces()
    ws, out, y, tally, rec0 = work.ws, work.out, work.y, work.tally, work.rec0
    y[:2] = cycle.amplitude_rad, cycle.p_activation
    n = int(par[layout.P_NBASE]) + 5 * int(par[layout.P_ND])
    assert cycles_for(par).return_map(y, par, n, ws, out, tally, rec0) == 0
    return out[layout.O_STEPS], out[layout.O_REJECTED]


def test_step_control_stays_inside_the_stability_interval(report):
    """The ISO valve's laminar piece relaxes at ~160 /s; where the moving volume keeps
    that mode excited, a plain controller oscillates about DOP853's stability edge and
    rejects one step in three (measured before the guard: 47 rejected besides 141
    accepted over these three periods). With h times the relaxation rate kept below 5,
    what is rejected is the approach to the laminar piece, not the swing on it. The
    paper's model rejects none."""
    joint = pj.Joint()
    rise = pj.pneumatics.rise_time(joint)
    c = pj.pneumatics.sonic_conductance_for_rise_time(joint, rise)
    real = joint.replace(valve="iso6358", sonic_conductance=c, volume_model="geometric")
    total = np.zeros(2)
    for setting in [(1.2e5, 3e4, 0.1), (2e5, 6e4, 0.1), (2.6e5, 9e4, 0.1)]:
        pulse = pj.Pulse(*setting)
        total += _one_period(real, pulse)
        assert _one_period(joint, pulse)[1] == 0
    report(
        f"three periods, ISO valve + geometric volume: {total[0]:g} steps, {total[1]:g} rejected"
    )
    assert total[1] <= 0.25 * total[0]


def test_the_stability_guard_as_the_model_page_states_it():
    """docs/model.md: DOP853 is stable on the negative real axis to h lambda = -6.39; the
    guard (h rate < 5) never binds for the paper's hose (5 tau = 218 ms, longer than any
    largest step: 91 ms at the window's lowest P_N, 123 ms with gravity alone),
    and an ISO valve with the hose's rise time relaxes at about 160 /s."""
    from scipy.optimize import brentq

    from pamjoint._numerics import layout, tableau
    from pamjoint._numerics.engine import kernels
    from pamjoint._numerics.pack import pack_one, pressure_time_constant

    a = np.asarray(tableau.A)[: tableau.N_STAGES, : tableau.N_STAGES]
    b = np.asarray(tableau.B)[: tableau.N_STAGES]

    def growth(z):  # |R(z)| - 1, R the stability function 1 + z b (I - z A)^-1 1
        ones = np.ones(len(b))
        return abs(1.0 + z * b @ np.linalg.solve(np.eye(len(b)) - z * a, ones)) - 1.0

    edge = brentq(growth, -6.0, -7.0)
    assert abs(edge + 6.39) < 0.005
    integrator = kernels(layout.PLANT_JOINT).integrator
    assert integrator.STABLE_H_RATE < abs(edge)
    joint = pj.Joint()
    window = pack_one(joint, pj.Pulse(1e5, 2e4, 0.1))[layout.P_HMAX]  # its slowest swing
    slowest = pack_one(joint, pj.Pulse(1.0, 2e4, 0.1))[layout.P_HMAX]  # gravity's alone
    assert window < 0.095 and slowest < 0.125
    assert integrator.STABLE_H_RATE * joint.time_constant > slowest
    rise = pj.pneumatics.rise_time(joint)
    c = pj.pneumatics.sonic_conductance_for_rise_time(joint, rise)
    rate = 1.0 / pressure_time_constant(joint.replace(valve="iso6358", sonic_conductance=c))
    assert 150.0 < rate < 170.0


def test_every_orbit_answers_what_the_analyses_ask():
    """A LimitCycle and both walkers' Gaits: kind, plant, and a map vector and section point
    on which one period of the map returns to the point (so an analysis needs no type)."""
    from pamjoint._numerics.pack import new_workspaces, one_period
    from pamjoint.analysis.gait import find_gait
    from pamjoint.analysis.periodic import PeriodicOrbit
    from pamjoint.model.walkers import PneumaticWalker, SimplestWalker

    orbits = [
        pj.find_limit_cycle(pj.Pulse(1.5e5, 0.4e5, 0.1)),
        find_gait(SimplestWalker(slope=0.004)),
        find_gait(PneumaticWalker()),
    ]
    for orbit in orbits:
        assert isinstance(orbit, PeriodicOrbit)
        assert orbit.kind in ("joint", "walker")
        assert orbit.plant is (orbit.joint if orbit.kind == "joint" else orbit.walker)
        par, y = orbit.map_vector(1e-10), orbit.section_point(1e-10)
        st, y1, *_ = one_period(new_workspaces(), y.size, par, y, base_size(par))
        assert st == 0
        np.testing.assert_allclose(y1, y, rtol=1e-7, atol=1e-9)
