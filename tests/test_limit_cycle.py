"""Limit cycles against an independent scipy solution and against the paper."""

import math

import numpy as np
import pytest

import pamjoint as pj
from pamjoint.errors import ConvergenceError, NoLimitCycle, ParameterError

from .conftest import CYCLE_JSON_KEYS, PAPER_PULSE, SPREAD
from .reference.joint_model import reference_cycle


@pytest.mark.parametrize("setting", SPREAD, ids=lambda s: "PN{:g}_dP{:g}_dt{:g}".format(*s))
def test_against_scipy_reference(setting, joint, report):
    """solve_ivp (DOP853, rtol 1e-12) + fsolve + finite differences vs. the kernels.

    Tolerances: amplitude 1e-4 deg, period 1e-6 s, multiplier 1e-5, power 0.1 %.
    """
    pulse = pj.Pulse(*setting)
    cyc = pj.find_limit_cycle(pulse, joint=joint)
    assert cyc.in_working_area, cyc.to_dict()
    ref = reference_cycle(pulse, joint, guess=cyc.amplitude_rad * 1.05)
    report(
        f"vs scipy at {setting}: Theta_F {cyc.amplitude_deg:.6f} deg "
        f"(dev {abs(cyc.amplitude_deg - ref['amplitude_deg']):.1e}), T_F {cyc.period:.6f} s "
        f"(dev {abs(cyc.period - ref['period']):.1e}), multiplier {cyc.multiplier:.6f} "
        f"(dev {abs(cyc.multiplier - ref['multiplier']):.1e}), Q {cyc.power_mW:.4f} mW "
        f"(rel dev {abs(cyc.power_mW / ref['power_mW'] - 1):.1e})"
    )
    assert abs(cyc.amplitude_deg - ref["amplitude_deg"]) < 1e-4
    assert abs(cyc.period - ref["period"]) < 1e-6
    assert abs(cyc.multiplier - ref["multiplier"]) < 1e-5
    assert abs(cyc.power_mW / ref["power_mW"] - 1) < 1e-3
    assert abs(cyc.dmap_dwidth - ref["dmap_dwidth"]) < 1e-5
    assert abs(cyc.p_activation - ref["p_activation"]) < 1e-3  # Pa


def test_paper_numbers(paper_cycle, joint, report):
    """The paper's numbers at P_N = 1.5e5 Pa, dP = 0.4e5 Pa, dt = 0.1 s (paper section IV)."""
    c = paper_cycle
    report(
        f"paper point: tau = {joint.time_constant:.5f} s (paper 0.043), "
        f"multiplier = {c.multiplier:.5f} "
        f"(paper 0.866), dP/d(dt) = {c.dmap_dwidth:.5f} rad/s (paper 0.256), G = "
        f"{c.deadbeat_gain:.4f} s/rad (paper -3.38), Theta_F = {c.amplitude_deg:.4f} deg, "
        f"T_F = {c.period:.5f} s, Q = {c.power_mW:.4f} mW"
    )
    assert joint.time_constant == pytest.approx(0.043, rel=0.02)
    assert c.multiplier == pytest.approx(0.866, rel=0.01)
    assert c.dmap_dwidth == pytest.approx(0.256, rel=0.015)
    assert c.deadbeat_gain == pytest.approx(-3.38, rel=0.015)
    assert abs(c.multipliers[1]) < 1e-3  # tau << T_F: the pressure multiplier is about 0
    assert c.stable and c.in_working_area and c.status == "ok"


