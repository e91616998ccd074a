import numpy as np
import pytest

import pamjoint as pj
from pamjoint.errors import ParameterError
from pamjoint.reference import reference_simulation

from .conftest import PAPER_PULSE, SPREAD


@pytest.mark.parametrize("setting", [SPREAD[0], SPREAD[2], SPREAD[6], SPREAD[9]])
def test_against_scipy_reference_20_cycles(setting, joint, report):
    """Peaks and trigger times over 20 cycles from rest vs. solve_ivp (DOP853, rtol 1e-12).

    Tolerances: trigger times 1e-6 s, peaks 1e-4 deg (issue 2)."""
    pulse = pj.Pulse(*setting)
    theta0 = 0.15
    duration = 20.5 * 2 * np.pi / joint.natural_frequency(pulse.p_nominal)
    traj = pj.simulate(pulse, duration, theta0=theta0, joint=joint)
    t_ref, peaks_ref = reference_simulation(pulse, joint, theta0, duration)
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
    """A torque pulse against solve_ivp with the same torque on the same interval."""
    from scipy.integrate import solve_ivp

    from pamjoint.reference import ReferenceModel

    d = pj.TorquePulse(0.2, 0.1, 0.05)
    traj = pj.simulate(PAPER_PULSE, 0.35, theta0=0.13, joint=joint, disturbances=[d])
    m = ReferenceModel(joint, PAPER_PULSE)
    x = [0.13, 0.0, 1.5e5, 0.0, 0.0]
    pieces = [
        (0.0, 0.1, 1.9e5, 0.0),
        (0.1, 0.2, 1.5e5, 0.0),
        (0.2, 0.3, 1.5e5, 0.05),
        (0.3, 0.35, 1.5e5, 0.0),
    ]
    for t0, t1, ps, tq in pieces:
        s = solve_ivp(m.f, (t0, t1), x, method="DOP853", rtol=1e-12, atol=1e-13, args=(ps, tq))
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
    with pytest.raises(ParameterError, match="controller width"):
        pj.simulate(PAPER_PULSE, 2.0, theta0=0.13, controller=_Recorder(float("nan")))


def test_csv_and_plot(tmp_path):
    traj = pj.simulate(PAPER_PULSE, 2.0, theta0=0.13)
    path = tmp_path / "run.csv"
    traj.to_csv(path)
    data = np.genfromtxt(path, delimiter=",", names=True)
    assert data.dtype.names == (
        "time_s",
        "theta_rad",
        "omega_rad_s",
        "p_activation_pa",
        "p_supply_pa",
    )
    np.testing.assert_allclose(data["theta_rad"], traj.theta, rtol=1e-9)
    axes = traj.plot()
    assert len(axes) == 3
    png = tmp_path / "run.png"
    axes[0].figure.savefig(png)
    assert png.stat().st_size > 10_000


def test_bad_inputs():
    with pytest.raises(ParameterError, match="duration must be > 0 s, got -1.0"):
        pj.simulate(PAPER_PULSE, -1.0)
    with pytest.raises(ParameterError, match="theta0 must be finite"):
        pj.simulate(PAPER_PULSE, 1.0, theta0=float("nan"))
    with pytest.raises(
        ParameterError, match="disturbances must be Impulse, TorquePulse or PeakNoise"
    ):
        pj.simulate(PAPER_PULSE, 1.0, disturbances=[3.0])
    with pytest.raises(ParameterError, match="Impulse.time must be >= 0"):
        pj.Impulse(-1.0, 0.1)


def test_double_crossing_inside_one_step_is_found():
    """The event search looks inside a step when omega' changes sign in it: a dip of omega
    below zero between two positive end values is a trigger (DESIGN section 2.4)."""
    from pamjoint._kernels import _first_down_crossing, _hermite

    h, w0, w1, d0, d1 = 0.1, 0.01, 0.01, -1.0, 1.0  # dips to about -0.015
    s = _first_down_crossing(h, w0, w1, d0, d1)
    assert 0.0 < s < 0.5
    assert abs(_hermite(s, h, w0, w1, d0, d1)) < 1e-12
    assert _first_down_crossing(h, w0, w1, -0.1, 0.1) == -1.0  # stays positive: none


def test_large_steps_miss_no_trigger(joint):
    """With a loose tolerance and no step bound the triggers are the same ones."""
    a = pj.simulate(PAPER_PULSE, 8.0, theta0=0.13)
    b = pj.simulate(PAPER_PULSE, 8.0, theta0=0.13, rtol=1e-6, max_step=10.0)
    assert a.trigger_times.size == b.trigger_times.size
    np.testing.assert_allclose(a.trigger_times, b.trigger_times, atol=1e-4)
