"""Real pneumatics: every valve, chamber and muscle model against the independent scipy
model, the mass balance, rise times, presets from their data sheets, and the Tondu-Lopez
fit."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import pamjoint as pj
from pamjoint.analysis import pneumatics
from pamjoint.model import presets

from .conftest import four_number_dmsp10
from .reference.joint_model import JointModel, reference_cycle, reference_muscle_force

SETTINGS = [(1.5e5, 4e4, 0.1), (1e5, 3e4, 0.05), (2.5e5, 5e4, 0.15), (2e5, 8e4, 0.2)]
MODELS = {
    "iso6358 C=3.9e-10": dict(valve="iso6358", sonic_conductance=3.9e-10),
    "iso6358 C=1e-9": dict(valve="iso6358"),
    "geometric kappa=1": dict(volume_model="geometric", dead_volume=2e-6),
    "geometric kappa=1.4": dict(volume_model="geometric", polytropic_index=1.4, dead_volume=2e-6),
    "constant kappa=1.4": dict(polytropic_index=1.4),
    "tondu-lopez k=1": dict(muscle_model="tondu-lopez", end_effect=1.0),
    "tondu-lopez k=1.25": dict(muscle_model="tondu-lopez", end_effect=1.25),
    "all together": dict(
        valve="iso6358",
        volume_model="geometric",
        polytropic_index=1.4,
        muscle_model="tondu-lopez",
        end_effect=1.25,
    ),
}
# every model at one setting and every setting under two models by default; the other
# 24 pairs (0.5 s each) with the long tests
CASES = [
    pytest.param(
        (m, s),
        id=f"{m}:{s[0]:g},{s[1]:g},{s[2]:g}",
        marks=() if i % len(SETTINGS) == j else pytest.mark.slow,
    )
    for i, m in enumerate(MODELS)
    for j, s in enumerate(SETTINGS)
]


@pytest.mark.parametrize("case", CASES)
def test_cycle_agrees_with_the_reference(case, report):
    name, setting = case
    joint = pj.Joint(**MODELS[name])
    pulse = pj.Pulse(*setting)
    cyc = pj.find_limit_cycle(pulse, joint=joint)
    # central differences of 1e-4 rad and 1e-3 p_max: the ISO valve's flow law has a kink
    # (its slope jumps at x_lam), so the map is only once differentiable there, and the
    # reference's explicit integration of the fast valve leaves ~1e-3 Pa of noise in p':
    # with 1e-5 rad its d p'/d theta was off by hundreds of Pa/rad (seen: 297 and -8.9
    # against the kernels' 11.3 for two starts 1e-12 apart), 1e-5 in the multiplier
    # through the coupling J12 J21
    ref = reference_cycle(
        pulse,
        joint,
        guess=cyc.amplitude_rad,
        p_guess=cyc.p_activation,
        tol=1e-9,
        fd_step=(1e-4, 1e-3),
    )
    d_amp = abs(cyc.amplitude_deg - ref["amplitude_deg"])
    d_per = abs(cyc.period - ref["period"])
    d_mul = abs(cyc.multiplier - ref["multiplier"])
    d_air = abs(cyc.air_mass_high - ref["air_mass_high"]) / ref["air_mass_high"]
    report(
        f"{name} at {setting}: {cyc.status}, Theta_F {cyc.amplitude_deg:.6f} deg "
        f"(ref diff {d_amp:.1e}), T_F diff {d_per:.1e} s, multiplier diff {d_mul:.1e}, "
        f"air {cyc.air['air_mg_per_cycle']:.4f} mg (rel diff {d_air:.1e})"
    )
    assert d_amp < 1e-5
    assert d_per < 1e-7
    if name == "iso6358 C=1e-9":
        # the pressure settles so fast that the map's coupling J12 J21 is nil and the
        # multiplier is d theta'/d theta (to 1e-8); the reference's explicit integration
        # of that fast mode leaves ~1e-3 Pa of noise in p', which its differences would
        # divide by 2h and pass into its eigenvalues
        jac = np.array(cyc.jacobian)
        assert abs(jac[0, 1] * jac[1, 0]) < 1e-8
        d_mul = abs(cyc.multiplier - ref["jacobian"][0, 0])
    assert d_mul < 1e-5
    assert d_air < 1e-6
    assert abs(cyc.dmap_dwidth - ref["dmap_dwidth"]) < 1e-4 * abs(ref["dmap_dwidth"])
    # the mass that entered and left the pulsed muscle, as the reference integrates them
    for k in ("air_mass_in", "air_mass_out"):
        assert abs(getattr(cyc, k) - ref[k]) <= 1e-5 * ref["air_mass_in"]


@pytest.mark.parametrize("setting", SETTINGS)
def test_iso_valve_cycle_is_converged_in_the_tolerance(setting):
    """With the ISO valve's kink located, the multiplier and the width sensitivity stay put
    as the integrator's tolerance goes from 1e-10 to 1e-13."""
    joint, pulse = pj.Joint(valve="iso6358"), pj.Pulse(*setting)
    a = pj.find_limit_cycle(pulse, joint=joint)
    b = pj.find_limit_cycle(pulse, joint=joint, rtol=1e-13)
    assert abs(a.multiplier - b.multiplier) < 1e-8
    assert abs(a.amplitude_deg - b.amplitude_deg) < 1e-7
    assert abs(a.dmap_dwidth - b.dmap_dwidth) < 1e-7 * abs(b.dmap_dwidth)


