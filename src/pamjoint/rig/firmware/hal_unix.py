"""The firmware's hardware-abstraction layer on MicroPython's unix port: the board's
firmware (``device.py``, ``protocol.py``, unchanged) run as a process of its own, against
pamjoint's rig simulator instead of a joint (``pamjoint rig simulate --runtime
micropython``; written with ``pamjoint rig firmware --hal unix``).

The simulator drives the time: on standard input it sends, one line each,

- ``L <hex>``: a line from the host has reached the board's serial port (kept, as a
  UART's buffer keeps it, until the device reads it);
- ``T <t_us> <theta> <omega> <p>``: a sample at simulated time ``t_us`` with the sensors'
  values; the device's loop runs up to it.

and after each ``T`` it reads back, on standard output, ``O <hex>`` for each line the
device wrote, ``V 0|1`` for each change of the valve, and last ``D <state> <rejected>
<stale> <cut> <min_interval_ms> <internal> <last_host>`` (the sample is done).
``ticks_us`` is the simulated time, never the wall clock: a slow interpreter makes the
run slower, not different.
"""

import sys
from binascii import hexlify, unhexlify

from device import Device


class UnixHAL:
    def __init__(self, stdin=None, stdout=None):
        self.stdin = stdin or sys.stdin
        self.stdout = stdout or sys.stdout
        self.t = 0
        self.sample = (0.0, 0.0, 0.0)
        self.inbox = []
        self.device = None
        self._next()  # the first sample: the device starts at its time

    def _next(self):
        """Read the simulator's lines up to the next sample (False at its end)."""
        while True:
            line = self.stdin.readline()
            if not line:
                return False
            if line[0] == "L":
                self.inbox.append(unhexlify(line[2:].strip()).decode())
            elif line[0] == "T":
                t, th, om, p = line[2:].split()
                self.t = int(t)
                self.sample = (float(th), float(om), float(p))
                return True

    def _done(self):
        d = self.device
        counts = (d.rejected, d.stale, d.cut, d.cfg["min_interval_ms"], d.internal, d.last_host)
        self.stdout.write("D %s %d %d %d %d %d %d\n" % ((d.state,) + counts))
        self.stdout.flush()

    # --- the five calls of device.py, and the loop's sleep ------------------------------
    def ticks_us(self):
        return self.t

    def read(self):
        return self.sample

    def valve(self, on):
        self.stdout.write("V 1\n" if on else "V 0\n")

    def read_line(self):
        return self.inbox.pop(0) if self.inbox else None

    def write(self, text):
        self.stdout.write("O " + hexlify(text.encode()).decode() + "\n")

    def sleep_until(self, t_us):
        """The sample is done; wait for the simulator's next one at or after t_us."""
        while True:
            self._done()
            if not self._next():
                raise SystemExit(0)  # the simulator has ended: the valve closes on the way
            if self.t >= t_us:
                return


def main():
    hal = UnixHAL()
    hal.device = Device(hal)
    hal.device.run()


if __name__ == "__main__":
    main()
