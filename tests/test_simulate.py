"""Time simulation against the independent scipy model; pushes, torques, controllers,
the model's limits, files, and bad input."""

import warnings

import numpy as np
import pytest

import pamjoint as pj
from pamjoint.errors import ParameterError

from .conftest import PAPER_PULSE, SPREAD
from .reference.joint_model import JointModel, reference_simulation


@pytest.mark.parametrize("setting", [SPREAD[0], SPREAD[2], SPREAD[6], SPREAD[9]])
def test_against_scipy_reference_20_cycles(setting, joint, report):
    """Peaks and trigger times over 20 cycles from rest vs. solve_ivp (DOP853, rtol 1e-12).

    Tolerances: trigger times 1e-6 s, peaks 1e-4 deg."""
    pulse = pj.Pulse(*setting)
    theta0 = 0.15
    duration = 20.5 * 2 * np.pi / joint.natural_frequency(pulse.p_nominal)
    traj = pj.simulate(pulse, duration, theta0=theta0, joint=joint)
    t_ref, peaks_ref, status = reference_simulation(pulse, joint, theta0, duration)
    assert status == traj.status == "ok"
    assert traj.trigger_times.size == t_ref.size >= 20
    dt = np.abs(traj.trigger_times - t_ref).max()
    dpeak = np.degrees(np.abs(traj.peaks - peaks_ref)).max()
    report(
        f"simulate vs scipy at {setting}: {t_ref.size} triggers, worst time {dt:.2e} s, "
        f"worst peak {dpeak:.2e} deg"
    )
    assert dt < 1e-6
    assert dpeak < 1e-4
    np.testing.assert_allclose(traj.pulse_widths, pulse.width)


def test_stops_at_the_braid_limit(joint, report):
    """(1e5, 2.1e5, 0.1): the swing grows until a muscle reaches its thread length; the run
    stops there with status overstretched and a warning, never integrates past it; the
    independent model stops at the same trigger."""
    pulse = pj.Pulse(1e5, 2.1e5, 0.1)
    with pytest.warns(pj.SimulationStopped, match="overstretched"):
        traj = pj.simulate(pulse, 60.0, theta0=0.15, joint=joint)
    assert traj.status == "overstretched"
    assert traj.t[-1] < 60.0
    swing = np.abs(traj.theta).max()
    assert swing == pytest.approx(joint.braid_angle, abs=1e-9)
    t_ref, peaks_ref, status = reference_simulation(pulse, joint, 0.15, 60.0)
    assert status == "overstretched"
    assert traj.trigger_times.size == t_ref.size
    np.testing.assert_allclose(traj.peaks, peaks_ref, atol=1e-7)
    report(
        f"simulate at (1e5, 2.1e5, 0.1): stops at t = {traj.t[-1]:.4f} s, |theta| = "
        f"{np.degrees(swing):.4f} deg (braid limit {np.degrees(joint.braid_angle):.4f}), "
        f"{traj.trigger_times.size} triggers as the reference"
    )


def test_over_the_top_stops(joint):
    """A light pendulum with a big push goes over the top before the braid's limit: the run
    stops there (status over-top) instead of winding on."""
    j = joint.replace(thread_length=0.5, pre_elongation=0.0005)  # braid limit beyond pi
    assert j.braid_angle > np.pi
    with pytest.warns(pj.SimulationStopped, match="over-top"):
        traj = pj.simulate(PAPER_PULSE, 5.0, theta0=0.1, omega0=30.0, joint=j)
    assert traj.status == "over-top"
    assert np.abs(traj.theta).max() == pytest.approx(np.pi, abs=1e-9)


def test_samples_and_supply(joint):
    traj = pj.simulate(PAPER_PULSE, 3.0, theta0=0.15)
    assert traj.t[0] == 0 and traj.t[-1] == pytest.approx(3.0, abs=1e-12)
    assert np.all(np.diff(traj.t) >= 0)
    assert traj.t.shape == traj.theta.shape == traj.omega.shape == traj.p_activation.shape
    ps = traj.p_supply
    assert set(np.unique(ps)) <= {PAPER_PULSE.p_nominal, PAPER_PULSE.p_nominal + 4e4}
    # the pressure lags the supply with tau (eq. 1): never above P_N + dP
    assert traj.p_activation.max() < PAPER_PULSE.p_nominal + PAPER_PULSE.delta_p
    assert traj.p_activation.min() >= PAPER_PULSE.p_nominal - 1e-6
    # every trigger is a positive peak: omega is zero there
    idx = np.searchsorted(traj.t, traj.trigger_times)
    np.testing.assert_allclose(traj.omega[idx], 0.0, atol=1e-12)


