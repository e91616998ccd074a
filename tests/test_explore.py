"""`pamjoint explore`: what its pages compute, its server's port checks, and the pages in a
real browser (Debian's chromium driven by Selenium through chromedriver; required in CI,
which installs both)."""

import os
import socket
import subprocess
import sys
import threading
import time
import urllib.request

import numpy as np
import pytest

import pamjoint as pj
from pamjoint.analysis.gait import find_gait
from pamjoint.errors import ParameterError
from pamjoint.explore import compute as C
from pamjoint.explore.server import Background, check_port
from pamjoint.model.walkers import LEVEL_GROUND_PULSE, PneumaticWalker

from .browser import TEXT, chromium, enter, wait_for
from .browser import text as shown_text

# three settings inside the working area, one without a cycle, one a joint refuses
SETTINGS = [(2.0e5, 0.6e5, 0.08), (1.2e5, 0.3e5, 0.15), (2.6e5, 0.5e5, 0.05)]
OVER_TOP = (1.5e5, 2.0e5, 0.35)


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _outside_address():
    """This machine's address on a network interface, or None without one."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.1", 9))  # no packet is sent: only picks the route
            address = s.getsockname()[0]
        except OSError:
            return None
    return None if address.startswith("127.") else address


# --- what the pages compute ------------------------------------------------------------
def test_joint_view_shows_the_cycle_of_find_limit_cycle():
    for pn, dp, dt in SETTINGS:
        pulse = pj.Pulse(pn, dp, dt)
        view = C.joint_view(pj.Joint.paper(), pulse, 0.3)
        cycle = pj.find_limit_cycle(pulse)
        assert view["status"] == cycle.status == "ok"
        assert abs(float(view["numbers"]["amplitude"]) - cycle.amplitude_deg) < 1e-4
        assert abs(float(view["numbers"]["period"]) - cycle.period) < 1e-4
        assert float(view["numbers"]["free_air"]) == pytest.approx(
            cycle.air["free_air_nl_min"], rel=1e-3
        )
        # two periods traced, from the peak
        t = view["trace"]
        assert t["t"][-1] == pytest.approx(2 * cycle.period, rel=1e-6)
        assert t["theta_deg"].max() == pytest.approx(cycle.amplitude_deg, abs=1e-3)
        # the push (a quarter period after the peak at T) throws the next peak (2T) off
        # by degrees; two peaks later the dead-beat run is back on the cycle, the one
        # without feedback is still off (its multiplier is 0.86)
        r = view["response"]
        T = cycle.period
        off = {}
        for run in ("open", "deadbeat"):
            tt, th = r[run]["t"], r[run]["theta_deg"]
            near = (tt > 3.5 * T) & (tt < 4.5 * T)
            off[run] = abs(th[near].max() - cycle.amplitude_deg)
        assert off["open"] > 1.0 and off["deadbeat"] < 0.05 * off["open"]


def test_joint_view_warm_start_gives_the_same_cycle():
    pulse = pj.Pulse(*SETTINGS[0])
    cold = C.joint_view(pj.Joint.paper(), pulse, 0.0)
    other = C.joint_view(pj.Joint.paper(), pj.Pulse(*SETTINGS[1]), 0.0)
    warm = C.joint_view(pj.Joint.paper(), pulse, 0.0, guess=other["guess"])
    assert warm["numbers"]["amplitude"] == cold["numbers"]["amplitude"]


def test_joint_view_without_a_cycle_says_why():
    view = C.joint_view(pj.Joint.paper(), pj.Pulse(*OVER_TOP), 0.3)
    assert view["status"] in ("over-top", "overstretched", "pulse-too-long", "bad-input")
    assert view["message"] and "numbers" not in view
    refused = C.joint_view(pj.Joint.paper(), pj.Pulse(3e5, 2e5, 0.1), 0.3)  # over P_max
    assert refused["status"] == "bad-input" and "p_max" in refused["message"]


def test_map_view_is_the_atlas_with_the_envelope():
    view = C.map_view(pj.Joint.paper(), 0.1)
    amp = view["amplitude_deg"]
    assert amp.shape == (C.MAP_POINTS, C.MAP_POINTS)
    i = np.argmin(abs(view["p_nominal_kpa"] - 150.0))
    j = np.argmin(abs(view["delta_p_kpa"] - 40.0))
    pulse = pj.Pulse(view["p_nominal_kpa"][i] * 1e3, view["delta_p_kpa"][j] * 1e3, 0.1)
    assert amp[i, j] == pytest.approx(pj.find_limit_cycle(pulse).amplitude_deg, abs=1e-6)
    assert np.isnan(amp).any() and np.isfinite(amp).sum() > 100
    assert view["curves"]["grazing"] and view["curves"]["run-away"]


def test_walker_view_and_gait_map():
    walker = PneumaticWalker()
    pulse = LEVEL_GROUND_PULSE
    view = C.walker_view(walker, pulse)
    gait = find_gait(walker, pulse)
    assert float(view["numbers"]["speed"]) == pytest.approx(gait.speed, abs=1e-5)
    assert view["frames"]["xs"].shape[1] == 3  # stance foot, hip, swing foot
    warm = C.walker_view(walker, pulse, guess=view["guess"])
    assert warm["numbers"]["speed"] == view["numbers"]["speed"]
    m = C.gait_map(walker, pulse.p_nominal)
    assert m["speed"].shape == (C.GAIT_MAP_POINTS, C.GAIT_MAP_POINTS)
    assert np.nanmax(m["speed"]) > gait.speed > np.nanmin(m["speed"])


@pytest.mark.parametrize(
    ("name", "text", "value"),
    [("p_nominal", "150kPa", 1.5e5), ("p_nominal", "150000", 1.5e5), ("width", "80 ms", 0.08)],
)
def test_parse_setting_takes_units(name, text, value):
    assert C.parse_setting(name, text) == pytest.approx(value)


@pytest.mark.parametrize("text", ["abc", "-3", "1.5", "", "nan"])
def test_parse_setting_refuses_bad_text_naming_the_setting(text):
    with pytest.raises(ParameterError, match="p_nominal"):
        C.parse_setting("p_nominal", text)


def test_parse_field_checks_the_joint_bounds():
    assert C.parse_field("radius", "20mm") == pytest.approx(0.02)
    with pytest.raises(ParameterError, match="radius"):
        C.parse_field("radius", "3 m")


class _Doc:
    """What a runner needs of a Bokeh document: callbacks for the page's thread."""

    def __init__(self):
        self.callbacks = []

    def add_next_tick_callback(self, fn):
        self.callbacks.append(fn)


