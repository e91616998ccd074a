"""Identifying a rig: measurement files, damping and muscle fits, model vs. measurement."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

import pamjoint as pj
from pamjoint.analysis import identify, synthetic
from pamjoint.analysis.identify import MeasurementError
from pamjoint.cli import main
from pamjoint.errors import ParameterError

from .reference.joint_model import (
    reference_free_swing,
    reference_muscle_force,
    reference_pulsed_run,
)

PULSE = pj.Pulse(1.5e5, 0.4e5, 0.1)
PULSE_ARGS = ["--p-nominal", "1.5e5", "--delta-p", "4e4", "--width", "0.1"]
RATE = 200.0  # Hz


# measurements made by the independent scipy model (not by the kernels that fit them)
def _free_swing(joint, noise_theta=0.0, noise_omega=None, seed=0, duration=8.0, theta0=0.2):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration, 1.0 / RATE)
    th, om = reference_free_swing(joint, 1.5e5, t, theta0)
    cols = {"time_s": t, "theta_rad": th + rng.normal(0.0, noise_theta, t.size)}
    if noise_omega is not None:
        cols["omega_rad_s"] = om + rng.normal(0.0, noise_omega, t.size)
    return identify.Measurement("free_swing", cols)


def _stretch_test(joint, noise_force=0.0, seed=0):
    rng = np.random.default_rng(seed)
    P, E = np.meshgrid([1e5, 1.5e5, 2e5, 2.5e5, 3e5], np.linspace(0.02, 0.25, 12))
    L = joint.rest_length * (1.0 + E.ravel())
    F = reference_muscle_force(joint, L, P.ravel()) * (1.0 + rng.normal(0.0, noise_force, L.size))
    return identify.Measurement(
        "stretch_test", {"length_m": L, "pressure_pa": P.ravel(), "force_n": F}
    )


def _pulsed_run(joint, noise_theta=0.0, seed=0, duration=8.0):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration, 1.0 / RATE)
    th, p = reference_pulsed_run(PULSE, joint, t, 0.15)
    cols = {
        "time_s": t,
        "theta_rad": th + rng.normal(0.0, noise_theta, t.size),
        "p_activation_pa": p,
    }
    return identify.Measurement("pulsed_run", cols)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
@pytest.mark.parametrize("beta_true", [0.02, 0.035])
def test_damping_recovered(seed, beta_true, joint, report):
    """0.2 deg noise on theta: beta within 3 %, and the 95 % interval covers the truth."""
    true = joint.replace(beta=beta_true)
    m = _free_swing(true, noise_theta=np.radians(0.2), seed=seed)
    fit = pj.fit_damping(m, 1.5e5, joint=joint)  # starts from the paper's beta, not the truth
    if seed == 0:
        report(
            f"fit_damping, beta {beta_true}: {fit.beta:.5f} [{fit.ci95[0]:.5f}, "
            f"{fit.ci95[1]:.5f}], log-decrement start {fit.log_decrement_beta:.5f}"
        )
    assert fit.beta == pytest.approx(beta_true, rel=0.03)
    assert fit.ci95[0] <= beta_true <= fit.ci95[1]
    assert fit.joint.beta == fit.beta
    assert fit.log_decrement_beta == pytest.approx(beta_true, rel=0.2)
    assert fit.residual_rms == pytest.approx(np.radians(0.2), rel=0.15)  # the noise level


def test_damping_from_gyro_only(joint):
    m = _free_swing(joint, noise_theta=0.0, noise_omega=0.02, seed=5)
    gyro = identify.Measurement(
        "free_swing", {"time_s": m["time_s"], "omega_rad_s": m["omega_rad_s"]}
    )
    fit = pj.fit_damping(gyro, 1.5e5)
    assert fit.beta == pytest.approx(joint.beta, rel=0.03)
    assert fit.ci95[0] <= joint.beta <= fit.ci95[1]


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_muscle_recovered(seed, joint, report):
    """2 % noise on force: b and n within 2 %, intervals cover the truth."""
    true = joint.replace(thread_length=0.118, turns=1.9)
    m = _stretch_test(true, noise_force=0.02, seed=seed)
    fit = pj.fit_muscle(m, joint=joint)
    if seed == 0:
        report(
            f"fit_muscle: b = {fit.values['thread_length']:.5f} m (true 0.118), n = "
            f"{fit.values['turns']:.4f} (true 1.9), mean force error "
            f"{100 * fit.mean_relative_error:.2f} %"
        )
    for name, v in (("thread_length", 0.118), ("turns", 1.9)):
        assert fit.values[name] == pytest.approx(v, rel=0.02)
        lo, hi = fit.ci95[name]
        assert lo <= v <= hi
    assert fit.mean_relative_error == pytest.approx(0.016, abs=0.006)  # 2 % Gaussian noise
    assert fit.joint.thread_length == fit.values["thread_length"]


def test_muscle_one_free_parameter(joint):
    m = _stretch_test(joint.replace(turns=1.95), noise_force=0.0)
    fit = pj.fit_muscle(m, joint=joint, free=["turns"])
    assert set(fit.values) == {"turns"}
    assert fit.values["turns"] == pytest.approx(1.95, rel=1e-9)
    with pytest.raises(ParameterError, match="free must name some of"):
        pj.fit_muscle(m, free=["beta"])


def test_compare_pulsed_run(joint, tmp_path):
    m = _pulsed_run(joint, noise_theta=np.radians(0.2), seed=1)
    cmp = pj.compare(m, PULSE, joint=joint)
    d = cmp.to_dict()
    assert len(d["peaks_measured_deg"]) >= 7
    assert d["worst_peak_error_deg"] < 0.3  # noise 0.2 deg
    assert d["rms_theta_deg"] == pytest.approx(0.2, rel=0.3)
    n = min(cmp.measured_periods.size, cmp.model_periods.size)
    np.testing.assert_allclose(cmp.measured_periods[:n], cmp.model_periods[:n], atol=0.02)
    # a wrong model shows: a different beta moves the peaks
    off = pj.compare(m, PULSE, joint=joint.replace(beta=0.04)).to_dict()
    assert off["worst_peak_error_deg"] > 3 * d["worst_peak_error_deg"]
    ax = cmp.plot()
    ax.figure.savefig(tmp_path / "cmp.png")


def test_synthetic_measurements_are_the_models(joint):
    """pamjoint.analysis.synthetic (for users without a rig yet) makes what the model predicts: its
    noise-free records equal the independent model's."""
    sw = synthetic.free_swing(joint=joint, noise_theta=0.0, seed=0)
    np.testing.assert_allclose(sw["theta_rad"], _free_swing(joint)["theta_rad"], atol=1e-9)
    st = synthetic.stretch_test(joint=joint, noise_force=0.0)
    np.testing.assert_allclose(st["force_n"], _stretch_test(joint)["force_n"], rtol=1e-12)
    run = synthetic.pulsed_run(PULSE, joint=joint, noise_theta=0.0)
    np.testing.assert_allclose(run["theta_rad"], _pulsed_run(joint)["theta_rad"], atol=1e-6)


