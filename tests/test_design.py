"""Feedforward: the linear map of eqs. (11)-(12) and the exact inverse."""

import json
import math
import re

import numpy as np
import pytest
from click.testing import CliRunner

import pamjoint as pj
from pamjoint.cli import main
from pamjoint.errors import ParameterError, Unreachable

from .conftest import PAPER_PULSE, four_number_dmsp10


@pytest.fixture(scope="module")
def linmap():
    return pj.linearize(PAPER_PULSE)


def test_linear_map_is_tangent_to_the_true_cycles(linmap):
    """Eq. (11) is the tangent plane: its error against separate solves at settings
    moved by h shrinks as h^2 (a wrong gradient leaves an error linear in h), and eq. (12)
    inverts it to the settings of a nearby computed cycle to second order too."""
    errors = []
    for h in (4e3, 2e3):
        pulse = pj.Pulse(1.5e5 + h, 0.4e5 - 0.5 * h, 0.1)
        cyc = pj.find_limit_cycle(pulse)
        amp, per = linmap.predict(pulse.p_nominal, pulse.delta_p)
        errors.append((abs(amp - cyc.amplitude_deg), abs(per - cyc.period)))
        pn, dp = linmap.settings_for(cyc.amplitude_deg, cyc.period)
        errors[-1] += (abs(pn - pulse.p_nominal), abs(dp - pulse.delta_p))
    for k in range(4):  # halving h divides each error by about four
        assert 3.0 < errors[0][k] / errors[1][k] < 5.0
    assert max(errors[1][2:]) < 1e-5 * 2e3**2  # Pa: 11 Pa of 150 kPa at h = 2 kPa


def test_linear_map_gradient_against_finite_differences(linmap):
    """nabla L of eq. (11) from the variational equations vs. differences of whole solves."""
    h = 50.0
    for col, (dpn, ddp) in enumerate(((h, 0.0), (0.0, h))):
        a = pj.find_limit_cycle(pj.Pulse(1.5e5 + dpn, 0.4e5 + ddp, 0.1))
        b = pj.find_limit_cycle(pj.Pulse(1.5e5 - dpn, 0.4e5 - ddp, 0.1))
        fd = [(a.amplitude_rad - b.amplitude_rad) / (2 * h), (a.period - b.period) / (2 * h)]
        np.testing.assert_allclose(linmap.gradient[:, col], fd, rtol=1e-5)


def test_linear_map_error_over_the_atlas(linmap, report):
    """LinearMap.error is prediction minus the computed cycle wherever the atlas is ok
    (checked against separate solves of the same kernels); its size over the paper's
    domain is reported."""
    ds = pj.atlas(np.linspace(1e5, 3e5, 21), np.linspace(2e4, 1e5, 17), 0.1)
    err = linmap.error(ds)
    ok = ds.status == 0
    assert err.amplitude_error_deg.shape == ds.amplitude_deg.shape
    assert np.isnan(err.amplitude_error_deg.where(~ok)).all()
    for pn, dp in ((1e5, 9e4), (2e5, 5e4), (3e5, 2e4), (1.5e5, 4e4)):
        c = pj.find_limit_cycle(pj.Pulse(pn, dp, 0.1))
        amp, per = linmap.predict(pn, dp)
        e = err.sel(p_nominal=pn, delta_p=dp)
        assert float(e.amplitude_error_deg) == pytest.approx(amp - c.amplitude_deg, abs=1e-7)
        assert float(e.period_error) == pytest.approx(per - c.period, abs=1e-9)
    worst_amp = float(np.abs(err.amplitude_error_deg).max())
    worst_per = float(np.abs(err.period_error).max())
    good = ((np.abs(err.amplitude_error_deg) < 0.5) & (np.abs(err.period_error) < 5e-3)).sum()
    at_point = err.sel(p_nominal=1.5e5, delta_p=4e4, method="nearest")
    assert abs(float(at_point.amplitude_error_deg)) < 0.05  # tangent at (1.5e5, 4e4)
    assert 1.0 < worst_amp < 20.0 and 0.005 < worst_per < 0.2  # the plane fails far away
    report(
        f"linear map (eq. 11) at the paper's point over the map domain: worst error "
        f"{worst_amp:.2f} deg, {1e3 * worst_per:.1f} ms; within 0.5 deg and 5 ms on "
        f"{100 * float(good) / float(ok.sum()):.0f} % of the working area"
    )


