"""The host side of a rig: one decision per swing over a serial link.

:class:`RigSession` opens the device's port (pyserial), configures it, and answers every
peak the device reports with the width of the next pulse: any controller of
:mod:`pamjoint.control` (``on_peak(theta) -> width``) plugs in unchanged. Because the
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
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import OutcomeError
from ..limit_cycle import LimitCycle
from ..outputs import check_output, csv_header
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


@dataclass
class CycleRecord:
    seq: int
    time_s: float
    peak_rad: float
    width_fired_s: float
    next_width_s: float
    saturated: bool


@dataclass
class _Log:
    samples: object = None
    cycles: object = None
    files: list = field(default_factory=list)

    def close(self):
        for f in self.files:
            f.close()


class RigSession:
    """A session with a rig on ``port`` (a device path or a pyserial URL) around the
    limit cycle ``cycle``, with ``controller`` (None: the nominal width every pulse).

    ``log``: the measurement CSV of the samples (time_s, theta_rad, omega_rad_s,
    p_activation_pa); ``cycles_log``: one row per cycle (an existing file pamjoint did not
    write is replaced only with ``overwrite``). ``status(record)`` is called at every peak
    (a live display)."""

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
    ):
        import serial

        check_instance("cycle", cycle, LimitCycle)
        check_controller(controller)
        baudrate = check_count("baudrate", baudrate, 50, 10**8)
        heartbeat = check_number("heartbeat", heartbeat, "s", high=60.0)
        dead_time = check_number("dead_time", dead_time, "s", low_open=False, high=1.0)
        self.cycle, self.controller, self.status = cycle, controller, status
        self.heartbeat, self.predict, self.dead_time = heartbeat, predict, dead_time
        for path, name in ((log, "log"), (cycles_log, "cycles_log")):  # before the port
            if path is not None:
                check_output(path, "csv", overwrite=overwrite, option=name)
        self.ser = serial.serial_for_url(port, baudrate=baudrate, timeout=0.02)
        self.records: list[CycleRecord] = []
        self.errors: list[str] = []
        self.rejected = 0  # lines from the device that failed their checksum
        self._log = _Log()
        self._open_logs(log, cycles_log)
        self._hb = 0
        self._t_hb = self._t_heard = 0.0
        self._buf = b""

    def _open_logs(self, log, cycles_log):
        if log is not None:
            f = open(Path(log), "w", newline="")
            self._log.files.append(f)
            columns = ["time_s", "theta_rad", "omega_rad_s", "p_activation_pa"]
            f.write(csv_header(columns, "a rig session's samples") + "\n")
            self._log.samples = csv.writer(f)
        if cycles_log is not None:
            f = open(Path(cycles_log), "w", newline="")
            self._log.files.append(f)
            columns = ["cycle", "time_s", "peak_rad", "width_fired_s", "next_width_s", "saturated"]
            f.write(csv_header(columns, "a rig session's cycles") + "\n")
            self._log.cycles = csv.writer(f)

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

    def _ask(self, kind, fields, want, timeout=1.0):
        """Send a command and wait for its answer ``want`` (an ER line that refuses it
        ends the session), sending it again up to TRIES times over a lossy link."""
        for _ in range(TRIES):
            self.send(kind, *fields)
            end = time.monotonic() + timeout
            while time.monotonic() < end:
                for k, f in self._lines():
                    if k == want:
                        return f
                    if k == P.ERROR and f[:1] == ["rejected"] and kind == P.CONFIG:
                        raise RigError(
                            f"the device refused {kind} {fields[0]}={fields[1]}: {' '.join(f[1:])}",
                            "refused",
                        )
        raise RigError(
            f"the link failed: no answer to {kind} after {TRIES} tries of {timeout:g} s",
            "link-failed",
        )

    # --- a session ----------------------------------------------------------------
    def configure(self, **settings):
        """Send settings (the firmware's keys, integers) and the cycle's own: the nominal
        width, the width limits [0, T_F/2] and the valve's dead time."""
        c = self.cycle
        base = {
            "nominal_width_us": round(1e6 * c.pulse.width),
            "min_width_us": 0,
            "max_width_us": int(1e6 * 0.5 * c.period),
            "dead_time_us": round(1e6 * self.dead_time),
        }
        items = {**base, **settings}
        self._ask(P.ASK, (), P.STATUS)  # the device is there (its HELLO may be long gone)
        for key, value in items.items():  # each setting is answered by a status line
            self._ask(P.CONFIG, (key, int(value)), P.STATUS)

    def start(self):
        """START, until the device's status says it runs."""
        for _ in range(TRIES):
            self.send(P.START)
            st = self._ask(P.ASK, (), P.STATUS)
            if st[:1] == ["running"]:
                self._t_hb = self._t_heard = time.monotonic()
                return
        raise RigError(
            f"the device did not start (status {','.join(st)} after {TRIES} STARTs)",
            "link-failed",
        )

    def stop(self):
        """Close the valve (the device stops firing) and stop."""
        try:
            self.send(P.STOP)
            self.ser.flush()
        finally:
            self._log.close()

    def close(self):
        self.stop()
        self.ser.close()

    def next_width(self, theta, width_fired):
        """The width for the next pulse from this peak."""
        c = self.cycle
        if self.controller is None:
            return c.pulse.width, False
        guess = theta
        if self.predict:
            guess = (
                c.amplitude_rad
                + c.jacobian[0, 0] * (theta - c.amplitude_rad)
                + c.dmap_dwidth * (width_fired - c.pulse.width)
            )
        width = self.controller.on_peak(guess)
        limit = 0.5 * c.period
        clipped = min(max(width, 0.0), limit)
        return clipped, clipped != width or (width in (0.0, limit))

    def run(self, duration):
        """Serve the rig for ``duration`` seconds (or until Ctrl-C: the valve is closed
        first)."""
        end = time.monotonic() + check_number("duration", duration, "s", high=1e7)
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
            self.send(P.WIDTH, seq, round(1e6 * width))
            rec = CycleRecord(seq, t_us * 1e-6, theta, fired, width, saturated)
            self.records.append(rec)
            if self._log.cycles is not None:
                self._log.cycles.writerow([seq, rec.time_s, theta, fired, width, int(saturated)])
                self._log.files[-1].flush()
            if self.status is not None:
                self.status(rec)
        elif kind == P.SAMPLE and self._log.samples is not None:
            t_us, th, om, p = f
            self._log.samples.writerow([t_us * 1e-6, th * 1e-6, om * 1e-6, p])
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
