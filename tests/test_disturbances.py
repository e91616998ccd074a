"""The largest push, the basin, the gait sensitivity norm and the mean first passage time,
checked by direct simulation and by Monte Carlo on the map."""

import math
import warnings

import numpy as np
import pytest

import pamjoint as pj
from pamjoint.analysis import robustness as R
from pamjoint.errors import ParameterError

PULSE = pj.Pulse(1.5e5, 0.4e5, 0.1)
# the README's design question: its parts and its answer with the passage required
DESIGN_PARTS = ("festo-dmsp-10-200", "festo-mha2")
DESIGN_ANSWER = (69923.9, 28933.4, 0.0680499)


@pytest.fixture(scope="module")
def cycle():
    return pj.find_limit_cycle(PULSE)


@pytest.fixture(scope="module")
def push(cycle):
    return pj.largest_push(cycle)


def _run(cycle, t0, dw, cycles=200):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", pj.SimulationStopped)
        return pj.simulate(
            PULSE,
            t0 + cycles * cycle.period,
            theta0=cycle.amplitude_rad,
            p0=cycle.p_activation,
            disturbances=[pj.Impulse(t0, -dw)],
            max_samples=1000,
        )


def test_largest_push_by_direct_simulation(cycle, push, report):
    """A push 1 % smaller comes back to the cycle; 1 % larger overstretches a muscle."""
    report(
        f"largest push at the paper's point: {push.delta_omega:.4f} rad/s, "
        f"{push.cycles_to_recover} cycles to recover, a larger one ends {push.fate_beyond}"
    )
    small = _run(cycle, push.push_time, 0.99 * push.delta_omega)
    assert small.status == "ok"
    assert abs(small.peaks[-1] - cycle.amplitude_rad) < 1e-6
    large = _run(cycle, push.push_time, 1.01 * push.delta_omega)
    assert large.status == push.fate_beyond == "overstretched"
    # the push lands where theta crosses zero going down, and stops the swing there
    at = pj.simulate(PULSE, push.push_time, theta0=cycle.amplitude_rad, p0=cycle.p_activation)
    assert abs(at.theta[-1]) < 1e-9 and at.omega[-1] < 0
    assert push.stopping_push == pytest.approx(-at.omega[-1], rel=1e-9)
    assert all(v is not None for v in push.recovery.values())


def test_basin(cycle):
    ds = pj.basin(cycle, n=8)
    assert set(ds["fate"].dims) == {"theta", "p_activation"}
    fates = ds.attrs["fates"].split(",")
    assert 0.0 < ds.attrs["area_fraction"] <= 1.0
    # the cell nearest the cycle returns to it, and each cell's fate is the map's own
    i = int(np.argmin(abs(ds.theta.values - cycle.amplitude_rad)))
    assert fates[int(ds["fate"].values[i, 4])] == "cycle"
    model = R._map_of(cycle, None)
    for k in (0, 3, 7):
        y = np.array([ds.theta.values[k], ds.p_activation.values[2]])
        assert fates[int(ds["fate"].values[k, 2])] == model.fate(y, ball=1e-3)[0]


def test_gait_sensitivity_norm_by_simulation(cycle):
    """One pulse 1 ms too long: the squared peak and period deviations that follow, summed,
    are the squared norm (times 1 ms squared)."""
    e = 1e-3

    class Once:
        def __init__(self):
            self.n = 0

        def on_peak(self, theta):
            self.n += 1
            return PULSE.width + (e if self.n == 1 else 0.0)

    kw = {"theta0": cycle.amplitude_rad, "p0": cycle.p_activation}
    run = pj.simulate(PULSE, 150 * cycle.period, controller=Once(), **kw)
    g_theta = run.peaks[1:] - cycle.amplitude_rad
    g_period = np.diff(run.trigger_times) - cycle.period
    total = math.sqrt(np.sum(g_theta**2) + np.sum(g_period**2)) / e
    assert total == pytest.approx(pj.gait_sensitivity_norm(cycle), rel=2e-2)


def _indicator_norm(model, first_par, e, steps=300):
    """The indicators' deviations after one cycle with ``first_par`` (the disturbance e),
    iterating the map: sqrt(sum of squares) / e."""
    from pamjoint._numerics import layout as L
    from pamjoint._numerics.pack import one_period

    y, total, par = model.y.copy(), 0.0, first_par
    period0 = one_period(model.work, model.m, model.par, model.y, int(model.par[L.P_NBASE]))[4]
    for _ in range(steps):
        st, y, _, _, period, _ = one_period(model.work, model.m, par, y, int(par[L.P_NBASE]))
        assert st == 0
        par = model.par
        if model.cycle.kind == "joint":
            first = y[0] - model.y[0]
        else:  # the step length
            leg = model.cycle.plant.leg_length
            first = 2.0 * leg * (math.sin(y[0]) - math.sin(model.y[0]))
        total += first**2 + (period - period0) ** 2
    return math.sqrt(total) / e


