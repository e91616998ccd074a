"""The compiled kneed walker (pamjoint.KneedWalker) held to the independent scipy model
(tests/reference/kneed_walker.py, sympy's Lagrangian, extended-coordinate impacts) and to
the physics: the gait, its multipliers and its knee strike; the impacts' rates; the energy
between the impacts; the impact loss of a passive gait, sin(slope) of weight times the
step, from the kernels' own quadrature."""

import math

import numpy as np
import pytest

import pamjoint as pj
from pamjoint._numerics import layout as L
from pamjoint._numerics.engine import kernels_for
from pamjoint.analysis.gait import step_motion
from pamjoint.errors import ParameterError

from .reference.kneed_walker import KneedModel


@pytest.fixture(scope="module", params=[0.0504, 0.052])
def pair(request):
    walker = pj.KneedWalker.passive(slope=request.param)
    model = KneedModel(request.param)
    y, multipliers = model.gait()
    _, step = model.step(y, details=True)
    return walker, pj.find_gait(walker), model, y, multipliers, step


def test_the_gait_is_the_reference_gait(pair, report):
    walker, gait, model, y, multipliers, step = pair
    ours = gait.state[[0, 3, 4]]
    assert np.abs(ours - y).max() < 1e-9
    assert gait.state[1] == gait.state[2] == -gait.state[0]  # the swing leg straight
    assert gait.step_period == pytest.approx(step["period"], abs=1e-9)
    assert gait.knee_strike_time == pytest.approx(step["knee_time"], abs=1e-9)
    assert 0.0 < gait.knee_strike_time < gait.step_period
    # the reference's multipliers are central differences of its map (1e-6): 1e-7 apart
    assert np.sort(np.abs(gait.multipliers)) == pytest.approx(
        np.sort(np.abs(multipliers)), abs=1e-6
    )
    assert gait.stable and gait.status == "ok"
    report(
        f"kneed walker, slope {walker.slope}: q1 {gait.state[0]:.8f} rad, step "
        f"{gait.step_length:.5f} m in {gait.step_period:.5f} s (knee at "
        f"{gait.knee_strike_time:.5f} s), speed {gait.speed:.4f} m/s, |lambda| "
        f"{gait.multiplier_modulus:.5f}; reference apart by {np.abs(ours - y).max():.1e}"
    )


def test_a_passive_gait_loses_sin_slope_of_weight_times_step_at_its_impacts(pair):
    """The kernels' impact quadrature (knee and heel strike), not the cost's definition."""
    walker, gait, *_ = pair
    lost = gait.impact_loss / (walker.total_mass * walker.gravity * gait.step_length)
    assert lost == pytest.approx(math.sin(walker.slope), rel=1e-8)
    assert gait.cost_of_transport == pytest.approx(math.sin(walker.slope), rel=1e-12)


def test_the_energy_is_kept_between_the_impacts(pair):
    walker, gait, model, *_ = pair
    par = walker.par_for(None, 1e-10)
    rows = step_motion(par, gait.state[[0, 3, 4]])
    energy = [model.s["energy"](*r[1:7], *model.par) for r in rows]
    knee = int(np.flatnonzero(rows[:, 5] != rows[:, 6])[-1])  # the row before the strike
    for phase in (energy[: knee + 1], energy[knee + 1 :]):
        assert max(phase) - min(phase) < 1e-8 * abs(energy[0])
    assert rows[knee, 0] == gait.knee_strike_time


def _kernels(walker):
    par = walker.par_for(None, 1e-10, mass_flows=True)
    return par, kernels_for(par).plants


def test_the_knee_strike_gives_the_reference_rates(pair):
    walker, gait, model, y, _, step = pair
    par, plants = _kernels(walker)
    x = np.zeros(L.NFULL)
    x[:6] = step["knee"]
    ws = np.zeros((L.NWS, L.NFULL))
    mode = plants.jump(3, x, par, 0, int(par[L.P_NBASE]), ws)
    assert mode & L.MODE_KNEE_LOCKED
    u1, u2 = model.knee_strike(step["knee"])
    assert x[3:6] == pytest.approx([u1, u2, u2], rel=1e-12, abs=1e-14)
    assert x[:3].tolist() == list(step["knee"][:3])


def test_the_heel_strike_gives_the_reference_rates_and_exchanges_the_legs(pair):
    walker, gait, model, y, _, step = pair
    par, plants = _kernels(walker)
    q1, q2, u1, u2 = step["heel"]
    x = np.zeros(L.NFULL)
    x[:6] = [q1, q2, q2, u1, u2, u2]
    plants.reset(x, par, int(par[L.P_NBASE]), 0)
    v = step["after_heel"]  # (vx, vy, old stance leg's rate, old swing leg's)
    assert x[:6] == pytest.approx([q2, q1, q1, v[3], v[2], v[2]], rel=1e-12, abs=1e-14)
    lost = x[6 + L.Q_IMPACT]
    kinetic = model.s["kinetic"]
    before = kinetic(q1, q2, q2, u1, u2, u2, *model.par)
    assert lost == pytest.approx(before - kinetic(q2, q1, q1, v[3], v[2], v[2], *model.par))