def test_file_round_trip_and_cli(tmp_path, joint):
    swing, stretch, run = tmp_path / "swing.csv", tmp_path / "stretch.csv", tmp_path / "run.csv"
    synthetic.free_swing(joint=joint.replace(beta=0.03), seed=2, path=swing)
    synthetic.stretch_test(joint=joint, seed=2, path=stretch)
    synthetic.pulsed_run(PULSE, joint=joint, seed=2, path=run)
    assert identify.load(swing, "free_swing")["theta_rad"].size == 1600
    r = CliRunner()
    out = tmp_path / "fitted.toml"
    res = r.invoke(
        main, ["fit-damping", str(swing), "--p-nominal", "1.5e5", "--json", "-o", str(out)]
    )
    assert res.exit_code == 0, res.stderr
    d = json.loads(res.stdout)
    assert d["beta"] == pytest.approx(0.03, rel=0.03)
    assert pj.Joint.from_toml(out).beta == d["beta"]
    # the fitted file works with --params everywhere
    res = r.invoke(
        main,
        ["cycle", "--params", str(out), *PULSE_ARGS, "--json"],
    )
    assert res.exit_code == 0
    direct = pj.find_limit_cycle(PULSE, joint=joint.replace(beta=d["beta"]))
    assert json.loads(res.stdout)["amplitude_deg"] == pytest.approx(direct.amplitude_deg, abs=1e-9)
    res = r.invoke(
        main, ["fit-muscle", str(stretch), "--json", "-o", str(out), "--params", str(out)]
    )
    d = json.loads(res.stdout)
    assert res.exit_code == 0 and {"thread_length", "turns", "mean_relative_error"} <= set(d)
    fitted = pj.Joint.from_toml(out)
    assert fitted.turns == d["turns"] and fitted.beta == pytest.approx(0.03, rel=0.03)
    res = r.invoke(
        main,
        ["compare", str(run), *PULSE_ARGS, "--json", "--plot", str(tmp_path / "c.png")],
    )
    assert res.exit_code == 0 and json.loads(res.stdout)["worst_peak_error_deg"] < 0.3
    res = r.invoke(main, ["fit-damping", str(swing), "--p-nominal", "1.5e5"])
    assert "beta" in res.stdout and "95 % interval" in res.stdout