def test_runner_shows_only_the_newest_answer():
    """Inputs arriving while a job runs: the waiting ones are dropped, the running one's
    answer is not applied, the newest is; a closed runner applies nothing."""
    from pamjoint.explore.widgets import Latest

    doc, shown, started = _Doc(), [], []
    gate = threading.Event()
    runner = Latest(doc)

    def job(k):
        def run():
            started.append(k)
            if k == 0:
                gate.wait(10)
            return k

        return run

    for k in range(5):
        runner.submit("fast", job(k), shown.append)
    gate.set()
    end = time.monotonic() + 10
    while len(doc.callbacks) < 1 and time.monotonic() < end:
        time.sleep(0.01)
    time.sleep(0.1)
    for fn in doc.callbacks:
        fn()
    assert started == [0, 4] and shown == [4]
    runner.submit("fast", job(5), shown.append)
    runner.close(wait=True)
    for fn in doc.callbacks:
        fn()
    assert shown == [4]


# --- the port ---------------------------------------------------------------------------
def test_port_in_use_or_out_of_range_is_refused():
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        port = held.getsockname()[1]
        with pytest.raises(ParameterError, match=f"--port {port} is in use"):
            check_port(port)
        run = subprocess.run(
            [sys.executable, "-m", "pamjoint", "explore", "--port", str(port), "--no-browser"],
            capture_output=True,
            text=True,
            timeout=60,
        )
    assert run.returncode == 2
    assert run.stderr.strip().count("\n") == 0 and "in use" in run.stderr
    for bad in (0, 70000, -1, True, 5006.5):
        with pytest.raises(ParameterError, match="--port must be an integer in 1 .. 65535"):
            check_port(bad)