@pytest.mark.parametrize(
    "name", ["iso6358 C=1e-9", "geometric kappa=1", "constant kappa=1.4", "tondu-lopez k=1.25"]
)
def test_mass_balance_over_a_cycle(name):
    """Where the chamber equation conserves mass (isothermal, or a constant volume), what
    entered the pulsed muscle over one cycle at the fixed point left it again."""
    cyc = pj.find_limit_cycle(pj.Pulse(1.5e5, 4e4, 0.1), joint=pj.Joint(**MODELS[name]))
    assert abs(cyc.air_mass_in - cyc.air_mass_out) <= 1e-8 * cyc.air_mass_in


def test_paper_model_mass_balance():
    cyc = pj.find_limit_cycle(pj.Pulse(1.5e5, 4e4, 0.1))
    assert abs(cyc.air_mass_in - cyc.air_mass_out) <= 1e-8 * cyc.air_mass_in


def test_adiabatic_geometric_chamber_imbalance_is_the_models():
    """With kappa != 1 and a moving volume the chamber equation treats the air leaving at
    the supply temperature, so a cycle does not return the mass: the imbalance is
    (1/kappa - 1) times the loop integral of V dp over R T. Checked on the reference's
    own integration of that loop."""
    joint = pj.Joint(**MODELS["geometric kappa=1.4"])
    pulse = pj.Pulse(1.5e5, 4e4, 0.1)
    cyc = pj.find_limit_cycle(pulse, joint=joint)
    m = JointModel(joint, pulse)

    # integral of V dp around the cycle, from the reference's vector field
    def f(t, x, on):
        dx = m.f(t, x[:8], on, True, True)
        length = m.l_mount + joint.radius * x[0]
        return [*dx, (m.volume(length) + joint.dead_volume) * dx[2]]

    x0 = [cyc.amplitude_rad, 0.0, cyc.p_activation, 0, 0, 0, 0, 0, 0.0]
    a = solve_ivp(f, (0, pulse.width), x0, args=(True,), method="DOP853", rtol=1e-12, atol=1e-14)
    b = solve_ivp(
        f,
        (pulse.width, cyc.period),
        a.y[:, -1],
        args=(False,),
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
    )
    loop = b.y[8, -1]
    rt = joint.gas_constant * joint.gas_temperature
    expected = (1.0 / joint.polytropic_index - 1.0) * loop / rt
    imbalance = cyc.air_mass_in - cyc.air_mass_out
    assert 1e-3 < abs(imbalance) / cyc.air_mass_in < 1e-2  # a few tenths of a percent
    assert abs(imbalance - expected) <= 1e-6 * abs(expected)


