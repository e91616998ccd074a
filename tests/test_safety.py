"""The rig fires only what was asked: the device's invariants (device.py's docstring, rules
1-6) shown case by case and by property tests over random sequences of lines, settings
and timings; the host's width conversion and its confirmed settings."""

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pamjoint as pj
from pamjoint.rig import RigSession
from pamjoint.rig.firmware import protocol as P
from pamjoint.rig.firmware.device import CEILING_US, DEFAULTS, LINES_PER_TICK, RANGES, Device

from .firmware.swing import TICK, SwingHAL
from .firmware.swing import line as _line
from .firmware.swing import run as _tick_until
from .firmware.swing import running as _running
from .firmware.swing import until_open as _until_open
from .firmware.swing import widths_after as _widths_after


# --- rules 1-6, one case each (each failed before the rules were written) ----------------
def test_stop_discards_a_pending_width():
    """Rule 1: W 350 ms, STOP, CFG nominal 20 ms, START: the new session fires 20 ms."""
    hal, dev = _running()
    dev.receive(P.encode(P.WIDTH, dev.seq, 350_000), hal.t)
    for line in (P.encode(P.STOP), P.encode(P.CONFIG, "nominal_width_us", 20_000),
                 P.encode(P.START)):  # fmt: skip
        dev.receive(line, hal.t)
    t = hal.t
    _tick_until(dev, hal, t + 2_000_000)
    assert _widths_after(hal, t) and set(_widths_after(hal, t)) == {20_000}


def test_a_width_out_of_a_limit_lowered_since_never_fires():
    """Rule 2: W 400 ms accepted, then CFG max 100 ms: the 400 ms is not fired."""
    hal, dev = _running()
    dev.receive(P.encode(P.CONFIG, "max_width_us", 440_000), hal.t)
    dev.receive(P.encode(P.WIDTH, dev.seq, 400_000), hal.t)
    assert dev.next_width == 400_000
    dev.receive(P.encode(P.CONFIG, "max_width_us", 100_000), hal.t)
    t = hal.t
    _tick_until(dev, hal, t + 2_000_000)
    widths = _widths_after(hal, t)
    assert widths and max(widths) <= 100_000
    assert any(f[:1] == ["rejected"] and "out of range" in f[1] for _, (k, f) in hal.out)


def test_settings_cannot_hold_the_valve_open():
    """Rules 3 and 4: a nominal above max and a min above max are refused by name, range
    and value; with max at the ceiling every width is cut at half the measured period (and
    no setting reaches past CEILING_US)."""
    hal = SwingHAL()
    dev = Device(hal)
    dev.receive(P.encode(P.CONFIG, "max_width_us", 100_000), 0)
    assert hal.out[-1][1] == (P.SET, ["max_width_us", "100000"])
    dev.receive(P.encode(P.CONFIG, "nominal_width_us", 200_000), 0)
    assert hal.out[-1][1] == (P.ERROR, ["refused", "nominal_width_us", "0..100000", "200000"])
    dev.receive(P.encode(P.CONFIG, "min_width_us", 150_000), 0)
    assert hal.out[-1][1] == (P.ERROR, ["refused", "min_width_us", "0..100000", "150000"])
    dev.receive(P.encode(P.CONFIG, "max_width_us", CEILING_US + 1), 0)
    assert hal.out[-1][1][1][:3] == ["refused", "max_width_us", f"100000..{CEILING_US}"]
    assert dev.cfg["nominal_width_us"] == 100_000 and dev.cfg["max_width_us"] == 100_000
    # the widest settings allowed: every pulse still ends before the next half-swing
    dev.receive(P.encode(P.CONFIG, "max_width_us", CEILING_US), 0)
    dev.receive(P.encode(P.CONFIG, "nominal_width_us", CEILING_US), 0)
    dev.receive(P.encode(P.START), 0)
    _tick_until(dev, hal, 12_000_000, answer=CEILING_US)
    half = 0.5 * 2 * math.pi / hal.w * 1e6
    widths = [b - a for a, b in hal.pulses()]
    assert len(widths) >= 10 and max(widths) <= half + 2 * TICK
    assert all(not on for t, what, on in hal.events[-1:] if what == "valve") or hal.is_open
    assert dev.cut >= 10