@pytest.mark.slow  # 8 s each: a server started and stopped
@pytest.mark.parametrize("cache", ["warm", "empty"])
def test_explore_serves_on_localhost_and_stops_on_ctrl_c(cache, tmp_path):
    """On an empty cache too: there the warm-up's map and the page's wait, on the atlas's
    threads, for the background's compile, which the server's stop and Python's end would
    wait for (25-30 s)."""
    port = _free_port()
    env = dict(os.environ)
    if cache == "empty":
        env["NUMBA_CACHE_DIR"] = str(tmp_path)
    proc = subprocess.Popen(
        [sys.executable, "-m", "pamjoint", "explore", "--port", str(port), "--no-browser"],
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        line = proc.stderr.readline()
        assert f"http://127.0.0.1:{port}/" in line
        with socket.create_connection(("127.0.0.1", port), timeout=5):
            pass
        outside = _outside_address()
        if outside is not None:  # 127.0.0.1 only: not reachable from another interface
            with pytest.raises(OSError):
                socket.create_connection((outside, port), timeout=2).close()
        urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=30).read()  # a page open
        time.sleep(2)  # the warm-up and the page at work (on an empty cache: as Python, or
        # waiting for the compile)
        proc.send_signal(2)  # SIGINT, as Ctrl-C
        rest = proc.communicate(timeout=10)[1]
    finally:  # a process left running would warn in a later test, as its object goes
        proc.kill()
        proc.communicate()
    assert proc.returncode == 0
    assert "stopped" in rest and "Traceback" not in rest


# --- in a real browser -------------------------------------------------------------------
def _browser():
    driver = chromium()
    if driver is None:
        if os.environ.get("CI"):
            pytest.fail("chromium, chromium-driver and selenium are required in CI")
        pytest.skip("needs chromium, chromium-driver (apt) and selenium (pip)")
    return driver


@pytest.fixture(scope="module")
def served():
    server = Background()
    server.start()
    yield server
    server.stop()


@pytest.fixture(scope="module")
def browser():
    driver = _browser()
    driver.set_script_timeout(30)
    yield driver
    driver.quit()


@pytest.mark.slow
def test_joint_page_in_chromium(served, browser, tmp_path, report):
    """Three settings typed into the page show find_limit_cycle's amplitude to 1e-3 deg,
    each reported in ms from the input (the page's speed is a benchmark's to bound, not a
    test's); a setting without a cycle shows its status; bad text is shown beside its field;
    no traceback anywhere."""
    browser.get(served.url)
    first = wait_for(browser, "amplitude", lambda s: s not in ("–", ""))
    assert abs(float(first) - pj.find_limit_cycle(pj.Pulse(1.5e5, 0.4e5, 0.1)).amplitude_deg) < 1e-3
    times = []
    for pn, dp, dt in SETTINGS:
        for name, value in (("p_nominal", f"{pn / 1e3:g}kPa"), ("delta_p", f"{dp:g}")):
            enter(browser, name, value, "amplitude")
        ms, shown = enter(browser, "width", f"{dt * 1e3:g}ms", "amplitude")
        expected = pj.find_limit_cycle(pj.Pulse(pn, dp, dt)).amplitude_deg
        wait_for(browser, "amplitude", lambda s, e=expected: abs(float(s) - e) < 1e-3)
        assert ms >= 0, "the page did not change within 10 s of the input"
        times.append(ms)
    report(f"explorer: amplitude shown {', '.join(f'{t:.0f}' for t in times)} ms after input")
    # a setting without a cycle: its status in words, the numbers blank
    for name, value in zip(("p_nominal", "delta_p", "width"), OVER_TOP, strict=True):
        enter(browser, name, f"{value:g}", "status")
    status = wait_for(browser, "status", lambda s: "last setting with a cycle" in s)
    assert any(word in status for word in ("over the top", "thread length", "half"))
    assert shown_text(browser, "amplitude") == "–"
    # bad input: beside the field, nothing else changes
    enter(browser, "delta_p", "forty", "delta_p")
    assert "delta_p must be a number in Pa" in shown_text(browser, "delta_p")
    page = browser.execute_script(TEXT + "return text(document.body);")
    assert "Traceback" not in page and "internal error" not in page
    shot = tmp_path / "joint.png"
    browser.save_screenshot(str(shot))
    assert shot.stat().st_size > 50_000  # a drawn page, not a blank one


