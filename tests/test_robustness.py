"""Nothing hangs and nothing lies: Ctrl-C stops within a second, every kernel call is
bounded, wrong input from Python is a ParameterError naming the argument."""

import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import pamjoint as pj
from pamjoint.errors import ParameterError

PULSE = pj.Pulse(1.5e5, 0.4e5, 0.1)


def test_ctrl_c_stops_an_atlas_within_a_second(tmp_path):
    """SIGINT in the middle of a large atlas: exit 130 within a second, the finished chunks
    kept for the next run."""
    args = [
        sys.executable,
        "-X",
        "faulthandler",  # SIGABRT prints every thread's stack
        "-m",
        "pamjoint",
        "atlas",
        "--p-nominal",
        "1e4:3.4e5:200",
        "--delta-p",
        "1e4:3e5:200",
        "--width",
        "0.1,0.2,0.3",
        "-o",
        str(tmp_path / "big.nc"),
        "--quiet",
    ]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    partial = tmp_path / "big.nc.partial"
    deadline = time.time() + 120
    while time.time() < deadline and len(list(partial.glob("chunk_*.npy"))) < 2:
        time.sleep(0.01)
    chunks = len(list(partial.glob("chunk_*.npy")))
    t0 = time.time()
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGABRT)
        _, err = proc.communicate(timeout=30)
        pytest.fail(f"still running 30 s after SIGINT ({chunks} chunks before it):\n{err}")
    took = time.time() - t0
    assert proc.returncode == 130, err
    assert took < 1.0, took
    assert "Traceback" not in err
    assert f"interrupted (the finished chunks are kept in {tmp_path / 'big.nc'}.partial/" in err
    assert len(list(partial.glob("chunk_*.npy"))) >= 2
    assert not (tmp_path / "big.nc.lock").exists()  # the store let go of