def test_gait_sensitivity_norm_of_other_disturbances(cycle):
    """A slope 1e-4 rad steeper for one step of Garcia's walker, a pulse 100 Pa higher
    once for the joint: the norm against the map iterated."""
    from pamjoint.analysis.gait import find_gait
    from pamjoint.model.walkers import SimplestWalker

    g = find_gait(SimplestWalker(0.009))
    model = R._map_of(g, None)
    e = 1e-4
    sim = _indicator_norm(model, R._noisy_par(model, "slope", 0.009 + e), e)
    assert pj.gait_sensitivity_norm(g) == pytest.approx(sim, rel=2e-3)  # 1e-3 seen
    model = R._map_of(cycle, None)
    e = 100.0
    sim = _indicator_norm(model, R._noisy_par(model, "delta_p", PULSE.delta_p + e), e)
    assert pj.gait_sensitivity_norm(cycle, disturbance="delta_p") == pytest.approx(sim, rel=2e-3)
    with pytest.raises(ParameterError, match="disturbance must be one of slope, got 'width'"):
        pj.gait_sensitivity_norm(g, disturbance="width")


def _monte_carlo_passage(model, noisy_par, seed, runs=400):
    """The mean number of cycles (steps) before failure of ``runs`` noisy runs of the map,
    each cycle's parameters ``noisy_par(z)`` with z standard normal."""
    rng = np.random.default_rng(seed)
    lengths = []
    for _ in range(runs):
        y = model.y.copy()
        for k in range(1, 100000):  # noqa: B007 (k counts the cycles survived)
            st, y = model.step(y, noisy_par(rng.standard_normal()))
            if st != 0:
                break
        lengths.append(k)
    return float(np.mean(lengths))


@pytest.mark.slow
def test_mean_first_passage_by_monte_carlo():
    """Near the run-away, with noisy dP: the chain's mean first passage against the mean
    of 400 noisy runs of the map."""
    c = pj.find_limit_cycle(pj.Pulse(1e5, 1.72e5, 0.1))
    std = 3e4
    mfpt = pj.mean_first_passage(c, std)
    assert 3.0 < mfpt < 1e4
    model = R._map_of(c, None)
    mc = _monte_carlo_passage(
        model, lambda z: R._noisy_par(model, "delta_p", c.pulse.delta_p + std * z), 7
    )
    assert mfpt == pytest.approx(mc, rel=0.12)  # 400 runs: a standard error of ~5 %


def test_walker_push_and_robustness_map():
    from pamjoint.analysis.gait import find_gait, simulate_walk
    from pamjoint.model.walkers import SimplestWalker, WalkerFell

    walker = SimplestWalker(0.009)
    g = find_gait(walker)
    p = pj.largest_push(g)
    assert p.fate_beyond == "falls"

    def walk_after(dw):  # the push on the stance leg's rate just after heel strike, the
        th, thd = g.state[0], g.state[2] - dw  # swing leg's rate as the strike leaves it
        state = [th, 2.0 * th, thd, (1.0 - math.cos(2.0 * th)) * thd]  # (Garcia et al.)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", WalkerFell)
            return simulate_walk(walker, 200, state=state)

    # every push up to the largest comes back (a coarse first scan once stepped over the
    # falls between 0.0070 and 0.0092 rad/s and reported 0.0114); 1 % more falls
    for frac in np.linspace(0.05, 0.99, 24):
        walk = walk_after(frac * p.delta_omega)
        assert walk.status == "ok", frac
        assert np.abs(walk.strike_states[-1] - g.state).max() < 1e-6
    assert walk_after(1.01 * p.delta_omega).status == "falls"
    # the survived set beyond it is ragged, as docs/continuation.md says
    assert 0.0068 < p.delta_omega < 0.00696
    assert [walk_after(dw).status for dw in (0.0071, 0.0091, 0.0100, 0.0113, 0.0115)] == [
        "falls",
        "falls",
        "ok",
        "ok",
        "falls",
    ]
    ds = pj.robustness_map([1.5e5], [0.4e5, 0.6e5], 0.1)
    assert ds["largest_push"].shape == (1, 2) and np.isfinite(ds["largest_push"]).all()


