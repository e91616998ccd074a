"""Continuation, special points and the operating envelope, against independent
computations: the scipy models of tests/reference solved at each setting, with the
boundaries found by Brent's method on them."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import pamjoint as pj
from pamjoint.analysis.gait import find_gait
from pamjoint.errors import NoLimitCycle, ParameterError
from pamjoint.model.walkers import PneumaticWalker, SimplestWalker

from .reference.joint_model import LimitReached, reference_cycle
from .reference.walkers import reference_compass_gait, reference_simplest_gait, simplest_step

JOINT = pj.Joint.paper()
P_N, WIDTH = 1e5, 0.1


def _reference_boundary(limit, lo, hi, guess):
    """dP where the reference cycle's extent max(theta_F, -theta_min) reaches ``limit``
    (P_N = 1e5 Pa, dt = 0.1 s); a setting without a reference cycle counts as beyond."""
    g = [guess]

    def f(dp):
        try:
            r = reference_cycle(pj.Pulse(P_N, dp, WIDTH), JOINT, guess=g[0])
        except (RuntimeError, LimitReached):
            return 1.0
        g[0] = r["amplitude_rad"]
        return max(r["amplitude_rad"], -r["theta_min"]) - limit

    return brentq(f, lo, hi, xtol=1e-4, rtol=1e-13)


@pytest.fixture(scope="module")
def branch():
    return pj.continuation(pj.Pulse(P_N, 0.4e5, WIDTH), "delta_p", 2.5e5)


@pytest.fixture(scope="module")
def reference_boundaries():
    slack = _reference_boundary(JOINT.slack_angle, 1.03e5, 1.06e5, 0.5)
    run_away = _reference_boundary(JOINT.braid_angle, 1.70e5, 1.78e5, math.radians(100))
    return {"grazing": slack, "run-away": run_away}


@pytest.mark.slow  # 7 s: the scipy reference along the branch
def test_slack_onset_and_run_away_agree_with_the_reference(branch, reference_boundaries, report):
    found = {p.kind: p.value for p in branch.special_points}
    assert branch.end == "run-away"
    env = pj.envelope(WIDTH)
    for kind, ref in reference_boundaries.items():
        report(f"{kind} at P_N = 1e5 Pa: dP = {found[kind]:.6f} Pa (reference {ref:.6f})")
        assert found[kind] == pytest.approx(ref, rel=1e-6)
        assert env.delta_p_at(kind, P_N) == pytest.approx(ref, rel=1e-6)
    # the cycle at the grazing point touches U_0/r at its valley
    graze = branch.points_of("grazing")[0]
    assert -graze.cycle.theta_min == pytest.approx(JOINT.slack_angle, abs=1e-9)


def test_the_branch_agrees_with_pointwise_newton_and_never_jumps(branch):
    """Every point of a branch that passes through the slack boundary is the cycle that
    find_limit_cycle finds from a cold start there, to 1e-8 deg."""
    lam = branch.ds["delta_p"].values
    amp = branch.ds["amplitude_deg"].values
    assert np.all(np.diff(lam) > 0)  # no fold here: the parameter grows all the way
    for dp, a in zip(lam, amp, strict=True):
        c = pj.find_limit_cycle(pj.Pulse(P_N, dp, WIDTH))
        assert abs(c.amplitude_deg - a) < 1e-8
    assert branch.ds["stable"].values.all()
    assert (branch.ds["status"].values[lam > 1.05e5] == pj.status.SLACK).all()


def test_the_special_points_of_width_and_p_nominal():
    b = pj.continuation(pj.Pulse(1.5e5, 0.4e5, 0.1), "width", 0.9)
    edge = b.points_of("working-area-edge")[0]
    assert edge.value == pytest.approx(0.5 * edge.cycle.period, rel=1e-9)
    assert b.end == "pulse-too-long"  # the next peak would come before the pulse ends
    b = pj.continuation(pj.Pulse(2e5, 0.4e5, 0.1), "p_nominal", 3.4e5)
    pmax = b.points_of("p-max")[0]
    assert pmax.value == pytest.approx(JOINT.p_max - 0.4e5, rel=1e-12)


def test_a_joint_field_by_finite_differences():
    """Continuation in the damping ratio beta: each point is Newton's cycle there."""
    b = pj.continuation(pj.Pulse(1.5e5, 0.4e5, 0.1), "beta", 0.05)
    assert b.end == "reached stop" and b.ds["beta"].values[-1] == pytest.approx(0.05, rel=1e-12)
    for k in (0, len(b) // 2, len(b) - 1):
        beta = float(b.ds["beta"].values[k])
        c = pj.find_limit_cycle(pj.Pulse(1.5e5, 0.4e5, 0.1), joint=JOINT.replace(beta=beta))
        assert abs(c.amplitude_deg - float(b.ds["amplitude_deg"].values[k])) < 1e-8


# --- walkers ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def simplest_branch():
    return pj.continuation(find_gait(SimplestWalker(0.009)), "slope", 0.0175)


@pytest.mark.slow  # 6 s
def test_simplest_walker_period_doubling_to_1e_6(simplest_branch, report):
    pd = simplest_branch.points_of("period-doubling")[0]
    guess = [np.array(pd.state)]

    def f(slope):
        y, eig, _ = reference_simplest_gait(slope, guess[0])
        guess[0] = y
        return float(np.min(eig.real)) + 1.0

    ref = brentq(f, pd.value - 1e-5, pd.value + 1e-5, xtol=1e-12, rtol=1e-12)
    report(f"simplest walker: period doubling at slope {pd.value:.10f} (reference {ref:.10f})")
    assert pd.value == pytest.approx(ref, rel=1e-6)
    assert min(pd.multipliers.real) == pytest.approx(-1.0, abs=1e-7)


@pytest.mark.slow  # half a minute: with the long tests
def test_simplest_walker_period_two_branch(simplest_branch):
    b2 = simplest_branch.period_two(0.0170)
    assert b2.end == "reached stop" and b2.ds.attrs["period_multiple"] == 2
    for k in (0, len(b2) // 2, len(b2) - 1):
        slope = float(b2.ds["slope"].values[k])
        a = b2.ds["y"].values[k]
        b = simplest_step(a, slope)
        assert abs(a[0] - b[0]) > 1e-4  # two different steps
        assert np.abs(simplest_step(b, slope) - a).max() < 1e-9
    assert b2.ds["stable"].values[0]  # supercritical: the period-two gait takes over


@pytest.mark.slow
def test_pneumatic_walker_fold_uphill(report):
    """Uphill the pneumatic walker's gait ends in a fold: two gaits meet and vanish. The
    reference finds both gaits just short of it and none just past it."""
    g = find_gait(PneumaticWalker())
    b = pj.continuation(g, "slope", -0.006, max_points=300)
    fold = b.points_of("fold")[0]
    report(f"pneumatic walker: fold at slope {fold.value:.9f} rad")
    walker, pulse = g.walker, g.pulse
    i = fold.index
    before, after = b.ds["y"].values[i], b.ds["y"].values[i + 2]
    short = fold.value * (1 - 1e-3)
    found = []
    for guess in (before, after):
        y, eig, _ = reference_compass_gait(walker.replace(slope=short), pulse, guess)
        found.append((y, np.abs(eig).max()))
    assert np.abs(found[0][0] - found[1][0]).max() > 1e-4  # two gaits
    assert min(m for _, m in found) < 1.0 < max(m for _, m in found)  # stable and saddle
    with pytest.raises((RuntimeError, RuntimeWarning)):  # fsolve finds no fixed point
        reference_compass_gait(walker.replace(slope=fold.value * (1 + 1e-3)), pulse, fold.state)


# --- bad input -----------------------------------------------------------------------------
def test_bad_input_one_line_errors():
    pulse = pj.Pulse(1.5e5, 0.4e5, 0.1)
    with pytest.raises(ParameterError, match="parameter must be one of"):
        pj.continuation(pulse, "delta-p", 2e5)
    with pytest.raises(ParameterError, match="stop is outside delta_p's allowed range"):
        pj.continuation(pulse, "delta_p", -1e4)
    with pytest.raises(ParameterError, match="stop must differ"):
        pj.continuation(pulse, "delta_p", 0.4e5)
    with pytest.raises(NoLimitCycle, match="overstretched"):
        pj.continuation(pj.Pulse(1e5, 2.1e5, 0.1), "delta_p", 3e5)
    with pytest.raises(ParameterError, match="p_nominal must be a"):
        pj.envelope(0.1, p_nominal=(3e5, 1e5))


def _cli(*args):
    from click.testing import CliRunner

    from pamjoint.cli import main

    res = CliRunner().invoke(main, list(args))
    return res.exit_code, res.stdout, res.stderr


@pytest.mark.slow  # 3 s: a new process
def test_cli_continue_envelope(tmp_path):
    import json

    code, out, err = _cli(
        "continue", "--p-nominal", "1e5", "--delta-p", "4e4", "--width", "0.1",
        "--parameter", "delta_p", "--to", "2.5e5", "--json",
    )  # fmt: skip
    assert code == 0, err
    d = json.loads(out)
    assert d["end"] == "run-away"
    assert [p["kind"] for p in d["special_points"]] == ["grazing", "run-away"]
    grazing = d["special_points"][0]["value"]
    for to, unit, scale in (("2.5e5", "Pa", 1.0), ("250kPa", "kPa", 1e-3), ("2.5bar", "bar", 1e-5)):
        code, out, err = _cli(
            "continue", "--p-nominal", "1e5", "--delta-p", "4e4", "--width", "0.1",
            "--parameter", "delta_p", "--to", to,
        )  # fmt: skip
        assert code == 0, err
        row = next(line for line in out.splitlines() if "grazing at delta_p" in line).split()
        assert row[-1] == unit and float(row[-2]) == pytest.approx(grazing * scale, rel=1e-9)
    code, _, err = _cli(
        "continue", "--p-nominal", "1e5", "--delta-p", "4e4", "--width", "0.1",
        "--parameter", "nonsense", "--to", "2.5e5",
    )  # fmt: skip
    assert code == 2 and "parameter must be one of" in err
    assert len(err.strip().splitlines()) == 1
    code, out, err = _cli("envelope", "--at", "1e5", "--plot", str(tmp_path / "env.png"))
    assert code == 0, err
    assert "grazing at P_N = 100000 Pa: dP" in out and (tmp_path / "env.png").exists()
