"""A rig simulator: the joint model behind the device firmware, behind the line protocol,
on a pseudo-terminal, in real time.

The joint is integrated by pamjoint's kernels between samples with the valve as the
firmware drives it (delayed by the valve's dead time); the firmware's own code
(:mod:`pamjoint.rig.firmware.device`) runs on a simulated HAL whose sensors carry gyro
noise and the angle encoder's quantisation; the serial link delays every line by a latency
plus uniform jitter, and can drop or corrupt lines. A host (:class:`pamjoint.rig.RigSession`
or any program) opens :attr:`RigSimulator.port` like a USB serial device.
"""

from __future__ import annotations

import math
import os
import select
import threading
import time
import tty
from collections import deque

import numpy as np

from .. import status as S
from .._numerics.pack import pack_one, pressure_time_constant
from .._numerics.stepping import SECTION, Stepper
from ..model.joint import Joint, Pulse
from ..validate import check_count, check_instance, check_number
from .firmware.device import Device
from .runtime import MicroPythonDevice, check_runtime, runtime_info

__all__ = ["BEHIND_S", "RigSimulator", "SimulatedHAL"]

BEHIND_S = 0.02  # s: a run that fell further behind real time says so (a link's jitter)


class _Plant:
    """The joint between samples, its valve driven from outside."""

    def __init__(self, joint, pulse, theta0, p0):
        self.h0 = 0.25 * pressure_time_constant(joint)
        self.run = Stepper(pack_one(joint, pulse, rtol=1e-9, t_max=math.inf), self.h0)
        self.x = self.run.x
        self.x[0], self.x[2] = theta0, p0
        self.run.start()
        self.on = False
        self.peaks = []  # (time, angle) of the true peaks
        self.status = "ok"

    @property
    def t(self) -> float:
        return self.run.t

    def valve(self, on):
        if on != self.on:
            self.on = on
            self.run.h = min(self.run.h, self.h0)

    def advance(self, t_end):
        run, x = self.run, self.x
        while run.t < t_end and self.status == "ok":
            run.valve(self.on)
            st, _ = run.advance(t_end)
            if st == SECTION:
                x[1] = 0.0
                self.peaks.append((run.t, float(x[0])))
            elif st in (S.OVERSTRETCHED, S.OVER_TOP, S.INTEGRATION):
                self.status = S.by_code(st).name


class SimulatedHAL:
    """The firmware's HAL on the simulated rig (sensors, valve, link)."""

    def __init__(self, rig):
        self.rig = rig
        self.now_us = 0

    def ticks_us(self):
        return self.now_us

    def read(self):
        r, x = self.rig, self.rig.plant.x
        theta = round(x[0] / r.encoder_step) * r.encoder_step
        omega = x[1] + r.sensor_rng.normal(0.0, r.gyro_noise) if r.gyro_noise > 0 else x[1]
        return theta, omega, x[2]

    def valve(self, on):
        self.rig.valve_commands.append((self.now_us * 1e-6 + self.rig.dead_time, on))

    def read_line(self):
        q = self.rig.to_device
        if q and q[0][0] <= self.now_us * 1e-6:
            return q.popleft()[1]
        return None

    def write(self, text):
        self.rig.send_to_host(self.now_us * 1e-6, text)