def test_cli_robustness(tmp_path):
    import json

    from click.testing import CliRunner

    from pamjoint.cli import main

    args = ["robustness", "--p-nominal", "1.5e5", "--delta-p", "4e4", "--width", "0.1"]
    res = CliRunner().invoke(
        main, [*args, "--json", "--basin", str(tmp_path / "b.png"), "--basin-cells", "6"]
    )
    assert res.exit_code == 0, res.stderr
    d = json.loads(res.stdout)
    assert d["delta_omega"] > 0 and d["fate_beyond"] == "overstretched"
    assert 0 < d["basin_area_fraction"] <= 1 and (tmp_path / "b.png").exists()
    res = CliRunner().invoke(main, [*args[:-1], "-1"])
    assert res.exit_code == 2 and len(res.stderr.strip().splitlines()) == 1
    res = CliRunner().invoke(main, [*args, "--noise", "-3"])  # named as the user typed it
    assert res.exit_code == 2 and "noise must be > 0 Pa" in res.stderr


def test_walker_mean_first_passage_by_monte_carlo():
    """Garcia's walker on rough ground (slope noise per step): the chain on the mesh of
    visited states against the mean of 400 noisy walks."""
    from pamjoint.analysis.gait import find_gait
    from pamjoint.model.walkers import SimplestWalker

    g = find_gait(SimplestWalker(0.009))
    std = 0.002
    mfpt = pj.mean_first_passage(g, std)  # a walker's noise: the slope by default
    model = R._map_of(g, None)
    mc = _monte_carlo_passage(model, lambda z: R._noisy_par(model, "slope", 0.009 + std * z), 11)
    assert mfpt == pytest.approx(mc, rel=0.25)  # the mesh's discretisation


@pytest.mark.parametrize("scan", [0, 1, 2.5, True])
def test_largest_push_scan_is_checked(cycle, scan):
    with pytest.raises(ParameterError, match="scan must be an integer from 2 to 10000"):
        pj.largest_push(cycle, scan=scan)


def test_absorption_time_keeps_its_accuracy_when_failure_is_rare():
    """A ring of n states, each moving to the next, the last absorbed with chance eps and
    back to the first otherwise: n/eps steps exactly (n a lap, 1/eps laps). The plain
    solve of (I - Q) m = 1 loses every digit once eps nears the round-off of 1; state
    reduction keeps them. A random chain agrees with the plain solve where both hold."""
    from pamjoint.analysis._markov import absorption_time

    n = 50
    for eps in (1e-3, 1e-12, 1e-20):
        q = np.zeros((n, n))
        q[np.arange(n - 1), np.arange(1, n)] = 1.0
        q[n - 1, 0] = 1.0 - eps
        absorbed = np.zeros(n)
        absorbed[n - 1] = eps
        assert absorption_time(q, absorbed, 0) == pytest.approx(n / eps, rel=1e-12)
    rng = np.random.default_rng(3)
    q = rng.random((80, 80)) * (rng.random((80, 80)) < 0.2) + np.eye(80) * 0.01
    absorbed = rng.random(80) * (rng.random(80) < 0.3)
    total = q.sum(1) + absorbed
    q, absorbed = q / total[:, None], absorbed / total
    plain = np.linalg.solve(np.eye(80) - q, np.ones(80))
    for start in (0, 41, 79):
        assert absorption_time(q, absorbed, start) == pytest.approx(plain[start], rel=1e-12)
    assert absorption_time(np.eye(3), np.zeros(3), 1) == math.inf  # never absorbed


@pytest.mark.slow
def test_mean_first_passage_where_failure_is_rare():
    """At the paper's point with 100 kPa of dP noise a failure is a ~1e-15 event per
    cycle (the plain solve gave 5.74e14 or 5.8e14 depending on the BLAS): the answer
    holds to a few % when the chain's cells are doubled; at 50 kPa it is finite (the
    plain solve gave -1e16)."""
    c = pj.find_limit_cycle(PULSE)
    m = pj.mean_first_passage(c, 1e5)
    assert 1e13 < m < 1e16
    assert pj.mean_first_passage(c, 1e5, bins=1200) == pytest.approx(m, rel=0.05)
    assert 1e40 < pj.mean_first_passage(c, 5e4) < math.inf


def _exact_and_interpolated(compute, maps, edges):
    """cell_images with every image computed, and as it runs: (both answers, the exact
    computations the second made)."""
    from pamjoint.analysis import _markov

    made = []

    def counted(pairs):
        made.extend(pairs)
        return compute(pairs)

    every, _markov.EXACT_EVERY = _markov.EXACT_EVERY, 1
    try:
        exact = _markov.cell_images(compute, maps, edges)
    finally:
        _markov.EXACT_EVERY = every
    return exact, _markov.cell_images(counted, maps, edges), made