def test_tondu_lopez_with_k_1_is_chou_hannaford():
    ch = pj.Joint.paper()
    tl = ch.replace(muscle_model="tondu-lopez", end_effect=1.0)
    L = np.linspace(ch.rest_length * 1.001, ch.thread_length * 0.999, 50)
    np.testing.assert_allclose(tl.muscle_force(L, 2e5), ch.muscle_force(L, 2e5), rtol=1e-12)
    for s in SETTINGS:
        a = pj.find_limit_cycle(pj.Pulse(*s), joint=ch)
        b = pj.find_limit_cycle(pj.Pulse(*s), joint=tl)
        assert abs(a.amplitude_deg - b.amplitude_deg) < 1e-8
        assert abs(a.period - b.period) < 1e-10
        assert abs(a.multiplier - b.multiplier) < 1e-8


def test_defaults_are_the_paper_model():
    j = pj.Joint.paper()
    assert (j.valve, j.volume_model, j.polytropic_index, j.muscle_model) == (
        "rc",
        "constant",
        1.0,
        "chou-hannaford",
    )
    assert j.is_paper_model


# --- rise time --------------------------------------------------------------------------
def _simulated_rise(joint, pn, dp):
    """10-90 % rise of the pulsed muscle held at theta = 0, from the reference's flow law
    and chamber volume, by integrating in time."""
    m = JointModel(joint, pj.Pulse(pn, dp, 0.1))
    v = (
        joint.muscle_volume
        if joint.volume_model == "constant"
        else (m.volume(m.l_mount) + joint.dead_volume)
    )
    k = joint.polytropic_index * m.rt / v

    def crossing(level):
        ev = lambda t, x: x[0] - level  # noqa: E731
        ev.terminal = True
        sol = solve_ivp(
            lambda t, x: [k * m.flow(pn + dp, x[0])],
            (0, 10.0),
            [pn],
            events=ev,
            method="DOP853",
            rtol=1e-12,
            atol=1e-9,
        )
        return sol.t_events[0][0]

    return crossing(pn + 0.9 * dp) - crossing(pn + 0.1 * dp)


@pytest.mark.parametrize(
    "kw",
    [
        {},
        {"valve": "iso6358"},
        {"valve": "iso6358", "sonic_conductance": 4e-10, "critical_ratio": 0.45},
        {"valve": "iso6358", "volume_model": "geometric", "polytropic_index": 1.4},
    ],
)
def test_rise_time_against_integration_in_time(kw):
    joint = pj.Joint(**kw)
    for pn, dp in ((1.5e5, 4e4), (1e5, 2e5)):
        got = pneumatics.rise_time(joint, pn, dp)
        assert abs(got - _simulated_rise(joint, pn, dp)) <= 1e-8 * got


def test_rise_time_of_the_paper_model_is_tau_ln_9():
    j = pj.Joint.paper()
    assert abs(pneumatics.rise_time(j) - j.time_constant * math.log(9)) < 1e-12
    assert abs(pneumatics.equivalent_time_constant(j) - j.time_constant) < 1e-12


def test_matched_valve_has_the_wanted_rise():
    j = pj.Joint.paper()
    c = pneumatics.sonic_conductance_for_rise_time(j, 0.05)
    iso = j.replace(valve="iso6358", sonic_conductance=c)
    assert abs(_simulated_rise(iso, 1.5e5, 4e4) - 0.05) < 1e-9


def test_model_study_steps():
    rows = pneumatics.model_study()
    assert [r["model"] for r in rows] == [label for label, _ in pneumatics.STUDY_STEPS]
    rise = [r["rise_time_s"] for r in rows]
    assert max(rise[:2]) - min(rise[:2]) < 1e-12  # the ISO valve matched to the hose
    base = pj.find_limit_cycle(pj.Pulse(1.5e5, 4e4, 0.1))
    assert rows[0]["amplitude_deg"] == base.amplitude_deg
    assert all(r["change"]["amplitude_deg"] != 0 for r in rows[1:])


# --- presets ------------------------------------------------------------------------------
def test_muscle_preset_meets_its_data_sheet():
    """The DMSP-10 preset: 630 N at 6 bar at its nominal length, no force at 25 %
    contraction (the reference's Tondu-Lopez law), a 10 mm inside diameter."""
    j = four_number_dmsp10()
    nominal = j.mounted_length
    assert abs(nominal - 0.100) < 1e-12
    f = reference_muscle_force(
        j, [nominal, 0.75 * nominal * (1 + 1e-9), 0.75 * nominal * 0.99], [6e5, 6e5, 6e5]
    )
    assert abs(f[0] - 630.0) < 1e-9
    assert abs(f[1]) < 1e-4 and f[2] == 0.0
    area, a, c = j.tondu_lopez_constants
    assert abs(math.sqrt(area / math.pi) - 0.005) < 1e-12
    assert j.p_max == 8e5