def test_paper_map_domain_multipliers_and_power(joint, report):
    """Fig. 2(c) and (d): over the paper's map domain all multipliers lie in (0.8, 0.95),
    inside the unit circle; power is 5-50 mW where the amplitude is 8-14 deg."""
    rows = []
    guess = None
    for pn in np.linspace(1e5, 3e5, 9):
        for dp in np.linspace(1e4, 1e5, 8):
            if pn + dp > joint.p_max:
                continue
            c = pj.find_limit_cycle(pj.Pulse(pn, dp, 0.1), joint=joint, guess=guess)
            assert c.in_working_area
            rows.append((c.amplitude_deg, c.multiplier, np.abs(c.multipliers).max(), c.power_mW))
    a = np.array(rows)
    band = (a[:, 0] >= 8) & (a[:, 0] <= 14)
    report(
        f"paper map domain, dt = 0.1 s, {len(a)} settings: "
        f"multipliers {a[:, 1].min():.4f} .. {a[:, 1].max():.4f}; power "
        f"{a[:, 3].min():.3f} .. {a[:, 3].max():.3f} mW overall, "
        f"{a[band, 3].min():.3f} .. {a[band, 3].max():.3f} mW for 8-14 deg "
        f"({band.sum()} settings)"
    )
    assert np.all(a[:, 2] < 1.0)
    assert np.all((a[:, 1] > 0.8) & (a[:, 1] < 0.95))
    assert band.sum() >= 5
    assert np.all((a[band, 3] >= 5) & (a[band, 3] <= 50))


def test_energy_balance(paper_cycle):
    """Over one cycle at the fixed point the work of eq. (10) equals the damping loss."""
    c = paper_cycle
    assert c.power_mW == pytest.approx(c.dissipation_mW, rel=1e-8)
    for setting in SPREAD:
        d = pj.find_limit_cycle(pj.Pulse(*setting))
        assert d.power_mW == pytest.approx(d.dissipation_mW, rel=1e-8)


def test_fixed_point_is_a_fixed_point(paper_cycle):
    """One simulated cycle from the fixed point comes back to it."""
    c = paper_cycle
    traj = pj.simulate(PAPER_PULSE, 3.5 * c.period, theta0=c.amplitude_rad, p0=c.p_activation)
    np.testing.assert_allclose(traj.peaks, c.amplitude_rad, atol=1e-9)
    np.testing.assert_allclose(np.diff(traj.trigger_times), c.period, atol=1e-9)


def test_sensitivities_match_finite_differences(paper_cycle, joint):
    """One-step sensitivities from the variational equations vs. central differences of
    the return map, and fixed-point sensitivities vs. differences of whole solves."""
    from pamjoint._numerics import layout
    from pamjoint._numerics.pack import cycles_for, new_workspaces, pack_one

    c = paper_cycle
    work = new_workspaces()
    ws, out, y, tally, rec0 = work.ws, work.out, work.y, work.tally, work.rec0

    def theta1(pulse):
        par = pack_one(joint, pulse)
        y[:2] = c.amplitude_rad, c.p_activation
        assert (
            cycles_for(par).return_map(y, par, int(par[layout.P_NBASE]), ws, out, tally, rec0) == 0
        )
        return out[layout.O_Y]

    p = PAPER_PULSE
    for name, h, attr in (
        ("width", 1e-5, "dmap_dwidth"),
        ("p_nominal", 10.0, "dmap_dp_nominal"),
        ("delta_p", 10.0, "dmap_delta_p"),
    ):
        fd = (
            theta1(p.replace(**{name: getattr(p, name) + h}))
            - theta1(p.replace(**{name: getattr(p, name) - h}))
        ) / (2 * h)
        assert getattr(c, attr) == pytest.approx(fd, rel=1e-5, abs=1e-12), name
        a = pj.find_limit_cycle(p.replace(**{name: getattr(p, name) + h}))
        b = pj.find_limit_cycle(p.replace(**{name: getattr(p, name) - h}))
        s = c.fixed_point_sensitivity
        assert s["amplitude_rad"][name] == pytest.approx(
            (a.amplitude_rad - b.amplitude_rad) / (2 * h), rel=1e-4
        )
        assert s["period"][name] == pytest.approx((a.period - b.period) / (2 * h), rel=1e-4)


def test_result_independent_of_guess():
    """Cold start, warm start and far starts reach the same fixed point (no wrong branch)."""
    ref = pj.find_limit_cycle(PAPER_PULSE)
    for g in (0.02, 0.05, 0.3, 0.5, (0.2, 1.6e5)):
        c = pj.find_limit_cycle(PAPER_PULSE, guess=g)
        assert c.amplitude_rad == pytest.approx(ref.amplitude_rad, abs=1e-10)
        assert c.amplitude_rad > 0 and c.multiplier > 0.5


