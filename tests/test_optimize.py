"""Design by optimisation (docs/design.md): answers no worse than a dense scan of the same
problem, requirements met when checked by direct computation, the targets hit when solved
again, small KKT residuals, multipliers that predict how the optimum moves, and bad input
refused in one line."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import pamjoint as pj
from pamjoint.analysis.inverse import settings_for
from pamjoint.errors import OutcomeError

from .conftest import four_number_dmsp10

AMPLITUDE, PERIOD = 10.0, 0.8  # the designer's question: 10 deg at 0.8 s


@pytest.fixture
def run_cli():
    from types import SimpleNamespace

    from click.testing import CliRunner

    from pamjoint.cli import main

    def run(*args):
        res = CliRunner().invoke(main, list(args))
        return SimpleNamespace(returncode=res.exit_code, stdout=res.stdout, stderr=res.stderr)

    return run


@pytest.fixture(scope="module")
def real_joint():
    return four_number_dmsp10("festo-mha2")


@pytest.fixture
def real_toml(real_joint, tmp_path):
    """The real joint as a parameter file (``--params``) for the command line."""
    path = tmp_path / "dmsp10.toml"
    real_joint.to_toml(path)
    return str(path)


def _scan(joint, widths):
    """(width, cycle) along the settings with the wanted swing: settings_for at each width,
    warm-started from the last; the widths it cannot reach are left out."""
    out, guess = [], None
    for w in widths:
        try:
            c = settings_for(AMPLITUDE, PERIOD, float(w), joint=joint, guess=guess)
        except OutcomeError:
            continue
        guess = (c.pulse.p_nominal, c.pulse.delta_p)
        out.append((float(w), c))
    return out


def _free_air(c):
    return c.air["free_air_nl_min"]


def _check_targets(d):
    again = pj.find_limit_cycle(d.pulse, joint=d.joint)
    assert abs(again.amplitude_deg - AMPLITUDE) < 1e-3
    assert abs(again.period - PERIOD) < 1e-4
    return again


def _physical(c):
    return (
        c.pulse.width <= 0.5 * c.period
        and c.pulse.p_nominal + c.pulse.delta_p <= c.joint.p_max
        and not c.slack
        and c.multiplier_modulus < 1.0
    )


@pytest.fixture(scope="module")
def with_requirement(real_joint):
    return pj.design(AMPLITUDE, PERIOD, joint=real_joint, require=["multiplier<=0.83"])


@pytest.mark.slow  # 5 s: a dense scan
def test_the_question_no_worse_than_a_dense_scan(real_joint, with_requirement):
    d = with_requirement
    again = _check_targets(d)
    assert again.multiplier <= 0.83 + 1e-9  # met when computed directly
    assert _physical(again)
    scan = [
        (w, c)
        for w, c in _scan(real_joint, np.geomspace(5e-3, 0.36, 48))
        if c.multiplier <= 0.83 and _physical(c)
    ]
    best = min(_free_air(c) for _, c in scan)
    assert d.value <= 1.01 * best
    assert abs(_free_air(again) - d.value) <= 1e-6 * d.value
    assert d.kkt_residual < 1e-3
    assert "multiplier <= 0.83" in d.active
    met = next(m for m in d.requirements if m.requirement.name == "multiplier")
    assert met.active and met.multiplier < 0 and "costs" in met.price


@pytest.mark.slow  # 7 s: three designs of the real joint (a target's price: the next test)
def test_the_price_of_a_requirement_predicts_the_optimum(real_joint, with_requirement):
    """d free_air* / d bound from the KKT multiplier against designs at moved bounds."""
    met = next(m for m in with_requirement.requirements if m.requirement.name == "multiplier")
    h = 2e-3
    up, down = (
        pj.design(AMPLITUDE, PERIOD, joint=real_joint, require=[f"multiplier<={0.83 + s}"])
        for s in (h, -h)
    )
    slope = (up.value - down.value) / (2 * h)
    assert met.multiplier == pytest.approx(slope, rel=0.03)


def test_the_price_of_a_target_predicts_the_optimum():
    """Width held: the amplitude's multiplier against designs for moved amplitudes."""
    d = pj.design(AMPLITUDE, PERIOD, fixed={"width": 0.1})
    met = next(m for m in d.requirements if m.requirement.name == "amplitude_deg")
    h = 0.05
    up, down = (pj.design(AMPLITUDE + s, PERIOD, fixed={"width": 0.1}) for s in (h, -h))
    assert met.multiplier == pytest.approx((up.value - down.value) / (2 * h), rel=1e-3)
    assert d.kkt_residual < 1e-6


