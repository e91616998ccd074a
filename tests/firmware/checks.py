"""The firmware's own checks, run by MicroPython (the interpreter of the board) and by
CPython: ``micropython checks.py`` in a folder holding the firmware as ``pamjoint rig
firmware`` writes it. The protocol (CRC-16, encode/decode, what is malformed, the width
conversion), the device's state machine and the safety rules of ``device.py``, case by
case and over pseudo-random sequences of lines (a generator of its own: MicroPython's
``random`` differs by port). Prints ``firmware checks: N passed`` or raises.

Written for MicroPython: no dataclasses, typing or pytest; plain asserts.
"""

import math

import protocol as P
from device import CEILING_US, DEFAULTS, LINES_PER_TICK, RANGES, Device
from swing import TICK, SwingHAL, line, run, running, until_open, widths_after

passed = []


def check(fn):
    fn()
    passed.append(fn.__name__)
    return fn


def malformed(text):
    try:
        P.decode(text)
    except P.Malformed:
        return True
    return False


# --- the protocol ----------------------------------------------------------------------
@check
def crc16_check_value():
    assert P.crc16("123456789") == 0x29B1


@check
def round_trip():
    for kind, fields in (
        (P.WIDTH, [3, 100000]),
        (P.PEAK, [1, 2, -3, 4]),
        (P.HEARTBEAT, [7]),
        (P.SET, ["max_width_us", "440000"]),
        (P.START, []),
    ):
        k, f = P.decode(P.encode(kind, *fields))
        assert k == kind and [str(x) for x in f] == [str(x) for x in fields], (k, f)


@check
def malformed_lines():
    good = P.encode(P.WIDTH, 1, 150000)
    assert not malformed(good)
    for bad in (
        good.replace("150000", "150400"),
        line("W,1,+5"),
        line("W,1,05"),
        line("W,1,\u00b2"),
        line("W,1,\u0661\u0662"),
        line("HB,1\x00"),
        line("Q,1"),
        "$W,1*00\n",
        "W,1,2\n",
        "$" + "W" * 120 + "*0000\n",
    ):
        assert malformed(bad), bad


@check
def one_width_conversion():
    for s, want in (
        (0.4412345, 441234),
        (0.4412344, 441234),
        (-1.0, 0),
        (0.0000004, 0),
        (0.1, 100000),
        (10.0, 441234),
    ):
        assert P.clamp_us(s, 0, 441234) == want, (s, P.clamp_us(s, 0, 441234))


# --- the device's rules ------------------------------------------------------------------
@check
def rule_1_stop_discards_a_pending_width():
    hal, dev = running()
    dev.receive(P.encode(P.WIDTH, dev.seq, 350000), hal.t)
    for text in (
        P.encode(P.STOP),
        P.encode(P.CONFIG, "nominal_width_us", 20000),
        P.encode(P.START),
    ):
        dev.receive(text, hal.t)
    t = hal.t
    run(dev, hal, t + 2000000)
    widths = widths_after(hal, t)
    assert widths and set(widths) == {20000}, widths


@check
def rule_2_limits_in_force_when_it_fires():
    hal, dev = running()
    dev.receive(P.encode(P.WIDTH, dev.seq, 400000), hal.t)
    assert dev.next_width == 400000
    dev.receive(P.encode(P.CONFIG, "max_width_us", 100000), hal.t)
    t = hal.t
    run(dev, hal, t + 2000000)
    widths = widths_after(hal, t)
    assert widths and max(widths) <= 100000, widths


@check
def rules_3_and_4_no_setting_holds_the_valve_open():
    hal = SwingHAL()
    dev = Device(hal)
    dev.receive(P.encode(P.CONFIG, "max_width_us", 100000), 0)
    dev.receive(P.encode(P.CONFIG, "nominal_width_us", 200000), 0)
    assert hal.out[-1][1] == (P.ERROR, ["refused", "nominal_width_us", "0..100000", "200000"])
    dev.receive(P.encode(P.CONFIG, "min_width_us", 150000), 0)
    assert hal.out[-1][1][1][:2] == ["refused", "min_width_us"]
    dev.receive(P.encode(P.CONFIG, "max_width_us", CEILING_US), 0)
    dev.receive(P.encode(P.CONFIG, "nominal_width_us", CEILING_US), 0)
    dev.receive(P.encode(P.START), 0)
    run(dev, hal, 12000000, answer=CEILING_US)
    half = 0.5 * 2 * math.pi / hal.w * 1e6
    widths = [b - a for a, b in hal.pulses()]
    assert len(widths) >= 10 and max(widths) <= half + 2 * TICK, widths


