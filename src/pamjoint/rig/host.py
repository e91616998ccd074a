"""The host side of a rig: one decision per swing over a serial link.

:class:`RigSession` opens the device's port (pyserial), configures it, and answers every
peak the device reports with the width of the next pulse: any controller of
:mod:`pamjoint.analysis.control` (``on_peak(theta) -> width``) plugs in unchanged. Because the
answer is for the *next* pulse, the session hands the controller the next peak as the
linearised map predicts it from this one and the width just fired,
theta_{n+1} ~ Theta_F + J_00 (theta_n - Theta_F) + dP/d(dt) (dt_n - dt_N),
so a dead-beat law stays dead-beat, one cycle later. The samples the device streams are
written to a measurement CSV that :func:`pamjoint.compare` and ``fit-damping`` read, and
every cycle to a second CSV (peak, width, saturated).
"""

from __future__ import annotations

import csv
import math
import time
from dataclasses import dataclass

from ..analysis.limit_cycle import LimitCycle
from ..errors import OutcomeError
from ..outputs import Output, check_output, csv_header
from ..validate import check_controller, check_count, check_instance, check_number
from .firmware import protocol as P

__all__ = ["RigSession", "RigError", "CycleRecord"]


class RigError(OutcomeError):
    """The session could not go on: the device did not answer (``link-failed``), speaks
    another protocol version (``wrong-protocol``), refused a setting (``refused``), or
    stopped firing on its own (``halted`` by its watchdog, ``fault`` at a limit). The
    command line exits 1 with the reason."""


TRIES = 5  # sends of a command before the link is called failed
SILENCE_S = 2.0  # s without a line from a running device: the link has failed


def check_settings(*, baudrate=115200, heartbeat=0.25, dead_time=0.005, reply_timeout=1.0):
    """A session's own settings checked (a ParameterError names the first bad one) and
    returned as numbers, in this order: RigSession checks them as it is made, the command
    line before any work."""
    return (
        check_count("baudrate", baudrate, 50, 10**8),
        check_number("heartbeat", heartbeat, "s", high=60.0),
        check_number("dead_time", dead_time, "s", low_open=False, high=1.0),
        check_number("reply_timeout", reply_timeout, "s", high=60.0),
    )


def check_duration(duration) -> float:
    """A session's run length [s], checked."""
    return check_number("duration", duration, "s", high=1e7)


@dataclass
class CycleRecord:
    seq: int
    time_s: float
    peak_rad: float
    width_fired_s: float
    next_width_s: float
    saturated: bool


class _Log:
    """A session's CSV, written beside its target and moved in place when the session
    ends (a session that never recorded a row leaves what was there as it was)."""

    def __init__(self, path, columns, what, overwrite, option):
        self.out = Output(path, "measurement", overwrite=overwrite, option=option)
        self.file = open(self.out.tmp, "w", newline="")
        self.file.write(csv_header(columns, what) + "\n")
        self.writer = csv.writer(self.file)
        self.rows = 0

    def row(self, values, flush=False):
        self.writer.writerow(values)
        self.rows += 1
        if flush:
            self.file.flush()

    def close(self):
        if self.file.closed:
            return
        self.file.close()
        if self.rows:
            self.out.commit()
        else:
            self.out.discard()