def test_swing_dies_out(joint):
    with pytest.raises(NoLimitCycle, match="no limit cycle.*swing dies out"):
        pj.find_limit_cycle(PAPER_PULSE, joint=joint.replace(beta=2.0))


def test_a_swing_too_small_to_resolve_is_named(joint):
    """docs/model.md, "Below resolution": dP = 1 Pa for 0.1 ms (a swing of about 1e-7
    deg) is within 100 x rtol of the error scales: below-resolution, never an ok cycle
    with a negative power. Just above (dP = 100 Pa) the cycle is resolved: it agrees
    with the scipy reference and its power is positive."""
    with pytest.raises(NoLimitCycle, match="too small to resolve") as exc:
        pj.find_limit_cycle(pj.Pulse(1.5e5, 1.0, 1e-4), joint=joint)
    assert exc.value.status == "below-resolution"
    pulse = pj.Pulse(1.5e5, 100.0, 0.1)
    c = pj.find_limit_cycle(pulse, joint=joint)
    ref = reference_cycle(pulse, joint, guess=c.amplitude_rad * 1.05)
    assert c.status == "ok" and c.power_mW > 0
    assert abs(c.amplitude_deg / ref["amplitude_deg"] - 1) < 1e-5
    assert abs(c.power_mW / ref["power_mW"] - 1) < 1e-3


def test_slack_muscle_is_reported(joint):
    """Beyond U_0/r a muscle goes slack: still a cycle, flagged outside the working area."""
    c = pj.find_limit_cycle(pj.Pulse(2e5, 1e5, 0.15), joint=joint)
    assert c.amplitude_rad > joint.slack_angle
    assert c.slack and not c.in_working_area and c.status == "slack-muscle"


def test_bad_inputs(joint):
    with pytest.raises(ParameterError, match="p_nominal \\+ delta_p must be <= p_max"):
        pj.find_limit_cycle(pj.Pulse(3e5, 0.8e5, 0.1))
    with pytest.raises(ParameterError, match="width must be > 0 s and <= half"):
        pj.find_limit_cycle(pj.Pulse(1.5e5, 0.4e5, 0.45))
    with pytest.raises(ParameterError, match="guess"):
        pj.find_limit_cycle(PAPER_PULSE, guess=-0.1)
    with pytest.raises(ParameterError, match="pulse must be a pamjoint.Pulse"):
        pj.find_limit_cycle((1.5e5, 4e4, 0.1))


def test_not_converged_is_an_error():
    with pytest.raises(ConvergenceError, match="Newton did not converge") as info:
        pj.find_limit_cycle(PAPER_PULSE, guess=0.5, max_iter=1, swing_budget=0)
    assert info.value.status == "not-converged"


def test_to_dict_keys(paper_cycle):
    d = paper_cycle.to_dict()
    assert set(CYCLE_JSON_KEYS) <= set(d)
    assert d["amplitude_deg"] == pytest.approx(math.degrees(d["amplitude_rad"]))


def test_a_run_from_the_cycle_stays_on_it(paper_cycle, tmp_path):
    """LimitCycle.simulate starts at the cycle's peak (theta_F, P_AM there): simulate,
    a different path through the kernels than the return map, meets a peak of Theta_F
    every T_F. LimitCycle.animate writes those periods (checking the file first)."""
    from PIL import Image

    run = paper_cycle.simulate(3)
    assert run.trigger_times.size == 4  # at 0, T_F, 2 T_F, 3 T_F
    np.testing.assert_allclose(run.peaks, paper_cycle.amplitude_rad, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.diff(run.trigger_times), paper_cycle.period, rtol=0, atol=1e-9)
    path = tmp_path / "cycle.gif"
    assert paper_cycle.animate(path, periods=1) == path
    with Image.open(path) as im:
        assert im.n_frames == len(np.arange(0.0, paper_cycle.period, 1 / 25))
    with pytest.raises(ParameterError, match="animation must end in .gif or .mp4"):
        paper_cycle.animate(tmp_path / "cycle.avi")
    with pytest.raises(ParameterError, match="periods must be > 0"):
        paper_cycle.simulate(0)
