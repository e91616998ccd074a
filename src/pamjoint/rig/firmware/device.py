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

Safety, on the device itself: the valve closes and stays closed (until START) when the
host has been silent for ``watchdog_ms`` (only a valid line of a host's kind counts: the
device's own lines echoed back never feed the watchdog) or an angle or pressure limit is
passed; a malformed line cuts the pulse under way and is counted, never acted on; a width
outside [min_width_us, max_width_us], answering another peak than the last one reported,
or arriving once the pulse it is for has started, is rejected and counted, never fired;
every setting has its range (``RANGES``: a value outside it is refused, with the range);
and the loop closes the valve on any exception before it ends.
"""

try:
    from pamjoint.rig.firmware import protocol as P
except ImportError:  # on the board: the files side by side
    import protocol as P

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
    "nominal_width_us": (0, 2000000),
    "min_width_us": (0, 2000000),
    "max_width_us": (0, 2000000),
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


class Device:
    def __init__(self, hal):
        self.hal = hal
        self.cfg = dict(DEFAULTS)
        self.state = "idle"  # idle, running, halted (watchdog), fault (a limit)
        self.seq = 0
        self.rejected = 0
        self.faults = 0
        self.stale = 0  # pulses fired with the nominal width (no answer in time)
        self.next_width = None
        self.last_host = hal.ticks_us()
        self.valve_on = False
        self.pulse_end = 0
        self.fired = False  # this half-swing's pulse was fired
        self.opened_for = 0  # the peak the last pulse opened was for
        self.width_fired = 0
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
        if kind not in P.HOST_KINDS:  # a device's line (an echo): never an answer, no reply
            self.rejected += 1
            return
        self.last_host = t
        if kind == P.WIDTH:
            self._width(f)
        elif kind == P.CONFIG:
            self._configure(f)
        elif kind == P.START:
            self.state = "running"
        elif kind == P.STOP:
            self._close()
            self.state = "idle"
        elif kind == P.ASK:
            self.send(P.STATUS, self.state, self.seq, self.rejected, self.faults)

    def _width(self, f):
        """W,seq,width: the width of the pulse at peak seq + 1, taken only while that
        pulse has not started (a late answer is never fired at a later peak)."""
        seq, width = f
        why = None
        if seq != self.seq:
            why = "not the last peak"
        elif self.opened_for == seq + 1:
            why = "too late"
        elif not self.cfg["min_width_us"] <= width <= self.cfg["max_width_us"]:
            why = "out of range"
        if why is None:
            self.next_width = width
        else:
            self.rejected += 1
            self.send(P.ERROR, "rejected", "W " + str(seq) + " " + str(width) + " " + why)

    def _configure(self, f):
        if len(f) != 2 or f[0] not in RANGES:
            self.rejected += 1
            self.send(P.ERROR, "rejected", "CFG unknown key")
            return
        key = f[0]
        low, high = RANGES[key]
        try:
            value = int(f[1])
        except ValueError:
            value = None
        if value is None or not low <= value <= high or str(value) != f[1]:
            self.rejected += 1
            self.send(P.ERROR, "rejected", "CFG " + key + " " + str(low) + ".." + str(high))
            return
        self.cfg[key] = value
        self.send(P.STATUS, self.state, self.seq, self.rejected, self.faults)

    # --- one sample ----------------------------------------------------------------
    def tick(self, t):
        while True:
            line = self.hal.read_line()
            if line is None:
                break
            self.receive(line, t)
        theta, omega, p = self.hal.read()
        if self.state == "running":
            self._safety(t, theta, p)
        self._detect(t, theta, omega)
        if self.valve_on and t >= self.pulse_end - self.cfg["sample_us"] // 2:
            self._close()  # the sample nearest the pulse's end: no bias in the width
        self.ticks += 1
        if self.state == "running" and self.ticks % self.cfg["log_every"] == 0:
            self.send(P.SAMPLE, t, int(theta * 1e6), int(omega * 1e6), int(p))

    def _safety(self, t, theta, p):
        if abs(theta) * 1e6 > self.cfg["angle_limit_urad"] or p > self.cfg["pressure_limit_pa"]:
            self._halt("fault", "limit")
        elif t - self.last_host > 1000 * self.cfg["watchdog_ms"]:
            self._halt("halted", "watchdog")

    def _halt(self, state, why):
        self._close()
        self.state = state
        self.faults += 1
        self.send(P.ERROR, why, self.seq)

    def _close(self):
        self.valve_on = False
        self.hal.valve(False)

    def _open(self, t):
        width = self.next_width
        if width is None:
            width = self.cfg["nominal_width_us"]
            self.stale += 1
        self.next_width = None
        self.fired = True
        self.opened_for = self.seq + 1
        self.width_fired = width
        if width > 0:
            self.valve_on = True
            self.pulse_end = t + width
            self.hal.valve(True)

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