@pytest.mark.slow  # tens of seconds: with the long tests
def test_a_joint_field_free_no_worse_than_a_scan(real_joint):
    d = pj.design(AMPLITUDE, PERIOD, joint=real_joint, free={"radius": (0.012, 0.024)})
    again = _check_targets(d)
    assert _physical(again)
    assert 0.012 <= d.joint.radius <= 0.024 and "radius" in d.changed
    best = math.inf
    for r in np.linspace(0.012, 0.024, 4):
        joint = real_joint.replace(radius=float(r))
        for _, c in _scan(joint, np.geomspace(5e-3, 0.36, 16)):
            if _physical(c):
                best = min(best, _free_air(c))
    assert d.value <= 1.01 * best
    assert d.kkt_residual < 1e-3


@pytest.mark.slow  # tens of seconds: with the long tests
def test_a_choice_among_presets_no_worse_than_a_scan(real_joint):
    choices = {"valve": ["festo-mha2", "festo-mh1"], "radius": [0.012, 0.024]}
    d = pj.design(AMPLITUDE, PERIOD, joint=real_joint, choices=choices, workers=2)
    _check_targets(d)
    assert len(d.candidates) == 4
    assert d.value == min(c["free_air_nl_min"] for c in d.candidates)
    best = math.inf
    for valve in choices["valve"]:
        for r in choices["radius"]:
            joint = pj.Joint.preset(valve, base=real_joint).replace(radius=r)
            for _, c in _scan(joint, np.geomspace(5e-3, 0.36, 16)):
                if _physical(c):
                    best = min(best, _free_air(c))
    assert d.value <= 1.01 * best
    assert d.choice["radius"] == d.joint.radius


@pytest.mark.slow  # tens of seconds: with the long tests
def test_ranges_as_targets(real_joint):
    d = pj.design((9.5, 10.5), (0.75, 0.85), joint=real_joint)
    again = pj.find_limit_cycle(d.pulse, joint=d.joint)
    assert 9.5 - 1e-6 <= again.amplitude_deg <= 10.5 + 1e-6
    assert 0.75 - 1e-8 <= again.period <= 0.85 + 1e-8
    exact = pj.design(AMPLITUDE, PERIOD, joint=real_joint)
    assert d.value <= exact.value  # a wider target costs no more


@pytest.mark.slow  # tens of seconds: with the long tests
def test_unmet_requirement_names_the_best_reachable(real_joint, real_toml, run_cli):
    """Less air than the least there is: the best reachable is the unconstrained design."""
    least = pj.design(AMPLITUDE, PERIOD, joint=real_joint)
    r = run_cli(
        "design",
        "--amplitude",
        "10deg",
        "--period",
        "0.8s",
        "--quiet",
        "--params",
        real_toml,
        "--require",
        "free_air_nl_min<=0.001",
    )
    assert r.returncode == 1 and len(r.stderr.strip().splitlines()) == 1
    assert "free_air_nl_min <= 0.001 NL/min (requirement) cannot be met" in r.stderr
    assert f"best reachable is {least.value:.4g} NL/min" in r.stderr


@pytest.mark.parametrize(
    "args, words",
    [
        (["--require", "stiffness>=3"], "unknown figure 'stiffness'"),
        (["--free", "width=100ms:10ms"], "contradict"),
        (["--free", "colour=1:2"], "no pulse setting"),
        (["--require", "mean_first_passage>=1e6"], "needs the noise"),
        # beyond what the chain resolves: once counted as met at the cap, printed as 1e+20
        (
            ["--require", "mean_first_passage>=1e20", "--noise", "delta_p=1kPa"],
            "mean_first_passage must be >= 1 cycles and <= 1e+15 cycles, got 1e+20",
        ),
        (["--maximize", "beauty"], "unknown figure 'beauty'"),
        (["--plot", "front.png"], "--pareto"),
        (["--amplitude", "9deg:8deg"], "low end must be below"),
    ],
)
def test_bad_input_one_line_exit_2(run_cli, args, words):
    base = ["design", "--amplitude", "10deg", "--period", "0.8s", "--quiet"]
    if args[0] == "--amplitude":
        base = ["design", "--period", "0.8s", "--quiet"]
    r = run_cli(*base, *args)
    assert r.returncode == 2, r.stderr
    assert words in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert "Traceback" not in r.stderr