BAD = [
    ("time_s,thetta_rad\n0,1\n", "line 1: unknown column 'thetta_rad' (did you mean 'theta_rad'?)"),
    ("theta_rad\n0.1\n", "missing column 'time_s'"),
    ("time_s\n0\n1\n", "needs a column theta_rad or omega_rad_s"),
    ("time_s,theta_rad\n0,0.1\n0.1,abc\n", "line 3, column theta_rad: not a number: 'abc'"),
    (
        "time_s,theta_rad\n0,0.1\n0.1,nan\n",
        "line 3, column theta_rad: must be >= -3.14159 and <= 3.14159, got nan",
    ),
    ("\ufefftime_s,theta_rad\n0,0.1\n0.1,x\n", "line 3, column theta_rad: not a number: 'x'"),
    (
        "time_s,theta_rad\n0,0.1\n0.2,0.1\n0.1,0.1\n",
        "line 4, column time_s: time does not increase",
    ),
    ("time_s,theta_rad\n0,0.1\n0.1,0.2,3\n", "line 3: 3 values for 2 columns"),
    (
        "time_s,theta_rad\n" + "".join(f"{i},0.1\n" for i in range(5)),
        "5 samples, a free_swing needs at least 20",
    ),
    ("", "empty file"),
]


@pytest.mark.parametrize("text, needle", BAD)
def test_bad_files(tmp_path, text, needle):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(MeasurementError) as e:
        identify.load(path, "free_swing")
    assert needle in str(e.value) and str(path) in str(e.value)
    assert "\n" not in str(e.value)
    out = tmp_path / "fitted.toml"
    res = CliRunner().invoke(
        main, ["fit-damping", str(path), "--p-nominal", "1.5e5", "-o", str(out)]
    )
    assert res.exit_code == 2 and needle in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert not out.exists()  # nothing half-written


def test_bad_stretch_file(tmp_path):
    path = tmp_path / "s.csv"
    path.write_text(
        "length_m,pressure_pa,force_n\n"
        + "".join(f"0.07,{p},10\n" for p in (1e5, 2e5, -3e5, 4e5, 5e5))
    )
    with pytest.raises(MeasurementError, match="line 4, column pressure_pa: must be >= 0"):
        identify.load(path, "stretch_test")
    with pytest.raises(MeasurementError, match="does not exist"):
        identify.load(tmp_path / "missing.csv", "stretch_test")


def _rescaled(m, path, **factors):
    """The measurement ``m`` written with some columns multiplied (a record in another
    unit than its header says)."""
    cols = {k: v * factors.get(k, 1.0) for k, v in m.columns.items()}
    header = ",".join(cols)
    rows = np.column_stack(list(cols.values()))
    path.write_text(header + "\n" + "\n".join(",".join(f"{x:.12g}" for x in r) for r in rows))
    return path


