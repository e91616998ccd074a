"""Walkers against Garcia et al.'s published gait and the independent scipy models of
tests/reference/walkers.py (equations derived by sympy, impact from the contact
constraint)."""

import json
import math
import warnings

import numpy as np
import pytest
from click.testing import CliRunner

import pamjoint as pj
from pamjoint.analysis.gait import find_gait, find_period_two, simulate_walk
from pamjoint.cli import main
from pamjoint.model.walkers import LEVEL_GROUND_PULSE, PneumaticWalker, SimplestWalker, WalkerFell

from .conftest import some_slow
from .reference.joint_model import LimitReached
from .reference.walkers import (
    CompassModel,
    reference_compass_gait,
    reference_simplest_gait,
    simplest_step,
)

# Garcia, Chatterjee, Ruina & Coleman (1998), gamma = 0.009
GARCIA_STABLE = (0.200310900, -0.199832473)
GARCIA_UNSTABLE_THETA = 0.193937370


def test_garcia_published_gait():
    g = find_gait(SimplestWalker(0.009))
    assert abs(g.state[0] - GARCIA_STABLE[0]) < 1e-8
    assert abs(g.state[2] - GARCIA_STABLE[1]) < 1e-8
    assert g.stable and np.all(np.abs(g.multipliers.imag) > 0.1)  # a complex pair
    assert abs(np.abs(g.multipliers[0]) - 0.59) < 0.01


@pytest.mark.parametrize("slope", [0.001, 0.004, 0.009, 0.012, 0.0145])
def test_simplest_walker_against_the_reference(slope, report):
    g = find_gait(SimplestWalker(slope))
    y, eig, period = reference_simplest_gait(slope, g.state[[0, 2]])
    report(
        f"simplest walker, slope {slope}: theta* {g.state[0]:.9f} (ref diff "
        f"{abs(g.state[0] - y[0]):.1e}), |lambda| {g.multiplier_modulus:.6f} (ref "
        f"{np.abs(eig).max():.6f})"
    )
    assert np.abs(g.state[[0, 2]] - y).max() < 1e-9
    assert abs(g.step_period - period) < 1e-8
    _same_multipliers(g.multipliers, eig, 1e-6)


def _same_multipliers(a, b, atol):
    """Each of a has one of b within atol (conjugate pairs in any order)."""
    b = list(b)
    for z in a:
        k = int(np.argmin([abs(z - x) for x in b]))
        assert abs(z - b[k]) < atol, (a, b)
        b.pop(k)


def test_the_unstable_short_period_gait():
    g = find_gait(SimplestWalker(0.009), guess=(0.1939, -0.2039), swing_budget=0)
    assert abs(g.state[0] - GARCIA_UNSTABLE_THETA) < 1e-8
    assert g.status == "unstable" and abs(g.multiplier_modulus - 4.0) < 0.01
    y, eig, _ = reference_simplest_gait(0.009, g.state[[0, 2]])
    assert np.abs(g.state[[0, 2]] - y).max() < 1e-9
    assert abs(np.abs(eig).max() - g.multiplier_modulus) < 1e-5


def _largest_multiplier(slope, guess):
    g = find_gait(SimplestWalker(slope), guess=guess, swing_budget=0)
    return g.multiplier_modulus


def test_period_doubling_located_and_the_period_two_gait(report):
    guess = find_gait(SimplestWalker(0.014)).state[[0, 2]]  # follow this branch
    lo, hi = 0.014, 0.017
    assert _largest_multiplier(lo, guess) < 1.0 < _largest_multiplier(hi, guess)
    while hi - lo > 2e-5:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _largest_multiplier(mid, guess) < 1.0 else (lo, mid)
    slope = 0.5 * (lo + hi)
    report(f"simplest walker: period doubling at slope {slope:.5f}")
    # the reference on both sides, 1e-4 away: stable below, unstable above
    for s, stable in ((slope - 1e-4, True), (slope + 1e-4, False)):
        g = find_gait(SimplestWalker(s), guess=guess, swing_budget=0)
        _, eig, _ = reference_simplest_gait(s, g.state[[0, 2]])
        assert (np.abs(eig).max() < 1.0) == stable
        assert np.min(eig.real) < -0.9  # the multiplier crosses -1: a flip
    # beyond it, the period-two gait: two alternating steps that the reference repeats
    beyond = slope + 1e-3
    g1 = find_gait(SimplestWalker(beyond))
    start = g1.state.copy()
    start[2] *= 1.001
    start[3] = (1 - math.cos(2 * start[0])) * start[2]
    walk = simulate_walk(SimplestWalker(beyond), 300, state=start)
    p2 = find_period_two(SimplestWalker(beyond), guess=walk.strike_states[-1][[0, 2]])
    a, b = p2.states
    assert abs(a[0] - b[0]) > 1e-3 and p2.stable
    again = simplest_step(simplest_step(a, beyond), beyond)
    assert np.abs(again - a).max() < 1e-9
    assert np.abs(simplest_step(a, beyond) - b).max() < 1e-9


