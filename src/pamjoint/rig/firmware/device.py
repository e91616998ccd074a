"""The rig's device logic: peak detection, the valve's timing and the safety rules.

Runs on the board under MicroPython (``main.py`` gives it the board's HAL) and under
CPython in pamjoint's rig simulator and tests (a simulated HAL). The HAL is five calls:
``ticks_us()`` (a counter that does not wrap), ``read()`` -> (theta [rad], omega
[rad/s], pressure [Pa]), ``valve(on)``, ``read_line()`` (a received line or None, never
blocking) and ``write(text)``.

Peak detection works on the least-squares line through the last 32 rate samples (the
gyro's noise averaged out): the detector arms on the positive side of the swing when the
fitted rate exceeds +hysteresis, and reports the peak when it reaches zero (the time where
the line crosses zero, the peak angle the value there of the least-squares parabola
through the last 40 angle samples: finer than the encoder's step); nothing is reported
within ``min_interval_ms`` of the last peak. Dead time: the valve is commanded
open when the fitted rate, extrapolated by its slope, would reach zero within the valve's
dead time, so that the air arrives at the peak; opening and closing fall on the samples
nearest their times, so that neither the pulse's start nor its width is biased by the
sampling.

The rules, as invariants (``tests/test_safety.py`` checks them after every tick of random
sequences of lines, settings and timings):

1. A width belongs to its session. A ``W`` is taken only while running, as the answer to
   the last peak reported and before the pulse it is for has opened; START and STOP
   discard whatever is pending, so a session fires only what was asked in it.
2. A width fires only inside the limits in force when it fires: ``min_width_us <= width
   <= max_width_us`` at the instant the valve opens (else the nominal fires, and the
   width is counted rejected).
3. The valve's open time is bounded. A pulse ends at the earliest of its width,
   ``max_width_us``, half the swing's last period (measured between turning points of
   one side, every one counted; before a period is measured: ``min_interval_ms``, the
   soonest the next peak can be reported) and ``CEILING_US``,
   fixed here; the bound is read again at every tick and after every line, and the
   lowest bound in force while the pulse is open holds to its end (a limit lowered and
   raised again still cuts it; counted in ``cut``).
4. The settings agree: ``min_width_us <= nominal_width_us <= max_width_us <= CEILING_US``
   holds at all times; a ``CFG`` that would break it, falls outside its range
   (``RANGES``), is not a plain integer or names no setting is refused with
   ``ER,refused,key,low..high,value``; an applied one is confirmed with ``SET,key,value``.
5. The close comes first: each tick ends a pulse that is due before it reads any line,
   and reads at most ``LINES_PER_TICK`` lines.
6. Input never stops the loop: a line that is not a well-formed message is ``Malformed``
   (answered ``ER,malformed``, counted, and it cuts the pulse under way); anything else
   that goes wrong with a line closes the valve and is answered ``ER,internal``.

Besides: the valve closes and stays closed (until START) when the host has been silent
for ``watchdog_ms`` (only a valid line of a host's kind counts: the device's own lines
echoed back never feed the watchdog) or an angle or pressure limit is passed; and the
loop closes the valve on any exception before it ends.
"""

try:
    from . import protocol as P
except ImportError:  # on the board: the files side by side
    import protocol as P

CEILING_US = 1000000  # no pulse is longer, whatever the settings: change it here, on purpose
LINES_PER_TICK = 4  # lines read per sample at most (115200 baud brings under one a sample)
DEFAULTS = {
    "nominal_width_us": 100000,
    "min_width_us": 0,
    "max_width_us": 440000,
    "dead_time_us": 5000,
    "watchdog_ms": 1500,
    "min_interval_ms": 300,
    "hysteresis_urad_s": 30000,
    "angle_limit_urad": 2000000,
    "pressure_limit_pa": 400000,
    "log_every": 10,
    "sample_us": 1000,
}
RANGES = {  # the allowed [low, high] of each setting
    "nominal_width_us": (0, CEILING_US),
    "min_width_us": (0, CEILING_US),
    "max_width_us": (0, CEILING_US),
    "dead_time_us": (0, 200000),
    "watchdog_ms": (50, 10000),
    "min_interval_ms": (10, 10000),
    "hysteresis_urad_s": (0, 10000000),
    "angle_limit_urad": (1000, 3141593),
    "pressure_limit_pa": (0, 2000000),
    "log_every": (1, 100000),
    "sample_us": (100, 100000),
}
SLOPE_SAMPLES = 32  # samples of omega for its slope (noise in the slope falls as n^-1.5)
ANGLE_SAMPLES = 40  # samples of the angle for the peak's parabola