def test_records_in_another_unit_are_refused_naming_the_column(tmp_path):
    """Time in ms, pressures in bar, lengths in mm, angles in degrees: each refused with
    the column and the likely unit, not fitted in silence (time in ms once gave a damping
    ratio of 0.0116 without a word)."""
    swing = synthetic.free_swing(seed=1)
    with pytest.raises(MeasurementError, match=r"column time_s: .* is the time in ms"):
        pj.fit_damping(_rescaled(swing, tmp_path / "ms.csv", time_s=1e3), p_nominal=1.5e5)
    stretch = synthetic.stretch_test(seed=1)
    with pytest.raises(MeasurementError, match=r"column pressure_pa: .* in bar or kPa"):
        pj.fit_muscle(_rescaled(stretch, tmp_path / "bar.csv", pressure_pa=1e-5))
    with pytest.raises(MeasurementError, match=r"column length_m: .*\(in mm"):
        pj.fit_muscle(_rescaled(stretch, tmp_path / "mm.csv", length_m=1e3))
    run = synthetic.pulsed_run(pj.Pulse(1.5e5, 4e4, 0.1), seed=1)
    with pytest.raises(MeasurementError, match=r"column time_s: .* is the time in ms"):
        pj.compare(_rescaled(run, tmp_path / "run_ms.csv", time_s=1e3), pj.Pulse(1.5e5, 4e4, 0.1))
    with pytest.raises(MeasurementError, match=r"column theta_rad: .*\(in deg"):
        identify.load(_rescaled(run, tmp_path / "deg.csv", theta_rad=180 / np.pi), "pulsed_run")
    p = tmp_path / "neg.csv"
    p.write_text("time_s,theta_rad,p_activation_pa\n" + "".join(
        f"{0.01 * k},{0.1 * np.cos(0.07 * k)},-5\n" for k in range(30)))  # fmt: skip
    with pytest.raises(MeasurementError, match="column p_activation_pa: the largest pressure is 5"):
        identify.load(p, "pulsed_run")
    with pytest.raises(MeasurementError, match=r"column length_m: .* is it in mm"):
        pj.fit_muscle(_rescaled(stretch, tmp_path / "cm.csv", length_m=50.0))  # 3.3 m


def test_a_stretch_test_at_one_pressure_is_refused(tmp_path):
    """One pressure cannot tell a law's pressure dependence: one line naming the column and
    the pressure, exit 2 (it was fitted in silence)."""
    from click.testing import CliRunner

    from pamjoint.cli import main

    m = _stretch_test(pj.Joint.paper())
    keep = m.columns["pressure_pa"] == 2e5
    one = identify.Measurement("stretch_test", {k: v[keep] for k, v in m.columns.items()})
    with pytest.raises(MeasurementError, match=r"column pressure_pa: .*\(200000 Pa\)"):
        pj.fit_muscle(one)
    path = _rescaled(one, tmp_path / "one.csv")
    for model in ("chou-hannaford", "auto"):
        res = CliRunner().invoke(main, ["fit-muscle", str(path), "--model", model])
        assert res.exit_code == 2 and "two pressures or more" in res.stderr
        assert len(res.stderr.strip().splitlines()) == 1


def test_fit_muscle_auto_keeps_the_law_the_data_were_made_with():
    """Every law fitted, each one's RMS force error in N beside the largest force; the
    simpler law kept where the other is no better (data of eq. 5), Tondu-Lopez where the
    data have its end effect (k = 1.6); both records made by the independent scipy model
    with 2 % force noise."""
    paper = pj.Joint.paper()
    ch = pj.fit_muscle(_stretch_test(paper, noise_force=0.02, seed=1), model="auto")
    assert ch.model == "chou-hannaford"
    assert set(ch.candidates) == {"chou-hannaford", "tondu-lopez", "sarosi"}
    assert ch.rms_force_error_n < 0.05 * ch.max_force_n
    tl_joint = paper.replace(muscle_model="tondu-lopez", end_effect=1.6)
    tl = pj.fit_muscle(_stretch_test(tl_joint, noise_force=0.02, seed=1), model="auto")
    assert tl.model == "tondu-lopez" and tl.values["end_effect"] == pytest.approx(1.6, abs=0.05)
    laws = tl.to_dict()["laws"]
    assert laws["tondu-lopez"]["rms_force_error_n"] < laws["chou-hannaford"]["rms_force_error_n"]
    assert tl.to_dict()["model"] == "tondu-lopez" and tl.to_dict()["max_force_n"] > 0
    with pytest.raises(ParameterError, match="give model as well"):
        pj.fit_muscle(_stretch_test(paper), model="auto", free=["turns"])


