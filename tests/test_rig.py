"""The rig: the protocol, the firmware's safety rules and peak detector on a simulated
HAL, and the host against the simulated joint over a pseudo-terminal, end to end."""

import math
import time

import numpy as np
import pytest

import pamjoint as pj
from pamjoint.errors import ParameterError
from pamjoint.rig import RigError, RigSession, RigSimulator, simulate_session
from pamjoint.rig.firmware import protocol as P
from pamjoint.rig.firmware.device import DEFAULTS, RANGES, Device

PULSE = pj.Pulse(1.5e5, 0.4e5, 0.1)


# --- the protocol --------------------------------------------------------------------------
def test_protocol_round_trip_and_malformed_lines():
    line = P.encode(P.PEAK, 3, 1234567, 128000, 100000)
    assert line.endswith("\n") and P.decode(line) == (P.PEAK, [3, 1234567, 128000, 100000])
    assert P.decode(P.encode(P.CONFIG, "watchdog_ms", 900)) == (P.CONFIG, ["watchdog_ms", "900"])
    bad = [
        line.replace("3", "4", 1),  # a changed character: the checksum fails
        line[:-4] + "*ZZ\n",
        "PK,3,1,2,3*00\n",  # no $
        P.encode("XX", 1),  # unknown kind
        P.encode(P.WIDTH, 1),  # a field missing
        P.encode(P.WIDTH, 1, "a"),
        "$" + "W," * 60 + "*00\n",  # too long
    ]
    for b in bad:
        with pytest.raises(P.Malformed):
            P.decode(b)


def test_crc16_check_value():
    """CRC-16/CCITT-FALSE's published check value: 0x29B1 for the digits 1 to 9."""
    assert P.crc16("123456789") == 0x29B1


def _valid_w_lines():
    return [P.encode(P.WIDTH, seq, w) for seq in (0, 1, 2, 17, 123) for w in (0, 100000, 300020)]


def test_no_flipped_bit_or_swapped_pair_passes_for_a_width():
    """Every single-bit flip and every swap of two neighbouring characters of valid W
    lines is refused (version 1's XOR let ``$W,1,010000*67`` fire 10 ms for 100 ms)."""
    for line in _valid_w_lines():
        for i in range(len(line)):
            for bit in range(8):
                damaged = line[:i] + chr(ord(line[i]) ^ (1 << bit)) + line[i + 1 :]
                with pytest.raises(P.Malformed):
                    P.decode(damaged)
            if i + 1 < len(line) and line[i] != line[i + 1]:
                swapped = line[:i] + line[i + 1] + line[i] + line[i + 2 :]
                with pytest.raises(P.Malformed):
                    P.decode(swapped)


def test_a_version_1_line_is_known_as_such():
    v1 = "$HELLO,1,pamjoint-rig*" + f"{_xor('HELLO,1,pamjoint-rig'):02X}" + "\n"
    with pytest.raises(P.Malformed):
        P.decode(v1)
    assert P.version_1_line(v1) and not P.version_1_line(P.encode(P.HELLO, 2, "x"))


def _xor(body):
    c = 0
    for ch in body:
        c ^= ord(ch)
    return c


# --- the firmware on a scripted HAL ------------------------------------------------------
class ScriptedHAL:
    """theta = A cos(w t) (a swing), gyro noise, lines fed by the test."""

    def __init__(self, amplitude=0.13, omega=7.1, noise=0.0, seed=0):
        self.t = 0
        self.a, self.w = amplitude, omega
        self.rng = np.random.default_rng(seed)
        self.noise = noise
        self.inbox, self.out = [], []
        self.valve_log = []  # (t_us, on)
        self.is_open = False

    def ticks_us(self):
        return self.t

    def read(self):
        s = self.t * 1e-6
        om = -self.a * self.w * math.sin(self.w * s)
        return self.a * math.cos(self.w * s), om + self.rng.normal(0, self.noise), 1.5e5

    def valve(self, on):
        if on != self.is_open:
            self.valve_log.append((self.t, on))
        self.is_open = on

    def read_line(self):
        return self.inbox.pop(0) if self.inbox else None

    def write(self, text):
        self.out.append((self.t, P.decode(text)))


