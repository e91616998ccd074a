"""The muscle laws on a cable: Sarosi's empirical law of Festo's fluidic muscles (with the
rubber's own force) and the tabulated force surface of a stretch test. Limit cycles against
the independent scipy model, through the pressure-dependent slack switch; forces and the
small-swing frequency against the reference's; the fits of a stretch test; bad inputs."""

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import pamjoint as pj
from pamjoint.cli import main
from pamjoint.errors import NoLimitCycle, ParameterError
from pamjoint.model import presets
from pamjoint.model.walkers import PneumaticWalker

from .conftest import some_slow
from .reference.joint_model import JointModel, reference_cycle, reference_muscle_force

# a small fluidic muscle on the paper's pendulum, mounted 12 % contracted from its nominal
# length: it pulls ~20 N/bar at theta = 0, its rubber +0.35 N stretched 5 %, -0.45 N
# contracted 10 %
SMALL_MUSCLE = dict(
    muscle_model="sarosi",
    nominal_length=0.085,
    sarosi_a=1.2e-4,
    sarosi_b=1.0,
    sarosi_c=-6.0,
    sarosi_d=-5e-5,
    sarosi_e=-1.98e-5,
    sarosi_f=-1.0,
)
# (P_N, dP, width): three taut cycles, two where a muscle goes slack at the peak and valley
SETTINGS = [
    (1.5e5, 0.4e5, 0.1),
    (0.8e5, 1.0e5, 0.12),
    (0.5e5, 0.8e5, 0.1),
    (0.2e5, 1.0e5, 0.15),
    (0.2e5, 2.0e5, 0.1),
]


def _setting_id(s):
    return f"{s[0]:g},{s[1]:g},{s[2]:g}"


PNEUMATICS = dict(valve="iso6358", volume_model="geometric", dead_volume=2e-6)


def _joint(**extra):
    return pj.Joint(**SMALL_MUSCLE, **extra)


def _against_reference(joint, setting, multiplier_tol=1e-6, **reference):
    """The kernels' cycle and the scipy model's at one setting, checked to tight
    bounds (Theta_F 1e-6 deg, T_F 1e-8 s, the multiplier); returns both."""
    pulse = pj.Pulse(*setting)
    cyc = pj.find_limit_cycle(pulse, joint=joint)
    reference.setdefault("fd_step", (1e-5, 1e-4))
    ref = reference_cycle(
        pulse, joint, guess=cyc.amplitude_rad, p_guess=cyc.p_activation, **reference
    )
    assert abs(cyc.amplitude_deg - ref["amplitude_deg"]) < 1e-6
    assert abs(cyc.period - ref["period"]) < 1e-8
    assert abs(cyc.multiplier - ref["multiplier"]) < multiplier_tol
    return cyc, ref


@pytest.mark.parametrize("setting", SETTINGS, ids=[f"{s[0]:g},{s[1]:g},{s[2]:g}" for s in SETTINGS])
def test_cycle_agrees_with_the_reference(setting, report):
    cyc, ref = _against_reference(_joint(), setting)
    report(
        f"sarosi at {setting}: {cyc.status}, Theta_F {cyc.amplitude_deg:.6f} deg (diff "
        f"{abs(cyc.amplitude_deg - ref['amplitude_deg']):.1e}), T_F diff "
        f"{abs(cyc.period - ref['period']):.1e} s, multiplier diff "
        f"{abs(cyc.multiplier - ref['multiplier']):.1e}"
    )
    assert cyc.slack == (setting[0] == 0.2e5)  # the last two pass the slack switch
    assert abs(cyc.air_mass_high - ref["air_mass_high"]) < 1e-8 * ref["air_mass_high"]
    assert abs(ref["theta_min"] - cyc.theta_min) < 1e-8


@pytest.mark.parametrize("setting", [SETTINGS[0], SETTINGS[3]], ids=["taut", "slack"])
def test_cycle_with_real_pneumatics_agrees_with_the_reference(setting):
    # the fast valve's noise in the reference's differenced multiplier, as before
    _against_reference(
        _joint(**PNEUMATICS), setting, multiplier_tol=1e-5, tol=1e-9, fd_step=(1e-4, 1e-3)
    )