# --- the pneumatic walker ---------------------------------------------------------------
@pytest.fixture(scope="module")
def level():
    return find_gait(PneumaticWalker())


def _y(g):
    return g.state[[0, 2, 3, 4, 5]]


@pytest.mark.parametrize(
    "setting",
    some_slow(
        [(2e5, 1e5, 0.1), (1e5, 1e5, 0.05), (2e5, 0.5e5, 0.2), (1e5, 2e5, 0.05)], keep=(0, 2)
    ),
)
def test_pneumatic_walker_against_the_reference(setting, report):
    walker, pulse = PneumaticWalker(), pj.Pulse(*setting)
    g = find_gait(walker, pulse)
    y, eig, d = reference_compass_gait(walker, pulse, _y(g))
    scale = np.array([1, 1, 1, walker.joint.p_max, walker.joint.p_max])
    report(
        f"pneumatic walker at {setting}: speed {g.speed:.4f} m/s, "
        f"|lambda| {g.multiplier_modulus:.4f}, "
        f"state diff {np.abs((_y(g) - y) / scale).max():.1e}"
    )
    assert np.abs((_y(g) - y) / scale).max() < 1e-9
    _same_multipliers(g.multipliers, eig, 1e-6)
    assert abs(g.step_period - d["period"]) < 1e-9
    for mine, ref in (
        (g.muscle_work, d["work"]),
        (g.impact_loss, d["impact"]),
        (g.damping_loss, d["damping"]),
        (g.air_mass_high, d["air"]),
    ):
        assert abs(mine - ref) < 1e-8 * abs(ref)


def test_level_ground_gait_is_stable_and_documented(level):
    assert level.walker.slope == 0.0 and level.stable and level.status == "ok"
    assert level.pulse == LEVEL_GROUND_PULSE
    assert level.speed > 0.1 and level.step_length > 0.05
    assert 0.0 < level.cost_of_transport < 1.0
    assert level.air["air_mg_per_step"] > 0.0


@pytest.mark.parametrize("slope", [0.0, 0.02])
def test_energy_balance_per_step(slope):
    """Muscle work + gravity's = impact losses + damping, at the gait, to 1e-8."""
    walker = PneumaticWalker(slope=slope)
    g = find_gait(walker)
    gravity = walker.total_mass * walker.gravity * g.step_length * math.sin(slope)
    supplied = g.muscle_work + gravity
    lost = g.impact_loss + g.damping_loss
    assert abs(supplied - lost) < 1e-8 * abs(supplied)


def test_five_hundred_steps_from_a_perturbed_start(level):
    start = level.state.copy()
    start[2] *= 1.05  # 5 % faster stance leg
    start[4] *= 1.05
    walk = simulate_walk(level.walker, 500, state=start)
    assert walk.steps == 500 and not walk.fell
    np.testing.assert_allclose(walk.strike_states[-1], level.state, rtol=1e-6, atol=1e-9)
    # the strike times follow the gait's step period at the end
    assert abs(np.diff(walk.strike_times)[-1] - level.step_period) < 1e-8