def test_a_limit_lowered_and_raised_during_a_pulse_still_cuts_it():
    """Rule 3 (found by the property test below): a 350 ms pulse open for 300 ms, then in
    one tick CFG max 320 ms and CFG max back to 999 ms: the pulse ends at 320 ms, the
    lowest bound in force while it was open, and the next peak reports 320 ms fired."""
    hal, dev = _running()
    dev.receive(P.encode(P.CONFIG, "max_width_us", 400_000), hal.t)
    dev.receive(P.encode(P.WIDTH, dev.seq, 350_000), hal.t)
    opened = _until_open(dev, hal)
    _tick_until(dev, hal, opened + 300_000)
    assert hal.is_open
    hal.inbox.extend([P.encode(P.CONFIG, "max_width_us", 320_000),
                      P.encode(P.CONFIG, "max_width_us", 999_999)])  # fmt: skip
    _tick_until(dev, hal, opened + 400_000)
    assert hal.pulses()[-1][1] - opened <= 320_000 + TICK
    assert dev.cut == 1 and dev.width_fired == 320_000


def test_the_close_comes_before_a_burst_of_lines():
    """Rule 5: at the pulse's end a burst of 1000 valid lines is waiting: the valve closes
    before any is read, and a tick reads at most LINES_PER_TICK of them."""
    hal, dev = _running()
    opened = _until_open(dev, hal)
    while hal.t + TICK < opened + DEFAULTS["nominal_width_us"] - TICK // 2:
        hal.t += TICK
        dev.tick(hal.t)
    assert hal.is_open
    hal.inbox.extend(P.encode(P.HEARTBEAT, k) for k in range(1000))
    hal.t += TICK  # the pulse's end is due at this tick
    start = len(hal.events)
    dev.tick(hal.t)
    tick = hal.events[start:]
    closed = [i for i, (_, what, on) in enumerate(tick) if what == "valve" and on is False]
    reads = [i for i, (_, what, _) in enumerate(tick) if what == "line"]
    assert closed and closed[0] < reads[0]
    assert 1000 - len(hal.inbox) <= LINES_PER_TICK


@pytest.mark.parametrize(
    "body",
    ["W,1,\u00b2", "W,1,\u0661\u0662", "HB,\u0661", "CFG,watchdog_ms,\u0661\u0665\u0660\u0660",
     "ST,\u00e9", "W,1,1\u00a0", "HB,1\x00"],
)  # fmt: skip
def test_a_crc_valid_line_that_is_not_well_formed_is_malformed(body):
    """Rule 6: non-ASCII digits (which int() or str.isdigit() take), other characters:
    Malformed, an error line, and the loop goes on."""
    hal, dev = _running()
    cfg = dict(dev.cfg)
    dev.receive(_line(body), hal.t)
    assert hal.out[-1][1][0] == P.ERROR and hal.out[-1][1][1][0] == "malformed"
    assert dev.cfg == cfg and dev.internal == 0
    with pytest.raises(P.Malformed):
        P.decode(_line(body))