def test_linear_map_error_is_second_order(linmap):
    """A tangent plane: doubling the distance from the operating point about quadruples
    the error of eq. (11)."""
    errs = []
    for f in (0.05, 0.1):
        pn, dp = 1.5e5 * (1 + f), 0.4e5 * (1 + f)
        c = pj.find_limit_cycle(pj.Pulse(pn, dp, 0.1))
        amp, per = linmap.predict(pn, dp)
        errs.append((amp - c.amplitude_deg, per - c.period))
    ratio = np.array(errs[1]) / np.array(errs[0])
    assert np.all((ratio > 3.5) & (ratio < 4.5)), ratio


@pytest.mark.parametrize(
    "target", [(5.0, 0.85), (10.0, 0.75), (15.0, 0.68), (20.0, 0.72), (7.378, 0.797), (12.0, 0.80)]
)
def test_exact_inverse(target):
    """The cycle at the returned settings has the amplitude within 1e-4 deg and the period
    within 1e-6 s, checked by solving the returned settings again (the same kernels: the
    kernels themselves are checked against the scipy model in test_engine)."""
    cyc = pj.settings_for(*target, 0.1)
    check = pj.find_limit_cycle(cyc.pulse)
    assert abs(check.amplitude_deg - target[0]) < 1e-4
    assert abs(check.period - target[1]) < 1e-6
    assert check.in_working_area


@pytest.fixture(scope="module")
def out_of_reach():
    """The refusal of 40 deg at 0.75 s (a search of about 2 s, which three tests read) and
    the calls into the kernels it took."""
    from pamjoint._numerics import tiers

    before = tiers.kernel_calls()
    with pytest.raises(Unreachable) as e:
        pj.settings_for(40.0, 0.75, 0.1)
    return e.value, tiers.kernel_calls() - before


def _names_the_nearest(refusal):
    assert "outside the working area; nearest reachable" in str(refusal)
    near = pj.find_limit_cycle(
        pj.Pulse(*refusal.settings, 0.1), guess=math.radians(refusal.nearest[0])
    )
    assert near.in_working_area
    assert near.amplitude_deg == pytest.approx(refusal.nearest[0], abs=1e-6)


@pytest.mark.parametrize("target", [(10.0, 0.5), (10.0, 1.2)])
def test_unreachable_names_nearest(target):
    with pytest.raises(Unreachable) as e:
        pj.settings_for(*target, 0.1)
    _names_the_nearest(e.value)


def test_unreachable_names_the_nearest_the_boundary_and_the_start(out_of_reach):
    refusal, _ = out_of_reach
    _names_the_nearest(refusal)
    assert re.search("where a muscle is about to go slack.*searched from", str(refusal))


def test_unreachable_without_the_nearest_is_refused_sooner_and_the_same(out_of_reach):
    """nearest=False (the design's candidates) refuses the same targets without naming a
    nearest swing, in fewer of the kernels' calls, and finds the same settings where the
    target is reachable."""
    from pamjoint._numerics import tiers

    before = tiers.kernel_calls()
    with pytest.raises(Unreachable, match="outside the working area") as e:
        pj.settings_for(40.0, 0.75, 0.1, nearest=False)
    assert e.value.nearest is None and out_of_reach[0].nearest is not None
    assert tiers.kernel_calls() - before < out_of_reach[1]
    both = [pj.settings_for(12.0, 0.8, 0.1, nearest=n) for n in (True, False)]
    assert both[0].to_dict() == both[1].to_dict()


def test_inverse_bad_input():
    with pytest.raises(ParameterError, match="period must be > 0 s and <= 1000 s, got -0.5"):
        pj.settings_for(10.0, -0.5, 0.1)
    with pytest.raises(ParameterError, match="amplitude_deg must be > 0 deg"):
        pj.settings_for(float("nan"), 0.8, 0.1)


def run(*args):
    res = CliRunner().invoke(main, list(args))
    return res.exit_code, res.stdout, res.stderr