def test_per_step_control_of_the_walker(level):
    """The closed loop predicted from the step map's sensitivities is what a simulated
    walk shows; the best gain recovers from a push faster than the open loop; the paper's
    eq. (16) gain is reported as unstable for this five-dimensional map."""
    walker = level.walker
    with pytest.warns(pj.LoopStabilityWarning):
        level.controller(gain=level.deadbeat_gain)
    assert np.abs(level.closed_loop_multipliers(level.deadbeat_gain)).max() > 1.0
    best = level.best_gain()
    rho = float(np.abs(level.closed_loop_multipliers(best)).max())
    assert rho < level.multiplier_modulus
    push = [(3, 0.02)]
    free = simulate_walk(walker, 40, state=level.state, pushes=push)
    held = simulate_walk(walker, 40, state=level.state, pushes=push, controller=level.controller())
    e_free = np.abs(free.strike_states[:, 0] - level.state[0])
    e_held = np.abs(held.strike_states[:, 0] - level.state[0])
    assert e_held[20:].max() < 0.5 * e_free[20:].max()
    # the decay per step late in the walk is the predicted one
    assert e_free[35] / e_free[34] == pytest.approx(level.multiplier_modulus, rel=1e-3)
    ratio = (e_held[39] / e_held[29]) ** 0.1
    assert ratio == pytest.approx(rho, rel=0.02)


def test_map_of_speed_and_stability_on_level_ground(level):
    ds = pj.atlas(None, [0.5e5, 1e5, 1.5e5], [0.05, 0.1], walker=PneumaticWalker())
    assert dict(ds.sizes) == {"delta_p": 3, "width": 2}
    at = ds.sel(delta_p=1e5, width=0.1)
    assert float(at.speed) == pytest.approx(level.speed, rel=1e-9)
    assert bool(at.stable) and int(at.status) == 0
    sl = pj.atlas(None, None, None, walker=SimplestWalker(), axes={"slope": [0.005, 0.009, 0.017]})
    assert list(sl.stable.values) == [True, True, False]


# --- bad input --------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kw,message",
    [
        ({"leg_mass": -1.0}, "leg_mass must be >= 0 kg"),
        ({"hip_mass": -3.0}, "hip_mass must be >= 0 kg"),
        ({"leg_length": 0.0}, "leg_length must be > 0.05 m"),
        ({"leg_com": 0.7}, "leg_com must be <= leg_length"),
        ({"slope": 0.5}, "slope must be >= -0.1 rad and <= 0.1 rad"),
    ],
)
def test_bad_walkers(kw, message):
    with pytest.raises(pj.errors.ParameterError, match=message):
        PneumaticWalker(**kw)


def test_no_gait_has_a_named_reason():
    with pytest.raises(pj.errors.NoGait) as exc:
        find_gait(SimplestWalker(0.05))
    assert exc.value.status == "falls"
    # legs swinging wider than the hip's muscles allow
    short = PneumaticWalker().joint.replace(radius=0.06)
    with pytest.raises(pj.errors.NoGait) as exc:
        find_gait(PneumaticWalker(joint=short))
    assert exc.value.status == "overstretched"


def test_a_walk_that_falls_says_so(level):
    with pytest.warns(WalkerFell):
        walk = simulate_walk(level.walker, 20, state=level.state, pushes=[(2, 1.5)])
    assert walk.fell and walk.status in ("falls", "overstretched")


def _cli(*args):
    res = CliRunner().invoke(main, list(args))
    return res.exit_code, res.stdout, res.stderr


@pytest.mark.slow  # 4 s: new processes
def test_cli_walk(tmp_path):
    code, out, err = _cli(
        "walk",
        "--steps",
        "6",
        "--json",
        "--plot",
        str(tmp_path / "w.png"),
        "--animate",
        str(tmp_path / "w.gif"),
    )
    assert code == 0, err
    d = json.loads(out)
    assert d["walk"]["steps"] == 6 and d["stable"] is True
    assert (tmp_path / "w.png").stat().st_size > 0 and (tmp_path / "w.gif").stat().st_size > 0
    code, out, _ = _cli("walk", "--walker", "simplest", "--slope", "0.009")
    assert code == 0 and "0.200311" in out