def test_fit_muscle_auto_tries_every_law_on_a_muscle_of_another_length(tmp_path):
    """docs/model.md, "Which law when": a 300 mm DMSP-20's curves with
    --nominal-length 300mm on the paper's joint (a 75 mm muscle): every law is fitted with
    the muscle mounted at 300 mm (the Sarosi and tabulated laws to under 1 % of the
    largest force), each one's RMS error in the table and in --json, recomputed here by
    the independent model from its joint. Given as lengths without the nominal length,
    the two laws that cannot be fitted say which and why, one line each, and their advice
    (the nominal length) leads to a fit."""
    sheet = pj.presets.curves_file(20)
    res = CliRunner().invoke(
        main, ["fit-muscle", str(sheet), "--nominal-length", "300mm", "--model", "auto", "--json"]
    )
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    assert set(d["laws"]) == {"chou-hannaford", "tondu-lopez", "sarosi", "tabulated"}
    assert d["mounted_length_m"] == pytest.approx(0.3, rel=1e-12)
    fit = pj.fit_muscle(sheet, model="auto", nominal_length=0.3)
    for name, f in fit.candidates.items():
        L, P, F = f.rows
        pulls = F > 0
        model = reference_muscle_force(f.joint, L[pulls], P[pulls])
        rms = float(np.sqrt(np.mean((model - F[pulls]) ** 2)))
        assert rms == pytest.approx(d["laws"][name]["rms_force_error_n"], rel=1e-3, abs=1e-3)
    for name in ("sarosi", "tabulated"):
        assert d["laws"][name]["rms_share_of_max_force"] < 0.01
    text = (
        CliRunner()
        .invoke(main, ["fit-muscle", str(sheet), "--nominal-length", "300mm", "--model", "auto"])
        .output
    )
    assert "mounted at its nominal length" in text and text.count("RMS force error,") == 4
    # the same curves as lengths, the nominal length not given: the joint's 75 mm is used
    rows = [ln.split(",") for ln in sheet.read_text().splitlines() if not ln.startswith("#")]
    lengths = tmp_path / "dmsp20.csv"
    lengths.write_text("length_m,pressure_pa,force_n\n" + "".join(
        f"{0.3 * (1 - float(k)):.6f},{p},{f}\n" for k, p, f in rows[1:]))  # fmt: skip
    res = CliRunner().invoke(main, ["fit-muscle", str(lengths), "--model", "auto"])
    assert res.exit_code == 0
    failed = [ln for ln in res.output.splitlines() if ln.startswith("  not fitted")]
    assert [ln.split(":")[0].split(", ")[1] for ln in failed] == ["sarosi", "tabulated"]
    assert all("--nominal-length" in ln for ln in failed)
    for model in ("sarosi", "tabulated"):  # the advice followed
        res = CliRunner().invoke(main, ["fit-muscle", str(lengths), "--model", model])
        assert res.exit_code == 2 and "--nominal-length" in res.stderr
        assert "fit-muscle --model" not in res.stderr  # never the command that printed it
        res = CliRunner().invoke(
            main, ["fit-muscle", str(lengths), "--model", model, "--nominal-length", "300mm"]
        )
        assert res.exit_code == 0, res.output


def test_the_sarosi_advice_of_a_joint_leads_to_a_muscle(tmp_path):
    """Coefficients by hand that push at the mount are refused with 'pamjoint
    fit-muscle --model sarosi'; followed on a stretch test, it gives a joint that runs."""
    with pytest.raises(ParameterError, match="fit-muscle --model sarosi") as exc:
        pj.Joint(muscle_model="sarosi", sarosi_e=-1e-3)
    command = str(exc.value).split("test: ")[1].rstrip(")").split()
    out = tmp_path / "muscle.toml"
    sheet = str(pj.presets.curves_file(20))
    res = CliRunner().invoke(
        main, [*command[1:], sheet, "--nominal-length", "300mm", "-o", str(out)]
    )
    assert res.exit_code == 0, res.output
    joint = pj.Joint.from_toml(out)
    assert joint.muscle_model == "sarosi" and joint.pull_at(joint.pre_elongation, 3e5) > 0


def test_fit_muscle_plot_draws_the_record_and_every_law(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the figure is written where the user is: here a tmp folder
    data = _stretch_test(pj.Joint.paper(), noise_force=0.02, seed=1)
    fit = pj.fit_muscle(data, model="auto")
    ax = fit.plot()
    pressures = np.unique(data["pressure_pa"]).size
    assert len(ax.lines) == pressures * (1 + len(fit.candidates))  # points, then each law
    data.to_csv(tmp_path / "st.csv")
    res = CliRunner().invoke(
        main, ["fit-muscle", str(tmp_path / "st.csv"), "--model", "auto", "--plot", "m.png"]
    )
    assert res.exit_code == 0, res.output
    assert (
        "wrote plot to m.png" in res.output
        and "RMS force error, chou-hannaford (kept)" in res.output
    )