@pytest.mark.slow
def test_ctrl_c_stops_the_threaded_first_passage_within_a_second():
    """The chain's maps run on threads: SIGINT still ends the call within a second."""
    code = (
        "import pamjoint as pj\n"
        "g = pj.find_gait(pj.PneumaticWalker())\n"
        "print('start', flush=True)\n"
        "try:\n"
        "    pj.mean_first_passage(g, 0.005)\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', flush=True)\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert proc.stdout.readline() == "start\n"
    time.sleep(2.0)  # inside the chain's maps (the walks take about a second)
    t0 = time.time()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert time.time() - t0 < 1.0 and out == "interrupted\n", err


def test_a_point_has_a_step_budget():
    """A setting that would need endless steps ends with a status instead (here: a pulse
    width of 1 ms with the step limited to 1 us makes one cycle cost 8e5 steps)."""
    from pamjoint._numerics.pack import cycles_for, pack_one

    par = pack_one(pj.Joint(), PULSE, max_step=1e-6)
    res = cycles_for(par).solve_one(par, [-1.0, 0, 0, 0, 0, 0], 1, 1e-10, 40, 200)
    assert pj.status.by_code(int(res[0])).name == "step-budget"
    assert res[2] <= 12  # map evaluations before the budget ended the point


@pytest.mark.parametrize(
    "call, needle",
    [
        (lambda: pj.find_limit_cycle("pulse"), "pulse must be a pamjoint.Pulse"),
        (lambda: pj.find_limit_cycle(PULSE, joint="paper"), "joint must be a pamjoint.Joint"),
        (lambda: pj.find_limit_cycle(PULSE, rtol=0), "rtol must be >= 1e-14"),
        (lambda: pj.find_limit_cycle(PULSE, rtol=float("nan")), "rtol must be"),
        (lambda: pj.find_limit_cycle(PULSE, max_iter=2.5), "max_iter must be an integer"),
        (lambda: pj.simulate("pulse", 1.0), "pulse must be a pamjoint.Pulse"),
        (lambda: pj.simulate(PULSE, "1.0"), "duration must be a number"),
        (lambda: pj.simulate(PULSE, True), "duration must be a number"),
        (lambda: pj.atlas(1e5, 4e4, 0.1, axes=[("beta", 0.1)]), "axes must be a dict"),
        (lambda: pj.atlas(1e5, 4e4, 0.1, workers="2"), "workers must be an integer >= 1"),
        (lambda: pj.atlas(1e5, 4e4, 0.1, store=123), "store must be a file path"),
        (lambda: pj.atlas(1e5, 4e4, 0.1, rtol=float("nan")), "rtol must be"),
        (lambda: pj.Joint(beta="0.03"), "beta must be a number"),
        (lambda: pj.Joint(beta=True), "beta must be a number"),
        (lambda: pj.Joint.from_toml(123), "params file must be a file path"),
        (lambda: pj.Pulse(1e5, 4e4, 0.1).replace(bogus=1), "unknown Pulse setting 'bogus'"),
        (lambda: pj.fit_damping(123, p_nominal=1.5e5), "measurement file must be a file path"),
        (lambda: pj.PulseWidthController("0.1", -3.0, 0.1, 0.4), "nominal_width must be a number"),
        (lambda: pj.settings_for("10", 0.75, 0.1), "amplitude_deg must be a number"),
        (lambda: pj.envelope(0.1, seeds="x"), "seeds must be an integer from 1 to 50"),
        (lambda: pj.envelope(0.1, max_points=0), "max_points must be an integer from 2"),
        (lambda: pj.continuation(PULSE, "delta_p", 2e5, step=0), "step must be nonzero"),
        (lambda: pj.continuation(PULSE, "delta_p", 2e5, max_step="x"), "max_step must be a fi"),
        (lambda: pj.basin(PULSE, theta="abc"), "theta must be one or more finite numbers"),
        (lambda: pj.gait_sensitivity_norm(PULSE, terms=0), "terms must be an integer from 1"),
        (lambda: pj.mean_first_passage(PULSE, 1e4, bins=1), "bins must be an integer from 10"),
        (lambda: pj.mean_first_passage(PULSE, 1e4, nodes=0), "nodes must be an integer from 1"),
        (lambda: pj.simulate(PULSE, 1.0, controller=5), "controller must be an object with"),
        (lambda: pj.find_gait(rtol=0), "rtol must be >= 1e-14"),
        (lambda: pj.simulate_walk(pushes=[(1,)]), "pushes must be .step, rate. pairs"),
        (lambda: pj.simulate_walk(pushes=[("a", 0.1)]), "push step must be an integer"),
        (lambda: pj.simulate_walk(controller=5), "controller must be an object with"),
        (lambda: pj.simulate_walk(steps=2).animate("a.gif", fps=0), "fps must be > 0"),
        (lambda: pj.synthetic.free_swing(seed="x"), "seed must be an integer from 0"),
    ],
)
def test_wrong_input_from_python_is_a_parameter_error(call, needle):
    with pytest.raises(ParameterError, match=needle):
        call()


def test_toml_booleans_are_not_numbers(tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text("beta = true\n")
    with pytest.raises(ParameterError, match="beta must be a number .*, got True"):
        pj.Joint.from_toml(path)


def test_an_underdetermined_muscle_fit_is_an_error(tmp_path):
    """Every row the same: b and n cannot be told apart (not b = 0.024 m with a zero-width
    interval)."""
    f = tmp_path / "stretch.csv"
    f.write_text("length_m,pressure_pa,force_n\n" + "0.07,2e5,40.0\n" * 8)
    with pytest.raises(ParameterError, match="column length_m: every row .* same length"):
        pj.fit_muscle(f)


def test_json_has_no_bare_nan(tmp_path):
    """A gyro-only record has no RMS error of theta: JSON says null, not NaN."""
    import json

    from click.testing import CliRunner

    from pamjoint.cli import main

    traj = pj.simulate(PULSE, 6.0, theta0=0.15)
    f = tmp_path / "gyro.csv"
    t = np.arange(0.0, 6.0, 0.005)
    omega = np.interp(t, traj.t, traj.omega)
    f.write_text(
        "time_s,omega_rad_s\n"
        + "".join(f"{a:.6f},{b:.9f}\n" for a, b in zip(t, omega, strict=True))
    )
    res = CliRunner().invoke(
        main,
        ["compare", str(f), "--p-nominal", "1.5e5", "--delta-p", "4e4", "--width", "0.1", "--json"],
    )
    assert res.exit_code == 0, res.stderr
    assert "NaN" not in res.stdout
    assert json.loads(res.stdout)["rms_theta_deg"] is None


def test_scheduled_width_limit_never_exceeds_the_true_half_period():
    """On a coarse table the interpolated period is off; the limit comes from the exact
    cycle at each retarget, so the width commanded is never above the true T_F/2."""
    table = pj.atlas([1e5, 2e5, 3e5], [2e4, 3.5e4, 5e4], 0.1, workers=1)
    ctl = pj.ScheduledPulseWidthController(table, 1.5e5, 4e4)
    for pn, dp in ((1.2e5, 3e4), (1.7e5, 4.5e4), (2.6e5, 4.5e4), (2.9e5, 2.5e4)):
        assert ctl.retarget(pn, dp) is ctl
        true_half = 0.5 * pj.find_limit_cycle(pj.Pulse(pn, dp, 0.1)).period
        assert ctl.max_width == pytest.approx(true_half, abs=1e-10)  # Newton's tolerance
        for theta in (-1.0, 0.0, 0.5, 3.0):
            assert 0.0 <= ctl.on_peak(theta) <= true_half + 1e-10


def test_maps_on_threads_are_the_maps_in_order():
    """The chain's maps run on threads, each with its own workspaces: the same images, in
    the order of the tasks, as one map after another."""
    from pamjoint.analysis import robustness as R

    model = R._Model(pj.find_limit_cycle(PULSE))
    starts = [model.y * (1.0 + 0.002 * k) for k in range(-60, 60)]
    threaded = model.steps([R._map_task(y, model.par) for y in starts])
    for y, (st, y1) in zip(starts, threaded, strict=True):
        st0, y0 = model.step(y)
        assert st == st0 == 0 and np.array_equal(y1, y0)