@pytest.mark.parametrize("method", ["exact", "linear"])
def test_cli_inverse(method):
    code, out, err = run(
        "inverse",
        "--amplitude",
        "10deg",
        "--period",
        "0.75",
        "--width",
        "0.1",
        "--method",
        method,
        "--json",
    )
    assert code == 0, err
    d = json.loads(out)
    for key in (
        "p_nominal",
        "delta_p",
        "width",
        "predicted_amplitude_deg",
        "predicted_period_s",
        "achieved_amplitude_deg",
        "achieved_period_s",
    ):
        assert key in d
    check = pj.find_limit_cycle(pj.Pulse(d["p_nominal"], d["delta_p"], 0.1))
    assert d["achieved_amplitude_deg"] == pytest.approx(check.amplitude_deg, abs=1e-9)
    if method == "exact":
        assert abs(d["achieved_amplitude_deg"] - 10.0) < 1e-4
    else:  # the plane's own prediction is the target; the true cycle is close to it
        assert d["predicted_amplitude_deg"] == pytest.approx(10.0)
        assert abs(d["achieved_amplitude_deg"] - 10.0) < 0.2


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--amplitude", "10deg", "--period", "-1", "--width", "0.1"], "period must be > 0 s"),
        (
            ["--amplitude", "10deg", "--period", "0.7", "--width", "0.1", "--around", "1e5"],
            "--around takes P_N,DP",
        ),
    ],
)
def test_cli_inverse_bad_input(args, needle):
    code, out, err = run("inverse", *args)
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1


def test_cli_unreachable_target_exits_1():
    """A target out of reach is no answer (exit 1), not bad input, and names the nearest."""
    code, out, err = run("inverse", "--amplitude", "10deg", "--period", "0.5", "--width", "0.1")
    assert code == 1 and "nearest reachable" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("width", [0.01, 0.07, 0.2, 0.295])
def test_the_inverse_finds_its_own_way_on_real_parts(width):
    """DMSP-10 muscles behind an MHA2 valve: from 70 ms on the paper's point has no cycle
    there (a muscle is overstretched), so the inverse starts from a coarse map; the cycle at the
    settings it returns has the wanted swing (checked by a fresh solve from a cold start)."""
    rig = four_number_dmsp10("festo-mha2")
    if width >= 0.07:
        with pytest.raises((pj.errors.NoLimitCycle, ParameterError)):  # or dt > T/2 there
            pj.find_limit_cycle(pj.Pulse(1.5e5, 0.4e5, width), joint=rig)
    cyc = pj.settings_for(10.0, 0.8, width, joint=rig)
    check = pj.find_limit_cycle(cyc.pulse, joint=rig)
    assert abs(check.amplitude_deg - 10.0) < 1e-4 and abs(check.period - 0.8) < 1e-6
    assert check.in_working_area


def test_the_inverse_from_a_start_without_a_cycle():
    cyc = pj.settings_for(12.0, 0.8, 0.1, guess=(1e5, 2.1e5))  # overstretched there
    assert abs(pj.find_limit_cycle(cyc.pulse).amplitude_deg - 12.0) < 1e-4


@pytest.mark.slow  # 15 s: the reachable set searched from several starts
def test_the_inverse_searches_the_reachable_set_before_it_answers_unreachable():
    """docs/design.md, "The exact inverse": DMSP-10-200 muscles behind an MHA2 valve,
    10 deg at 0.27456 s with 68 ms pulses lies just past the slack-muscle edge (the cycle
    with exactly that swing is slack). The refusal names the nearest working-area cycle,
    within 0.01 deg and 0.01 ms of the request, says how far it is, and that cycle is
    checked by the independent scipy model."""
    from .reference.joint_model import reference_cycle

    rig = pj.Joint.preset("festo-dmsp-10-200", "festo-mha2")
    with pytest.raises(Unreachable, match=r"deg, [+-][\d.e+-]+ ms from the request") as e:
        pj.settings_for(10.0, 0.27456, 0.068, joint=rig)
    amplitude, period = e.value.nearest
    assert abs(amplitude - 10.0) < 0.01 and abs(period - 0.27456) < 1e-5
    assert "a muscle is about to go slack" in str(e.value)
    pulse = pj.Pulse(*e.value.settings, 0.068)
    ref = reference_cycle(pulse, rig, guess=math.radians(amplitude))
    assert abs(ref["amplitude_deg"] - amplitude) < 1e-4 and abs(ref["period"] - period) < 1e-6
    assert pj.find_limit_cycle(pulse, joint=rig).in_working_area
