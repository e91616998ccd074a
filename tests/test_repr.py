"""What a user sees when printing an object or showing it in a notebook: the main numbers
with their units, and well-formed HTML."""

import html.parser
import math

import numpy as np
import pytest

import pamjoint as pj

PULSE = pj.Pulse(1.5e5, 0.4e5, 0.1)


class _Cells(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.cells, self.stack = [], []

    def handle_starttag(self, tag, attrs):
        self.stack.append(tag)

    def handle_endtag(self, tag):
        assert self.stack.pop() == tag  # properly nested

    def handle_data(self, data):
        if self.stack and self.stack[-1] == "td":
            self.cells.append(data)


def _cells(obj):
    p = _Cells()
    p.feed(obj._repr_html_())
    assert not p.stack
    return p.cells


@pytest.fixture(scope="module")
def cyc():
    return pj.find_limit_cycle(PULSE)


def test_limit_cycle(cyc):
    text = repr(cyc)
    assert f"Theta_F={cyc.amplitude_deg:.6g} deg" in text
    assert f"T_F={cyc.period:.6g} s" in text and "status=ok" in text
    cells = _cells(cyc)
    assert f"{cyc.amplitude_deg:.6g}" in cells and "ok" in cells


def test_pulse_str_and_repr():
    assert str(PULSE) == "Pulse(P_N=150000 Pa, dP=40000 Pa, dt=0.1 s)"
    assert eval(repr(PULSE), {"Pulse": pj.Pulse}) == PULSE


def test_trajectory(cyc):
    traj = pj.simulate(PULSE, 3.0, theta0=cyc.amplitude_rad)
    assert repr(traj).startswith(f"Trajectory(3 s, {traj.t.size} samples, ")
    cells = _cells(traj)
    assert str(traj.trigger_times.size) in cells and "ok" in cells


@pytest.mark.parametrize("kind", ["deadbeat", "exact"])
def test_controllers(cyc, kind):
    ctl = (
        pj.PulseWidthController.deadbeat(PULSE)
        if kind == "deadbeat"
        else pj.ExactPulseWidthController.at(PULSE)
    )
    text = repr(ctl)
    assert text.startswith(type(ctl).__name__ + "(dt_N=0.1 s, ")
    assert f"Theta_F={math.degrees(ctl.target_peak):.6g} deg" in text
    assert "0 peaks seen" in text
    assert f"{ctl.gain:.6g}" in _cells(ctl)


def test_fits_and_comparison(tmp_path):
    swing = pj.synthetic.free_swing(seed=2)
    fit = pj.fit_damping(swing, p_nominal=1.5e5)
    assert repr(fit).startswith(f"DampingFit(beta={fit.beta:.6g} (")
    mus = pj.fit_muscle(pj.synthetic.stretch_test(seed=2))
    assert all(type(v) is float for v in mus.values.values())
    assert f"thread_length={mus.values['thread_length']:.6g} m" in repr(mus)
    run = pj.synthetic.pulsed_run(PULSE, seed=2)
    cmp = pj.compare(run, PULSE)
    d = cmp.to_dict()
    assert repr(cmp) == (
        f"Comparison({len(d['peaks_measured_deg'])} peaks paired, worst peak error "
        f"{d['worst_peak_error_deg']:.3g} deg, rms theta error {d['rms_theta_deg']:.3g} deg)"
    )
    assert len(d["peaks_measured_deg"]) == len(d["peaks_model_deg"]) > 3
    assert np.isfinite(d["worst_peak_error_deg"])