@pytest.mark.parametrize("name,flow", [("festo-mha2", 100.0), ("festo-mh1", 10.0)])
def test_valve_preset_gives_its_nominal_flow(name, flow):
    """At the data sheet's conditions (6 bar gauge in, 5 bar out) the reference's ISO 6358
    law with the preset's conductance passes the nominal flow."""
    j = pj.Joint.preset(name)
    m = JointModel(j.replace(gas_temperature=293.15), pj.Pulse(1e5, 1.0, 1e-3))
    mdot = m.flow(6e5, 5e5)  # gauge pressures: the reference adds the ambient pressure
    assert abs(mdot / 1.185 * 60e3 - flow) < 1e-9 * flow


def test_presets_combine_and_refuse():
    j = pj.Joint.preset("festo-dmsp-10-100", "festo-mha2")
    assert j.valve == "iso6358" and j.muscle_model == "tabulated"
    with pytest.raises(pj.errors.ParameterError, match="did you mean 'festo-mh1'"):
        pj.Joint.preset("festo-mh")
    with pytest.raises(pj.errors.ParameterError, match="are both a valve"):
        pj.Joint.preset("festo-mha2", "festo-mh1")
    assert presets.names() == list(presets.PRESETS)


def test_every_model_downstream():
    """simulate, linearize, settings_for, a controller and compare on a joint with every
    model beyond the paper's."""
    joint = pj.Joint(**MODELS["all together"])
    pulse = pj.Pulse(1.5e5, 4e4, 0.1)
    cyc = pj.find_limit_cycle(pulse, joint=joint)
    lin = pj.linearize(pulse, joint=joint)
    assert abs(lin.cycle.amplitude_deg - cyc.amplitude_deg) < 1e-9
    target = pj.settings_for(cyc.amplitude_deg + 0.5, cyc.period, 0.1, joint=joint)
    assert abs(target.amplitude_deg - cyc.amplitude_deg - 0.5) < 1e-6
    ctl = pj.PulseWidthController.deadbeat(pulse, joint=joint)
    run = pj.simulate(
        pulse,
        8.0,
        theta0=cyc.amplitude_rad,
        p0=cyc.p_activation,
        joint=joint,
        controller=ctl,
        disturbances=[pj.Impulse(3.0, 0.2)],
    )
    after = run.peaks[run.trigger_times > 3.0]
    assert abs(after[2] - cyc.amplitude_rad) < 1e-3 * abs(after[0] - cyc.amplitude_rad)
    rec = pj.synthetic.pulsed_run(pulse, joint=joint, seed=1)
    cmp = pj.compare(rec, pulse, joint=joint)
    assert cmp.to_dict()["worst_peak_error_deg"] < 0.5
    ds = pj.atlas([1.4e5, 1.5e5], [4e4], 0.1, joint=joint, axes={"end_effect": [1.2, 1.25]})
    at = ds.amplitude_deg.sel(p_nominal=1.5e5, end_effect=1.25, delta_p=4e4)
    assert float(at) == pytest.approx(cyc.amplitude_deg, abs=1e-7)


# --- the Tondu-Lopez fit --------------------------------------------------------------------
def test_fit_tondu_lopez_to_the_reference_law(tmp_path):
    """A stretch test made with the reference's Tondu-Lopez law (not the package's)."""
    true = pj.Joint.paper().replace(
        muscle_model="tondu-lopez", end_effect=1.3, thread_length=0.115, turns=1.9
    )
    rng = np.random.default_rng(4)
    P, E = np.meshgrid([1e5, 2e5, 3e5], np.linspace(0.03, 0.3, 15))
    L = true.slack_length * (1 + E.ravel())
    L = L[L < 0.99 * true.thread_length]
    P = P.ravel()[: L.size]
    F = reference_muscle_force(true, L, P) * (1 + rng.normal(0, 0.005, L.size))
    path = tmp_path / "stretch.csv"
    np.savetxt(
        path,
        np.column_stack([L, P, F]),
        delimiter=",",
        header="length_m,pressure_pa,force_n",
        comments="",
    )
    fit = pj.fit_muscle(path, model="tondu-lopez")
    for k in ("thread_length", "turns", "end_effect"):
        lo, hi = fit.ci95[k]
        assert lo <= getattr(true, k) <= hi, (k, fit.values[k], fit.ci95[k])
        assert abs(fit.values[k] / getattr(true, k) - 1) < 0.02
    assert fit.joint.muscle_model == "tondu-lopez"
    with pytest.raises(pj.errors.ParameterError, match="free must name some of"):
        pj.fit_muscle(path, model="chou-hannaford", free=["end_effect"])