def test_impulse_changes_the_rate(joint):
    push = pj.Impulse(1.0, 0.4)
    a = pj.simulate(PAPER_PULSE, 2.0, theta0=0.13)
    b = pj.simulate(PAPER_PULSE, 2.0, theta0=0.13, disturbances=[push])
    ia = np.searchsorted(a.t, 1.0)
    jb = np.flatnonzero(b.t == 1.0)
    assert len(jb) == 2  # before and after the push
    assert b.omega[jb[1]] - b.omega[jb[0]] == pytest.approx(0.4, abs=1e-12)
    assert b.omega[jb[0]] == pytest.approx(
        np.interp(1.0, a.t[ia - 3 : ia + 3], a.omega[ia - 3 : ia + 3]), abs=1e-3
    )
    assert not np.allclose(a.peaks[-1], b.peaks[-1])


def test_torque_pulse_matches_reference(joint):
    """A torque pulse against the independent model with the same torque on the interval."""
    d = pj.TorquePulse(0.2, 0.1, 0.05)
    traj = pj.simulate(PAPER_PULSE, 0.35, theta0=0.13, joint=joint, disturbances=[d])
    m = JointModel(joint, PAPER_PULSE)
    x = np.array([0.13, 0.0, 1.5e5, 0, 0, 0, 0, 0], float)
    from scipy.integrate import solve_ivp

    for t0, t1, on, tq in (
        (0.0, 0.1, True, 0.0),
        (0.1, 0.2, False, 0.0),
        (0.2, 0.3, False, 0.05),
        (0.3, 0.35, False, 0.0),
    ):
        s = solve_ivp(
            m.f, (t0, t1), x, method="DOP853", rtol=1e-12, atol=1e-13, args=(on, True, True, tq)
        )
        x = s.y[:, -1]
    assert traj.theta[-1] == pytest.approx(x[0], abs=1e-9)
    assert traj.omega[-1] == pytest.approx(x[1], abs=1e-8)


class _Recorder:
    def __init__(self, width):
        self.width = width
        self.seen = []

    def on_peak(self, theta_peak):
        self.seen.append(theta_peak)
        return self.width


def test_controller_hook(joint):
    ctl = _Recorder(0.12)
    traj = pj.simulate(PAPER_PULSE, 4.0, theta0=0.13, controller=ctl)
    np.testing.assert_allclose(ctl.seen, traj.peaks)
    np.testing.assert_allclose(traj.pulse_widths, 0.12)
    for bad in (float("nan"), -0.1, "0.1", True):
        with pytest.raises(ParameterError, match="controller's width must be a finite number"):
            pj.simulate(PAPER_PULSE, 2.0, theta0=0.13, controller=_Recorder(bad))


def test_csv_round_trip_and_plot(tmp_path):
    """What to_csv writes, the pulsed-run reader takes: a push's repeated time is written
    once (the state after it)."""
    traj = pj.simulate(PAPER_PULSE, 2.0, theta0=0.13, disturbances=[pj.Impulse(1.0, 0.2)])
    path = tmp_path / "run.csv"
    traj.to_csv(path)
    assert path.read_text().startswith("# written by pamjoint")
    data = np.genfromtxt(path, delimiter=",", names=True, skip_header=1)
    assert data.dtype.names == (
        "time_s",
        "theta_rad",
        "omega_rad_s",
        "p_activation_pa",
        "p_supply_pa",
    )
    assert np.all(np.diff(data["time_s"]) > 0)
    m = pj.identify.load(path, "pulsed_run")
    assert len(m) == data.shape[0] == traj.t.size - 1
    axes = traj.plot(save=tmp_path / "run.png")
    assert len(axes) == 3
    assert (tmp_path / "run.png").stat().st_size > 10_000