def test_force_and_frequency_agree_with_the_reference():
    joint = _joint()
    length = np.linspace(0.06, 0.095, 36)
    for p in (0.0, 0.5e5, 3e5):
        pressure = np.full_like(length, p)
        ours = joint.muscle_force(length, pressure)
        theirs = reference_muscle_force(joint, length, pressure)
        np.testing.assert_allclose(ours, theirs, rtol=1e-13, atol=1e-13)
        assert (ours == 0.0).any() and (ours > 0.0).any()  # both sides of the cable's slack
    for pn in (0.2e5, 1.5e5):
        model = JointModel(joint, pj.Pulse(pn, 1e4, 0.1))
        assert abs(joint.natural_frequency(pn) - model.omega_b) < 1e-12 * model.omega_b
    # the slack angle moves with the pressure: where the antagonist's force is zero
    for pn in (0.0, 0.2e5, 1.5e5):
        angle = joint.slack_angle_at(pn)
        shortest = joint.mounted_length - joint.radius * angle
        assert abs(JointModel(joint, pj.Pulse(1e5, 1e4, 0.1)).force(shortest, pn)) < 1e-9
    assert joint.slack_angle_at(0.2e5) < joint.slack_angle_at(1.5e5)


def _stretch_test(path, joint, noise, seed=3):
    """A stretch test on a cable rig: the scipy model's force with Gaussian noise where the
    muscle pulls, 0 where it is slack."""
    rng = np.random.default_rng(seed)
    length = np.tile(np.linspace(0.065, 0.088, 15), 5)
    pressure = np.repeat(np.linspace(0.0, 3e5, 5), 15)
    force = reference_muscle_force(joint, length, pressure)
    force = np.where(force > 0.0, force + rng.normal(0, noise, length.size), 0.0)
    rows = "".join(
        f"{a:.17g},{b:.17g},{c:.17g}\n" for a, b, c in zip(length, pressure, force, strict=True)
    )
    path.write_text("length_m,pressure_pa,force_n\n" + rows)
    return path


def test_fit_recovers_the_law(tmp_path):
    truth = _joint()
    data = _stretch_test(tmp_path / "stretch.csv", truth, noise=0.01)
    fit = pj.fit_muscle(data, joint=pj.Joint(nominal_length=0.085), model="auto")
    assert fit.model == "sarosi"
    for name, (lo, hi) in fit.ci95.items():
        assert lo <= getattr(truth, name) <= hi, name
    assert 0.008 < fit.rms_force_error_n < 0.013  # the noise's 0.01 N
    assert fit.candidates["chou-hannaford"].rms_share > 0.05  # no braid law follows it


def test_fit_muscle_command(tmp_path):
    data = _stretch_test(tmp_path / "stretch.csv", _joint(), noise=0.01)
    out = tmp_path / "fitted.toml"
    args = ["fit-muscle", str(data), "--model", "sarosi", "--nominal-length", "85mm"]
    res = CliRunner().invoke(main, [*args, "--json", "--output", str(out)])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    assert d["model"] == "sarosi" and d["rms_force_error_n"] < 0.013
    assert set(pj.model.muscle.law("sarosi").fitted) <= set(d) and d["max_force_n"] > 30
    fitted = pj.Joint.from_toml(out)
    assert fitted.muscle_model == "sarosi" and fitted.nominal_length == 0.085
    res = CliRunner().invoke(
        main,
        [
            "cycle",
            "--params",
            str(out),
            "--p-nominal",
            "1.5bar",
            "--delta-p",
            "0.4bar",
            "--width",
            "100ms",
            "--json",
        ],
    )
    assert res.exit_code == 0, res.output


def test_bad_input_is_refused():
    with pytest.raises(ParameterError, match="must give a muscle that pulls"):
        pj.Joint(muscle_model="sarosi")  # no coefficients: no force
    with pytest.raises(ParameterError, match="sarosi_c must be"):
        _joint().replace(sarosi_c=1e4)
    with pytest.raises(ParameterError, match="walker's hip"):
        PneumaticWalker(joint=_joint())
    with pytest.raises(ParameterError, match="free must name all"):
        pj.fit_muscle(pj.synthetic.stretch_test(seed=1), model="sarosi", free=["sarosi_a"])