# --- the command line -----------------------------------------------------------------------
def _cli(*args):
    from click.testing import CliRunner

    from pamjoint.cli import main

    res = CliRunner().invoke(main, list(args))
    return res.exit_code, res.stdout, res.stderr


PAPER_ARGS = ["--p-nominal", "1.5e5", "--delta-p", "4e4", "--width", "0.1"]


def test_cli_presets_and_models():
    import json

    code, out, _ = _cli("params", "--presets")
    assert code == 0 and all(n in out for n in presets.names())
    code, out, _ = _cli(
        "params", "--preset", "festo-dmsp-10-100", "--preset", "festo-mh1", "--json"
    )
    d = json.loads(out)
    assert d["joint"]["valve"] == "iso6358" and d["joint"]["muscle_model"] == "tabulated"
    joint = pj.Joint.preset("festo-dmsp-10-100", "festo-mh1")
    assert d["derived"]["rise_time_10_90"] == pytest.approx(pneumatics.rise_time(joint), rel=1e-12)
    # --set applies on top of the preset
    code, out, _ = _cli("params", "--preset", "festo-mha2", "--set", "critical_ratio=0.4", "--json")
    assert json.loads(out)["joint"]["critical_ratio"] == 0.4
    code, out, _ = _cli("cycle", *PAPER_ARGS, "--set", "valve=iso6358", "--json")
    d = json.loads(out)
    cyc = pj.find_limit_cycle(pj.Pulse(1.5e5, 4e4, 0.1), joint=pj.Joint(valve="iso6358"))
    for k in ("air_mg_per_cycle", "free_air_nl_min", "pneumatic_power_mW", "efficiency"):
        assert d[k] == pytest.approx(cyc.air[k], rel=1e-12)


@pytest.mark.parametrize(
    "setting,message",
    [
        ("valve=magic", "valve must be one of rc, iso6358, got 'magic'"),
        ("muscle_model=hill", "muscle_model must be one of chou-hannaford, tondu-lopez"),
        ("volume_model=balloon", "volume_model must be one of constant, geometric"),
        ("critical_ratio=1.2", "critical_ratio must be > 0 and < 1, got 1.2"),
        ("critical_ratio=0", "critical_ratio must be > 0 and < 1, got 0"),
        ("sonic_conductance=-1e-9", "sonic_conductance must be > 1e-15"),
        ("end_effect=0.9", "end_effect must be >= 1 and <= 3, got 0.9"),
        ("polytropic_index=2", "polytropic_index must be >= 1 and <= 1.4, got 2"),
    ],
)
def test_cli_bad_model_settings(setting, message):
    code, out, err = _cli("cycle", *PAPER_ARGS, "--set", setting)
    assert code == 2
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_cli_unknown_preset():
    code, _, err = _cli("cycle", *PAPER_ARGS, "--preset", "festo-dmsp10-200")
    assert code == 2 and "did you mean 'festo-dmsp-10-200'" in err