def _run(dev, hal, until_us, host_every_us=None, answer=None):
    """Tick at 1 kHz; the host heartbeats (and answers peaks with ``answer`` us)."""
    seen = len(hal.out)
    while hal.t < until_us:
        hal.t += 1000
        if host_every_us and hal.t % host_every_us == 0:
            hal.inbox.append(P.encode(P.HEARTBEAT, hal.t))
        dev.tick(hal.t)
        for _, (kind, f) in hal.out[seen:]:
            if kind == P.PEAK and answer is not None:
                hal.inbox.append(P.encode(P.WIDTH, f[0], answer))
        seen = len(hal.out)


def _peaks(hal):
    return [(t, f) for t, (k, f) in hal.out if k == P.PEAK]


def _started(**kw):
    hal = ScriptedHAL(**kw)
    dev = Device(hal)
    dev.receive(P.encode(P.START), 0)
    return hal, dev


def test_watchdog_closes_the_valve_mid_pulse_and_keeps_it_closed():
    hal, dev = _started()
    _run(dev, hal, 3_000_000, host_every_us=100_000, answer=100_000)
    assert _peaks(hal) and dev.state == "running"
    # the host goes silent just after a pulse opened; the swing goes on
    while not hal.is_open:
        hal.t += 1000
        dev.tick(hal.t)
    silent_from = dev.last_host
    watchdog = 1000 * DEFAULTS["watchdog_ms"]
    _run(dev, hal, hal.t + 3 * watchdog)
    assert dev.state == "halted" and not hal.is_open
    opened_after = [t for t, on in hal.valve_log if on and t > silent_from + watchdog]
    closed = [t for t, on in hal.valve_log if not on and t > silent_from]
    assert not opened_after and closed and min(closed) <= silent_from + watchdog + 1000
    assert any(f[0] == "watchdog" for _, (k, f) in hal.out if k == P.ERROR)


def test_corrupted_out_of_order_and_out_of_range_lines_are_never_acted_on():
    hal, dev = _started()
    _run(dev, hal, 2_000_000, host_every_us=100_000, answer=90_000)
    seq, kept = dev.seq, dev.next_width
    assert kept == 90_000  # the host's answer to the last peak
    good = P.encode(P.WIDTH, seq, 150_000)
    corrupted = good.replace("150000", "150400")  # the checksum no longer matches
    for line in (corrupted, P.encode(P.WIDTH, seq - 1, 120_000), P.encode(P.WIDTH, seq, 10**7)):
        before = dev.rejected
        dev.receive(line, hal.t)
        assert dev.rejected == before + 1 and dev.next_width in (kept, None)
    # the next pulse fires no width that was rejected
    _run(dev, hal, hal.t + 900_000, host_every_us=100_000)
    assert _peaks(hal)[-1][1][3] in (90_000, DEFAULTS["nominal_width_us"])
    widths = [f[3] for _, f in _peaks(hal)]
    assert all(0 <= w <= DEFAULTS["max_width_us"] for w in widths)


def test_an_angle_limit_stops_the_valve():
    hal, dev = _started(amplitude=2.2)  # beyond the 2 rad limit
    _run(dev, hal, 1_000_000, host_every_us=100_000)
    assert dev.state == "fault" and not hal.is_open


@pytest.mark.parametrize("noise", [0.0, 0.003, 0.01, 0.03])
def test_peak_detector_on_noisy_gyro(noise, report):
    """Every peak found once; the timing error of the reported zero crossing."""
    hal, dev = _started(noise=noise, seed=int(1000 * noise))
    duration = 20_000_000
    _run(dev, hal, duration, host_every_us=100_000, answer=100_000)
    period = 2 * math.pi / hal.w
    true = np.arange(1, int(duration * 1e-6 / period) + 1) * period
    got = np.array([f[1] * 1e-6 for _, f in _peaks(hal)])
    assert len(got) == len(true)
    err = got - true[: len(got)]
    report(
        f"peak detector, gyro noise {noise:g} rad/s at 1 kHz: {len(got)} of {len(true)} peaks, "
        f"timing error mean {1e3 * err.mean():+.2f} ms, largest {1e3 * np.abs(err).max():.2f} ms"
    )
    assert np.abs(err).max() < 0.01


# --- end to end over a pseudo-terminal ----------------------------------------------------
@pytest.fixture(scope="module")
def session_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("rig")
    out = simulate_session(
        PULSE, controller="deadbeat", duration=12.0, log=d / "log.csv",
        cycles_log=d / "cycles.csv", sample_rate=1000, gyro_noise=0.01, dead_time=0.005,
        latency=0.016, jitter=0.005, push=0.28, push_time=6.0,
    )  # fmt: skip
    return out, d