def test_cell_images_interpolate_only_where_no_image_changes_its_cell():
    """Smooth maps, one with a kink, one failing above a point, one dipping out of the
    interval between two exact nodes: the interpolated images fall into the cells the
    exact ones do, the failures are the same, the cells next to the kink and the failure
    are computed exactly, and well under half the images are."""
    n = 600
    edges = np.linspace(0.0, 1.0, n + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    kink, fails = 0.4004, 0.7

    def image(k, x):
        if k == 3:  # dips out of the interval for three cells, between two exact nodes
            return 1.5 * (x - 182.5 / 600) ** 2 - 1e-5
        y = 0.5 + 0.3 * math.sin(3.0 * x + k) * (1.0 + 0.1 * k)
        return y + (0.05 * (x - kink) if k == 1 and x > kink else 0.0)

    def compute(pairs):
        out = []
        for k, i in pairs:
            y = image(k, centres[i])
            out.append((not (k == 2 and centres[i] > fails) and 0.0 < y < 1.0, y))
        return out

    (inside0, y0), (inside, y), made = _exact_and_interpolated(compute, 4, edges)
    assert not inside0[3].all()  # the dip is there
    assert np.array_equal(inside, inside0)
    assert np.array_equal((y0[inside] * n).astype(int), (y[inside] * n).astype(int))
    assert np.max(np.abs(y - y0)[inside]) < 1e-7
    assert len(made) < 0.45 * 4 * n
    computed = {(k, i) for k, i in made}
    near_kink = [i for i in range(n) if abs(centres[i] - kink) < 2e-3]
    assert all((1, i) in computed for i in near_kink)
    near_failure = [i for i in range(n) if abs(centres[i] - fails) < 2e-3]
    assert all((2, i) in computed for i in near_failure)


@pytest.mark.parametrize(
    "preset, pulse, std",
    [
        ((), PULSE, 1e5),  # the README's robustness table: failure a 1e-15 event
        pytest.param(DESIGN_PARTS, pj.Pulse(*DESIGN_ANSWER), 1.5e4, marks=pytest.mark.slow),
    ],  # the design's answer: 3 s, with the long tests
    ids=["paper-100kPa", "dmsp-design"],
)
def test_the_passage_is_the_one_of_exact_images(preset, pulse, std):
    """The chain's images, two thirds of them interpolated, give the mean first passage of
    every image computed to the last bit (the README's table and its design's answer)."""
    from pamjoint.analysis import _markov

    joint = pj.Joint.preset(*preset) if preset else pj.Joint.paper()
    c = pj.find_limit_cycle(pulse, joint=joint)
    m = pj.mean_first_passage(c, std)
    every, _markov.EXACT_EVERY = _markov.EXACT_EVERY, 1
    try:
        assert pj.mean_first_passage(c, std) == m
    finally:
        _markov.EXACT_EVERY = every


def test_nodes_clipped_alike_are_mapped_once(monkeypatch):
    """dP's noise is clipped at zero: with dP 29 kPa and 15 kPa of noise the three lowest
    of nine nodes are all dP = 0. Their maps are made once, and the chain is the one of
    every node mapped, to the last bit."""

    joint = pj.Joint.preset(*DESIGN_PARTS)
    c = pj.find_limit_cycle(pj.Pulse(*DESIGN_ANSWER), joint=joint)
    maps = []
    step = R._Model.step

    def counted(self, *args):
        maps.append(1)
        return step(self, *args)

    monkeypatch.setattr(R._Model, "step", counted)
    m = pj.mean_first_passage(c, 1.5e4, bins=80)
    once = len(maps)
    maps.clear()
    monkeypatch.setattr(R, "distinct", lambda v: (list(v), np.arange(len(v))))
    assert pj.mean_first_passage(c, 1.5e4, bins=80) == m
    assert once < len(maps) - 30  # two nodes' maps of 80 cells, most of them interpolated


@pytest.mark.slow
@pytest.mark.parametrize(
    "pulse",
    [
        (77773.3, 56132.0, 0.0335355),
        (70106.3, 100.0, 0.0679541),
        (70431.9, 32662.0, 0.0575759),
        (69928.4, 31410.5, 0.0633471),
        DESIGN_ANSWER,
        (69923.9, 28929.8, 0.0694178),
    ],
)
def test_the_design_screening_chain_is_within_an_order_of_the_full_one(pulse):
    """The design's screening chain (1/8 of the cells, the same quadrature) at settings the
    README's question meets, from 1e42 cycles to 3e5: within a factor of 10 of the full
    chain (it is kept only two orders of magnitude from a bound), or both beyond the cap."""
    from pamjoint.analysis._design_problem import PASSAGE_CAP, SCREEN_BINS, passage_log

    joint = pj.Joint.preset(*DESIGN_PARTS)
    c = pj.find_limit_cycle(pj.Pulse(*pulse), joint=joint)
    full = passage_log(pj.mean_first_passage(c, 1.5e4))
    screened = passage_log(pj.mean_first_passage(c, 1.5e4, bins=SCREEN_BINS))
    assert abs(screened - full) < 1.0 or min(screened, full) == math.log10(PASSAGE_CAP)