def test_the_step_maps_jacobian_is_the_maps_slope(pair):
    """The variational columns through the knee strike's saltation and the heel strike's
    Jacobian, against central differences of the compiled map itself."""
    from pamjoint._numerics import pack

    walker, gait, *_ = pair
    par = walker.par_for(None, 1e-12)
    work = pack.new_workspaces()
    y = gait.state[[0, 3, 4]].copy()
    st, _, jac, *_ = pack.one_period(work, 3, par, y, pack.integrated_size(par, 3))
    assert st == 0
    fd = np.zeros((3, 3))
    for i in range(3):
        h = 1e-6 * max(1.0, abs(y[i]))
        e = np.zeros(3)
        e[i] = h
        yp = pack.one_period(work, 3, par, y + e, pack.integrated_size(par, 0))[1]
        ym = pack.one_period(work, 3, par, y - e, pack.integrated_size(par, 0))[1]
        fd[:, i] = (yp - ym) / (2.0 * h)
    assert jac[:3, :3] == pytest.approx(fd, abs=1e-6)


@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"shank_com": 0.6}, "shank_com must be <= shank_length = 0.5 m, got 0.6 m"),
        ({"thigh_length": 0.0}, "thigh_length must be > 0.02 m"),
        ({"slope": 0.5}, "slope must be"),
        ({"hip_mass": -1.0}, "hip_mass must be"),
    ],
)
def test_bad_fields_are_refused_with_their_range(kw, needle):
    with pytest.raises(ParameterError, match=needle.replace("(", r"\(")):
        pj.KneedWalker(**kw)


def test_a_walker_that_cannot_walk_has_a_named_status():
    """Far too steep for this set: no gait, and a status that says why (not a crash)."""
    with pytest.raises(pj.errors.NoGait) as err:
        pj.find_gait(pj.KneedWalker.passive(slope=-0.05))
    assert err.value.status in {"falls", "scuffs", "knee-never-locks", "not-converged"}


# --- the phasic hip ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def phasic():
    from pamjoint.model.walkers import KNEED_PULSE

    from .reference.kneed_walker import PneumaticKneedModel

    walker = pj.KneedWalker()
    gait = pj.find_gait(walker)
    model = PneumaticKneedModel(walker, KNEED_PULSE)
    scale = np.array([1.0, 1.0, 1.0, 1e5, 1e5])
    y, multipliers = model.gait(gait.state[[0, 3, 4, 6, 7]] * (1.0 + 1e-3))
    _, step = model.step(y, details=True)
    return walker, gait, y, multipliers, step, scale


def test_the_phasic_gait_on_level_ground_is_the_reference_gait(phasic, report):
    walker, gait, y, multipliers, step, scale = phasic
    ours = gait.state[[0, 3, 4, 6, 7]]
    assert np.abs((ours - y) / scale).max() < 1e-9
    assert gait.step_period == pytest.approx(step["period"], abs=1e-9)
    assert gait.knee_strike_time == pytest.approx(step["knee_time"], abs=1e-9)
    assert gait.muscle_work == pytest.approx(step["work"], rel=1e-8)
    assert gait.impact_loss == pytest.approx(step["impacts"], rel=1e-8)
    assert gait.air_mass_high == pytest.approx(step["air"], rel=1e-8)
    assert np.sort(np.abs(gait.multipliers)) == pytest.approx(
        np.sort(np.abs(multipliers)), abs=1e-6
    )
    assert gait.stable and gait.speed > 0.0 and walker.slope == 0.0
    report(
        f"kneed walker, phasic hip on level ground ({gait.pulse}): step {gait.step_length:.4f}"
        f" m in {gait.step_period:.4f} s, speed {gait.speed:.4f} m/s, |lambda| "
        f"{gait.multiplier_modulus:.4f}, cost of transport {gait.cost_of_transport:.4f} "
        f"(supply {gait.supply_cost_of_transport:.3f}); reference apart by "
        f"{np.abs((ours - y) / scale).max():.1e}"
    )


def test_the_muscles_work_is_what_the_impacts_take(phasic):
    """On level ground with no damping all the muscles' net work is lost at the impacts;
    and the air pays for it: the muscles' work is below the air's exergy."""
    _, gait, *_ = phasic
    assert gait.muscle_work == pytest.approx(gait.impact_loss, rel=1e-7)
    assert 0.0 < gait.cost_of_transport < gait.supply_cost_of_transport