@pytest.mark.slow
def test_walker_page_in_chromium(served, browser):
    browser.get(served.url + "walker")
    gait = find_gait(PneumaticWalker(), LEVEL_GROUND_PULSE)
    shown = wait_for(browser, "speed", lambda s: s not in ("–", ""))
    assert abs(float(shown) - gait.speed) < 1e-5
    pulse = pj.Pulse(2.0e5, 1.2e5, 0.09)
    ms, shown = enter(browser, "delta_p", "120kPa", "speed")
    enter(browser, "width", "90ms", "speed")
    expected = find_gait(PneumaticWalker(), pulse).speed
    wait_for(browser, "speed", lambda s: abs(float(s) - expected) < 1e-5)
    assert ms >= 0, "the page did not change within 10 s of the input"


@pytest.mark.slow
def test_a_closed_tab_frees_its_session(served, browser):
    """The session of a closed tab is discarded and its page's runner closed."""
    from pamjoint.explore.widgets import _RUNNERS

    # the earlier tests' pages are discarded in their own time (their runners close, or
    # are collected, while this test waits): only the new tab's runner is followed
    earlier = [r for r in _RUNNERS if not r.closed]
    first = browser.current_window_handle
    browser.switch_to.new_window("tab")
    browser.get(served.url + "walker")
    wait_for(browser, "speed", lambda s: s not in ("–", ""))
    opened = served.sessions("/walker")
    tab = [r for r in _RUNNERS if not r.closed and all(r is not e for e in earlier)]
    assert opened >= 1 and len(tab) == 1
    browser.close()
    browser.switch_to.window(first)
    end = time.monotonic() + 30
    while (served.sessions("/walker") == opened or not tab[0].closed) and time.monotonic() < end:
        time.sleep(0.2)
    assert served.sessions("/walker") == opened - 1
    assert tab[0].closed


# --- warming up -------------------------------------------------------------------------
def test_the_warm_up_leaves_no_page_work_interpreted():
    """After the warm-up, a page's update at a new setting and a typed setting run no
    kernel interpreted and parse without the unit library's first-call cost."""
    from pamjoint._numerics.tiers import interpreted_calls, settle
    from pamjoint.explore.warmup import WarmUp

    warm = WarmUp(pj.Joint.paper(), pj.Pulse(1.5e5, 0.4e5, 0.1))
    assert not warm.ready.is_set()
    warm.run()
    assert warm.ready.is_set() and warm.seconds > 0.0
    before = interpreted_calls()
    C.joint_view(pj.Joint.paper(), pj.Pulse(1.6e5, 0.4e5, 0.09), 0.3)
    C.walker_view(PneumaticWalker(), LEVEL_GROUND_PULSE)
    assert interpreted_calls() == before
    assert settle() is True  # nothing left to compile


def test_settle_stops_waiting_when_asked(monkeypatch):
    from pamjoint._numerics import tiers

    class Job:
        done = threading.Event()  # never set: a compile that does not finish

    class Kernel:
        _jobs = {"sig": Job()}

    monkeypatch.setitem(tiers._TIERED, "kernel", Kernel())
    stop = threading.Event()
    threading.Timer(0.3, stop.set).start()
    assert tiers.settle(stop) is False


@pytest.mark.slow
def test_the_pages_say_warming_up_until_the_kernels_are_ready(browser):
    """While the warm-up runs the page says so above its status; once it is done the
    notice goes by itself and the page shows the same cycle."""
    from types import SimpleNamespace

    warm = SimpleNamespace(ready=threading.Event())  # held back by the test
    with Background(warm=warm) as url:
        browser.get(url)
        wait_for(browser, "status", lambda s: "warming up" in s)
        amplitude = wait_for(browser, "amplitude", lambda s: s not in ("–", ""))
        warm.ready.set()
        wait_for(browser, "status", lambda s: "warming up" not in s)
        assert shown_text(browser, "amplitude") == amplitude
        browser.get(url + "walker")
        wait_for(browser, "status", lambda s: "warming up" not in s)