@pytest.mark.slow
def test_end_to_end_deadbeat_holds_the_cycle_and_corrects_a_push(session_run, report):
    out, _ = session_run
    report(
        f"rig simulator (1 kHz, gyro 0.01 rad/s, 5 ms dead time, 16 +- 5 ms link): steady "
        f"error {out['steady_error_deg']:.4f} deg, push 0.28 rad/s recovered in "
        f"{out['cycles_to_recover']} cycles"
    )
    assert out["status"] == "ok"
    assert out["steady_error_deg"] < 0.05
    assert out["cycles_to_recover"] is not None and out["cycles_to_recover"] <= 2
    assert out["peaks_missed"] == 0 and out["rejected_lines"] == 0
    assert out["widths_out_of_range"] == 0


@pytest.mark.slow
def test_a_session_repeats_exactly_with_the_same_seed(session_run):
    """The host answers in real time, but its lines draw on the link's own random stream:
    the gyro's noise, and so every peak, are the same in a second run."""
    first, _ = session_run
    again = simulate_session(
        PULSE, controller="deadbeat", duration=12.0, sample_rate=1000, gyro_noise=0.01,
        dead_time=0.005, latency=0.016, jitter=0.005, push=0.28, push_time=6.0,
    )  # fmt: skip
    for key in ("steady_error_deg", "cycles_to_recover", "peaks", "widths_out_of_range"):
        assert again[key] == first[key], key


@pytest.mark.slow  # 6 s of real time; the logs kept or refused: test_files.py
def test_a_session_log_round_trips_through_compare(tmp_path):
    """A session's two logs (a short one: the rig's time is real time) read back: the
    samples through compare, the cycles one row for each peak the host answered."""
    out = simulate_session(
        PULSE, controller="deadbeat", duration=6.0, log=tmp_path / "log.csv",
        cycles_log=tmp_path / "cycles.csv", sample_rate=1000, gyro_noise=0.01,
        dead_time=0.005, latency=0.016, jitter=0.005,
    )  # fmt: skip
    cmp = pj.compare(tmp_path / "log.csv", PULSE)
    assert len(cmp.measured_peaks) >= 5
    lines = (tmp_path / "cycles.csv").read_text().splitlines()
    assert lines[0].startswith("# written by pamjoint")
    assert lines[1].startswith("cycle,time_s,peak_rad")
    records = out["session"].records
    assert len(records) >= 5 and len(lines) == 2 + len(records)
    assert [int(row.split(",")[0]) for row in lines[2:]] == [r.seq for r in records]


_HOST = """
import sys, pamjoint as pj
from pamjoint.rig import RigSession
cycle = pj.find_limit_cycle(pj.Pulse(1.5e5, 0.4e5, 0.1))
s = RigSession(sys.argv[1], cycle, None)
s.configure(watchdog_ms=600)
s.start()
print("started", flush=True)
s.run(60)
"""


@pytest.mark.slow
@pytest.mark.parametrize("runtime", ["cpython", "micropython"])
def test_host_killed_mid_pulse_the_valve_closes_within_the_watchdog(runtime):
    """A host process killed (SIGKILL) while the valve is open: the device fires nothing
    after the watchdog time and halts with the valve closed, on either runtime."""
    import subprocess
    import sys

    sim = RigSimulator(PULSE, latency=0.016, jitter=0.005, runtime=runtime).start()
    try:
        host = subprocess.Popen(
            [sys.executable, "-c", _HOST, sim.port], stdout=subprocess.PIPE, text=True
        )
        assert host.stdout.readline().strip() == "started"
        end = time.monotonic() + 10
        while time.monotonic() < end and not (len(sim.pulses) >= 3 and sim.plant.on):
            time.sleep(0.001)  # wait for a pulse under way
        assert sim.plant.on
        host.kill()
        host.wait()
        host.stdout.close()
        # 2 s of the rig's time (a runtime behind real time on a loaded machine takes longer)
        t_halted, end = sim.plant.t + 2.0, time.monotonic() + 60
        while sim.plant.t < t_halted and time.monotonic() < end:
            time.sleep(0.01)
        assert sim.device.state == "halted" and not sim.plant.on
        t_host = sim.device.last_host * 1e-6  # the last line the device got
        assert max(a for a, _ in sim.pulses) <= t_host + 0.6 + 0.002
        closed = [b for _, b in sim.pulses if b is not None]
        assert closed and max(closed) <= t_host + 0.6 + sim.dead_time + 0.002
    finally:
        sim.stop()