def test_forces_in_kilonewtons_are_refused(tmp_path):
    data = _stretch_test(tmp_path / "stretch.csv", _joint(), noise=0.0)
    lines = data.read_text().splitlines()
    rows = [line.split(",") for line in lines[1:]]
    kn = tmp_path / "kn.csv"
    kn.write_text(
        lines[0] + "\n" + "".join(f"{a},{b},{float(c) / 1000:.17g}\n" for a, b, c in rows)
    )
    res = CliRunner().invoke(main, ["fit-muscle", str(kn), "--model", "auto"])
    assert res.exit_code == 2 and "is the force in kN?" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_a_stretch_test_given_as_contraction(tmp_path):
    """A data sheet's curves: contraction and pressure, with the nominal length beside; the
    same fit as from the lengths."""
    data = _stretch_test(tmp_path / "stretch.csv", _joint(), noise=0.01)
    lines = data.read_text().splitlines()
    rows = [[float(v) for v in line.split(",")] for line in lines[1:]]
    sheet = tmp_path / "sheet.csv"
    sheet.write_text(
        "contraction,pressure_pa,force_n\n"
        + "".join(f"{(0.085 - a) / 0.085:.17g},{b:.17g},{c:.17g}\n" for a, b, c in rows)
    )
    by_length = pj.fit_muscle(data, model="sarosi", nominal_length=0.085)
    by_contraction = pj.fit_muscle(sheet, model="sarosi", nominal_length=0.085)
    for name, value in by_length.values.items():
        assert by_contraction.values[name] == pytest.approx(value, rel=1e-6)
    res = CliRunner().invoke(main, ["fit-muscle", str(sheet), "--model", "sarosi"])
    assert res.exit_code == 2 and "needs the muscle's nominal length" in res.stderr
    percent = tmp_path / "percent.csv"
    percent.write_text(sheet.read_text().replace("\n-0.", "\n-10.", 1))
    res = CliRunner().invoke(main, ["fit-muscle", str(percent), "--nominal-length", "85mm"])
    assert res.exit_code == 2 and "(in % (divide by 100)?)" in res.stderr


# --- the tabulated law: a stretch test's force surface ------------------------------------
def _table_joint(tmp_path, **extra):
    """The tabulated law of a stretch test of SMALL_MUSCLE (the scipy model's forces at 29
    lengths, 0 .. 3 bar), mounted as SMALL_MUSCLE is."""
    length = np.tile(np.linspace(0.0601, 0.0949, 29), 7)
    pressure = np.repeat(np.linspace(0.0, 3e5, 7), 29)
    force = reference_muscle_force(_joint(), length, pressure)
    rows = "".join(
        f"{a:.17g},{b:.17g},{c:.17g}\n" for a, b, c in zip(length, pressure, force, strict=True)
    )
    path = tmp_path / "table.csv"
    path.write_text("length_m,pressure_pa,force_n\n" + rows)
    return pj.Joint(muscle_model="tabulated", muscle_table=str(path), **extra)


@pytest.mark.parametrize(
    "setting", some_slow(SETTINGS, keep=(0, 3), ids=_setting_id)
)  # taut, slack
def test_tabulated_cycle_agrees_with_the_reference(setting, tmp_path, report):
    cyc, ref = _against_reference(_table_joint(tmp_path), setting)
    report(
        f"tabulated at {setting}: {cyc.status}, Theta_F {cyc.amplitude_deg:.6f} deg (diff "
        f"{abs(cyc.amplitude_deg - ref['amplitude_deg']):.1e}), Sarosi's "
        f"{pj.find_limit_cycle(pj.Pulse(*setting), joint=_joint()).amplitude_deg:.6f}"
    )
    assert cyc.slack == (setting[0] == 0.2e5)


def test_tabulated_law_follows_its_stretch_test(tmp_path):
    joint = _table_joint(tmp_path)
    table = joint.table
    assert 4 <= table.count <= 12 and table.rms_force_error_n < 1e-4 * table.max_force_n
    length = np.linspace(table.shortest, table.longest, 50)
    for p in (0.0, 1.7e5, 3e5):
        exact = reference_muscle_force(_joint(), length, np.full_like(length, p))
        assert np.max(np.abs(joint.muscle_force(length, p) - exact)) < 0.02  # N, between rows
    # the derivatives the kernels integrate with are the spline's own
    u = length - joint.rest_length
    for part in (joint.area_at, joint.rubber_at):
        value, slope = part(u)
        step = 1e-7
        numeric = (part(u + step)[0] - part(u - step)[0]) / (2 * step)
        np.testing.assert_allclose(slope, numeric, rtol=1e-6, atol=1e-9 * np.max(np.abs(value)))
    with pytest.raises(ParameterError, match="within the tabulated law's measured"):
        joint.muscle_force(table.longest + 1e-3, 1e5)
    with pytest.raises(ParameterError, match="muscle_table must name"):
        pj.Joint(muscle_model="tabulated")


def test_tabulated_law_stops_at_the_end_of_its_measurements(tmp_path):
    """The longest measured length is the muscle's limit: a swing that passes it ends as
    overstretched, as at the braid's."""
    joint = _table_joint(tmp_path)
    assert joint.longest_length == joint.table.longest < joint.thread_length
    with pytest.raises(NoLimitCycle, match="overstretched"):
        pj.find_limit_cycle(pj.Pulse(0.2e5, 3.3e5, 0.3), joint=joint)