@pytest.mark.parametrize(
    "args,message",
    [
        (["--walker-set", "hip_mass=-1"], "hip_mass must be >= 0 kg"),
        (["--walker-set", "knee=1"], "--walker-set takes NAME=VALUE"),
        (["--walker", "simplest", "--width", "0.1"], "the simplest walker has no pulse"),
        (["--walker", "kneed", "--passive", "--width", "0.1"], "the passive kneed walker has no"),
        (["--passive"], "--passive: the pneumatic walker walks on its hip's pulses"),
        (["--push", "x:1"], "--push STEP must be a whole number"),
        (["--animate", "w.avi"], "--animate must end in .gif or .mp4"),
    ],
)
def test_cli_walk_bad_input(args, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = _cli("walk", *args, "--steps", "2")
    assert code == 2, err
    assert message in err and err.count("\n") == 1


def test_cli_walk_no_gait():
    code, _, err = _cli("walk", "--walker", "simplest", "--slope", "0.05")
    assert code == 1 and "status falls" in err and err.count("\n") == 1


def test_reference_rejects_what_the_package_rejects():
    """The reference too finds the overstretched hip (a check of the check)."""
    short = PneumaticWalker().joint.replace(radius=0.06)
    model = CompassModel(PneumaticWalker(joint=short), LEVEL_GROUND_PULSE)
    with warnings.catch_warnings(), pytest.raises(LimitReached):
        model.step(np.array([0.15, -0.6, -0.4, 2e5, 2e5]))


@pytest.mark.slow
def test_animation_frames_and_replacing_its_own_file(tmp_path, monkeypatch):
    """A GIF at 25 frames a second of the walk's time, marked as pamjoint's (so writing it
    again needs no --overwrite), and at most MAX_FRAMES frames for a longer walk."""
    from PIL import Image

    from pamjoint import plotting

    walk = simulate_walk(SimplestWalker(0.009), 2)
    path = tmp_path / "w.gif"
    assert walk.animate(path) == path
    with Image.open(path) as im:
        assert im.n_frames == len(np.arange(0.0, walk.t[-1], 1 / 25)) and im.info["duration"] == 40
    monkeypatch.setattr(plotting.animation, "MAX_FRAMES", 12)  # where animations read it
    walk.animate(path)  # its own file: replaced
    with Image.open(path) as im:
        assert im.n_frames == 12


# --- a gait atlas in a store: read back, resumed, refused ----------------------------------
_GAIT_GRID = {"delta_p": np.linspace(4e4, 1.6e5, 12), "width": np.linspace(0.04, 0.16, 12)}


def _same(a, b):
    for name in a.data_vars:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


def test_gait_atlas_store_is_read_back_and_resumed_with_the_same_numbers(tmp_path):
    walker = PneumaticWalker()
    plain = pj.atlas(None, _GAIT_GRID["delta_p"], _GAIT_GRID["width"], walker=walker)
    path = tmp_path / "g.nc"

    def stop_after(done, total):
        if done == 70:  # past the first stretch the store keeps
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        pj.atlas(None, *_GAIT_GRID.values(), walker=walker, store=path, progress=stop_after)
    assert not path.exists() and list((tmp_path / "g.nc.partial").glob("chunk_*"))
    seen = []
    resumed = pj.atlas(
        None, *_GAIT_GRID.values(), walker=walker, store=path, progress=lambda d, t: seen.append(d)
    )
    assert seen[0] == 64 and min(seen[1:]) > 64  # the first stretch was read back
    _same(resumed, plain)
    again = pj.atlas(None, *_GAIT_GRID.values(), walker=walker, store=path)
    assert again.encoding.get("pamjoint_store") == "read"
    _same(again, resumed)
    with pytest.raises(pj.errors.ParameterError, match="already holds another atlas"):
        pj.atlas(None, _GAIT_GRID["delta_p"][:6], _GAIT_GRID["width"], walker=walker, store=path)


@pytest.mark.slow  # 5 s: a local cluster started
def test_gait_atlas_on_a_dask_cluster(tmp_path):
    """client=: the walk's stretches as Dask tasks (in worker processes: the grid travels
    pickled), each from the cold start: the same statuses as the walk and its numbers to
    the solver's tolerance; run again, read back or resumed after an interruption, the
    same dataset to the last digit; a store of the walk is not the Dask run's."""
    distributed = pytest.importorskip("distributed")
    walker = PneumaticWalker()
    plain = pj.atlas(None, *_GAIT_GRID.values(), walker=walker)
    path = tmp_path / "g.nc"

    def stop_after(done, total):
        if done >= 64:  # the first stretch is kept
            raise KeyboardInterrupt

    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        with distributed.Client(cluster) as client:
            ds = pj.atlas(None, *_GAIT_GRID.values(), walker=walker, client=client)
            with pytest.raises(KeyboardInterrupt):
                pj.atlas(
                    None, *_GAIT_GRID.values(), walker=walker, client=client, store=path,
                    progress=stop_after,
                )  # fmt: skip
            assert list((tmp_path / "g.nc.partial").glob("chunk_*"))
            resumed = pj.atlas(None, *_GAIT_GRID.values(), walker=walker, client=client, store=path)
            again = pj.atlas(None, *_GAIT_GRID.values(), walker=walker, client=client, store=path)
    assert again.encoding.get("pamjoint_store") == "read"
    _same(resumed, ds)
    _same(again, ds)
    np.testing.assert_array_equal(ds.status.values, plain.status.values)
    for name in ("speed", "step_length", "step_period", "free_air_nl_min"):
        np.testing.assert_allclose(ds[name].values, plain[name].values, rtol=1e-8, equal_nan=True)
    with pytest.raises(pj.errors.ParameterError, match="already holds another atlas"):
        pj.atlas(None, *_GAIT_GRID.values(), walker=walker, store=path)


# --- the gait atlas on the command line -----------------------------------------------------
def test_cli_gait_atlas_of_the_simplest_walker_against_the_reference(tmp_path):
    """`pamjoint atlas --walker simplest --axis slope=...`: each slope's step period and
    multiplier are the scipy reference's; the speeds in the walker's own units."""
    res = CliRunner().invoke(
        main, ["atlas", "--walker", "simplest", "--axis", "slope=0.004:0.012:3", "-o",
               str(tmp_path / "s.nc")],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "Gait atlas over slope (3)" in res.stdout and "sqrt(g l)" in res.stdout
    import xarray as xr

    with xr.open_dataset(tmp_path / "s.nc") as ds:
        assert ds.slope.attrs["units"] == "rad" and ds.speed.attrs["units"] == "sqrt(g l)"
        for slope, period, modulus in zip(
            ds.slope.values, ds.step_period.values, ds.multiplier_modulus.values, strict=True
        ):  # the reference's fsolve started from the gait's state, its residual checked
            guess = find_gait(SimplestWalker(slope)).state[[0, 2]]
            _, eig, ref_period = reference_simplest_gait(slope, guess)
            assert abs(period - ref_period) < 1e-8
            assert abs(modulus - np.abs(eig).max()) < 1e-6


def test_cli_gait_atlas_of_the_pneumatic_walker_is_the_api_s(tmp_path):
    """`pamjoint atlas --walker pneumatic`: the dataset pj.atlas gives, stored (read back by
    a rerun), its map drawn, its summary the dataset's ranges over the stable gaits."""
    dps, widths = np.linspace(4e4, 1.6e5, 4), np.linspace(0.04, 0.16, 3)
    args = ["atlas", "--walker", "pneumatic", "--delta-p", "40kPa:160kPa:4", "--width",
            "40ms:160ms:3", "-o", str(tmp_path / "g.nc")]  # fmt: skip
    res = CliRunner().invoke(main, [*args, "--plot", str(tmp_path / "g.png"), "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    api = pj.atlas(None, dps, widths, walker=PneumaticWalker())
    import xarray as xr

    with xr.open_dataset(tmp_path / "g.nc") as stored:
        _same(stored, api)
    ok = api.status.values == 0
    for name, (lo, hi) in d["ranges_of_stable_gaits"].items():
        assert (lo, hi) == (float(api[name].values[ok].min()), float(api[name].values[ok].max()))
    assert d["units"]["speed"] == "m/s" and d["fixed"] == {"p_nominal": 2e5}
    assert (tmp_path / "g.png").stat().st_size > 10_000
    again = CliRunner().invoke(main, args)
    assert again.exit_code == 0 and "read the finished atlas back" in again.stdout


@pytest.mark.parametrize(
    "args, says",
    [
        (["--walker", "simplest", "--delta-p", "1bar"], "the simplest walker has no pulse"),
        (["--walker", "simplest", "--axis", "mass=1:2:3"], "--axis mass: not a field"),
        (["--walker", "pneumatic", "--workers", "2"], "--workers: a gait atlas walks"),
        (["--walker", "pneumatic", "--plot", "x.png"], "--plot: a map of gaits"),
        (["--walker", "pneumatic", "--walker-set", "hip_mass=-3"], "hip_mass must be >= 0"),
        (["--walker-set", "slope=0.01", *["--delta-p", "1bar"]], "--walker-set needs --walker"),
        (["--delta-p", "1bar", "--width", "0.1"], "needs --p-nominal"),
    ],
)
def test_cli_gait_atlas_refuses_bad_input_in_one_line(tmp_path, args, says):
    res = CliRunner().invoke(main, ["atlas", *args])
    assert res.exit_code == 2 and says in res.stderr and len(res.stderr.splitlines()) == 1