@pytest.mark.slow  # 5 s
def test_the_knee_is_held_straight_where_its_shank_would_swing_ahead():
    """Just after heel strike the pulse drives the thigh; the free shank would swing ahead
    of it (a hyperextension): the stop holds the knee straight, then lets it go."""
    walker = pj.KneedWalker()
    gait = pj.find_gait(walker)
    rows = step_motion(walker.par_for(gait.pulse, 1e-10), gait.state[[0, 3, 4, 6, 7]])
    bend = rows[:, 2] - rows[:, 3]  # q2 - q3: > 0 flexed, < 0 hyperextended
    assert bend.min() >= 0.0
    held = rows[(rows[:, 0] > 0.0) & (rows[:, 5] == rows[:, 6]) & (rows[:, 0] < 0.1), 0]
    assert held.size > 0  # straight for a while before it bends


@pytest.mark.slow  # 11 s: the command in a new process
def test_the_phasic_walker_from_the_command_line(tmp_path):
    import json
    import subprocess
    import sys

    res = subprocess.run(
        [sys.executable, "-m", "pamjoint", "walk", "--walker", "kneed", "--json"],
        capture_output=True, text=True, cwd=tmp_path, timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    d = json.loads(res.stdout)
    for key in ("speed", "step_length", "cost_of_transport", "knee_strike_time"):
        assert d[key] > 0.0
    assert d["hip"] == "phasic" and d["supply_cost_of_transport"] > d["cost_of_transport"]


@pytest.mark.slow
def test_the_passive_gait_ends_in_a_fold_the_reference_confirms(report):
    """Down the slope the stable gait ends in a fold (continuation); the reference walks
    just above it, from the compiled gait there, and finds no gait just below."""
    from .reference.kneed_walker import WalkerFell

    branch = pj.continuation(pj.find_gait(pj.KneedWalker.passive()), "slope", stop=0.0)
    (fold,) = branch.points_of("fold")
    assert 0.02 < fold.value < 0.045 and not branch.points_of("period-doubling")
    above = fold.value + 1e-3
    gait = pj.find_gait(pj.KneedWalker.passive(slope=above))
    y, _ = KneedModel(above).gait(guess=tuple(gait.state[[0, 3, 4]]))
    assert np.abs(gait.state[[0, 3, 4]] - y).max() < 1e-8
    below = fold.value - 1e-3
    with pytest.raises(pj.errors.NoGait):
        pj.find_gait(pj.KneedWalker.passive(slope=below), guess=gait.state[[0, 3, 4]])
    with pytest.raises(WalkerFell):
        KneedModel(below).gait(guess=tuple(gait.state[[0, 3, 4]]))
    report(f"kneed walker, passive: fold at slope {fold.value:.4f} rad (no gait below)")


@pytest.mark.slow
def test_a_rough_slope_takes_the_passive_walker_many_steps_to_fell():
    """Noise on each step's slope (Byl and Tedrake's chain): the kneed walker's own vector
    on each noisy slope (the chain once packed Garcia's walker for any passive one: every
    step fell, a passage of 1)."""
    gait = pj.find_gait(pj.KneedWalker.passive())
    steps = pj.mean_first_passage(gait, 0.01, bins=200)
    assert 10.0 < steps < 1e6


@pytest.mark.slow  # 14 s: a gait atlas written, read back and resumed
def test_a_gait_atlas_of_the_kneed_walker_is_stored_and_read_back(tmp_path):
    from pamjoint.model.walkers import KNEED_PULSE

    walker = pj.KneedWalker()
    dps = KNEED_PULSE.delta_p * np.array([0.9, 1.1])
    widths = KNEED_PULSE.width * np.array([0.9, 1.1])
    store = tmp_path / "kneed.nc"
    ds = pj.atlas(None, dps, widths, walker=walker, store=str(store))
    assert (ds.status.values == 0).all() and (ds.speed.values > 0).all()
    again = pj.atlas(None, dps, widths, walker=walker, store=str(store))
    assert np.array_equal(again.speed.values, ds.speed.values)
    assert ds.attrs["walker_walker"] == "kneed" and ds.attrs["walker_hip"] == "phasic"
    gait = pj.find_gait(walker, pj.Pulse(KNEED_PULSE.p_nominal, dps[0], widths[1]))
    assert ds.speed.sel(delta_p=dps[0], width=widths[1]).item() == pytest.approx(
        gait.speed, rel=1e-8
    )


@pytest.mark.slow  # 11 s: an atlas in a new process
def test_an_atlas_over_the_slope_from_the_command_line(tmp_path):
    import subprocess
    import sys

    import xarray as xr

    res = subprocess.run(
        [sys.executable, "-m", "pamjoint", "atlas", "--walker", "kneed", "--axis",
         "slope=0:0.02:3", "-o", "slopes.nc", "--quiet"],
        capture_output=True, text=True, cwd=tmp_path, timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    with xr.open_dataset(tmp_path / "slopes.nc") as ds:
        assert ds.slope.attrs["units"] == "rad" and ds.sizes["slope"] == 3
        assert (ds.status.values == 0).all()