class RigSimulator:
    """The simulated rig on a pseudo-terminal; ``start()`` runs it in real time on a
    thread, ``port`` is the path a host opens, ``stop()`` ends it.

    Parameters: the pulse and joint of the rig (it starts on the cycle's peak), the
    firmware's ``sample_rate`` [Hz], ``gyro_noise`` [rad/s], the angle encoder's
    ``encoder_bits`` per turn, the valve's ``dead_time`` [s], the link's ``latency`` and
    ``jitter`` [s] each way, ``drop`` and ``corrupt`` (probability per line), a ``push``
    (a change of the rate [rad/s]) at ``push_time`` [s], a ``seed`` (a run repeats
    exactly for its seed: the gyro and each way of the link have their own stream), and
    the ``runtime`` of the firmware: ``"cpython"`` (in this process) or ``"micropython"``
    (the board's interpreter, as a process of its unix port:
    :mod:`pamjoint.rig.runtime`); by default MicroPython where it is installed."""

    def __init__(
        self,
        pulse: Pulse,
        *,
        joint: Joint | None = None,
        sample_rate=1000.0,
        gyro_noise=0.01,
        encoder_bits=14,
        dead_time=0.005,
        latency=0.016,
        jitter=0.005,
        drop=0.0,
        corrupt=0.0,
        push=0.0,
        push_time=math.inf,
        seed=0,
        runtime=None,
    ):
        from ..analysis.limit_cycle import find_limit_cycle

        self.joint = Joint.paper() if joint is None else check_instance("joint", joint, Joint)
        self.pulse = check_instance("pulse", pulse, Pulse)
        sample_rate = check_number("sample_rate", sample_rate, "Hz", low=10.0, high=1e5)
        gyro_noise = check_number("gyro_noise", gyro_noise, "rad/s", low_open=False, high=100.0)
        encoder_bits = check_count("encoder_bits", encoder_bits, 1, 32)
        dead_time = check_number("dead_time", dead_time, "s", low_open=False, high=1.0)
        latency = check_number("latency", latency, "s", low_open=False, high=10.0)
        jitter = check_number("jitter", jitter, "s", low_open=False, high=latency)
        drop = check_number("drop", drop, "", low_open=False, high=1.0)
        corrupt = check_number("corrupt", corrupt, "", low_open=False, high=1.0)
        push = check_number("push", push, "rad/s", low=-100.0, high=100.0)
        if push_time != math.inf:
            push_time = check_number("push_time", push_time, "s", low_open=False, high=1e6)
        seed = check_count("seed", seed, 0, 2**63 - 1)
        self.runtime = check_runtime(runtime)
        self.cycle = find_limit_cycle(pulse, joint=self.joint)
        self.plant = _Plant(self.joint, pulse, self.cycle.amplitude_rad, self.cycle.p_activation)
        self.sample_us = int(round(1e6 / sample_rate))
        self.gyro_noise, self.dead_time = gyro_noise, dead_time
        self.encoder_step = 2 * math.pi / 2**encoder_bits
        self.latency, self.jitter, self.drop, self.corrupt = latency, jitter, drop, corrupt
        self.push, self.push_time, self.pushed_at = push, push_time, None
        # one stream each for the gyro and the link's two ways: the host answers in real
        # time, so its lines' draws must not shift the samples' (a run repeats exactly)
        self.sensor_rng, self.up_rng, self.down_rng = (
            np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)
        )
        self.valve_commands = deque()
        self.to_device = deque()  # (delivery time, line)
        self.to_host = deque()
        self.pulses = []  # (open, close) times of the physical valve
        self.lines_dropped = self.lines_corrupted = 0
        self.reported_peak_times = []
        self.started_at = None  # when the host's START reached the device
        self.master, slave = os.openpty()
        tty.setraw(slave)  # no echo before the host opens it (an echo is a device's line)
        self.port = os.ttyname(slave)
        self._slave = slave
        self.hal = SimulatedHAL(self)
        self.device = Device(self.hal) if self.runtime == "cpython" else MicroPythonDevice(self.hal)
        self.behind_s = 0.0  # how far the run fell behind real time, at most
        self._wall = (0.0, 0.0)  # the wall clock at the run's start and its last sample
        self._stop = threading.Event()
        self._thread = None
        self._inbuf = b""
        self.error = None

    # --- the link -------------------------------------------------------------------
    def _delay(self, rng):
        return self.latency + rng.uniform(-self.jitter, self.jitter)

    def _damage(self, text, rng):
        """(text or None): the line dropped or one character changed, sometimes."""
        if self.drop and rng.random() < self.drop:
            self.lines_dropped += 1
            return None
        if self.corrupt and rng.random() < self.corrupt and len(text) > 3:
            i = int(rng.integers(1, len(text) - 1))
            text = text[:i] + chr(ord(text[i]) ^ 0x04) + text[i + 1 :]
            self.lines_corrupted += 1
        return text

    def send_to_host(self, t, text):
        if text.startswith("$" + "PK,"):
            self.reported_peak_times.append(t)
        text = self._damage(text, self.up_rng)
        if text is not None:
            when = max(t + self._delay(self.up_rng), self.to_host[-1][0] if self.to_host else 0.0)
            self.to_host.append((when, text))  # a serial link keeps the lines' order

    def _pump(self, t):
        while self.to_host and self.to_host[0][0] <= t:
            os.write(self.master, self.to_host.popleft()[1].encode())
        while select.select([self.master], [], [], 0)[0]:
            try:
                chunk = os.read(self.master, 4096)
            except OSError:
                break
            if not chunk:
                break
            self._inbuf += chunk
        while b"\n" in self._inbuf:
            line, self._inbuf = self._inbuf.split(b"\n", 1)
            text = self._damage(line.decode(errors="replace") + "\n", self.down_rng)
            if text is not None:
                when = max(
                    t + self._delay(self.down_rng), self.to_device[-1][0] if self.to_device else 0.0
                )
                self.to_device.append((when, text))

    # --- the rig in time ------------------------------------------------------------
    def step(self, t_us):
        """One sample at t_us: the plant up to it (valve changes and the push on the way),
        then the firmware."""
        plant = self.plant
        t = t_us * 1e-6
        while self.valve_commands and self.valve_commands[0][0] <= t:
            when, on = self.valve_commands.popleft()
            if on == plant.on:  # the pin driven as it is: the plant's steps do not split
                continue
            plant.advance(when)
            if on != plant.on:
                if on:
                    self.pulses.append([when, None])
                elif self.pulses and self.pulses[-1][1] is None:
                    self.pulses[-1][1] = when
            plant.valve(on)
        if self.push and self.pushed_at is None and t >= self.push_time:
            plant.advance(self.push_time)  # as in the paper's Fig. 4: at a moment
            plant.x[1] += self.push
            plant.run.h = min(plant.run.h, plant.h0)
            self.pushed_at = self.push_time
        plant.advance(t)
        self.hal.now_us = t_us
        self.device.tick(t_us)
        if self.started_at is None and self.device.state == "running":
            self.started_at = t

    def _run(self):
        t0 = time.perf_counter()
        k = 0
        self._wall = (t0, t0)
        try:
            while not self._stop.is_set() and self.plant.status == "ok":
                k += 1
                t_us = k * self.sample_us
                wait = t0 + t_us * 1e-6 - time.perf_counter()
                if wait > 0:
                    time.sleep(wait)
                elif -wait > self.behind_s:
                    self.behind_s = -wait
                self.step(t_us)
                self._pump(t_us * 1e-6)
                self._wall = (t0, time.perf_counter())
        except Exception as exc:  # reported by stop()
            self.error = exc

    def start(self):
        self._thread = threading.Thread(target=self._run, name="rig-simulator", daemon=True)
        self._thread.start()
        return self

    @property
    def running(self) -> bool:
        """The rig is under way (started, not stopped, no error, the plant on its swing)."""
        return self._thread is not None and self._thread.is_alive()

    def stop(self):
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if isinstance(self.device, MicroPythonDevice):
            self.device.close()
        for fd in (self.master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass
        if self.error is not None:
            raise self.error

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    # --- what happened --------------------------------------------------------------
    def report(self, settle_cycles=5, within_deg=0.05) -> dict:
        """The run's numbers, from the moment the device started: ``steady_error_deg``
        (the largest abs(peak - Theta_F) after ``settle_cycles`` and before the push),
        ``cycles_to_recover`` (peaks after the push until every later one is within
        ``within_deg``; None if never), ``peaks_missed`` (true peaks the firmware did not
        report within 50 ms), ``rejected_lines`` (by the firmware), ``widths_out_of_range``
        (valve pulses longer than T_F/2), ``widths_fired_s`` (every pulse of the physical
        valve since the start), ``cut_pulses`` (ended early by the firmware's
        bound on the open time), ``status``, the firmware's ``runtime`` (name and
        version), ``behind_real_time_s`` (the most the run fell behind real time: the link's
        timing holds only where it kept up) and ``real_time_ratio`` (simulated over wall
        time)."""
        c = self.cycle
        t_start = math.inf if self.started_at is None else self.started_at
        gap = 1e-3 * self.device.cfg["min_interval_ms"]
        swings, last = [], -math.inf
        for p in self.plant.peaks:  # a push can turn the swing for an instant: not a swing
            if p[0] > t_start and p[0] - last >= gap:
                swings.append(p)
            last = p[0]
        peaks = np.array(swings).reshape(-1, 2)
        dev = np.degrees(np.abs(peaks[:, 1] - c.amplitude_rad)) if peaks.size else np.array([])
        t_push = math.inf if self.pushed_at is None else self.pushed_at
        before = dev[settle_cycles:][peaks[settle_cycles:, 0] < t_push]
        after = dev[peaks[:, 0] > t_push]
        recover = None
        if after.size:
            bad = np.nonzero(after > within_deg)[0]
            recover = 0 if bad.size == 0 else int(bad[-1]) + 1
            if recover >= after.size:
                recover = None
        reported = np.array(self.reported_peak_times)
        missed = sum(1 for t in peaks[:, 0] if not (np.abs(reported - t) < 0.05).any())
        half = 0.5 * c.period
        out_of_range = sum(1 for a, b in self.pulses if b is not None and not 0 <= b - a <= half)
        return {
            "steady_error_deg": float(before.max()) if before.size else math.nan,
            "cycles_to_recover": recover,
            "peaks": int(len(peaks)),
            "peaks_missed": int(missed),
            "rejected_lines": int(self.device.rejected),
            "widths_out_of_range": int(out_of_range),
            "widths_fired_s": [
                float(b - a) for a, b in self.pulses if b is not None and a > t_start
            ],
            "stale_widths": int(self.device.stale),
            "cut_pulses": int(self.device.cut),
            "lines_dropped": int(self.lines_dropped),
            "lines_corrupted": int(self.lines_corrupted),
            "push_time": None if self.pushed_at is None else float(self.pushed_at),
            "status": self.plant.status,
            "theta_f_deg": c.amplitude_deg,
            "runtime": runtime_info(self.runtime),
            "behind_real_time_s": float(self.behind_s),
            "real_time_ratio": self._ratio(),
        }

    def _ratio(self):
        """Simulated time over wall time (1: kept up with real time)."""
        wall = self._wall[1] - self._wall[0]
        return float(self.plant.t / wall) if wall > 0 else math.nan