class RigSession:
    """A session with a rig on ``port`` (a device path or a pyserial URL) around the
    limit cycle ``cycle``, with ``controller`` (None: the nominal width every pulse).

    ``log``: the measurement CSV of the samples (time_s, theta_rad, omega_rad_s,
    p_activation_pa); ``cycles_log``: one row per cycle. Each is a measurement: an existing
    file is replaced only with ``overwrite``, and only when the session has recorded
    something (it is written beside the target and moved in place when the session
    closes). ``status(record)`` is called at every peak (a live display).
    ``reply_timeout``: how long a command waits for its answer before it is sent again
    (TRIES sends in all; a serial link answers in milliseconds, the default 1 s leaves
    a slow board time)."""

    def __init__(
        self,
        port,
        cycle: LimitCycle,
        controller=None,
        *,
        baudrate=115200,
        log=None,
        cycles_log=None,
        status=None,
        heartbeat=0.25,
        dead_time=0.005,
        predict=True,
        overwrite=False,
        reply_timeout=1.0,
    ):
        import serial

        check_instance("cycle", cycle, LimitCycle)
        check_controller(controller)
        baudrate, heartbeat, dead_time, self.reply_timeout = check_settings(
            baudrate=baudrate, heartbeat=heartbeat, dead_time=dead_time, reply_timeout=reply_timeout
        )
        self.cycle, self.controller, self.status = cycle, controller, status
        self.heartbeat, self.predict, self.dead_time = heartbeat, predict, dead_time
        for path, name in ((log, "log"), (cycles_log, "cycles_log")):  # before the port
            if path is not None:
                check_output(path, "measurement", overwrite=overwrite, option=name)
        self.ser = serial.serial_for_url(port, baudrate=baudrate, timeout=0.02)
        self.records: list[CycleRecord] = []
        self.errors: list[str] = []
        self.rejected = 0  # lines from the device that failed their checksum
        self._logs = {}
        if log is not None:
            columns = ["time_s", "theta_rad", "omega_rad_s", "p_activation_pa"]
            self._logs["samples"] = _Log(log, columns, "a rig session's samples", overwrite, "log")
        if cycles_log is not None:
            columns = ["cycle", "time_s", "peak_rad", "width_fired_s", "next_width_s", "saturated"]
            what = "a rig session's cycles"
            self._logs["cycles"] = _Log(cycles_log, columns, what, overwrite, "cycles_log")
        self.limits_us = (0, int(1e6 * 0.5 * cycle.period))  # what configure() sets
        self._hb = 0
        self._t_hb = self._t_heard = 0.0
        self._buf = b""

    # --- lines --------------------------------------------------------------------
    def send(self, kind, *fields):
        self.ser.write(P.encode(kind, *fields).encode())

    def _lines(self):
        """Complete lines received so far (decoded; malformed ones counted; a device of
        another protocol version refused by name)."""
        self._buf += self.ser.read(self.ser.in_waiting or 1)
        while b"\n" in self._buf:
            raw, self._buf = self._buf.split(b"\n", 1)
            text = raw.decode(errors="replace")
            try:
                kind, f = P.decode(text)
            except P.Malformed:
                if P.version_1_line(text):
                    raise RigError(
                        f"the device speaks protocol version 1; this host speaks version "
                        f"{P.VERSION}: write this version's firmware (pamjoint rig firmware "
                        f"DIR) to the board",
                        "wrong-protocol",
                    ) from None
                self.rejected += 1
                continue
            self._t_heard = time.monotonic()
            if kind == P.HELLO and f[:1] != [str(P.VERSION)]:
                raise RigError(
                    f"the device speaks protocol version {','.join(f[:1])}; this host "
                    f"speaks version {P.VERSION}",
                    "wrong-protocol",
                )
            yield kind, f

    def _ask(self, kind, fields, answers):
        """Send a command and wait for its answer (``reply_timeout``), sending it again up
        to TRIES times over a lossy link. ``answers(kind, fields)`` says of each line
        received: the answer (its fields are returned), None (not the answer: wait on), or
        raises."""
        for _ in range(TRIES):
            self.send(kind, *fields)
            end = time.monotonic() + self.reply_timeout
            while time.monotonic() < end:
                for k, f in self._lines():
                    if answers(k, f):
                        return f
        raise RigError(
            f"the link failed: no answer to {kind} after {TRIES} tries of {self.reply_timeout:g} s",
            "link-failed",
        )

    def _status(self):
        return self._ask(P.ASK, (), lambda k, f: k == P.STATUS)

    def _set(self, key, value):
        """CFG key value, confirmed by the device's SET with this key and this value (any
        other line, a status included, confirms nothing); refused by ER,refused,key."""

        def answer(k, f):
            if k == P.ERROR and f[:2] == ["refused", key]:
                raise RigError(f"the device refused {key}={value}: allowed {f[2]}", "refused")
            return k == P.SET and f == [key, str(value)]

        self._ask(P.CONFIG, (key, value), answer)

    # --- a session ----------------------------------------------------------------
    def configure(self, **settings):
        """Stop the device (a session starts from its own settings), then send settings
        (the firmware's keys, integers) and the cycle's own: the nominal width, the width
        limits [0, T_F/2] and the valve's dead time. Each is confirmed by name and value,
        or the session ends (RigError) before it starts."""
        c = self.cycle
        base = {
            "min_width_us": 0,
            "max_width_us": int(1e6 * 0.5 * c.period),  # floored: inside T_F/2
            "nominal_width_us": round(1e6 * c.pulse.width),
            "dead_time_us": round(1e6 * self.dead_time),
        }
        items = {**base, **settings}
        self._status()  # the device is there (its HELLO may be long gone)
        self._until(P.STOP, lambda state: state != "running", "stop")
        # the device keeps min <= nominal <= max at every step, whatever it held before:
        # open the limits to [0, 0 .. max], then narrow them to the session's
        widths = [
            ("min_width_us", 0),
            ("nominal_width_us", 0),
            ("max_width_us", items["max_width_us"]),
            ("nominal_width_us", items["nominal_width_us"]),
            ("min_width_us", items["min_width_us"]),
        ]
        for key, value in widths:
            self._set(key, int(value))
        for key, value in items.items():
            if not key.endswith("width_us"):
                self._set(key, int(value))
        self.limits_us = (int(items["min_width_us"]), int(items["max_width_us"]))

    def _until(self, command, done, what):
        """Send ``command`` until the device's status says ``done(state)``."""
        for _ in range(TRIES):
            self.send(command)
            st = self._status()
            if done(st[0] if st else ""):
                return
        raise RigError(
            f"the device did not {what} (status {','.join(st)} after {TRIES} {command}s)",
            "link-failed",
        )

    def start(self):
        """START, until the device's status says it runs."""
        self._until(P.START, lambda state: state == "running", "start")
        self._t_hb = self._t_heard = time.monotonic()

    def stop(self):
        """Close the valve (the device stops firing) and stop."""
        try:
            self.send(P.STOP)
            self.ser.flush()
        finally:
            for log in self._logs.values():
                log.close()

    def close(self):
        self.stop()
        self.ser.close()

    def next_width(self, theta, width_fired):
        """The width for the next pulse from this peak [s], and whether it saturated: in
        the protocol's microseconds inside the limits configured (``clamp_us``)."""
        c = self.cycle
        low, high = self.limits_us
        if self.controller is None:
            return P.clamp_us(c.pulse.width, low, high) * 1e-6, False
        guess = theta
        if self.predict:
            guess = (
                c.amplitude_rad
                + c.jacobian[0, 0] * (theta - c.amplitude_rad)
                + c.dmap_dwidth * (width_fired - c.pulse.width)
            )
        width = self.controller.on_peak(guess)
        us = P.clamp_us(width, low, high)
        return us * 1e-6, us in (low, high)

    def run(self, duration):
        """Serve the rig for ``duration`` seconds (or until Ctrl-C: the valve is closed
        first)."""
        end = time.monotonic() + check_duration(duration)
        try:
            while time.monotonic() < end:
                for kind, f in self._lines():
                    self._handle(kind, f)
                now = time.monotonic()
                if now - self._t_heard > SILENCE_S:
                    raise RigError(
                        f"the link failed: no line from the device for {SILENCE_S:g} s",
                        "link-failed",
                    )
                if now - self._t_hb > self.heartbeat:
                    self._hb += 1
                    self.send(P.HEARTBEAT, self._hb)
                    self._t_hb = now
        except KeyboardInterrupt:
            self.stop()
            raise
        return self.records

    def _handle(self, kind, f):
        if kind == P.PEAK:
            seq, t_us, peak_urad, width_us = f
            theta, fired = peak_urad * 1e-6, width_us * 1e-6
            width, saturated = self.next_width(theta, fired)
            self.send(P.WIDTH, seq, P.clamp_us(width, *self.limits_us))
            rec = CycleRecord(seq, t_us * 1e-6, theta, fired, width, saturated)
            self.records.append(rec)
            if "cycles" in self._logs:
                row = [seq, rec.time_s, theta, fired, width, int(saturated)]
                self._logs["cycles"].row(row, flush=True)
            if self.status is not None:
                self.status(rec)
        elif kind == P.SAMPLE and "samples" in self._logs:
            t_us, th, om, p = f
            self._logs["samples"].row([t_us * 1e-6, th * 1e-6, om * 1e-6, p])
        elif kind == P.ERROR:
            self.errors.append(",".join(f))
            if f[:1] in (["watchdog"], ["limit"]):
                what = "its watchdog (the host was silent)" if f[0] == "watchdog" else "a limit"
                raise RigError(
                    f"the device stopped firing: halted by {what} at peak {','.join(f[1:])}",
                    "halted" if f[0] == "watchdog" else "fault",
                )

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def peaks_deg(self):
        return [math.degrees(r.peak_rad) for r in self.records]