WIDTH_KEYS = ("min_width_us", "nominal_width_us", "max_width_us")  # in this order


class Device:
    def __init__(self, hal):
        self.hal = hal
        self.cfg = dict(DEFAULTS)
        self.state = "idle"  # idle, running, halted (watchdog), fault (a limit)
        self.seq = 0
        self.rejected = 0
        self.faults = 0
        self.stale = 0  # pulses fired with the nominal width (no answer in time)
        self.cut = 0  # pulses ended early by the bound of rule 3
        self.internal = 0  # lines that raised inside the device (rule 6): never expected
        self.next_width = None
        self.last_host = hal.ticks_us()
        self.valve_on = False
        self.opened_at = 0
        self.pulse_width = 0  # the width the pulse under way ends at (cut by rule 3)
        self.pulse_cut = False
        self.fired = False  # this half-swing's pulse was fired
        self.opened_for = 0  # the peak the last pulse opened was for
        self.width_fired = 0
        self.period_us = 0  # the swing's last period (0: not measured yet)
        self.turns = []  # the last three turning points' times (the rate's sign changes)
        self.rate_sign = 0
        self.armed = False
        self.peak_angle = -1e9
        self.last_peak = -(10**12)
        self.hist_t = []
        self.hist_w = []
        self.hist_a = []
        self.ticks = 0
        hal.valve(False)
        self.send(P.HELLO, P.VERSION, "pamjoint-rig")

    # --- lines ---------------------------------------------------------------------
    def send(self, kind, *fields):
        self.hal.write(P.encode(kind, *fields))

    def receive(self, line, t):
        try:
            kind, f = P.decode(line)
        except P.Malformed as exc:
            self.rejected += 1
            self._close()  # cut the pulse under way
            self.send(P.ERROR, "malformed", str(exc))
            return
        except Exception:  # noqa: BLE001 - rule 6: input never stops the loop
            self._internal()
            return
        if kind not in P.HOST_KINDS:  # a device's line (an echo): never an answer, no reply
            self.rejected += 1
            return
        self.last_host = t
        try:
            self._command(kind, f)
        except Exception:  # noqa: BLE001 - rule 6
            self._internal()
        self._end_pulse(t)  # rule 3: a bound lowered by this line cuts the pulse now

    def _internal(self):
        self.internal += 1
        self.rejected += 1
        self._close()
        self.send(P.ERROR, "internal", self.seq)

    def _command(self, kind, f):
        if kind == P.WIDTH:
            self._width(f)
        elif kind == P.CONFIG:
            self._configure(f)
        elif kind == P.START:
            self.next_width = None  # rule 1: a session starts from its own settings
            self.state = "running"
        elif kind == P.STOP:
            self._close()
            self.next_width = None  # rule 1: nothing pending outlives its session
            self.state = "idle"
        elif kind == P.ASK:
            self.send(P.STATUS, self.state, self.seq, self.rejected, self.faults)

    def _reject_width(self, seq, width, why):
        self.rejected += 1
        self.send(P.ERROR, "rejected", "W " + str(seq) + " " + str(width) + " " + why)

    def _width(self, f):
        """W,seq,width: the width of the pulse at peak seq + 1, taken only while running
        and while that pulse has not started (a late answer is never fired later)."""
        seq, width = f
        if self.state != "running":
            self._reject_width(seq, width, "not running")
        elif seq != self.seq:
            self._reject_width(seq, width, "not the last peak")
        elif self.opened_for == seq + 1:
            self._reject_width(seq, width, "too late")
        elif not self._in_limits(width):
            self._reject_width(seq, width, "out of range")
        else:
            self.next_width = width

    def _in_limits(self, width):
        return self.cfg["min_width_us"] <= width <= self.cfg["max_width_us"]

    def allowed(self, key):
        """The [low, high] a setting may take now: its range, and for the width limits
        what keeps min <= nominal <= max (rule 4)."""
        low, high = RANGES[key]
        if key in WIDTH_KEYS:
            i = WIDTH_KEYS.index(key)
            if i > 0:
                low = max(low, self.cfg[WIDTH_KEYS[i - 1]])
            if i < 2:
                high = min(high, self.cfg[WIDTH_KEYS[i + 1]])
        return low, high

    def _configure(self, f):
        if len(f) != 2 or f[0] not in RANGES:
            self.rejected += 1
            key = f[0] if f and f[0] in RANGES else "?"
            self.send(P.ERROR, "refused", key, "unknown setting", ",".join(f))
            return
        key = f[0]
        low, high = self.allowed(key)
        value = P.integer(f[1])
        if value is None or not low <= value <= high:
            self.rejected += 1
            self.send(P.ERROR, "refused", key, str(low) + ".." + str(high), f[1])
            return
        self.cfg[key] = value
        self.send(P.SET, key, value)

    # --- one sample ----------------------------------------------------------------
    def tick(self, t):
        self._end_pulse(t)  # rule 5: the close first
        for _ in range(LINES_PER_TICK):
            line = self.hal.read_line()
            if line is None:
                break
            self.receive(line, t)
        theta, omega, p = self.hal.read()
        if self.state == "running":
            self._safety(t, theta, p)
        self._detect(t, theta, omega)
        self.ticks += 1
        if self.state == "running" and self.ticks % self.cfg["log_every"] == 0:
            self.send(P.SAMPLE, t, int(theta * 1e6), int(omega * 1e6), int(p))

    def bound_us(self):
        """The longest a pulse may stay open now (rule 3)."""
        swing = self.period_us // 2 if self.period_us else 1000 * self.cfg["min_interval_ms"]
        return min(self.cfg["max_width_us"], swing, CEILING_US)

    def _end_pulse(self, t):
        if not self.valve_on:
            return
        bound = self.bound_us()
        if self.pulse_width > bound:  # rule 3: the lowest bound while open holds to the end
            self.pulse_width = self.width_fired = bound
            self.pulse_cut = True
        # the sample nearest the pulse's end: no bias in the width
        if t >= self.opened_at + self.pulse_width - self.cfg["sample_us"] // 2:
            if self.pulse_cut:
                self.cut += 1
            self._close()

    def _safety(self, t, theta, p):
        if abs(theta) * 1e6 > self.cfg["angle_limit_urad"] or p > self.cfg["pressure_limit_pa"]:
            self._halt("fault", "limit")
        elif t - self.last_host > 1000 * self.cfg["watchdog_ms"]:
            self._halt("halted", "watchdog")

    def _halt(self, state, why):
        self._close()
        self.next_width = None
        self.state = state
        self.faults += 1
        self.send(P.ERROR, why, self.seq)

    def _close(self):
        self.valve_on = False
        self.hal.valve(False)

    def _open(self, t):
        width = self.next_width
        self.next_width = None
        if width is None:
            width = self.cfg["nominal_width_us"]
            self.stale += 1
        elif not self._in_limits(width):  # rule 2: the limits in force now
            self._reject_width(self.seq, width, "out of range")
            width = self.cfg["nominal_width_us"]
        self.fired = True
        self.opened_for = self.seq + 1
        self.width_fired = min(width, self.bound_us())
        if width > 0:
            self.valve_on = True
            self.opened_at = t
            self.pulse_width = width
            self.pulse_cut = False
            self.hal.valve(True)
            self._end_pulse(t)

    def _fit(self):
        """(mean time, mean rate, slope) of the least-squares line through the last
        samples of the rate: the detector works on it, not on single noisy samples."""
        n = len(self.hist_t)
        mt = sum(self.hist_t) / n
        mw = sum(self.hist_w) / n
        num = den = 0.0
        for a, b in zip(self.hist_t, self.hist_w):
            num += (a - mt) * (b - mw)
            den += (a - mt) * (a - mt)
        return mt, mw, (num / den if den > 0 else 0.0)

    def _peak_angle(self, tz):
        """The angle at tz from the least-squares parabola through the last angle samples
        (finer than the encoder's step: the swing moves across many steps meanwhile)."""
        n = len(self.hist_a)
        if n < 5:
            return self.peak_angle
        m = [[0.0] * 4 for _ in range(3)]  # normal equations of a + b s + c s^2
        for ts, th in self.hist_a:
            s = (ts - tz) * 1e-3  # ms
            row = (1.0, s, s * s)
            for i in range(3):
                for j in range(3):
                    m[i][j] += row[i] * row[j]
                m[i][3] += row[i] * th
        for i in range(3):  # Gauss-Jordan elimination
            piv = m[i][i]
            if piv == 0.0:
                return self.peak_angle
            for j in range(4):
                m[i][j] /= piv
            for k in range(3):
                if k != i:
                    f = m[k][i]
                    for j in range(4):
                        m[k][j] -= f * m[i][j]
        return m[0][3]

    def _turn(self, t, rate, mt, mw, slope):
        """The swing's period from its turning points (each sign change of the fitted rate
        past the hysteresis, either side, timed where the fitted line crosses zero): every
        peak counts, whatever min_interval_ms lets the detector report."""
        hyst = self.cfg["hysteresis_urad_s"] * 1e-6
        sign = 1 if rate > hyst else -1 if rate < -hyst else 0
        if sign == 0 or sign == self.rate_sign:
            return
        if self.rate_sign != 0:
            tz = mt - mw / slope if slope != 0.0 else t
            self.turns.append(tz if t - 1000000 < tz <= t else t)
            if len(self.turns) > 3:
                self.turns.pop(0)
            if len(self.turns) == 3:
                self.period_us = int(self.turns[2] - self.turns[0])  # two turns of one side
        self.rate_sign = sign

    def _detect(self, t, theta, omega):
        self.hist_t.append(t)
        self.hist_w.append(omega)
        self.hist_a.append((t, theta))
        if len(self.hist_t) > SLOPE_SAMPLES:
            self.hist_t.pop(0)
            self.hist_w.pop(0)
        if len(self.hist_a) > ANGLE_SAMPLES:
            self.hist_a.pop(0)
        if len(self.hist_t) < 3:
            return
        mt, mw, slope = self._fit()
        rate = mw + slope * (t - mt)  # the fitted rate now
        self._turn(t, rate, mt, mw, slope)
        quiet = t - self.last_peak < 1000 * self.cfg["min_interval_ms"]
        if (
            not self.armed
            and not quiet
            and theta > 0
            and rate * 1e6 > self.cfg["hysteresis_urad_s"]
        ):
            self.armed = True  # on the positive side, swinging up: a peak comes
            self.fired = False
            self.peak_angle = theta
        if not self.armed:
            return
        self.peak_angle = max(self.peak_angle, theta)
        running = self.state == "running"
        lead = self.cfg["dead_time_us"] + self.cfg["sample_us"] // 2  # the nearest sample
        if running and not self.fired and rate + slope * lead <= 0.0:
            self._open(t)  # the air arrives a dead time later: at the peak
        if rate <= 0.0:
            tz = mt - mw / slope if slope < 0.0 else t  # where the fitted rate is zero
            self.armed = False
            self.last_peak = t
            if running:
                if not self.fired:
                    self._open(t)
                self.seq += 1
                angle = self._peak_angle(tz)
                self.send(P.PEAK, self.seq, int(tz), int(angle * 1e6), self.width_fired)

    # --- on the board ------------------------------------------------------------------
    def run(self):
        """Sample forever at the configured period (the board's main loop). Whatever
        ends it (an exception, Ctrl-C on the REPL), the valve is closed first."""
        try:
            t_next = self.hal.ticks_us()
            while True:
                self.tick(self.hal.ticks_us())
                t_next += self.cfg["sample_us"]
                self.hal.sleep_until(t_next)
        finally:
            self._close()
            self.state = "fault"