# --- the property: random sequences of valid and invalid lines, settings and timings ----
KEYS = sorted(RANGES)
WIDTH_KEYS = ["min_width_us", "nominal_width_us", "max_width_us"]
ROUND_WIDTHS = [0, 1, 20_000, 100_000, 350_000, 440_000, 500_000, 800_000, 999_999, CEILING_US]
WIDTHS = st.one_of(  # widths and width settings: round numbers near the edges, and any
    st.sampled_from(ROUND_WIDTHS),
    st.integers(0, 100).map(lambda k: k * CEILING_US // 100),
    st.integers(-10, 3 * CEILING_US),
)


def _value(key):
    if key in WIDTH_KEYS:
        return WIDTHS
    low, high = RANGES[key]
    if key == "min_interval_ms":  # below the swing's half period: every peak is seen
        high = 400
    if key == "sample_us":  # the tests tick at 1 kHz
        high = 5000
    return st.one_of(st.integers(low, high), st.integers(-10, 3 * CEILING_US))


SETTING = st.sampled_from(WIDTH_KEYS * 3 + KEYS).flatmap(
    lambda k: _value(k).map(lambda v: P.encode(P.CONFIG, k, v))
)
WIDTH = st.tuples(st.sampled_from([0, 0, 0, -1, 1]), WIDTHS).map(lambda w: ("w", *w))
LINES = st.one_of(
    st.sampled_from(["start", "start", "start", "stop", P.encode(P.ASK), "hb"]),
    WIDTH,
    WIDTH,
    SETTING,
    SETTING,
    st.text(max_size=30).map(_line),  # CRC-valid, almost never well formed
    st.text(alphabet="0123456789,-WCFGHB$*\u0661\u00b2", max_size=20).map(_line),
    st.binary(max_size=40).map(lambda b: b.decode("latin-1")),  # framing damage
)
MAX_SETTING = WIDTHS.map(lambda v: P.encode(P.CONFIG, "max_width_us", v))
MOVES = st.one_of(  # single lines, and the moves of an adversary: a width, then a new
    LINES.map(lambda line: [line]),  # session or a new limit before it fires
    st.tuples(WIDTH, st.just("stop"), SETTING, st.just("start")).map(list),
    st.tuples(WIDTH, st.just("start")).map(list),
    st.tuples(WIDTH, MAX_SETTING).map(list),
)
STEP = st.tuples(
    st.one_of(st.sampled_from([0, 1, 50, 450, 900]), st.integers(0, 8).map(lambda k: 500 * k)),
    st.lists(MOVES, min_size=1, max_size=4).map(lambda m: sum(m, [])),  # a burst
    st.one_of(st.none(), WIDTHS),  # meanwhile, answer every peak with this width
    st.sampled_from([True] * 9 + [False]),  # meanwhile, a heartbeat every 100 ms
)
LIMITS = st.lists(
    st.one_of(st.sampled_from(ROUND_WIDTHS), st.integers(0, 100).map(lambda k: 10_000 * k)),
    min_size=3,
    max_size=3,
).map(sorted)
SCRIPT = st.tuples(LIMITS, st.lists(STEP, min_size=1, max_size=12))


class _Checker:
    """What the device may do, from what it was sent and what it confirmed: the limits in
    force (its SET lines), the session (START/STOP it read, its own halts), the widths
    asked in this session."""

    def __init__(self, dev, hal):
        self.dev, self.hal = dev, hal
        self.cfg = dict(DEFAULTS)
        self.running = False
        self.asked = set()  # widths sent in this session
        self.seen_events = self.seen_out = 0
        self.pulse = None  # the pulse under way: its opening, what could have fired
        self.cut = False

    def _absorb(self):
        hal = self.hal
        for t, what, detail in hal.events[self.seen_events :]:
            if what == "line":
                try:
                    kind, f = P.decode(detail)
                except P.Malformed:
                    self.cut = True  # a malformed line cuts the pulse under way
                    continue
                if kind in (P.START, P.STOP):
                    self.running = kind == P.START
                    self.asked = set()
                    self.cut = True
                elif kind == P.WIDTH:
                    self.asked.add(f[1])
            elif what == "valve" and detail:
                assert self.running, "the valve opened outside a session"
                low, high = self.cfg["min_width_us"], self.cfg["max_width_us"]
                allowed = {w for w in self.asked if low <= w <= high}  # rule 2
                self.pulse = (t, allowed | {self.cfg["nominal_width_us"]}, high)
                self.cut = False
            elif what == "valve":
                self._closed(t)
        self.seen_events = len(hal.events)
        for _, (kind, f) in hal.out[self.seen_out :]:
            if kind == P.SET:
                self.cfg[f[0]] = int(f[1])
                if self.pulse:
                    t0, allowed, lowest_max = self.pulse
                    self.pulse = (t0, allowed, min(lowest_max, self.cfg["max_width_us"]))
            elif kind == P.ERROR and f[0] in ("watchdog", "limit", "internal"):
                self.running = self.running and f[0] == "internal"
                self.cut = True
        self.seen_out = len(hal.out)

    def _bound(self, t0):
        swing = 0.5 * 2 * math.pi / self.hal.w * 1e6 + 2 * TICK
        if t0 < 2.2 * 2 * math.pi / self.hal.w * 1e6:  # no period measured yet
            swing = max(swing, 1000 * self.cfg["min_interval_ms"])
        return min(self.pulse[2], CEILING_US, swing)

    def _closed(self, t):
        t0, allowed, _ = self.pulse
        width = t - t0
        assert width <= self._bound(t0) + TICK, (width, self.pulse)
        early = self.cfg["sample_us"] // 2 + TICK
        asked = any(w - early <= width <= w + TICK for w in allowed)
        cut = self.cut or any(w > width for w in allowed)
        assert asked or cut, f"a {width} us pulse: none of {sorted(allowed)} was asked"
        self.pulse = None

    def check(self):
        self._absorb()
        if self.hal.is_open:
            assert self.running, "the valve is open outside a session"
            assert self.hal.t - self.pulse[0] <= self._bound(self.pulse[0]) + TICK


def _drive(script):
    """Swing for 2 s (the device measures the period), set the width limits a session
    would (min <= nominal <= max, drawn) and START; then each step: its lines at once,
    then its wait (heartbeats and answers to peaks as it says), the checks every tick."""
    limits, steps = script
    hal = SwingHAL()
    dev = Device(hal)
    check = _Checker(dev, hal)
    _tick_until(dev, hal, 2_000_000, heartbeat=False)
    keys = ["max_width_us", "nominal_width_us", "min_width_us"]
    for key, value in zip(keys, limits[::-1], strict=True):
        hal.inbox.append(P.encode(P.CONFIG, key, value))
    hal.inbox.append(P.encode(P.START))
    for wait, lines, answer, alive in steps:
        for line in lines:
            if line == "start":
                line = P.encode(P.START)
            elif line == "stop":
                line = P.encode(P.STOP)
            elif line == "hb":
                line = P.encode(P.HEARTBEAT, 1)
            elif isinstance(line, tuple):  # a width for a peak near the last one
                line = P.encode(P.WIDTH, max(0, dev.seq + line[1]), line[2])
            hal.inbox.append(line)
        seen = len(hal.out)
        for _ in range(wait):
            hal.t += TICK
            if alive and hal.t % 100_000 == 0:
                hal.inbox.append(P.encode(P.HEARTBEAT, 1))
            dev.tick(hal.t)  # never raises: rule 6
            check.check()
            for _, (kind, f) in hal.out[seen:]:
                if kind == P.PEAK and answer is not None:
                    hal.inbox.append(P.encode(P.WIDTH, f[0], answer))
            seen = len(hal.out)
    assert dev.internal == 0


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(SCRIPT)
def test_random_sequences_keep_the_invariants(script):  # 400 examples: the long one below
    _drive(script)


@pytest.mark.slow
@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(SCRIPT)
def test_random_sequences_keep_the_invariants_long(script):
    _drive(script)


# --- the host -------------------------------------------------------------------------
def _cycle_with_period(period):
    import dataclasses

    c = pj.find_limit_cycle(pj.Pulse(1.5e5, 0.4e5, 0.1))
    return dataclasses.replace(c, period=period)


def test_the_host_sends_a_saturated_width_inside_its_limit():
    """One conversion (P.clamp_us): T_F/2 = 441234.7 us floors to the limit 441234; a
    width saturated at T_F/2 is sent as 441234, never 441235 (which the device refuses
    and fires the nominal instead)."""
    c = _cycle_with_period(0.8824694)

    class Greedy:
        def on_peak(self, theta):
            return 10.0

    session = RigSession("loop://", c, Greedy())
    assert session.limits_us == (0, 441234)
    width, saturated = session.next_width(c.amplitude_rad, c.pulse.width)
    assert saturated and P.clamp_us(width, *session.limits_us) == 441234
    session._handle(P.PEAK, [3, 1_000_000, 100_000, 100_000])
    sent = session.ser.read(200).decode()
    assert P.decode(sent) == (P.WIDTH, [3, 441234])
    for s, want in ((0.4412345, 441234), (0.4412344, 441234), (-1.0, 0), (0.0000004, 0),
                    (0.1, 100000), (0.4412335, 441234)):  # fmt: skip
        assert P.clamp_us(s, 0, 441234) == want, s
    session.ser.close()


def _configured_sessions(seeds, drop, corrupt):
    """(what the host configured, what the device holds) for sessions over a lossy link."""
    from pamjoint.rig import RigSimulator

    out = []
    for seed in seeds:
        sim = RigSimulator(pj.Pulse(1.5e5, 0.4e5, 0.1), drop=drop, corrupt=corrupt, seed=seed,
                           latency=0.004, jitter=0.002)  # fmt: skip
        sim.start()
        try:
            # a dropped line costs the host one reply_timeout: 0.25 s is 40 times the link's delay
            with RigSession(sim.port, sim.cycle, heartbeat=0.1, reply_timeout=0.25) as session:
                session.configure(watchdog_ms=1000 + seed, log_every=5)
                session.start()
                want = {
                    "min_width_us": 0,
                    "max_width_us": int(0.5e6 * sim.cycle.period),
                    "nominal_width_us": 100_000,
                    "dead_time_us": 5000,
                    "watchdog_ms": 1000 + seed,
                    "log_every": 5,
                }
                out.append((want, {k: sim.device.cfg[k] for k in want}, sim.device.state))
        finally:
            sim.stop()
    return out


@pytest.mark.parametrize("seeds", [range(2), pytest.param(range(2, 8), marks=pytest.mark.slow)])
def test_a_session_starts_only_with_every_setting_confirmed(seeds):
    """Under 5 % dropped and 5 % corrupted lines each way, every setting the session
    started with is the one the host sent: a setting is confirmed by SET with its key and
    value, never by another line."""
    for want, held, state in _configured_sessions(seeds, 0.05, 0.05):
        assert held == want and state == "running"


def test_a_refused_setting_ends_the_session_before_it_starts():
    from pamjoint.rig import RigError, RigSimulator

    sim = RigSimulator(pj.Pulse(1.5e5, 0.4e5, 0.1), latency=0.002, jitter=0.001).start()
    try:
        with RigSession(sim.port, sim.cycle) as session:
            with pytest.raises(RigError, match=r"refused watchdog_ms=20: allowed 50\.\.10000"):
                session.configure(watchdog_ms=20)
        assert sim.device.state == "idle"
    finally:
        sim.stop()


def test_a_status_line_confirms_no_setting():
    """A device that answers every line with a status (here: one that applies nothing)
    never gets a session started: only SET,key,value confirms CFG,key,value."""
    import os
    import threading
    import tty

    from pamjoint.rig import RigError

    master, slave = os.openpty()
    tty.setraw(slave)
    stop = threading.Event()

    def deaf_device():
        buf, state = b"", "idle"
        while not stop.is_set():
            import select

            if not select.select([master], [], [], 0.05)[0]:
                continue
            buf += os.read(master, 1024)
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                kind, _ = P.decode(line.decode())
                state = {P.START: "running", P.STOP: "idle"}.get(kind, state)
                os.write(master, P.encode(P.STATUS, state, 0, 0, 0).encode())

    device = threading.Thread(target=deaf_device, daemon=True)
    device.start()
    try:
        cycle = pj.find_limit_cycle(pj.Pulse(1.5e5, 0.4e5, 0.1))
        with RigSession(os.ttyname(slave), cycle, reply_timeout=0.2) as s:
            with pytest.raises(RigError, match="no answer to CFG after 5 tries of 0.2 s") as e:
                s.configure()
            assert e.value.status == "link-failed"
    finally:
        stop.set()
        device.join()
        os.close(master)
        os.close(slave)