@pytest.mark.slow
def test_cli_rig_simulate_with_a_lossy_link():
    import json

    from click.testing import CliRunner

    from pamjoint.cli import main

    args = ["rig", "simulate", "--p-nominal", "1.5e5", "--delta-p", "4e4", "--width", "0.1",
            "--latency", "16ms", "--dead-time", "5ms", "--corrupt", "0.1", "--drop", "0.05",
            "--duration", "6", "--seed", "2", "--json"]  # fmt: skip
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 0, res.stderr
    d = json.loads(res.stdout)
    assert d["lines_corrupted"] > 0 and d["rejected_lines"] + d["host_rejected_lines"] > 0
    assert d["widths_out_of_range"] == 0 and d["status"] == "ok"


def test_cli_rig_firmware(tmp_path):
    from click.testing import CliRunner

    from pamjoint.cli import main

    res = CliRunner().invoke(main, ["rig", "firmware", str(tmp_path / "fw")])
    assert res.exit_code == 0, res.stderr
    names = sorted(p.name for p in (tmp_path / "fw").iterdir())
    assert names == [".pamjoint-written.json", "device.py", "hal_board.py", "main.py",
                     "protocol.py"]  # fmt: skip
    # the device logic runs as copied (no pamjoint on the board)
    import subprocess
    import sys

    code = "import device, protocol; print(protocol.VERSION)"
    r = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path / "fw",
        capture_output=True,
        text=True,
        env={"PYTHONPATH": ""},
        check=False,
    )
    assert r.returncode == 0 and r.stdout.strip() == str(P.VERSION), r.stderr
    # a user's main.py in the folder: refused before any file is written
    other = tmp_path / "other"
    other.mkdir()
    (other / "main.py").write_text("# my own board program\n")
    res = CliRunner().invoke(main, ["rig", "firmware", str(other)])
    assert res.exit_code == 2 and "main.py" in res.stderr
    assert sorted(p.name for p in other.iterdir()) == ["main.py"]
    # its own files are written again; one edited since (the user's wiring) is the user's
    fw = tmp_path / "fw"
    assert CliRunner().invoke(main, ["rig", "firmware", str(fw)]).exit_code == 0
    wiring = (fw / "hal_board.py").read_text().replace("VALVE_PIN = 15", "VALVE_PIN = 16")
    (fw / "hal_board.py").write_text(wiring)
    before = {p.name: p.read_bytes() for p in fw.glob("*.py")}
    res = CliRunner().invoke(main, ["rig", "firmware", str(fw)])
    assert res.exit_code == 2 and res.stderr.count("\n") == 1
    assert "hal_board.py' exists and was changed since pamjoint wrote it" in res.stderr
    assert {p.name: p.read_bytes() for p in fw.glob("*.py")} == before
    assert CliRunner().invoke(main, ["rig", "firmware", str(fw), "--overwrite"]).exit_code == 0
    assert "VALVE_PIN = 15" in (fw / "hal_board.py").read_text()


@pytest.mark.slow
def test_cli_rig_run_against_the_simulator(tmp_path):
    import json

    from click.testing import CliRunner

    from pamjoint.cli import main

    sim = RigSimulator(PULSE).start()
    try:
        log = tmp_path / "session.csv"
        args = ["rig", "run", "--port", sim.port, "--p-nominal", "1.5e5", "--delta-p", "4e4",
                "--width", "0.1", "--duration", "4", "--log", str(log), "--json"]  # fmt: skip
        res = CliRunner().invoke(main, args)
        assert res.exit_code == 0, res.stderr
        d = json.loads(res.stdout)
        assert d["cycles"] >= 3 and d["rejected_lines"] == 0
        assert "cycle" in res.stderr and "peak" in res.stderr  # the live status
        time.sleep(0.1)  # the STOP line crosses the link
        assert sim.device.state == "idle" and not sim.plant.on  # stopped: the valve closed
        assert log.read_text().splitlines()[1].startswith("time_s,theta_rad,omega_rad_s")
    finally:
        sim.stop()