def test_sample_budget_thins_evenly():
    """Past max_samples the record is thinned evenly; triggers stay whole."""
    full = pj.simulate(PAPER_PULSE, 20.0, theta0=0.13)
    thin = pj.simulate(PAPER_PULSE, 20.0, theta0=0.13, max_samples=300)
    assert thin.t.size <= 300 < full.t.size
    assert thin.decimation > 1
    np.testing.assert_array_equal(thin.trigger_times, full.trigger_times)
    assert np.all(np.diff(thin.t) >= 0)


def test_bad_inputs():
    with pytest.raises(ParameterError, match="duration must be > 0 s and <= 1e"):
        pj.simulate(PAPER_PULSE, -1.0)
    with pytest.raises(ParameterError, match="theta0 must be > -3.14159 rad"):
        pj.simulate(PAPER_PULSE, 1.0, theta0=float("nan"))
    with pytest.raises(
        ParameterError, match="disturbances must be Impulse, TorquePulse or PeakNoise"
    ):
        pj.simulate(PAPER_PULSE, 1.0, disturbances=[3.0])
    with pytest.raises(ParameterError, match="Impulse.time must be >= 0"):
        pj.Impulse(-1.0, 0.1)
    with pytest.raises(ParameterError, match="duration / max_step must be <= 1e"):
        pj.simulate(PAPER_PULSE, 10.0, max_step=1e-9)
    with pytest.raises(ParameterError, match="PeakNoise.seed must be an integer >= 0"):
        pj.PeakNoise(0.01, seed=-1)


def test_double_crossing_inside_one_step_is_found():
    """The event search looks inside a step when the event's slope changes sign in it: a
    dip below zero between two positive end values is a crossing."""
    from pamjoint._numerics.engine import kernels
    from pamjoint._numerics.layout import PLANT_JOINT

    first_down_crossing = kernels(PLANT_JOINT).integrator.first_down_crossing
    hermite = kernels(PLANT_JOINT).integrator.hermite

    h, w0, w1, d0, d1 = 0.1, 0.01, 0.01, -1.0, 1.0  # dips to about -0.015
    s = first_down_crossing(h, w0, w1, d0, d1)
    assert 0.0 < s < 0.5
    assert abs(hermite(s, h, w0, w1, d0, d1)) < 1e-12
    assert first_down_crossing(h, w0, w1, -0.1, 0.1) == -1.0  # stays positive: none


def test_large_steps_miss_no_trigger(joint):
    """With a loose tolerance and no step bound the triggers are the same ones."""
    a = pj.simulate(PAPER_PULSE, 8.0, theta0=0.13)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        b = pj.simulate(PAPER_PULSE, 8.0, theta0=0.13, rtol=1e-6, max_step=10.0)
    assert a.trigger_times.size == b.trigger_times.size
    np.testing.assert_allclose(a.trigger_times, b.trigger_times, atol=1e-4)


def test_fixed_rate_samples_match_the_reference(joint):
    """sample_rate: the state exactly at multiples of 1/rate, as the independent model gives
    it there (a data logger's record)."""
    from .reference.joint_model import reference_pulsed_run

    traj = pj.simulate(PAPER_PULSE, 4.0, theta0=0.15, joint=joint, sample_rate=250.0)
    t = np.arange(0.0, 4.0 + 1e-9, 1 / 250.0)
    np.testing.assert_allclose(traj.t, t, atol=1e-12)
    theta, p = reference_pulsed_run(PAPER_PULSE, joint, t, 0.15)
    np.testing.assert_allclose(traj.theta, theta, atol=1e-9)
    np.testing.assert_allclose(traj.p_activation, p, rtol=1e-9)
    assert traj.trigger_times.size >= 4