@pytest.mark.slow  # 13 s: every start of the scan tried before the answer
def test_no_answer_exit_1(real_toml, run_cli):
    r = run_cli(
        "design",
        "--amplitude",
        "80deg",
        "--period",
        "0.8s",
        "--quiet",
        "--width",
        "50ms",
        "--params",
        real_toml,
    )
    assert r.returncode == 1 and "envelope" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_cli_json(run_cli):
    r = run_cli("design", "--amplitude", "10deg", "--period", "800ms", "--width", "100ms", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for key in (
        "p_nominal",
        "delta_p",
        "width",
        "changed",
        "free_air_nl_min",
        "active",
        "status",
        "requirements",
        "kkt_residual",
    ):
        assert key in d
    assert d["status"] == "optimal" and d["width"] == 0.1
    assert "amplitude_deg == 10 deg" in d["active"]
    assert d["free_air_nl_min"] == pytest.approx(
        pj.find_limit_cycle(pj.Pulse(d["p_nominal"], d["delta_p"], 0.1)).air["free_air_nl_min"],
        rel=1e-9,
    )


@pytest.mark.long  # minutes: the README's check asks the question (15 kPa) in CI
def test_the_question_with_mean_first_passage(real_joint):
    """The README's question: 10 kPa of dP noise, at least 1e6 cycles between failures."""
    d = pj.design(
        AMPLITUDE,
        PERIOD,
        joint=real_joint,
        require=["mean_first_passage>=1e6"],
        noise=("delta_p", 1e4),
    )
    again = _check_targets(d)
    assert pj.mean_first_passage(again, 1e4) >= 1e6
    # the requirement is what holds the width down: a little wider is cheaper but fails it
    wider = settings_for(
        AMPLITUDE,
        PERIOD,
        1.02 * d.pulse.width,
        joint=real_joint,
        guess=(d.pulse.p_nominal, d.pulse.delta_p),
    )
    assert _free_air(wider) < d.value
    assert pj.mean_first_passage(wider, 1e4) < 1e6
    assert any("mean_first_passage" in a for a in d.active)


@pytest.mark.long  # minutes: the README's check asks the 15 kPa question in CI
def test_the_readme_question_on_a_muscle_from_its_curves():
    """The README's question on the 200 mm DMSP-10 of its curves, period free: the least
    air meets a million cycles under 10 kPa by itself (the requirement inactive, the
    target held exactly: SLSQP's loose ftol with a costly figure once left it 2e-5 deg
    off and the design unmet), under 15 kPa the requirement holds the width down."""
    joint = pj.Joint.preset("festo-dmsp-10-200", "festo-mha2")
    least = pj.design(AMPLITUDE, None, joint=joint)
    for std in (1e4, 1.5e4):
        d = pj.design(
            AMPLITUDE,
            None,
            joint=joint,
            require=["mean_first_passage>=1e6"],
            noise=("delta_p", std),
        )
        again = pj.find_limit_cycle(d.pulse, joint=joint)
        assert abs(again.amplitude_deg - AMPLITUDE) < 1e-4
        assert pj.mean_first_passage(again, std) >= 0.99e6
        active = any("mean_first_passage" in a for a in d.active)
        if std == 1e4:
            assert not active and d.value == pytest.approx(least.value, rel=1e-3)
        else:
            assert active and d.value > 1.2 * least.value
            assert d.pulse.width < 0.8 * least.pulse.width


@pytest.mark.slow
def test_pareto_front(real_joint, tmp_path):
    """The least air against a tightening bound on the multiplier, the period free (held,
    each point of the front costs minutes): the air grows as the bound tightens."""
    d = pj.design(AMPLITUDE, None, joint=real_joint, pareto="multiplier", pareto_points=3)
    air = [row["free_air_nl_min"] for row in d.front]
    bounds = [row["multiplier"] for row in d.front]
    assert len(d.front) == 3 and air == sorted(air) and bounds == sorted(bounds, reverse=True)
    assert air[0] == pytest.approx(d.value, rel=0.01)  # the loosest bound: the design itself
    for row in d.front:  # each point swings as asked, inside its bound
        pulse = pj.Pulse(row["p_nominal"], row["delta_p"], row["width"])
        cycle = pj.find_limit_cycle(pulse, joint=real_joint)
        assert abs(cycle.amplitude_deg - AMPLITUDE) < 1e-4
        assert cycle.multiplier <= row["multiplier"] + 1e-9
    d.plot_front(save=tmp_path / "front.png")
    assert (tmp_path / "front.png").stat().st_size > 10_000


@pytest.mark.slow  # tens of seconds: with the long tests
def test_choices_on_a_dask_cluster_same_answer(real_joint):
    """The choices solved in worker processes give the threads' answer, digit for digit."""
    distributed = pytest.importorskip("distributed")
    choices = {"valve": ["festo-mha2", "festo-mh1"]}
    local = pj.design(AMPLITUDE, PERIOD, joint=real_joint, choices=choices, fixed={"width": 0.1})
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        with distributed.Client(cluster) as client:
            remote = pj.design(
                AMPLITUDE,
                PERIOD,
                joint=real_joint,
                choices=choices,
                fixed={"width": 0.1},
                client=client,
            )
    assert remote.candidates == local.candidates and remote.choice == local.choice
    assert remote.value == local.value


def test_a_walker_at_a_wanted_speed(run_cli):
    """The pneumatic walker at 0.3 m/s on level ground with the least air: the gait solved
    again has the speed, the limits hold, and no setting of a coarse scan that walks at
    that speed (within 1 %) is cheaper by more than 1 %."""
    from pamjoint.analysis.gait import find_gait
    from pamjoint.model.walkers import PneumaticWalker

    d = pj.design(speed=0.3, walker=PneumaticWalker())
    g = find_gait(d.walker, d.pulse)
    assert abs(g.speed - 0.3) < 1e-6 and g.multiplier_modulus <= 1.0 + 1e-9
    assert d.pulse.width <= 0.5 * g.step_period + 1e-9
    assert d.kkt_residual < 1e-3
    compared = 0
    for pn in np.linspace(1.2e5, 2.4e5, 4):
        for dp in np.linspace(0.4e5, 1.2e5, 4):
            for w in (0.1, 0.2, 0.28):
                try:
                    s = find_gait(PneumaticWalker(), pj.Pulse(pn, dp, w))
                except OutcomeError:
                    continue
                if abs(s.speed - 0.3) < 3e-3 and w <= 0.5 * s.step_period:
                    assert d.value <= 1.01 * s.air["free_air_nl_min"]
                    compared += 1
    assert compared >= 1
    r = run_cli("design", "--walker", "pneumatic", "--speed", "0.3m/s", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["speed"] == pytest.approx(0.3, abs=1e-6)
    r = run_cli("design", "--walker", "pneumatic", "--amplitude", "10deg")
    assert r.returncode == 2 and "joint's target" in r.stderr


def test_exact_gradients_against_differences(real_joint):
    """The figures' gradients from the kernels' sensitivities (air, work: variational
    equations of the quadratures; then the complex step through the figures' formulas)
    against central differences of converged cycles: along dP at a free setting, and
    along the width on the held swing (P_N, dP solved again for 10 deg at 0.8 s), where
    the chain rule through d(P_N, dP)/d dt is in the way."""
    from types import SimpleNamespace

    from pamjoint.analysis._design_problem import exact_gradients, figures_of

    def figures(c):
        return figures_of(c, SimpleNamespace(walker=None))

    pulse = pj.Pulse(26.2e3, 22.5e3, 0.039)
    c = pj.find_limit_cycle(pulse, joint=real_joint, gradients=True)
    free = exact_gradients(c, SimpleNamespace(hold=None))["delta_p"]
    h = 5.0
    ends = [
        figures(pj.find_limit_cycle(pulse.replace(delta_p=pulse.delta_p + s * h), joint=real_joint))
        for s in (1, -1)
    ]
    held_c = settings_for(AMPLITUDE, PERIOD, 0.039, joint=real_joint)
    held_c = pj.find_limit_cycle(held_c.pulse, joint=real_joint, gradients=True)
    held = exact_gradients(held_c, SimpleNamespace(hold=(AMPLITUDE, PERIOD)))["width"]
    g = (held_c.pulse.p_nominal, held_c.pulse.delta_p)
    hw = 1e-4
    held_ends = [
        figures(settings_for(AMPLITUDE, PERIOD, 0.039 + s * hw, joint=real_joint, guess=g))
        for s in (1, -1)
    ]
    for exact, (a, b), step in ((free, ends, h), (held, held_ends, hw)):
        for name in ("free_air_nl_min", "air_mg_per_cycle", "pneumatic_power_mW", "power_mW"):
            fd = (a[name] - b[name]) / (2 * step)
            assert exact[name] == pytest.approx(fd, rel=1e-4, abs=1e-9 * abs(a[name]) / step)
    assert held["amplitude_deg"] == pytest.approx(0.0, abs=1e-9)  # held: no change
    assert held["period"] == pytest.approx(0.0, abs=1e-9)


def test_exact_gradients_give_way_to_differences_at_a_fold():
    """Where d(Theta_F, T_F)/d(P_N, dP) is singular (a fold of the held swing) the width's
    exact gradient would divide by nothing: none is given, the differences stand."""
    from types import SimpleNamespace

    from pamjoint.analysis._design_problem import exact_gradients

    c = pj.find_limit_cycle(pj.Pulse(1.5e5, 4e4, 0.1), gradients=True)
    held = SimpleNamespace(hold=(7.0, 0.8))
    assert set(exact_gradients(c, held)) == {"width"}
    for q in ("amplitude_rad", "period"):  # make the two pressure columns parallel
        c.fixed_point_sensitivity[q]["delta_p"] = c.fixed_point_sensitivity[q]["p_nominal"]
    assert exact_gradients(c, held) == {}


def _costly_memo(monkeypatch, passage, bound=None, objective="free_air_nl_min"):
    """A design's memo of costly figures over fake ones: (the memo, a cycle maker, the
    calls made as (pulse, screened)); ``passage(pulse, screened)`` gives the passage."""
    from types import SimpleNamespace

    from pamjoint.analysis import _design_search
    from pamjoint.analysis._design_problem import Requirement

    made = []

    def figures_of(cycle, problem, costly=(), screen=False):
        made.append((cycle.pulse, screen))
        return {name: passage(cycle.pulse, screen) for name in costly}

    monkeypatch.setattr(_design_search, "figures_of", figures_of)
    needs = [] if bound is None else [Requirement("mean_first_passage", ">=", bound)]
    problem = SimpleNamespace(constraints=needs, objective=objective)
    joint = pj.Joint.paper()

    def cycle(scale, joint=joint):
        return SimpleNamespace(joint=joint, pulse=pj.Pulse(7e4 * scale, 2.9e4, 0.068))

    return _design_search._Costly(problem), cycle, made


def test_a_costly_figure_is_computed_once_per_setting(monkeypatch):
    """SLSQP's line search and the answer's evaluation come back to settings within 1e-9
    of one met before: the pushes and passages there are not computed again (the README's
    question computed 63 chains for 42 settings); other settings or another joint are."""
    memo, cycle, made = _costly_memo(monkeypatch, lambda pulse, screened: float(len(made)))
    names = {"mean_first_passage"}
    first = memo.of(cycle(1.0), names)
    assert memo.of(cycle(1.0 + 1e-12), names) == first
    assert len(made) == 1
    assert memo.of(cycle(1.0 + 1e-6), names) != first
    assert memo.of(cycle(1.0, pj.Joint.paper().replace(mass=0.4)), names) != first
    assert memo.of(cycle(1.0), {"largest_push", "mean_first_passage"})[0]["largest_push"] == 4.0
    assert len(made) == 4


def test_a_required_passage_is_screened_by_a_coarse_chain_far_from_its_bound(monkeypatch):
    """A passage two orders of magnitude from the bound by the screening chain is kept (a
    requirement clearly met or failed: the README's question's first twelve settings);
    nearer, the full chain is computed, and near settings that needed it the screen is not
    tried; asked for a chain, it is given; a passage as the objective is never screened."""
    value = {1.0: 1e9, 2.0: 1e3, 3.0: 5e6}  # the passage at each P_N scale

    def passage(pulse, screened):
        return value[round(pulse.p_nominal / 7e4, 3)] * (1.5 if screened else 1.0)

    memo, cycle, made = _costly_memo(monkeypatch, passage, bound=1e6)
    names = {"mean_first_passage"}
    assert memo.of(cycle(1.0), names, None) == ({"mean_first_passage": 1.5e9}, True)
    assert memo.of(cycle(2.0), names, None) == ({"mean_first_passage": 1.5e3}, True)
    assert len(made) == 2
    assert memo.of(cycle(3.0), names, None) == ({"mean_first_passage": 5e6}, False)
    assert [s for _, s in made[2:]] == [True, False]  # screened, then the full chain
    made.clear()
    value[3.001] = 5e9  # a line search's point beside it: no screen tried there
    assert memo.of(cycle(3.001), names, None) == ({"mean_first_passage": 5e9}, False)
    assert memo.of(cycle(1.0), names, False) == ({"mean_first_passage": 1e9}, False)
    assert [s for _, s in made] == [False, False]
    memo, cycle, made = _costly_memo(monkeypatch, passage, objective="mean_first_passage")
    assert memo.of(cycle(1.0), names, None) == ({"mean_first_passage": 1e9}, False)


def test_a_passage_bound_beyond_the_chain_is_refused_in_python_too():
    """A Requirement given as an object is checked as the text is: a bound the chain cannot
    resolve (beyond 1e15 cycles) would count as met at the cap."""
    from pamjoint.analysis.design import Requirement, parse_requirement
    from pamjoint.errors import ParameterError

    with pytest.raises(ParameterError, match="<= 1e"):
        parse_requirement(Requirement("mean_first_passage", ">=", 1e16))
    assert parse_requirement(Requirement("multiplier", "<=", 0.9)).bound == 0.9