@pytest.mark.slow
def test_a_free_swing_session_feeds_fit_damping(tmp_path):
    """Widths of zero (no pulses): the rig's log is a free swing, and fit-damping reads it
    as it is and finds the simulated joint's damping ratio."""

    class NoPulse:
        def on_peak(self, theta):
            return 0.0

    sim = RigSimulator(PULSE, gyro_noise=0.0).start()
    try:
        log = tmp_path / "free.csv"
        with RigSession(sim.port, sim.cycle, NoPulse(), log=log, predict=False) as s:
            s.configure(nominal_width_us=0)
            s.start()
            s.run(6.0)
    finally:
        sim.stop()
    fit = pj.fit_damping(log, PULSE.p_nominal)
    assert fit.beta == pytest.approx(pj.Joint.paper().beta, rel=0.02)


@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"sample_rate": 0}, "sample_rate must be > 10 Hz"),
        ({"gyro_noise": -1}, "gyro_noise must be >= 0 rad/s"),
        ({"encoder_bits": 2.5}, "encoder_bits must be an integer from 1 to 32"),
        ({"latency": -0.1}, "latency must be >= 0 s"),
        ({"jitter": 1.0}, "jitter must be >= 0 s and <= 0.016 s"),
        ({"drop": 2}, "drop must be >= 0 and <= 1"),
        ({"push_time": -1}, "push_time must be >= 0 s"),
        ({"seed": "x"}, "seed must be an integer"),
    ],
)
def test_simulator_settings_are_checked(kw, needle):
    with pytest.raises(ParameterError, match=needle):
        RigSimulator(PULSE, **kw)


def test_session_arguments_are_checked_before_the_port_is_opened():
    cycle = pj.find_limit_cycle(PULSE)
    with pytest.raises(ParameterError, match="cycle must be a pamjoint.LimitCycle"):
        RigSession("/dev/nonexistent", "x")
    with pytest.raises(ParameterError, match="controller must be an object with"):
        RigSession("/dev/nonexistent", cycle, 5)
    with pytest.raises(ParameterError, match="baudrate must be an integer"):
        RigSession("/dev/nonexistent", cycle, baudrate=-5)
    with pytest.raises(ParameterError, match=r"reply_timeout must be > 0 s and <= 60 s, got 0\.0"):
        RigSession("/dev/nonexistent", cycle, reply_timeout=0.0)
    with pytest.raises(ParameterError, match="duration must be > 0 s"):
        simulate_session(PULSE, duration=-1)


# --- safety under faults: a rig that never fires a wrong width -----------------------------
def test_the_loop_closes_the_valve_when_it_raises_inside_a_pulse():
    hal, dev = _started()
    _run(dev, hal, 2_000_000, host_every_us=100_000, answer=100_000)
    while not hal.is_open:
        hal.t += 1000
        dev.tick(hal.t)

    def broken():
        raise OSError("I2C bus error")

    hal.read = broken
    hal.sleep_until = lambda t: None
    with pytest.raises(OSError):
        dev.run()
    assert not hal.is_open and not dev.valve_on and dev.state == "fault"


def test_echoed_device_lines_never_feed_the_watchdog():
    """A tty with echo on sends the device its own lines back: they are counted, never
    answered (no loop of replies) and never taken for the host: the watchdog halts."""
    hal, dev = _started()
    _run(dev, hal, 1_000_000, host_every_us=100_000, answer=100_000)
    silent_from = hal.t
    end = silent_from + 3 * 1000 * DEFAULTS["watchdog_ms"]
    while hal.t < end:
        hal.t += 1000
        echo = [P.encode(k, *f) for _, (k, f) in hal.out[-3:]]
        hal.inbox.extend(echo)
        sent = len(hal.out)
        dev.tick(hal.t)
        assert not any(k == P.ERROR and f[0] == "rejected" for _, (k, f) in hal.out[sent:])
    assert dev.state == "halted" and not hal.is_open


@pytest.mark.parametrize("key", sorted(RANGES))
def test_every_setting_out_of_its_range_is_refused_with_the_range(key):
    for value in ("1.5", "+5", "07", "low - 1", "high + 1"):
        hal = ScriptedHAL()
        dev = Device(hal)
        low, high = dev.allowed(key)
        value = {"low - 1": low - 1, "high + 1": high + 1}.get(value, value)
        if value == "07" and low > 7:
            continue
        before = dict(dev.cfg)
        dev.receive(P.encode(P.CONFIG, key, value), 0)
        assert dev.cfg == before and dev.rejected == 1, (key, value)
        kind, f = hal.out[-1][1]
        assert kind == P.ERROR and f == ["refused", key, f"{low}..{high}", str(value)]
    dev.receive(P.encode(P.CONFIG, key, high), 0)
    assert dev.cfg[key] == high and hal.out[-1][1] == (P.SET, [key, str(high)])