def test_fit_muscle_tabulated(tmp_path):
    joint = _table_joint(tmp_path)
    path = joint.muscle_table
    fit = pj.fit_muscle(path, joint=_joint(), model="auto")
    assert set(fit.candidates) == {"chou-hannaford", "tondu-lopez", "sarosi", "tabulated"}
    # the data are the Sarosi law's own: it is kept, the table's 2 x 12 terms cost more
    assert fit.model == "sarosi"
    table = fit.candidates["tabulated"]
    assert table.coefficients == 2 * joint.table.count and table.rms_share < 1e-4
    out = tmp_path / "rig.toml"
    res = CliRunner().invoke(
        main, ["fit-muscle", path, "--model", "tabulated", "--json", "-o", str(out)]
    )
    assert res.exit_code == 0, res.output
    assert json.loads(res.output)["model"] == "tabulated"
    rig = pj.Joint.from_toml(out)
    assert rig.muscle_model == "tabulated" and rig.muscle_table == path
    with pytest.raises(ParameterError, match="outside its stretch test's"):
        pj.Joint(muscle_model="tabulated", muscle_table=path, pre_elongation=0.04)


def test_fit_plot_draws_every_law_where_it_holds(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = _table_joint(tmp_path).muscle_table
    res = CliRunner().invoke(main, ["fit-muscle", path, "--model", "auto", "--plot", "fit.png"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "fit.png").stat().st_size > 10_000
    assert "RMS force error, sarosi (kept)" in res.output and "tabulated" in res.output


def test_an_atlas_of_a_tabulated_joint_knows_its_table(tmp_path):
    """A store remembers the table's curves, not only the file's path: after the file is
    measured again, the store is refused instead of resumed with the old curves."""
    joint = _table_joint(tmp_path)
    store = tmp_path / "map.nc"
    args = ([0.5e5, 1.5e5], [0.4e5, 0.8e5], 0.1)
    first = pj.atlas(*args, joint=joint, store=store)
    again = pj.atlas(*args, joint=joint, store=store)
    assert first.identical(again)
    assert (first["status"] == 0).all()  # every cycle ok
    table = Path(joint.muscle_table)
    text = table.read_text().splitlines()
    stronger = [text[0]] + [
        f"{a},{b},{float(c) * 1.1!r}" for a, b, c in (line.split(",") for line in text[1:])
    ]
    table.write_text("\n".join(stronger) + "\n")
    with pytest.raises(ParameterError, match="already holds"):
        pj.atlas(*args, joint=joint, store=store)


# --- presets from data-sheet curves ---------------------------------------------------------
CURVE_PRESETS = pj.pneumatics.CURVE_MUSCLES


def test_curve_presets_follow_their_data_sheets():
    """Each preset's force at length l_N (1 - contraction) is its sheet's, within a few
    tenths of a percent of the largest force; the older four-number preset misses by far
    more (Tondu-Lopez cannot follow the curves)."""
    for name in CURVE_PRESETS:
        rms, share = pj.pneumatics.preset_fit_error(name)
        assert share < 0.005, name
        joint = pj.Joint.preset(name)
        sheet = pj.model.measurement.load(
            presets.curves_file(int(name.split("-")[2])), "stretch_test"
        )
        pulls = sheet["force_n"] > 0.0
        length = joint.nominal_length * (1.0 - sheet["contraction"][pulls])
        force = joint.muscle_force(length, sheet["pressure_pa"][pulls])
        assert np.sqrt(np.mean((force - sheet["force_n"][pulls]) ** 2)) == pytest.approx(rms)
    # docs/model.md says: 0.07-0.3 % for these, 22 % for the retired four-number preset
    # (the retirement's message: "about a fifth")
    shares = [pj.pneumatics.preset_fit_error(name)[1] for name in CURVE_PRESETS]
    assert f"{100 * min(shares):.2f}" == "0.07" and f"{100 * max(shares):.1f}" == "0.3"
    four_numbers = presets.muscle_from_datasheet(0.010, 0.100, 630.0, 6e5, 0.25, 8e5)
    assert round(100 * pj.pneumatics.curve_fit_error(four_numbers, 10)[1]) == 22
    assert pj.pneumatics.preset_fit_error("festo-mha2") is None


def _held_out(size, nominal, tmp_path):
    """Each inner pressure's curve of a sheet predicted by the laws fitted to the other
    curves: (the tabulated law's, Sarosi's) RMS miss of the held-out forces over the
    sheet's largest force, pooled over the curves, and the tabulated law's worst curve."""
    from pamjoint.model.muscle_table import fit_table

    sheet = pj.model.measurement.load(presets.curves_file(size), "stretch_test")
    P, F = sheet["pressure_pa"], sheet["force_n"]
    L = nominal * (1.0 - sheet["contraction"])
    joint = pj.Joint.preset(f"festo-dmsp-{size}-{round(1e3 * nominal)}")
    misses = {"tabulated": [], "sarosi": []}
    worst = 0.0
    for held in np.unique(P)[1:-1]:
        seen, unseen = P != held, (P == held) & (F > 0)
        table = fit_table(L[seen], P[seen], F[seen])
        tabulated = held * table.area(L[unseen])[0] + table.rubber(L[unseen])[0]
        path = tmp_path / f"without-{held:g}.csv"
        np.savetxt(path, np.column_stack([L[seen], P[seen], F[seen]]), delimiter=",",
                   header="length_m,pressure_pa,force_n", comments="")  # fmt: skip
        fit = pj.fit_muscle(path, joint=joint, model="sarosi", nominal_length=nominal)
        sarosi = np.maximum(fit.joint.muscle_force(L[unseen], np.full(unseen.sum(), held)), 0)
        misses["tabulated"] += list(tabulated - F[unseen])
        misses["sarosi"] += list(sarosi - F[unseen])
        worst = max(worst, np.sqrt(np.mean((tabulated - F[unseen]) ** 2)) / F.max())
    share = {k: float(np.sqrt(np.mean(np.square(v))) / F.max()) for k, v in misses.items()}
    return share, worst


@pytest.mark.parametrize("size,nominal", [(10, 0.100), (20, 0.300), (40, 0.400)])
def test_curves_the_fit_has_not_seen(size, nominal, tmp_path, report):
    """A curve left out of the fit, one inner pressure at a time: the best law predicts it
    within 1 % RMS of the largest force, the tabulated law of the presets within 1.5 %
    (its worst single curve within 3 %), as docs/model.md says."""
    share, worst = _held_out(size, nominal, tmp_path)
    report(
        f"DMSP-{size} curves held out: tabulated {100 * share['tabulated']:.2f} %, Sarosi "
        f"{100 * share['sarosi']:.2f} % RMS of the largest force (worst curve "
        f"{100 * worst:.1f} %)"
    )
    assert min(share.values()) < 0.01
    assert share["tabulated"] < 0.015 and worst < 0.03


def test_a_cold_start_inside_a_short_muscle():
    """The 100 mm DMSP-10's curves end at 3 % stretch, 9.5 deg on the paper's pulley: a
    swing with no guess starts inside that (at 10 deg every cold start was overstretched),
    and its cycle is the one a start from a guess finds."""
    joint = pj.Joint.preset("festo-dmsp-10-100", "festo-mha2")
    assert np.degrees(joint.braid_angle) < 10.0
    pulse = pj.Pulse(1e5, 2e4, 0.03)
    cold = pj.find_limit_cycle(pulse, joint=joint)
    warm = pj.find_limit_cycle(pulse, joint=joint, guess=0.5 * cold.amplitude_rad)
    assert cold.status == "ok" and 1.0 < cold.amplitude_deg < 3.0
    assert abs(cold.amplitude_deg - warm.amplitude_deg) < 1e-8


def test_the_retired_preset_points_to_the_presets_by_length():
    with pytest.raises(ParameterError, match="retired.*'festo-dmsp-10-100'"):
        pj.Joint.preset("festo-dmsp-10", "festo-mha2")
    res = CliRunner().invoke(main, ["params", "--preset", "festo-dmsp-10"])
    assert res.exit_code == 2
    assert "retired" in res.stderr and "festo-dmsp-10-200" in res.stderr
    assert "Traceback" not in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_the_presets_answer_as_a_user_asks(tmp_path):
    res = CliRunner().invoke(
        main,
        [
            "cycle", "--preset", "festo-dmsp-20-300", "--preset", "festo-mha2",
            "--p-nominal", "2bar", "--delta-p", "0.5bar", "--width", "50ms", "--json",
        ],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    assert json.loads(res.output)["status"] == "ok"
    res = CliRunner().invoke(main, ["params", "--presets", "--json"])
    listed = json.loads(res.output)
    for name in CURVE_PRESETS:
        assert listed[name]["rms_share_of_max_force"] < 0.005
    res = CliRunner().invoke(main, ["params", "--presets"])
    assert "against its size's data-sheet curves" in res.output