def test_cli_fit_tondu_lopez(tmp_path):
    import json

    true = four_number_dmsp10()
    L, P = np.meshgrid(np.linspace(0.078, 0.104, 12), [2e5, 4e5, 6e5])
    F = reference_muscle_force(true, L.ravel(), P.ravel())  # the reference's law
    F = F * (1 + np.random.default_rng(5).normal(0, 0.003, F.size))
    np.savetxt(
        tmp_path / "s.csv",
        np.column_stack([L.ravel(), P.ravel(), F]),
        delimiter=",",
        header="length_m,pressure_pa,force_n",
        comments="",
    )
    code, out, err = _cli(
        "fit-muscle",
        str(tmp_path / "s.csv"),
        "--model",
        "tondu-lopez",
        "--preset",
        "festo-dmsp-10-100",  # its braid geometry is the four-number muscle's
        "--json",
        "-o",
        str(tmp_path / "m.toml"),
    )
    assert code == 0, err
    d = json.loads(out)
    assert d["muscle_model"] == "tondu-lopez"
    assert d["end_effect"] == pytest.approx(true.end_effect, rel=0.02)
    back = pj.Joint.from_toml(tmp_path / "m.toml")
    assert back.muscle_model == "tondu-lopez" and back.end_effect == d["end_effect"]


# joint, setting, and how closely the reference pins a quadrature (relative): the fast
# MHA2 valve's explicit integration leaves its fixed point at 1e-9 (not 1e-10) and its
# quadratures noisier
GRADIENT_CASES = {
    "paper": (pj.Joint(), (1.5e5, 4e4, 0.1), 1e-8),
    "all together": (pj.Joint(**MODELS["all together"]), (1.5e5, 4e4, 0.1), 1e-8),
    "DMSP-10 + MHA2": (
        four_number_dmsp10("festo-mha2"),
        (26.2e3, 22.5e3, 0.039),
        1e-6,
    ),
}


@pytest.mark.parametrize(  # the paper's in the default run, the longer two with the slow ones
    "name", [n if n == "paper" else pytest.param(n, marks=pytest.mark.slow) for n in GRADIENT_CASES]
)
def test_quadrature_gradients_against_the_reference(name, report):
    """gradients=True: d(air, work, dissipation per cycle)/d(width, P_N, dP) at the fixed
    point, from the kernels' variational equations, against central differences of the
    scipy reference's cycles (1e-4 s, 100 Pa): within 2e-5 relative (the differences'
    truncation error is about 6e-6) above the reference's noise. The cycle itself is
    unchanged to the last digit."""
    joint, setting, noise = GRADIENT_CASES[name]
    pulse = pj.Pulse(*setting)
    plain = pj.find_limit_cycle(pulse, joint=joint)
    cyc = pj.find_limit_cycle(pulse, joint=joint, gradients=True)
    assert cyc.to_dict() == plain.to_dict()
    sens = cyc.fixed_point_sensitivity
    totals = np.array([1e-3 * cyc.power_mW * cyc.period, 1e-3 * cyc.dissipation_mW * cyc.period])
    totals = np.append(totals, cyc.air_mass_high)
    worst = 0.0
    for setting_name, h in (("width", 1e-4), ("p_nominal", 100.0), ("delta_p", 100.0)):
        sides = []
        for sign in (1, -1):
            moved = {k: getattr(pulse, k) for k in ("p_nominal", "delta_p", "width")}
            moved[setting_name] += sign * h
            r = reference_cycle(
                pj.Pulse(**moved),
                joint,
                guess=cyc.amplitude_rad,
                p_guess=cyc.p_activation,
                tol=1e-10 if noise < 1e-6 else 1e-9,
                fd_step=(1e-4, 1e-3),
            )
            work, diss = (1e-3 * r[k] * r["period"] for k in ("power_mW", "dissipation_mW"))
            sides.append(np.array([work, diss, r["air_mass_high"]]))
        fd = (sides[0] - sides[1]) / (2 * h)
        ours = np.array([sens[q][setting_name] for q in ("work", "dissipation", "air_mass_high")])
        # the reference pins each quadrature to ``noise`` of itself: its difference carries
        # noise |q| / h (the MHA2's air hardly moves with the width or P_N)
        floor = noise * totals / h
        share = np.abs(ours - fd) / (2e-5 * np.abs(fd) + floor)
        worst = max(worst, share.max())
        assert np.all(share < 1.0), (setting_name, ours, fd)
    report(f"quadrature gradients, {name}: worst difference {worst:.2f} of the tolerance")


def test_gradients_flag_is_checked():
    with pytest.raises(pj.errors.ParameterError, match="gradients must be True or False"):
        pj.find_limit_cycle(pj.Pulse(1.5e5, 4e4, 0.1), gradients="yes")