def test_a_width_arriving_once_its_pulse_has_started_is_never_fired():
    """The answer to peak k comes after the pulse of peak k + 1 opened (in the dead-time
    window, before peak k + 1 is reported): refused, not kept for peak k + 2."""
    hal, dev = _started()
    _run(dev, hal, 2_000_000, host_every_us=100_000, answer=100_000)
    while not hal.is_open:  # the pulse of the next peak opens with what it had
        hal.t += 1000
        dev.tick(hal.t)
    seq = dev.seq
    before = dev.rejected
    dev.receive(P.encode(P.WIDTH, seq, 250_000), hal.t)
    assert dev.rejected == before + 1 and dev.next_width is None
    assert hal.out[-1][1] == (P.ERROR, ["rejected", f"W {seq} 250000 too late"])
    _run(dev, hal, hal.t + 1_500_000, host_every_us=100_000)
    assert 250_000 not in [f[3] for _, f in _peaks(hal)]


@pytest.mark.slow
def test_the_host_refuses_a_version_1_device_and_a_silent_one(tmp_path):
    import os
    import threading
    import tty

    c = pj.find_limit_cycle(PULSE)
    master, slave = os.openpty()
    tty.setraw(slave)
    port = os.ttyname(slave)
    v1 = "$HELLO,1,pamjoint-rig*" + f"{_xor('HELLO,1,pamjoint-rig'):02X}" + "\n"
    with RigSession(port, c) as session:
        with pytest.raises(RigError, match="silent|no answer to STATUS after 5 tries") as e:
            session.configure()
        assert e.value.status == "link-failed"

        def old_device():
            time.sleep(0.2)
            os.write(master, v1.encode())

        threading.Thread(target=old_device, daemon=True).start()
        with pytest.raises(RigError, match="speaks protocol version 1") as e:
            session.configure()
        assert e.value.status == "wrong-protocol"
    os.close(master)
    os.close(slave)


def test_a_watchdog_halt_ends_the_session_with_its_reason():
    """The host falls silent longer than the watchdog (here: it does not serve the link
    for a while): the device halts and says so, and the session ends with RigError
    ``halted``, never a run that looks fine."""
    sim = RigSimulator(PULSE).start()
    try:
        with RigSession(sim.port, sim.cycle) as session:
            session.configure(watchdog_ms=300)
            session.start()
            time.sleep(0.8)  # no heartbeat
            with pytest.raises(RigError, match="halted by its watchdog") as e:
                session.run(3.0)
            assert e.value.status == "halted"
        time.sleep(0.1)  # the STOP line crosses the link
        assert sim.device.state == "idle" and not sim.plant.on
    finally:
        sim.stop()


def test_a_session_ends_cleanly_when_the_rig_passes_its_end_between_two_reads(monkeypatch):
    """The simulator's thread moves the rig's clock: reading it twice in the loop gave a
    negative duration when it passed the end in between."""
    import pamjoint.rig as rig

    class Clock:
        def __init__(self):
            self.reads = 0

        @property
        def t(self):  # 0 at the start, then 0.95 s later at every read
            self.reads += 1
            return 0.0 if self.reads == 1 else 0.95 * (self.reads - 1)

    class FakeSim:
        def __init__(self, pulse, joint=None, **_):
            self.plant, self.running, self.port, self.cycle = Clock(), True, None, None

        def start(self):
            pass

        def stop(self):
            self.running = False

        def report(self):
            return {}

    asked = []

    class FakeSession:
        rejected = 0

        def __init__(self, *a, **k):
            pass

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def configure(self):
            pass

        def start(self):
            pass

        def run(self, duration):
            assert duration > 0.0
            asked.append(duration)

    monkeypatch.setattr(rig, "RigSimulator", FakeSim)
    monkeypatch.setattr(rig, "RigSession", FakeSession)
    monkeypatch.setattr("pamjoint.analysis.control.controller_for", lambda *a, **k: None)
    rig.simulate_session(pj.Pulse(1.5e5, 0.4e5, 0.1), duration=1.0)
    assert asked == pytest.approx([0.05])