@check
def rule_5_the_close_comes_first():
    hal, dev = running()
    opened = until_open(dev, hal)
    while hal.t + TICK < opened + DEFAULTS["nominal_width_us"] - TICK // 2:
        hal.t += TICK
        dev.tick(hal.t)
    hal.inbox.extend(P.encode(P.HEARTBEAT, k) for k in range(300))
    hal.t += TICK
    start = len(hal.events)
    dev.tick(hal.t)
    tick = hal.events[start:]
    closed = [i for i, e in enumerate(tick) if e[1] == "valve" and e[2] is False]
    reads = [i for i, e in enumerate(tick) if e[1] == "line"]
    assert closed and closed[0] < reads[0]
    assert 300 - len(hal.inbox) <= LINES_PER_TICK


@check
def rule_6_input_never_stops_the_loop():
    hal, dev = running()
    for body in ("W,1,\u00b2", "W,1,\u0661\u0662", "CFG,watchdog_ms,\u0661\u0665", "ST,\u00e9"):
        dev.receive(line(body), hal.t)
        assert hal.out[-1][1][0] == P.ERROR and hal.out[-1][1][1][0] == "malformed"
    assert dev.internal == 0


@check
def every_setting_out_of_range_is_refused():
    for key in sorted(RANGES):
        hal = SwingHAL()
        dev = Device(hal)
        low, high = dev.allowed(key)
        for value in (low - 1, high + 1, "1.5", "+5"):
            before = dict(dev.cfg)
            dev.receive(P.encode(P.CONFIG, key, value), 0)
            assert dev.cfg == before and hal.out[-1][1][1][:2] == ["refused", key], (key, value)
        dev.receive(P.encode(P.CONFIG, key, high), 0)
        assert hal.out[-1][1] == (P.SET, [key, str(high)]) and dev.cfg[key] == high


@check
def the_watchdog_closes_the_valve():
    hal, dev = running()
    until_open(dev, hal)
    run(dev, hal, hal.t + 3 * 1000 * DEFAULTS["watchdog_ms"], heartbeat=False)
    assert dev.state == "halted" and not hal.is_open


# --- pseudo-random sequences ----------------------------------------------------------
class Rand:
    """A 64-bit LCG (Knuth's MMIX constants): the same sequence on every interpreter."""

    def __init__(self, seed):
        self.s = seed & 0xFFFFFFFFFFFFFFFF

    def below(self, n):
        self.s = (self.s * 6364136223846793005 + 1442695040888963407) & 0xFFFFFFFFFFFFFFFF
        return (self.s >> 33) % n


WIDTHS = (
    0,
    1,
    20000,
    100000,
    350000,
    440000,
    500000,
    800000,
    999999,
    CEILING_US,
    CEILING_US + 1,
    -5,
)
KEYS = sorted(RANGES)


def random_line(r, dev):
    k = r.below(10)
    if k < 2:
        return P.encode(P.START)
    if k == 2:
        return P.encode(P.STOP)
    if k < 5:
        return P.encode(P.WIDTH, max(0, dev.seq + r.below(3) - 1), WIDTHS[r.below(len(WIDTHS))])
    if k < 8:
        key = (
            ("min_width_us", "nominal_width_us", "max_width_us")[r.below(3)]
            if r.below(2)
            else KEYS[r.below(len(KEYS))]
        )
        low, high = RANGES[key]
        value = (
            WIDTHS[r.below(len(WIDTHS))]
            if key.endswith("width_us")
            else low + r.below(high - low + 1)
        )
        if key == "min_interval_ms":
            value = min(value, 400)
        if key == "sample_us":
            value = min(value, 5000)
        return P.encode(P.CONFIG, key, value)
    if k == 8:
        return P.encode(P.HEARTBEAT, 1)
    return line("".join(chr(32 + r.below(95)) for _ in range(r.below(20))))


def random_sequences_keep_the_invariants(sequences):
    for seed in range(sequences):
        r = Rand(seed)
        hal = SwingHAL()
        dev = Device(hal)
        run(dev, hal, 2000000, heartbeat=False)
        opened, lowest_max = None, None
        for _ in range(6):
            for _ in range(1 + r.below(4)):
                hal.inbox.append(random_line(r, dev))
            for _ in range(r.below(1500)):
                hal.t += TICK
                if hal.t % 100000 == 0:
                    hal.inbox.append(P.encode(P.HEARTBEAT, 1))
                dev.tick(hal.t)
                if hal.is_open:
                    if opened is None:
                        opened, lowest_max = hal.t, dev.cfg["max_width_us"]
                        assert dev.state == "running", "open outside a session"
                    lowest_max = min(lowest_max, dev.cfg["max_width_us"])
                    bound = min(lowest_max, CEILING_US, 0.5 * 2 * math.pi / hal.w * 1e6 + 2 * TICK)
                    assert hal.t - opened <= bound + TICK, (seed, hal.t - opened, bound)
                else:
                    opened = None
        assert dev.internal == 0


import sys  # noqa: E402 - the number of sequences: an argument

random_sequences_keep_the_invariants(int(sys.argv[1]) if len(sys.argv) > 1 else 20)
passed.append("random_sequences_keep_the_invariants")
print("firmware checks:", len(passed), "passed")