def test_animation_poses_the_run(tmp_path, joint):
    """The animation's frames pose the run: the pendulum at theta, each muscle at its
    length L_0 + U_0 +- r theta with the braid's diameter D = sqrt(b^2 - L^2)/(n pi) (its
    threads, of length b, wind n turns round the muscle), a slack muscle's cable dashed;
    25 frames a second, marked as pamjoint's (written again without --overwrite), a
    foreign file refused."""
    from PIL import Image

    from pamjoint import plotting

    traj = pj.simulate(PAPER_PULSE, 1.0, joint=joint)
    times = traj.t[::7]  # sample times: no interpolation between them
    fig, draw = plotting.animation._joint_figure(traj, joint, times)
    try:
        for i in range(times.size):
            m1, m2, c1, c2, rod, _, bob, *_ = draw(i)
            th = traj.theta[7 * i]
            np.testing.assert_allclose(
                bob.get_data(),
                [[joint.com_distance * np.sin(th)], [-joint.com_distance * np.cos(th)]],
            )
            for muscle, length in (
                (m1, joint.mounted_length + joint.radius * th),
                (m2, joint.mounted_length - joint.radius * th),
            ):
                d = np.sqrt(joint.thread_length**2 - length**2) / (joint.turns * np.pi)
                assert muscle.get_height() == pytest.approx(length, rel=1e-12)
                assert muscle.get_width() == pytest.approx(d, rel=1e-12)
            assert c1.get_linestyle() == c2.get_linestyle() == "-"
    finally:
        plotting.load_pyplot().close(fig)
    slack_run = pj.Trajectory(  # beyond the slack angle on either side
        PAPER_PULSE,
        np.array([0.0, 1.0]),
        np.array([-0.7, 0.7]),
        np.zeros(2),
        np.full(2, 1.5e5),
        np.array([0.0]),
        np.array([0.1]),
        np.array([0.1]),
        joint=joint,
    )
    assert 0.7 > joint.slack_angle
    fig, draw = plotting.animation._joint_figure(slack_run, joint, np.array([0.0, 1.0]))
    try:
        styles = [tuple(c.get_linestyle() for c in draw(i)[2:4]) for i in range(2)]
    finally:
        plotting.load_pyplot().close(fig)
    assert styles == [("--", "-"), ("-", "--")]  # muscle 1 slack at -0.7, muscle 2 at +0.7
    path = tmp_path / "run.gif"
    assert traj.animate(path) == path
    with Image.open(path) as im:
        assert im.n_frames == len(np.arange(0.0, traj.t[-1], 1 / 25)) and im.info["duration"] == 40
    traj.animate(path)  # its own file: replaced
    foreign = tmp_path / "mine.gif"
    foreign.write_text("someone else's picture")
    with pytest.raises(ParameterError, match="was not written by pamjoint"):
        traj.animate(foreign)
    with pytest.raises(ParameterError, match="animation must end in .gif or .mp4"):
        traj.animate(tmp_path / "run.avi")


def test_kernels_cached_asks_the_kernel_itself(monkeypatch):
    """A cached kernel reads cached, a never-compiled one does not, and a plain Python
    function is refused rather than answered (it once read "cached" in silence)."""
    from pamjoint._numerics import kernel, kernels_cached
    from pamjoint._numerics.engine import kernels
    from pamjoint._numerics.layout import PLANT_JOINT

    integrator = kernels(PLANT_JOINT).integrator

    monkeypatch.setenv("PAMJOINT_BACKGROUND_COMPILE", "0")  # compiled here, not interpreted
    pj.simulate(PAPER_PULSE, 0.1)
    assert kernels_cached(integrator.segment)

    @kernel
    def never_compiled(x):
        return x + 1.0

    assert not kernels_cached(never_compiled)
    with pytest.raises(TypeError, match="not a compiled kernel"):
        kernels_cached(lambda x: x)


def test_a_thinned_run_says_the_time_it_simulated():
    """With its samples thinned, the last sample kept may be before the end: the run says
    the time simulated (its t_end), not the last sample's."""
    from click.testing import CliRunner

    from pamjoint.cli import main

    traj = pj.simulate(pj.Pulse(1.5e5, 0.4e5, 0.1), 50.0, max_samples=101)
    assert traj.decimation > 1 and traj.t[-1] < 50.0 and traj.t_end == 50.0
    res = CliRunner().invoke(main, ["simulate", "--p-nominal", "1.5e5", "--delta-p", "4e4",
                                    "--width", "0.1", "--duration", "50", "--max-samples",
                                    "101"])  # fmt: skip
    assert res.exit_code == 0 and res.stdout.startswith("Simulated 50 s: "), res.stdout
    assert f"(1 in {traj.decimation} kept)" in res.stdout.splitlines()[0]
